"""``stiffchain reproduce``: closed forms, the paper's numbers, the report, atomic output; the plot CLI."""

from __future__ import annotations

import ast
import csv
import math
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from matplotlib.figure import Figure
from numpy.testing import assert_allclose

import stiffchain
import stiffchain.paper.runner as reproduce_module
from stiffchain import Chain, InputError, buckling, load_model
from stiffchain.cli import main
from stiffchain.continuation import buckled_branches
from stiffchain.model.kinematics import tip_jacobian, tip_position
from stiffchain.paper.branches import continued_branches, merge_mirror_pairs
from stiffchain.paper.report import (
    PAPER,
    TABLE3_SIGNS,
    classified,
    compare,
    constrained_index,
    paper_shape_name,
    reduced_energy,
    three_link_u_branch,
    two_link_branch,
    two_link_energy,
)
from stiffchain.paper.runner import EXPLORED_MODELS, MARKER, STEPS, Step, reproduce
from stiffchain.plotting import plot_force_deflection
from stiffchain.results import Branch

# --- closed forms -----------------------------------------------------------------------


@pytest.mark.parametrize("alpha", [0.0, math.pi / 6])
@pytest.mark.parametrize(("length", "k"), [(1.0, 1.0), (0.5, 3.0)])
def test_two_link_eq1_is_an_equilibrium_and_virtual_work_holds(alpha: float, length: float, k: float) -> None:
    q = np.linspace(0.05, 1.5, 9)
    branch = two_link_branch(alpha, q, length=length, stiffness=k)
    for p in branch.points:
        assert p.residual < 1e-12
        assert_allclose(p.fy, 0.0, atol=1e-14)
    # dE/dDelta = F along the curve (E = 2 k q^2), by central differences
    h = 1e-6
    energy: Callable[[float], float] = lambda a: 2 * k * a**2  # noqa: E731
    delta: Callable[[float], float] = lambda a: 2 * length * (math.cos(alpha) - math.cos(alpha + a))  # noqa: E731
    for a, p in zip(q, branch.points, strict=True):
        slope = (energy(a + h) - energy(a - h)) / (delta(a + h) - delta(a - h))
        assert_allclose(-p.fx, slope, rtol=1e-7)
        assert_allclose(p.dx, delta(a), rtol=1e-12)


@pytest.mark.parametrize("alpha", [0.0, math.pi / 6])
def test_two_link_stability_is_the_sign_of_v_second_derivative(alpha: float) -> None:
    """Under a dead load the constrained Hessian is V''(q) of eq. 3 up to a positive factor."""
    chain = Chain([1.0, 1.0], [0.0, 1.0], [alpha, -2 * alpha])
    for force in (0.5, 1.9, 2.1, 4.0):
        for a in (0.0, 0.3) if alpha == 0.0 else (0.3,):
            q = np.array([alpha + a, -2 * (alpha + a)])
            if a == 0.0 or alpha != 0.0:
                index, _ = classified(chain, q, np.array([-force, 0.0]), "roller")
                second = 4.0 - 2.0 * force * math.cos(alpha + a)  # V''(q) with k = L = 1
                assert index == (1 if second < 0 else 0)


def test_straight_two_link_critical_force_eq2() -> None:
    chain = Chain([1.0, 1.0], [0.0, 1.0])
    assert classified(chain, np.zeros(2), np.array([-1.999, 0.0]), "roller")[0] == 0
    assert classified(chain, np.zeros(2), np.array([-2.001, 0.0]), "roller")[0] == 1
    assert_allclose(-two_link_branch(0.0, [1e-5]).points[0].fx, 2.0, rtol=1e-9)


def test_three_link_exact_u_branch() -> None:
    branch = three_link_u_branch(np.linspace(1e-4, 2.0, 25))
    chain = branch.points[0].chain
    for p in branch.points:
        assert p.residual < 1e-12
        phi = p.joint_angles[0]
        assert_allclose(p.dx, 2 * (1 - math.cos(phi)), rtol=1e-12)
        # grad E = J^T F
        grad = chain.joint_stiffness * p.joint_angles
        assert_allclose(tip_jacobian(chain.link_lengths, p.joint_angles).T @ p.force, grad, atol=1e-12)
        assert p.stable
    assert_allclose(-branch.points[0].fx, 1.0, rtol=1e-8)  # eq. 16


def test_constrained_index_position_and_bad_loading() -> None:
    chain = Chain([1.0, 1.0], [0.0, 1.0])
    with pytest.warns(DeprecationWarning, match="constrained_index"):
        assert constrained_index(chain, [0.1, -0.2], [-2.0, 0.0], "position") == (0, math.inf)
    with pytest.warns(DeprecationWarning), pytest.raises(InputError, match="loading"):
        constrained_index(chain, [0.1, -0.2], [-2.0, 0.0], "fixed")  # type: ignore[arg-type]


def test_reduced_energy_matches_direct_energy() -> None:
    chain = load_model("paper-three-link-z").chain
    phi = np.linspace(-0.8, 0.8, 17)
    energy = reduced_energy(chain, 0.3, 0.0, phi[:, None])
    x0, y0 = tip_position(chain.link_lengths, chain.initial_angles)
    # rebuild each configuration independently and evaluate E and the tip
    for row, sign in enumerate((1.0, -1.0)):
        for j, p in enumerate(phi):
            if np.isnan(energy[row, j]):
                continue
            base = np.array([math.cos(p), math.sin(p)])
            rel = np.array([x0 - 0.3, y0]) - base
            c3 = (rel @ rel - 2.0) / 2.0
            q3 = sign * math.acos(c3)
            theta2 = math.atan2(rel[1], rel[0]) - math.atan2(math.sin(q3), 1 + math.cos(q3))
            q = np.array([p, theta2 - p, q3])
            assert_allclose(tip_position(chain.link_lengths, q), [x0 - 0.3, y0], atol=1e-12)
            turn = (q - chain.initial_angles + math.pi) % (2 * math.pi) - math.pi
            assert_allclose(energy[row, j], 0.5 * chain.joint_stiffness @ turn**2, rtol=1e-12)
    with pytest.raises(InputError, match="leading"):
        reduced_energy(chain, 0.3, 0.0, np.zeros((3, 2)))


def test_two_link_energy_eq3() -> None:
    delta, v = two_link_energy(0.2, 1.5, [0.3])
    assert_allclose(delta, 2 * (math.cos(0.2) - math.cos(0.5)), rtol=1e-14)
    assert_allclose(v, 2 * 0.09 - 1.5 * delta, rtol=1e-14)


@pytest.mark.parametrize(
    ("key", "value", "agree"),
    [
        ("table3_force_U", 0.92404, True),
        ("table3_force_U", 0.92406, False),
        ("table2_lambda_1", -1.08222, True),
        ("three_link_u", 1.0 + 1e-12, True),
        ("three_link_u", 1.0001, False),
        ("table3_stable_U", "stable", True),
        ("table3_stable_U", "unstable", False),
    ],
)
def test_compare_rounds_to_the_printed_digits(key: str, value: float | str, agree: bool) -> None:
    assert compare("x", key, value).agree is agree
    assert compare("x", key, None).agree is None


# --- the report -------------------------------------------------------------------------

FAST = ("fig02", "fig09", "table1", "table2", "table3")


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


# the tests that read the one full report share a pytest-xdist group: they run in one worker,
# so the report is built once (each worker builds its own copy of a module fixture); the report
# takes about 20 s of CPU, so they are in the slow run (CI also runs `stiffchain reproduce`
# itself, and tests/test_report_figures runs every kind of step in the default run)
FULL_REPORT = pytest.mark.xdist_group("full_report")


@pytest.fixture(scope="module")
def full_report(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, object, list[str]]:
    out = tmp_path_factory.mktemp("full") / "report"
    lines: list[str] = []
    result = reproduce(out, progress=lines.append)
    return out, result, lines


@pytest.mark.slow
@FULL_REPORT
def test_reproduce_everything(full_report: tuple[Path, object, list[str]]) -> None:
    out, result, lines = full_report
    assert (out / "report.html").is_file() and (out / MARKER).is_file()
    figures = result.figures  # type: ignore[attr-defined]
    assert [f.key for f in figures] == [s.key for s in STEPS]
    assert not result.failed, [(f.key, f.reason) for f in result.failed]  # type: ignore[attr-defined]
    assert result.success and result.message == f"{len(STEPS)} steps written"  # type: ignore[attr-defined]
    for f in figures:
        assert f.status == "ok" and not f.reason, (f.key, f.reason)
        for name in (*f.images, *f.data):
            assert (out / name).is_file()
    assert len(lines) == 2 * len(STEPS)
    html = (out / "report.html").read_text(encoding="utf-8")
    assert html.count("data:image/png;base64,") == sum(len(f.images) for f in figures)
    assert "3.5199" in html and "misprint" in html
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]  # no build folder left
    assert result.seconds > 0  # type: ignore[attr-defined]  # timing is measured, not tested


@pytest.mark.slow
@FULL_REPORT
def test_report_links_an_explorer_per_main_chain(full_report: tuple[Path, object, list[str]]) -> None:
    out, _, _ = full_report
    html = (out / "report.html").read_text(encoding="utf-8")
    for name in EXPLORED_MODELS:
        page = out / f"explorer-{name}.html"
        assert f"<a href='explorer-{name}.html'>" in html and page.is_file()
        assert 'id="stiffchain-explorer"' in page.read_text(encoding="utf-8")


@pytest.mark.slow
@FULL_REPORT
def test_report_numbers_equal_the_api(full_report: tuple[Path, object, list[str]]) -> None:
    out, _, _ = full_report
    rows = {(r["figure"], r["quantity"]): r for r in _rows(out / "comparisons.csv")}
    result = buckling(load_model("paper-four-link").chain)
    for mode in result.modes:
        row = rows[("table3", f"{mode.shape}: axial force F_x L/k")]
        assert float(row["computed"]) == mode.load
        assert float(row["paper"]) == PAPER[f"table3_force_{mode.shape}"].value
    dense = buckling(load_model("paper-four-link").chain, method="dense")
    for i, mode in enumerate(dense.modes, 1):
        assert float(rows[("table2", f"eigenvalue #{i} (dense, B^-1 A)")]["computed"]) == -1.0 / mode.load
        assert rows[("table2", f"eigenvalue #{i} (dense, B^-1 A)")]["agree"] == "true"
    assert rows[("table3", "Z: axial force F_x L/k")]["agree"] == "false"  # the misprint
    three = buckling(load_model("paper-three-link").chain)
    row = rows[("fig05", "U critical force F^U L/k (buckling analysis)")]
    assert float(row["computed"]) == three.modes[0].load
    table = _rows(out / "table3.csv")
    assert [r["shape"] for r in table] == ["U", "ZU", "Z"]
    assert [r["sign_pattern"] for r in table] == ["+---", "+--+", "+-+-"]  # Table 3, case 2


def test_reproduce_replaces_a_previous_report(tmp_path: Path) -> None:
    out = tmp_path / "rep"
    steps = [s for s in STEPS if s.key in ("table2",)]
    reproduce(out, steps=steps)
    (out / "stale.txt").write_text("old")
    reproduce(out, steps=[s for s in STEPS if s.key == "table3"])
    assert not (out / "stale.txt").exists() and (out / "table3.png").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]


def _boom(rec: object) -> None:
    raise KeyboardInterrupt


def test_interrupted_run_leaves_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "rep"
    steps = [s for s in STEPS if s.key == "table2"] + [Step("boom", "interrupted", _boom)]
    with pytest.raises(KeyboardInterrupt):
        reproduce(out, steps=steps)
    assert list(tmp_path.iterdir()) == []
    # with a previous complete report, the interruption leaves it untouched
    reproduce(out, steps=steps[:1])
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    monkeypatch.setattr(reproduce_module, "write_html", lambda *a, **k: _boom(None))
    with pytest.raises(KeyboardInterrupt):
        reproduce(out, steps=[s for s in STEPS if s.key == "table3"])
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]


def test_failing_step_is_reported_not_hidden(tmp_path: Path) -> None:
    def broken(rec: object) -> None:
        raise RuntimeError("solver exploded")

    result = reproduce(tmp_path / "rep", steps=[Step("bad", "Broken step", broken)], partial=True)
    (figure,) = result.figures
    assert figure.status == "failed" and "solver exploded" in figure.reason
    assert not result.success and result.message == "failed: bad" and len(repr(result)) < 200
    assert "solver exploded" in (tmp_path / "rep" / "report.html").read_text(encoding="utf-8")


def test_reproduce_refuses_a_foreign_folder(tmp_path: Path) -> None:
    (tmp_path / "mine.txt").write_text("precious")
    with pytest.raises(InputError, match="not a stiffchain report"):
        reproduce(tmp_path, steps=STEPS[:1])
    assert (tmp_path / "mine.txt").read_text() == "precious"


# --- command line -----------------------------------------------------------------------


def test_reproduce_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cli"
    assert main(["reproduce", "--out", str(out), "--only", "table3"]) == 0
    captured = capsys.readouterr()
    assert captured.out.strip() == str((out / "report.html").absolute())
    assert "Table 3" in captured.err and "[1/1]" in captured.err
    assert main(["reproduce", "--out", str(out), "--only", "nonsense"]) == 2


def test_plot_cli_writes_images(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "plots"
    assert main(["plot", "paper-four-link", "--out", str(out), "--dx-max", "0.4", "--points", "5"]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert "paper-four-link-modes.png" in names
    assert "paper-four-link-force-deflection.png" in names
    printed = capsys.readouterr().out.split()
    assert sorted(Path(p).name for p in printed) == names


@pytest.mark.parametrize(
    "argv",
    [
        ["plot", "no-such-model"],
        ["plot", "paper-two-link", "--dx-max", "5"],
        ["plot", "paper-two-link", "--dx-max", "nan"],
        ["plot", "--links", "3"],
        ["plot", "paper-two-link", "--points", "1"],
        ["plot", "paper-two-link", "--lengths", "1", "1", "--stiffness", "1"],
    ],
)
def test_plot_cli_bad_input(argv: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "plots"
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "error" in err
    assert list(tmp_path.iterdir()) == []


# --- shape names, Fig. 7 by continuation, the paper's names in the report --------------


@pytest.mark.parametrize(
    ("pattern", "name"),
    [
        ("+--", "U+"),
        ("-++", "U-"),
        ("+-+", "Z+"),
        ("-+-", "Z-"),  # Fig. 7-9 (three links)
        ("-+++", "U-"),
        ("+-+-", "Z+"),
        ("-++-", "ZU-"),
        ("+--+", "ZU+"),  # Table 3 (four links)
        ("+-", "U+"),  # the two-link chain
        ("++-", "++-"),
        ("-+--", "-+--"),
        ("0+-", "0+-"),
        ("", ""),  # no name: returned as given
    ],
)
def test_paper_shape_name(pattern: str, name: str) -> None:
    assert paper_shape_name(pattern) == name


def test_table3_signs_are_the_buckling_modes() -> None:
    for mode in buckling(load_model("paper-four-link").chain).modes:
        signs = "".join("+" if q > 0 else "-" for q in mode.joint_angles)
        turned = signs if signs[0] == "-" else signs.translate(str.maketrans("+-", "-+"))
        assert TABLE3_SIGNS[mode.shape] == turned
        assert paper_shape_name(turned) == mode.shape + "-"


@pytest.fixture(scope="module")
def fig7_branches() -> list[object]:
    return list(continued_branches(load_model("paper-three-link-u").chain, 0.0, 1.2))


def test_fig7_has_the_four_branches_of_the_paper(fig7_branches: list[object]) -> None:
    branches = [b for b in fig7_branches if isinstance(b, Branch)]
    assert [b.label for b in branches] == ["U+", "U-", "Z+", "Z-"]
    for b in branches:
        assert b.status == 0 and b.max_residual < 1e-8
        dx = b.array("dx")
        assert dx[0] == pytest.approx(0.0, abs=1e-9) and dx[-1] == pytest.approx(1.2, abs=1e-9)
        assert np.all(np.diff(dx) > 0)  # one point per shortening: a curve, not a spliced set
        steps = np.max(np.abs(np.diff([p.joint_angles for p in b.points], axis=0)), axis=1)
        assert steps.max() < 0.2  # continuous in the joint angles
        patterns = {"".join("+" if q > 0 else "-" for q in p.joint_angles) for p in b.points[1:]}
        assert {paper_shape_name(p) for p in patterns} == {b.label}  # the name holds all along
        # U+ and U- are minima of E with the tip held (stable), Z+ and Z- saddles
        assert all(p.stable for p in b.points) == b.label.startswith("U")
        assert not any(p.stable for p in b.points) == b.label.startswith("Z")
    # U+ is the one observed: the least energy and the least force at every shortening
    grid = np.linspace(0.05, 1.15, 12)
    energy = {
        b.label: np.interp(grid, b.array("dx"), [p.chain.strain_energy(p.joint_angles) for p in b.points])
        for b in branches
    }
    force = {b.label: np.interp(grid, b.array("dx"), -b.array("fx")) for b in branches}
    for other in ("U-", "Z+", "Z-"):
        assert np.all(energy["U+"] < energy[other]) and np.all(force["U+"] < force[other])
    # the unloaded chain sits on U+ (our q0 = the paper's negative (alpha1, alpha2))
    assert_allclose(
        branches[0].points[0].joint_angles, load_model("paper-three-link-u").chain.initial_angles, atol=1e-9
    )


def test_fig7_figure_draws_four_named_curves(tmp_path: Path) -> None:
    branches = continued_branches(load_model("paper-three-link-u").chain, 0.0, 0.6)
    ax = Figure().add_subplot()
    plot_force_deflection(branches, ax=ax)
    box = ax.get_legend()
    assert box is not None
    legend = [t.get_text() for t in box.get_texts()]
    assert [t for t in legend if t[0] in "UZ"] == ["U+", "U-", "Z+", "Z-"]
    assert {"stable (solid)", "unstable (dashed)"} <= set(legend)
    assert not ax.texts  # names in the legend, none written over the curves


@pytest.mark.slow
@FULL_REPORT
def test_report_gives_the_paper_shape_names(full_report: tuple[Path, object, list[str]]) -> None:
    out, _, _ = full_report
    rows = {(r["figure"], r["quantity"]): r for r in _rows(out / "comparisons.csv")}
    row = rows[("fig07", "equilibrium branches (continuation from each equilibrium at δx = 0)")]
    assert row["computed"] == "U+, U-, Z+, Z-" and row["agree"] == "true"
    least = rows[("fig07", "branch of least energy at every shortening (the one observed)")]
    assert least["computed"] == "U+" and least["agree"] == "true"
    # the bent four-link Z chain keeps the Z signs while its geometric label turns to U
    row = rows[("fig14", "signs of q along the path (the paper's shape)")]
    assert row["computed"] == "-+-+ (Z-)" and row["agree"] == "true" and "Z -> U" in row["note"]
    row = rows[("fig13", "shape of the stable point on the loading path, by the signs of q")]
    assert row["computed"] == "Z- (-+-+)" and row["agree"] == "true"
    for shape, signs in TABLE3_SIGNS.items():
        assert rows[("table3", f"{shape}: signs of q (case q1 < 0)")]["computed"] == signs
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "why the paper calls the stable state" in html.lower()
    fig7 = _rows(out / "fig07.csv")
    assert sorted({r["branch"] for r in fig7}) == ["U+", "U-", "Z+", "Z-"]


def test_no_private_imports_across_modules() -> None:
    """The report's modules and the plot/reproduce commands use only public names of each other."""
    root = Path(stiffchain.__file__).parent
    for name in (
        "paper/runner.py",
        "paper/recorder.py",
        "paper/branches.py",
        "paper/figures.py",
        "paper/tables.py",
        "paper/report.py",
        "plotting.py",
        "cli/plot.py",
        "cli/reproduce.py",
    ):
        tree = ast.parse((root / name).read_text(encoding="utf-8"))
        private = [
            (node.module, alias.name)
            for node in ast.walk(tree)
            if isinstance(node, ast.ImportFrom)
            and (node.level > 0 or (node.module or "").startswith("stiffchain"))
            for alias in node.names
            if alias.name.startswith("_") and not alias.name.endswith("__")
        ]
        assert private == [], (name, private)


def test_mirror_pairs_share_one_name() -> None:
    branches = buckled_branches(load_model("paper-three-link").chain, dx_max=0.5, steps=20)
    assert [b.label for b in branches] == ["U+", "U-", "Z+", "Z-"]
    assert [b.label for b in merge_mirror_pairs(branches)] == ["U±", "U±", "Z±", "Z±"]
    # same names, different curves: left alone
    mixed = [branches[0], replace(branches[3], label="U-")]
    assert [b.label for b in merge_mirror_pairs(mixed)] == ["U+", "U-"]


def test_report_folder_gets_the_usual_mode(tmp_path: Path) -> None:
    """The folder is built by mkdtemp (private); the finished report must be readable by others."""
    import os

    mask = os.umask(0o022)
    try:
        reproduce(tmp_path / "r", steps=[s for s in STEPS if s.key == "table2"])
    finally:
        os.umask(mask)
    assert (tmp_path / "r").stat().st_mode & 0o777 == 0o755
