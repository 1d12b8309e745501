"""The one loaded (tangent) stiffness of an equilibrium: the tip's Cartesian stiffness, O(n).

At an equilibrium with the tridiagonal Hessian ``H`` of the Lagrangian (the joint springs
plus the geometric part of the loads) and the tip Jacobian ``J = dp/dtheta : (2, n)``
(with the tip orientation a third row ``e_n^T``, which picks ``theta_n`` alone), prescribe a
small tip motion ``dp`` and solve the bordered system

.. math:: \\begin{bmatrix} H & J^T \\\\ J & 0 \\end{bmatrix}
          \\begin{bmatrix} d\\theta \\\\ d\\nu \\end{bmatrix} =
          \\begin{bmatrix} 0 \\\\ dp \\end{bmatrix}:

the tip force changes by ``dF = -d nu``, so the stiffness ``K = dF/dp = -[d nu / dp]`` comes
from one bordered solve with the identity as right-hand side, and it equals ``C^{-1}`` with
the compliance ``C = J H^{-1} J^T`` whenever ``H`` is regular.  It does not need ``H``
regular: at a bifurcation ``K`` is singular and ``C`` does not exist (reported as None).
With no load it is the classical ``(J K^{-1} J^T)^{-1}`` (in relative angles).  The roller's
tangent stiffness ``d f_x / d x`` at fixed ``y`` is ``K[0, 0]``.

A tip row of ``J`` that vanishes (:func:`~stiffchain.mechanics.loading.live_rows`: a chain
straight along that direction cannot move its tip there to first order) has infinite
stiffness: its row and column are left out of the solve, the diagonal entry is ``inf``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from stiffchain.errors import ConvergenceError
from stiffchain.linalg.bordered import bordered_solve
from stiffchain.mechanics.loading import Potential, lagrangian_hessian, live_rows
from stiffchain.model.chain import Chain
from stiffchain.model.kinematics import tip_jacobian_theta

__all__ = ["COMPLIANCE_RCOND", "TipStiffness", "stiffness_matrix", "tangent_stiffness", "tip_stiffness"]

FloatArray = NDArray[np.float64]
COMPLIANCE_RCOND = 1e-12  # a stiffness matrix with a smaller reciprocal condition number has no compliance


def _tip_rows(chain: Chain, theta: FloatArray, orientation: bool) -> FloatArray:
    jac = tip_jacobian_theta(chain.link_lengths, theta)
    if orientation:
        last = np.zeros((1, theta.size))
        last[0, -1] = 1.0
        jac = np.vstack([jac, last])
    return jac


def stiffness_matrix(
    d: FloatArray, e: FloatArray, rows: FloatArray, columns: int | None = None
) -> FloatArray:
    """``K = -[d nu / dp]`` of the bordered system ``[[T, R^T], [R, 0]]`` from one solve.

    Parameters
    ----------
    d, e : (n,), (n-1,)
        The Hessian of the Lagrangian.
    rows : (k, n)
        The prescribed coordinates' gradient rows (full row rank).
    columns : int, optional
        Only this column of ``K`` (a ``(k,)`` vector): one right-hand side.

    Raises
    ------
    ConvergenceError
        If the bordered matrix is singular (the coordinates cannot be prescribed).
    """
    k = rows.shape[0]
    n = d.size
    if columns is not None:
        rhs = np.zeros(k)
        rhs[columns] = 1.0
        _, dnu = bordered_solve(d, e, rows.T, rows, np.zeros((k, k)), np.zeros(n), rhs)
        return np.asarray(-dnu, dtype=np.float64)
    _, dnu = bordered_solve(d, e, rows.T, rows, np.zeros((k, k)), np.zeros((n, k)), np.eye(k))
    out = -0.5 * (dnu + dnu.T)
    return np.asarray(out, dtype=np.float64)


@dataclass(frozen=True, eq=False)
class TipStiffness:
    """The loaded Cartesian stiffness of the tip at one equilibrium.

    Attributes
    ----------
    matrix : (2, 2) or (3, 3)
        ``d(tip force)/d(tip position)`` (and the moment/orientation with ``orientation``).
        ``inf`` on the diagonal of a direction the chain cannot move its tip in.
    compliance : (2, 2) or (3, 3) or None
        ``matrix^{-1} = J H^{-1} J^T``; None where ``matrix`` is singular or infinite.
    """

    matrix: FloatArray
    compliance: FloatArray | None


def tip_stiffness(
    potential: Potential, theta: FloatArray, nu: FloatArray, *, orientation: bool = False
) -> TipStiffness:
    """The tip stiffness matrix of the equilibrium ``(theta, nu)`` of ``potential``.

    The Hessian is the potential's (the loads at this equilibrium, reactions included);
    the tip is prescribed in all its coordinates, so the result does not depend on the
    tip condition that held it.

    Examples
    --------
    A single link of length 1 on a spring k = 2, unloaded: stiffness ``k / L^2`` across it.

    >>> from stiffchain.mechanics.loading import LoadCase
    >>> pot = Potential(Chain([1.0], [2.0], [0.0], "free"), LoadCase("free"))
    >>> out = tip_stiffness(pot, np.array([0.0]), np.zeros(0))
    >>> bool(np.isinf(out.matrix[0, 0])), float(out.matrix[1, 1])
    (True, 2.0)
    """
    d, e = potential.hessian(theta, nu)
    chain = potential.chain
    rows = _tip_rows(chain, theta, orientation)
    size = rows.shape[0]
    length = float(np.max(chain.link_lengths))
    live = live_rows(rows, length, tip_rows=2)
    out = np.zeros((size, size))
    for i in set(range(size)) - set(live):
        out[i, i] = np.inf
    try:
        part = stiffness_matrix(d, e, rows[live]) if live else np.zeros((0, 0))
    except ConvergenceError:
        part = np.full((len(live), len(live)), np.nan)
    out[np.ix_(live, live)] = part
    compliance = None
    if len(live) == size and np.all(np.isfinite(out)) and 1.0 / np.linalg.cond(out) > COMPLIANCE_RCOND:
        compliance = np.asarray(np.linalg.inv(out), dtype=np.float64)
    return TipStiffness(out, compliance)


def tangent_stiffness(chain: Chain, theta: FloatArray, force: FloatArray) -> float:
    """``d f_x / d x`` at fixed ``y`` of the equilibrium ``(theta, force)``: ``K[0, 0]``.

    ``force`` is the total tip force.  Positive when the chain resists shortening; ``inf``
    when ``dx/dtheta = 0`` (a straight chain has no first-order shortening); ``nan`` when the
    bordered matrix is singular.
    """
    lengths = chain.link_lengths
    d, e = lagrangian_hessian(chain, theta, force)
    jac = tip_jacobian_theta(lengths, theta)
    if not live_rows(jac[:1], float(np.max(lengths))):
        return float("inf")
    try:
        column = stiffness_matrix(d, e, jac, columns=0)
    except ConvergenceError:
        return float("nan")
    return float(column[0])
