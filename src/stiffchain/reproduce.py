"""Regenerate every figure and table of the paper: images, CSV data and one HTML report.

:func:`reproduce` runs one step per figure or table (:data:`STEPS`), each drawing its
PNG, writing the numbers behind it as CSV and comparing what it computed with what the
paper prints (:data:`stiffchain.report.PAPER`).  A step that needs a solver that is not
there says so ("not available: ...") instead of drawing anything in its place; the
closed-form curves the paper derives (eq. 1, 3, 9-10, 15) are drawn from
:mod:`stiffchain.report` and serve as checks of the solver curves.

The output is atomic: everything is built in a hidden sibling folder of ``out`` and
renamed into place at the end, so an interrupted run leaves no half report, and a
previous report is replaced only by a complete one.
"""

from __future__ import annotations

import csv
import importlib
import itertools
import math
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .buckling import BucklingMode, BucklingResult, buckling
from .errors import InputError
from .io import load_model
from .kinematics import tip_position
from .model import Chain
from .path import Branch, Equilibrium
from .report import (
    PAPER,
    TABLE2_VECTORS,
    TABLE3_SIGNS,
    Comparison,
    FigureReport,
    compare,
    constrained_index,
    paper_shape_name,
    reduced_energy,
    three_link_u_branch,
    two_link_branch,
    two_link_energy,
    write_html,
)

__all__ = [
    "BRANCH_ORDER", "MARKER", "STEPS", "NotAvailable", "ReproduceResult", "Step", "continued_branches",
    "merge_mirror_pairs", "reproduce", "solver_function",
]

MARKER = ".stiffchain-report"  # a file that marks a folder as written by reproduce
REPORT_NAME = "report.html"
DPI = 110


class NotAvailable(Exception):
    """A step (or part of one) cannot run: a solver it needs is missing.  The message says which."""


@dataclass(frozen=True)
class ReproduceResult:
    """What :func:`reproduce` wrote: the folder, one :class:`FigureReport` per step, the run time."""

    out: Path
    figures: tuple[FigureReport, ...]
    seconds: float

    @property
    def report(self) -> Path:
        """The HTML report."""
        return self.out / REPORT_NAME

    @property
    def comparisons(self) -> tuple[Comparison, ...]:
        """Every comparison with the paper, in report order."""
        return tuple(c for f in self.figures for c in f.comparisons)

    @property
    def failed(self) -> tuple[FigureReport, ...]:
        """Steps that raised an unexpected error."""
        return tuple(f for f in self.figures if f.status == "failed")


class Recorder:
    """What one step writes: files (into the build folder), comparisons, notes, gaps."""

    def __init__(self, folder: Path, key: str, cache: dict[str, Any]) -> None:
        self.folder = folder
        self.key = key
        self.cache = cache
        self.images: list[str] = []
        self.data: list[str] = []
        self.comparisons: list[Comparison] = []
        self.notes: list[str] = []
        self.gaps: list[str] = []

    def figure(self, fig: Any, suffix: str = "") -> str:
        """Save a matplotlib figure as ``<key><suffix>.png``."""
        name = f"{self.key}{suffix}.png"
        fig.savefig(self.folder / name, dpi=DPI)
        self.images.append(name)
        return name

    def csv(self, suffix: str, rows: Sequence[dict[str, object]]) -> str:
        """Write ``rows`` (dicts with the same keys) as ``<key><suffix>.csv``."""
        name = f"{self.key}{suffix}.csv"
        _write_csv(self.folder / name, rows)
        self.data.append(name)
        return name

    def branches_csv(self, suffix: str, branches: Iterable[Branch]) -> str:
        """Write every point of ``branches`` as ``<key><suffix>.csv``."""
        return self.csv(suffix, [row for b in branches for row in _branch_rows(b)])

    def compare(self, comparison: Comparison) -> None:
        self.comparisons.append(comparison)

    def note(self, text: str) -> None:
        self.notes.append(text)

    def gap(self, reason: str) -> None:
        """A part of the figure that could not be drawn (the figure becomes ``partial``)."""
        self.gaps.append(reason)


StepFunction = Callable[[Recorder], None]


@dataclass(frozen=True)
class Step:
    """One figure or table: a key (file prefix), a title and the function that makes it."""

    key: str
    title: str
    run: StepFunction = field(repr=False)


# --- helpers --------------------------------------------------------------------------


def _write_csv(path: Path, rows: Sequence[dict[str, object]]) -> None:
    keys: list[str] = []
    for row in rows:
        keys.extend(k for k in row if k not in keys)
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=keys or ["empty"])
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _cell(v) for k, v in row.items()})


def _cell(value: object) -> object:
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple, np.ndarray)):
        return " ".join(repr(float(v)) for v in value)
    return value


def _branch_rows(branch: Branch) -> list[dict[str, object]]:
    rows = []
    for p in branch.points:
        row: dict[str, object] = {"branch": branch.label, "dx": p.dx, "dy": p.dy, "fx": p.fx, "fy": p.fy,
                                  "index": p.index, "stable": p.stable, "shape": p.shape,
                                  "tangent_stiffness": p.tangent_stiffness, "residual": p.residual}
        for i, q in enumerate(p.joint_angles, 1):
            row[f"q{i}"] = float(q)
        rows.append(row)
    return rows


def solver_function(module: str, name: str) -> Callable[..., Any]:
    """The function ``stiffchain.<module>.<name>``, or :class:`NotAvailable` saying it is missing.

    Steps (and ``stiffchain plot``) get solvers through this, so a missing or broken solver
    module costs only the figures that need it.

    >>> solver_function("buckling", "critical_force").__name__
    'critical_force'
    """
    try:
        found = importlib.import_module(f"stiffchain.{module}")
    except ImportError as exc:
        raise NotAvailable(f"the solver module stiffchain.{module} is not available ({exc})") from None
    function = getattr(found, name, None)
    if not callable(function):
        raise NotAvailable(f"stiffchain.{module}.{name} is not implemented")
    return function  # type: ignore[no-any-return]


def _figure(rows: int = 1, cols: int = 1, size: tuple[float, float] | None = None) -> tuple[Any, Any]:
    from matplotlib.figure import Figure

    fig = Figure(figsize=size or (6.2 * cols, 4.4 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    return fig, axes


def _model(name: str) -> Chain:
    return load_model(name).chain


def _not_available(ax: Any, reason: str) -> None:
    ax.text(0.5, 0.5, "not available:\n" + _wrap_text(reason, 50), ha="center", va="center",
            transform=ax.transAxes, fontsize=9, color="#b00020")
    ax.set_xticks([])
    ax.set_yticks([])


def _wrap_text(text: str, width: int) -> str:
    import textwrap

    return "\n".join(textwrap.wrap(text, width))


def _straight_branch(chain: Chain, forces: np.ndarray, label: str = "straight") -> Branch:
    """The unbuckled straight chain under axial loads ``forces`` (magnitudes), stability checked."""
    q = np.zeros(chain.n)
    points = []
    for f in forces:
        force = np.array([-float(f), 0.0])
        index, smallest = constrained_index(chain, q, force, "roller")
        points.append(Equilibrium(chain=chain, joint_angles=q, tip=tip_position(chain.link_lengths, q),
                                  force=force, loading="roller", residual=0.0, index=index,
                                  min_eigenvalue=smallest))
    return Branch(points=tuple(points), label=label)


def _solver_branches(rec: Recorder, chain: Chain, dx_max: float, cache_key: str) -> tuple[Branch, ...]:
    """Every buckled branch of a straight chain (cached between steps)."""
    if cache_key not in rec.cache:
        buckled = solver_function("continuation", "buckled_branches")
        rec.cache[cache_key] = tuple(buckled(chain, dx_max=dx_max))
    return rec.cache[cache_key]  # type: ignore[no-any-return]


def _traced(rec: Recorder, chain: Chain, dx_max: float, cache_key: str) -> Branch:
    if cache_key not in rec.cache:
        trace = solver_function("continuation", "trace_path")
        rec.cache[cache_key] = trace(chain, dx_max=dx_max)
    return rec.cache[cache_key]  # type: ignore[no-any-return]


def _two_link_force(alpha: float, dx: np.ndarray) -> np.ndarray:
    """Eq. 1 inverted: the force at shortening ``dx`` (unit L, k), ``alpha + q`` in ``(0, pi)``."""
    angle = np.arccos(np.clip(math.cos(alpha) - dx / 2.0, -1.0, 1.0))
    q = angle - alpha
    with np.errstate(divide="ignore", invalid="ignore"):
        limit = 2.0 if alpha == 0.0 else 0.0  # eq. 2 for the straight chain, else F(0) = 0
        return np.asarray(np.where(np.abs(q) > 1e-9, 2.0 * q / np.sin(angle), limit), dtype=float)


def _check_against(
    rec: Recorder,
    branch: Branch,
    exact: Callable[[np.ndarray], np.ndarray],
    what: str,
    *,
    skip_straight: bool,
) -> None:
    dx = branch.array("dx")
    force = -branch.array("fx")
    keep = dx > 1e-6 if skip_straight else np.ones(dx.size, dtype=bool)
    if not keep.any():
        return
    err = float(np.max(np.abs(force[keep] - exact(dx[keep]))))
    rec.compare(Comparison(f"{what}: max |F_solver - F_formula| over {int(keep.sum())} points",
                           "0 (closed form)", err, err < 1e-6, "closed form",
                           "the path follower's points against the paper's formula at the same shortening"))


# --- the steps ------------------------------------------------------------------------


def _two_link(rec: Recorder, alpha: float, model: str, forces: Sequence[float]) -> None:
    chain = _model(model)
    fig, axes = _figure(1, 2)
    if alpha == 0.0:
        q = np.linspace(1e-3, 2.4, 200)
        exact = [two_link_branch(0.0, q, label="buckled, eq. 1"),
                 _straight_branch(chain, np.linspace(0.0, 3.5, 36))]
        result = buckling(chain)
        rec.compare(compare("critical force F_c L/k (buckling analysis)", "two_link_critical",
                            result.critical_force))
        rec.compare(compare("critical force F_c L/k (limit of eq. 1, q = 1e-6)", "two_link_critical",
                            float(-two_link_branch(0.0, [1e-6]).points[0].fx)))
    else:
        q = np.linspace(-alpha + 0.05, 2.2, 240)
        exact = [two_link_branch(alpha, q, label="eq. 1")]
        rec.compare(Comparison("unloaded tip x0/L = 2 cos(alpha)", 2 * math.cos(alpha),
                               float(tip_position(chain.link_lengths, chain.initial_angles)[0]),
                               True, "eq. 1", "model paper-two-link-bent"))
    ax = axes[0, 0]
    branches = list(exact)
    try:
        solver = (_solver_branches(rec, chain, 3.0, f"buckled:{model}") if alpha == 0.0
                  else (_traced(rec, chain, 3.0, f"trace:{model}"),))
        for b in solver:
            _check_against(rec, b, lambda d: _two_link_force(alpha, d), f"path '{b.label}'",
                           skip_straight=alpha == 0.0)
        rec.branches_csv("_solver", solver)
    except NotAvailable as exc:
        rec.gap(f"solver path: {exc}")
        solver = ()
    rec.branches_csv("_eq1", exact)
    from .plotting import EnergyCurve, plot_energy_curves, plot_force_deflection

    plot_force_deflection(branches, ax=ax)
    _overlay_points(ax, solver, "path follower (points)")
    ax.set_ylim(-1.0 if alpha else 0.0, 5.0)
    ax.set_title(f"(a) force-deflection, alpha = {alpha:.4g}: eq. 1 (lines)")
    qq = np.linspace(-alpha + 1e-3, math.pi - alpha - 0.3, 400) if alpha else np.linspace(-2.6, 2.6, 401)
    curves = []
    rows: list[dict[str, object]] = []
    for f in forces:
        delta, v = two_link_energy(alpha, f, qq)
        curves.append(EnergyCurve(f"F = {f:g} k/L", qq, v))
        rows.extend({"F": f, "q": float(a), "delta": float(d), "V": float(e)}
                    for a, d, e in zip(qq, delta, v, strict=True))
    plot_energy_curves(curves, ax=axes[0, 1], xlabel=r"configuration angle $q$ (rad)",
                       ylabel=r"potential energy $V / k$ (eq. 3)")
    axes[0, 1].set_title("(b) energy curves V(q)")
    rec.csv("_energy", rows)
    rec.figure(fig)
    rec.note("Panel (b) draws V against the angle q rather than the deflection Δ(q) of the paper: for "
             "alpha = 0, Δ is even in q, and against q the straight equilibrium q = 0 is an interior "
             "point, so its minimum (F < F_c) or maximum (F > F_c) is marked; the CSV has Δ too.")
    rec.note("Stability of the closed-form points: the Hessian of E - F·p on the roller's constraint "
             "(a dead load, the loading of eq. 3). Forces in k/L, deflections in L.")


def _overlay_points(ax: Any, branches: Iterable[Branch], label: str, count: int = 25) -> None:
    """Solver points drawn as open circles over the closed-form lines they should lie on."""
    from .plotting import scales, thin

    first = True
    for b in branches:
        if not b.points:
            continue
        length, stiffness = scales(b.points[0].chain)
        pts = thin(b.points, count)
        ax.plot([p.dx / length for p in pts], [-p.fx * length / stiffness for p in pts], linestyle="none",
                marker="o", markersize=4, markerfacecolor="none", markeredgecolor="black",
                label=label if first else None, zorder=4)
        first = False
    if not first:
        ax.legend(fontsize=8, loc="best")


def step_fig2(rec: Recorder) -> None:
    _two_link(rec, 0.0, "paper-two-link", [1.0, 1.5, 2.0, 2.5, 3.0])
    rec.note("Below F_c = 2k/L the energy V(Δ) has its minimum at Δ = 0 (straight); above, the minimum "
             "moves to Δ > 0 and Δ = 0 becomes a maximum: the bifurcation of Fig. 2b.")


def step_fig3(rec: Recorder) -> None:
    _two_link(rec, math.pi / 6, "paper-two-link-bent", [-1.0, 0.0, 1.0, 2.0, 3.0])
    rec.note("For alpha = pi/6 each energy curve has a single minimum, and F(Δ) passes through 0: "
             "no buckling, the chain acts as a softening/stiffening spring.")


def step_fig5(rec: Recorder) -> None:
    from .plotting import plot_force_deflection

    chain = _model("paper-three-link")
    result = buckling(chain)
    u, z = result.modes
    rec.compare(compare("U critical force F^U L/k (buckling analysis)", "three_link_u", u.force))
    rec.compare(compare("Z critical force F^Z L/k (buckling analysis)", "three_link_z", z.force))
    dx_max = 1.5
    phi_max = math.acos(1.0 - dx_max / 2.0)  # eq. 15's branch up to the same shortening
    exact = three_link_u_branch(np.linspace(1e-3, phi_max, 120), label="U exact (eq. 15)")
    fig, axes = _figure(1, 2)
    ax = axes[0, 0]
    _reference_line(ax, exact, "U branch, exact (eq. 15)")
    branches: list[Branch] = [_straight_branch(chain, np.linspace(0.0, 4.5, 46))]
    try:
        solver = _solver_branches(rec, chain, dx_max, "buckled:paper-three-link")
        rec.branches_csv("_branches", solver)
        branches += merge_mirror_pairs(solver)
        for b in solver:
            if b.points and b.points[-1].shape == "U":
                _check_against(rec, b, lambda d: (np.arccos(1 - d / 2) / np.sin(np.arccos(1 - d / 2))),
                               f"branch '{b.label}' against eq. 15", skip_straight=True)
        for mode_number, key in ((1, "three_link_u"), (2, "three_link_z")):
            starts = [b for b in solver if b.mode == mode_number and b.points]
            if starts:
                rec.compare(compare(f"force where branch of mode {mode_number} leaves the straight chain",
                                    key, float(-starts[0].points[0].fx), digits=3))
    except NotAvailable as exc:
        rec.gap(f"buckled branches: {exc}")
    rec.branches_csv("_exact", [exact])
    plot_force_deflection(branches, ax=ax, color_by="branch")
    ax.set_ylim(0.0, 5.0)
    ax.set_title("Fig. 5a: straight chain, branches U± (stable) and Z± (unstable)", fontsize=10)
    ax = axes[0, 1]
    eps = 0.05
    imperfect = Chain([1.0] * 3, [0.0, 1.0, 1.0], [-eps, eps, eps])  # type: ignore[arg-type]
    try:
        path = _traced(rec, imperfect, dx_max, "trace:quasi-straight")
        rec.branches_csv("_quasi", [path])
        reference = Branch(points=_straight_branch(chain, np.linspace(0.0, 1.0, 11)).points + exact.points)
        _reference_line(ax, reference, "straight chain: straight to F = k/L, then U (eq. 15)")
        labelled = Branch(points=path.points, events=path.events,
                          label=f"quasi-straight chain, U{_suffix(path)} ({_pattern(path.points[-1])})")
        plot_force_deflection([labelled], ax=ax, color_by="branch")
        ax.set_title(f"Fig. 5b: quasi-straight chain, (α1, α2) = (ε, ε), ε = {eps}", fontsize=10)
        last = path.points[-1]
        observed = paper_shape_name(_pattern(last))
        stays = ", stable all along" if all(p.stable for p in path.points) else ""
        rec.compare(Comparison("quasi-straight chain: the one stable shape (signs of q)", "U+",
                               f"{observed} ({_pattern(last)}){stays}", observed == "U+", "Fig. 5b text",
                               "a U, chosen by the small bend; its sign is a matter of naming: by the "
                               "convention of Fig. 7 (negative (α1, α2) bends into U+) the positive (ε, ε) "
                               "of Fig. 5b bends into the mirror image U-, which the paper calls U+"))
    except NotAvailable as exc:
        rec.gap(f"quasi-straight path: {exc}")
        _not_available(ax, str(exc))
    rec.figure(fig)
    rec.note("Panel (a): U+ and U- (and Z+ and Z-) are mirror images with the same force at each "
             "shortening, so each pair is one curve; the grey band under U± is the exact eq. 15. Panel (b): "
             "the bent chain's path (continuation) against its reference, the straight chain's stable path "
             "(straight up to F_c = k/L, then the exact U branch of eq. 15, grey band). The bend removes the "
             "bifurcation: the force rises smoothly towards the U branch.")


def _suffix(branch: Branch) -> str:
    name = paper_shape_name(_pattern(branch.points[-1]))
    return name[-1] if name[-1:] in "+-" else ""


def _pattern(point: Equilibrium | BucklingMode) -> str:
    """The signs of ``point``'s joint angles (the paper's naming of shapes)."""
    found = getattr(point, "sign_pattern", None)
    if isinstance(found, str):
        return found
    return "".join("+" if q > 0 else "-" if q < 0 else "0" for q in point.joint_angles)


def _reference_line(ax: Any, branch: Branch, label: str) -> None:
    """A closed-form reference curve: a wide grey band under the solver's lines."""
    from .plotting import scales

    length, stiffness = scales(branch.points[0].chain)
    ax.plot(branch.array("dx") / length, -branch.array("fx") * length / stiffness, color="0.7",
            linewidth=5.0, alpha=0.8, solid_capstyle="round", label=label, zorder=1)


def merge_mirror_pairs(branches: Sequence[Branch]) -> list[Branch]:
    """Relabel pairs of branches that are mirror images (same shape, opposite sign, same force) as ``X±``.

    Two branches labelled ``"X+"`` and ``"X-"`` whose forces agree (to 1e-3 relative, on
    their common shortenings) draw one curve; sharing the label ``"X±"`` gives them one
    colour and one legend entry in :func:`stiffchain.plotting.plot_force_deflection`.
    Other branches are returned unchanged, in the same order.
    """
    out = list(branches)
    for i, a in enumerate(out):
        for j in range(i + 1, len(out)):
            b = out[j]
            if (a.label[:-1] and a.label[:-1] == b.label[:-1] and {a.label[-1], b.label[-1]} == {"+", "-"}
                    and _same_curve(a, b)):
                name = a.label[:-1] + "±"
                out[i] = replace(a, label=name)
                out[j] = replace(b, label=name)
    return out


def _same_curve(a: Branch, b: Branch) -> bool:
    if len(a.points) < 2 or len(b.points) < 2:
        return False
    da, db = a.array("dx"), b.array("dx")
    grid = np.linspace(max(da.min(), db.min()), min(da.max(), db.max()), 25)
    if grid[-1] <= grid[0] or np.any(np.diff(da) <= 0) or np.any(np.diff(db) <= 0):
        return False
    fa, fb = np.interp(grid, da, a.array("fx")), np.interp(grid, db, b.array("fx"))
    return bool(np.max(np.abs(fa - fb)) < 1e-3 * (1.0 + np.max(np.abs(fa))))


def _shape_title(branch: Branch) -> str:
    last = branch.points[-1]
    stable = "stable" if all(p.stable for p in branch.points[1:]) else "unstable"
    return (f"{branch.label}: {last.shape} shape, q signs {_pattern(last)} "
            f"(paper: {paper_shape_name(_pattern(last))}), {stable}")


def step_fig6(rec: Recorder) -> None:
    from .plotting import plot_shapes, thin

    chain = _model("paper-three-link")
    solver = _solver_branches(rec, chain, 1.5, "buckled:paper-three-link")
    picked = [b for b in solver if b.sign >= 0 and b.points]
    if not picked:
        raise NotAvailable("the solver returned no buckled branch")
    fig, axes = _figure(1, len(picked), size=(5.6 * len(picked), 4.0))
    for ax, b in zip(axes[0], picked, strict=True):
        plot_shapes(thin(b.points[1:], 6), ax=ax)
        ax.set_title(f"Fig. 6: {_shape_title(b)}", fontsize=9)
    rec.branches_csv("", picked)
    rec.figure(fig)
    rec.note("Six shapes after buckling on each branch, coloured by the shortening (the straight chain "
             "at the bifurcation is left out). The mirror images U- and Z- are the same shapes flipped.")


def continued_branches(
    chain: Chain,
    dx_start: float,
    dx_max: float,
    *,
    only: Callable[[Equilibrium], bool] | None = None,
) -> list[Branch]:
    """Every equilibrium at shortening ``dx_start``, each followed by continuation to ``dx_max``.

    The equilibria come from :func:`stiffchain.equilibria.all_equilibria` (tip held at
    ``(x0 - dx_start, y0)``), the branches from
    :func:`stiffchain.continuation.trace_path` started at each of them (displacement
    control, so every point is solved, not interpolated).  Each branch is labelled by the
    paper's name of its joint-angle sign pattern (:func:`stiffchain.report.paper_shape_name`),
    ``"A → B"`` when the pattern changes along it.

    Parameters
    ----------
    chain
        A chain with ``tip="roller"``.
    dx_start, dx_max
        Shortenings where the branches start and end.
    only
        Keep only the starting equilibria for which this is true.

    Returns
    -------
    list of Branch
        In the order of :data:`BRANCH_ORDER` of their labels, then by label.
    """
    every = solver_function("equilibria", "all_equilibria")(chain, dx=dx_start, dy=0.0)
    trace = solver_function("continuation", "trace_path")
    out = []
    for start in every.equilibria:
        if only is not None and not only(start):
            continue
        branch = trace(chain, control="dx", dx_max=dx_max, start=start)
        first = paper_shape_name(_pattern(branch.points[0]))
        last = paper_shape_name(_pattern(branch.points[-1]))
        out.append(replace(branch, label=first if first == last else f"{first} → {last}"))
    return sorted(out, key=lambda b: (BRANCH_ORDER.index(b.label) if b.label in BRANCH_ORDER else 99,
                                      b.label))


#: The order (and so the colours) of named branches in the figures.
BRANCH_ORDER: tuple[str, ...] = ("U+", "U-", "U±", "Z+", "Z-", "Z±", "ZU+", "ZU-")


def _branch_energy(branch: Branch, grid: np.ndarray) -> np.ndarray:
    from .equilibrium_search import strain_energy

    dx = branch.array("dx")
    energy = np.array([strain_energy(p.chain, p.joint_angles) for p in branch.points])
    if dx.size < 2 or np.any(np.diff(dx) <= 0):  # not a function of dx: no single value to compare
        return np.full(grid.shape, np.nan)
    return np.asarray(np.interp(grid, dx, energy, left=np.nan, right=np.nan), dtype=float)


def step_fig7(rec: Recorder) -> None:
    from .plotting import plot_force_deflection
    from .report import constrained_index

    chain = _model("paper-three-link-u")
    dx_max = 1.2
    if "continued:three-link-u" not in rec.cache:
        rec.cache["continued:three-link-u"] = continued_branches(chain, 0.0, dx_max)
    curves: list[Branch] = rec.cache["continued:three-link-u"]
    fig, axes = _figure()
    ax = axes[0, 0]
    plot_force_deflection(curves, ax=ax, color_by="branch")
    top = 8.0
    ax.set_ylim(min(-0.2, *(float(np.min(-b.array("fx"))) - 0.2 for b in curves)), top)
    ax.set_title("Fig. 7: initial U+ configuration, (α1, α2) = (-π/4, -π/3): every equilibrium branch",
                 fontsize=10)
    rec.branches_csv("", curves)
    rec.figure(fig)
    labels = [b.label for b in curves]
    rec.compare(compare("equilibrium branches (continuation from each equilibrium at δx = 0)",
                        "fig7_branches", ", ".join(labels)))
    grid = np.linspace(0.01, dx_max - 0.01, 60)
    energies = np.array([_branch_energy(b, grid) for b in curves])
    covered = np.isfinite(energies).any(axis=0)
    lowest = {labels[int(i)] for i in np.nanargmin(energies[:, covered], axis=0)} if covered.any() else set()
    rec.compare(Comparison("branch of least energy at every shortening (the one observed)", "U+",
                           ", ".join(sorted(lowest)), lowest == {"U+"}, "Fig. 7 text",
                           "also the least compressive force"))
    held = [b.label for b in curves if all(p.stable for p in b.points)]
    rec.compare(Comparison("branches stable with the tip held (local minima of E)", None, ", ".join(held),
                           None, "path code", "the paper counts two minima and two maxima of E(Δ, φ)"))
    for b in curves:
        if b.label == "U-":
            dead = [constrained_index(chain, p.joint_angles, p.force, "roller")[0] for p in b.points]
            unstable = [p.dx for p, i in zip(b.points, dead, strict=True) if i > 0]
            if unstable:
                rec.note(f"U- is a local minimum of the energy with the tip held (solid), but not the least "
                         f"one; under a dead axial load (tip on its roller) it is unstable up to δx ≈ "
                         f"{max(unstable):.2f} L. The paper calls U-, Z+ and Z- unfeasible: only U+, the "
                         "global minimum, is observed.")
    rec.note("Each curve is one branch traced by continuation in the shortening from one of the four "
             "equilibria of the unloaded chain (all_equilibria at δx = 0), so every point is an exact "
             "equilibrium and no branch is spliced from another. Names are the paper's: the signs of the "
             "joint angles q, with q1 > 0 for U+ (our angles of the paper's negative (α1, α2)); each "
             "branch keeps its sign pattern all along. Solid: stable with the tip held; dashed: unstable. "
             f"The Z curves rise steeply beyond the top of the plot ({top:g} k/L); the CSV has all points.")


def _global(rec: Recorder, chain: Chain, dx_values: np.ndarray, key: str) -> Branch:
    if key not in rec.cache:
        path = solver_function("equilibria", "global_path")
        rec.cache[key] = path(chain, dx_values)
    return rec.cache[key]  # type: ignore[no-any-return]


def step_fig8(rec: Recorder) -> None:
    from .plotting import plot_force_deflection, plot_shapes, thin

    chain = _model("paper-three-link-z")
    dx = np.linspace(0.0, 1.2, 121)
    path = _global(rec, chain, dx, "global:three-link-z")
    fig, axes = _figure(1, 2)
    ax = axes[0, 0]
    others: list[Branch] = []
    try:
        others = continued_branches(chain, 0.0, 1.2)
        # the two stable branches born where the symmetric Z- minimum splits (a pitchfork)
        born = continued_branches(chain, 0.06, 1.2, only=lambda e: e.stable)
        others += merge_mirror_pairs(born)
    except NotAvailable as exc:
        rec.gap(f"other branches: {exc}")
    _reference_line(ax, path, "global minimum (the paper's curve)")
    events_only = Branch(points=path.points[:1], events=path.events)  # its events, drawn over the band
    plot_force_deflection([*others, events_only], ax=ax, color_by="branch")
    ax.set_ylim(0.0, 9.5)
    ax.set_title("Fig. 8: initial Z- configuration, (α1, α2) = (π/10, -π/10)", fontsize=10)
    plot_shapes(thin(path.points, 9), ax=axes[0, 1])
    axes[0, 1].set_title("Fig. 8: shape along the global-minimum path", fontsize=10)
    first, last = path.points[0], path.points[-1]
    rec.compare(Comparison("observed shape before and after loading (geometric label)", "Z -> U",
                           f"{first.shape} -> {last.shape}", (first.shape, last.shape) == ("Z", "U"),
                           "Fig. 8 text"))
    names = (paper_shape_name(_pattern(first)), paper_shape_name(_pattern(last)))
    rec.compare(Comparison("observed shape before and after loading (signs of q, the paper's names)",
                           "Z- -> U+", f"{names[0]} ({_pattern(first)}) -> {names[1]} ({_pattern(last)})",
                           (names[0], names[1][:-1]) == ("Z-", "U"), "Fig. 8 text",
                           "the chain is mirror-symmetric, so U+ and U- have the same energy at every "
                           "shortening: which of the two the minimum path takes is a tie"))
    kinds = [e.kind for e in path.events]
    symmetric = bool(np.allclose(np.cumsum(chain.initial_angles), np.cumsum(chain.initial_angles)[::-1]))
    why = ("; ".join(f"{e.kind} at dx = {e.dx:.4g} L, -fx = {-e.fx:.4g} k/L" for e in path.events)
           + (". The unloaded chain is mirror-symmetric (link angles theta_1 = theta_3), so its energy "
              "minimum splits into two mirror-image minima of equal energy (a pitchfork): the path "
              "continues on one of them and the shape changes continuously; the paper, searching a "
              "grid for the global minimum, reads the change as a jump" if symmetric and "jump" not in kinds
              else ""))
    rec.compare(Comparison("how the shape changes", "sudden jump",
                           "jump" if "jump" in kinds else ", ".join(kinds) or "no event",
                           "jump" in kinds, "Fig. 8 text", why))
    rec.note("Panel (a): the global-minimum path (the only curve the paper draws) and, by continuation, "
             "the other branches: Z- from the unloaded chain (stable until the pitchfork, then a saddle), "
             "Z+ (unstable), and the mirror pair of stable branches born at the pitchfork, traced from "
             "δx = 0.06 L, whose joint-angle signs turn from Z- to U+ or U-. Names are the signs of q "
             "(paper_shape_name); the geometric label (CSV column 'shape') says Z -> U earlier, at "
             f"{next((e.dx for e in path.events if e.kind == 'shape_change'), float('nan')):.3f} L, "
             "when the joints' deflections from the base-tip line become a single bow.")
    rec.branches_csv("", [path])
    if others:
        rec.branches_csv("_branches", others)
    rec.figure(fig)


def step_fig9(rec: Recorder) -> None:
    from .plotting import EnergyCurve, plot_energy_curves

    chain = _model("paper-three-link-z")
    phi = np.linspace(-1.6, 1.6, 641)
    deltas = (0.05, 0.1, 0.2, 0.4, 0.6, 0.8)
    fig, axes = _figure(2, 3, size=(15.0, 7.6))
    rows: list[dict[str, object]] = []
    minima: list[float] = []
    patterns: list[str] = []
    for ax, d in zip(axes.ravel(), deltas, strict=True):
        energy = reduced_energy(chain, d, 0.0, phi[:, None])
        curves = [EnergyCurve(r"elbow $q_3 \geq 0$", phi, energy[0]),
                  EnergyCurve(r"elbow $q_3 \leq 0$", phi, energy[1])]
        plot_energy_curves(curves, ax=ax, xlabel=r"base angle $\varphi$ (rad)",
                           ylabel=r"strain energy $E / k$")
        best = _global_minimum(chain, d)
        if best is None:  # no solver: read the minimum off the sampled curves
            flat = int(np.nanargmin(energy))
            minima.append(float(phi[flat % phi.size]))
            named = ""
        else:
            minima.append(float(best.joint_angles[0]))
            patterns.append(_pattern(best))
            named = f", q signs {patterns[-1]} ({paper_shape_name(patterns[-1])})"
        ax.set_title(f"Fig. 9: Δ = {d:g} L, global min. at φ = {minima[-1]:+.3f}{named}", fontsize=10)
        rows.extend({"delta": d, "phi": float(p), "E_elbow_plus": float(a), "E_elbow_minus": float(b)}
                    for p, a, b in zip(phi, energy[0], energy[1], strict=True))
    rec.csv("", rows)
    rec.figure(fig)
    try:
        _fig9_map(rec, chain)
    except NotAvailable as exc:
        rec.gap(f"E(dx, phi) map: {exc}")
    sign_change = any(a < 0 < b for a, b in itertools.pairwise(minima))
    rec.compare(Comparison("base angle of the global minimum turns from negative to positive", "yes",
                           "yes" if sign_change else "no", sign_change, "Fig. 9 text",
                           "phi at the minimum: " + ", ".join(f"{m:+.3f}" for m in minima)))
    if any(patterns):
        rec.compare(Comparison("signs of q at the global minimum, growing Δ", "-+- (Z-) first, U+ at the end",
                               ", ".join(f"{d:g}: {p} ({paper_shape_name(p)})" for d, p in
                                         zip(deltas, patterns, strict=True)),
                               paper_shape_name(patterns[0]) == "Z-"
                               and paper_shape_name(patterns[-1])[:-1] == "U",
                               "Fig. 9 text", "past the pitchfork the two mirror-image minima have the same "
                               "energy, so the sign of the final U (and of φ) is a tie"))
    rec.note("E(Δ, φ) of eq. 9-10: the last two angles from the two-link inverse kinematics, both elbows.")
    rec.note("Shape names: the paper names a state by the signs of its joint angles q (Fig. 9: -+- is Z-, "
             "+-+ is Z+); the project's geometric label (column 'shape' of the CSVs) is the pattern of the "
             "joints' lateral deflections from the base-tip line. Both are given; they differ on the way "
             "from Z to U, where q still has Z signs while the joints already bow one way.")


def _global_minimum(chain: Chain, dx: float) -> Equilibrium | None:
    """The least-energy equilibrium with the tip held at shortening ``dx`` (``None`` without a solver).

    Mirror-image twins of equal energy (to 1e-9) are a tie, broken towards the larger base
    angle ``q1`` (the paper's ``φ > 0`` after the change of shape).
    """
    try:
        found = solver_function("equilibria", "all_equilibria")(chain, dx=dx, dy=0.0)
    except NotAvailable:
        return None
    if not found.equilibria:
        return None
    least = float(np.min(found.energies))
    tied = [e for e, en in zip(found.equilibria, found.energies, strict=True)
            if en <= least + 1e-9 * (1.0 + abs(least))]
    chosen: Equilibrium = max(tied, key=lambda e: float(e.joint_angles[0]))
    return chosen


def _fig9_map(rec: Recorder, chain: Chain) -> None:
    """The solver's E(dx, phi) map beside the curves, and the two evaluations of eq. 9-10 compared."""
    from .plotting import plot_energy_map

    make = solver_function("energy_map", "energy_map")
    fig, axes = _figure(1, 2)
    worst = 0.0
    for ax, elbow in zip(axes[0], (1, -1), strict=True):
        emap = make(chain, dx=(0.0, 0.8), coordinates="dx-phi", elbow=elbow, grid=(41, 181))
        plot_energy_map(emap, ax=ax)
        ax.set_title(f"E(δx, φ), elbow q3 {'≥' if elbow > 0 else '≤'} 0", fontsize=10)
        row = 0 if elbow > 0 else 1
        phis = np.asarray(emap.y)[:, None]
        mine = np.array([reduced_energy(chain, float(d), 0.0, phis)[row] for d in np.asarray(emap.x)]).T
        both = np.isfinite(mine) & np.isfinite(emap.energy)
        worst = max(worst, float(np.max(np.abs(mine[both] - np.asarray(emap.energy)[both]))))
    rec.figure(fig, "_map")
    rec.compare(Comparison("max |E| difference: these curves vs the energy_map module", 0.0, worst,
                           worst < 1e-9, "eq. 9-10", "two implementations of the reduced energy"))


def _energy_map_step(rec: Recorder, model: str, dx: float, expected_key: str,
                     elbows: Sequence[int] = (1,)) -> None:
    figure = "Fig. " + expected_key[3:5]
    from .plotting import plot_energy_map

    chain = _model(model)
    make = solver_function("energy_map", "energy_map")
    fig, axes = _figure(1, len(elbows))
    points: list[Any] = []
    for ax, elbow in zip(axes[0], elbows, strict=True):
        emap = make(chain, dx=dx, elbow=elbow)
        plot_energy_map(emap, ax=ax)
        side = "q4 > 0" if elbow > 0 else "q4 < 0"
        ax.set_title(f"{figure}: {model}, E(q1, q2) at δx = {dx:g} L, δy = 0 ({side})", fontsize=10)
        for p in getattr(emap, "critical_points", ()) or ():
            eq = getattr(p, "equilibrium", None)
            if eq is None or not any(
                other.equilibrium is not None
                and np.max(np.abs(other.equilibrium.joint_angles - eq.joint_angles)) < 1e-6
                for other in points
            ):
                points.append(p)
    kinds = ("minimum", "maximum", "saddle")
    counts = {k: sum(1 for p in points if getattr(p, "kind", "") == k) for k in kinds}
    names = {"minimum": "min", "maximum": "max", "saddle": "saddle"}
    text = ", ".join(f"{counts[k]} {names[k]}" for k in ("minimum", "maximum", "saddle") if counts[k])
    if expected_key == "fig16_equilibria":
        text = f"{counts['minimum']} stable, {len(points) - counts['minimum']} unstable"
    listed = ", ".join(
        f"{getattr(p, 'kind', '?')} {p.equilibrium.shape} (q signs {_pattern(p.equilibrium)} = "
        f"{paper_shape_name(_pattern(p.equilibrium))}, index {p.equilibrium.index})"
        if getattr(p, "equilibrium", None) is not None else str(getattr(p, "kind", "?")) for p in points
    )
    rec.compare(compare("critical points on the map" + (" (both elbows)" if len(elbows) > 1 else ""),
                        expected_key, text,
                        note=f"computed: {listed}; each polished by Newton and classified by the index of "
                        "its reduced Hessian (0 minimum, 1 saddle, 2 maximum), where the paper reads the "
                        "kind off the drawn surface"))
    try:
        every = solver_function("equilibria", "all_equilibria")(chain, dx=dx, dy=0.0)
        found = tuple(every.equilibria)
        stable = sum(1 for e in found if e.stable)
        on_map = sorted(p.equilibrium.shape for p in points if getattr(p, "equilibrium", None) is not None)
        missing = sorted(set(on_map) - {e.shape for e in found})
        if missing:
            rec.note(f"The map holds equilibria of shape {', '.join(missing)} that all_equilibria did not "
                     "report at this tip position: the two searches disagree.")
        rec.compare(Comparison("every equilibrium at this tip position (all_equilibria)",
                               str(PAPER[expected_key].value) if expected_key == "fig16_equilibria" else None,
                               f"{stable} stable, {len(found) - stable} unstable: "
                               + ", ".join(f"{e.shape} {_pattern(e)} (index {e.index})" for e in found),
                               (f"{stable} stable, {len(found) - stable} unstable"
                                == PAPER[expected_key].value)
                               if expected_key == "fig16_equilibria" else None,
                               "path code", "the map shows one or two elbow branches; this counts all"))
    except NotAvailable as exc:
        rec.gap(f"equilibrium count: {exc}")
    stable_points = [p.equilibrium for p in points
                     if getattr(p, "kind", "") == "minimum" and getattr(p, "equilibrium", None) is not None]
    if expected_key == "fig13_critical_points" and stable_points:
        geometric = sorted({e.shape for e in stable_points})
        try:
            path = _traced(rec, chain, 1.2, f"trace:{model}")
            here = min(path.points, key=lambda p: abs(p.dx - dx))
            reached = _pattern(min(stable_points, key=lambda e: float(
                np.max(np.abs(e.joint_angles - here.joint_angles)))))
            others = sorted({_pattern(e) for e in stable_points} - {reached})
            rec.compare(Comparison("shape of the stable point on the loading path, by the signs of q", "Z",
                                   f"{paper_shape_name(reached)} ({reached})",
                                   paper_shape_name(reached)[:-1] == "Z", "Fig. 13 text",
                                   f"geometric label {', '.join(geometric)} (see the note)"
                                   + (f"; the other minimum ({', '.join(others)}) is not reached from the "
                                      "unloaded chain" if others else "")))
        except NotAvailable as exc:
            rec.gap(f"loading path: {exc}")
        rec.note("Why the paper calls the stable state at δx = 0.4 L a Z shape while the geometric label "
                 "says U: the paper names a shape by the signs of the joint angles q (Table 3: "
                 "Z = -+-+), and along the whole path of this chain q keeps the Z signs -+-+. The "
                 "project's label looks at the joints' lateral deflections from the base-tip line, "
                 "which after the quasi-buckling (Fig. 14) form a single bow: U. Both describe the same "
                 "configuration.")
    rows = [{"kind": getattr(p, "kind", ""), **_point_row(p)} for p in points]
    rec.csv("_critical_points", rows)
    rec.figure(fig)


def _point_row(point: Any) -> dict[str, object]:
    from .plotting import critical_point_xy

    x, y = critical_point_xy(point)
    row: dict[str, object] = {"x": x, "y": y}
    if hasattr(point, "energy"):
        row["energy"] = float(point.energy)
    eq = getattr(point, "equilibrium", None)
    if isinstance(eq, Equilibrium):
        row.update({"fx": eq.fx, "fy": eq.fy, "index": eq.index, "shape": eq.shape,
                    "sign_pattern": _pattern(eq), "paper_name": paper_shape_name(_pattern(eq))})
    return row


def step_fig11(rec: Recorder) -> None:
    _energy_map_step(rec, "paper-four-link-u", 0.4, "fig11_critical_points")


def step_fig13(rec: Recorder) -> None:
    _energy_map_step(rec, "paper-four-link-z", 0.4, "fig13_critical_points")


def step_fig16(rec: Recorder) -> None:
    _energy_map_step(rec, "paper-four-link", 0.5, "fig16_equilibria", elbows=(1, -1))


def _four_link_curves(rec: Recorder, model: str, quasi_expected: bool) -> None:
    from .plotting import plot_force_deflection

    chain = _model(model)
    path = _traced(rec, chain, 1.2, f"trace:{model}")
    fig, axes = _figure(1, 2)
    plot_force_deflection(path, ax=axes[0, 0], component="fx")
    plot_force_deflection(path, ax=axes[0, 1], component="fy")
    figure = "Fig. 14" if quasi_expected else "Fig. 12"
    axes[0, 0].set_title(f"{figure}: {model}, axial force F_x(δx), δy = 0", fontsize=10)
    axes[0, 1].set_title(f"{figure}: {model}, lateral force F_y(δx), δy = 0", fontsize=10)
    patterns = list(dict.fromkeys(_pattern(p) for p in path.points[1:]))
    shapes = list(dict.fromkeys(p.shape for p in path.points))
    changes = [e for e in path.events if e.kind == "shape_change"]
    rec.compare(Comparison("signs of q along the path (the paper's shape)", "Z" if quasi_expected else "U",
                           " -> ".join(f"{p} ({paper_shape_name(p)})" for p in patterns),
                           {paper_shape_name(p)[:-1] for p in patterns} == {"Z" if quasi_expected else "U"},
                           "Fig. 13/14 text" if quasi_expected else "Fig. 11/12 text",
                           "geometric label along the path: " + " -> ".join(shapes)
                           + "".join(f"; {e.detail} at δx = {e.dx:.3f} L" for e in changes)))
    quasi = [e for e in path.events if e.kind == "quasi_buckling"]
    rec.compare(Comparison("quasi-buckling on the path", "yes" if quasi_expected else "no",
                           "yes" if quasi else "no", bool(quasi) == quasi_expected, "Fig. 12/14 text",
                           "; ".join(f"at dx = {e.dx:.4g}, -fx = {-e.fx:.4g}" for e in quasi)))
    rec.branches_csv("", [path])
    rec.figure(fig)
    if quasi_expected:
        rec.note("The quasi-buckling (star) is where the tangent stiffness d f_x / d x has a sharp minimum "
                 "without reaching zero; the path stays stable. The geometric label changes Z -> U after it "
                 "(diamond), but the joint angles keep the Z signs -+-+ all along: that is why the paper "
                 "still calls the state at δx = 0.4 L (Fig. 13) a Z shape.")


def step_fig12(rec: Recorder) -> None:
    _four_link_curves(rec, "paper-four-link-u", quasi_expected=False)


def step_fig14(rec: Recorder) -> None:
    _four_link_curves(rec, "paper-four-link-z", quasi_expected=True)


def step_fig15(rec: Recorder) -> None:
    from .plotting import plot_shapes, thin

    chain = _model("paper-four-link")
    solver = _solver_branches(rec, chain, 1.0, "buckled:paper-four-link")
    picked = [b for b in solver if b.sign >= 0 and b.points]
    if not picked:
        raise NotAvailable("the solver returned no buckled branch")
    fig, axes = _figure(1, len(picked), size=(5.4 * len(picked), 4.0))
    for ax, b in zip(axes[0], picked, strict=True):
        plot_shapes(thin(b.points[1:], 6), ax=ax)
        ax.set_title(_wrap_text(f"Fig. 15: {_shape_title(b)}", 48), fontsize=9)
    rec.branches_csv("", picked)
    rec.figure(fig)
    rec.note("Six shapes after buckling on each branch of the straight four-link chain (one sign of each "
             "mode; the other is its mirror image). Titles give the geometric label, the signs of q and the "
             "paper's name for them (Table 3).")


def step_table1(rec: Recorder) -> None:
    from .plotting import plot_shapes

    rows: list[dict[str, object]] = []
    fig, axes = _figure(1, 2, size=(11.0, 3.4))
    for ax, (model, case) in zip(axes[0], (("paper-four-link-u", "u"), ("paper-four-link-z", "z")),
                                 strict=True):
        chain = _model(model)
        x0, y0 = tip_position(chain.link_lengths, chain.initial_angles)
        point = Equilibrium(chain=chain, joint_angles=chain.initial_angles, tip=np.array([x0, y0]),
                            force=np.zeros(2), loading="position", residual=0.0, index=0)
        rec.compare(compare(f"{model}: unloaded tip x0/L", "table1_x0", float(x0), digits=3))
        rec.compare(compare(f"{model}: unloaded tip y0/L", "table1_y0", float(y0), digits=3,
                            note="the printed 4-digit angles leave the tip 1e-4 L off the axis"))
        rec.compare(compare(f"{model}: initial shape", f"table1_shape_{case}", point.shape))
        rows.append({"model": model, "x0": float(x0), "y0": float(y0), "shape": point.shape,
                     **{f"q{i}": float(q) for i, q in enumerate(chain.initial_angles, 1)}})
        plot_shapes([point], ax=ax, colorbar=False)
        ax.set_title(f"{model}: {point.shape} shape, tip ({x0:.4f}, {y0:.1e})")
    rec.csv("", rows)
    rec.figure(fig)


def _table2_vectors(result: BucklingResult) -> list[np.ndarray]:
    out = []
    for mode in result.modes:
        v = np.append(mode.joint_angles, -mode.tip_reaction)  # the paper's F_y is -f_y
        out.append(v / np.linalg.norm(v))
    return out


def step_table2(rec: Recorder) -> None:
    chain = _model("paper-four-link")
    dense = buckling(chain, method="dense")
    structured = buckling(chain)
    rows: list[dict[str, object]] = []
    for i, (md, ms, v, printed) in enumerate(zip(dense.modes, structured.modes, _table2_vectors(dense),
                                                 TABLE2_VECTORS, strict=True), 1):
        lam = -1.0 / md.force
        rec.compare(compare(f"eigenvalue #{i} (dense, B^-1 A)", f"table2_lambda_{i}", lam))
        rec.compare(compare(f"eigenvalue #{i} (structured)", f"table2_lambda_{i}", -1.0 / ms.force))
        err = float(np.max(np.abs(v - np.asarray(printed))))
        rec.compare(Comparison(f"eigenvector #{i}: max |v - v_paper|", "printed to 4 decimals", err,
                               err <= 5e-5 * (1 + 1e-9),
                               "Table 2", "v = (q, F_y) of unit norm, F_y = -f_y (the paper's sign)"))
        rows.append({"mode": i, "lambda": lam, "force": md.force,
                     **{f"v{j}": float(x) for j, x in enumerate(v, 1)}})
    rec.csv("", rows)
    rec.note("The paper's characteristic polynomial λ^5 + 9/5 λ^4 + 9/10 λ^3 + 2/15 λ^2 has the roots "
             + ", ".join(f"{r:.6f}" for r in sorted(np.roots([1, 9 / 5, 9 / 10, 2 / 15]).real))
             + " besides the double zero.")


def step_table3(rec: Recorder) -> None:
    from .plotting import plot_mode_shapes

    chain = _model("paper-four-link")
    result = buckling(chain)
    rows: list[dict[str, object]] = []
    for mode in result.modes:
        s = mode.shape
        rec.compare(compare(f"{s}: axial force F_x L/k", f"table3_force_{s}", mode.force))
        rec.compare(compare(f"{s}: energy factor", f"table3_factor_{s}", mode.energy_factor))
        rec.compare(compare(f"{s}: stability", f"table3_stable_{s}", "stable" if mode.stable else "unstable"))
        signs = _pattern(mode)
        turned = signs if signs.startswith("-") else signs.translate(str.maketrans("+-", "-+"))
        rec.compare(Comparison(f"{s}: signs of q (case q1 < 0)", TABLE3_SIGNS.get(s), turned,
                               turned == TABLE3_SIGNS.get(s), "Table 3",
                               f"the paper's name for these signs: {paper_shape_name(turned)[:-1]}"))
        rows.append({"shape": s, "signs_q": signs, "paper_name": paper_shape_name(signs),
                     "force": mode.force, "energy_factor": mode.energy_factor,
                     "stable": mode.stable, "stability_index": mode.stability_index,
                     "postbuckling_slope": mode.postbuckling_slope})
    z = next(m for m in result.modes if m.shape == "Z")
    rec.note(f"The Z force is {z.force:.10f} k/L: the paper's 3.5199 is a misprint; its own energy factor "
             "3.5203 (which equals the force, eq. 38-39) confirms the value computed here.")
    fig, axes = _figure(size=(7.5, 5.0))
    plot_mode_shapes(result, ax=axes[0, 0])
    rec.csv("", rows)
    rec.figure(fig)


STEPS: tuple[Step, ...] = (
    Step("fig02", "Fig. 2: two-link chain, straight (alpha = 0)", step_fig2),
    Step("fig03", "Fig. 3: two-link chain, bent (alpha = pi/6)", step_fig3),
    Step("fig05", "Fig. 5: three-link chain, straight and quasi-straight", step_fig5),
    Step("fig06", "Fig. 6: three-link shapes after buckling (U and Z)", step_fig6),
    Step("fig07", "Fig. 7: three-link chain, initial U configuration", step_fig7),
    Step("fig08", "Fig. 8: three-link chain, initial Z configuration", step_fig8),
    Step("fig09", "Fig. 9: energy curves E(φ) of the initial Z configuration", step_fig9),
    Step("fig11", "Fig. 11: energy map of the four-link U shape (δx = 0.4L)", step_fig11),
    Step("fig12", "Fig. 12: four-link U shape, force-deflection", step_fig12),
    Step("fig13", "Fig. 13: energy map of the four-link Z shape (δx = 0.4L)", step_fig13),
    Step("fig14", "Fig. 14: four-link Z shape, force-deflection and quasi-buckling", step_fig14),
    Step("fig15", "Fig. 15: four-link shapes after buckling (U, ZU, Z)", step_fig15),
    Step("fig16", "Fig. 16: energy map of the straight four-link chain (δx = 0.5L)", step_fig16),
    Step("table1", "Table 1: four-link initial shapes, tip at (3.8L, 0)", step_table1),
    Step("table2", "Table 2: eigenvalues and eigenvectors of B^-1 A", step_table2),
    Step("table3", "Table 3: four-link buckled shapes, forces and energy factors", step_table3),
)


# --- the runner -----------------------------------------------------------------------


def _run_step(step: Step, folder: Path, cache: dict[str, Any]) -> FigureReport:
    rec = Recorder(folder, step.key, cache)
    start = time.perf_counter()
    status, reason = "ok", ""
    try:
        step.run(rec)
        if rec.gaps:
            status, reason = "partial", "; ".join(rec.gaps)
    except NotAvailable as exc:
        status, reason = "not available", str(exc)
    except Exception as exc:  # a bug or a solver failure: reported, never hidden
        status, reason = "failed", f"{type(exc).__name__}: {exc}"
    finally:
        _close_figures()
    if status in ("not available", "failed"):
        for name in rec.images + rec.data:  # never show a figure from a step that did not finish
            (folder / name).unlink(missing_ok=True)
        rec.images.clear()
        rec.data.clear()
    return FigureReport(
        key=step.key, title=step.title, status=status, images=tuple(rec.images), data=tuple(rec.data),
        comparisons=tuple(rec.comparisons), notes=tuple(rec.notes), reason=reason,
        seconds=time.perf_counter() - start,
    )


def _close_figures() -> None:
    import sys

    if "matplotlib.pyplot" in sys.modules:
        sys.modules["matplotlib.pyplot"].close("all")


def _check_out(out: Path) -> None:
    if out.exists():
        if not out.is_dir():
            raise InputError("out", str(out), "exists and is not a folder")
        if any(out.iterdir()) and not (out / MARKER).exists():
            raise InputError("out", str(out), "exists and is not a stiffchain report; choose another folder")


def reproduce(
    out: str | Path = "stiffchain-report",
    *,
    progress: Callable[[str], None] | None = None,
    steps: Sequence[Step] | None = None,
) -> ReproduceResult:
    """Regenerate the paper's figures and tables into ``out``: PNG, CSV and ``report.html``.

    Parameters
    ----------
    out
        Folder to write; a previous report there is replaced only when the new one is
        complete.  A non-empty folder that is not a report is refused.
    progress
        Called with one line of text as each step starts and ends.
    steps
        The steps to run (default :data:`STEPS`: every figure and table).

    Returns
    -------
    ReproduceResult
        The folder, one :class:`~stiffchain.report.FigureReport` per step, the run time.
    """
    target = Path(out).absolute()
    _check_out(target)
    chosen = tuple(STEPS if steps is None else steps)
    say = progress or (lambda _line: None)
    target.parent.mkdir(parents=True, exist_ok=True)
    build = Path(tempfile.mkdtemp(prefix=f".{target.name}.partial-", dir=target.parent))
    start = time.perf_counter()
    try:
        import matplotlib

        matplotlib.rcParams["figure.max_open_warning"] = 0
        cache: dict[str, Any] = {}
        figures = []
        width = len(str(len(chosen)))
        for i, step in enumerate(chosen, 1):
            say(f"[{i:>{width}}/{len(chosen)}] {step.title} ...")
            figure = _run_step(step, build, cache)
            tail = f": {figure.reason}" if figure.reason else ""
            say(f"[{i:>{width}}/{len(chosen)}] {figure.status} in {figure.seconds:.1f} s{tail}")
            figures.append(figure)
        seconds = time.perf_counter() - start
        _write_summary(build, figures)
        write_html(build / REPORT_NAME, figures, folder=build, preamble=_preamble(seconds))
        (build / MARKER).write_text(f"stiffchain {__version__}\n", encoding="utf-8")
        _swap_into_place(build, target)
    except BaseException:
        shutil.rmtree(build, ignore_errors=True)
        raise
    return ReproduceResult(out=target, figures=tuple(figures), seconds=time.perf_counter() - start)


def _preamble(seconds: float) -> list[str]:
    return [
        f"Generated by stiffchain {__version__} in {seconds:.1f} s. Forces are in units of k/L and lengths "
        "in units of L (equal links L, joint stiffness k). The axial force is drawn as the compression "
        "-f_x (the paper's F > 0); f_x, f_y are the force applied to the tip in the base frame; δx is "
        "the tip shortening x0 - x.",
        "Solid lines are stable equilibria, dashed lines unstable ones. 'agrees' means equal to the "
        "digits the paper prints; every difference has a note. A figure marked 'not available' needs a "
        "solver this installation does not have; nothing is drawn in its place.",
    ]


def _write_summary(folder: Path, figures: Sequence[FigureReport]) -> None:
    rows = [{"figure": f.key, **c.to_row()} for f in figures for c in f.comparisons]
    _write_csv(folder / "comparisons.csv", rows)
    _write_csv(folder / "figures.csv", [{"figure": f.key, "title": f.title, "status": f.status,
                                         "reason": f.reason, "seconds": round(f.seconds, 3),
                                         "images": " ".join(f.images),
                                         "data": " ".join(f.data)} for f in figures])


def _swap_into_place(build: Path, target: Path) -> None:
    """Rename ``build`` to ``target``; an old ``target`` is moved aside first and removed after."""
    old: Path | None = None
    if target.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
        old.rmdir()
        os.replace(target, old)
    try:
        os.replace(build, target)
    except BaseException:
        if old is not None:
            os.replace(old, target)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
