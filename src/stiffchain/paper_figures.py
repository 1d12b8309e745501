"""The steps of ``stiffchain reproduce`` for the paper's Fig. 2-16, and their drawing helpers.

One function per figure (``step_fig2`` ... ``step_fig16``), each taking a
:class:`~stiffchain.recorder.Recorder`: it draws the figure, writes the numbers behind
it as CSV and compares what it computed with what the paper prints.  The closed-form
curves the paper derives (eq. 1, 3, 9-10, 15, from :mod:`stiffchain.report`) are drawn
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
import textwrap
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np

from .buckling import buckling
from .continuation import buckled_branches, trace_path
from .energy_map import CriticalPoint, energy_map
from .equilibria import all_equilibria, global_path, strain_energy
from .io import load_model
from .kinematics import tip_position
from .model import Chain
from .paper_branches import continued_branches, merge_mirror_pairs, straight_branch
from .path import Branch, Equilibrium
from .plotting import (
    EnergyCurve,
    critical_point_xy,
    plot_energy_curves,
    plot_energy_map,
    plot_force_deflection,
    plot_shapes,
    scales,
    thin,
)
from .recorder import Recorder, new_figure
from .report import (
    PAPER,
    Comparison,
    compare,
    constrained_index,
    paper_shape_name,
    reduced_energy,
    three_link_u_branch,
    two_link_branch,
    two_link_energy,
)

__all__ = [
    "step_fig2", "step_fig3", "step_fig5", "step_fig6", "step_fig7", "step_fig8", "step_fig9",
    "step_fig11", "step_fig12", "step_fig13", "step_fig14", "step_fig15", "step_fig16",
]


# --- helpers --------------------------------------------------------------------------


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
    rec.compare(Comparison(f"{what}: max |F_solver - F_formula| over {int(keep.sum())} points",
                           "0 (closed form)", err, err < 1e-6, "closed form",
                           "the path follower's points against the paper's formula at the same shortening"))


# --- the steps ------------------------------------------------------------------------


def _two_link(rec: Recorder, alpha: float, model: str, forces: Sequence[float]) -> None:
    chain = load_model(model).chain
    fig, axes = new_figure(1, 2)
    if alpha == 0.0:
        q = np.linspace(1e-3, 2.4, 200)
        exact = [two_link_branch(0.0, q, label="buckled, eq. 1"),
                 straight_branch(chain, np.linspace(0.0, 3.5, 36))]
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
    solver = (_solver_branches(rec, chain, 3.0, f"buckled:{model}") if alpha == 0.0
              else (_traced(rec, chain, 3.0, f"trace:{model}"),))
    for b in solver:
        _check_against(rec, b, lambda d: _two_link_force(alpha, d), f"path '{b.label}'",
                       skip_straight=alpha == 0.0)
    rec.branches_csv("_solver", solver)
    rec.branches_csv("_eq1", exact)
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
    chain = load_model("paper-three-link").chain
    result = buckling(chain)
    u, z = result.modes
    rec.compare(compare("U critical force F^U L/k (buckling analysis)", "three_link_u", u.force))
    rec.compare(compare("Z critical force F^Z L/k (buckling analysis)", "three_link_z", z.force))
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
            _check_against(rec, b, lambda d: (np.arccos(1 - d / 2) / np.sin(np.arccos(1 - d / 2))),
                           f"branch '{b.label}' against eq. 15", skip_straight=True)
    for mode_number, key in ((1, "three_link_u"), (2, "three_link_z")):
        starts = [b for b in solver if b.mode == mode_number and b.points]
        if starts:
            rec.compare(compare(f"force where branch of mode {mode_number} leaves the straight chain",
                                key, float(-starts[0].points[0].fx), digits=3))
    rec.branches_csv("_exact", [exact])
    plot_force_deflection(branches, ax=ax, color_by="branch")
    ax.set_ylim(0.0, 5.0)
    ax.set_title("Fig. 5a: straight chain, branches U± (stable) and Z± (unstable)", fontsize=10)
    ax = axes[0, 1]
    eps = 0.05
    imperfect = Chain([1.0] * 3, [0.0, 1.0, 1.0], [-eps, eps, eps])  # type: ignore[arg-type]
    path = _traced(rec, imperfect, dx_max, "trace:quasi-straight")
    rec.branches_csv("_quasi", [path])
    reference = Branch(points=straight_branch(chain, np.linspace(0.0, 1.0, 11)).points + exact.points)
    _reference_line(ax, reference, "straight chain: straight to F = k/L, then U (eq. 15)")
    labelled = Branch(points=path.points, events=path.events,
                      label=f"quasi-straight chain, U{_suffix(path)} ({path.points[-1].sign_pattern})")
    plot_force_deflection([labelled], ax=ax, color_by="branch")
    ax.set_title(f"Fig. 5b: quasi-straight chain, (α1, α2) = (ε, ε), ε = {eps}", fontsize=10)
    last = path.points[-1]
    observed = paper_shape_name(last.sign_pattern)
    stays = ", stable all along" if all(p.stable for p in path.points) else ""
    rec.compare(Comparison("quasi-straight chain: the one stable shape (signs of q)", "U+",
                           f"{observed} ({last.sign_pattern}){stays}", observed == "U+", "Fig. 5b text",
                           "a U, chosen by the small bend; its sign is a matter of naming: by the "
                           "convention of Fig. 7 (negative (α1, α2) bends into U+) the positive (ε, ε) "
                           "of Fig. 5b bends into the mirror image U-, which the paper calls U+"))
    rec.figure(fig)
    rec.note("Panel (a): U+ and U- (and Z+ and Z-) are mirror images with the same force at each "
             "shortening, so each pair is one curve; the grey band under U± is the exact eq. 15. Panel (b): "
             "the bent chain's path (continuation) against its reference, the straight chain's stable path "
             "(straight up to F_c = k/L, then the exact U branch of eq. 15, grey band). The bend removes the "
             "bifurcation: the force rises smoothly towards the U branch.")


def _suffix(branch: Branch) -> str:
    name = paper_shape_name(branch.points[-1].sign_pattern)
    return name[-1] if name[-1:] in "+-" else ""


def _reference_line(ax: Any, branch: Branch, label: str) -> None:
    """A closed-form reference curve: a wide grey band under the solver's lines."""
    length, stiffness = scales(branch.points[0].chain)
    ax.plot(branch.array("dx") / length, -branch.array("fx") * length / stiffness, color="0.7",
            linewidth=5.0, alpha=0.8, solid_capstyle="round", label=label, zorder=1)


def _shape_title(branch: Branch) -> str:
    last = branch.points[-1]
    stable = "stable" if all(p.stable for p in branch.points[1:]) else "unstable"
    return (f"{branch.label}: {last.shape} shape, q signs {last.sign_pattern} "
            f"(paper: {paper_shape_name(last.sign_pattern)}), {stable}")


def _shapes_after_buckling(rec: Recorder, model: str, dx_max: float, figure: str, *, width: float,
                           wrap: int | None = None) -> None:
    """Six shapes along each buckled branch of a straight chain, one sign of each mode, a panel each."""
    solver = _solver_branches(rec, load_model(model).chain, dx_max, f"buckled:{model}")
    picked = [b for b in solver if b.sign >= 0 and b.points]
    if not picked:
        raise RuntimeError(f"buckled_branches returned no buckled branch of {model}")
    fig, axes = new_figure(1, len(picked), size=(width * len(picked), 4.0))
    for ax, b in zip(axes[0], picked, strict=True):
        plot_shapes(thin(b.points[1:], 6), ax=ax)
        title = f"{figure}: {_shape_title(b)}"
        ax.set_title(title if wrap is None else "\n".join(textwrap.wrap(title, wrap)), fontsize=9)
    rec.branches_csv("", picked)
    rec.figure(fig)


def step_fig6(rec: Recorder) -> None:
    _shapes_after_buckling(rec, "paper-three-link", 1.5, "Fig. 6", width=5.6)
    rec.note("Six shapes after buckling on each branch, coloured by the shortening (the straight chain "
             "at the bifurcation is left out). The mirror images U- and Z- are the same shapes flipped.")


def _branch_energy(branch: Branch, grid: np.ndarray) -> np.ndarray:
    dx = branch.array("dx")
    energy = np.array([strain_energy(p.chain, p.joint_angles) for p in branch.points])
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


def step_fig8(rec: Recorder) -> None:
    chain = load_model("paper-three-link-z").chain
    dx = np.linspace(0.0, 1.2, 121)
    path = global_path(chain, dx)
    fig, axes = new_figure(1, 2)
    ax = axes[0, 0]
    others = continued_branches(chain, 0.0, 1.2)
    # the two stable branches born where the symmetric Z- minimum splits (a pitchfork)
    born = continued_branches(chain, 0.06, 1.2, only=lambda e: e.stable)
    others += merge_mirror_pairs(born)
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
    names = (paper_shape_name(first.sign_pattern), paper_shape_name(last.sign_pattern))
    rec.compare(Comparison("observed shape before and after loading (signs of q, the paper's names)",
                           "Z- -> U+",
                           f"{names[0]} ({first.sign_pattern}) -> {names[1]} ({last.sign_pattern})",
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
    chain = load_model("paper-three-link-z").chain
    phi = np.linspace(-1.6, 1.6, 641)
    deltas = (0.05, 0.1, 0.2, 0.4, 0.6, 0.8)
    fig, axes = new_figure(2, 3, size=(15.0, 7.6))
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
        if best is None:  # no equilibrium found: read the minimum off the sampled curves
            flat = int(np.nanargmin(energy))
            minima.append(float(phi[flat % phi.size]))
            named = ""
        else:
            minima.append(float(best.joint_angles[0]))
            patterns.append(best.sign_pattern)
            named = f", q signs {patterns[-1]} ({paper_shape_name(patterns[-1])})"
        ax.set_title(f"Fig. 9: Δ = {d:g} L, global min. at φ = {minima[-1]:+.3f}{named}", fontsize=10)
        rows.extend({"delta": d, "phi": float(p), "E_elbow_plus": float(a), "E_elbow_minus": float(b)}
                    for p, a, b in zip(phi, energy[0], energy[1], strict=True))
    rec.csv("", rows)
    rec.figure(fig)
    _fig9_map(rec, chain)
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
    """The least-energy equilibrium with the tip held at shortening ``dx`` (``None`` if there is none).

    Mirror-image twins of equal energy (to 1e-9) are a tie, broken towards the larger base
    angle ``q1`` (the paper's ``φ > 0`` after the change of shape).
    """
    found = all_equilibria(chain, dx=dx, dy=0.0)
    if not found.equilibria:
        return None
    least = float(np.min(found.energies))
    tied = [e for e, en in zip(found.equilibria, found.energies, strict=True)
            if en <= least + 1e-9 * (1.0 + abs(least))]
    chosen: Equilibrium = max(tied, key=lambda e: float(e.joint_angles[0]))
    return chosen


def _fig9_map(rec: Recorder, chain: Chain) -> None:
    """The solver's E(dx, phi) map beside the curves, and the two evaluations of eq. 9-10 compared."""
    fig, axes = new_figure(1, 2)
    worst = 0.0
    for ax, elbow in zip(axes[0], (1, -1), strict=True):
        emap = energy_map(chain, dx=(0.0, 0.8), coordinates="dx-phi", elbow=elbow, grid=(41, 181))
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
    chain = load_model(model).chain
    fig, axes = new_figure(1, len(elbows))
    points: list[CriticalPoint] = []  # of every map, each equilibrium once
    for ax, elbow in zip(axes[0], elbows, strict=True):
        emap = energy_map(chain, dx=dx, elbow=elbow)
        plot_energy_map(emap, ax=ax)
        side = "q4 > 0" if elbow > 0 else "q4 < 0"
        ax.set_title(f"{figure}: {model}, E(q1, q2) at δx = {dx:g} L, δy = 0 ({side})", fontsize=10)
        for p in emap.critical_points:
            if not any(np.max(np.abs(other.equilibrium.joint_angles - p.equilibrium.joint_angles)) < 1e-6
                       for other in points):
                points.append(p)
    kinds = ("minimum", "maximum", "saddle")
    counts = {k: sum(1 for p in points if p.kind == k) for k in kinds}
    names = {"minimum": "min", "maximum": "max", "saddle": "saddle"}
    text = ", ".join(f"{counts[k]} {names[k]}" for k in kinds if counts[k])
    if expected_key == "fig16_equilibria":
        text = f"{counts['minimum']} stable, {len(points) - counts['minimum']} unstable"
    listed = ", ".join(
        f"{p.kind} {p.equilibrium.shape} (q signs {p.equilibrium.sign_pattern} = "
        f"{paper_shape_name(p.equilibrium.sign_pattern)}, index {p.equilibrium.index})" for p in points
    )
    rec.compare(compare("critical points on the map" + (" (both elbows)" if len(elbows) > 1 else ""),
                        expected_key, text,
                        note=f"computed: {listed}; each polished by Newton and classified by the index of "
                        "its reduced Hessian (0 minimum, 1 saddle, 2 maximum), where the paper reads the "
                        "kind off the drawn surface"))
    found = tuple(all_equilibria(chain, dx=dx, dy=0.0).equilibria)
    stable = sum(1 for e in found if e.stable)
    on_map = sorted(p.equilibrium.shape for p in points)
    missing = sorted(set(on_map) - {e.shape for e in found})
    if missing:
        rec.note(f"The map holds equilibria of shape {', '.join(missing)} that all_equilibria did not "
                 "report at this tip position: the two searches disagree.")
    rec.compare(Comparison("every equilibrium at this tip position (all_equilibria)",
                           str(PAPER[expected_key].value) if expected_key == "fig16_equilibria" else None,
                           f"{stable} stable, {len(found) - stable} unstable: "
                           + ", ".join(f"{e.shape} {e.sign_pattern} (index {e.index})" for e in found),
                           (f"{stable} stable, {len(found) - stable} unstable"
                            == PAPER[expected_key].value)
                           if expected_key == "fig16_equilibria" else None,
                           "path code", "the map shows one or two elbow branches; this counts all"))
    stable_points = [p.equilibrium for p in points if p.kind == "minimum"]
    if expected_key == "fig13_critical_points" and stable_points:
        geometric = sorted({e.shape for e in stable_points})
        path = _traced(rec, chain, 1.2, f"trace:{model}")
        here = min(path.points, key=lambda p: abs(p.dx - dx))
        reached = min(stable_points, key=lambda e: float(
            np.max(np.abs(e.joint_angles - here.joint_angles)))).sign_pattern
        others = sorted({e.sign_pattern for e in stable_points} - {reached})
        rec.compare(Comparison("shape of the stable point on the loading path, by the signs of q", "Z",
                               f"{paper_shape_name(reached)} ({reached})",
                               paper_shape_name(reached)[:-1] == "Z", "Fig. 13 text",
                               f"geometric label {', '.join(geometric)} (see the note)"
                               + (f"; the other minimum ({', '.join(others)}) is not reached from the "
                                  "unloaded chain" if others else "")))
        rec.note("Why the paper calls the stable state at δx = 0.4 L a Z shape while the geometric label "
                 "says U: the paper names a shape by the signs of the joint angles q (Table 3: "
                 "Z = -+-+), and along the whole path of this chain q keeps the Z signs -+-+. The "
                 "project's label looks at the joints' lateral deflections from the base-tip line, "
                 "which after the quasi-buckling (Fig. 14) form a single bow: U. Both describe the same "
                 "configuration.")
    rows = [{"kind": p.kind, **_point_row(p)} for p in points]
    rec.csv("_critical_points", rows)
    rec.figure(fig)


def _point_row(point: CriticalPoint) -> dict[str, object]:
    x, y = critical_point_xy(point)
    eq = point.equilibrium
    return {"x": x, "y": y, "energy": float(point.energy), "fx": eq.fx, "fy": eq.fy, "index": eq.index,
            "shape": eq.shape, "sign_pattern": eq.sign_pattern,
            "paper_name": paper_shape_name(eq.sign_pattern)}


def step_fig11(rec: Recorder) -> None:
    _energy_map_step(rec, "paper-four-link-u", 0.4, "fig11_critical_points")


def step_fig13(rec: Recorder) -> None:
    _energy_map_step(rec, "paper-four-link-z", 0.4, "fig13_critical_points")


def step_fig16(rec: Recorder) -> None:
    _energy_map_step(rec, "paper-four-link", 0.5, "fig16_equilibria", elbows=(1, -1))


def _four_link_curves(rec: Recorder, model: str, quasi_expected: bool) -> None:
    chain = load_model(model).chain
    path = _traced(rec, chain, 1.2, f"trace:{model}")
    fig, axes = new_figure(1, 2)
    plot_force_deflection(path, ax=axes[0, 0], component="fx")
    plot_force_deflection(path, ax=axes[0, 1], component="fy")
    figure = "Fig. 14" if quasi_expected else "Fig. 12"
    axes[0, 0].set_title(f"{figure}: {model}, axial force F_x(δx), δy = 0", fontsize=10)
    axes[0, 1].set_title(f"{figure}: {model}, lateral force F_y(δx), δy = 0", fontsize=10)
    patterns = list(dict.fromkeys(p.sign_pattern for p in path.points[1:]))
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
    _shapes_after_buckling(rec, "paper-four-link", 1.0, "Fig. 15", width=5.4, wrap=48)
    rec.note("Six shapes after buckling on each branch of the straight four-link chain (one sign of each "
             "mode; the other is its mirror image). Titles give the geometric label, the signs of q and the "
             "paper's name for them (Table 3).")


