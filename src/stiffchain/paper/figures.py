"""The steps of ``stiffchain reproduce`` for the paper's Fig. 2-16, and their drawing helpers.

One function per figure (``step_fig2`` ... ``step_fig16``), each taking a
:class:`~stiffchain.paper.recorder.Recorder`: it draws the figure, writes the numbers behind
it as CSV and compares what it computed with what the paper prints.  The closed-form
curves the paper derives (eq. 1, 3, 9-10, 15, from :mod:`stiffchain.paper.report`) are drawn
as references and serve as checks of the solvers' curves.

* two-link chain: Fig. 2 (straight) and 3 (bent), eq. 1 and 3;
* three-link chain: Fig. 5-9 (buckled branches, the quasi-straight chain, the bent U and
  Z chains, the reduced energy E(Δ, φ));
* four-link chain: Fig. 11-16 (energy maps, force-deflection, quasi-buckling, shapes).

Paths that several figures draw are computed once per run (``Recorder.cache``).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from stiffchain.continuation import buckled_branches, trace_path
from stiffchain.critical.modes import buckling
from stiffchain.model.chain import Chain
from stiffchain.model.files import load_model
from stiffchain.model.kinematics import tip_position
from stiffchain.paper.branches import continued_branches, merge_mirror_pairs, straight_branch
from stiffchain.paper.recorder import Recorder, new_figure
from stiffchain.paper.report import (
    PAPER,
    Comparison,
    classified,
    compare,
    paper_shape_name,
    reduced_energy,
    three_link_u_branch,
    two_link_branch,
    two_link_energy,
)
from stiffchain.plotting import (
    EnergyCurve,
    critical_point_xy,
    plot_energy_curves,
    plot_energy_map,
    plot_force_deflection,
    plot_shapes,
    plot_tangent_stiffness,
    reachable_extent,
    scales,
    thin,
    units_caption,
)
from stiffchain.results import Branch, Equilibrium, Event
from stiffchain.search import all_equilibria, global_path
from stiffchain.search.energy_map import CriticalPoint, EnergyMap, energy_map

__all__ = [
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
]


# --- helpers --------------------------------------------------------------------------


def _caption(fig: Any, chain: Chain, model: str = "") -> None:
    """A line under the figure saying what the units are (what k and L are) and which model it is."""
    fig.supxlabel((f"{model}; " if model else "") + units_caption(chain), fontsize=8, color="0.3")


def _cached(rec: Recorder, key: str, compute: Callable[[], Any]) -> Any:
    """``compute()``, once per run: later steps asking for the same ``key`` get the stored result."""
    if key not in rec.cache:
        rec.cache[key] = compute()
    return rec.cache[key]


def _solver_branches(rec: Recorder, chain: Chain, dx_max: float, cache_key: str) -> tuple[Branch, ...]:
    """Every buckled branch of a straight chain (cached between steps)."""
    found: tuple[Branch, ...] = _cached(rec, cache_key, lambda: tuple(buckled_branches(chain, dx_max=dx_max)))
    return found


def _traced(rec: Recorder, chain: Chain, dx_max: float, cache_key: str) -> Branch:
    """The path of ``chain`` from its unloaded state to shortening ``dx_max`` (cached between steps)."""
    path: Branch = _cached(rec, cache_key, lambda: trace_path(chain, dx_max=dx_max))
    return path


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
    rec.compare(
        Comparison(
            f"{what}: max |F_solver - F_formula| over {int(keep.sum())} points",
            "0 (closed form)",
            err,
            err < 1e-6,
            "closed form",
            "the path follower's points against the paper's formula at the same shortening",
        )
    )


# --- the steps ------------------------------------------------------------------------


TWO_LINK_TOP = 5.0  # k/L: top of the force axis of Figs. 2a and 3a


def _two_link(rec: Recorder, alpha: float, model: str, forces: Sequence[float]) -> None:
    chain = load_model(model).chain
    fig, axes = new_figure(1, 2)
    if alpha == 0.0:
        q = np.linspace(1e-3, 2.4, 200)
        exact = [
            two_link_branch(0.0, q, label="buckled, eq. 1"),
            straight_branch(chain, np.linspace(0.0, TWO_LINK_TOP, 51)),
        ]
        result = buckling(chain)
        rec.compare(
            compare("critical force F_c L/k (buckling analysis)", "two_link_critical", result.critical_force)
        )
        rec.compare(
            compare(
                "critical force F_c L/k (limit of eq. 1, q = 1e-6)",
                "two_link_critical",
                float(-two_link_branch(0.0, [1e-6]).points[0].fx),
            )
        )
    else:
        q = np.linspace(-alpha + 0.05, 2.2, 240)
        exact = [two_link_branch(alpha, q, label="eq. 1")]
        rec.compare(
            Comparison(
                "unloaded tip x0/L = 2 cos(alpha)",
                2 * math.cos(alpha),
                float(tip_position(chain.link_lengths, chain.initial_angles)[0]),
                True,
                "eq. 1",
                "model paper-two-link-bent",
            )
        )
    ax = axes[0, 0]
    branches = list(exact)
    solver = (
        _solver_branches(rec, chain, 3.0, f"buckled:{model}")
        if alpha == 0.0
        else (_traced(rec, chain, 3.0, f"trace:{model}"),)
    )
    for b in solver:
        _check_against(
            rec, b, lambda d: _two_link_force(alpha, d), f"path '{b.label}'", skip_straight=alpha == 0.0
        )
    rec.branches_csv("_solver", solver)
    rec.branches_csv("_eq1", exact)
    plot_force_deflection(branches, ax=ax)
    _overlay_points(ax, solver, "path follower (points)")
    ax.set_ylim(-1.0 if alpha else 0.0, TWO_LINK_TOP)
    shown = [float(p.dx) for b in branches for p in b.points if -p.fx <= TWO_LINK_TOP]
    ax.set_xlim(right=1.05 * max(shown))  # no empty band right of where the curve leaves the top
    angle = "α = 0" if alpha == 0.0 else f"α = π/{round(math.pi / alpha)}"
    if alpha and not math.isclose(math.pi / round(math.pi / alpha), alpha):
        angle = f"α = {alpha:.4g}"
    ax.set_title(f"(a) compression -f_x(δx), {angle}: eq. 1 (lines)", fontsize=10)
    qq = np.linspace(-alpha + 1e-3, math.pi - alpha - 0.3, 400) if alpha else np.linspace(-2.6, 2.6, 401)
    curves = []
    rows: list[dict[str, object]] = []
    for f in forces:
        delta, v = two_link_energy(alpha, f, qq)
        curves.append(EnergyCurve(f"F = {f:g} k/L", qq, v))
        rows.extend(
            {"F": f, "q": float(a), "delta": float(d), "V": float(e)}
            for a, d, e in zip(qq, delta, v, strict=True)
        )
    plot_energy_curves(
        curves,
        ax=axes[0, 1],
        xlabel=r"configuration angle $q$ (rad)",
        ylabel=r"potential energy $V / k$ (eq. 3)",
    )
    axes[0, 1].set_title(f"(b) energy curves V(q), {angle}", fontsize=10)
    _caption(fig, chain, model)
    rec.csv("_energy", rows)
    rec.figure(fig)
    if alpha == 0.0:
        rec.note(
            "Panel (b) draws V against the angle q rather than the deflection Δ(q) of the paper: for "
            "alpha = 0, Δ is even in q, and against q the straight equilibrium q = 0 is an interior "
            "point, so its minimum (F < F_c) or maximum (F > F_c) is marked; the CSV has Δ too."
        )
    else:
        rec.note(_bent_energy_note(curves))
    rec.note(
        "Stability of the closed-form points: the Hessian of E - F·p on the roller's constraint "
        "(a dead load, the loading of eq. 3). Forces in k/L, deflections in L."
    )


def _bent_energy_note(curves: Sequence[EnergyCurve]) -> str:
    """Fig. 3b in words, from the curves drawn: how many minima and maxima each has."""
    counts = []
    for c in curves:
        d = np.diff(c.energy)
        counts.append((int(np.sum((d[:-1] < 0) & (d[1:] >= 0))), int(np.sum((d[:-1] > 0) & (d[1:] <= 0)))))
    single = all(c == (1, 0) for c in counts)
    each = (
        "every curve has a single minimum and no maximum"
        if single
        else "; ".join(f"{c.label}: {m} minima, {x} maxima" for c, (m, x) in zip(curves, counts, strict=True))
    )
    return (
        f"Panel (b) draws V against the angle q (the CSV has Δ too). For the bent chain {each}: one "
        "stable equilibrium at every load, which moves continuously with F (marked), and no critical "
        "force F_c: the chain does not buckle but acts as a softening, then stiffening spring."
    )


def _overlay_points(ax: Any, branches: Iterable[Branch], label: str, count: int = 25) -> None:
    """Solver points drawn as open circles over the closed-form lines they should lie on."""
    first = True
    for b in branches:
        if not b.points:
            continue
        length, stiffness = scales(b.points[0].chain)
        pts = thin(b.points, count)
        ax.plot(
            [p.dx / length for p in pts],
            [-p.fx * length / stiffness for p in pts],
            linestyle="none",
            marker="o",
            markersize=4,
            markerfacecolor="none",
            markeredgecolor="black",
            label=label if first else None,
            zorder=4,
        )
        first = False
    if not first:
        ax.legend(fontsize=8, loc="best")


def step_fig2(rec: Recorder) -> None:
    _two_link(rec, 0.0, "paper-two-link", [1.0, 1.5, 2.0, 2.5, 3.0])
    rec.note(
        "Below F_c = 2k/L the energy V(Δ) has its minimum at Δ = 0 (straight); above, the minimum "
        "moves to Δ > 0 and Δ = 0 becomes a maximum: the bifurcation of Fig. 2b."
    )


def step_fig3(rec: Recorder) -> None:
    _two_link(rec, math.pi / 6, "paper-two-link-bent", [-1.0, 0.0, 1.0, 2.0, 3.0])


def step_fig5(rec: Recorder) -> None:
    chain = load_model("paper-three-link").chain
    result = buckling(chain)
    u, z = result.modes
    rec.compare(compare("U critical force F^U L/k (buckling analysis)", "three_link_u", u.load))
    rec.compare(compare("Z critical force F^Z L/k (buckling analysis)", "three_link_z", z.load))
    dx_max = 1.5
    phi_max = math.acos(1.0 - dx_max / 2.0)  # eq. 15's branch up to the same shortening
    exact = three_link_u_branch(np.linspace(1e-3, phi_max, 120), label="U exact (eq. 15)")
    fig, axes = new_figure(1, 2)
    ax = axes[0, 0]
    _reference_line(ax, exact, "U branch, exact (eq. 15)")
    branches: list[Branch] = [straight_branch(chain, np.linspace(0.0, 4.5, 46))]
    solver = _solver_branches(rec, chain, dx_max, "buckled:paper-three-link")
    rec.branches_csv("_branches", solver)
    branches += merge_mirror_pairs(solver)
    for b in solver:
        if b.points and b.points[-1].shape == "U":
            _check_against(
                rec,
                b,
                lambda d: np.arccos(1 - d / 2) / np.sin(np.arccos(1 - d / 2)),
                f"branch '{b.label}' against eq. 15",
                skip_straight=True,
            )
    for mode_number, key in ((1, "three_link_u"), (2, "three_link_z")):
        starts = [b for b in solver if b.mode == mode_number and b.points]
        if starts:
            rec.compare(
                compare(
                    f"force where branch of mode {mode_number} leaves the straight chain",
                    key,
                    float(-starts[0].points[0].fx),
                    digits=3,
                )
            )
    rec.branches_csv("_exact", [exact])
    plot_force_deflection(branches, ax=ax, color_by="branch")
    ax.set_ylim(0.0, 5.0)
    ax.set_title("Fig. 5a: straight chain, branches U± (stable) and Z± (unstable)", fontsize=10)
    ax = axes[0, 1]
    eps = 0.05
    imperfect = Chain([1.0] * 3, [0.0, 1.0, 1.0], [-eps, eps, eps])
    path = _traced(rec, imperfect, dx_max, "trace:quasi-straight")
    rec.branches_csv("_quasi", [path])
    reference = Branch(points=straight_branch(chain, np.linspace(0.0, 1.0, 11)).points + exact.points)
    _reference_line(ax, reference, "straight chain: straight to F = k/L, then U (eq. 15)")
    labelled = Branch(
        points=path.points,
        events=path.events,
        label=f"quasi-straight chain, U{_suffix(path)} ({path.points[-1].sign_pattern})",
    )
    plot_force_deflection([labelled], ax=ax, color_by="branch")
    ax.set_title(f"Fig. 5b: quasi-straight chain, (α1, α2) = (ε, ε), ε = {eps}", fontsize=10)
    _caption(fig, chain, "paper-three-link")
    last = path.points[-1]
    observed = paper_shape_name(last.sign_pattern)
    stays = ", stable all along" if all(p.stable for p in path.points) else ""
    rec.compare(
        Comparison(
            "quasi-straight chain: the one stable shape (signs of q)",
            "U+",
            f"{observed} ({last.sign_pattern}){stays}",
            observed == "U+",
            "Fig. 5b text",
            "a U, chosen by the small bend; its sign is a matter of naming: by the "
            "convention of Fig. 7 (negative (α1, α2) bends into U+) the positive (ε, ε) "
            "of Fig. 5b bends into the mirror image U-, which the paper calls U+",
        )
    )
    rec.figure(fig)
    rec.note(
        "Panel (a): U+ and U- (and Z+ and Z-) are mirror images with the same force at each "
        "shortening, so each pair is one curve; the grey band under U± is the exact eq. 15. Panel (b): "
        "the bent chain's path (continuation) against its reference, the straight chain's stable path "
        "(straight up to F_c = k/L, then the exact U branch of eq. 15, grey band). The bend removes the "
        "bifurcation: the force rises smoothly towards the U branch."
    )


def _suffix(branch: Branch) -> str:
    name = paper_shape_name(branch.points[-1].sign_pattern)
    return name[-1] if name[-1:] in "+-" else ""


def _reference_line(ax: Any, branch: Branch, label: str) -> None:
    """A closed-form reference curve: a wide grey band under the solver's lines."""
    length, stiffness = scales(branch.points[0].chain)
    ax.plot(
        branch.array("dx") / length,
        -branch.array("fx") * length / stiffness,
        color="0.7",
        linewidth=5.0,
        alpha=0.8,
        solid_capstyle="round",
        label=label,
        zorder=1,
    )


def _shape_title(branch: Branch) -> str:
    """Branch name, signs of q, stability; the paper's name and the geometric label only where they differ."""
    last = branch.points[-1]
    stable = "stable" if all(p.stable for p in branch.points[1:]) else "unstable"
    name = paper_shape_name(last.sign_pattern)
    extra = ([f"paper: {name}"] if name != branch.label else []) + (
        [f"geometric {last.shape}"] if last.shape != name.rstrip("+-") else []
    )
    return f"{branch.label}, q signs {last.sign_pattern}" + "".join(f", {e}" for e in extra) + f", {stable}"


def _shapes_after_buckling(rec: Recorder, model: str, dx_max: float, figure: str, *, width: float) -> None:
    """Six shapes along each buckled branch of a straight chain, one sign of each mode, a panel each."""
    chain = load_model(model).chain
    solver = _solver_branches(rec, chain, dx_max, f"buckled:{model}")
    picked = [b for b in solver if b.sign >= 0 and b.points]
    if not picked:
        raise RuntimeError(f"buckled_branches returned no buckled branch of {model}")
    fig, axes = new_figure(1, len(picked), size=(width * len(picked), 4.2))
    for ax, b in zip(axes[0], picked, strict=True):
        plot_shapes(thin(b.points[1:], 6), ax=ax)
        ax.set_title(f"{figure}: {_shape_title(b)}", fontsize=10)
    _caption(fig, chain, model)
    rec.branches_csv("", picked)
    rec.figure(fig)


def step_fig6(rec: Recorder) -> None:
    _shapes_after_buckling(rec, "paper-three-link", 1.5, "Fig. 6", width=5.6)
    rec.note(
        "Six shapes after buckling on each branch, coloured by the shortening (the straight chain "
        "at the bifurcation is left out). The mirror images U- and Z- are the same shapes flipped."
    )


def _branch_energy(branch: Branch, grid: np.ndarray) -> np.ndarray:
    dx = branch.array("dx")
    energy = np.array([p.chain.strain_energy(p.joint_angles) for p in branch.points])
    if dx.size < 2 or np.any(np.diff(dx) <= 0):  # not a function of dx: no single value to compare
        return np.full(grid.shape, np.nan)
    return np.asarray(np.interp(grid, dx, energy, left=np.nan, right=np.nan), dtype=float)


def step_fig7(rec: Recorder) -> None:
    chain = load_model("paper-three-link-u").chain
    dx_max = 1.2
    curves = continued_branches(chain, 0.0, dx_max)
    fig, axes = new_figure()
    ax = axes[0, 0]
    plot_force_deflection(curves, ax=ax, color_by="branch")
    top = 8.0
    ax.set_ylim(min(-0.2, *(float(np.min(-b.array("fx"))) - 0.2 for b in curves)), top)
    ax.set_title("Fig. 7: initial U+, (α1, α2) = (-π/4, -π/3): every equilibrium branch", fontsize=10)
    _caption(fig, chain, "paper-three-link-u")
    rec.branches_csv("", curves)
    rec.figure(fig)
    labels = [b.label for b in curves]
    rec.compare(
        compare(
            "equilibrium branches (continuation from each equilibrium at δx = 0)",
            "fig7_branches",
            ", ".join(labels),
        )
    )
    grid = np.linspace(0.01, dx_max - 0.01, 60)
    energies = np.array([_branch_energy(b, grid) for b in curves])
    covered = np.isfinite(energies).any(axis=0)
    lowest = {labels[int(i)] for i in np.nanargmin(energies[:, covered], axis=0)} if covered.any() else set()
    rec.compare(
        Comparison(
            "branch of least energy at every shortening (the one observed)",
            "U+",
            ", ".join(sorted(lowest)),
            lowest == {"U+"},
            "Fig. 7 text",
            "also the least compressive force",
        )
    )
    held = [b.label for b in curves if all(p.stable for p in b.points)]
    rec.compare(
        Comparison(
            "branches stable with the tip held (local minima of E)",
            None,
            ", ".join(held),
            None,
            "path code",
            "the paper counts two minima and two maxima of E(Δ, φ)",
        )
    )
    for b in curves:
        if b.label == "U-":
            dead = [classified(chain, p.joint_angles, p.force, "roller")[0] for p in b.points]
            unstable = [p.dx for p, i in zip(b.points, dead, strict=True) if i > 0]
            if unstable:
                rec.note(
                    f"U- is a local minimum of the energy with the tip held (solid), but not the least "
                    f"one; under a dead axial load (tip on its roller) it is unstable up to δx ≈ "
                    f"{max(unstable):.2f} L. The paper calls U-, Z+ and Z- unfeasible: only U+, the "
                    "global minimum, is observed."
                )
    rec.note(
        "Each curve is one branch traced by continuation in the shortening from one of the four "
        "equilibria of the unloaded chain (all_equilibria at δx = 0), so every point is an exact "
        "equilibrium and no branch is spliced from another. Names are the paper's: the signs of the "
        "joint angles q, with q1 > 0 for U+ (our angles of the paper's negative (α1, α2)); each "
        "branch keeps its sign pattern all along. Solid: stable with the tip held; dashed: unstable. "
        f"The Z curves rise steeply beyond the top of the plot ({top:g} k/L); the CSV has all points."
    )


FIG8_ZOOM = 0.15  # L: the part of Fig. 8 where Z- gives way to U, drawn enlarged


def step_fig8(rec: Recorder) -> None:
    chain = load_model("paper-three-link-z").chain
    dx = np.linspace(0.0, 1.2, 121)
    path = global_path(chain, dx)
    fig, axes = new_figure(1, 3, size=(18.0, 4.8))
    ax = axes[0, 0]
    others = continued_branches(chain, 0.0, 1.2)
    # the two stable branches born where the symmetric Z- minimum splits (a pitchfork)
    born = continued_branches(chain, 0.06, 1.2, only=lambda e: e.stable)
    others += merge_mirror_pairs(born)
    events_only = Branch(points=path.points[:1], events=path.events)  # its events, drawn over the band
    for target in (ax, axes[0, 1]):
        _reference_line(target, path, "global minimum (the paper's curve)")
        plot_force_deflection([*others, events_only], ax=target, color_by="branch")
    top = max(float(np.max(-b.array("fx"))) for b in [path, *others] if b.points)
    ax.set_ylim(0.0, 1.08 * top)
    ax.set_title("Fig. 8a: initial Z-, (α1, α2) = (π/10, -π/10)", fontsize=10)
    zoom = axes[0, 1]
    window = FIG8_ZOOM
    near = [p for p in path.points if p.dx <= window]
    zoom.set_xlim(0.0, window)
    zoom.set_ylim(0.0, 1.3 * max(-p.fx for p in near))
    zoom.get_legend().remove()
    zoom.set_title(f"Fig. 8b: zoom on δx ≤ {window:g} L (Z- gives way to U)", fontsize=10)
    ax.indicate_inset([0.0, 0.0, window, zoom.get_ylim()[1]], edgecolor="0.4")  # where (b) looks
    plot_shapes(thin(path.points, 9), ax=axes[0, 2])
    axes[0, 2].set_title("Fig. 8c: shape along the global-minimum path", fontsize=10)
    _caption(fig, chain, "paper-three-link-z")
    first, last = path.points[0], path.points[-1]
    rec.compare(
        Comparison(
            "observed shape before and after loading (geometric label)",
            "Z -> U",
            f"{first.shape} -> {last.shape}",
            (first.shape, last.shape) == ("Z", "U"),
            "Fig. 8 text",
        )
    )
    names = (paper_shape_name(first.sign_pattern), paper_shape_name(last.sign_pattern))
    rec.compare(
        Comparison(
            "observed shape before and after loading (signs of q, the paper's names)",
            "Z- -> U+",
            f"{names[0]} ({first.sign_pattern}) -> {names[1]} ({last.sign_pattern})",
            (names[0], names[1][:-1]) == ("Z-", "U"),
            "Fig. 8 text",
            "the chain is mirror-symmetric, so U+ and U- have the same energy at every "
            "shortening: which of the two the minimum path takes is a tie",
        )
    )
    kinds = [e.kind for e in path.events]
    symmetric = bool(np.allclose(np.cumsum(chain.initial_angles), np.cumsum(chain.initial_angles)[::-1]))
    why = "; ".join(f"{e.kind} at dx = {e.dx:.4g} L, -fx = {-e.fx:.4g} k/L" for e in path.events) + (
        ". The unloaded chain is mirror-symmetric (link angles theta_1 = theta_3), so its energy "
        "minimum splits into two mirror-image minima of equal energy (a pitchfork): the path "
        "continues on one of them and the shape changes continuously; the paper, searching a "
        "grid for the global minimum, reads the change as a jump"
        if symmetric and "jump" not in kinds
        else ""
    )
    rec.compare(
        Comparison(
            "how the shape changes",
            "sudden jump",
            "jump" if "jump" in kinds else ", ".join(kinds) or "no event",
            "jump" in kinds,
            "Fig. 8 text",
            why,
        )
    )
    rec.note(
        "Panel (a), enlarged in (b): the global-minimum path (the only curve the paper draws) and, by "
        "continuation, "
        "the other branches: Z- from the unloaded chain (stable until the pitchfork, then a saddle), "
        "Z+ (unstable), and the mirror pair of stable branches born at the pitchfork, traced from "
        "δx = 0.06 L, whose joint-angle signs turn from Z- to U+ or U-. Names are the signs of q "
        "(paper_shape_name); the geometric label (CSV column 'shape') says Z -> U earlier, at "
        f"{next((e.dx for e in path.events if e.kind == 'shape_change'), float('nan')):.3f} L, "
        "when the joints' deflections from the base-tip line become a single bow."
    )
    rec.branches_csv("", [path])
    if others:
        rec.branches_csv("_branches", others)
    rec.figure(fig)


def step_fig9(rec: Recorder) -> None:
    chain = load_model("paper-three-link-z").chain
    grid = np.linspace(-1.6, 1.6, 641)
    deltas = (0.05, 0.1, 0.2, 0.4, 0.6, 0.8)
    fig, axes = new_figure(2, 3, size=(16.0, 8.0))
    rows: list[dict[str, object]] = []
    minima: list[float] = []
    patterns: list[str] = []
    for letter, ax, d in zip("abcdef", axes.ravel(), deltas, strict=True):
        phi = np.union1d(grid, reach_limits(chain, d))  # the curves run up to where the elbows meet
        energy = reduced_energy(chain, d, 0.0, phi[:, None])
        curves = [
            EnergyCurve(r"elbow $q_3 \geq 0$", phi, energy[0]),
            EnergyCurve(r"elbow $q_3 \leq 0$", phi, energy[1]),
        ]
        plot_energy_curves(
            curves, ax=ax, xlabel=r"base angle $\varphi$ (rad)", ylabel=r"strain energy $E / k$"
        )
        best = _global_minimum(chain, d)
        if best is None:  # no equilibrium found: read the minimum off the sampled curves
            flat = int(np.nanargmin(energy))
            minima.append(float(phi[flat % phi.size]))
            named = ""
        else:
            minima.append(float(best.joint_angles[0]))
            patterns.append(best.sign_pattern)
            name = paper_shape_name(patterns[-1])
            named = f", signs {patterns[-1]}" + (f" ({name})" if name != patterns[-1] else "")
        ax.set_title(f"Fig. 9{letter}: Δ = {d:g} L, least E at φ = {minima[-1]:+.3f}{named}", fontsize=10)
        rows.extend(
            {"delta": d, "phi": float(p), "E_elbow_plus": float(a), "E_elbow_minus": float(b)}
            for p, a, b in zip(phi, energy[0], energy[1], strict=True)
        )
    _caption(fig, chain, "paper-three-link-z")
    rec.csv("", rows)
    rec.figure(fig)
    _fig9_map(rec, chain)
    sign_change = any(a < 0 < b for a, b in itertools.pairwise(minima))
    rec.compare(
        Comparison(
            "base angle of the global minimum turns from negative to positive",
            "yes",
            "yes" if sign_change else "no",
            sign_change,
            "Fig. 9 text",
            "phi at the minimum: " + ", ".join(f"{m:+.3f}" for m in minima),
        )
    )
    if any(patterns):
        rec.compare(
            Comparison(
                "signs of q at the global minimum, growing Δ",
                "-+- (Z-) first, U+ at the end",
                ", ".join(
                    f"{d:g}: {p} ({paper_shape_name(p)})" for d, p in zip(deltas, patterns, strict=True)
                ),
                paper_shape_name(patterns[0]) == "Z-" and paper_shape_name(patterns[-1])[:-1] == "U",
                "Fig. 9 text",
                "past the pitchfork the two mirror-image minima have the same "
                "energy, so the sign of the final U (and of φ) is a tie",
            )
        )
    rec.note("E(Δ, φ) of eq. 9-10: the last two angles from the two-link inverse kinematics, both elbows.")
    rec.note(
        "Shape names: the paper names a state by the signs of its joint angles q (Fig. 9: -+- is Z-, "
        "+-+ is Z+); the project's geometric label (column 'shape' of the CSVs) is the pattern of the "
        "joints' lateral deflections from the base-tip line. Both are given; they differ on the way "
        "from Z to U, where q still has Z signs while the joints already bow one way."
    )


def reach_limits(chain: Chain, dx: float) -> np.ndarray:
    """Base angles ``φ`` at which the last two links of a three-link chain just reach the tip held at
    shortening ``dx`` (stretched or folded: the two elbows meet), each nudged into the reachable side.

    With the first link at ``φ`` its end is ``L1 (cos φ, sin φ)``; the tip ``T`` is reachable while
    ``|a - b| <= |T - L1 (cos φ, sin φ)| <= a + b`` (``a``, ``b`` the last two links), so each
    limit solves ``|T| cos(φ - atan2(T)) = (|T|² + L1² - r²) / (2 L1)`` for ``r = a + b`` and ``|a - b|``.
    """
    lengths = chain.link_lengths
    x0, y0 = tip_position(lengths, chain.initial_angles)
    tx, ty = x0 - dx, y0
    first, a, b = (float(v) for v in lengths)
    radius, beta = math.hypot(tx, ty), math.atan2(ty, tx)
    found = []
    for r in (a + b, abs(a - b)):
        c = (radius**2 + first**2 - r**2) / (2.0 * first * radius) if radius > 0 else math.inf
        if abs(c) > 1.0:
            continue
        for sign in (1.0, -1.0):
            phi = beta + sign * math.acos(c)
            for nudge in (0.0, *(s * 10.0**e for e in range(-15, -6) for s in (1.0, -1.0))):
                if np.all(np.isfinite(reduced_energy(chain, dx, 0.0, [[phi + nudge]]))):
                    found.append(phi + nudge)
                    break
    return np.array(sorted(found))


def _global_minimum(chain: Chain, dx: float) -> Equilibrium | None:
    """The least-energy equilibrium with the tip held at shortening ``dx`` (``None`` if there is none).

    Mirror-image twins of equal energy (to 1e-9) are a tie, broken towards the larger base
    angle ``q1`` (the paper's ``φ > 0`` after the change of shape).
    """
    found = all_equilibria(chain, dx=dx, dy=0.0)
    if not found.equilibria:
        return None
    least = float(np.min(found.energies))
    tied = [
        e
        for e, en in zip(found.equilibria, found.energies, strict=True)
        if en <= least + 1e-9 * (1.0 + abs(least))
    ]
    chosen: Equilibrium = max(tied, key=lambda e: float(e.joint_angles[0]))
    return chosen


def _fig9_map(rec: Recorder, chain: Chain) -> None:
    """The solver's E(dx, phi) map beside the curves, and the two evaluations of eq. 9-10 compared."""
    fig, axes = new_figure(1, 2)
    worst = 0.0
    maps = [
        band_map(chain, dx=(0.0, 0.8), coordinates="dx-phi", elbow=elbow, grid=(41, 181)) for elbow in (1, -1)
    ]
    levels = _shared_levels(maps)
    for ax, emap in zip(axes[0], maps, strict=True):
        elbow = emap.elbow
        plot_energy_map(emap, ax=ax, levels=levels)
        ax.set_xlabel(r"tip shortening $\delta_x / L$")
        ax.set_title(f"Fig. 9 map: E(δx, φ), elbow q3 {'≥' if elbow > 0 else '≤'} 0", fontsize=10)
        row = 0 if elbow > 0 else 1
        phis = np.asarray(emap.y)[:, None]
        mine = np.array([reduced_energy(chain, float(d), 0.0, phis)[row] for d in np.asarray(emap.x)]).T
        both = np.isfinite(mine) & np.isfinite(emap.energy)
        worst = max(worst, float(np.max(np.abs(mine[both] - np.asarray(emap.energy)[both]))))
    _caption(fig, chain, "paper-three-link-z")
    rec.figure(fig, "_map")
    rec.compare(
        Comparison(
            "max |E| difference: these curves vs the energy_map module",
            0.0,
            worst,
            worst < 1e-9,
            "eq. 9-10",
            "two implementations of the reduced energy",
        )
    )


def band_map(chain: Chain, **options: Any) -> EnergyMap:
    """:func:`energy_map` over the box of its reachable cells only.

    The default grid spans a full turn of each angle, but the configurations that reach the
    tip often form a thin band: a first map finds the band, a second one spends the whole
    grid on it (finer cells, smoother edges, the same critical points).
    """
    coarse = (
        dict(options, grid=(options.get("grid", (181, 181))[0], 91))
        if options.get("coordinates") == "dx-phi"
        else dict(options, grid=91)
    )  # enough to find the band
    first = energy_map(chain, **coarse)
    (x_low, x_high), (y_low, y_high) = reachable_extent(first.x, first.y, first.energy)
    if options.get("coordinates") == "dx-phi":
        return energy_map(chain, **options, y_range=(y_low, y_high))
    return energy_map(chain, **options, x_range=(x_low, x_high), y_range=(y_low, y_high))


def _shared_levels(maps: Sequence[EnergyMap], count: int = 30) -> list[float]:
    """Contour levels over the finite energies of every map: one colour scale for all panels."""
    values = np.concatenate([np.asarray(m.energy)[np.isfinite(m.energy)] for m in maps])
    return [float(v) for v in np.linspace(float(values.min()), float(values.max()), count)]


def _energy_map_step(
    rec: Recorder, model: str, dx: float, expected_key: str, elbows: Sequence[int] = (1,)
) -> None:
    figure = "Fig. " + expected_key[3:5]
    chain = load_model(model).chain
    fig, axes = new_figure(1, len(elbows))
    points: list[CriticalPoint] = []  # of every map, each equilibrium once
    maps = [band_map(chain, dx=dx, elbow=elbow) for elbow in elbows]
    levels = _shared_levels(maps)
    for ax, emap in zip(axes[0], maps, strict=True):
        plot_energy_map(emap, ax=ax, levels=levels)
        side = "q4 > 0" if emap.elbow > 0 else "q4 < 0"
        ax.set_title(f"{figure}: E(q1, q2) at δx = {dx:g} L, δy = 0, elbow {side}", fontsize=10)
        for p in emap.critical_points:
            if not any(
                np.max(np.abs(other.equilibrium.joint_angles - p.equilibrium.joint_angles)) < 1e-6
                for other in points
            ):
                points.append(p)
    kinds = ("minimum", "maximum", "saddle")
    counts = {k: sum(1 for p in points if p.kind == k) for k in kinds}
    names = {"minimum": "min", "maximum": "max", "saddle": "saddle"}
    text = ", ".join(f"{counts[k]} {names[k]}" for k in kinds if counts[k])
    if expected_key == "fig16_equilibria":
        text = f"{counts['minimum']} stable, {len(points) - counts['minimum']} unstable"
    listed = ", ".join(
        f"{p.kind} {p.equilibrium.shape} (q signs {p.equilibrium.sign_pattern} = "
        f"{paper_shape_name(p.equilibrium.sign_pattern)}, index {p.equilibrium.index})"
        for p in points
    )
    rec.compare(
        compare(
            "critical points on the map" + (" (both elbows)" if len(elbows) > 1 else ""),
            expected_key,
            text,
            note=f"computed: {listed}; each polished by Newton and classified by the index of "
            "its reduced Hessian (0 minimum, 1 saddle, 2 maximum), where the paper reads the "
            "kind off the drawn surface",
        )
    )
    found = tuple(all_equilibria(chain, dx=dx, dy=0.0).equilibria)
    stable = sum(1 for e in found if e.stable)
    on_map = sorted(p.equilibrium.shape for p in points)
    missing = sorted(set(on_map) - {e.shape for e in found})
    if missing:
        rec.note(
            f"The map holds equilibria of shape {', '.join(missing)} that all_equilibria did not "
            "report at this tip position: the two searches disagree."
        )
    rec.compare(
        Comparison(
            "every equilibrium at this tip position (all_equilibria)",
            str(PAPER[expected_key].value) if expected_key == "fig16_equilibria" else None,
            f"{stable} stable, {len(found) - stable} unstable: "
            + ", ".join(f"{e.shape} {e.sign_pattern} (index {e.index})" for e in found),
            (f"{stable} stable, {len(found) - stable} unstable" == PAPER[expected_key].value)
            if expected_key == "fig16_equilibria"
            else None,
            "path code",
            "the map shows one or two elbow branches; this counts all",
        )
    )
    stable_points = [p.equilibrium for p in points if p.kind == "minimum"]
    if expected_key == "fig13_critical_points" and stable_points:
        geometric = sorted({e.shape for e in stable_points})
        path = _traced(rec, chain, 1.2, f"trace:{model}")
        here = min(path.points, key=lambda p: abs(p.dx - dx))
        reached = min(
            stable_points, key=lambda e: float(np.max(np.abs(e.joint_angles - here.joint_angles)))
        ).sign_pattern
        others = sorted({e.sign_pattern for e in stable_points} - {reached})
        rec.compare(
            Comparison(
                "shape of the stable point on the loading path, by the signs of q",
                "Z",
                f"{paper_shape_name(reached)} ({reached})",
                paper_shape_name(reached)[:-1] == "Z",
                "Fig. 13 text",
                f"geometric label {', '.join(geometric)} (see the note)"
                + (
                    f"; the other minimum ({', '.join(others)}) is not reached from the unloaded chain"
                    if others
                    else ""
                ),
            )
        )
        rec.note(
            "Why the paper calls the stable state at δx = 0.4 L a Z shape while the geometric label "
            "says U: the paper names a shape by the signs of the joint angles q (Table 3: "
            "Z = -+-+), and along the whole path of this chain q keeps the Z signs -+-+. The "
            "project's label looks at the joints' lateral deflections from the base-tip line, "
            "which after the quasi-buckling (Fig. 14) form a single bow: U. Both describe the same "
            "configuration."
        )
    rows = [{"kind": p.kind, **_point_row(p)} for p in points]
    rec.csv("_critical_points", rows)
    _caption(fig, chain, model)
    rec.figure(fig)


def _point_row(point: CriticalPoint) -> dict[str, object]:
    x, y = critical_point_xy(point)
    eq = point.equilibrium
    return {
        "x": x,
        "y": y,
        "energy": float(point.energy),
        "fx": eq.fx,
        "fy": eq.fy,
        "index": eq.index,
        "shape": eq.shape,
        "sign_pattern": eq.sign_pattern,
        "paper_name": paper_shape_name(eq.sign_pattern),
    }


def step_fig11(rec: Recorder) -> None:
    _energy_map_step(rec, "paper-four-link-u", 0.4, "fig11_critical_points")


def step_fig13(rec: Recorder) -> None:
    _energy_map_step(rec, "paper-four-link-z", 0.4, "fig13_critical_points")


def step_fig16(rec: Recorder) -> None:
    _energy_map_step(rec, "paper-four-link", 0.5, "fig16_equilibria", elbows=(1, -1))


@dataclass(frozen=True)
class StiffnessDrop:
    """How the tangent stiffness and the smallest stability eigenvalue behave along a path.

    Read off the path's points (no model of the curve): ``steepest_dx`` is where the
    stiffness ``d(-f_x)/d(delta_x)`` falls fastest, ``eigen_dx`` where the smallest
    stability eigenvalue has its least interior value, ``stiffness_min_dx`` where the
    stiffness is least.  Forces per length in ``k/L^2``, eigenvalues in ``k``, for a chain
    with ``L = k = 1``.
    """

    start_stiffness: float
    steepest_dx: float
    stiffness_at_eigen_min: float
    eigen_dx: float
    eigen_min: float
    stiffness_min_dx: float
    stiffness_min: float
    stiffness_after: float
    after_dx: float
    falls_through: bool  # the stiffness decreases through the eigenvalue's minimum (no minimum of its own)


def stiffness_drop(branch: Branch) -> StiffnessDrop:
    """The numbers of :class:`StiffnessDrop` for ``branch`` (points with a finite stiffness)."""
    pts = [p for p in branch.points if math.isfinite(p.tangent_stiffness)]
    dx = np.array([p.dx for p in pts])
    kt = np.array([p.tangent_stiffness for p in pts])
    ev = np.array([p.min_eigenvalue for p in pts])
    slope = np.gradient(kt, dx)
    steep = int(np.argmin(slope))
    inner = int(np.argmin(ev[1:-1])) + 1
    after = min(int(np.searchsorted(dx, 1.25 * dx[inner])), dx.size - 1)
    least = int(np.argmin(kt))
    falls = bool(kt[inner - 1] > kt[inner] > kt[inner + 1])
    return StiffnessDrop(
        float(kt[0]),
        float(dx[steep]),
        float(kt[inner]),
        float(dx[inner]),
        float(ev[inner]),
        float(dx[least]),
        float(kt[least]),
        float(kt[after]),
        float(dx[after]),
        falls,
    )


def quasi_buckling_note(drop: StiffnessDrop, event: Event) -> str:
    """What Fig. 14's numbers show, in words: where the stiffness falls and where the eigenvalue is least."""
    assert event.point is not None
    at = event.point
    stiffness = (
        f"it keeps falling through it, to its least value {drop.stiffness_min:.3g} k/L² at "
        f"δx = {drop.stiffness_min_dx:.2f} L"
        if drop.falls_through
        else "the stiffness has a local minimum there too"
    )
    return (
        f"Panel (c): the tangent stiffness d(-f_x)/dδx falls steeply from "
        f"{drop.start_stiffness:.3g} k/L² at δx = 0 to {drop.stiffness_after:.3g} k/L² "
        f"at δx = {drop.after_dx:.3f} L, fastest near δx = {drop.steepest_dx:.3f} L. "
        "The sharp minimum is in the smallest stability eigenvalue (dotted): "
        f"{at.min_eigenvalue:.3g} k at the quasi-buckling (star, δx = {event.dx:.3f} L), "
        "well above zero, so the path stays stable; the stiffness there is "
        f"{at.tangent_stiffness:.3g} k/L² and {stiffness}. The geometric label changes Z -> U "
        "after it (diamond), but the joint angles keep the Z signs -+-+ all along: that is why "
        "the paper still calls the state at δx = 0.4 L (Fig. 13) a Z shape."
    )


def _four_link_curves(rec: Recorder, model: str, quasi_expected: bool) -> None:
    chain = load_model(model).chain
    path = _traced(rec, chain, 1.2, f"trace:{model}")
    fig, axes = new_figure(1, 3, size=(17.0, 4.6))
    plot_force_deflection(path, ax=axes[0, 0], component="fx")
    plot_force_deflection(path, ax=axes[0, 1], component="fy")
    plot_tangent_stiffness(path, ax=axes[0, 2])
    figure = "Fig. 14" if quasi_expected else "Fig. 12"
    axes[0, 0].set_title(f"{figure}a: compression -f_x(δx), δy = 0", fontsize=10)
    axes[0, 1].set_title(f"{figure}b: lateral reaction f_y(δx) (paper: F_y = -f_y)", fontsize=10)
    axes[0, 2].set_title(f"{figure}c: tangent stiffness and stability", fontsize=10)
    _caption(fig, chain, model)
    patterns = list(dict.fromkeys(p.sign_pattern for p in path.points[1:]))
    shapes = list(dict.fromkeys(p.shape for p in path.points))
    changes = [e for e in path.events if e.kind == "shape_change"]
    rec.compare(
        Comparison(
            "signs of q along the path (the paper's shape)",
            "Z" if quasi_expected else "U",
            " -> ".join(f"{p} ({paper_shape_name(p)})" for p in patterns),
            {paper_shape_name(p)[:-1] for p in patterns} == {"Z" if quasi_expected else "U"},
            "Fig. 13/14 text" if quasi_expected else "Fig. 11/12 text",
            "geometric label along the path: "
            + " -> ".join(shapes)
            + "".join(f"; {e.detail} at δx = {e.dx:.3f} L" for e in changes),
        )
    )
    quasi = [e for e in path.events if e.kind == "quasi_buckling"]
    rec.compare(
        Comparison(
            "quasi-buckling on the path",
            "yes" if quasi_expected else "no",
            "yes" if quasi else "no",
            bool(quasi) == quasi_expected,
            "Fig. 12/14 text",
            "; ".join(f"at dx = {e.dx:.4g}, -fx = {-e.fx:.4g}" for e in quasi),
        )
    )
    rec.branches_csv("", [path])
    rec.figure(fig)
    if quasi_expected and quasi:
        rec.note(quasi_buckling_note(stiffness_drop(path), quasi[0]))
    elif not quasi_expected:
        drop = stiffness_drop(path)
        rec.note(
            f"Panel (c): the tangent stiffness d(-f_x)/dδx falls from {drop.start_stiffness:.3g} k/L² "
            f"to {drop.stiffness_min:.3g} k/L² (at δx = {drop.stiffness_min_dx:.2f} L) without the "
            "sharp dip of the Z chain (Fig. 14): the smallest stability eigenvalue has no deep interior "
            "minimum, so there is no quasi-buckling."
        )


def step_fig12(rec: Recorder) -> None:
    _four_link_curves(rec, "paper-four-link-u", quasi_expected=False)


def step_fig14(rec: Recorder) -> None:
    _four_link_curves(rec, "paper-four-link-z", quasi_expected=True)


def step_fig15(rec: Recorder) -> None:
    _shapes_after_buckling(rec, "paper-four-link", 1.0, "Fig. 15", width=5.4)
    rec.note(
        "Six shapes after buckling on each branch of the straight four-link chain (one sign of each "
        "mode; the other is its mirror image). Titles give the branch name, the signs of q, the "
        "paper's name for them (Table 3) and the geometric label where these differ from the name."
    )
