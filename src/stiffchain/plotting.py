"""Plots of paths, shapes, buckling modes and energy landscapes (matplotlib).

Every function takes an optional ``ax`` (a new figure is made when it is ``None``) and
returns what it drew, so that callers can compose panels and tests can inspect lines.
Nothing here picks a backend: under ``MPLBACKEND=Agg`` (tests, the ``reproduce``
command) no window opens.

One visual scheme, set in :data:`STABLE` / :data:`UNSTABLE` and :data:`EVENT_MARKERS`,
is used everywhere: stable equilibria are drawn solid in blue, unstable ones dashed in
red, and every event kind has its own marker.  Forces are shown in units of ``k/L`` and
lengths in units of ``L`` (``L`` the mean link length, ``k`` the largest joint
stiffness of the chain, see :func:`scales`).  The axial force is drawn as the
compression ``-f_x`` (positive for a pushed tip), the way the paper draws it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Literal, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stiffchain.critical.modes import BucklingResult
from stiffchain.errors import InputError
from stiffchain.model.chain import Chain
from stiffchain.model.kinematics import joint_positions
from stiffchain.results import Branch, Equilibrium

__all__ = [
    "COLUMN_LINKS",
    "EVENT_MARKERS",
    "STABLE",
    "UNSTABLE",
    "ChainUnits",
    "EnergyCurve",
    "chain_units",
    "compliance_ellipse",
    "critical_point_xy",
    "plot_compliance_ellipses",
    "plot_energy_curves",
    "plot_energy_map",
    "plot_force_deflection",
    "plot_mode_shapes",
    "plot_shapes",
    "plot_tangent_stiffness",
    "reachable_extent",
    "scales",
    "stability_style",
    "thin",
    "units_caption",
]

FloatArray = NDArray[np.float64]
T = TypeVar("T")
Component = Literal["fx", "fy"]

STABLE: dict[str, Any] = {"color": "#1f4e9c", "linestyle": "-", "linewidth": 1.8}
UNSTABLE: dict[str, Any] = {"color": "#c8102e", "linestyle": "--", "linewidth": 1.4}
EVENT_MARKERS: dict[str, dict[str, Any]] = {
    "bifurcation": {"marker": "o", "color": "black", "label": "bifurcation"},
    "fold": {"marker": "^", "color": "#7b3294", "label": "fold"},
    "stability_change": {"marker": "s", "color": "#e66101", "label": "stability change"},
    "shape_change": {"marker": "D", "color": "#008837", "label": "shape change (geometric label)"},
    "quasi_buckling": {"marker": "*", "color": "#d4a000", "label": "quasi-buckling"},
    "jump": {"marker": "X", "color": "#444444", "label": "jump"},
}
CRITICAL_MARKERS: dict[str, dict[str, Any]] = {
    "minimum": {"marker": "o", "color": STABLE["color"], "label": "minimum (stable)"},
    "maximum": {"marker": "^", "color": UNSTABLE["color"], "label": "maximum (unstable)"},
    "saddle": {"marker": "X", "color": "#e66101", "label": "saddle (unstable)"},
}


def stability_style(stable: bool) -> dict[str, Any]:
    """Line properties for a stable or an unstable piece of path (a copy, safe to modify)."""
    return dict(STABLE if stable else UNSTABLE)


def scales(chain: Chain) -> tuple[float, float]:
    """Length and stiffness units ``(L, k)`` of ``chain``: mean link length, largest joint stiffness.

    >>> scales(Chain([1.0, 1.0, 1.0], [0.0, 2.0, 2.0]))
    (1.0, 2.0)
    """
    k = float(np.max(chain.joint_stiffness))
    return float(np.mean(chain.link_lengths)), k if k > 0 else 1.0


COLUMN_LINKS = 6  # chains longer than this are drawn in column units (total length, EI / l^2)


@dataclass(frozen=True)
class ChainUnits:
    """Units of the axes: lengths divided by ``length``, forces by ``force``.

    Short chains (the paper's) use the link length ``L`` and ``k / L``; a chain of more
    than :data:`COLUMN_LINKS` links, usually a model of a column, uses its total length
    ``l`` and ``EI / l^2`` with ``EI = k a`` (median spring times mean link length), so
    that its Euler load reads ``pi^2`` whatever the number of links.
    """

    length: float
    force: float
    length_symbol: str
    force_symbol: str

    @property
    def stiffness_symbol(self) -> str:
        """Unit of a force per length (a tip stiffness): ``k/L^2`` or ``EI/l^3``."""
        return r"k/L^2" if self.length_symbol == "L" else r"EI/\ell^3"

    @property
    def energy_symbol(self) -> str:
        """Unit of an energy (force times length): ``k`` or ``EI/l``."""
        return "k" if self.length_symbol == "L" else r"EI/\ell"


def chain_units(chain: Chain) -> ChainUnits:
    """Axis units for ``chain`` (see :class:`ChainUnits`).

    >>> chain_units(Chain.uniform(4, length=0.5, stiffness=2.0)).force
    4.0
    >>> u = chain_units(Chain.uniform(100, length=0.01, stiffness=100.0, base_stiffness=0.0))
    >>> round(u.length, 12), round(u.force, 12)  # total length 1, EI = 100 * 0.01
    (1.0, 1.0)
    """
    length, stiffness = scales(chain)
    if chain.n <= COLUMN_LINKS:
        return ChainUnits(length, stiffness / length, "L", "k/L")
    positive = chain.joint_stiffness[chain.joint_stiffness > 0]
    ei = float(np.median(positive)) * float(np.mean(chain.link_lengths))
    total = chain.total_length
    return ChainUnits(total, ei / total**2, r"\ell", r"EI/\ell^2")


def units_caption(chain: Chain) -> str:
    """What the axis units of a plot of ``chain`` are, in numbers (for a line under the figure).

    >>> units_caption(Chain([1.0, 1.0, 1.0], [0.0, 2.0, 2.0]))
    'units: L = 1 (mean link length), k = 2 (largest joint stiffness); forces in k/L, energies in k'
    """
    units = chain_units(chain)
    if units.length_symbol == "L":
        k = units.force * units.length
        return (
            f"units: L = {units.length:.6g} (mean link length), k = {k:.6g} (largest joint stiffness); "
            "forces in k/L, energies in k"
        )
    ei = units.force * units.length**2
    return (
        f"units: l = {units.length:.6g} (total length), EI = {ei:.6g} (median joint stiffness x mean "
        "link length); forces in EI/l^2"
    )


def _axes(ax: Any) -> Any:
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    _, ax = plt.subplots(figsize=(6.0, 4.2), layout="constrained")
    return ax


def _runs(flags: Sequence[bool]) -> list[tuple[int, int, bool]]:
    """Maximal runs ``(start, stop, flag)`` of equal ``flags``, neighbouring runs sharing a point."""
    runs: list[tuple[int, int, bool]] = []
    start = 0
    for i in range(1, len(flags) + 1):
        if i == len(flags) or flags[i] != flags[start]:
            runs.append((start, i, flags[start]))
            start = i
    return runs


def _branch_values(branch: Branch, component: Component, units: ChainUnits) -> tuple[FloatArray, FloatArray]:
    """``(dx, F)`` of a branch in ``units``, ``F`` the compression ``-fx`` or the lateral ``fy``."""
    x = branch.array("dx") / units.length
    y = -branch.array("fx") if component == "fx" else branch.array("fy")
    return x, y / units.force


def _frame(ax: Any, branches: list[Branch], ys: list[FloatArray], refs: list[float], factor: float) -> None:
    """Clip the force axis at ``factor`` times the reference force; name in the legend what leaves it."""
    finite = np.concatenate([y[np.isfinite(y)] for y in ys])
    if not finite.size:
        return
    ref = max(refs) if refs and max(refs) > 0 else float(np.percentile(np.abs(finite), 90))
    limit = factor * ref
    if not limit > 0 or float(np.max(np.abs(finite))) <= limit:
        return
    low, high = float(np.min(finite)), float(np.max(finite))
    pad = 0.05 * limit
    ax.set_ylim(max(low, -limit) - pad, min(high, limit) + pad)
    out: dict[str, float] = {}
    for branch, y in zip(branches, ys, strict=True):
        y = y[np.isfinite(y)]
        if y.size and float(np.max(np.abs(y))) > limit:
            name = branch.label or "path"
            out[name] = max(out.get(name, 0.0), float(y[np.argmax(np.abs(y))]), key=abs)
    for name, extreme in out.items():
        ax.plot([], [], linestyle="none", label=f"{name} leaves the frame (to {extreme:.3g})")


def plot_force_deflection(
    branches: Branch | Iterable[Branch],
    ax: Any = None,
    *,
    component: Component = "fx",
    events: bool = True,
    labels: bool = True,
    color_by: Literal["auto", "stability", "branch"] = "auto",
    frame: float | None = None,
) -> Any:
    """Force against tip shortening for one or more paths.

    Each branch is split where its ``stable`` flag changes: stable pieces solid, unstable
    pieces dashed (:func:`stability_style`).  Events are drawn with the markers of
    :data:`EVENT_MARKERS`, one legend entry per kind.  Every name goes into the legend;
    nothing is written on the plot area, so no label covers a curve.

    Parameters
    ----------
    branches
        A :class:`~stiffchain.results.Branch` or several (all of the same chain scale).
    ax
        Axes to draw on; default a new figure.
    component
        ``"fx"``: the axial compression ``-f_x L/k``; ``"fy"``: the lateral force ``f_y L/k``.
    events
        Mark the branches' events.
    labels
        Give each distinct branch ``label`` a legend entry (``color_by="branch"``).
    color_by
        ``"stability"``: blue solid / red dashed by stability, legend "stable",
        "unstable"; ``"branch"``: one colour per distinct ``label`` (branches sharing a
        label share the colour and the entry), line style still by stability, and the
        legend says which style is which; ``"auto"`` (default): ``"branch"`` when the
        branches carry two or more distinct labels, else ``"stability"``.
    frame
        If given, the force axis ends at ``frame`` times the largest force at an event
        (the critical forces of a straight chain), or without one ``frame`` times the 90th
        percentile of the forces drawn, when the data go further: a branch that locks up near full
        shortening then does not squash the others flat.  The legend says which branch
        leaves the frame and how far it goes.  Default: the axis holds all the data.

    Returns
    -------
    matplotlib.axes.Axes
        The axes drawn on.
    """
    if component not in ("fx", "fy"):
        raise InputError("component", component, "must be 'fx' or 'fy'")
    if color_by not in ("auto", "stability", "branch"):
        raise InputError("color_by", color_by, "must be 'auto', 'stability' or 'branch'")
    items = [branches] if isinstance(branches, Branch) else list(branches)
    ax = _axes(ax)
    drawn = [b for b in items if b.points]
    if not drawn:
        ax.text(0.5, 0.5, "no equilibria", ha="center", va="center", transform=ax.transAxes)
        return ax
    names = list(dict.fromkeys(b.label for b in drawn if b.label))
    mode = ("branch" if len(names) > 1 else "stability") if color_by == "auto" else color_by
    units = chain_units(drawn[0].points[0].chain)
    cycle = [c["color"] for c in _color_cycle()]
    colours = {name: cycle[i % len(cycle)] for i, name in enumerate(names)}
    seen_stability: set[bool] = set()
    seen_labels: set[str] = set()
    seen_events: set[str] = set()
    ys: list[FloatArray] = []
    refs: list[float] = []
    for b_index, branch in enumerate(drawn):
        x, y = _branch_values(branch, component, units)
        ys.append(y)
        flags = [p.stable for p in branch.points]
        colour = colours.get(branch.label, cycle[b_index % len(cycle)])
        for start, stop, stable in _runs(flags):
            stop_incl = min(stop + 1, len(flags))
            style = stability_style(stable)
            label = None
            if mode == "branch":
                style["color"] = colour
                if labels and branch.label and branch.label not in seen_labels:
                    label = branch.label
                    seen_labels.add(branch.label)
            elif stable not in seen_stability:
                label = "stable" if stable else "unstable"
            seen_stability.add(stable)
            ax.plot(x[start:stop_incl], y[start:stop_incl], label=label, **style)
        if events:
            for event in branch.events:
                spec = EVENT_MARKERS.get(event.kind, {"marker": "x", "color": "gray", "label": event.kind})
                if event.point is not None:
                    ex = event.point.dx / units.length
                    ey = (-event.point.fx if component == "fx" else event.point.fy) / units.force
                else:
                    if component != "fx":
                        continue
                    ex, ey = event.dx / units.length, -event.fx / units.force
                label = spec["label"] if event.kind not in seen_events else None
                seen_events.add(event.kind)
                refs.append(abs(float(ey)))
                ax.plot(
                    [ex],
                    [ey],
                    linestyle="none",
                    marker=spec["marker"],
                    color=spec["color"],
                    markersize=8,
                    markeredgecolor="black",
                    markeredgewidth=0.6,
                    label=label,
                    zorder=5,
                )
    if mode == "branch":  # which line style means what: grey proxies, no data
        for stable in sorted(seen_stability, reverse=True):
            style = stability_style(stable)
            style["color"] = "0.35"
            ax.plot([], [], label="stable (solid)" if stable else "unstable (dashed)", **style)
    if frame is not None:
        _frame(ax, drawn, ys, refs, frame)
    ls, fs = units.length_symbol, units.force_symbol
    ax.set_xlabel(rf"tip shortening $\delta_x / {ls}$")
    ax.set_ylabel(rf"compression $-f_x / ({fs})$" if component == "fx" else rf"lateral force $f_y / ({fs})$")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    return ax


def plot_tangent_stiffness(
    branch: Branch,
    ax: Any = None,
    *,
    eigenvalue: bool = True,
    events: bool = True,
) -> Any:
    """Tangent stiffness ``d(-f_x)/d(delta_x)`` along a path, and its smallest stability eigenvalue.

    The stiffness (left axis, units force per length: ``k/L^2``) is drawn in the
    stability style; with ``eigenvalue`` the smallest eigenvalue of the reduced Hessian
    (``min_eigenvalue``, units of ``k``) goes on a second axis on the right, dotted.
    Events are marked on both curves.  Infinite stiffness (a straight chain) is left out.

    Returns
    -------
    matplotlib.axes.Axes
        The stiffness axes (the eigenvalue axes is ``ax.right_axis`` when drawn).
    """
    ax = _axes(ax)
    if not branch.points:
        ax.text(0.5, 0.5, "no equilibria", ha="center", va="center", transform=ax.transAxes)
        return ax
    units = chain_units(branch.points[0].chain)
    per_length = units.force / units.length
    ls = units.length_symbol
    x = branch.array("dx") / units.length
    kt = branch.array("tangent_stiffness") / per_length
    shown = np.isfinite(kt)
    flags = [p.stable for p in branch.points]
    seen: set[bool] = set()
    for start, stop, stable in _runs(flags):
        piece = slice(start, min(stop + 1, len(flags)))
        keep = shown[piece]
        label = None if stable in seen else ("stiffness (stable)" if stable else "stiffness (unstable)")
        seen.add(stable)
        ax.plot(x[piece][keep], kt[piece][keep], label=label, **stability_style(stable))
    ax.set_xlabel(rf"tip shortening $\delta_x / {ls}$")
    ax.set_ylabel(rf"tangent stiffness $d(-f_x)/d\delta_x \;/\; ({units.stiffness_symbol})$")
    ax.grid(True, alpha=0.3)
    right = None
    if eigenvalue:
        right = ax.twinx()
        ev = branch.array("min_eigenvalue") / (units.force * units.length)
        right.plot(x, ev, color="0.25", linestyle=":", linewidth=1.6, label="smallest stability eigenvalue")
        right.set_ylabel(rf"smallest stability eigenvalue $/\; {units.energy_symbol}$")
        ax.right_axis = right
    if events:
        for event in branch.events:
            if event.point is None:
                continue
            spec = EVENT_MARKERS.get(event.kind, {"marker": "x", "color": "gray", "label": event.kind})
            style = {
                "linestyle": "none",
                "marker": spec["marker"],
                "color": spec["color"],
                "markersize": 8,
                "markeredgecolor": "black",
                "markeredgewidth": 0.6,
                "zorder": 5,
            }
            ex = event.point.dx / units.length
            if math.isfinite(event.point.tangent_stiffness):
                ax.plot([ex], [event.point.tangent_stiffness / per_length], label=spec["label"], **style)
            if right is not None:
                right.plot([ex], [event.point.min_eigenvalue / (units.force * units.length)], **style)
    handles, labels = ax.get_legend_handles_labels()
    if right is not None:
        extra_h, extra_l = right.get_legend_handles_labels()
        handles, labels = handles + extra_h, labels + extra_l
    unique = dict(zip(labels, handles, strict=True))
    ax.legend(list(unique.values()), list(unique.keys()), fontsize=8, loc="center right")
    return ax


def thin(points: Sequence[T], count: int) -> list[T]:
    """At most ``count`` of ``points``, evenly spread over the sequence, first and last kept.

    For drawing a few shapes of a long path (:func:`plot_shapes`).

    >>> thin(list(range(10)), 4)
    [0, 3, 6, 9]
    >>> thin([1, 2], 5)
    [1, 2]
    """
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 2:
        raise InputError("count", count, "must be a whole number >= 2")
    if len(points) <= count:
        return list(points)
    idx = np.unique(np.linspace(0, len(points) - 1, count).round().astype(int))
    return [points[i] for i in idx]


def _color_cycle() -> list[dict[str, str]]:
    import matplotlib as mpl

    return list(mpl.rcParams["axes.prop_cycle"])


def plot_shapes(
    points: Iterable[Equilibrium],
    ax: Any = None,
    *,
    colorbar: bool = True,
    cmap: str = "viridis",
    legend: bool = True,
) -> Any:
    """Chain shapes along a path: one polyline per equilibrium, coloured by the shortening.

    Parameters
    ----------
    points
        Equilibria of one chain, e.g. a thinned ``branch.points``.
    ax
        Axes to draw on; default a new figure.
    colorbar
        Add a colour bar of ``delta_x / L``.
    cmap
        Matplotlib colour map of the shortening.
    legend
        Add a legend: the base, and which line style is stable and which unstable.

    Returns
    -------
    matplotlib.axes.Axes
    """
    import matplotlib as mpl

    items = list(points)
    ax = _axes(ax)
    if not items:
        ax.text(0.5, 0.5, "no equilibria", ha="center", va="center", transform=ax.transAxes)
        return ax
    units = chain_units(items[0].chain)
    length, symbol = units.length, units.length_symbol
    dxs = np.array([p.dx for p in items]) / length
    low, high = float(dxs.min()), float(dxs.max())
    norm = mpl.colors.Normalize(vmin=low, vmax=high if high > low else low + 1.0)
    colormap = mpl.colormaps[cmap]
    for p, dx in zip(items, dxs, strict=True):
        xy = joint_positions(p.chain.link_lengths, p.joint_angles) / length
        ax.plot(
            xy[:, 0],
            xy[:, 1],
            marker="o" if p.chain.n <= 30 else None,
            markersize=3.5,
            color=colormap(norm(dx)),
            linestyle="-" if p.stable else "--",
            linewidth=1.4,
        )
    base = "base (pinned)" if items[0].chain.joint_stiffness[0] == 0 else "base (elastic)"
    ax.plot([0], [0], marker="^", markersize=10, color="black", linestyle="none", label=base)
    for stable in sorted({p.stable for p in items}, reverse=True):
        ax.plot(
            [],
            [],
            color="0.35",
            linestyle="-" if stable else "--",
            linewidth=1.4,
            label="stable (solid)" if stable else "unstable (dashed)",
        )
    if legend:
        ax.legend(fontsize=8, loc="best", framealpha=0.85)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(rf"$x / {symbol}$")
    ax.set_ylabel(rf"$y / {symbol}$")
    ax.grid(True, alpha=0.3)
    if colorbar:
        mappable = mpl.cm.ScalarMappable(norm=norm, cmap=colormap)
        ax.figure.colorbar(mappable, ax=ax, label=rf"$\delta_x / {symbol}$", shrink=0.8)
    return ax


def plot_mode_shapes(
    result: BucklingResult,
    ax: Any = None,
    *,
    amplitude: float = 0.15,
) -> Any:
    """The buckling modes of a straight chain, stacked, each labelled with force, shape and stability.

    Each mode ``q`` is drawn linearised, as the buckling analysis sees it: joint ``i`` at
    ``(sum_{j<=i} L_j, mu sum_{j<=i} L_j theta_j)``, ``mu`` chosen so that the largest
    lateral deflection is ``amplitude`` times the chain length (the mode's sign is the
    one :mod:`stiffchain.critical.modes` fixes).

    Parameters
    ----------
    result
        Output of :func:`stiffchain.critical.modes`.
    ax
        Axes to draw on; default a new figure.
    amplitude
        Drawn deflection as a fraction of the total length.

    Returns
    -------
    matplotlib.axes.Axes
    """
    if not amplitude > 0:
        raise InputError("amplitude", amplitude, "must be positive")
    ax = _axes(ax)
    chain = result.chain
    units = chain_units(chain)
    length, force = units.length, units.force
    total = chain.total_length / length
    gap = 4.0 * amplitude * total
    for i, mode in enumerate(result.modes):
        theta = np.cumsum(mode.joint_angles)
        lateral = np.cumsum(chain.link_lengths * theta)
        mu = amplitude * chain.total_length / max(float(np.max(np.abs(lateral))), 1e-300)
        xy = np.zeros((chain.n + 1, 2))
        xy[1:, 0] = np.cumsum(chain.link_lengths) / length
        xy[1:, 1] = mu * lateral / length
        offset = -i * gap
        style = stability_style(mode.stable)
        ax.plot([0, total], [offset, offset], color="0.75", linewidth=0.8)
        ax.plot(xy[:, 0], xy[:, 1] + offset, marker="o", markersize=4, **style)
        ax.text(
            total * 1.06,
            offset,
            f"mode {i + 1}: {mode.shape}\nP = {mode.load / force:.4f} ${units.force_symbol}$\n"
            f"{'stable' if mode.stable else 'unstable'}",
            va="center",
            fontsize=8,
            color=style["color"],
        )
    ax.set_xlim(-0.05 * total, total * 1.45)
    ax.set_ylim(-(len(result.modes) - 1) * gap - 2 * amplitude * total, 2 * amplitude * total)
    ax.set_aspect("equal", adjustable="box")
    ax.set_yticks([])
    ax.set_xlabel(rf"$x / {units.length_symbol}$")
    ax.set_title(f"buckling modes, {chain.n} links ({chain.tip} tip)", fontsize=10)
    return ax


@dataclass(frozen=True, eq=False)
class EnergyCurve:
    """One curve of an energy plot: ``energy : (m,)`` against ``deflection : (m,)``.

    ``label`` names the curve (e.g. the force).  Local minima of the curve are the
    stable equilibria at that load, local maxima the unstable ones.
    """

    label: str
    deflection: FloatArray
    energy: FloatArray


def _interior_extrema(values: FloatArray) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    d = np.diff(values)
    minima = np.flatnonzero((d[:-1] < 0) & (d[1:] >= 0)) + 1
    maxima = np.flatnonzero((d[:-1] > 0) & (d[1:] <= 0)) + 1
    return minima, maxima


def plot_energy_curves(
    curves: Iterable[EnergyCurve],
    ax: Any = None,
    *,
    xlabel: str = r"deflection $\Delta / L$",
    ylabel: str = r"potential energy $V / k$",
    mark_extrema: bool = True,
) -> Any:
    """Energy curves (Fig. 2b, 3b, 9 of the paper), local minima and maxima marked.

    Minima (stable equilibria) get the stable colour and a filled circle, maxima
    (unstable) the unstable colour and an open triangle; extrema at the ends of a curve
    are not marked (they are not equilibria of the plotted range).

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = _axes(ax)
    cycle = [c["color"] for c in _color_cycle()]
    marked = {"min": False, "max": False}
    items = list(curves)
    for i, curve in enumerate(items):  # every curve first, then the markers: one legend order everywhere
        x = np.asarray(curve.deflection, dtype=float)
        v = np.asarray(curve.energy, dtype=float)
        if x.shape != v.shape or x.ndim != 1:
            raise InputError("curves", curve.label, "deflection and energy must be 1-D arrays of one size")
        ax.plot(x, v, color=cycle[i % len(cycle)], linewidth=1.4, label=curve.label)
    for curve in items:
        x = np.asarray(curve.deflection, dtype=float)
        v = np.asarray(curve.energy, dtype=float)
        if not mark_extrema or x.size < 3:
            continue
        minima, maxima = _interior_extrema(v)
        if minima.size:
            ax.plot(
                x[minima],
                v[minima],
                linestyle="none",
                marker="o",
                color=STABLE["color"],
                markersize=6,
                label=None if marked["min"] else "minimum (stable)",
                zorder=5,
            )
            marked["min"] = True
        if maxima.size:
            ax.plot(
                x[maxima],
                v[maxima],
                linestyle="none",
                marker="^",
                markerfacecolor="none",
                markeredgecolor=UNSTABLE["color"],
                markersize=7,
                label=None if marked["max"] else "maximum (unstable)",
                zorder=5,
            )
            marked["max"] = True
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    handles, names = ax.get_legend_handles_labels()
    rank = {"minimum (stable)": 1, "maximum (unstable)": 2}
    order = sorted(range(len(names)), key=lambda i: rank.get(names[i], 0))
    ax.legend([handles[i] for i in order], [names[i] for i in order], fontsize=8, loc="best")
    return ax


def plot_energy_map(
    energy_map: Any,
    ax: Any = None,
    *,
    levels: int | Sequence[float] = 30,
    colorbar: bool = True,
) -> Any:
    """Contour map of an energy landscape with its critical points marked.

    ``energy_map`` is a :class:`stiffchain.search.energy_map.EnergyMap` or any object with
    grid axes ``x : (nx,)`` and ``y : (ny,)``, values ``energy : (ny, nx)`` (``nan``
    where the coordinates are unreachable), optional ``x_label``/``y_label``, and
    ``critical_points``: items with ``kind`` in {"minimum", "maximum", "saddle"} and
    coordinates ``x``, ``y`` (or ``coordinates``).  The axes span the reachable cells
    (and the critical points), not the whole grid: a thin reachable band fills the panel.
    ``levels`` is a number of levels or the level values (the same values give two maps
    one colour scale).

    Returns
    -------
    matplotlib.axes.Axes
    """
    x, y, energy = _map_arrays(energy_map)
    ax = _axes(ax)
    finite = np.isfinite(energy)
    if not finite.any():
        ax.text(0.5, 0.5, "no reachable configuration", ha="center", va="center", transform=ax.transAxes)
        return ax
    filled = ax.contourf(x, y, np.ma.masked_invalid(energy), levels=levels, cmap="cividis")
    ax.contour(x, y, np.ma.masked_invalid(energy), levels=levels, colors="white", linewidths=0.3, alpha=0.5)
    if colorbar:
        ax.figure.colorbar(filled, ax=ax, label=getattr(energy_map, "energy_label", r"strain energy $E / k$"))
    seen: set[str] = set()
    points = list(getattr(energy_map, "critical_points", ()) or ())
    size, edge = (10.0, 1.0) if len(points) <= 12 else (4.0, 0.3)  # a dx-phi map has one per row
    for point in points:
        kind = str(getattr(point, "kind", ""))
        spec = CRITICAL_MARKERS.get(kind, {"marker": "x", "color": "gray", "label": kind})
        px, py = critical_point_xy(point)
        ax.plot(
            [px],
            [py],
            linestyle="none",
            marker=spec["marker"],
            color=spec["color"],
            markersize=size,
            markeredgecolor="white",
            markeredgewidth=edge,
            label=spec["label"] if kind not in seen else None,
            zorder=5,
        )
        seen.add(kind)
    (x_low, x_high), (y_low, y_high) = reachable_extent(x, y, energy)
    xs, ys = zip(*(critical_point_xy(p) for p in points), strict=True) if points else ((), ())
    ax.set_xlim(min([x_low, *xs]), max([x_high, *xs]))
    ax.set_ylim(min([y_low, *ys]), max([y_high, *ys]))
    ax.set_xlabel(getattr(energy_map, "x_label", "x"))
    ax.set_ylabel(getattr(energy_map, "y_label", "y"))
    if seen:
        handles, names = ax.get_legend_handles_labels()
        rank = [spec["label"] for spec in CRITICAL_MARKERS.values()]  # minimum, maximum, saddle
        order = sorted(
            range(len(names)), key=lambda i: rank.index(names[i]) if names[i] in rank else len(rank)
        )
        ax.legend(
            [handles[i] for i in order], [names[i] for i in order], fontsize=8, loc="best", framealpha=0.85
        )
    return ax


def reachable_extent(
    x: FloatArray, y: FloatArray, energy: FloatArray
) -> tuple[tuple[float, float], tuple[float, float]]:
    """``((x_low, x_high), (y_low, y_high))``: the box of the finite cells of ``energy : (ny, nx)``,
    widened by one grid step on each side (clipped to the grid).

    >>> e = np.full((5, 5), np.nan); e[1:3, 2] = 0.0
    >>> reachable_extent(np.arange(5.0), np.arange(5.0), e)
    ((1.0, 3.0), (0.0, 3.0))
    """
    finite = np.isfinite(energy)
    cols = np.flatnonzero(finite.any(axis=0))
    rows = np.flatnonzero(finite.any(axis=1))
    if not cols.size:
        return (float(x[0]), float(x[-1])), (float(y[0]), float(y[-1]))

    def span(axis: FloatArray, idx: NDArray[np.intp]) -> tuple[float, float]:
        low, high = max(int(idx[0]) - 1, 0), min(int(idx[-1]) + 1, axis.size - 1)
        return float(axis[low]), float(axis[high])

    return span(x, cols), span(y, rows)


def _map_arrays(energy_map: Any) -> tuple[FloatArray, FloatArray, FloatArray]:
    try:
        x = np.asarray(energy_map.x, dtype=float)
        y = np.asarray(energy_map.y, dtype=float)
        energy = np.asarray(energy_map.energy, dtype=float)
    except AttributeError as exc:
        raise InputError(
            "energy_map", type(energy_map).__name__, "needs grid axes x, y and an energy array"
        ) from exc
    if energy.shape != (y.size, x.size):
        raise InputError(
            "energy_map", energy.shape, f"energy must have shape (ny, nx) = ({y.size}, {x.size})"
        )
    return x, y, energy


def critical_point_xy(point: Any) -> tuple[float, float]:
    """Map coordinates ``(x, y)`` of a critical point: its ``x``, ``y`` or its ``coordinates``.

    >>> from types import SimpleNamespace
    >>> critical_point_xy(SimpleNamespace(coordinates=(0.5, -1.0)))
    (0.5, -1.0)
    """
    if hasattr(point, "x") and hasattr(point, "y"):
        return float(point.x), float(point.y)
    coords: ArrayLike = point.coordinates
    c = np.asarray(coords, dtype=float)
    return float(c[0]), float(c[1])


ELLIPSE_SIZE = 0.12  # the median ellipse's longest semi-axis, as a fraction of the drawing's extent
ELLIPSE_CLIP = 3.0  # ellipses longer than this many median ones are drawn cut to it (dotted)


def compliance_ellipse(compliance: ArrayLike, points: int = 73) -> FloatArray:
    """The ellipse ``d^T C^{-1} d = 1`` of a 2x2 compliance ``C``, as ``(points, 2)`` offsets.

    Its semi-axes lie along the principal directions with lengths ``sqrt`` of the principal
    compliances: the tip displacements ``d`` with ``d^T K d = 1`` (half a unit of elastic energy
    in the loaded stiffness ``K``).  A direction of zero compliance (a rigid one) gives a flat ellipse.

    >>> e = compliance_ellipse([[4.0, 0.0], [0.0, 1.0]])
    >>> round(float(e[:, 0].max()), 12), round(float(e[:, 1].max()), 3)
    (2.0, 1.0)
    """
    c = np.asarray(compliance, dtype=float)
    if c.shape != (2, 2) or not np.all(np.isfinite(c)):
        raise InputError("compliance", c.tolist(), "must be a finite 2x2 matrix")
    values, vectors = np.linalg.eigh(0.5 * (c + c.T))
    semi = np.sqrt(np.clip(values, 0.0, None))
    t = np.linspace(0.0, 2.0 * np.pi, points)
    circle = np.stack([np.cos(t), np.sin(t)], axis=1)
    out: FloatArray = (circle * semi) @ vectors.T
    return out


def plot_compliance_ellipses(
    tips: ArrayLike,
    compliances: Sequence[ArrayLike | None],
    stable: Sequence[bool] | None = None,
    *,
    chain: Chain | None = None,
    shapes: Sequence[ArrayLike] = (),
    scale: float | None = None,
    path: ArrayLike | None = None,
    ax: Any = None,
) -> Any:
    """Compliance ellipses of the tip drawn at the tip positions along a path.

    Parameters
    ----------
    tips : (k, 2)
        Tip positions.
    compliances
        The 2x2 tip compliance at each (``None`` where there is none, e.g. at a bifurcation:
        that point is marked, not drawn).
    stable
        Stability of each point (solid blue or dashed red ellipses); default all stable.
    chain
        The chain, for the axis units (:func:`chain_units`); default lengths as given.
    shapes
        Joint positions ``(n + 1, 2)`` of chain shapes to draw faintly beneath.
    scale
        Length per ``sqrt(compliance)`` unit; default: the median ellipse's longest semi-axis
        is :data:`ELLIPSE_SIZE` of the drawing's extent.  One scale for every ellipse, so
        their sizes compare; one longer than :data:`ELLIPSE_CLIP` median ones (near a
        bifurcation the compliance grows without bound) is drawn shrunk to that, dotted.
    path : (p, 2), optional
        The whole tip path to draw as a line (default the line through ``tips``).

    Returns
    -------
    matplotlib.axes.Axes
        With ``ax.compliance_scale`` set to the scale used.
    """
    xy = np.asarray(tips, dtype=float).reshape(-1, 2)
    if len(compliances) != xy.shape[0]:
        raise InputError("compliances", len(compliances), f"must have one entry per tip ({xy.shape[0]})")
    flags = [True] * xy.shape[0] if stable is None else [bool(s) for s in stable]
    unit = chain_units(chain).length if chain is not None else 1.0
    symbol = chain_units(chain).length_symbol if chain is not None else ""
    ax = _axes(ax)
    for shape in shapes:
        joints = np.asarray(shape, dtype=float) / unit
        ax.plot(joints[:, 0], joints[:, 1], color="0.8", linewidth=1.0, zorder=1)
    ellipses = [None if c is None else compliance_ellipse(c) for c in compliances]
    sizes = [float(np.max(np.hypot(e[:, 0], e[:, 1]))) for e in ellipses if e is not None]
    typical = float(np.median(sizes)) if sizes else 0.0
    extent = float(np.ptp(np.vstack([xy, *(np.asarray(s, dtype=float) for s in shapes)]), axis=0).max())
    extent = extent if extent > 0 else (chain.total_length if chain is not None else 1.0)
    used = scale if scale is not None else (ELLIPSE_SIZE * extent / typical if typical > 0 else 1.0)
    longest = ELLIPSE_CLIP * (typical if typical > 0 else max(sizes, default=1.0))
    line = xy if path is None else np.asarray(path, dtype=float).reshape(-1, 2)
    ax.plot(line[:, 0] / unit, line[:, 1] / unit, color="0.45", linewidth=1.0, zorder=2, label="tip path")
    for shown in sorted(set(flags), reverse=True):
        ax.plot([], [], **stability_style(shown), label="stable" if shown else "unstable")
    missing = cut = False
    for tip, ellipse, ok in zip(xy, ellipses, flags, strict=True):
        if ellipse is None:
            ax.plot(tip[0] / unit, tip[1] / unit, marker="x", color="black", linestyle="none", zorder=4)
            missing = True
            continue
        size = float(np.max(np.hypot(ellipse[:, 0], ellipse[:, 1])))
        style = stability_style(ok)
        if scale is None and size > longest:
            ellipse = ellipse * (longest / size)
            style.update(linestyle=":")
            cut = True
        outline = (tip + used * ellipse) / unit
        ax.plot(outline[:, 0], outline[:, 1], zorder=3, **style)
    if missing:
        ax.plot([], [], marker="x", color="black", linestyle="none", label="no compliance (singular)")
    if cut:
        ax.plot([], [], color="0.35", linestyle=":", label=f"shrunk to {ELLIPSE_CLIP:g}x the median")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(rf"$x / {symbol}$" if symbol else "x")
    ax.set_ylabel(rf"$y / {symbol}$" if symbol else "y")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best", framealpha=0.85)
    ax.compliance_scale = used
    return ax
