"""Plots: they draw what they are given, in the one style, and the images are not blank."""

from __future__ import annotations

import io
import math
from dataclasses import dataclass, replace

import matplotlib

matplotlib.use("Agg")

import matplotlib.image as mpimg
import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.text import Text
from numpy.testing import assert_allclose
from numpy.typing import NDArray
from scipy.optimize import brentq

from stiffchain import Chain, InputError, buckling, load_model
from stiffchain.paper.branches import straight_branch
from stiffchain.paper.report import three_link_u_branch, two_link_branch, two_link_energy
from stiffchain.plotting import (
    EVENT_MARKERS,
    STABLE,
    UNSTABLE,
    EnergyCurve,
    plot_energy_curves,
    plot_energy_map,
    plot_force_deflection,
    plot_mode_shapes,
    plot_shapes,
    scales,
    stability_style,
    thin,
)
from stiffchain.results import Branch, Event
from stiffchain.search.energy_map import energy_map


def _axes() -> Axes:
    return Figure(figsize=(5, 4)).add_subplot()


def xs(line: Line2D) -> NDArray[np.float64]:
    """The x data of a drawn line as a float array (matplotlib types it as any array-like)."""
    return np.asarray(line.get_xdata(), dtype=float)


def ys(line: Line2D) -> NDArray[np.float64]:
    """The y data of a drawn line as a float array."""
    return np.asarray(line.get_ydata(), dtype=float)


def legend_texts(ax: Axes) -> list[Text]:
    """The entries of the axes' legend (there must be one)."""
    legend = ax.get_legend()
    assert legend is not None
    return list(legend.get_texts())


def _colours(fig: Figure) -> int:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=60)
    buffer.seek(0)
    image = mpimg.imread(buffer)
    return len(np.unique(image.reshape(-1, image.shape[-1]), axis=0))


def _straight_then_buckled() -> Branch:
    """The straight two-link chain loaded past F_c (stable, then unstable) joined to eq. 1."""
    return straight_branch(Chain([1.0, 1.0], [0.0, 1.0]), np.linspace(0.0, 3.0, 31))


def test_force_deflection_splits_at_stability_change() -> None:
    ax = _axes()
    branch = _straight_then_buckled()
    plot_force_deflection(branch, ax=ax, events=False)
    lines = [line for line in ax.get_lines() if xs(line).size > 1]
    styles = sorted(line.get_linestyle() for line in lines)
    assert styles == ["-", "--"]
    solid = next(line for line in lines if line.get_linestyle() == "-")
    dashed = next(line for line in lines if line.get_linestyle() == "--")
    # the straight chain is stable up to F_c = 2 k/L (eq. 2) and unstable beyond
    assert max(ys(solid)) == pytest.approx(2.0, abs=0.11)
    assert min(ys(dashed)) == pytest.approx(2.0, abs=0.11)
    assert solid.get_color() == STABLE["color"] and dashed.get_color() == UNSTABLE["color"]
    assert {t.get_text() for t in legend_texts(ax)} == {"stable", "unstable"}


def test_force_deflection_plots_compression_in_units() -> None:
    ax = _axes()
    branch = two_link_branch(0.0, np.linspace(0.1, 1.0, 10), length=2.0, stiffness=3.0)
    plot_force_deflection(branch, ax=ax)
    line = ax.get_lines()[0]
    p = branch.points[3]
    # x in units of L = 2, force as compression in units of k/L = 1.5
    assert_allclose(xs(line)[3], p.dx / 2.0, rtol=1e-12)
    assert_allclose(ys(line)[3], -p.fx / 1.5, rtol=1e-12)
    assert "L" in ax.get_xlabel() and "k" in ax.get_ylabel()


def test_events_get_their_markers_and_legend() -> None:
    base = three_link_u_branch(np.linspace(0.05, 1.0, 12))
    events = (
        Event("bifurcation", dx=0.0, fx=-1.0),
        Event("fold", dx=base.points[5].dx, fx=base.points[5].fx, point=base.points[5]),
    )
    branch = Branch(points=base.points, events=events, label="U")
    ax = _axes()
    plot_force_deflection(branch, ax=ax)
    markers = {line.get_marker() for line in ax.get_lines() if line.get_linestyle() in ("None", "none", "")}
    assert {EVENT_MARKERS["bifurcation"]["marker"], EVENT_MARKERS["fold"]["marker"]} <= markers
    labels = {t.get_text() for t in legend_texts(ax)}
    assert {"bifurcation", "fold"} <= labels


def test_lateral_component_and_bad_component() -> None:
    ax = _axes()
    plot_force_deflection(three_link_u_branch([0.2, 0.4]), ax=ax, component="fy")
    assert_allclose(ys(ax.get_lines()[0]), 0.0, atol=1e-12)
    with pytest.raises(InputError, match="component"):
        plot_force_deflection(three_link_u_branch([0.2]), ax=_axes(), component="fz")  # type: ignore[arg-type]


def test_figure_is_not_blank() -> None:
    fig = Figure(figsize=(4, 3))
    plot_force_deflection(two_link_branch(0.0, np.linspace(0.01, 2.0, 50)), ax=fig.add_subplot())
    assert _colours(fig) > 10
    assert _colours(Figure(figsize=(4, 3))) == 1  # the check can fail: an empty figure has one colour


def test_shapes_draws_each_configuration() -> None:
    branch = three_link_u_branch(np.linspace(0.1, 1.0, 5))
    fig = Figure()
    ax = fig.add_subplot()
    plot_shapes(branch.points, ax=ax)
    chains = [line for line in ax.get_lines() if xs(line).size == 4]
    assert len(chains) == 5
    # the last drawn chain is the configuration (phi, -phi, -phi) at phi = 1
    assert_allclose(ys(chains[-1]), [0.0, math.sin(1.0), math.sin(1.0), 0.0], atol=1e-12)
    assert _colours(fig) > 10


def test_mode_shapes_label_every_mode() -> None:
    result = buckling(Chain.uniform(4))
    ax = _axes()
    plot_mode_shapes(result, ax=ax)
    texts = " ".join(t.get_text() for t in ax.texts)
    for mode in result.modes:
        assert f"{mode.load:.4f}" in texts and mode.shape in texts
    drawn = [line for line in ax.get_lines() if xs(line).size == 5]
    assert len(drawn) == 3
    # linearised modes: every tip sits on its axis (the roller)
    for i, line in enumerate(drawn):
        assert_allclose(ys(line)[-1], ys(drawn[i])[0], atol=1e-12)
    assert drawn[0].get_linestyle() == "-" and drawn[1].get_linestyle() == "--"
    with pytest.raises(InputError, match="amplitude"):
        plot_mode_shapes(result, ax=_axes(), amplitude=0.0)


def test_energy_curves_mark_the_equilibrium_of_eq1() -> None:
    """The minimum of V(q) at F = 3 k/L lies where eq. 1 gives F = 3 k/L."""
    q = np.linspace(0.0, 2.6, 2601)
    delta, v = two_link_energy(0.0, 3.0, q)
    ax = _axes()
    plot_energy_curves([EnergyCurve("F = 3", delta, v)], ax=ax)
    minimum = next(line for line in ax.get_lines() if line.get_label() == "minimum (stable)")
    maximum = [line for line in ax.get_lines() if line.get_label() == "maximum (unstable)"]
    assert not maximum  # q = 0 is the end of the plotted range, not an interior extremum
    q_star = brentq(lambda a: 2 * a / math.sin(a) - 3.0, 0.1, 2.5)
    assert_allclose(xs(minimum)[0], 2 * (1 - math.cos(q_star)), atol=5e-3)
    with pytest.raises(InputError):
        plot_energy_curves([EnergyCurve("bad", np.zeros(3), np.zeros(4))], ax=_axes())


@dataclass(frozen=True)
class _Point:
    coordinates: tuple[float, float]
    kind: str


@dataclass(frozen=True)
class _Map:
    x: np.ndarray
    y: np.ndarray
    energy: np.ndarray
    critical_points: tuple[_Point, ...]
    x_label: str = "q1"
    y_label: str = "q2"


def test_energy_map_marks_critical_points() -> None:
    x = np.linspace(-2, 2, 41)
    y = np.linspace(-2, 2, 31)
    xx, yy = np.meshgrid(x, y)
    energy = xx**2 - yy**2
    energy[0, 0] = np.nan  # unreachable corner
    emap = _Map(x, y, energy, (_Point((0.0, 0.0), "saddle"), _Point((1.0, 1.0), "minimum")))
    fig = Figure()
    ax = fig.add_subplot()
    plot_energy_map(emap, ax=ax)
    marks = {line.get_label(): (xs(line)[0], ys(line)[0]) for line in ax.get_lines()}
    assert marks["saddle (unstable)"] == (0.0, 0.0)
    assert marks["minimum (stable)"] == (1.0, 1.0)
    assert ax.get_xlabel() == "q1"
    assert _colours(fig) > 10
    with pytest.raises(InputError, match="energy_map"):
        plot_energy_map(_Map(x, y, energy.T, ()), ax=_axes())


def test_real_energy_map() -> None:
    emap = energy_map(load_model("paper-four-link-u").chain, dx=0.4, grid=61)
    ax = _axes()
    plot_energy_map(emap, ax=ax)
    assert len(ax.collections) > 0


def test_style_helpers() -> None:
    assert stability_style(True)["linestyle"] == "-" and stability_style(False)["linestyle"] == "--"
    style = stability_style(True)
    style["color"] = "x"
    assert STABLE["color"] != "x"  # a copy
    assert scales(Chain([2.0, 2.0], [0.0, 5.0])) == (2.0, 5.0)


def test_branch_colours_one_legend_entry_per_name_and_no_text_on_the_curves() -> None:
    u = three_link_u_branch(np.linspace(0.05, 1.0, 12), label="U±")
    mirror = replace(u, label="U±")
    straight = _straight_then_buckled()
    ax = _axes()
    plot_force_deflection([straight, u, mirror], ax=ax)  # two names: coloured by branch
    legend = [t.get_text() for t in legend_texts(ax)]
    assert legend.count("U±") == 1 and legend.count("straight") == 1
    assert {"stable (solid)", "unstable (dashed)"} <= set(legend)
    u_lines = [line for line in ax.get_lines() if xs(line).size == 12]
    assert len(u_lines) == 2 and u_lines[0].get_color() == u_lines[1].get_color()
    straight_lines = [line for line in ax.get_lines() if xs(line).size > 1 and line not in u_lines]
    assert {line.get_color() for line in straight_lines} != {u_lines[0].get_color()}
    assert not ax.texts  # names go into the legend, never over the curves
    one = _axes()
    plot_force_deflection(u, ax=one)  # a single name: coloured by stability
    assert {t.get_text() for t in legend_texts(one)} == {"stable"} and not one.texts
    with pytest.raises(InputError, match="color_by"):
        plot_force_deflection(u, ax=_axes(), color_by="rainbow")  # type: ignore[arg-type]


def test_shapes_legend_says_which_style_is_which() -> None:
    ax = _axes()
    plot_shapes(_straight_then_buckled().points, ax=ax)
    assert {t.get_text() for t in legend_texts(ax)} == {
        "base (pinned)",
        "stable (solid)",
        "unstable (dashed)",
    }


@pytest.mark.parametrize(
    ("size", "count", "expected"),
    [
        (10, 4, [0, 3, 6, 9]),
        (3, 5, [0, 1, 2]),
        (5, 2, [0, 4]),
        (7, 7, list(range(7))),
    ],
)
def test_thin_keeps_the_ends(size: int, count: int, expected: list[int]) -> None:
    assert thin(list(range(size)), count) == expected


def test_thin_bad_count() -> None:
    with pytest.raises(InputError, match="count"):
        thin([1, 2, 3], 1)
