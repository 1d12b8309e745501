"""The front door: old module paths (deprecated, one mechanism) and solve_path's methods."""

from __future__ import annotations

import importlib
import re
import sys
import warnings

import numpy as np
import pytest

import stiffchain as sc
from stiffchain.continuation.tracer import TraceOptions
from stiffchain.legacy import OLD_MODULES
from stiffchain.mechanics.newton import NewtonOptions

#: The public names of every module of the flat layout (their ``__all__`` before the layer folders).
OLD_NAMES: dict[str, tuple[str, ...]] = {
    "arclength": ("trace_path",),
    "branching": ("bifurcation_branches", "buckled_branches"),
    "buckling": (
        "BucklingMode",
        "BucklingResult",
        "Method",
        "buckling",
        "check_request",
        "critical_force",
        "mode_count",
    ),
    "continuation": (
        "QUASI_BUCKLING_FRACTION",
        "ContinuationProblem",
        "RollerProblem",
        "bifurcation_branches",
        "buckled_branches",
        "curve",
        "snap_target",
        "trace_path",
    ),
    "energy_map": ("CriticalPoint", "EnergyMap", "energy_map", "energy_map_3link", "relaxed_slice"),
    "equilibria": (
        "EquilibriumSet",
        "Hysteresis",
        "all_equilibria",
        "equilibrium_near",
        "followed_path",
        "global_path",
        "hysteresis",
        "jump_target",
        "strain_energy",
    ),
    "equilibrium": ("LOADINGS", "energy", "equilibrium_residual", "solve_equilibrium"),
    "equilibrium_search": ("EquilibriumSet", "all_equilibria", "equilibrium_near", "strain_energy"),
    "events": ("QUASI_BUCKLING_FRACTION",),
    "flexibility": ("FlexibilityOperator", "flexibility_operator", "suffix_sums"),
    "followed": ("DEFAULT_DX_FRACTION", "curve", "default_dx_max", "snap_target"),
    "io": ("ModelFile", "build_chain", "bundled_models", "chain_from_mapping", "load_model"),
    "kinematics": (
        "absolute_angles",
        "joint_positions",
        "relative_angles",
        "tip_jacobian",
        "tip_jacobian_theta",
        "tip_position",
    ),
    "lanczos": ("LanczosResult", "inner", "largest_eigenpairs", "norm"),
    "limits": (
        "DENSE_MAX_LINKS",
        "MAGNITUDE_RANGE",
        "MAX_LINKS",
        "MAX_MODEL_FILE_BYTES",
        "MAX_PATH_LINKS",
        "MAX_POINTS",
        "MEMORY_LIMIT",
        "check_count",
        "check_links",
        "check_path_links",
        "check_points",
    ),
    "model": ("TIP_CONDITIONS", "Chain", "TipCondition", "as_scalar", "as_vector"),
    "observed": ("Hysteresis", "followed_path", "global_path", "hysteresis", "jump_target"),
    "paper_branches": ("BRANCH_ORDER", "continued_branches", "merge_mirror_pairs", "straight_branch"),
    "paper_figures": (
        "StiffnessDrop",
        "band_map",
        "quasi_buckling_note",
        "reach_limits",
        "step_fig2",
        "step_fig3",
        "step_fig5",
        "step_fig6",
        "step_fig7",
        "step_fig8",
        "step_fig9",
        "step_fig11",
        "step_fig12",
        "step_fig13",
        "step_fig14",
        "step_fig15",
        "step_fig16",
        "stiffness_drop",
    ),
    "paper_tables": ("step_table1", "step_table2", "step_table3"),
    "path": ("EVENT_KINDS", "Branch", "Equilibrium", "Event", "Loading", "unloaded_tip"),
    "reach": ("at_pinned_base", "check_shortening", "pinned_base_shortening"),
    "recorder": ("DPI", "Recorder", "new_figure"),
    "report": (
        "PAPER",
        "TABLE3_SIGNS",
        "Comparison",
        "FigureReport",
        "PaperValue",
        "compare",
        "comparison_summary",
        "constrained_index",
        "paper_shape_name",
        "reduced_energy",
        "three_link_u_branch",
        "two_link_branch",
        "two_link_energy",
        "write_html",
    ),
    "reproduce": ("MARKER", "STEPS", "Recorder", "ReproduceResult", "Step", "reproduce"),
    "roller_problem": ("ContinuationProblem", "RollerProblem"),
    "sensitivity": ("ModeSensitivity", "ToleranceBand", "force_sensitivities", "tolerance_band"),
    "shapes": ("half_wave_runs", "label_of_runs", "shape_label", "sign_pattern"),
    "stability": (
        "StabilityReport",
        "bordered_solve",
        "constraint_rows",
        "lagrangian_hessian",
        "reduced_count",
        "reduced_eigenpair_near",
        "reduced_eigenvalue",
        "stability",
        "tangent_stiffness",
        "tridiagonal_eigenvalues",
    ),
}


@pytest.mark.parametrize("old", sorted(OLD_NAMES))
def test_every_old_name_still_imports(old: str) -> None:
    name = f"stiffchain.{old}"
    if old in OLD_MODULES:
        sys.modules.pop(name, None)
        with pytest.warns(DeprecationWarning, match=f"{name} is deprecated"):
            module = importlib.import_module(name)
    else:  # the same path is now a package of its own (model, continuation)
        module = importlib.import_module(name)
    with warnings.catch_warnings():  # some old names are deprecated themselves: they warn on use
        warnings.simplefilter("ignore", DeprecationWarning)
        missing = [n for n in OLD_NAMES[old] if not hasattr(module, n)]
    assert not missing, (old, missing)


def test_functions_named_like_old_modules_survive_their_import() -> None:
    for old in ("buckling", "energy_map"):
        sys.modules.pop(f"stiffchain.{old}", None)
        with pytest.warns(DeprecationWarning):
            importlib.import_module(f"stiffchain.{old}")
    assert callable(sc.buckling) and callable(sc.energy_map)
    assert sc.buckling(sc.Chain.uniform(4)).critical_force == pytest.approx(0.924027591295903, rel=1e-12)
    with pytest.warns(DeprecationWarning):
        sys.modules.pop("stiffchain.buckling", None)
        # the old module exists only at run time, made by the legacy finder: mypy cannot see it
        from stiffchain.buckling import BucklingResult  # type: ignore[import-not-found]
    assert BucklingResult is sc.BucklingResult


def test_unknown_old_name_says_where_it_looked() -> None:
    sys.modules.pop("stiffchain.io", None)
    with pytest.warns(DeprecationWarning):
        module = importlib.import_module("stiffchain.io")
    with pytest.raises(AttributeError, match=re.escape("stiffchain.model.files")):
        module.no_such_name  # noqa: B018


@pytest.mark.parametrize(
    ("name", "field", "value"),
    [
        ("CORRECTOR_TOL", "TraceOptions().corrector_tol", TraceOptions().corrector_tol),
        ("MAX_CORRECTOR", "TraceOptions().max_corrector", TraceOptions().max_corrector),
        ("SETTLED", "NewtonOptions().settled_step", NewtonOptions().settled_step),
    ],
)
def test_old_tracer_constants_read_as_their_option_fields(name: str, field: str, value: object) -> None:
    sys.modules.pop("stiffchain.tracer", None)
    with pytest.warns(DeprecationWarning):
        module = importlib.import_module("stiffchain.tracer")
    with pytest.warns(DeprecationWarning, match=re.escape(field)):
        assert getattr(module, name) == value
    with pytest.raises(AttributeError, match=re.escape("stiffchain.continuation.tracer")):
        module.NO_SUCH_CONSTANT  # noqa: B018


def test_not_an_old_module_is_still_not_found() -> None:
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module("stiffchain.no_such_module")


CHAIN = sc.Chain.uniform(3, base_stiffness=0.0, initial_angles=0.05)


@pytest.mark.parametrize(
    ("path", "function", "arguments"),
    [
        ("followed", sc.curve, {"dx_max": 0.3, "points": 4}),
        ("global", sc.global_path, {}),
        ("history", sc.followed_path, {}),
    ],
)
def test_solve_path_is_the_function_of_its_method(
    path: str, function: object, arguments: dict[str, object]
) -> None:
    dx = np.linspace(0.0, 0.3, 4)
    via_door = sc.solve_path(CHAIN, 0.3, path=path, points=4)
    direct = function(CHAIN, **arguments) if path == "followed" else function(CHAIN, dx)  # type: ignore[operator]
    assert isinstance(via_door, sc.Branch)
    np.testing.assert_array_equal(via_door.array("fx"), direct.array("fx"))
    np.testing.assert_array_equal(via_door.array("dx"), direct.array("dx"))
    listed = sc.solve_path(CHAIN, dx, path=path)
    np.testing.assert_array_equal(listed.array("fx"), direct.array("fx"))  # type: ignore[union-attr]


def test_solve_path_traced_and_branches() -> None:
    traced = sc.solve_path(CHAIN, 0.2, path="traced", steps=5)
    assert isinstance(traced, sc.Branch) and traced.success
    np.testing.assert_array_equal(traced.array("fx"), sc.trace_path(CHAIN, dx_max=0.2, steps=5).array("fx"))
    branches = sc.solve_path(sc.Chain.uniform(3, base_stiffness=0.0), 0.2, path="branches", modes=1)
    assert isinstance(branches, tuple) and [b.label for b in branches] == ["U+", "U-"]


@pytest.mark.parametrize(
    ("kwargs", "named"),
    [
        ({"path": "observed"}, "path"),
        ({"path": "global", "steps": 3}, "steps"),
        ({"path": "followed", "dx_max": 0.3}, "dx_max"),
        ({"path": "global", "points": 1}, "points"),
        ({"path": "global", "points": 2.5}, "points"),
        ({"path": "followed", "points": 1}, "points"),
        ({"path": "traced", "points": 5}, "points"),
        ({"path": "branches", "points": 5}, "points"),
    ],
)
def test_solve_path_names_every_bad_argument(kwargs: dict[str, object], named: str) -> None:
    with pytest.raises(sc.InputError) as info:
        sc.solve_path(CHAIN, 0.3, **kwargs)  # type: ignore[arg-type]
    assert info.value.argument == named


def test_solve_path_refuses_a_list_where_one_number_is_traced() -> None:
    with pytest.raises(sc.InputError) as info:
        sc.solve_path(CHAIN, [0.1, 0.2], path="traced")
    assert info.value.argument == "dx"
    with pytest.raises(sc.InputError) as info:
        sc.solve_path(CHAIN, [0.1, 0.2], path="global", points=3)
    assert info.value.argument == "points"
    with pytest.raises(sc.InputError) as info:
        sc.solve_path("chain", 0.1)  # type: ignore[arg-type]
    assert info.value.argument == "chain"


@pytest.mark.parametrize("path", ["followed", "global", "history"])
def test_solve_path_refuses_points_with_a_list_and_a_bool_dx(path: str) -> None:
    with pytest.raises(sc.InputError) as info:
        sc.solve_path(CHAIN, [0.1, 0.2], path=path, points=5)
    assert info.value.argument == "points"
    with pytest.raises(sc.InputError) as info:
        sc.solve_path(CHAIN, True, path=path)
    assert info.value.argument == "dx"


def test_solve_path_points_spread_one_dx_for_the_followed_curve_too() -> None:
    branch = sc.solve_path(CHAIN, 0.3, path="followed", points=4)
    assert isinstance(branch, sc.Branch)
    np.testing.assert_allclose(branch.array("dx")[-3:], [0.1, 0.2, 0.3], rtol=0, atol=1e-12)


def test_every_method_is_in_the_table_of_the_front_door() -> None:
    doc = sc.__doc__ or ""
    for name, method in sc.PATH_METHODS.items():
        assert f'path="{name}"' in doc and method.function.__name__ in doc
