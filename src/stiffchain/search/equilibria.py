"""Every equilibrium at a tip position: the search of :func:`all_equilibria`.

The tip is held at ``p* = (x0 - dx, y0 + dy)`` (displacement control of both
coordinates, the paper's energy method).  An equilibrium is a stationary point of the
strain energy ``E(q) = 1/2 sum k_i (q_i - q0_i)^2`` on the constraint set
``p(q) = p*``; the tip force is the Lagrange multiplier (eq. 6/8 of the paper):

.. math::

    K (q - q_0) - J(q)^T F = 0, \\qquad p(q) - p^* = 0 .

Every seed is polished and classified by the mechanics core (:mod:`stiffchain.mechanics`),
in absolute angles ``theta`` with the tip pinned at ``p*`` (:func:`held_potential`): the
one Newton (:func:`solve_held`, step control :data:`SEARCH_NEWTON`), its residual norm,
the one stability classification (index by Sylvester's law, smallest reduced eigenvalue
in the metric of ``theta``, one neutral threshold) and the tangent stiffness
``d fx / d x`` at fixed ``y`` (:func:`equilibrium_at`).  The dense relative-angle versions
of the same are kept only as the tests' reference (:mod:`stiffchain.search.reference`).

Search domain: every elastic joint within half a turn of its unloaded angle,
``|q_i - q0_i| <= pi``; passive joints (``k_i = 0``) are identified modulo ``2 pi``.
Equilibria with a spring wound beyond half a turn are not reported.

Methods of :func:`all_equilibria`:

``"reduced"`` (``n <= 5``)
    the paper's reduced coordinates: the first ``n - 2`` joint angles are free and the
    last two come from the two-link inverse kinematics, on both elbow branches.  The
    innermost free angle is scanned on each closed loop of the constraint curve (the
    two elbow branches joined where the last two links line up, with a cosine spacing
    that makes the loop smooth), so that every sign change of the energy's derivative
    is seen; the outer free angles (``n = 4``: one, ``n = 5``: two) are gridded, and
    cells of that grid where the outer reduced gradient changes sign, and cells cut by
    the edge of the feasible set or of the search domain or where the number of inner
    stationary points changes (a pair born at a fold of the inner-stationary set between
    two nodes) or where a point's nearest match at the neighbouring node is missing or not
    mutual (a branch crossing the domain's edge, two branches swapping): no sign test is
    possible there, so they seed the Newton
    polish, together with the deterministic starts of ``"multistart"`` (they catch a
    minimum in a valley narrower than the grid).  ``n = 2`` is the inverse kinematics
    alone.  Complete up to the resolution (``samples``, ``outer``).
``"multistart"`` (any ``n``)
    Newton from seeded starts: the unloaded shape, the shapes ``q0 + a sin(m pi s)``
    of ``m = 1..n-1`` half-waves of both signs (scaled to the shortening), and
    ``starts`` random shapes from ``numpy.random.default_rng(seed)``; each start is first
    projected onto the constraint.  It may miss equilibria and says so
    (``complete=False``).

The paths observed through these equilibria as the tip moves (global minimum, followed
history, hysteresis) are in :mod:`stiffchain.search.paths`.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stiffchain.errors import ConvergenceError, InputError
from stiffchain.mechanics import (
    KKTSystem,
    LinearConstraints,
    LoadCase,
    NewtonOptions,
    NewtonResult,
    Potential,
    classify,
    newton,
    tip_stiffness,
)
from stiffchain.model.chain import Chain, as_scalar, as_vector, require_rigid
from stiffchain.model.kinematics import (
    REACH_SLACK,
    absolute_angles,
    inverse_kinematics,
    joint_distance,
    project_to_tip,
    relative_angles,
    tip_jacobian,
    unloaded_tip,
    wrap_angle,
)
from stiffchain.results import Equilibrium, Outcome, Status

__all__ = [
    "EquilibriumSet",
    "HeldSolution",
    "all_equilibria",
    "equilibrium_at",
    "equilibrium_near",
    "held_potential",
    "held_tip",
    "normalised",
    "polish",
    "solve_held",
    "start_force",
]

FloatArray = NDArray[np.float64]
Method = Literal["reduced", "multistart"]

SAME_TOL = 1e-6
"""Two configurations closer than this (rad, :func:`~stiffchain.model.kinematics.joint_distance`) are one."""
DOMAIN_SLACK = 1e-9
"""Angle slack (rad) of the search's tests: an elastic joint may be wound this far past half a
turn and stay in the search domain; a loop of configurations this close is one point; a
polished point this far past its elbow branch is still on it (energy maps)."""
SEARCH_NEWTON = NewtonOptions(max_iter=60, max_angle_step=0.5)
"""The core Newton's step control for polishing a seed of the search (the core's tolerance
and residual norm; a seed may be far, so more steps than a path's corrector)."""
FLAT_LOOP = 1e-14
"""Energy spread around a loop, relative to its largest energy, below which it is flat."""
NEIGHBOUR_CELLS = 4
"""A stationary point at a neighbouring grid node is the same one within this many cells ..."""
NEIGHBOUR_SLACK = 0.5
"""... plus this (rad)."""
MIN_SHORTENING = 1e-4
"""Smallest relative shortening the half-wave starts are scaled to (a straight start)."""
HALF_WAVE_GAIN = 2.0
"""Half-wave start amplitude over ``sqrt(dx / L)`` (the buckled shape's order of size)."""
ENERGY_DIGITS = 10
"""Energies (over ``max k``) equal to this many decimals tie: ordered by their angles ..."""
ANGLE_DIGITS = 6
"""... rounded to this many decimals (mirror images in a fixed order)."""
FULL_REACH_ULPS = 8
"""A target within this many roundings per link of the chain's length is at full reach."""


# --------------------------------------------------------------------------- results


@dataclass(frozen=True, eq=False)
class EquilibriumSet(Outcome):
    """All equilibria found at one tip position, sorted by increasing strain energy.

    Energies equal to ``1e-10`` of the largest joint stiffness (mirror images) are
    ordered by their joint angles, so the order does not depend on rounding.

    Attributes
    ----------
    equilibria : tuple of Equilibrium
        Loading ``"position"``; each with residual, index, smallest reduced-Hessian
        eigenvalue and tangent stiffness.
    energies : (m,)
        Strain energy of each equilibrium (same order).
    complete : bool
        True when the method scans the whole search domain (``"reduced"``; still only
        up to its resolution: critical points closer together than the grid can merge);
        False for ``"multistart"``, which may miss equilibria.
    message : str
        How the set was found (resolution, seeds) and any caveat.
    method : str
    dx, dy : float
        The tip displacement.
    status : Status
        ``SUCCESS`` when the set is complete, ``UNCERTAIN`` when the method may have
        missed equilibria (derived from ``complete``).
    """

    equilibria: tuple[Equilibrium, ...]
    energies: FloatArray
    complete: bool
    message: str
    method: str
    dx: float
    dy: float
    status: Status = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", Status.SUCCESS if self.complete else Status.UNCERTAIN)

    def __repr__(self) -> str:
        """One line: where, how many equilibria (how many stable), how they were found, the status."""
        return (
            f"EquilibriumSet(dx={self.dx:.6g}, dy={self.dy:.6g}, {len(self.equilibria)} equilibria "
            f"({len(self.stable)} stable), method={self.method!r}, complete={self.complete}, "
            f"status={int(self.status)})"
        )

    @property
    def stable(self) -> tuple[Equilibrium, ...]:
        """The stable equilibria (index 0), lowest energy first."""
        return tuple(e for e in self.equilibria if e.stable)

    @property
    def global_minimum(self) -> Equilibrium:
        """The equilibrium of least strain energy."""
        return self.equilibria[0]

    def __len__(self) -> int:
        return len(self.equilibria)


# --------------------------------------------------------------------------- shared by the search


def held_tip(chain: Chain, dx: object, dy: object) -> FloatArray:
    """The held tip point ``(x0 - dx, y0 + dy)``, validated: finite and reachable."""
    values = []
    for name, value in (("dx", dx), ("dy", dy)):
        values.append(as_scalar(name, value))
    x0, y0 = unloaded_tip(chain)
    target = np.array([x0 - values[0], y0 + values[1]])
    reach = float(np.hypot(*target))
    lengths = chain.link_lengths
    inner = max(0.0, 2 * float(np.max(lengths)) - float(np.sum(lengths)))
    if reach > chain.total_length * (1 + REACH_SLACK) or reach < inner * (1 - REACH_SLACK):
        name, value = ("dx", values[0]) if values[1] == 0 else ("dy", values[1])
        raise InputError(
            name,
            value,
            f"puts the tip at ({target[0]:.6g}, {target[1]:.6g}), {reach:.6g} from the base: out of reach "
            f"(the chain reaches distances {inner:.6g} to {chain.total_length:.6g})",
        )
    return target


def normalised(chain: Chain, q: FloatArray) -> FloatArray | None:
    """``q`` in the search domain: passive joints wrapped into ``q0 +- pi``.

    None if an elastic joint is wound more than half a turn (beyond :data:`DOMAIN_SLACK`).
    """
    d = q - chain.initial_angles
    passive = chain.joint_stiffness == 0
    if np.any(np.abs(d[~passive]) > np.pi + DOMAIN_SLACK):
        return None
    d = np.where(passive, wrap_angle(d), d)
    return np.asarray(chain.initial_angles + d, dtype=float)


def held_potential(chain: Chain, target: FloatArray, extra: LinearConstraints | None = None) -> Potential:
    """The core's :class:`~stiffchain.mechanics.Potential` of ``chain`` with the tip pinned at
    ``target`` (both force components are reactions), plus ``extra`` rows (held joints)."""
    return Potential(chain, LoadCase("pinned", point=target), extra)


def start_force(chain: Chain, q: FloatArray) -> FloatArray:
    """Least-squares tip force ``F : (2,)`` of ``J^T F = K (q - q0)`` (eq. 8 of the paper): the
    multiplier a Newton start at ``q`` begins with."""
    jac = tip_jacobian(chain.link_lengths, q)
    sol = np.linalg.lstsq(jac.T, chain.joint_stiffness * (q - chain.initial_angles), rcond=None)[0]
    return np.asarray(sol, dtype=float)


@dataclass(frozen=True, eq=False)
class HeldSolution:
    """What the core Newton reached with the tip held at a point.

    Attributes
    ----------
    q : (n,)
        Relative joint angles.
    force : (2,)
        Tip force (the reaction of the holder, ``-nu``).
    result : NewtonResult
        The core's result (``theta``, multipliers ``z``, residual, iterations).
    """

    q: FloatArray
    force: FloatArray
    result: NewtonResult

    @property
    def converged(self) -> bool:
        return self.result.converged

    @property
    def residual(self) -> float:
        return self.result.residual


def solve_held(
    chain: Chain,
    target: FloatArray,
    q: FloatArray,
    force: FloatArray | None = None,
    *,
    options: NewtonOptions = SEARCH_NEWTON,
) -> HeldSolution:
    """The core Newton from ``q : (n,)`` (and tip force ``(2,)``, default :func:`start_force`)
    with the tip pinned at ``target``, in absolute angles."""
    potential = held_potential(chain, target)
    f0 = start_force(chain, q) if force is None else np.asarray(force, dtype=float)
    theta, nu = absolute_angles(q), -f0
    out = newton(KKTSystem(potential), theta, nu, options)
    return HeldSolution(relative_angles(out.theta), potential.tip_force(out.z), out)


def equilibrium_at(chain: Chain, q: FloatArray, force: FloatArray, target: FloatArray) -> Equilibrium:
    """The :class:`~stiffchain.results.Equilibrium` of ``q : (n,)`` under tip force ``(2,)``
    with the tip held at ``target``, classified by the core: its residual norm, index and
    smallest reduced eigenvalue (metric of ``theta``), the loaded stiffness matrix and its
    ``xx`` entry, the tangent stiffness ``d fx / d x`` at fixed ``y`` (``inf`` for a chain
    straight along ``x``)."""
    potential = held_potential(chain, target)
    theta = absolute_angles(q)
    nu = -np.asarray(force, dtype=float)
    residual = potential.residual_norm(theta, nu)
    cls = classify(potential, theta, nu)
    stiffness = tip_stiffness(potential, theta, nu).matrix
    angles = q.copy()
    angles.setflags(write=False)
    return Equilibrium(
        chain=chain,
        joint_angles=angles,
        tip=target.copy(),
        force=force.copy(),
        loading="position",
        residual=float(residual),
        index=cls.index,
        min_eigenvalue=cls.min_eigenvalue,
        tangent_stiffness=float(stiffness[0, 0]),
        stiffness_matrix=stiffness,
    )


def polish(
    chain: Chain, target: FloatArray, q: FloatArray, force: FloatArray | None = None
) -> Equilibrium | None:
    """The equilibrium Newton reaches from ``q`` with the tip at ``target``, in the search
    domain (:func:`normalised`); None if Newton fails or the state is outside the domain."""
    solve = solve_held(chain, target, q, force)
    if not solve.converged:
        return None
    qn = normalised(chain, solve.q)
    return None if qn is None else equilibrium_at(chain, qn, solve.force, target)


def _at_full_reach(chain: Chain, target: FloatArray) -> bool:
    """True if ``target`` is as far from the base as the chain reaches, to rounding."""
    gap = chain.total_length - float(np.hypot(*target))
    return bool(gap <= FULL_REACH_ULPS * chain.n * np.finfo(float).eps * chain.total_length)


def equilibrium_near(chain: Chain, q: ArrayLike, *, dx: float, dy: float = 0.0) -> Equilibrium:
    """The equilibrium that Newton reaches from ``q : (n,)`` with the tip held at ``(dx, dy)``.

    The core Newton with the tip pinned (:func:`solve_held`); raises
    :class:`~stiffchain.errors.ConvergenceError` if Newton does not converge.

    Examples
    --------
    >>> chain = Chain.uniform(2, base_stiffness=0.0)
    >>> e = equilibrium_near(chain, [0.3, -0.6], dx=2 * (1 - np.cos(0.3)))
    >>> round(-e.fx, 8)  # eq. 1 with k = L = 1: 2 q / sin(q) at q = 0.3
    2.03031802
    """
    target = held_tip(chain, dx, dy)
    start = as_vector("q", q, chain.n)
    solve = solve_held(chain, target, start)
    if not solve.converged:
        raise ConvergenceError(f"Newton did not converge at dx={dx}, dy={dy}: residual {solve.residual:.3g}")
    return equilibrium_at(chain, solve.q, solve.force, target)


# --------------------------------------------------------------------------- reduced coordinates


def _loops(chain: Chain, head: FloatArray, target: FloatArray, samples: int) -> list[list[FloatArray]]:
    """Closed loops of the constraint curve over the last free angle ``q_{n-2}``.

    ``head`` holds the first ``n - 3`` angles.  Each loop is a list of full
    configurations sampled smoothly: an arc of feasible ``q_{n-2}`` is traversed
    forward on one elbow branch and back on the other with the cosine spacing
    ``u = centre - half cos t``; a full circle gives two loops, one per branch.
    """
    lengths = chain.link_lengths
    n = chain.n
    m = n - 3  # index of the free angle scanned
    theta = np.cumsum(head)
    base = np.array([np.dot(lengths[:m], np.cos(theta)), np.dot(lengths[:m], np.sin(theta))])
    before = float(theta[-1]) if head.size else 0.0
    d = target - base
    rho = float(np.hypot(*d))
    l1, a, b = float(lengths[m]), float(lengths[m + 1]), float(lengths[m + 2])
    psi = math.atan2(d[1], d[0])
    arcs: list[tuple[float, float]] = []
    full = False
    if rho < REACH_SLACK * chain.total_length:
        full = (a - b) ** 2 <= l1 * l1 <= (a + b) ** 2
    else:
        c_lo = (rho * rho + l1 * l1 - (a + b) ** 2) / (2 * l1 * rho)
        c_hi = (rho * rho + l1 * l1 - (a - b) ** 2) / (2 * l1 * rho)
        lo_all, hi_all = c_lo <= -1, c_hi >= 1
        if c_lo > 1 + REACH_SLACK or c_hi < -1 - REACH_SLACK:
            return []
        c_lo, c_hi = min(c_lo, 1.0), max(c_hi, -1.0)  # the tip exactly at the edge of reach
        outer = math.pi if lo_all else math.acos(c_lo)  # |u| <= outer
        inner = 0.0 if hi_all else math.acos(c_hi)  # |u| >= inner
        if lo_all and hi_all:
            full = True
        elif hi_all:
            arcs = [(0.0, outer)]
        elif lo_all:
            arcs = [(math.pi, math.pi - inner)]
        elif inner > outer:
            return []
        else:
            mid, half = 0.5 * (outer + inner), 0.5 * (outer - inner)
            arcs = [(mid, half), (-mid, half)]
    t = np.linspace(-np.pi, np.pi, samples, endpoint=False)
    loops: list[list[FloatArray]] = []

    def configs(u: FloatArray, elbow: FloatArray | float) -> list[FloatArray]:
        # link m at angle psi + u (absolute), relative to the link before it; IK for the rest
        angle = wrap_angle(psi + u - before, chain.initial_angles[m])
        heads = np.concatenate([np.broadcast_to(head, (u.size, m)), angle[:, None]], axis=1)
        q = inverse_kinematics(lengths, heads, target, elbow, chain.initial_angles)
        return list(q[np.isfinite(q[:, -1])])

    if full:
        for elbow in (1, -1):
            loops.append(configs(t, elbow))
    for centre, half in arcs:
        loops.append(configs(centre - half * np.cos(t), np.where(np.sin(t) >= 0, 1.0, -1.0)))
    return [lp for lp in loops if len(lp) >= 3]


def _loop_extrema(chain: Chain, loop: list[FloatArray]) -> list[FloatArray]:
    """Configurations at the discrete local extrema of the energy around a closed loop."""
    e = np.array([chain.strain_energy(q) for q in loop])
    prev, nxt = np.roll(e, 1), np.roll(e, -1)
    spread = float(np.max(e) - np.min(e))
    if spread <= FLAT_LOOP * float(np.max(np.abs(e))):
        if max(float(np.max(np.abs(q - loop[0]))) for q in loop) < DOMAIN_SLACK:
            return [loop[0]]  # the loop is one point: the tip at the edge of reach
        return []  # energy constant on the loop (no spring is strained along it)
    is_ext = ((e >= prev) & (e > nxt)) | ((e <= prev) & (e < nxt))
    return [loop[i] for i in np.flatnonzero(is_ext)]


def _reduced_gradient(chain: Chain, q: FloatArray, free: int) -> FloatArray:
    """Derivative of ``E`` w.r.t. the first ``free`` angles, the last two following the IK."""
    jac = tip_jacobian(chain.link_lengths, q)
    grad = chain.joint_stiffness * (q - chain.initial_angles)
    tail = jac[:, -2:]
    try:
        force = np.linalg.solve(tail.T, grad[-2:])
    except np.linalg.LinAlgError:
        return np.full(free, np.nan)
    return np.asarray((grad - jac.T @ force)[:free], dtype=float)


def _reduced_seeds(chain: Chain, target: FloatArray, samples: int, outer: int) -> list[FloatArray]:
    """Starting configurations for Newton from the reduced-coordinate scan (``n >= 3``)."""
    n = chain.n
    m = n - 3
    if m == 0:
        seeds: list[FloatArray] = []
        for loop in _loops(chain, np.zeros(0), target, samples):
            seeds.extend(_loop_extrema(chain, loop))
        return seeds
    axes = [chain.initial_angles[i] + np.linspace(-np.pi, np.pi, outer, endpoint=False) for i in range(m)]
    # inner-stationary points and outer reduced gradients at every outer grid node
    nodes: dict[tuple[int, ...], list[tuple[FloatArray, FloatArray]]] = {}
    for idx in itertools.product(range(outer), repeat=m):
        head = np.array([axes[i][j] for i, j in enumerate(idx)])
        found = []
        for loop in _loops(chain, head, target, samples):
            for q in _loop_extrema(chain, loop):
                found.append((q, _reduced_gradient(chain, q, m)))
        nodes[idx] = found
    step = 2 * np.pi / outer
    seeds = []
    for idx in itertools.product(range(outer), repeat=m):
        for q, g in nodes[idx]:
            # the cell with this node as its lower corner: nearest inner-stationary point at each corner
            grads = [g]
            edge = False  # a neighbouring node off the feasible set: the cell is cut by its edge
            for off in itertools.product((-1, 0, 1), repeat=m):
                corner = tuple((i + o) % outer for i, o in zip(idx, off, strict=True))
                # so is a cell where the number of inner-stationary points changes: a pair is
                # born (or dies) at a fold of the inner-stationary set between the two nodes,
                # and the new pair has no match at the other node to compare signs with
                edge = edge or len(nodes[corner]) != len(nodes[idx])
                # so is a cell across half a turn of an elastic joint (its torque jumps there):
                # seed the node also as the same shape wound the other way
                for a, (i, o) in enumerate(zip(idx, off, strict=True)):
                    if not 0 <= i + o < outer and chain.joint_stiffness[a] > 0:
                        edge = True
                        turn = np.zeros(n)
                        turn[a] = 2 * np.pi if i + o < 0 else -2 * np.pi
                        seeds.append(q + turn)
                if min(off) < 0 or not any(off):
                    continue
                best, best_d, partner = None, np.inf, q
                for q2, g2 in nodes[corner]:
                    dist = joint_distance(chain, q, q2)
                    if dist < best_d:
                        best, best_d, partner = g2, dist, q2
                if best is not None and best_d < NEIGHBOUR_CELLS * step + NEIGHBOUR_SLACK:
                    grads.append(best)
                    # and so is a cell where the match is not mutual (the partner's nearest point
                    # back at this node is another one): an inner branch crossed the edge of the
                    # search domain, or two branches swapped, between the nodes
                    back = min(nodes[idx], key=lambda item: joint_distance(chain, partner, item[0]))[0]
                    edge = edge or back is not q
                else:
                    edge = True  # no match at all: the branch ends between the nodes
            gs = np.array(grads)
            if edge or not np.all(np.isfinite(gs)):  # no sign test across the edge: seed it
                seeds.append(q)
                continue
            changes = all(np.any(gs[:, i] <= 0) and np.any(gs[:, i] >= 0) for i in range(m))
            if changes:
                seeds.append(q)
    return seeds


def _two_link(chain: Chain, target: FloatArray) -> list[FloatArray]:
    """Both elbow solutions of a two-link chain (the reachable ones)."""
    q = inverse_kinematics(
        chain.link_lengths, np.zeros((2, 0)), target, np.array([1.0, -1.0]), chain.initial_angles
    )
    return list(q[np.isfinite(q[:, -1])])


def _multistart_seeds(
    chain: Chain,
    target: FloatArray,
    dx: float,
    starts: int,
    seed: int,
) -> list[FloatArray]:
    n = chain.n
    s = (np.arange(1, n + 1) - 0.5) / n
    amplitude = math.sqrt(max(abs(dx) / chain.total_length, MIN_SHORTENING)) * HALF_WAVE_GAIN
    raw = [chain.initial_angles.copy()]
    for mode in range(1, n):
        # link directions of m half-waves of lateral deflection sin(m pi s): theta ~ cos(m pi s)
        theta = amplitude * np.cos(mode * np.pi * s) * np.pi / 2
        q_shape = np.diff(theta, prepend=0.0)
        for sign in (1.0, -1.0):
            raw.append(chain.initial_angles + sign * q_shape)
    rng = np.random.default_rng(seed)
    raw.extend(chain.initial_angles + rng.uniform(-np.pi, np.pi, n) for _ in range(starts))
    seeds = []
    for q in raw:
        proj = project_to_tip(chain.link_lengths, q, target)
        if proj is not None:
            seeds.append(proj)
    return seeds


def all_equilibria(
    chain: Chain,
    *,
    dx: float,
    dy: float = 0.0,
    method: Method = "reduced",
    samples: int | None = None,
    outer: int | None = None,
    starts: int = 200,
    seed: int = 0,
) -> EquilibriumSet:
    """Every equilibrium with the tip held at shortening ``dx`` and lateral offset ``dy``.

    Parameters
    ----------
    chain : Chain
    dx, dy : float
        Tip displacement ``dx = x0 - x`` (shortening), ``dy = y - y0``.
    method : {"reduced", "multistart"}
        See the module docstring; ``"reduced"`` needs ``n <= 5``.
    samples : int, optional
        Points per closed loop of the innermost reduced coordinate (``"reduced"``);
        default 1440 for ``n <= 3``, 360 for ``n = 4``, 180 for ``n = 5``.
    outer : int, optional
        Grid points per outer reduced coordinate over a full turn (``n = 4, 5``);
        default 72 for ``n = 4``, 36 for ``n = 5``.
    starts, seed : int
        Random starts and generator seed (``"multistart"``).

    Returns
    -------
    EquilibriumSet
        Sorted by energy.  Every entry passed the core Newton's tolerance (residual ``<= 1e-12``).

    Examples
    --------
    The straight three-link chain just past buckling has four equilibria: the two U
    shapes (stable, force near ``k / L``) and the two Z shapes (index 1, near ``3 k / L``).

    >>> chain = Chain.from_lists([1, 1, 1], [0, 1, 1])
    >>> found = all_equilibria(chain, dx=1e-3)
    >>> [(e.shape, e.index, round(-e.fx, 2)) for e in found.equilibria]
    [('U', 0, 1.0), ('U', 0, 1.0), ('Z', 1, 3.0), ('Z', 1, 3.0)]
    """
    require_rigid(chain, "all_equilibria")
    target = held_tip(chain, dx, dy)
    if samples is None:
        samples = {4: 360, 5: 180}.get(chain.n, 1440)
    if outer is None:
        outer = 36 if chain.n >= 5 else 72
    if method not in ("reduced", "multistart"):
        raise InputError("method", method, "must be 'reduced' or 'multistart'")
    for name, value, low in (("samples", samples, 16), ("outer", outer, 4), ("starts", starts, 0)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
            raise InputError(name, value, f"must be a whole number >= {low}")
    if method == "reduced":
        if chain.n > 5:
            raise InputError(
                "method",
                method,
                f"'reduced' needs at most 5 links, the chain has {chain.n}; use method='multistart'",
            )
        if chain.n < 2:
            raise InputError("chain", chain, "needs at least two links to hold the tip at a point")
        seeds = _two_link(chain, target) if chain.n == 2 else _reduced_seeds(chain, target, samples, outer)
        # plus the cheap deterministic starts (unloaded and half-wave shapes): they catch
        # a minimum in a valley narrower than the grid (very unequal joint stiffnesses)
        seeds += _multistart_seeds(chain, target, float(dx), 0, seed)
        complete = True
        extra = f", {outer} per outer angle" if chain.n > 3 else ""
        how = (
            "two-link inverse kinematics"
            if chain.n == 2
            else f"reduced coordinates: {samples} samples per loop{extra}"
        )
    else:
        seeds = _multistart_seeds(chain, target, float(dx), starts, seed)
        complete = False
        how = (
            f"multistart Newton from {len(seeds)} starts (unloaded shape, half-wave shapes, "
            f"{starts} random with seed {seed}): may be incomplete"
        )
    if _at_full_reach(chain, target):
        # the only configuration there is the straight chain pointing at the tip; the scans
        # above give it bent by the rounding of their inverse kinematics (angles ~ sqrt(eps)),
        # where Newton can land on a buckled branch at the critical force: seed it exactly
        straight = np.zeros(chain.n)
        straight[0] = math.atan2(float(target[1]), float(target[0]))
        seeds.insert(0, straight)
    found: list[tuple[float, Equilibrium]] = []
    failed = 0

    def settle(q: FloatArray) -> None:
        nonlocal failed
        solve = solve_held(chain, target, q)
        if not solve.converged:
            failed += 1
            return
        qn = normalised(chain, solve.q)
        if qn is None or any(joint_distance(chain, qn, e.joint_angles) < SAME_TOL for _, e in found):
            return
        found.append((chain.strain_energy(qn), equilibrium_at(chain, qn, solve.force, target)))

    for q in seeds:
        settle(q)
    if chain.is_straight and float(target[1]) == 0.0:
        # a straight chain held on its axis is mirror-symmetric: q -> -q maps equilibria to
        # equilibria, so the mirror image of each one found belongs to the set (a grid can
        # catch one of a pair and miss the other, in a valley narrower than its cells)
        for _, e in list(found):
            settle(-e.joint_angles)
    # by energy; equal energies (mirror images, to 1e-10 of max k) in a fixed order of the angles
    escale = float(max(np.max(chain.joint_stiffness), np.finfo(float).tiny))
    found.sort(
        key=lambda item: (
            round(item[0] / escale, ENERGY_DIGITS),
            tuple(np.round(item[1].joint_angles, ANGLE_DIGITS)),
        )
    )
    message = f"{len(found)} equilibria by {how}; {len(seeds)} seeds, {failed} did not converge"
    return EquilibriumSet(
        equilibria=tuple(e for _, e in found),
        energies=np.array([en for en, _ in found]),
        complete=complete,
        message=message,
        method=method,
        dx=float(dx),
        dy=float(dy),
    )
