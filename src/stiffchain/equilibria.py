"""Every equilibrium at a tip position, the global-minimum and followed paths, hysteresis.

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
    cells of that grid where the outer reduced gradient changes sign seed the Newton
    polish, together with the deterministic starts of ``"multistart"`` (they catch a
    minimum in a valley narrower than the grid).  ``n = 2`` is the inverse kinematics
    alone.  Complete up to the resolution (``samples``, ``outer``).
``"multistart"`` (any ``n``)
    Newton from seeded starts: the unloaded shape, the shapes ``q0 + a sin(m pi s)``
    of ``m = 1..n-1`` half-waves of both signs (scaled to the shortening), and
    ``starts`` random shapes from ``numpy.random.default_rng(seed)``; each start is first
    projected onto the constraint.  It may miss equilibria and says so
    (``complete=False``).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InputError
from .kinematics import tip_jacobian, tip_position
from .model import Chain
from .path import Branch, Equilibrium, Event, unloaded_tip
from .reach import pinned_base_shortening

__all__ = [
    "EquilibriumSet",
    "Hysteresis",
    "all_equilibria",
    "equilibrium_near",
    "followed_path",
    "global_path",
    "hysteresis",
    "jump_target",
    "strain_energy",
]

FloatArray = NDArray[np.float64]
Method = Literal["reduced", "multistart"]
Direction = Literal["loading", "unloading"]

NEWTON_TOL = 1e-11  # scaled KKT residual accepted as converged
SAME_TOL = 1e-6  # two configurations closer than this (rad, infinity norm) are one
JUMP_TOL = 1e-6  # bisection width (in dx) of jumps and shape changes
TIE_TOL = 1e-9  # relative energy difference below which two minima are equally low
BRANCHING_DISTANCE = 0.05  # rad: a "jump" closer than this is a continuous branching
EIG_TOL = 1e-9  # relative: eigenvalues below -EIG_TOL * max(k) count as unstable


# --------------------------------------------------------------------------- results


@dataclass(frozen=True, eq=False)
class EquilibriumSet:
    """All equilibria found at one tip position, sorted by increasing strain energy.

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


@dataclass(frozen=True, eq=False)
class Hysteresis:
    """A loading/unloading cycle under displacement control.

    Attributes
    ----------
    loading, unloading : Branch
        Followed paths, ``dx`` increasing then decreasing; their ``events`` hold the jumps.
    intervals : tuple of (float, float)
        ``dx`` intervals where the two paths sit in different equilibria.
    dissipated_energy : float
        Work done on the chain over the cycle, ``oint (-fx) d(dx)``: the area between
        the loading and unloading curves of ``-fx`` against ``dx`` (trapezoids on the
        points, with both ends of every jump inserted).  Equals the sum of the energy
        drops at the jumps; never negative up to the discretisation.
    jump_energy : float
        Sum of the strain-energy drops at the jumps of both paths (the exact value the
        area approximates).
    """

    loading: Branch
    unloading: Branch
    intervals: tuple[tuple[float, float], ...]
    dissipated_energy: float
    jump_energy: float

    @property
    def jumps(self) -> tuple[Event, ...]:
        """Every jump of the cycle, loading first."""
        return tuple(e for e in (*self.loading.events, *self.unloading.events) if e.kind == "jump")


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
    kscale, lscale = _scales(chain)
    tscale = max(kscale, float(np.max(np.abs(chain.joint_stiffness * (q - chain.initial_angles)))))
    scaled = max(float(np.max(np.abs(torque))) / tscale, float(np.max(np.abs(gap))) / lscale)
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
    chain: Chain, target: FloatArray, q_start: FloatArray, force_start: FloatArray | None = None,
    *, max_iter: int = 60, max_step: float = 0.5,
) -> _Solve:
    """Damped Newton on the KKT system with a backtracking line search on ``|R|^2``."""
    q = np.asarray(q_start, dtype=float).copy()
    force = _multiplier(chain, q) if force_start is None else np.asarray(force_start, dtype=float).copy()
    n = q.size
    r, scaled = _residual(chain, q, force, target)
    kscale, lscale = _scales(chain)
    weights = np.concatenate([np.full(n, 1.0 / kscale), np.full(2, 1.0 / lscale)])
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 - the count is reported
        if scaled < NEWTON_TOL:
            break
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
    chain: Chain, q: FloatArray, force: FloatArray, dp: FloatArray,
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
    q = solve.q.copy()
    q.setflags(write=False)
    return Equilibrium(
        chain=chain, joint_angles=q, tip=target.copy(), force=solve.force.copy(), loading="position",
        residual=float(solve.residual), index=index, min_eigenvalue=min_eig,
        tangent_stiffness=float(dforce[0]),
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
        try:
            v = float(value)  # type: ignore[arg-type]
        except (TypeError, ValueError) as exc:
            raise InputError(name, value, "must be a number") from exc
        if not math.isfinite(v):
            raise InputError(name, value, "must be finite")
        values.append(v)
    x0, y0 = unloaded_tip(chain)
    target = np.array([x0 - values[0], y0 + values[1]])
    reach = float(np.hypot(*target))
    lengths = chain.link_lengths
    inner = max(0.0, 2 * float(np.max(lengths)) - float(np.sum(lengths)))
    if reach > chain.total_length * (1 + 1e-12) or reach < inner * (1 - 1e-12):
        name, value = ("dx", values[0]) if values[1] == 0 else ("dy", values[1])
        raise InputError(
            name, value,
            f"puts the tip at ({target[0]:.6g}, {target[1]:.6g}), {reach:.6g} from the base: out of reach "
            f"(the chain reaches distances {inner:.6g} to {chain.total_length:.6g})",
        )
    return target


def equilibrium_near(chain: Chain, q: ArrayLike, *, dx: float, dy: float = 0.0) -> Equilibrium:
    """The equilibrium that Newton reaches from ``q : (n,)`` with the tip held at ``(dx, dy)``.

    A small dense solver (independent of :mod:`stiffchain.equilibrium`); raises
    :class:`~stiffchain.errors.ConvergenceError` if Newton does not converge.

    Examples
    --------
    >>> chain = Chain.uniform(2, base_stiffness=0.0)
    >>> e = equilibrium_near(chain, [0.3, -0.6], dx=2 * (1 - np.cos(0.3)))
    >>> round(-e.fx, 8)  # eq. 1 with k = L = 1: 2 q / sin(q) at q = 0.3
    2.03031802
    """
    from .errors import ConvergenceError
    from .model import as_vector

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
    if rho < 1e-12:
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
    if spread <= 1e-14 * max(1.0, float(np.max(np.abs(e)))):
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
            for off in itertools.product((0, 1), repeat=m):
                if not any(off):
                    continue
                corner = tuple((i + o) % outer for i, o in zip(idx, off, strict=True))
                best, best_d = None, np.inf
                for q2, g2 in nodes[corner]:
                    dist = _distance(chain, q, q2)
                    if dist < best_d:
                        best, best_d = g2, dist
                if best is not None and best_d < 4 * step + 0.5:
                    grads.append(best)
            gs = np.array(grads)
            if not np.all(np.isfinite(gs)):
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
    chain: Chain, target: FloatArray, dx: float, starts: int, seed: int,
) -> list[FloatArray]:
    n = chain.n
    s = (np.arange(1, n + 1) - 0.5) / n
    amplitude = math.sqrt(max(abs(dx), 1e-4) / chain.total_length) * 2.0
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
            raise InputError("method", method, f"'reduced' needs at most 5 links, the chain has {chain.n}; "
                             "use method='multistart'")
        if chain.n < 2:
            raise InputError("chain", chain, "needs at least two links to hold the tip at a point")
        seeds = _two_link(chain, target) if chain.n == 2 else _reduced_seeds(chain, target, samples, outer)
        # plus the cheap deterministic starts (unloaded and half-wave shapes): they catch
        # a minimum in a valley narrower than the grid (very unequal joint stiffnesses)
        seeds += _multistart_seeds(chain, target, float(dx), 0, seed)
        complete = True
        extra = f", {outer} per outer angle" if chain.n > 3 else ""
        how = ("two-link inverse kinematics" if chain.n == 2 else
               f"reduced coordinates: {samples} samples per loop{extra}")
    else:
        seeds = _multistart_seeds(chain, target, float(dx), starts, seed)
        complete = False
        how = (f"multistart Newton from {len(seeds)} starts (unloaded shape, half-wave shapes, "
               f"{starts} random with seed {seed}): may be incomplete")
    found: list[tuple[float, Equilibrium]] = []
    failed = 0
    for q in seeds:
        solve = _newton(chain, target, q)
        if not solve.converged:
            failed += 1
            continue
        qn = _normalised(chain, solve.q)
        if qn is None or any(_distance(chain, qn, e.joint_angles) < SAME_TOL for _, e in found):
            continue
        solve = _Solve(qn, solve.force, _residual(chain, qn, solve.force, target)[1], True, solve.iterations)
        found.append((strain_energy(chain, qn), _equilibrium(chain, solve, target)))
    found.sort(key=lambda item: item[0])
    message = f"{len(found)} equilibria by {how}; {len(seeds)} seeds, {failed} did not converge"
    return EquilibriumSet(
        equilibria=tuple(e for _, e in found),
        energies=np.array([en for en, _ in found]),
        complete=complete, message=message, method=method, dx=float(dx), dy=float(dy),
    )


# --------------------------------------------------------------------------- paths


def _track(
    chain: Chain, start: Equilibrium, dx_to: float, dy: float, *, require_stable: bool,
    min_step: float = 1e-7,
) -> tuple[Equilibrium | None, Equilibrium]:
    """Follow the branch of ``start`` to ``dx_to`` in adaptive steps.

    Returns ``(reached, last)``: ``reached`` the equilibrium at ``dx_to`` (None if the
    branch could not be followed there: a fold, or a loss of stability when
    ``require_stable``) and ``last`` the farthest point reached.
    """
    current = start
    dx_now = start.dx
    h = dx_to - dx_now
    while abs(dx_to - dx_now) > 1e-15:
        h = math.copysign(min(abs(h), abs(dx_to - dx_now)), dx_to - dx_now)
        dx_new = dx_to if abs(dx_to - dx_now - h) < 1e-15 else dx_now + h
        accepted = None
        try:
            target = _target(chain, dx_new, dy)
        except InputError:
            target = None
        if target is not None:
            q, f = current.joint_angles, current.force
            dq, dfo = _sensitivity(chain, q, f, target - current.tip)
            if np.all(np.isfinite(dq)) and float(np.max(np.abs(dq))) < 0.5:
                q_pred, f_pred = q + dq, f + dfo
            else:
                q_pred, f_pred = q.copy(), f.copy()
            solve = _newton(chain, target, q_pred, f_pred, max_iter=25, max_step=0.2)
            if solve.converged:
                moved = _distance(chain, solve.q, q_pred)
                scale = _distance(chain, q_pred, q)
                if moved <= max(2e-2, 0.5 * scale):
                    cand = _equilibrium(chain, solve, target)
                    if not require_stable or cand.stable:
                        accepted = cand
        if accepted is None:
            h *= 0.5
            if abs(h) < min_step:
                return None, current
            continue
        current, dx_now = accepted, dx_new
        h *= 2.0
    return current, current


def _same(chain: Chain, a: Equilibrium, b: Equilibrium) -> bool:
    return _distance(chain, a.joint_angles, b.joint_angles) < 1e-5


def _check_values(dx_values: ArrayLike, name: str = "dx_values") -> FloatArray:
    from .model import as_vector

    values = as_vector(name, dx_values)
    if values.size < 1:
        raise InputError(name, dx_values, "needs at least one value")
    return values


def _energy_after(chain: Chain, start: Equilibrium, dx: float, dy: float) -> float:
    reached, _ = _track(chain, start, dx, dy, require_stable=False)
    return math.inf if reached is None else strain_energy(chain, reached.joint_angles)


def global_path(chain: Chain, dx_values: ArrayLike, *, dy: float = 0.0, method: Method = "reduced") -> Branch:
    """The paper's observed path: the global energy minimum at every ``dx``.

    At each ``dx`` of ``dx_values : (m,)`` :func:`all_equilibria` is solved and its
    lowest-energy equilibrium kept.  Where consecutive minima lie on different branches
    (the first does not continue into the second), a ``"jump"`` event is located by
    bisection in ``dx`` (to ``1e-6``) on the energy difference of the two branches,
    each continued by Newton; ``point`` is the old minimum there, ``target`` the new one
    (a Maxwell point: equal energies).  Where the minimum loses stability and the path
    continues on a branch that bifurcates there (a pitchfork, no jump), a
    ``"bifurcation"`` event is bisected instead.  Where the shape label of the minimum
    changes along one branch, a ``"shape_change"`` event is bisected the same way.
    Equal-energy mirror-image minima are resolved by continuity with the previous point.

    Returns
    -------
    Branch
        ``label="global minimum"``; ``points`` at ``dx_values`` exactly.
    """
    values = _check_values(dx_values)
    points: list[Equilibrium] = []
    for d in values:
        found = all_equilibria(chain, dx=float(d), dy=dy, method=method)
        if not found.equilibria:
            from .errors import ConvergenceError

            raise ConvergenceError(f"no equilibrium found at dx={d}")
        low = float(found.energies[0])
        ties = [e for e, en in zip(found.equilibria, found.energies, strict=True)
                if en <= low + TIE_TOL * max(1.0, abs(low))]
        if points and len(ties) > 1:  # mirror-image minima: stay on the one continuing the path
            prev = points[-1]
            ties.sort(key=lambda e: _distance(chain, e.joint_angles, prev.joint_angles))
        points.append(ties[0])
    events: list[Event] = []

    x_base = pinned_base_shortening(chain)
    for a, b in itertools.pairwise(points):
        if x_base is not None and (a.dx - x_base) * (b.dx - x_base) <= 0:
            # the tip passes (or sits on) the pinned base: the loop turns freely about the
            # base there and the minimum on the far side is the mirror image (turned by pi)
            if a.dx != x_base and b.dx != x_base:
                events.append(_base_event(chain, a, b, x_base, dy))
            continue
        current = a
        reached, last = _track(chain, current, b.dx, dy, require_stable=True)
        if reached is None:  # the minimum loses stability on the way: branching or a fold?
            good, bad = _stable_end(chain, last, b.dx, dy)
            target = jump_target(chain, good, bad, dy, method)
            if _distance(chain, good.joint_angles, target.joint_angles) < BRANCHING_DISTANCE:
                events.append(_branching_event(good, target))
                current = target
                reached, _ = _track(chain, current, b.dx, dy, require_stable=True)
        if reached is not None and _same(chain, reached, b):
            if current.shape != b.shape:
                events.append(_shape_event(chain, current, b, dy))
            continue
        lo, hi = current.dx, b.dx
        left, right = current, b
        while abs(hi - lo) > JUMP_TOL:
            mid = 0.5 * (lo + hi)
            ea, eb = _energy_after(chain, left, mid, dy), _energy_after(chain, right, mid, dy)
            if ea <= eb:
                reached_a, _ = _track(chain, left, mid, dy, require_stable=False)
                left, lo = (reached_a if reached_a is not None else left), mid
            else:
                reached_b, _ = _track(chain, right, mid, dy, require_stable=False)
                right, hi = (reached_b if reached_b is not None else right), mid
        events.append(Event("jump", dx=left.dx, fx=left.fx, point=left, target=right,
                            detail=f"global minimum {left.shape} -> {right.shape}"))
    return Branch(points=tuple(points), events=tuple(events), label="global minimum",
                  steps=len(points), message=f"global minimum at {len(points)} shortenings")


def _base_event(chain: Chain, a: Equilibrium, b: Equilibrium, x_base: float, dy: float) -> Event:
    """The ``jump`` of the global minimum where the tip passes a pinned base."""
    gap = 1e-7 * chain.total_length
    before, _ = _track(chain, a, x_base - math.copysign(gap, b.dx - a.dx), dy, require_stable=False)
    after, _ = _track(chain, b, x_base + math.copysign(gap, b.dx - a.dx), dy, require_stable=False)
    left, right = before or a, after or b
    return Event("jump", dx=x_base, fx=left.fx, point=left, target=right,
                 detail=f"the tip passes the pinned base: the chain turns over about it "
                 f"({left.shape} -> {right.shape}, fx {left.fx:.6g} -> {right.fx:.6g})")


def _stable_end(chain: Chain, last: Equilibrium, dx_to: float, dy: float) -> tuple[Equilibrium, float]:
    """Bisect (to ``JUMP_TOL``) where the stable branch of ``last`` ends before ``dx_to``.

    Returns the last stable point and the first ``dx`` past it.
    """
    good, bad = last, dx_to
    while abs(bad - good.dx) > JUMP_TOL:
        mid = 0.5 * (good.dx + bad)
        got, _ = _track(chain, good, mid, dy, require_stable=True,
                        min_step=max(1e-9, 0.05 * abs(mid - good.dx)))
        if got is None:
            bad = mid
        else:
            good = got
    return good, bad


def _branching_event(good: Equilibrium, target: Equilibrium) -> Event:
    return Event("bifurcation", dx=good.dx, fx=good.fx, point=good, target=target,
                 detail=f"the minimum loses stability and the path continues on the branch that "
                 f"bifurcates there ({good.shape} -> {target.shape}); no jump")


def _shape_event(chain: Chain, a: Equilibrium, b: Equilibrium, dy: float) -> Event:
    """Bisect the shape change between two points of one branch."""
    left, right = a, b
    while abs(right.dx - left.dx) > JUMP_TOL:
        mid, _ = _track(chain, left, 0.5 * (left.dx + right.dx), dy, require_stable=False)
        if mid is None:
            break
        if mid.shape == left.shape:
            left = mid
        else:
            right = mid
    return Event("shape_change", dx=right.dx, fx=right.fx, point=right, detail=f"{a.shape} -> {b.shape}")


def _descend(chain: Chain, start: Equilibrium, dx: float, dy: float) -> Equilibrium | None:
    """Stable equilibrium reached by lowering the energy from a point past a fold."""
    from scipy.optimize import minimize

    target = _target(chain, dx, dy)
    _, _, vector = _stability(chain, start.joint_angles, start.force)
    grad = chain.joint_stiffness * (start.joint_angles - chain.initial_angles) - \
        tip_jacobian(chain.link_lengths, start.joint_angles).T @ start.force
    results = []
    for sign in (1.0, -1.0):
        if float(np.dot(vector, grad)) * sign > 1e-14:
            continue  # this side climbs
        q_start = _project(chain, start.joint_angles + sign * 0.05 * vector, target)
        if q_start is None:
            continue

        def constraint(q: FloatArray) -> FloatArray:
            return np.asarray(tip_position(chain.link_lengths, q) - target, dtype=float)

        res = minimize(
            lambda q: strain_energy(chain, q), q_start,
            jac=lambda q: chain.joint_stiffness * (q - chain.initial_angles),
            constraints=[{"type": "eq", "fun": constraint,
                          "jac": lambda q: tip_jacobian(chain.link_lengths, q)}],
            method="SLSQP", options={"ftol": 1e-14, "maxiter": 500},
        )
        solve = _newton(chain, target, np.asarray(res.x, dtype=float))
        qn = _normalised(chain, solve.q) if solve.converged else None
        if qn is not None:
            residual = _residual(chain, qn, solve.force, target)[1]
            eq = _equilibrium(chain, _Solve(qn, solve.force, residual, True, solve.iterations), target)
            if eq.stable:
                results.append(eq)
    if not results:
        return None
    return min(results, key=lambda e: strain_energy(chain, e.joint_angles))


def jump_target(chain: Chain, fold: Equilibrium, dx_past: float, dy: float, method: Method) -> Equilibrium:
    """The stable state a chain held at ``(dx_past, dy)`` lands on after losing ``fold``.

    The energy is descended from ``fold`` at the new tip position and the state reached
    is identified among :func:`all_equilibria` there; without a descent, the lowest stable
    equilibrium below the fold's energy is taken.  Used by :func:`followed_path` and by
    :func:`stiffchain.continuation.snap_target`.
    """
    descended = _descend(chain, fold, dx_past, dy)
    found = all_equilibria(chain, dx=dx_past, dy=dy, method=method if chain.n <= 5 else "multistart")
    if descended is not None:
        for e in found.stable:
            if _same(chain, e, descended):
                return e
        return descended
    e_fold = strain_energy(chain, fold.joint_angles)
    below = [e for e in found.stable if strain_energy(chain, e.joint_angles) < e_fold]
    if not below:
        from .errors import ConvergenceError

        raise ConvergenceError(f"no stable equilibrium to jump to at dx={dx_past}")
    return max(below, key=lambda e: strain_energy(chain, e.joint_angles))  # nearest energy below


def followed_path(
    chain: Chain,
    dx_values: ArrayLike,
    *,
    dy: float = 0.0,
    direction: Direction = "loading",
    start: Equilibrium | None = None,
    method: Method = "reduced",
) -> Branch:
    """The history-dependent path under displacement control, with its jumps.

    The shortenings ``dx_values : (m,)`` are visited in increasing order for
    ``"loading"`` and decreasing order for ``"unloading"``.  The path starts from
    ``start`` if given, otherwise from the stable equilibrium nearest the unloaded shape
    (loading) or the global minimum (unloading) at the first value.  Each step follows
    the current minimum by Newton (tangent predictor, adaptive sub-steps).  When the
    minimum cannot be followed stably (a fold under displacement control: it merges with
    a saddle, or it loses stability), the last stable ``dx`` is bisected to ``1e-6``, the
    chain drops to the stable equilibrium reached by lowering the energy from just past
    that point (constrained descent, identified among :func:`all_equilibria`; if descent
    fails, the stable equilibrium nearest in energy below), and a ``"jump"`` event is
    recorded (``point``: before, ``target``: after).  If the new state is within
    0.05 rad of the old one the minimum branched continuously (a pitchfork) and the event
    is a ``"bifurcation"``.  Shape-label changes along the path are ``"shape_change"``
    events.  A start where the constraint is singular (a straight chain at ``dx = 0``)
    leaves on the nearest stable equilibrium at the next value (``"bifurcation"``).

    Returns
    -------
    Branch
        ``label`` is ``"loading"`` or ``"unloading"``; ``points`` at the visited ``dx``.
    """
    if direction not in ("loading", "unloading"):
        raise InputError("direction", direction, "must be 'loading' or 'unloading'")
    values = np.sort(_check_values(dx_values))
    if direction == "unloading":
        values = values[::-1]
    if start is None:
        found = all_equilibria(chain, dx=float(values[0]), dy=dy,
                               method=method if chain.n <= 5 else "multistart")
        if not found.stable:
            from .errors import ConvergenceError

            raise ConvergenceError(f"no stable equilibrium at dx={values[0]}")
        current = found.stable[0]
        if direction == "loading":
            # the state reached from the unloaded chain: Newton from the projected unloaded shape
            current = min(found.stable, key=lambda e: _distance(chain, e.joint_angles, chain.initial_angles))
            projected = _project(chain, chain.initial_angles.copy(), _target(chain, values[0], dy))
            if projected is not None:
                solve = _newton(chain, _target(chain, values[0], dy), projected)
                qn = _normalised(chain, solve.q) if solve.converged else None
                if qn is not None:
                    near = [e for e in found.stable if _distance(chain, e.joint_angles, qn) < 1e-6]
                    current = near[0] if near else current
    else:
        current = start
        if abs(current.dx - values[0]) > 1e-12:
            reached, _ = _track(chain, current, float(values[0]), dy, require_stable=True)
            if reached is None:
                raise InputError("start", start.dx, f"cannot be followed to dx={values[0]}")
            current = reached
    points = [current]
    events: list[Event] = []
    for d in values[1:]:
        if _singular(chain, current):
            # the tip at the edge of reach (a straight chain at dx = 0): no branch through
            # this point to follow; take the nearest stable equilibrium at the next value
            nxt = all_equilibria(chain, dx=float(d), dy=dy, method=method if chain.n <= 5 else "multistart")
            if nxt.stable:
                chosen = min(nxt.stable, key=lambda e: _distance(chain, e.joint_angles, current.joint_angles))
                events.append(Event("bifurcation", dx=current.dx, fx=current.fx, point=current, target=chosen,
                                    detail=f"constraint singular at the start; leaves on {chosen.shape}"))
                current = chosen
                points.append(current)
                continue
        while True:
            reached, last = _track(chain, current, float(d), dy, require_stable=True)
            if reached is not None:
                break
            good, bad = _stable_end(chain, last, float(d), dy)
            target = jump_target(chain, good, bad, dy, method)
            if _distance(chain, good.joint_angles, target.joint_angles) < BRANCHING_DISTANCE:
                events.append(_branching_event(good, target))
            else:
                events.append(Event("jump", dx=good.dx, fx=good.fx, point=good, target=target,
                                    detail=f"{good.shape} -> {target.shape} ({direction})"))
            current = target
        if reached.shape != current.shape and not _landed(events, current):
            events.append(_shape_event(chain, current, reached, dy))
        current = reached
        points.append(current)
    jumps = sum(e.kind == "jump" for e in events)
    return Branch(points=tuple(points), events=tuple(events), label=direction, steps=len(points),
                  message=f"followed over {len(points)} shortenings, {jumps} jumps")


def _singular(chain: Chain, point: Equilibrium) -> bool:
    """True where the ``2 x n`` constraint Jacobian loses rank (the chain lies along a line
    through the base)."""
    s = np.linalg.svd(tip_jacobian(chain.link_lengths, point.joint_angles), compute_uv=False)
    return bool(s[-1] < 1e-9 * float(np.max(chain.link_lengths)))


def _landed(events: Sequence[Event], point: Equilibrium) -> bool:
    """True if a jump in ``events`` landed on ``point`` (no shape change reported for it)."""
    return any(e.kind == "jump" and e.target is point for e in events)


def _curve(branch: Branch) -> tuple[FloatArray, FloatArray]:
    """``dx`` and ``-fx`` along a followed path with both ends of each jump inserted."""
    xs: list[float] = []
    fs: list[float] = []
    jumps = [e for e in branch.events if e.kind == "jump"]
    pts = list(branch.points)
    for i, p in enumerate(pts):
        if i > 0:
            for e in jumps:
                assert e.point is not None and e.target is not None
                lo, hi = sorted((pts[i - 1].dx, p.dx))
                if lo <= e.dx <= hi and (e.dx - pts[i - 1].dx) * (p.dx - e.dx) >= 0:
                    xs += [e.point.dx, e.target.dx]
                    fs += [-e.point.fx, -e.target.fx]
        xs.append(p.dx)
        fs.append(-p.fx)
    return np.array(xs), np.array(fs)


def _trapezoid(values: FloatArray, x: FloatArray) -> float:
    return float(np.sum(0.5 * (values[1:] + values[:-1]) * np.diff(x)))


def hysteresis(chain: Chain, dx_max: float, points: int = 81, *, dy: float = 0.0,
               method: Method = "reduced") -> Hysteresis:
    """Load from ``dx = 0`` to ``dx_max`` and back, following the chain's history.

    Parameters
    ----------
    dx_max : float
        Largest shortening (nonzero, reachable).
    points : int
        Shortenings per direction (``>= 2``), evenly spaced.

    Returns
    -------
    Hysteresis
    """
    try:
        top = float(dx_max)
    except (TypeError, ValueError) as exc:
        raise InputError("dx_max", dx_max, "must be a number") from exc
    if not math.isfinite(top) or top == 0:
        raise InputError("dx_max", dx_max, "must be finite and nonzero")
    _target(chain, top, dy)
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or points < 2:
        raise InputError("points", points, "must be a whole number >= 2")
    grid = np.linspace(0.0, top, int(points))
    sign = 1.0 if top > 0 else -1.0
    load = followed_path(chain, sign * grid if sign > 0 else grid, dy=dy, direction="loading" if sign > 0
                         else "unloading", method=method)
    back = followed_path(chain, grid, dy=dy, direction="unloading" if sign > 0 else "loading",
                         start=load.points[-1], method=method)
    intervals: list[tuple[float, float]] = []
    back_at = {round(p.dx, 12): p for p in back.points}
    open_lo: float | None = None
    for p in load.points:
        other = back_at.get(round(p.dx, 12))
        differ = other is not None and not _same(chain, p, other)
        if differ and open_lo is None:
            open_lo = p.dx
        if not differ and open_lo is not None:
            intervals.append((open_lo, p.dx))
            open_lo = None
    if open_lo is not None:
        intervals.append((open_lo, load.points[-1].dx))
    x1, f1 = _curve(load)
    x2, f2 = _curve(back)
    work = _trapezoid(f1, x1) + _trapezoid(f2, x2)
    drops = sum(strain_energy(chain, e.point.joint_angles) - strain_energy(chain, e.target.joint_angles)
                for e in (*load.events, *back.events) if e.kind == "jump" and e.point and e.target)
    return Hysteresis(loading=load, unloading=back, intervals=tuple(intervals),
                      dissipated_energy=work, jump_energy=float(drops))

