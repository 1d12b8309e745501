"""The dense reference implementation: Newton and stability in relative joint angles.

An independent check of the O(n) core (:mod:`stiffchain.mechanics`), kept for the tests
and used by no solver path.  Everything is dense (``O(n^3)``, meant for ``n`` up to about
50) and posed in relative angles ``q`` instead of the core's absolute angles ``theta``,
with the tip held at a point ``p*`` (displacement control of both coordinates):

.. math::

    K (q - q_0) - J(q)^T F = 0, \\qquad p(q) - p^* = 0 .

* :func:`hessian`: the Hessian of the Lagrangian ``E - F . (p - p*)``,
  ``H_ab = k_a delta_ab + sum_{j >= max(a, b)} L_j (F_x cos theta_j + F_y sin theta_j)``;
* :func:`newton`: damped Newton on this KKT system with a backtracking line search;
* :func:`stability`: the index as the count of negative eigenvalues of ``Z^T H_theta Z``
  by a dense eigen-decomposition, with ``H_theta = D^T H D`` (``q = D theta``) and ``Z`` an
  orthonormal basis of the null space of the tip Jacobian in ``theta``;
* :func:`sensitivity`: ``(dq, dF)`` per unit tip motion from
  ``[[H, -J^T], [J, 0]] [dq; dF] = [0; dp]``.

Its tolerances, norm and neutral threshold are the core's, so that a configuration gets
the same residual and index from both: Newton stops at the core's
:class:`~stiffchain.mechanics.NewtonOptions` ``tol`` of the residual norm of
:meth:`~stiffchain.mechanics.Potential.residual_norm` (written again here, in ``q``);
eigenvalues are in the metric of ``theta`` and neutral above
``-NEUTRAL * max |H_theta|`` (:data:`stiffchain.mechanics.stability.NEUTRAL`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from stiffchain.mechanics import NewtonOptions
from stiffchain.mechanics.loading import NEGLIGIBLE_ROW
from stiffchain.mechanics.stability import NEUTRAL
from stiffchain.model.chain import Chain
from stiffchain.model.kinematics import absolute_angles, tip_jacobian, tip_jacobian_theta, tip_position

__all__ = [
    "ReferenceSolve",
    "hessian",
    "hessian_theta",
    "multiplier",
    "newton",
    "residual",
    "sensitivity",
    "stability",
]

FloatArray = NDArray[np.float64]

NEWTON_TOL = NewtonOptions().tol
"""Residual norm (see :func:`residual`) accepted as converged: the core Newton's."""
MAX_ITER = 60
"""Newton iterations at most."""
MAX_STEP = 0.5
"""Largest joint-angle change (rad, infinity norm) of one Newton step."""
BACKTRACKS = 12
"""Halvings of the step the line search tries."""
ARMIJO = 1e-4
"""Sufficient decrease of the weighted squared residual per unit step."""
RANK_TOL = 1e-10
"""Singular values below this fraction of the largest are taken as zero (null space)."""
TINY = 1e-300
"""Floor of a scale that would otherwise be zero (a chain of passive joints)."""


def hessian(chain: Chain, q: FloatArray, force: FloatArray) -> FloatArray:
    """Hessian ``(n, n)`` of the Lagrangian ``E - F . (p - p*)`` in relative angles ``q : (n,)``."""
    theta = np.cumsum(q)
    w = chain.link_lengths * (force[0] * np.cos(theta) + force[1] * np.sin(theta))
    tail = np.cumsum(w[::-1])[::-1]  # tail[m] = sum_{j >= m} w_j
    n = q.size
    idx = np.arange(n)
    h = tail[np.maximum.outer(idx, idx)]
    h[idx, idx] += chain.joint_stiffness
    return np.asarray(h, dtype=float)


def _scales(chain: Chain) -> tuple[float, float]:
    kscale = float(max(np.max(chain.joint_stiffness), TINY))
    return kscale, float(np.max(chain.link_lengths))


def hessian_theta(chain: Chain, q: FloatArray, force: FloatArray) -> FloatArray:
    """The same Hessian in absolute angles, ``D^T H D`` ``(n, n)`` (``q = D theta``), dense."""
    n = q.size
    diff = np.eye(n) - np.eye(n, k=-1)
    return np.asarray(diff.T @ hessian(chain, q, force) @ diff, dtype=float)


def residual(chain: Chain, q: FloatArray, force: FloatArray, target: FloatArray) -> tuple[FloatArray, float]:
    """KKT residual ``(n + 2,)`` (torques, then tip gap) and its scaled norm.

    Each joint's torque imbalance is measured against its own rotational stiffness
    ``k_i + |F| R_i`` (``R_i`` the length beyond joint ``i``), the gap against the chain's
    length; the norm is the largest of these (an angle, a relative length).
    """
    jac = tip_jacobian(chain.link_lengths, q)
    torque = chain.joint_stiffness * (q - chain.initial_angles) - jac.T @ force
    gap = tip_position(chain.link_lengths, q) - target
    lever = np.cumsum(chain.link_lengths[::-1])[::-1]
    stiff = np.maximum(chain.joint_stiffness + float(np.hypot(*force)) * lever, TINY)
    scaled = max(float(np.max(np.abs(torque) / stiff)), float(np.max(np.abs(gap))) / chain.total_length)
    return np.concatenate([torque, gap]), scaled


def multiplier(chain: Chain, q: FloatArray) -> FloatArray:
    """Least-squares tip force ``F`` of ``J^T F = K (q - q0)`` (eq. 8 of the paper)."""
    jac = tip_jacobian(chain.link_lengths, q)
    sol = np.linalg.lstsq(jac.T, chain.joint_stiffness * (q - chain.initial_angles), rcond=None)[0]
    return np.asarray(sol, dtype=float)


@dataclass(frozen=True, eq=False)
class ReferenceSolve:
    """What :func:`newton` reached: angles ``q : (n,)``, tip force ``(2,)``, scaled residual."""

    q: FloatArray
    force: FloatArray
    residual: float
    converged: bool
    iterations: int


def _kkt(chain: Chain, q: FloatArray, force: FloatArray) -> FloatArray:
    n = q.size
    jac = tip_jacobian(chain.link_lengths, q)
    kkt = np.zeros((n + 2, n + 2))
    kkt[:n, :n] = hessian(chain, q, force)
    kkt[:n, n:] = -jac.T
    kkt[n:, :n] = jac
    return kkt


def newton(
    chain: Chain,
    target: FloatArray,
    q_start: FloatArray,
    force_start: FloatArray | None = None,
    *,
    max_iter: int = MAX_ITER,
    max_step: float = MAX_STEP,
) -> ReferenceSolve:
    """Damped Newton on the KKT system with a backtracking line search on ``|R|^2``.

    Stops after one full correction past the first residual under :data:`NEWTON_TOL`
    (the residual alone is a step short of the accuracy Newton can give).
    """
    q = np.asarray(q_start, dtype=float).copy()
    force = multiplier(chain, q) if force_start is None else np.asarray(force_start, dtype=float).copy()
    n = q.size
    r, scaled = residual(chain, q, force, target)
    kscale, lscale = _scales(chain)
    weights = np.concatenate([np.full(n, 1.0 / kscale), np.full(2, 1.0 / lscale)])
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 - the count is reported
        kkt = _kkt(chain, q, force)
        try:
            step = np.linalg.solve(kkt, -r)
        except np.linalg.LinAlgError:
            step = np.linalg.lstsq(kkt, -r, rcond=None)[0]
        if not np.all(np.isfinite(step)):
            break
        if scaled < NEWTON_TOL:  # converged: one last full correction, kept unless it hurts
            r_new, s_new = residual(chain, q + step[:n], force + step[n:], target)
            if s_new <= max(scaled, NEWTON_TOL):
                q, force, r, scaled = q + step[:n], force + step[n:], r_new, s_new
            break
        big = float(np.max(np.abs(step[:n])))
        t = min(1.0, max_step / big) if big > 0 else 1.0
        merit = float(np.sum((r * weights) ** 2))
        for _ in range(BACKTRACKS):
            q_new, f_new = q + t * step[:n], force + t * step[n:]
            r_new, s_new = residual(chain, q_new, f_new, target)
            if float(np.sum((r_new * weights) ** 2)) < (1 - ARMIJO * t) * merit or s_new < NEWTON_TOL:
                break
            t *= 0.5
        else:
            break
        q, force, r, scaled = q_new, f_new, r_new, s_new
    else:
        it = max_iter
    return ReferenceSolve(q, force, scaled, scaled < NEWTON_TOL, it)


def null_space(rows: FloatArray) -> FloatArray:
    """Orthonormal basis ``(n, n - rank)`` of the null space of ``rows : (m, n)``."""
    _, s, vt = np.linalg.svd(rows)
    rank = int(np.sum(s > RANK_TOL * max(float(s[0]) if s.size else 0.0, TINY)))
    return np.asarray(vt[rank:].T, dtype=float)


def stability(chain: Chain, q: FloatArray, force: FloatArray) -> tuple[int, float, FloatArray]:
    """Index, smallest eigenvalue and its eigenvector (in ``theta``) of the reduced Hessian.

    The metric and neutral threshold are the core's (see the module docstring); a tip row
    that vanishes (a straight chain) does not constrain, as in the core.
    """
    rows = tip_jacobian_theta(chain.link_lengths, absolute_angles(q))
    live = np.max(np.abs(rows), axis=1) > NEGLIGIBLE_ROW * float(np.max(chain.link_lengths))
    z = null_space(rows[live])
    if z.shape[1] == 0:
        return 0, float("nan"), np.zeros(q.size)
    h = hessian_theta(chain, q, force)
    reduced = z.T @ h @ z
    values, vectors = np.linalg.eigh(0.5 * (reduced + reduced.T))
    index = int(np.sum(values < -NEUTRAL * float(np.max(np.abs(h)))))
    return index, float(values[0]), np.asarray(z @ vectors[:, 0], dtype=float)


def sensitivity(
    chain: Chain, q: FloatArray, force: FloatArray, dp: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """``(dq, dF)`` per unit tip motion ``dp : (2,)`` from the KKT sensitivity system."""
    n = q.size
    rhs = np.concatenate([np.zeros(n), dp])
    try:
        sol = np.linalg.solve(_kkt(chain, q, force), rhs)
    except np.linalg.LinAlgError:
        return np.full(n, np.nan), np.full(2, np.nan)
    return sol[:n], sol[n:]
