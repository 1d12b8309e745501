"""An interactive explorer: one self-contained HTML page per chain (Plotly).

:func:`explore` computes what the page shows: the chain's path (the followed
force-deflection curve of a roller chain, or the load-controlled path of a
:class:`~stiffchain.mechanics.loading.LoadCase`), its events, the buckling modes of a
straight chain and, for three- and four-link roller chains, energy maps along the path.
:func:`explorer_figure` draws it with Plotly, one frame per path point, driven by a
slider that moves the drawn chain and a marker along the force-deflection and stiffness
curves (stable solid blue, unstable dashed red, the plotting module's colours);
:func:`explorer_page` wraps the figure and a short header into one HTML page with
Plotly's script inlined, so it works offline from a file.

Every string that can come from a model file (name, description) is HTML-escaped before it
reaches the page or a Plotly text, which Plotly would otherwise read as markup.
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from stiffchain.continuation import curve
from stiffchain.continuation.followed_curve import default_dx_max
from stiffchain.continuation.loaded import load_path
from stiffchain.critical.modes import BucklingResult, buckling, mode_count
from stiffchain.errors import ConvergenceError, InputError
from stiffchain.mechanics.loading import LoadCase
from stiffchain.model.chain import Chain
from stiffchain.model.kinematics import joint_positions
from stiffchain.plotting import EVENT_MARKERS, STABLE, UNSTABLE, chain_units, units_caption
from stiffchain.search.energy_map import EnergyMap, energy_map

__all__ = ["DIV_ID", "ExplorerData", "ExplorerFrame", "explore", "explorer_figure", "explorer_page"]

FloatArray = NDArray[np.float64]
Control = Literal["displacement", "force"]

DIV_ID = "stiffchain-explorer"  # the id of the figure's element: document.getElementById(DIV_ID).data
MAX_MODES = 4  # buckling modes drawn for a straight chain
MAP_FRAMES = 7  # four-link energy maps computed along the path (each slider position shows the nearest)
MAP_GRID = 31  # grid points per axis of a four-link map
PLOTLY_SYMBOLS = {  # matplotlib markers of plotting.EVENT_MARKERS in Plotly's names
    "o": "circle",
    "^": "triangle-up",
    "s": "square",
    "D": "diamond",
    "*": "star",
    "X": "x",
}
CRITICAL_STYLE = {  # energy-map critical points: Plotly symbol and colour
    "minimum": ("circle", STABLE["color"]),
    "maximum": ("triangle-up", UNSTABLE["color"]),
    "saddle": ("x", "#e66101"),
}


@dataclass(frozen=True, eq=False)
class ExplorerFrame:
    """One slider position: a path point in the page's units (lengths / ``L``, forces / ``k/L``).

    Attributes
    ----------
    control : float
        The slider's value: the shortening ``dx / L``, or the load factor.
    shape : (n + 1, 2)
        Base, joints and tip.
    deflection, force : float
        The point on the force-deflection panel (compression ``-f_x`` against ``dx``; load
        factor against the tip's displacement under load control).
    stiffness : float
        The point's stiffness (``k_xx``, or the weakest principal loaded stiffness); ``nan``
        where none was computed or it is infinite.
    stable : bool
    map_slot : int or None
        The energy map shown at this position (an index into :attr:`ExplorerData.maps`).
    """

    control: float
    shape: FloatArray
    deflection: float
    force: float
    stiffness: float
    stable: bool
    map_slot: int | None = None


@dataclass(frozen=True, eq=False)
class ExplorerData:
    """Everything an explorer page shows, computed by :func:`explore` (plain data, no Plotly).

    ``events`` holds ``(kind, deflection, force, detail)`` in the frames' units; ``maps`` the
    energy maps (one ``dx-phi`` map for three links, one ``q1-q2`` map per slot for four);
    ``notes`` what the page could not show and why.
    """

    chain: Chain
    name: str
    description: str
    control: Control
    frames: tuple[ExplorerFrame, ...]
    events: tuple[tuple[str, float, float, str], ...]
    modes: BucklingResult | None
    maps: tuple[EnergyMap, ...]
    message: str
    notes: tuple[str, ...] = field(default=())


def explore(
    chain: Chain,
    case: LoadCase | None = None,
    *,
    name: str = "chain",
    description: str = "",
    dx_max: float | None = None,
    points: int = 41,
    load_max: float = 1.0,
    steps: int = 100,
    map_frames: int = MAP_FRAMES,
) -> ExplorerData:
    """Compute the path, events, modes and energy maps of an explorer page for ``chain``.

    Parameters
    ----------
    chain
        The chain; without ``case`` it needs a roller tip (the followed curve of
        :func:`stiffchain.continuation.curve`).
    case
        A load case: the page follows the load-controlled path
        (:func:`stiffchain.continuation.loaded.load_path`) from 0 to ``load_max``.
    name, description
        Shown in the page's header (escaped there).
    dx_max, points
        The shortenings of the followed curve (default half the chain length, 41 points).
    load_max, steps
        The load-controlled path's end and nominal steps.
    map_frames
        Four-link energy maps computed along the path (each costs about 0.3 s).

    Returns
    -------
    ExplorerData

    Examples
    --------
    >>> from stiffchain.model.chain import Chain
    >>> data = explore(Chain.uniform(4, length=1.0, stiffness=1.0), dx_max=1.0, points=5, map_frames=2)
    >>> len(data.frames), data.events[0][0], len(data.modes.modes), len(data.maps)
    (6, 'bifurcation', 3, 2)
    """
    units = chain_units(chain)
    notes: list[str] = []
    if case is None:
        if chain.tip != "roller":
            raise InputError(
                "tip", chain.tip, "the explorer's shortening path needs a roller tip; give loads"
            )
        if not 3 <= points <= 2000:
            raise InputError("points", points, "must be a whole number from 3 to 2000")
        branch = curve(chain, dx_max=default_dx_max(chain) if dx_max is None else dx_max, points=points)
        if len(branch.points) < 2:
            raise ConvergenceError(f"no path to explore: {branch.message}")
        frames = [
            ExplorerFrame(
                control=p.dx / units.length,
                shape=joint_positions(chain.link_lengths, p.joint_angles) / units.length,
                deflection=p.dx / units.length,
                force=-p.fx / units.force,
                stiffness=_finite(p.tangent_stiffness / (units.force / units.length)),
                stable=p.stable,
            )
            for p in branch.points
        ]
        events = tuple(
            (e.kind, e.dx / units.length, -e.fx / units.force, e.detail)
            for e in branch.events
            if math.isfinite(e.dx) and math.isfinite(e.fx)
        )
        message = branch.message
    else:
        path = load_path(chain, case, load_max=load_max, steps=steps)
        if len(path.points) < 2:
            raise ConvergenceError(f"no path to explore: {path.message}")
        start = path.points[0].tip

        def moved(tip: FloatArray) -> float:
            return float(np.hypot(*(np.asarray(tip) - start))) / units.length

        frames = [
            ExplorerFrame(
                control=p.load_factor,
                shape=joint_positions(chain.link_lengths + p.extensions, p.joint_angles) / units.length,
                deflection=moved(p.tip),
                force=p.load_factor,
                stiffness=_finite(
                    p.stiffness.principal_stiffness[0] / (units.force / units.length)
                    if p.stiffness is not None
                    else math.nan
                ),
                stable=p.stable,
            )
            for p in path.points
        ]
        events = tuple((e.kind, moved(e.point.tip), e.load_factor, e.detail) for e in path.events)
        message = path.message
    modes = None
    if chain.is_straight and chain.axially_rigid and mode_count(chain) > 0:
        modes = buckling(chain, modes=min(MAX_MODES, mode_count(chain)))
    elif not chain.is_straight:
        notes.append("buckling modes: the chain is not straight")
    maps: list[EnergyMap] = []
    if chain.n in (3, 4) and case is None and chain.axially_rigid:
        frames, maps = _with_maps(chain, frames, units.length, map_frames)
    else:
        notes.append("energy map: only for three- and four-link rigid chains under a shortening (roller tip)")
    return ExplorerData(
        chain=chain,
        name=name,
        description=description,
        control="displacement" if case is None else "force",
        frames=tuple(frames),
        events=events,
        modes=modes,
        maps=tuple(maps),
        message=message,
        notes=tuple(notes),
    )


def _finite(value: float) -> float:
    return float(value) if math.isfinite(value) else math.nan


def _with_maps(
    chain: Chain, frames: list[ExplorerFrame], length: float, count: int
) -> tuple[list[ExplorerFrame], list[EnergyMap]]:
    """Energy maps along the path and each frame's slot: one ``dx-phi`` map (three links), or
    ``count`` ``q1-q2`` maps at evenly spaced frames (four links), each frame showing the nearest."""
    dxs = np.array([f.control * length for f in frames])
    # a fully stretched chain (a straight one at dx = 0) has one configuration: no map there
    reach = np.array([float(np.hypot(*f.shape[-1])) * length for f in frames])
    usable = [i for i in range(len(frames)) if reach[i] < (1 - 1e-3) * chain.total_length]
    if not usable:
        return frames, []
    if chain.n == 3:
        low, high = float(dxs[usable].min()), float(dxs[usable].max())
        if high - low <= 0:
            return frames, []
        maps = [
            energy_map(chain, dx=(low, high), coordinates="dx-phi", grid=(max(5, min(len(usable), 21)), 91))
        ]
        slots = [0] * len(frames)
    else:
        spots = np.rint(np.linspace(0, len(usable) - 1, max(1, min(count, len(usable)))))
        picked = sorted({usable[int(i)] for i in spots})
        maps = [energy_map(chain, dx=float(dxs[i]), grid=MAP_GRID) for i in picked]
        slots = [int(np.argmin([abs(i - j) for j in picked])) for i in range(len(frames))]
    out = [
        ExplorerFrame(f.control, f.shape, f.deflection, f.force, f.stiffness, f.stable, slot)
        for f, slot in zip(frames, slots, strict=True)
    ]
    return out, maps


def _runs(frames: Sequence[ExplorerFrame], value: str) -> tuple[list[float | None], ...]:
    """Stable and unstable pieces of one curve as x/y lists broken by ``None`` (Plotly's gaps)."""
    out: dict[bool, tuple[list[float | None], list[float | None]]] = {True: ([], []), False: ([], [])}
    for i, f in enumerate(frames):
        for stable in (True, False):
            xs, ys = out[stable]
            if f.stable == stable or (i > 0 and frames[i - 1].stable == stable):  # join the runs
                y = getattr(f, value)
                xs.append(f.deflection if value == "force" else f.control)
                ys.append(None if not math.isfinite(y) else y)
            elif xs and xs[-1] is not None:
                xs.append(None)
                ys.append(None)
    return out[True][0], out[True][1], out[False][0], out[False][1]


def _plain(values: Any) -> list[float | None]:
    return [float(v) if math.isfinite(v) else None for v in np.asarray(values, dtype=float).ravel()]


def _z(emap: EnergyMap) -> list[list[float | None]]:
    return [_plain(row) for row in emap.energy]


def explorer_figure(data: ExplorerData) -> Any:
    """The explorer as a Plotly figure: panels, one frame per path point and the slider.

    Traces are named (``"chain"``, ``"marker on curve"``, ``"marker on stiffness"``,
    ``"critical points"``, ...) so that a page's script or a test can find them in the
    figure's ``data``.
    """
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    units = chain_units(data.chain)
    panels = ["chain", "curve", "stiffness"]
    if data.modes is not None:
        panels.append("modes")
    if data.maps:
        panels.append("map")
    rows = (len(panels) + 1) // 2
    force_control = data.control == "force"
    titles = {
        "chain": "the chain at the slider's position",
        "curve": "load factor against tip displacement" if force_control else "force-deflection",
        "stiffness": "weakest loaded stiffness" if force_control else "tangent stiffness k_xx",
        "modes": "buckling modes of the straight chain",
        "map": "energy over shortening and base angle" if data.chain.n == 3 else "energy map at the slider",
    }
    fig = make_subplots(
        rows=rows,
        cols=2,
        subplot_titles=[titles[p] for p in panels],
        horizontal_spacing=0.1,
        vertical_spacing=0.12 if rows > 1 else 0.1,
    )
    where = {p: (i // 2 + 1, i % 2 + 1) for i, p in enumerate(panels)}
    index: dict[str, int] = {}

    def add(panel: str, trace: Any, key: str | None = None) -> None:
        row, col = where[panel]
        fig.add_trace(trace, row=row, col=col)
        if key is not None:
            index[key] = len(fig.data) - 1

    frames = data.frames
    first = frames[0]
    ls, fs = units.length_symbol, units.force_symbol
    stable_line = {"color": STABLE["color"], "width": 2}
    unstable_line = {"color": UNSTABLE["color"], "width": 1.5, "dash": "dash"}

    # the chain: unloaded, the tip's path, the current shape
    tip_path = np.array([f.shape[-1] for f in frames])
    add(
        "chain",
        go.Scatter(
            x=_plain(first.shape[:, 0]),
            y=_plain(first.shape[:, 1]),
            name="unloaded",
            mode="lines",
            line={"color": "#bbbbbb", "width": 1},
        ),
    )
    add(
        "chain",
        go.Scatter(
            x=_plain(tip_path[:, 0]),
            y=_plain(tip_path[:, 1]),
            name="tip path",
            mode="lines",
            line={"color": "#999999", "width": 1, "dash": "dot"},
        ),
    )
    add("chain", _chain_trace(go, first), "chain")
    extent = np.concatenate([f.shape for f in frames])
    pad = 0.08 * float(np.ptp(extent[:, 0]) + np.ptp(extent[:, 1]) + 1e-12)
    row, col = where["chain"]
    fig.update_xaxes(
        title_text=f"x / {ls}", range=[extent[:, 0].min() - pad, extent[:, 0].max() + pad], row=row, col=col
    )
    fig.update_yaxes(
        title_text=f"y / {ls}",
        range=[extent[:, 1].min() - pad, extent[:, 1].max() + pad],
        scaleanchor=f"x{_axis(where, 'chain')}",
        row=row,
        col=col,
    )

    # force-deflection and stiffness, with their markers
    for panel, value in (("curve", "force"), ("stiffness", "stiffness")):
        sx, sy, ux, uy = _runs(frames, value)
        add(
            panel,
            go.Scatter(
                x=sx,
                y=sy,
                mode="lines",
                line=stable_line,
                name="stable",
                legendgroup="stable",
                showlegend=panel == "curve",
            ),
        )
        add(
            panel,
            go.Scatter(
                x=ux,
                y=uy,
                mode="lines",
                line=unstable_line,
                name="unstable",
                legendgroup="unstable",
                showlegend=panel == "curve",
            ),
        )
    for kind in dict.fromkeys(e[0] for e in data.events):
        style = EVENT_MARKERS.get(kind, {"marker": "o", "color": "black", "label": kind})
        chosen = [e for e in data.events if e[0] == kind]
        add(
            "curve",
            go.Scatter(
                x=[e[1] for e in chosen],
                y=[e[2] for e in chosen],
                mode="markers",
                name=style["label"],
                marker={
                    "symbol": PLOTLY_SYMBOLS.get(style["marker"], "circle"),
                    "size": 11,
                    "color": style["color"],
                    "line": {"width": 1, "color": "white"},
                },
                text=[html.escape(e[3]) for e in chosen],
                hovertemplate="%{text}<extra>" + kind + "</extra>",
            ),
        )
    add("curve", _marker(go, first.deflection, first.force, first.stable, "marker on curve"), "curve marker")
    add(
        "stiffness",
        _marker(go, first.control, first.stiffness, first.stable, "marker on stiffness"),
        "stiffness marker",
    )
    row, col = where["curve"]
    if force_control:
        fig.update_xaxes(title_text=f"|tip displacement| / {ls}", row=row, col=col)
        fig.update_yaxes(title_text="load factor", row=row, col=col)
    else:
        fig.update_xaxes(title_text=f"shortening dx / {ls}", row=row, col=col)
        fig.update_yaxes(title_text=f"compression -f_x / ({fs})", row=row, col=col)
    row, col = where["stiffness"]
    fig.update_xaxes(title_text="load factor" if force_control else f"dx / {ls}", row=row, col=col)
    fig.update_yaxes(title_text=f"stiffness / ({units.stiffness_symbol})", row=row, col=col)

    if data.modes is not None:
        _add_modes(go, data, add, units.length)
        row, col = where["modes"]
        fig.update_xaxes(title_text=f"x / {ls}", row=row, col=col)
        fig.update_yaxes(showticklabels=False, row=row, col=col)

    if data.maps:
        _add_map(go, data, add, first, units.length)
        row, col = where["map"]
        emap = data.maps[0]
        fig.update_xaxes(title_text=_plain_label(emap.x_label), row=row, col=col)
        fig.update_yaxes(title_text=_plain_label(emap.y_label), row=row, col=col)

    moving = [index["chain"], index["curve marker"], index["stiffness marker"]]
    if "map" in index:
        moving += [index["map"], index["critical points"]]
    if "map line" in index:
        moving.append(index["map line"])
    fig.frames = [
        go.Frame(name=str(i), traces=moving, data=_frame_data(go, data, f)) for i, f in enumerate(frames)
    ]
    label = "load factor = " if force_control else f"dx / {ls} = "
    fig.update_layout(
        height=400 * rows + 120,
        margin={"t": 110, "b": 60},
        legend={"orientation": "h", "x": 0.0, "y": 0.995, "yanchor": "top", "yref": "container"},
        sliders=[
            {
                "active": 0,
                "currentvalue": {"prefix": label},
                "pad": {"t": 50},
                "steps": [
                    {
                        "label": f"{f.control:.4g}",
                        "method": "animate",
                        "args": [
                            [str(i)],
                            {
                                "mode": "immediate",
                                "frame": {"duration": 0, "redraw": True},
                                "transition": {"duration": 0},
                            },
                        ],
                    }
                    for i, f in enumerate(frames)
                ],
            }
        ],
    )
    return fig


def _axis(where: dict[str, tuple[int, int]], panel: str) -> str:
    """Plotly's axis suffix ('' for the first) of a panel in the two-column grid."""
    row, col = where[panel]
    number = (row - 1) * 2 + col
    return "" if number == 1 else str(number)


def _plain_label(label: str) -> str:
    """An axis label without matplotlib's TeX dollars."""
    return label.replace("$", "").replace("\\", "")


def _chain_trace(go: Any, frame: ExplorerFrame) -> Any:
    style = STABLE if frame.stable else UNSTABLE
    return go.Scatter(
        x=_plain(frame.shape[:, 0]),
        y=_plain(frame.shape[:, 1]),
        mode="lines+markers",
        name="chain",
        line={"color": style["color"], "width": 3},
        marker={"size": 8, "color": style["color"]},
    )


def _marker(go: Any, x: float, y: float, stable: bool, name: str) -> Any:
    color = STABLE["color"] if stable else UNSTABLE["color"]
    return go.Scatter(
        x=[x],
        y=[y if math.isfinite(y) else None],
        mode="markers",
        name=name,
        showlegend=False,
        marker={"size": 14, "color": color, "line": {"width": 2, "color": "black"}},
    )


def _add_modes(go: Any, data: ExplorerData, add: Any, length: float) -> None:
    """The modes, linearised and stacked (as :func:`stiffchain.plotting.plot_mode_shapes` draws them)."""
    assert data.modes is not None
    chain = data.chain
    force = chain_units(chain).force
    total = chain.total_length / length
    gap = 0.6 * total
    for i, mode in enumerate(data.modes.modes):
        lateral = np.cumsum(chain.link_lengths * np.cumsum(mode.joint_angles))
        mu = 0.15 * chain.total_length / max(float(np.max(np.abs(lateral))), 1e-300)
        x = np.concatenate([[0.0], np.cumsum(chain.link_lengths)]) / length
        y = np.concatenate([[0.0], mu * lateral]) / length - i * gap
        style = STABLE if mode.stable else UNSTABLE
        add(
            "modes",
            go.Scatter(
                x=_plain(x),
                y=_plain(y),
                mode="lines+markers+text",
                text=[""] * chain.n + [f"mode {i + 1}: {mode.shape}, P = {mode.load / force:.4f}"],
                textposition="top left",
                showlegend=False,
                name=f"mode {i + 1}: {mode.shape}, P = {mode.load / force:.4f}",
                line={"color": style["color"], "width": 2, "dash": "solid" if mode.stable else "dash"},
            ),
        )


def _add_map(go: Any, data: ExplorerData, add: Any, first: ExplorerFrame, length: float) -> None:
    emap = data.maps[first.map_slot or 0]
    add(
        "map",
        go.Contour(
            x=_plain(emap.x),
            y=_plain(emap.y),
            z=_z(emap),
            name="energy",
            ncontours=30,
            colorscale="Viridis",
            showscale=False,
            line={"width": 0.5},
        ),
        "map",
    )
    xs, ys, symbols, colors = _critical(data, first, length)
    add(
        "map",
        go.Scatter(
            x=xs,
            y=ys,
            mode="markers",
            name="critical points",
            showlegend=False,
            marker={"symbol": symbols, "color": colors, "size": 12, "line": {"width": 1.5, "color": "white"}},
        ),
        "critical points",
    )
    if data.chain.n == 3:
        add(
            "map",
            go.Scatter(
                x=[first.control * length] * 2,
                y=[float(emap.y.min()), float(emap.y.max())],
                mode="lines",
                name="slider's dx",
                showlegend=False,
                line={"color": "black", "width": 2, "dash": "dash"},
            ),
            "map line",
        )


def _critical(
    data: ExplorerData, frame: ExplorerFrame, length: float
) -> tuple[list[float], list[float], list[str], list[str]]:
    """The critical points shown at ``frame``: all of its four-link map, or the three-link map's column."""
    emap = data.maps[frame.map_slot or 0]
    points = list(emap.critical_points)
    if data.chain.n == 3:
        column = float(emap.x[int(np.argmin(np.abs(emap.x - frame.control * length)))])
        points = [c for c in points if abs(c.coordinates[0] - column) <= 1e-9 * (1 + abs(column))]
    xs = [float(c.coordinates[0]) for c in points]
    ys = [float(c.coordinates[1]) for c in points]
    return xs, ys, [CRITICAL_STYLE[c.kind][0] for c in points], [CRITICAL_STYLE[c.kind][1] for c in points]


def _frame_data(go: Any, data: ExplorerData, frame: ExplorerFrame) -> list[Any]:
    """The moving traces at one slider position, in the order of the frame's ``traces``."""
    out = [
        _chain_trace(go, frame),
        _marker(go, frame.deflection, frame.force, frame.stable, "marker on curve"),
        _marker(go, frame.control, frame.stiffness, frame.stable, "marker on stiffness"),
    ]
    if data.maps:
        length = chain_units(data.chain).length
        emap = data.maps[frame.map_slot or 0]
        out.append(go.Contour(z=_z(emap), x=_plain(emap.x), y=_plain(emap.y)))
        xs, ys, symbols, colors = _critical(data, frame, length)
        out.append(go.Scatter(x=xs, y=ys, marker={"symbol": symbols, "color": colors}))
        if data.chain.n == 3:
            out.append(
                go.Scatter(x=[frame.control * length] * 2, y=[float(emap.y.min()), float(emap.y.max())])
            )
    return out


_CSS = (
    "body{font-family:system-ui,sans-serif;margin:1.2em;color:#222}h1{font-size:1.4em;margin:0}"
    "p{max-width:60em}table{border-collapse:collapse;font-size:0.9em}"
    "td,th{border:1px solid #ccc;padding:2px 8px;text-align:left}.small{color:#555;font-size:0.85em}"
)


def explorer_page(data: ExplorerData, *, figure: Any = None) -> str:
    """One self-contained HTML page: an escaped header, the event table and the figure.

    Plotly's script is inlined (no network, no server); every string of ``data`` is
    HTML-escaped (``html.escape``) and Plotly's JSON escapes ``<`` and ``/``.
    """
    fig = explorer_figure(data) if figure is None else figure
    body = fig.to_html(full_html=False, include_plotlyjs=True, div_id=DIV_ID, auto_play=False)
    e = html.escape
    control = "load factor (load control)" if data.control == "force" else "tip shortening (roller)"
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>{e(data.name)}: stiffchain explorer</title><style>{_CSS}</style></head><body>",
        f"<h1>{e(data.name)}</h1>",
    ]
    if data.description:
        parts.append(f"<p>{e(data.description)}</p>")
    parts.append(
        f"<p class='small'>{data.chain.n} links, {e(data.chain.tip)} tip; the slider moves along the path "
        f"in {e(control)}: {len(data.frames)} points; path: {e(data.message)}. Stable states blue and solid, "
        f"unstable red and dashed. {e(units_caption(data.chain))}.</p>"
    )
    if data.events:
        rows = "".join(
            f"<tr><td>{e(kind)}</td><td>{x:.6g}</td><td>{y:.6g}</td><td>{e(detail)}</td></tr>"
            for kind, x, y, detail in data.events
        )
        head = "load factor" if data.control == "force" else "force"
        parts.append(
            f"<table><tr><th>event</th><th>deflection</th><th>{head}</th><th>detail</th></tr>{rows}</table>"
        )
    parts.extend(f"<p class='small'>not shown: {e(n)}</p>" for n in data.notes)
    parts.append(body)
    parts.append("</body></html>")
    return "\n".join(parts)
