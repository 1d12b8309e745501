"""The shared load flags (``cli.options.add_load_arguments``): the load case they build, over a model
file's ``[load]`` table, and every bad input refused in one line naming the flag."""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from stiffchain import Chain, critical_force, load_model, solve_equilibrium
from stiffchain.cli import OneLineParser, main
from stiffchain.cli.options import add_chain_options, add_load_arguments, chain_from_args, load_case_from_args
from stiffchain.errors import InputError
from stiffchain.mechanics.loading import LoadCase
from stiffchain.model.kinematics import unloaded_tip
from stiffchain.plotting import compliance_ellipse
from stiffchain.results import Status

LOADED = """\
links = 3
stiffness = 1.0
initial_angles = [0.1, -0.2, 0.1]

[load]
force = [-0.5, 0.2]
gravity = [0.0, -1.0]
link_mass = 0.1
tip_mass = 0.3
"""


def parse(argv: list[str], *, command: str = "equilibrium") -> argparse.Namespace:
    parser = OneLineParser(prog="test")
    add_chain_options(parser, initial_angles=True)
    add_load_arguments(parser)
    args = parser.parse_args(argv)
    args.command = command
    return args


def case_of(argv: list[str], **kwargs: object) -> LoadCase:
    args = parse(argv)
    _name, chain = chain_from_args(args)
    return load_case_from_args(args, chain, **kwargs)  # type: ignore[arg-type]


def test_flags_build_the_load_case() -> None:
    case = case_of(
        "--links 3 --stiffness 1 --force -1 0.5 --moment 0.2 --gravity 0 -9.81 --link-mass 0.1 0.2 0.3 "
        "--joint-mass 0.5 --tip-mass 2 --tip free".split()
    )
    assert case.tip == "free"
    assert_array_equal(case.force, [-1.0, 0.5])
    assert (case.moment, case.tip_mass) == (0.2, 2.0)
    assert_array_equal(case.gravity, [0.0, -9.81])
    assert_array_equal(case.link_mass, [0.1, 0.2, 0.3])
    assert_array_equal(case.joint_mass, [0.5, 0.5, 0.5])  # one value stands for every joint


def test_defaults_roller_on_the_unloaded_tip_and_clamp_at_its_angle() -> None:
    argv = "--links 3 --stiffness 1 --initial-angles 0.1 -0.3 0.1".split()
    args = parse(argv)
    _name, chain = chain_from_args(args)
    roller = load_case_from_args(args, chain)
    assert roller.tip == "roller" and roller.roller_angle == 0.0 and not roller.has_loads
    assert_allclose(roller.held_point(chain), unloaded_tip(chain), rtol=0, atol=0)
    clamped = case_of([*argv, "--tip", "clamped"])
    assert_allclose(clamped.held_point(chain), unloaded_tip(chain), rtol=0, atol=0)
    assert clamped.tip_angle == pytest.approx(-0.1, abs=1e-15)  # the unloaded last link's angle
    held = case_of([*argv, "--tip", "clamped", "--at", "2.5", "0.4", "--tip-angle", "0.2"])
    assert_array_equal(held.point, [2.5, 0.4])
    assert held.tip_angle == 0.2
    assert case_of([*argv, "--roller-angle", "0.5"]).roller_angle == 0.5  # radians


def test_axial_stiffness_flag_sets_the_chains_axial_springs() -> None:
    args = parse("--links 3 --stiffness 1 --axial-stiffness 100 200 300".split())
    _name, chain = chain_from_args(args)
    assert_array_equal(chain.axial_stiffness, [100.0, 200.0, 300.0])
    args = parse("--links 3 --stiffness 1 --axial-stiffness 7".split())
    assert_array_equal(chain_from_args(args)[1].axial_stiffness, [7.0] * 3)


def test_flags_override_the_model_files_load_table(tmp_path: Path) -> None:
    path = tmp_path / "loaded.toml"
    path.write_text(LOADED, encoding="utf-8")
    from_file = case_of([str(path)])
    assert_array_equal(from_file.force, [-0.5, 0.2])
    assert_array_equal(from_file.gravity, [0.0, -1.0])
    assert from_file.tip_mass == 0.3
    assert_array_equal(from_file.link_mass, [0.1, 0.1, 0.1])
    over = case_of([str(path), "--force", "-2", "0", "--tip-mass", "0", "--tip", "free"])
    assert_array_equal(over.force, [-2.0, 0.0])
    assert over.tip_mass == 0.0 and over.tip == "free"
    assert_array_equal(over.gravity, [0.0, -1.0])  # kept from the file
    args = parse([str(path), "--axial-stiffness", "40"])
    assert_array_equal(chain_from_args(args)[1].axial_stiffness, [40.0] * 3)


def test_a_held_tip_in_the_file_is_kept_unless_the_flag_changes_it(tmp_path: Path) -> None:
    path = tmp_path / "held.toml"
    path.write_text(
        "links = 3\nstiffness = 1\n[tip]\ncondition = 'clamped'\npoint = [2.8, 0.3]\nangle = 0.3\n"
    )
    case = case_of([str(path)])
    assert case.tip == "clamped" and case.tip_angle == 0.3
    assert_array_equal(case.point, [2.8, 0.3])
    pinned = case_of([str(path), "--tip", "pinned"])  # the clamp's point is the file's clamp, not a pin
    assert pinned.tip == "pinned"
    assert_array_equal(pinned.point, [3.0, 0.0])


@pytest.mark.parametrize(
    ("argv", "flag", "words"),
    [
        ("--base-stiffness 0 --tip free --moment 1", "--base-stiffness", "mechanism"),
        ("--tip pinned --at 5 0", "--at", "beyond the reach 3"),
        ("--tip pinned --at 0 3", "--at", "edge of the reach"),
        ("--tip clamped --at 2.9 0.0 --tip-angle 1.5", "--at", "last link's start"),
        ("--tip clamped --tip-angle 0.5", "--tip-angle", "last link's start at distance 2.17"),
        ("--tip clamped --tip-angle -2", "--tip-angle", "beyond the reach 2"),
        ("--link-mass 1", "--link-mass", "without gravity"),
        ("--tip-mass 1 --gravity 0 0", "--tip-mass", "without gravity"),
        ("--gravity 0 -1", "--gravity", "without masses"),
        ("--gravity 0 -1 --link-mass 1 2", "--link-mass", "give one value or 3"),
        ("--gravity 0 -1 --joint-mass 1 2 3 4", "--joint-mass", "give one value or 3"),
        ("--gravity 0 -1 --link-mass 1 -2 1", "--link-mass", "zero or positive"),
        ("--gravity 0 -1 --tip-mass -1", "--tip-mass", "zero or positive"),
        ("--force nan 0", "--force", "finite"),
        ("--moment inf", "--moment", "finite"),
        ("--axial-stiffness 0", "--axial-stiffness", "positive"),
        ("--axial-stiffness 1 2", "--axial-stiffness", "give one value or 3"),
        ("--tip free --roller-angle 0.3", "--roller-angle", "goes with --tip roller"),
        ("--roller-angle nan", "--roller-angle", "finite"),
        ("--at 1 1", "--at", "goes with --tip pinned or clamped"),
        ("--tip pinned --tip-angle 0.1", "--tip-angle", "goes with --tip clamped"),
    ],
)
def test_bad_load_flags_name_the_flag(argv: str, flag: str, words: str) -> None:
    with pytest.raises(InputError) as info:
        case_of(["--links", "3", "--stiffness", "1", *argv.split()])
    assert info.value.argument == flag
    assert words in info.value.why


def test_clamped_needs_three_links_and_a_command_may_serve_fewer_tips() -> None:
    with pytest.raises(InputError, match="clamped tip needs at least three links"):
        case_of("--links 2 --stiffness 1 --tip clamped".split())
    with pytest.raises(
        InputError, match="serves the tip conditions free, roller, pinned, not clamped"
    ) as info:
        case_of("--links 3 --stiffness 1 --tip clamped".split(), tips=("free", "roller", "pinned"))
    assert info.value.argument == "--tip"


def test_a_file_with_a_passive_base_refuses_a_free_tip_by_the_flag(tmp_path: Path) -> None:
    path = tmp_path / "pinned-base.toml"
    path.write_text("links = 3\nstiffness = 1\nbase_stiffness = 0\n", encoding="utf-8")
    with pytest.raises(InputError, match="mechanism") as info:
        case_of([str(path), "--tip", "free", "--moment", "1"])
    assert info.value.argument == "--tip"


@pytest.mark.parametrize(
    ("flags", "keys"),
    [
        ("--links 3 --stiffness 0 --base-stiffness 1", "links = 3\nstiffness = 0.0\nbase_stiffness = 1.0\n"),
        ("--lengths 1 1 1 --stiffness 1 0 0", "link_lengths = [1, 1, 1]\njoint_stiffness = [1, 0, 0]\n"),
    ],
)
def test_a_pinned_tip_counts_passive_joints_alike_from_flags_and_a_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], flags: str, keys: str
) -> None:
    # two passive joints: a roller holds one, a pinned tip two (model.chain.mechanism_reason)
    path = tmp_path / "two-passive.toml"
    path.write_text(keys + "initial_angles = 0.3\ntip = 'pinned'\n", encoding="utf-8")
    load = ["--force", "0.2", "-0.1", "--json"]
    outputs = []
    for argv in ([*flags.split(), "--initial-angles", "0.3", "--tip", "pinned"], [str(path)]):
        assert main(["equilibrium", *argv, *load]) == 0
        data = json.loads(capsys.readouterr().out)
        assert data["status"] == 0 and data["stable"], data["message"]
        # joints 2 and 3 carry no torque, so the tip force passes through both: with the chain
        # bent it vanishes, the reaction takes the load and the chain stays at rest
        assert_allclose(data["joint_angles"], [0.3, 0.3, 0.3], rtol=0, atol=1e-13)
        assert_allclose(data["tip_force"], [0.0, 0.0], rtol=0, atol=1e-13)
        outputs.append({k: v for k, v in data.items() if k not in ("model", "chain")})
    assert outputs[0] == outputs[1]


@pytest.mark.parametrize(
    ("tip", "stiffness", "passive"),
    [("roller", "1 0 0 1", "2, 3"), ("pinned", "0 0 0 1", "1, 2, 3"), ("clamped", "0", "1, 2, 3, 4")],
)
def test_too_many_passive_joints_for_the_tip_give_one_line_naming_the_flag(
    capsys: pytest.CaptureFixture[str], tip: str, stiffness: str, passive: str
) -> None:
    argv = ["equilibrium", "--links", "4", "--stiffness", *stiffness.split(), "--tip", tip, "--moment", "0.1"]
    assert main(argv) == 2
    out, err = capsys.readouterr()
    shown = "0.0" if stiffness == "0" else str([float(v) for v in stiffness.split()])
    assert out == "" and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert f"--stiffness={shown}: joints {passive} are passive" in err and "mechanism" in err
    # one joint fewer is accepted: the count is the tip's own
    k = stiffness.replace("0", "1", 1).split() if stiffness != "0" else ["0", "--base-stiffness", "1"]
    bent = ["--initial-angles", "0.2"]
    assert (
        main(["equilibrium", "--links", "4", "--stiffness", *k, "--tip", tip, "--moment", "0.1", *bent]) == 0
    )
    capsys.readouterr()


def test_masses_in_the_file_without_gravity_name_the_key(tmp_path: Path) -> None:
    path = tmp_path / "m.toml"
    path.write_text("links = 3\nstiffness = 1\n[load]\nlink_mass = 0.5\n", encoding="utf-8")
    with pytest.raises(InputError, match="without gravity") as info:
        case_of([str(path)])
    assert info.value.argument == f"{path}: load.link_mass"
    assert case_of([str(path), "--gravity", "0", "-1"]).link_mass.tolist() == [0.5, 0.5, 0.5]


def test_commands_without_loads_refuse_a_loaded_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "loaded.toml"
    path.write_text(LOADED, encoding="utf-8")
    out = tmp_path / "plots"
    assert main(["plot", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "load" in err and "takes no loads" in err
    assert not out.exists()
    held = tmp_path / "held.toml"
    held.write_text("links = 3\nstiffness = 1\ntip = 'pinned'\n", encoding="utf-8")
    assert main(["plot", str(held), "--out", str(out)]) == 2
    assert "tip" in capsys.readouterr().err and not out.exists()


def test_load_flags_keep_the_documented_names() -> None:
    parser = OneLineParser(prog="test")
    add_chain_options(parser)
    add_load_arguments(parser)
    flags = set(parser._option_string_actions)
    expected = "--force --moment --gravity --link-mass --joint-mass --tip-mass --axial-stiffness --tip"
    assert set(expected.split()) | {"--roller-angle", "--at", "--tip-angle"} <= flags
    tip = parser._option_string_actions["--tip"]
    assert tip.choices is not None and set(tip.choices) == {"free", "roller", "pinned", "clamped"}


# --- stiffchain equilibrium -----------------------------------------------------------------

EQUILIBRIUM_KEYS = {
    "tip_position",
    "tip_angle",
    "joint_angles",
    "stability_index",
    "stable",
    "stiffness_matrix",
    "stiffness_matrix_3",
    "compliance_matrix",
    "residual",
    "status",
    "message",
    "load_factor",
    "tip_force",
    "principal_stiffness",
    "principal_directions",
}


def run_json(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, dict[str, Any]]:
    code = main([*argv, "--json"])
    captured = capsys.readouterr()
    return code, json.loads(captured.out)


def dense_compliance(lengths: np.ndarray, stiffness: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``J K^-1 J^T`` in relative joint angles, built densely (the independent check)."""
    theta = np.cumsum(q)
    de = lengths[:, None] * np.stack([-np.sin(theta), np.cos(theta)], axis=1)  # d(link vector)/d(theta_j)
    jac = np.cumsum(de[::-1], axis=0)[::-1].T  # dp/dq_i = sum_{j >= i} L_j e'(theta_j)
    return np.asarray(jac @ np.diag(1.0 / stiffness) @ jac.T)


@pytest.mark.parametrize(("c_length", "c_stiffness"), [(1.0, 1.0), (0.3, 500.0)])
def test_equilibrium_under_a_tip_moment_is_the_exact_discrete_arc(
    c_length: float, c_stiffness: float, capsys: pytest.CaptureFixture[str]
) -> None:
    """A moment m on a free chain bends joint i by m / k_i; the loaded stiffness is the elastic one
    (a moment does no work on a displacement of the tip), ``(J K^-1 J^T)^-1`` at the bent pose."""
    k = np.array([3.0, 2.0, 2.0, 1.5, 1.0]) * c_stiffness
    lengths = np.array([1.0, 0.8, 1.2, 1.0, 0.9]) * c_length
    m = 0.4 * c_stiffness
    argv = ["equilibrium", "--lengths", *map(str, lengths), "--stiffness", *map(str, k), "--tip", "free"]
    code, data = run_json([*argv, "--moment", str(m)], capsys)
    assert code == 0 and data["status"] == 0 and data["stable"] is True
    assert EQUILIBRIUM_KEYS <= set(data)
    q = m / k
    assert_allclose(data["joint_angles"], q, rtol=1e-12, atol=0)
    theta = np.cumsum(q)
    tip = (lengths[:, None] * np.stack([np.cos(theta), np.sin(theta)], axis=1)).sum(axis=0)
    assert_allclose(data["tip_position"], tip, rtol=1e-12, atol=1e-14 * c_length)
    assert data["tip_angle"] == pytest.approx(theta[-1], rel=1e-12)
    compliance = dense_compliance(lengths, k, q)
    assert_allclose(data["compliance_matrix"], compliance, rtol=1e-9, atol=1e-12 * np.abs(compliance).max())
    assert_allclose(data["stiffness_matrix"], np.linalg.inv(compliance), rtol=1e-8)
    weak = np.linalg.eigvalsh(np.linalg.inv(compliance))[0]
    assert data["principal_stiffness"][0] == pytest.approx(weak, rel=1e-8)
    # units: stiffness scales as k / L^2 (checked through the closed form at both scales)
    assert np.asarray(data["stiffness_matrix"]).max() * c_length**2 / c_stiffness == pytest.approx(
        np.linalg.inv(dense_compliance(lengths / c_length, k / c_stiffness, q)).max(), rel=1e-8
    )


def test_equilibrium_on_a_roller_matches_solve_equilibrium(capsys: pytest.CaptureFixture[str]) -> None:
    """The bent four-link chain on its roller under a dead axial force: the same state as the
    existing roller solver (an independent path: ramp and Newton with axial_force=)."""
    chain = load_model("paper-four-link-z").chain
    reference = solve_equilibrium(chain, axial_force=-0.3)
    code, data = run_json(["equilibrium", "paper-four-link-z", "--force", "-0.3", "0"], capsys)
    assert code == 0 and reference.status == 0
    assert_allclose(data["joint_angles"], reference.joint_angles, atol=1e-10)
    assert_allclose(data["tip_force"], [reference.fx, reference.fy], atol=1e-10)
    x0, y0 = unloaded_tip(chain)
    assert_allclose(data["tip_position"], [x0 - reference.dx, y0 + reference.dy], atol=1e-10)
    assert data["load_case"]["tip"] == "roller" and data["stable"] is True


def test_equilibrium_with_a_pinned_tip_matches_the_position_solver(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """A dead force on a pinned tip goes into the reaction: the state is the one the tip held at
    that point has (solve_equilibrium(tip=...)), and the total tip force is its force."""
    argv = "equilibrium --links 4 --stiffness 1 --initial-angles 0.2 -0.1 0.1 0 --tip pinned --at 3.6 0.4"
    code, data = run_json([*argv.split(), "--force", "0.5", "-0.2"], capsys)
    args = parse("--links 4 --stiffness 1 --initial-angles 0.2 -0.1 0.1 0".split())
    chain = chain_from_args(args)[1]
    reference = solve_equilibrium(chain, tip=(3.6, 0.4))
    assert code == 0 and reference.status == 0
    assert_allclose(data["tip_position"], [3.6, 0.4], atol=1e-12)
    assert_allclose(data["joint_angles"], reference.joint_angles, atol=1e-9)
    assert_allclose(data["tip_force"], [reference.fx, reference.fy], atol=1e-9)


def test_equilibrium_reads_the_model_files_loads(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "loaded.toml"
    path.write_text(LOADED, encoding="utf-8")
    code, from_file = run_json(["equilibrium", str(path)], capsys)
    flags = "--links 3 --stiffness 1 --initial-angles 0.1 -0.2 0.1 --force -0.5 0.2 --gravity 0 -1"
    code2, from_flags = run_json(
        ["equilibrium", *flags.split(), "--link-mass", "0.1", "--tip-mass", "0.3"], capsys
    )
    assert code == code2 == 0
    assert from_file["joint_angles"] == from_flags["joint_angles"]
    assert from_file["load_case"] == from_flags["load_case"]


def test_equilibrium_text_form(capsys: pytest.CaptureFixture[str]) -> None:
    assert main("equilibrium --links 5 --stiffness 2 --tip free --moment 0.1".split()) == 0
    out = capsys.readouterr().out
    for words in (
        "tip free; loads: moment 0.1",
        "joint angles     0.05 0.05 0.05 0.05 0.05",
        "stable           yes",
    ):
        assert words in out
    assert "stiffness matrix" in out and "principal stiffness" in out and out.rstrip().endswith("converged")


def test_an_uncertain_state_exits_1_with_its_message(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import stiffchain.cli.equilibrium as command
    from stiffchain.continuation.loaded import loaded_equilibrium as real

    def doubtful(chain: Any, case: Any, **kwargs: Any) -> Any:
        return replace(real(chain, case, **kwargs), status=Status.UNCERTAIN, message="a doubt")

    monkeypatch.setattr(command, "loaded_equilibrium", doubtful)
    argv = "equilibrium --links 3 --stiffness 1 --tip free --moment 0.1".split()
    assert main(argv) == 1
    assert "warning: a doubt" in capsys.readouterr().out
    code, data = run_json(argv, capsys)
    assert code == 1 and data["status"] == 1 and data["message"] == "a doubt"


# --- stiffchain curve --control force ----------------------------------------------------------


def test_force_controlled_curve_of_a_straight_cantilever(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Past its buckling force the straight cantilever follows the stable buckled branch; the
    critical load factor is the buckling force over the given force (the O(n) eigensolver)."""
    chain = Chain.uniform(5, stiffness=1.0, base_stiffness=2.0, tip="free")
    p_c = critical_force(chain)
    csv = tmp_path / "path.csv"
    argv = "curve --links 5 --stiffness 1 --base-stiffness 2 --tip free --force -0.1 0 --control force"
    code, data = run_json(
        [*argv.split(), "--load-max", str(20 * p_c), "--steps", "30", "--csv", str(csv)], capsys
    )
    assert code == 0 and data["status"] == 0 and data["control"] == "force"
    assert data["critical_load_factor"] == pytest.approx(p_c / 0.1, rel=1e-8)
    assert data["critical_kind"] == "bifurcation"
    assert [e["kind"] for e in data["events"]][:1] == ["bifurcation"]
    points = data["points"]
    assert points[0]["load_factor"] == 0.0 and points[-1]["load_factor"] == pytest.approx(20 * p_c)
    assert all(
        {"load_factor", "tip_position", "tip_angle", "stability_index", "stiffness_matrix"} <= set(p)
        for p in points
    )
    end = points[-1]
    assert end["stable"] and abs(end["tip_position"][1]) > 0.5  # buckled, not the unstable straight state
    rows = csv.read_text().splitlines()
    assert rows[0].startswith("branch,load_factor,x,y,tip_angle,fx,fy,index,stable,k_xx,k_xy,k_yy")
    assert len(rows) == len(points) + 1


def test_force_controlled_curve_table_and_branches(capsys: pytest.CaptureFixture[str]) -> None:
    argv = "curve --links 4 --stiffness 1 --base-stiffness 2 --tip free --force -1 0 --control force"
    assert main([*argv.split(), "--load-max", "0.3", "--steps", "10", "--branches"]) == 0
    out = capsys.readouterr().out
    assert "critical load factor: 0.15224" in out and "bifurcation" in out and "side 1:" in out


# --- bad input: one line naming the argument, exit code 2, nothing written -----------------------


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        ("equilibrium --links 3 --stiffness 1 --base-stiffness 0 --tip free --moment 1", "--base-stiffness"),
        ("equilibrium paper-two-link --tip free --moment 1", "--tip"),
        ("equilibrium --links 3 --stiffness 1 --tip pinned --at 3 3 --moment 1", "--at"),
        ("equilibrium --links 3 --stiffness 1 --link-mass 1", "--link-mass"),
        ("equilibrium --links 3 --stiffness 1 --gravity 0 -9.8", "--gravity"),
        ("equilibrium --links 3 --stiffness 1 --gravity 0 -9.8 --joint-mass -1", "--joint-mass"),
        ("equilibrium --links 3 --stiffness 1 --gravity 0 -9.8 --link-mass 1 1", "--link-mass"),
        ("equilibrium --links 3 --stiffness 1", "loads"),
        ("equilibrium --links 3 --stiffness 1 --moment 1 --steps 0", "--steps"),
        ("curve --links 3 --stiffness 1 --moment 1 --control force --load-max 0", "--load-max"),
        ("curve --links 3 --stiffness 1 --moment 1 --control force --dx-max 0.5", "--dx-max"),
        ("curve --links 3 --stiffness 1 --moment 1 --control force --path global", "--path"),
        ("curve --links 3 --stiffness 1 --moment 1 --dx-max 0.5", "--moment"),
        ("curve --links 3 --stiffness 1 --tip pinned --dx-max 0.5", "--tip"),
        ("curve --links 3 --stiffness 1 --load-max 2", "--load-max"),
        ("curve --links 3 --stiffness 1 --tip free --point 1 1 --moment 1 --control force", "--point"),
    ],
)
def test_bad_load_input_is_one_line_exit_2_nothing_written(
    argv: str, flag: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out.csv"
    extra = ["--csv", str(out)] if argv.startswith("curve") else []
    assert main([*argv.split(), *extra]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith(f"stiffchain {argv.split()[0]}: error: {flag}"), err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_a_loaded_file_is_refused_by_displacement_control(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "loaded.toml"
    path.write_text(LOADED, encoding="utf-8")
    out = tmp_path / "out.csv"
    assert main(["curve", str(path), "--csv", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{path}: load" in err and "--control force" in err and not out.exists()


HELD = "links = 3\nstiffness = 1.0\ninitial_angles = 0.1\ntip = 'pinned'\n"


@pytest.mark.parametrize(
    ("extra", "expected"),
    [
        (["--moment", "1"], "--moment=1.0: goes with --control force (a load-controlled path)"),
        (["--load-max", "0"], "--load-max=0.0: goes with --control force (a load-controlled path)"),
        (["--steps", "0"], "--steps=0: goes with --control force (a load-controlled path)"),
        (["--axial-stiffness", "5"], "--axial-stiffness=[5.0]: goes with --control force"),
        (
            ["--tip", "clamped"],
            "--tip='clamped': a held tip goes with --control force (a load-controlled path)",
        ),
        (
            ["FILE:held"],
            "held.toml: tip='pinned': a held tip goes with --control force (a load-controlled path); "
            "or give --tip roller",
        ),
        (
            ["FILE:loaded"],
            "loaded.toml: load: the [load] table (force, gravity, link_mass, tip_mass) goes "
            "with --control force (a load-controlled path); stiffchain COMMAND without it takes no loads",
        ),
    ],
)
def test_displacement_control_refuses_loads_alike_in_curve_plot_and_explore(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], expected: str
) -> None:
    (tmp_path / "held.toml").write_text(HELD, encoding="utf-8")
    (tmp_path / "loaded.toml").write_text(LOADED, encoding="utf-8")
    chain = ["--links", "3", "--stiffness", "1"]
    argv = [str(tmp_path / f"{extra[0][5:]}.toml")] if extra[0].startswith("FILE:") else [*chain, *extra]
    out = tmp_path / "out"
    for command, target in (
        ("curve", ["--csv", f"{out}.csv"]),
        ("plot", ["--out", str(out)]),
        ("explore", ["--out", f"{out}.html"]),
    ):
        assert main([command, *argv, *target]) == 2
        stdout, err = capsys.readouterr()
        assert stdout == "" and len(err.strip().splitlines()) == 1, err
        assert expected.replace("COMMAND", command) in err, err
        assert list(tmp_path.glob("out*")) == []


# --- plot: compliance ellipses ---------------------------------------------------------------


def test_compliance_ellipse_semi_axes_are_the_roots_of_the_principal_compliances() -> None:
    rng = np.random.default_rng(5)
    a = rng.normal(size=(2, 2))
    c = a @ a.T + 0.1 * np.eye(2)
    outline = compliance_ellipse(c, points=2001)
    radii = np.hypot(outline[:, 0], outline[:, 1])
    values = np.linalg.eigvalsh(c)
    assert radii.max() == pytest.approx(np.sqrt(values[1]), rel=1e-5)
    assert radii.min() == pytest.approx(np.sqrt(values[0]), rel=1e-5)
    quadratic = np.einsum("ij,jk,ik->i", outline, np.linalg.inv(c), outline)
    assert_allclose(quadratic, 1.0, rtol=1e-12)  # every point on d^T K d = 1


def test_plot_draws_compliance_ellipses_along_a_load_path(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "plots"
    argv = "plot --links 4 --stiffness 1 --base-stiffness 2 --tip free --force -0.1 -0.05 --control force"
    assert main([*argv.split(), "--steps", "20", "--out", str(out)]) == 0
    assert [p.name for p in out.iterdir()] == ["chain-of-4-links-compliance.png"]
    assert "compliance ellipses only" in capsys.readouterr().err
    assert main([*argv.split(), "--dx-max", "0.5", "--out", str(tmp_path / "none")]) == 2
    assert not (tmp_path / "none").exists()


def test_the_readmes_load_commands_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The commands of the docs' page "Loads, tip conditions and loaded stiffness" exit 0."""
    import re
    import shlex

    section = (Path(__file__).resolve().parents[1] / "docs" / "guide" / "loads.md").read_text(
        encoding="utf-8"
    )
    block = re.search(r"```sh\n(.*?)```", section, re.S)
    assert block is not None
    commands = [line for line in block.group(1).replace("\\\n", " ").splitlines() if line.strip()]
    assert len(commands) == 4
    monkeypatch.chdir(tmp_path)
    for command in commands:
        argv = shlex.split(command, comments=True)
        assert argv[0] == "stiffchain"
        assert main(argv[1:]) == 0, command
    assert (tmp_path / "plots" / "chain-of-8-links-compliance.png").is_file()


def test_ellipses_share_one_scale_set_by_the_median_and_huge_ones_are_cut() -> None:
    import matplotlib.pyplot as plt

    from stiffchain.plotting import ELLIPSE_CLIP, ELLIPSE_SIZE, plot_compliance_ellipses

    tips = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]]
    compliances = [np.diag([1.0, 0.25]), np.diag([4.0, 1.0]), np.diag([1.0, 1.0]), np.diag([1e6, 1.0])]
    ax = plot_compliance_ellipses(tips, compliances, [True, True, False, True])
    try:
        median = np.median([1.0, 2.0, 1.0, 1e3])  # the longest semi-axes, sqrt of the compliances
        assert ax.compliance_scale == pytest.approx(ELLIPSE_SIZE * 3.0 / median)
        drawn = [line for line in ax.lines if len(line.get_xdata()) > 10]
        widths = [np.ptp(line.get_xdata()) / 2 for line in drawn]
        assert widths[1] == pytest.approx(2.0 * ax.compliance_scale, rel=1e-3)  # true size, same scale
        assert widths[3] == pytest.approx(ELLIPSE_CLIP * median * ax.compliance_scale, rel=1e-3)
        assert drawn[3].get_linestyle() == ":" and drawn[2].get_linestyle() == "--"  # cut; unstable
    finally:
        plt.close(ax.figure)
