"""Every equilibrium at a tip position: the search of :func:`all_equilibria`.

The tip is held at ``p* = (x0 - dx, y0 + dy)`` (displacement control of both
coordinates, the paper's energy method).  An equilibrium is a stationary point of the
strain energy ``E(q) = 1/2 sum k_i (q_i - q0_i)^2`` on the constraint set
``p(q) = p*``; the tip force is the Lagrange multiplier (eq. 6/8 of the paper):

.. math::

    K (q - q_0) - J(q)^T F = 0, \\qquad p(q) - p^* = 0 .

Kernels (dense, meant for small chains, ``n`` up to about 10):

* a damped Newton iteration on this KKT system, with the Hessian of the Lagrangian
  ``H_ab = k_a delta_ab + sum_{j >= max(a, b)} L_j (F_x cos theta_j + F_y sin theta_j)``;
* the stability index: negative eigenvalues of ``Z^T H Z``, ``Z`` an orthonormal basis of
  the null space of the ``2 x n`` constraint Jacobian ``J``;
* the tangent stiffness ``d fx / d x`` at fixed ``y`` from the KKT sensitivity
  ``[[H, -J^T], [J, 0]] [dq; dF] = [0; e_x]``.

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
    the edge of the feasible set or of the search domain (no sign test is possible
    there), seed the Newton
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
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stiffchain.errors import ConvergenceError, InputError
from stiffchain.model.chain import Chain, as_scalar, as_vector
from stiffchain.model.kinematics import tip_jacobian, tip_position, unloaded_tip
from stiffchain.results import Equilibrium

__all__ = [
    "EquilibriumSet",
    "all_equilibria",
    "equilibrium_near",
    "strain_energy",
]

FloatArray = NDArray[np.float64]
Method = Literal["reduced", "multistart"]

NEWTON_TOL = 1e-11  # scaled KKT residual accepted as converged
SAME_TOL = 1e-6  # two configurations closer than this (rad, infinity norm) are one
EIG_TOL = 1e-9  # relative: eigenvalues below -EIG_TOL * max(k) count as unstable


# --------------------------------------------------------------------------- results


@dataclass(frozen=True, eq=False)
class EquilibriumSet:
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
    """

    equilibria: tuple[Equilibrium, ...]
    energies: FloatArray
    complete: bool
    message: str
    method: str
    dx: float
    dy: float

    def __repr__(self) -> str:
        """One line: where, how many equilibria (how many stable), how they were found."""
        return (
            f"EquilibriumSet(dx={self.dx:.6g}, dy={self.dy:.6g}, {len(self.equilibria)} equilibria "
            f"({len(self.stable)} stable), method={self.method!r}, complete={self.complete})"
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


# --------------------------------------------------------------------------- kernels


def strain_energy(chain: Chain, q: ArrayLike) -> float:
    """Strain energy ``1/2 sum k_i (q_i - q0_i)^2`` of joint angles ``q : (n,)``.

    Examples
    --------
    >>> strain_energy(Chain.uniform(2), [0.0, 0.5])
    0.125
    """
    return chain.strain_energy(q)


def _hessian(chain: Chain, q: FloatArray, force: FloatArray) -> FloatArray:
    """Hessian ``(n, n)`` of the Lagrangian ``E - F . (p - p*)`` in relative angles."""
    theta = np.cumsum(q)
    w = chain.link_lengths * (force[0] * np.cos(theta) + force[1] * np.sin(theta))
    tail = np.cumsum(w[::-1])[::-1]  # tail[m] = sum_{j >= m} w_j
    n = q.size
    idx = np.arange(n)
    h = tail[np.maximum.outer(idx, idx)]
    h[idx, idx] += chain.joint_stiffness
    return np.asarray(h, dtype=float)


def _scales(chain: Chain) -> tuple[float, float]:
    kscale = float(max(np.max(chain.joint_stiffness), 1e-300))
    return kscale, float(np.max(chain.link_lengths))


def _residual(chain: Chain, q: FloatArray, force: FloatArray, target: FloatArray) -> tuple[FloatArray, float]:
    jac = tip_jacobian(chain.link_lengths, q)
    torque = chain.joint_stiffness * (q - chain.initial_angles) - jac.T @ force
    gap = tip_position(chain.link_lengths, q) - target
    # each joint's imbalance over its own rotational stiffness k_i + |F| R_i (an angle), so a
    # soft joint in a stiff chain is held to the same accuracy; the gap over the length
    lever = np.cumsum(chain.link_lengths[::-1])[::-1]
    stiff = np.maximum(chain.joint_stiffness + float(np.hypot(*force)) * lever, 1e-300)
    scaled = max(float(np.max(np.abs(torque) / stiff)), float(np.max(np.abs(gap))) / chain.total_length)
    return np.concatenate([torque, gap]), scaled


def _multiplier(chain: Chain, q: FloatArray) -> FloatArray:
    """Least-squares tip force ``F`` of ``J^T F = K (q - q0)`` (eq. 8 of the paper)."""
    jac = tip_jacobian(chain.link_lengths, q)
    sol = np.linalg.lstsq(jac.T, chain.joint_stiffness * (q - chain.initial_angles), rcond=None)[0]
    return np.asarray(sol, dtype=float)


def _project(chain: Chain, q: FloatArray, target: FloatArray, iters: int = 30) -> FloatArray | None:
    """Move ``q`` onto ``p(q) = target`` by minimum-norm Gauss-Newton steps."""
    q = q.copy()
    lscale = float(np.max(chain.link_lengths))
    for _ in range(iters):
        gap = tip_position(chain.link_lengths, q) - target
        if np.max(np.abs(gap)) < 1e-13 * lscale:
            return q
        jac = tip_jacobian(chain.link_lengths, q)
        step = np.linalg.lstsq(jac, -gap, rcond=None)[0]
        norm = float(np.max(np.abs(step)))
        if norm > 0.5:
            step *= 0.5 / norm
        q = q + step
    gap = tip_position(chain.link_lengths, q) - target
    return q if np.max(np.abs(gap)) < 1e-10 * lscale else None


@dataclass(frozen=True)
class _Solve:
    q: FloatArray
    force: FloatArray
    residual: float
    converged: bool
    iterations: int


def _newton(
    chain: Chain,
    target: FloatArray,
    q_start: FloatArray,
    force_start: FloatArray | None = None,
    *,
    max_iter: int = 60,
    max_step: float = 0.5,
) -> _Solve:
    """Damped Newton on the KKT system with a backtracking line search on ``|R|^2``.

    Stops after one full correction past the first residual under :data:`NEWTON_TOL`
    (the residual alone is a step short of the accuracy Newton can give).
    """
    q = np.asarray(q_start, dtype=float).copy()
    force = _multiplier(chain, q) if force_start is None else np.asarray(force_start, dtype=float).copy()
    n = q.size
    r, scaled = _residual(chain, q, force, target)
    kscale, lscale = _scales(chain)
    weights = np.concatenate([np.full(n, 1.0 / kscale), np.full(2, 1.0 / lscale)])
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 - the count is reported
        jac = tip_jacobian(chain.link_lengths, q)
        kkt = np.zeros((n + 2, n + 2))
        kkt[:n, :n] = _hessian(chain, q, force)
        kkt[:n, n:] = -jac.T
        kkt[n:, :n] = jac
        try:
            step = np.linalg.solve(kkt, -r)
        except np.linalg.LinAlgError:
            step = np.linalg.lstsq(kkt, -r, rcond=None)[0]
        if not np.all(np.isfinite(step)):
            break
        if scaled < NEWTON_TOL:  # converged: one last full correction, kept unless it hurts
            r_new, s_new = _residual(chain, q + step[:n], force + step[n:], target)
            if s_new <= max(scaled, NEWTON_TOL):
                q, force, r, scaled = q + step[:n], force + step[n:], r_new, s_new
            break
        big = float(np.max(np.abs(step[:n])))
        t = min(1.0, max_step / big) if big > 0 else 1.0
        merit = float(np.sum((r * weights) ** 2))
        for _ in range(12):
            q_new, f_new = q + t * step[:n], force + t * step[n:]
            r_new, s_new = _residual(chain, q_new, f_new, target)
            if float(np.sum((r_new * weights) ** 2)) < (1 - 1e-4 * t) * merit or s_new < NEWTON_TOL:
                break
            t *= 0.5
        else:
            break
        q, force, r, scaled = q_new, f_new, r_new, s_new
    else:
        it = max_iter
    return _Solve(q, force, scaled, scaled < NEWTON_TOL, it)


def _null_space(jac: FloatArray) -> FloatArray:
    _, s, vt = np.linalg.svd(jac)
    rank = int(np.sum(s > 1e-10 * max(float(s[0]) if s.size else 0.0, 1e-300)))
    return np.asarray(vt[rank:].T, dtype=float)


def _stability(chain: Chain, q: FloatArray, force: FloatArray) -> tuple[int, float, FloatArray]:
    """Index, smallest eigenvalue and its eigenvector (in ``q``) of the reduced Hessian."""
    jac = tip_jacobian(chain.link_lengths, q)
    z = _null_space(jac)
    if z.shape[1] == 0:
        return 0, float("nan"), np.zeros(q.size)
    reduced = z.T @ _hessian(chain, q, force) @ z
    values, vectors = np.linalg.eigh(0.5 * (reduced + reduced.T))
    kscale, _ = _scales(chain)
    index = int(np.sum(values < -EIG_TOL * kscale))
    return index, float(values[0]), np.asarray(z @ vectors[:, 0], dtype=float)


def _sensitivity(
    chain: Chain,
    q: FloatArray,
    force: FloatArray,
    dp: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """``(dq, dF)`` per unit tip motion ``dp : (2,)`` from the KKT sensitivity system."""
    n = q.size
    jac = tip_jacobian(chain.link_lengths, q)
    kkt = np.zeros((n + 2, n + 2))
    kkt[:n, :n] = _hessian(chain, q, force)
    kkt[:n, n:] = -jac.T
    kkt[n:, :n] = jac
    rhs = np.concatenate([np.zeros(n), dp])
    try:
        sol = np.linalg.solve(kkt, rhs)
    except np.linalg.LinAlgError:
        return np.full(n, np.nan), np.full(2, np.nan)
    return sol[:n], sol[n:]


def _equilibrium(chain: Chain, solve: _Solve, target: FloatArray) -> Equilibrium:
    index, min_eig, _ = _stability(chain, solve.q, solve.force)
    _, dforce = _sensitivity(chain, solve.q, solve.force, np.array([1.0, 0.0]))
    stiffness = float(dforce[0])
    if float(np.max(np.abs(tip_jacobian(chain.link_lengths, solve.q)[0]))) <= 1e-13 * float(
        np.max(chain.link_lengths)
    ):
        stiffness = math.inf  # dx/dq = 0: a chain straight along x does not shorten to first order
    q = solve.q.copy()
    q.setflags(write=False)
    return Equilibrium(
        chain=chain,
        joint_angles=q,
        tip=target.copy(),
        force=solve.force.copy(),
        loading="position",
        residual=float(solve.residual),
        index=index,
        min_eigenvalue=min_eig,
        tangent_stiffness=stiffness,
    )


def _normalised(chain: Chain, q: FloatArray) -> FloatArray | None:
    """Wrap passive joints into ``q0 +- pi``; None if an elastic joint is beyond half a turn."""
    d = q - chain.initial_angles
    wrapped = (d + np.pi) % (2 * np.pi) - np.pi
    passive = chain.joint_stiffness == 0
    if np.any(np.abs(d[~passive]) > np.pi + 1e-9):
        return None
    d = np.where(passive, wrapped, d)
    return np.asarray(chain.initial_angles + d, dtype=float)


def _distance(chain: Chain, a: FloatArray, b: FloatArray) -> float:
    d = a - b
    passive = chain.joint_stiffness == 0
    d = np.where(passive, (d + np.pi) % (2 * np.pi) - np.pi, d)
    return float(np.max(np.abs(d)))


def _target(chain: Chain, dx: object, dy: object) -> FloatArray:
    """The held tip point, validated: finite and reachable."""
    values = []
    for name, value in (("dx", dx), ("dy", dy)):
        values.append(as_scalar(name, value))
    x0, y0 = unloaded_tip(chain)
    target = np.array([x0 - values[0], y0 + values[1]])
    reach = float(np.hypot(*target))
    lengths = chain.link_lengths
    inner = max(0.0, 2 * float(np.max(lengths)) - float(np.sum(lengths)))
    if reach > chain.total_length * (1 + 1e-12) or reach < inner * (1 - 1e-12):
        name, value = ("dx", values[0]) if values[1] == 0 else ("dy", values[1])
        raise InputError(
            name,
            value,
            f"puts the tip at ({target[0]:.6g}, {target[1]:.6g}), {reach:.6g} from the base: out of reach "
            f"(the chain reaches distances {inner:.6g} to {chain.total_length:.6g})",
        )
    return target


def _at_full_reach(chain: Chain, target: FloatArray) -> bool:
    """True if ``target`` is as far from the base as the chain reaches, to rounding."""
    gap = chain.total_length - float(np.hypot(*target))
    return bool(gap <= 8 * chain.n * np.finfo(float).eps * chain.total_length)


def equilibrium_near(chain: Chain, q: ArrayLike, *, dx: float, dy: float = 0.0) -> Equilibrium:
    """The equilibrium that Newton reaches from ``q : (n,)`` with the tip held at ``(dx, dy)``.

    A small dense solver (independent of :mod:`stiffchain.mechanics.equilibrium`); raises
    :class:`~stiffchain.errors.ConvergenceError` if Newton does not converge.

    Examples
    --------
    >>> chain = Chain.uniform(2, base_stiffness=0.0)
    >>> e = equilibrium_near(chain, [0.3, -0.6], dx=2 * (1 - np.cos(0.3)))
    >>> round(-e.fx, 8)  # eq. 1 with k = L = 1: 2 q / sin(q) at q = 0.3
    2.03031802
    """
    target = _target(chain, dx, dy)
    start = as_vector("q", q, chain.n)
    solve = _newton(chain, target, start)
    if not solve.converged:
        raise ConvergenceError(f"Newton did not converge at dx={dx}, dy={dy}: residual {solve.residual:.3g}")
    return _equilibrium(chain, solve, target)


# --------------------------------------------------------------------------- reduced coordinates


def _ik_tail(chain: Chain, head: FloatArray, target: FloatArray, elbow: int) -> FloatArray | None:
    """Complete ``head`` (the first ``n - 2`` angles) with the two-link inverse kinematics."""
    lengths = chain.link_lengths
    n = chain.n
    theta = np.cumsum(head)
    base = np.array([np.dot(lengths[: n - 2], np.cos(theta)), np.dot(lengths[: n - 2], np.sin(theta))])
    last = float(theta[-1]) if head.size else 0.0
    d = target - base
    a, b = float(lengths[n - 2]), float(lengths[n - 1])
    c = (float(d @ d) - a * a - b * b) / (2 * a * b)
    if abs(c) > 1 + 1e-12:
        return None
    qn = elbow * math.acos(min(1.0, max(-1.0, c)))
    t1 = math.atan2(d[1], d[0]) - math.atan2(b * math.sin(qn), a + b * math.cos(qn))
    q = np.concatenate([head, [t1 - last, qn]])
    for i in (n - 2, n - 1):
        q[i] = chain.initial_angles[i] + (q[i] - chain.initial_angles[i] + np.pi) % (2 * np.pi) - np.pi
    return q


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
    if rho < 1e-12 * chain.total_length:
        full = (a - b) ** 2 <= l1 * l1 <= (a + b) ** 2
    else:
        c_lo = (rho * rho + l1 * l1 - (a + b) ** 2) / (2 * l1 * rho)
        c_hi = (rho * rho + l1 * l1 - (a - b) ** 2) / (2 * l1 * rho)
        lo_all, hi_all = c_lo <= -1, c_hi >= 1
        if c_lo > 1 + 1e-12 or c_hi < -1 - 1e-12:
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

    def config(u: float, elbow: int) -> FloatArray | None:
        angle = psi + u - before  # relative angle of link m
        angle = chain.initial_angles[m] + (angle - chain.initial_angles[m] + np.pi) % (2 * np.pi) - np.pi
        return _ik_tail(chain, np.concatenate([head, [angle]]), target, elbow)

    if full:
        for elbow in (1, -1):
            pts = [config(float(u), elbow) for u in t]
            loops.append([p for p in pts if p is not None])
    for centre, half in arcs:
        pts = [config(centre - half * math.cos(float(s)), 1 if math.sin(float(s)) >= 0 else -1) for s in t]
        loops.append([p for p in pts if p is not None])
    return [lp for lp in loops if len(lp) >= 3]


def _loop_extrema(chain: Chain, loop: list[FloatArray]) -> list[FloatArray]:
    """Configurations at the discrete local extrema of the energy around a closed loop."""
    e = np.array([strain_energy(chain, q) for q in loop])
    prev, nxt = np.roll(e, 1), np.roll(e, -1)
    spread = float(np.max(e) - np.min(e))
    if spread <= 1e-14 * float(np.max(np.abs(e))):
        if max(float(np.max(np.abs(q - loop[0]))) for q in loop) < 1e-9:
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
                edge = edge or not nodes[corner]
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
                best, best_d = None, np.inf
                for q2, g2 in nodes[corner]:
                    dist = _distance(chain, q, q2)
                    if dist < best_d:
                        best, best_d = g2, dist
                if best is not None and best_d < 4 * step + 0.5:
                    grads.append(best)
            gs = np.array(grads)
            if edge or not np.all(np.isfinite(gs)):  # no sign test across the edge: seed it
                seeds.append(q)
                continue
            changes = all(np.any(gs[:, i] <= 0) and np.any(gs[:, i] >= 0) for i in range(m))
            if changes:
                seeds.append(q)
    return seeds


def _two_link(chain: Chain, target: FloatArray) -> list[FloatArray]:
    out = []
    for elbow in (1, -1):
        q = _ik_tail(chain, np.zeros(0), target, elbow)
        if q is not None:
            out.append(q)
    return out


def _multistart_seeds(
    chain: Chain,
    target: FloatArray,
    dx: float,
    starts: int,
    seed: int,
) -> list[FloatArray]:
    n = chain.n
    s = (np.arange(1, n + 1) - 0.5) / n
    amplitude = math.sqrt(max(abs(dx) / chain.total_length, 1e-4)) * 2.0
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
        proj = _project(chain, q, target)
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
        Sorted by energy.  Every entry passed the Newton tolerance (residual ``< 1e-11``).

    Examples
    --------
    The straight three-link chain just past buckling has four equilibria: the two U
    shapes (stable, force near ``k / L``) and the two Z shapes (index 1, near ``3 k / L``).

    >>> chain = Chain.from_lists([1, 1, 1], [0, 1, 1])
    >>> found = all_equilibria(chain, dx=1e-3)
    >>> [(e.shape, e.index, round(-e.fx, 2)) for e in found.equilibria]
    [('U', 0, 1.0), ('U', 0, 1.0), ('Z', 1, 3.0), ('Z', 1, 3.0)]
    """
    target = _target(chain, dx, dy)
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
        solve = _newton(chain, target, q)
        if not solve.converged:
            failed += 1
            return
        qn = _normalised(chain, solve.q)
        if qn is None or any(_distance(chain, qn, e.joint_angles) < SAME_TOL for _, e in found):
            return
        solve = _Solve(qn, solve.force, _residual(chain, qn, solve.force, target)[1], True, solve.iterations)
        found.append((strain_energy(chain, qn), _equilibrium(chain, solve, target)))

    for q in seeds:
        settle(q)
    if chain.is_straight and float(target[1]) == 0.0:
        # a straight chain held on its axis is mirror-symmetric: q -> -q maps equilibria to
        # equilibria, so the mirror image of each one found belongs to the set (a grid can
        # catch one of a pair and miss the other, in a valley narrower than its cells)
        for _, e in list(found):
            settle(-e.joint_angles)
    # by energy; equal energies (mirror images, to 1e-10 of max k) in a fixed order of the angles
    escale = float(max(np.max(chain.joint_stiffness), 1e-300))
    found.sort(key=lambda item: (round(item[0] / escale, 10), tuple(np.round(item[1].joint_angles, 6))))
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
