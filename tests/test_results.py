"""The result contract: status, success and message on every result; sane equality; short reprs."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import stiffchain as sc
from stiffchain.results import Outcome, Status

LONG = 1000  # links of the chain whose results must still print on one short line
REPR_LIMIT = 400  # characters


@pytest.fixture(scope="module")
def long_chain() -> sc.Chain:
    return sc.Chain.uniform(LONG, length=1.0 / LONG, stiffness=float(LONG))


@pytest.fixture(scope="module")
def results(long_chain: sc.Chain) -> dict[str, object]:
    short = sc.Chain.uniform(3, base_stiffness=0.0)
    held = sc.Chain.uniform(3, base_stiffness=0.0, initial_angles=0.05)
    buckled = sc.buckling(long_chain, modes=2)
    sensitivity = sc.force_sensitivities(long_chain, result=buckled)[0]
    branch = sc.trace_path(held, dx_max=0.2, steps=5)
    return {
        "BucklingResult": buckled,
        "BucklingMode": buckled.modes[0],
        "ModeSensitivity": sensitivity,
        "ToleranceBand": sc.tolerance_band(short, stiffness_tolerance=0.01),
        "Equilibrium": sc.solve_equilibrium(long_chain, axial_force=-0.5 * buckled.critical_force),
        "Branch": branch,
        "EquilibriumSet": sc.all_equilibria(held, dx=0.1),
        "EnergyMap": sc.energy_map(sc.Chain.uniform(4, initial_angles=0.05), dx=0.1, grid=21),
        "Hysteresis": sc.hysteresis(held, dx_max=0.3, points=7),
    }


def test_every_result_has_status_success_and_message(results: dict[str, object]) -> None:
    for name, result in results.items():
        assert isinstance(result, Outcome), name
        assert isinstance(result.status, Status), name
        assert result.success == (result.status == Status.SUCCESS), name
        assert isinstance(result.message, str) and result.message, name


def test_status_table_values() -> None:
    assert [int(s) for s in Status] == [0, 1, 2]
    assert Status(0) is Status.SUCCESS and int(Status.UNCERTAIN) == 1


def test_array_holding_results_compare_by_identity_and_hash(results: dict[str, object]) -> None:
    for name, result in results.items():
        twin = dataclasses.replace(result) if name not in {"BucklingResult"} else None  # type: ignore[type-var]
        assert result == result, name
        assert hash(result) == hash(result), name
        if twin is not None and name != "ToleranceBand":
            assert (result == twin) is False, name
    a, b = results["BucklingResult"].modes  # type: ignore[attr-defined]
    assert a != b and len({a, b, a}) == 2


def test_reprs_of_a_thousand_link_result_are_short(long_chain: sc.Chain, results: dict[str, object]) -> None:
    assert len(repr(long_chain)) < REPR_LIMIT
    for name, result in results.items():
        text = repr(result)
        assert len(text) < REPR_LIMIT and "\n" not in text, (name, len(text))


def test_reprs_show_the_status_as_a_number(results: dict[str, object]) -> None:
    for name, result in results.items():
        text = repr(result)
        assert f"status={int(result.status)}" in text, (name, text)  # type: ignore[attr-defined]


def test_old_field_names_warn_and_still_answer(results: dict[str, object]) -> None:
    mode = results["BucklingMode"]
    sensitivity = results["ModeSensitivity"]
    with pytest.warns(DeprecationWarning, match="BucklingMode.load"):
        assert mode.force == mode.load  # type: ignore[attr-defined]
    with pytest.warns(DeprecationWarning, match="BucklingMode.index"):
        assert mode.stability_index == mode.index == 0  # type: ignore[attr-defined]
    with pytest.warns(DeprecationWarning, match="ModeSensitivity.load"):
        assert sensitivity.force == sensitivity.load  # type: ignore[attr-defined]


def test_branch_targets_and_trace_are_typed_fields() -> None:
    chain = sc.Chain.uniform(3, base_stiffness=0.0, initial_angles=0.05)
    traced = sc.trace_path(chain, dx_max=0.2, targets=[0.05, 0.1])
    assert isinstance(traced.targets, tuple) and len(traced.targets) >= 2
    np.testing.assert_allclose([traced.points[i].dx for i in traced.targets[:2]], [0.05, 0.1], atol=1e-12)
    followed = sc.curve(chain, dx_max=0.2, points=5)
    assert followed.trace and all(isinstance(b, sc.Branch) for b in followed.trace)
    with pytest.warns(DeprecationWarning, match="Branch.extra"):
        assert followed.extra["trace"] == followed.trace


def test_status_passed_as_a_plain_int_is_stored_as_status() -> None:
    branch = sc.Branch(points=(), status=1, message="stopped")  # type: ignore[arg-type]
    assert branch.status is Status.UNCERTAIN and not branch.success


def test_unresolved_mode_is_uncertain() -> None:
    good = sc.buckling(sc.Chain.uniform(4)).modes[0]
    bad = dataclasses.replace(good, load=float("nan"))
    assert good.success and good.message == "resolved"
    assert bad.status == Status.UNCERTAIN and "unresolved" in bad.message
