"""What a new user sees: the report's figures and notes say what the data show, results print short.

The figure tests run the report's steps with a recorder that keeps each matplotlib
figure, then inspect titles, captions, axis limits and the drawn lines against the
numbers the solvers return (or an independent computation of them).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

from stiffchain import Chain, buckling, load_model
from stiffchain.cli import main
from stiffchain.continuation import trace_path
from stiffchain.continuation.followed_curve import curve, default_dx_max
from stiffchain.critical.sensitivity import force_sensitivities
from stiffchain.paper.figures import quasi_buckling_note, reach_limits, stiffness_drop
from stiffchain.paper.recorder import Recorder
from stiffchain.paper.report import Comparison, FigureReport, comparison_summary, reduced_energy, write_html
from stiffchain.paper.runner import STEPS, Step, reproduce
from stiffchain.plotting import chain_units, plot_energy_map, plot_mode_shapes, reachable_extent
from stiffchain.results import Branch, Equilibrium, Event
from stiffchain.search import all_equilibria
from stiffchain.search.energy_map import energy_map
from stiffchain.search.paths import hysteresis

# every kind of figure once (the slow run takes every step)
FAST = ("fig03", "fig09", "fig11", "fig12", "fig14", "fig15", "table1", "table3")


class KeepingRecorder(Recorder):
    """A recorder that keeps every figure for inspection instead of saving it (saving is slow)."""

    def __init__(self, folder: Path, key: str, cache: dict[str, Any]) -> None:
        super().__init__(folder, key, cache)
        self.kept: dict[str, Any] = {}

    def figure(self, fig: Any, suffix: str = "") -> str:
        name = f"{self.key}{suffix}.png"
        fig.draw_without_rendering()  # lays the figure out as saving would
        self.kept[name] = fig
        self.images.append(name)
        return name


def _run(keys: tuple[str, ...], folder: Path) -> dict[str, KeepingRecorder]:
    """The steps of ``keys`` that run through (a failing one is reported by its own test)."""
    cache: dict[str, Any] = {}
    out = {}
    for step in STEPS:
        if step.key in keys:
            rec = KeepingRecorder(folder, step.key, cache)
            try:
                step.run(rec)
            except Exception as exc:  # kept for test_the_steps_run
                FAILED[step.key] = f"{type(exc).__name__}: {exc}"
                continue
            out[step.key] = rec
    return out


FAILED: dict[str, str] = {}

# every test here reads the module fixture ``steps``: one pytest-xdist worker runs them all, so
# the steps run once
pytestmark = pytest.mark.xdist_group("report_figures")


@pytest.fixture(scope="module", params=["fast", pytest.param("all", marks=pytest.mark.slow)])
def steps(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> dict[str, KeepingRecorder]:
    keys = FAST if request.param == "fast" else tuple(s.key for s in STEPS)
    FAILED.clear()
    ran = _run(keys, tmp_path_factory.mktemp("steps"))
    ran["failed"] = dict(FAILED)  # type: ignore[assignment]
    ran["keys"] = keys  # type: ignore[assignment]
    return ran


def test_the_steps_run(steps: dict[str, Any]) -> None:
    assert not steps["failed"]
    assert set(steps) - {"failed", "keys"} == set(steps["keys"])


def _figures(steps: dict[str, KeepingRecorder]) -> list[tuple[str, Any]]:
    return [
        (name, fig)
        for rec in steps.values()
        if isinstance(rec, KeepingRecorder)
        for name, fig in rec.kept.items()
    ]


def _panels(fig: Any) -> list[Any]:
    """The data axes of a figure (colour bars and twin axes left out)."""
    return [ax for ax in fig.axes if ax.get_label() != "<colorbar>" and ax.get_title()]


# --- titles, captions, units ------------------------------------------------------------------


def test_titles_fit_their_panels_on_one_line(steps: dict[str, KeepingRecorder]) -> None:
    for name, fig in _figures(steps):
        for ax in _panels(fig):
            title = ax.title
            assert "\n" not in title.get_text(), (name, title.get_text())
            width = title.get_window_extent().width
            assert width <= 1.02 * ax.get_window_extent().width, (name, title.get_text())


def test_every_figure_says_what_its_units_are(steps: dict[str, KeepingRecorder]) -> None:
    for name, fig in _figures(steps):
        caption = fig._supxlabel.get_text() if fig._supxlabel is not None else ""
        assert "units:" in caption and "L = " in caption and "k = " in caption, (name, caption)


def test_force_symbol_of_a_title_is_the_one_its_axis_plots(steps: dict[str, KeepingRecorder]) -> None:
    checked = 0
    for name, fig in _figures(steps):
        for ax in _panels(fig):
            found = re.search(r"-?[fF]_[xy]", ax.get_title())
            if found is None or "stiffness" in ax.get_ylabel():
                continue
            label = ax.get_ylabel().replace("$", "")
            assert found.group(0) in label, (name, ax.get_title(), ax.get_ylabel())
            checked += 1
    assert checked >= 5  # Fig. 3 (a), 12 and 14 (a, b)


def test_mode_shapes_use_the_units_of_the_other_plots_of_the_chain() -> None:
    from matplotlib.figure import Figure

    for chain in (
        Chain.uniform(50, length=0.02, stiffness=50.0, base_stiffness=0.0),
        Chain([1.0, 1.0, 1.0], [0.0, 2.0, 1.0]),
    ):
        result = buckling(chain, modes=2)
        units = chain_units(chain)
        ax = plot_mode_shapes(result, ax=Figure().add_subplot())
        texts = [t.get_text() for t in ax.texts]
        for mode, text in zip(result.modes, texts, strict=True):
            assert f"P = {mode.load / units.force:.4f} ${units.force_symbol}$" in text
        assert units.length_symbol in ax.get_xlabel()


# --- Fig. 14 and 12: the note says what the numbers show ------------------------------------


def _path(steps: dict[str, KeepingRecorder], model: str) -> Branch:
    """The path the report drew for ``model`` (the steps' cache), else traced here."""
    cache = steps["fig14"].cache
    found: Branch = cache.get(f"trace:{model}") or trace_path(load_model(model).chain, dx_max=1.2)
    return found


def test_tangent_stiffness_is_the_slope_of_the_compression(steps: dict[str, KeepingRecorder]) -> None:
    """The quantity the Fig. 12/14 stiffness panels plot, checked by differences of the path."""
    path = _path(steps, "paper-four-link-z")
    dx, force, kt = path.array("dx"), -path.array("fx"), path.array("tangent_stiffness")
    slope = np.gradient(force, dx)
    smooth = np.abs(np.gradient(slope, dx)) < 5.0  # away from the steep knee, where differences are coarse
    assert smooth.sum() > 30
    np.testing.assert_allclose(slope[smooth][1:-1], kt[smooth][1:-1], rtol=0.03)


def test_fig14_note_matches_the_data(steps: dict[str, KeepingRecorder]) -> None:
    path = _path(steps, "paper-four-link-z")
    event = next(e for e in path.events if e.kind == "quasi_buckling")
    dx, kt, ev = path.array("dx"), path.array("tangent_stiffness"), path.array("min_eigenvalue")
    # the data: the eigenvalue has its interior minimum at the event, where the stiffness falls fastest
    i = int(np.argmin(ev[1:-1])) + 1
    assert abs(dx[i] - event.dx) < 0.02
    assert kt[i - 1] > kt[i] > kt[i + 1]  # the stiffness falls straight through: no minimum there
    assert abs(int(np.argmin(np.gradient(kt, dx))) - i) <= 1
    drop = stiffness_drop(path)
    assert drop.falls_through and drop.stiffness_min_dx > 2 * event.dx
    notes = " ".join(steps["fig14"].notes)
    assert not re.search(r"stiffness[^.;]*has a sharp minimum", notes)
    assert "sharp minimum is in the smallest stability eigenvalue" in notes
    assert event.point is not None
    assert f"{event.point.min_eigenvalue:.3g} k" in notes and f"δx = {event.dx:.3f} L" in notes
    assert f"{drop.start_stiffness:.3g} k/L²" in notes


def test_quasi_buckling_note_follows_the_data_when_the_stiffness_has_a_minimum() -> None:
    """A made-up path whose stiffness dips with the eigenvalue: the note must not say it keeps falling."""
    chain = Chain([1.0, 1.0, 1.0], [0.0, 1.0, 1.0])
    dx = np.linspace(0.0, 1.0, 21)
    dip = 1.0 - 0.9 * np.exp(-(((dx - 0.5) / 0.08) ** 2))
    points = tuple(
        Equilibrium(
            chain=chain,
            joint_angles=np.zeros(3),
            tip=np.array([3.0 - d, 0.0]),
            force=np.array([-1.0, 0.0]),
            loading="roller",
            residual=0.0,
            index=0,
            min_eigenvalue=float(v),
            tangent_stiffness=float(2 * v),
        )
        for d, v in zip(dx, dip, strict=True)
    )
    drop = stiffness_drop(Branch(points=points))
    assert not drop.falls_through and drop.eigen_dx == pytest.approx(0.5)
    note = quasi_buckling_note(drop, Event("quasi_buckling", 0.5, -1.0, points[10]))
    assert "local minimum there too" in note and "keeps falling" not in note


def test_fig12_and_fig14_have_a_stiffness_panel(steps: dict[str, KeepingRecorder]) -> None:
    for key, model in (("fig12", "paper-four-link-u"), ("fig14", "paper-four-link-z")):
        fig = steps[key].kept[f"{key}.png"]
        panel = next(ax for ax in _panels(fig) if "stiffness" in ax.get_ylabel())
        path = _path(steps, model)
        drawn = np.concatenate([line.get_ydata() for line in panel.lines if len(line.get_ydata()) > 1])
        kt = path.array("tangent_stiffness")
        assert drawn.size >= kt.size
        np.testing.assert_allclose(np.unique(drawn), np.unique(kt), rtol=1e-12)


# --- Fig. 3, 8, 9 and the energy maps ---------------------------------------------------------


def test_fig3_has_its_own_note_and_it_matches_its_curves(steps: dict[str, KeepingRecorder]) -> None:
    three = steps["fig03"].notes
    assert not any("alpha = 0" in n or "F > F_c" in n for n in three)  # Fig. 2's note does not apply
    energy = next(ax for ax in _panels(steps["fig03"].kept["fig03.png"]) if "energy" in ax.get_title())
    for line in energy.lines:
        v = np.asarray(line.get_ydata(), dtype=float)
        if v.size < 50:
            continue  # markers
        d = np.diff(v)
        assert int(np.sum((d[:-1] < 0) & (d[1:] >= 0))) == 1 and int(np.sum((d[:-1] > 0) & (d[1:] <= 0))) == 0
    assert any("every curve has a single minimum and no maximum" in n for n in three)


def test_fig8_has_a_zoom_on_where_z_gives_way_to_u(steps: dict[str, KeepingRecorder]) -> None:
    if "fig08" not in steps:
        pytest.skip("Fig. 8 takes seconds: checked in the slow run")
    rec = steps["fig08"]
    panels = _panels(rec.kept["fig08.png"])
    zoom = next(ax for ax in panels if "zoom" in ax.get_title())
    full = panels[0]
    low, high = zoom.get_xlim()
    assert low == 0.0 and high <= 0.25 * full.get_xlim()[1]
    events = [line for line in zoom.lines if line.get_marker() in ("o", "D") and len(line.get_xdata()) == 1]
    assert events and all(low <= float(line.get_xdata()[0]) <= high for line in events)
    assert full.get_ylim()[1] < 1.15 * max(
        float(np.nanmax(line.get_ydata())) for line in full.lines if len(line.get_ydata()) > 1
    )


def _reach_by_bisection(chain: Chain, d: float, inside: float, outside: float) -> float:
    for _ in range(200):
        mid = 0.5 * (inside + outside)
        if np.all(np.isfinite(reduced_energy(chain, d, 0.0, [[mid]]))):
            inside = mid
        else:
            outside = mid
    return inside


def test_fig9_elbow_curves_reach_the_reach_limit_and_meet(steps: dict[str, KeepingRecorder]) -> None:
    chain = load_model("paper-three-link-z").chain
    panels = _panels(steps["fig09"].kept["fig09.png"])
    for ax, d in zip(panels, (0.05, 0.1, 0.2, 0.4, 0.6, 0.8), strict=True):
        curves = [line for line in ax.lines if len(line.get_xdata()) > 50]
        assert len(curves) == 2
        ends = []
        for line in curves:
            x, y = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
            ok = np.isfinite(y)
            ends.append(((x[ok][0], y[ok][0]), (x[ok][-1], y[ok][-1])))
        for side in (0, 1):
            (xa, ya), (xb, yb) = ends[0][side], ends[1][side]
            step = 0.01 if side else -0.01
            exact = _reach_by_bisection(chain, d, xa, xa + step)
            assert abs(xa - exact) < 1e-9 and abs(xb - exact) < 1e-9
            assert abs(ya - yb) < 1e-5  # the two elbows meet at the limit
        np.testing.assert_allclose(reach_limits(chain, d)[[0, -1]], [ends[0][0][0], ends[0][1][0]], atol=1e-9)


def test_energy_maps_span_the_reachable_band(steps: dict[str, KeepingRecorder]) -> None:
    cases = {
        "fig11.png": ("paper-four-link-u", 0.4),
        "fig13.png": ("paper-four-link-z", 0.4),
        "fig16.png": ("paper-four-link", 0.5),
    }
    for name, (model, dx) in cases.items():
        if name[:5] not in steps:
            continue
        chain = load_model(model).chain
        reference = energy_map(chain, dx=dx, grid=361)  # the full turn, finely
        (x_low, x_high), (y_low, y_high) = reachable_extent(reference.x, reference.y, reference.energy)
        cell = 2 * math.pi / 360
        for ax in _panels(steps[name[:5]].kept[name]):
            xl, yl = ax.get_xlim(), ax.get_ylim()
            assert x_low - 3 * cell <= xl[0] and xl[1] <= x_high + 3 * cell, (name, xl, (x_low, x_high))
            assert y_low - 3 * cell <= yl[0] and yl[1] <= y_high + 3 * cell, (name, yl, (y_low, y_high))
            assert xl[1] - xl[0] < 0.6 * 2 * math.pi  # not the full turn
    phi_panels = _panels(steps["fig09"].kept["fig09_map.png"])
    assert all(ax.get_ylim()[1] - ax.get_ylim()[0] < 3.0 for ax in phi_panels)
    assert all("δ_x" in ax.get_xlabel() or "delta_x" in ax.get_xlabel() for ax in phi_panels)


def test_plot_energy_map_limits_are_the_finite_cells_and_the_critical_points() -> None:
    from types import SimpleNamespace

    from matplotlib.figure import Figure

    x = np.linspace(-3.0, 3.0, 61)
    y = np.linspace(-3.0, 3.0, 61)
    xx, yy = np.meshgrid(x, y)
    energy = np.where(np.abs(xx + yy) < 0.3, xx**2 + yy**2, np.nan)  # a thin diagonal band
    energy[np.abs(xx) > 1.0] = np.nan
    point = SimpleNamespace(kind="minimum", x=0.0, y=0.0)
    ax = plot_energy_map(
        SimpleNamespace(x=x, y=y, energy=energy, critical_points=(point,)), ax=Figure().add_subplot()
    )
    assert ax.get_xlim() == pytest.approx((-1.1, 1.1)) and ax.get_ylim() == pytest.approx((-1.4, 1.4))


# --- results print short ------------------------------------------------------------------------


def test_results_print_as_one_short_line() -> None:
    column = Chain.uniform(60, length=1 / 60, stiffness=60.0, base_stiffness=0.0)
    z3 = load_model("paper-three-link-z").chain
    four = load_model("paper-four-link-z").chain
    followed = curve(
        Chain.uniform(12, length=1 / 12, stiffness=12.0, initial_angles=[0.01] * 12), dx_max=0.05, points=3
    )
    modes = buckling(column, modes=3)
    results = [
        followed,
        followed.points[-1],
        modes,
        modes.modes[0],
        all_equilibria(four, dx=0.4, dy=0.0),
        energy_map(four, dx=0.4, grid=41),
        hysteresis(z3, dx_max=0.3, points=5),
        force_sensitivities(column)[0],
    ]
    results += list(followed.events)
    for result in results:
        text = repr(result)
        assert "\n" not in text and len(text) < 400, (type(result).__name__, len(text))
        assert "array(" not in text


# --- the shared default range, --at, the summary counts, reproduce and figures -------------------


def test_curve_and_the_cli_share_one_default_range(capsys: pytest.CaptureFixture[str]) -> None:
    chain = Chain([1.0, 0.7, 1.3], [1.0, 2.0, 0.5], [0.2, -0.3, 0.25])
    branch = curve(chain, points=5)
    assert branch.points[-1].dx == pytest.approx(default_dx_max(chain), rel=1e-12)
    assert (
        main(
            [
                "curve",
                "--lengths",
                "1",
                "0.7",
                "1.3",
                "--stiffness",
                "1",
                "2",
                "0.5",
                "--initial-angles",
                "0.2",
                "-0.3",
                "0.25",
                "--points",
                "5",
                "--json",
            ]
        )
        == 0
    )
    printed = json.loads(capsys.readouterr().out)
    assert [p["dx"] for p in printed["points"]] == pytest.approx([p.dx for p in branch.points], rel=1e-12)


@pytest.mark.parametrize("scale", [1e-6, 1e-2, 1.0, 1e3, 1e6])
def test_at_reports_the_shortening_asked_for(scale: float, capsys: pytest.CaptureFixture[str]) -> None:
    rng = np.random.default_rng(7)
    lengths = rng.uniform(0.5, 2.0, 3) * scale
    asked = sorted(float(v) for v in np.round(rng.uniform(0.01, 0.3, 3) * lengths.sum(), 6))
    argv = [
        "curve",
        "--lengths",
        *map(repr, lengths.tolist()),
        "--stiffness",
        "1",
        "2",
        "1.5",
        "--initial-angles",
        "0.3",
        "-0.2",
        "0.1",
        "--at",
        *map(repr, asked),
        "--json",
    ]
    assert main(argv) == 0
    printed = json.loads(capsys.readouterr().out)
    assert [p["dx"] for p in printed["points"]] == asked  # exactly, not 0.20000000000000107


def test_summary_counts_add_up() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        rows = [Comparison("q", 1.0, 1.0, [True, False, None][int(i)]) for i in rng.integers(0, 3, 12)]
        text = comparison_summary(rows)
        total, *parts = (int(n) for n in re.findall(r"\b(\d+) (?:comparisons|agree|differ|ha)", text))
        assert total == len(rows) and sum(parts) == total, text


def test_html_summary_counts_add_up(tmp_path: Path) -> None:
    rows = (
        Comparison("a", 1.0, 1.0, True),
        Comparison("b", 2.0, 1.0, False),
        Comparison("c", None, 1.0, None),
    )
    write_html(
        tmp_path / "r.html", [FigureReport("x", "Fig. X: test", "ok", comparisons=rows)], folder=tmp_path
    )
    page = (tmp_path / "r.html").read_text(encoding="utf-8")
    assert comparison_summary(rows) in page
    assert page.index("Contents") < page.index("<h2 id='summary'>")


def test_reproduce_closes_only_the_figures_it_made(tmp_path: Path) -> None:
    import matplotlib.pyplot as plt

    mine = plt.figure()
    made: list[int | str] = []  # matplotlib types a figure number as int | str

    def step(rec: Recorder) -> None:
        made.append(plt.figure().number)

    try:
        reproduce(tmp_path / "rep", steps=[Step("x", "Fig. X: opens a pyplot figure", step)])
        assert plt.fignum_exists(mine.number)
        assert made and not plt.fignum_exists(made[0])
    finally:
        plt.close(mine)
