"""The one loaded (tangent) stiffness of an equilibrium: the tip's Cartesian stiffness, O(n).

At an equilibrium with the tridiagonal Hessian ``H`` of the Lagrangian (the joint springs
plus the geometric part of the loads, the axial springs eliminated) and the effective tip
Jacobian ``J = dp/dtheta : (2, n)`` (:meth:`~stiffchain.mechanics.loading.Potential.tip_rows`;
with the tip orientation a third row ``e_n^T``, which picks ``theta_n`` alone), prescribe a
small tip motion ``dp`` and solve the bordered system

.. math:: \\begin{bmatrix} H & J^T \\\\ J & C_a \\end{bmatrix}
          \\begin{bmatrix} d\\theta \\\\ d\\nu \\end{bmatrix} =
          \\begin{bmatrix} 0 \\\\ dp \\end{bmatrix},

``C_a = -sum_j e_j e_j^T / a_j`` the axial springs' corner (zero for rigid links).  The tip
force changes by ``dF = -d nu``, so the stiffness is ``K = dF/dp = -[d nu / dp]``.  Where
``H`` is regular, block elimination gives ``K = C^{-1}`` with the compliance
``C = J H^{-1} J^T - C_a``: one tridiagonal factorisation and three solves give the 3x3
``C`` over ``(x, y, tip angle)``, its position block is the 2x2 compliance with the tip
free to rotate, and their inverses are the stiffness matrices.  ``K`` does not need ``H``
regular: at a bifurcation of the free tip ``H`` is singular, ``K`` is singular too and is
solved from the bordered system as it is, while ``C`` does not exist (None, never a huge
number).  Where the bordered matrix is singular instead (the held chain at a bifurcation,
or coordinates that cannot all be prescribed, such as three for two rigid links) ``K`` has
a pole (``nan``) and ``C`` is singular but exists.  With no load ``K`` is the classical
``(J K^{-1} J^T)^{-1}`` (in relative angles) plus the axial compliance.  The roller's
tangent stiffness ``d f_x / d x`` at fixed ``y`` is ``K[0, 0]``.

A tip row that vanishes (:func:`~stiffchain.mechanics.loading.live_rows`: a rigid chain
straight along that direction cannot move its tip there to first order, and no axial
spring lets it) has infinite stiffness: its row and column are left out of the solve, the
diagonal entry is ``inf`` (``null`` in JSON) and the compliance there is zero.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from stiffchain.errors import ConvergenceError
from stiffchain.linalg.bordered import bordered_solve, factor_tridiagonal, matrix_scale
from stiffchain.mechanics.loading import Potential, lagrangian_hessian, live_rows
from stiffchain.model.chain import Chain
from stiffchain.model.kinematics import tip_jacobian_theta
from stiffchain.results import CartesianStiffness

__all__ = [
    "COMPLIANCE_RCOND",
    "TipStiffness",
    "cartesian_stiffness",
    "coordinate_scales",
    "scaled_eigenvalues",
    "stiffness_matrix",
    "tangent_stiffness",
    "tip_matrices",
    "tip_stiffness",
]

FloatArray = NDArray[np.float64]
#: A stiffness (compliance) matrix whose eigenvalues, in the chain's own scale, fall below
#: this (rise above its reciprocal) is singular: ``H`` (the bordered matrix) is singular there.
COMPLIANCE_RCOND = 1e-12


def stiffness_matrix(
    d: FloatArray,
    e: FloatArray,
    rows: FloatArray,
    columns: int | None = None,
    *,
    corner: FloatArray | None = None,
) -> FloatArray:
    """``K = -[d nu / dp]`` of the bordered system ``[[T, R^T], [R, corner]]`` from one solve.

    Parameters
    ----------
    d, e : (n,), (n-1,)
        The Hessian of the Lagrangian.
    rows : (k, n)
        The prescribed coordinates' gradient rows (full row rank).
    columns : int, optional
        Only this column of ``K`` (a ``(k,)`` vector): one right-hand side.
    corner : (k, k), optional
        The corner block (the axial springs' ``-sum e e^T / a``); zero by default.

    Raises
    ------
    ConvergenceError
        If the bordered matrix is singular (the coordinates cannot be prescribed).
    """
    k = rows.shape[0]
    n = d.size
    block = np.zeros((k, k)) if corner is None else corner
    if columns is not None:
        rhs = np.zeros(k)
        rhs[columns] = 1.0
        _, dnu = bordered_solve(d, e, rows.T, rows, block, np.zeros(n), rhs)
        return np.asarray(-dnu, dtype=np.float64)
    _, dnu = bordered_solve(d, e, rows.T, rows, block, np.zeros((n, k)), np.eye(k))
    out = -0.5 * (dnu + dnu.T)
    return np.asarray(out, dtype=np.float64)


def _live(rows: FloatArray, corner: FloatArray, length: float) -> list[int]:
    """The tip rows that move to first order: a live row of ``J``, or an axial spring along it."""
    keep = set(live_rows(rows, length, tip_rows=min(2, rows.shape[0])))
    keep.update(i for i in range(rows.shape[0]) if corner[i, i] != 0.0)
    return sorted(keep)


def coordinate_scales(
    d: FloatArray,
    e: FloatArray,
    rows: FloatArray,
    corner: FloatArray,
    known: tuple[FloatArray, float] | None = None,
) -> FloatArray:
    """The compliance scale of each tip coordinate: ``|J_i|^2 / |H| + |C_a[i, i]|``.

    Compliances are compared in this scale (and stiffnesses in its reciprocal), so the
    singularity tests depend neither on units nor on how stiff one direction is.
    ``known``: ``(|J_i|^2, |H|)`` when the caller has them already (no pass over the links).
    """
    squares, size = (np.sum(rows**2, axis=1), matrix_scale(d, e)) if known is None else known
    return np.asarray(squares / size + np.abs(np.diag(corner)), dtype=np.float64)


def scaled_eigenvalues(matrix: FloatArray, scale: FloatArray) -> FloatArray:
    """Eigenvalues of ``S^{-1/2} matrix S^{-1/2}``, ``S = diag(scale)``: a compliance in its own scale."""
    root = 1.0 / np.sqrt(scale)
    return np.asarray(np.linalg.eigvalsh(matrix * np.outer(root, root)), dtype=np.float64)


def _compliance(
    d: FloatArray, e: FloatArray, rows: FloatArray, corner: FloatArray, live: list[int]
) -> FloatArray | None:
    """``C = J H^{-1} J^T - C_a`` (one tridiagonal factorisation), None where ``H`` is singular.

    Singular: ``H`` does not factor, or ``C`` has an eigenvalue above ``1 / COMPLIANCE_RCOND``
    in the coordinates' own scale (:func:`coordinate_scales`): a pole, not a number.  The rows and
    columns of coordinates that are not ``live`` (vanishing rows) are zero.
    """
    factor = factor_tridiagonal(d, e)
    if factor is None:
        return None
    out = np.zeros((rows.shape[0], rows.shape[0]))
    if not live:
        return out
    sub = np.ix_(live, live)
    part = rows[live] @ factor.solve(np.ascontiguousarray(rows[live].T)) - corner[sub]
    part = 0.5 * (part + part.T)
    if not np.all(np.isfinite(part)):
        return None
    scaled = scaled_eigenvalues(part, coordinate_scales(d, e, rows[live], corner[sub]))
    if float(np.max(np.abs(scaled))) * COMPLIANCE_RCOND > 1.0:
        return None
    out[sub] = part
    return out


def _stiffness(
    d: FloatArray,
    e: FloatArray,
    rows: FloatArray,
    corner: FloatArray,
    live: list[int],
    compliance: FloatArray | None,
    scales: FloatArray | None = None,
) -> FloatArray:
    """``K = -[d nu / dp]`` over the coordinates of ``rows``: ``inf`` on vanishing rows.

    Where the compliance exists ``K`` is its inverse (the block elimination of the bordered
    solve, backward stable in ``H``); where it does not (``H`` singular) the bordered system
    is solved as it is (:func:`stiffness_matrix`).  ``nan`` where the bordered matrix is
    singular: the coordinates are dependent (two rigid links cannot take three), or the
    held chain is at a bifurcation, where ``K`` has a pole (a compliance eigenvalue below
    ``COMPLIANCE_RCOND`` in its own scale).
    """
    size = rows.shape[0]
    out = np.zeros((size, size))
    for i in set(range(size)) - set(live):
        out[i, i] = np.inf
    if not live:
        return out
    sub = np.ix_(live, live)
    scale = coordinate_scales(d, e, rows[live], corner[sub]) if scales is None else scales[live]
    part = np.full((len(live), len(live)), np.nan)
    if compliance is not None:
        block = compliance[sub]
        if float(np.min(np.abs(scaled_eigenvalues(block, scale)))) > COMPLIANCE_RCOND:
            part = np.linalg.inv(block)
    else:
        try:
            part = stiffness_matrix(d, e, rows[live], corner=corner[sub])
        except ConvergenceError:
            pass
        else:
            if float(np.max(np.abs(scaled_eigenvalues(part, 1.0 / scale)))) * COMPLIANCE_RCOND > 1.0:
                part[:] = np.nan  # a pole: the solve's numbers are rounding
    out[sub] = 0.5 * (part + part.T)
    return out


def tip_matrices(
    d: FloatArray,
    e: FloatArray,
    rows: FloatArray,
    corner: FloatArray,
    length: float,
    compliance: FloatArray | None = None,
    known: tuple[list[int], FloatArray] | None = None,
) -> tuple[FloatArray, FloatArray | None]:
    """The stiffness and compliance over the coordinates of ``rows``: the one solve path.

    ``compliance`` may be given when it is already known (the position block of the 3x3),
    and ``known``, the live coordinates and :func:`coordinate_scales` of every row, when the
    caller has found them (the compiled path: no pass over the links here).
    """
    live, scales = (_live(rows, corner, length), None) if known is None else known
    if compliance is None:
        compliance = _compliance(d, e, rows, corner, live)
    return _stiffness(d, e, rows, corner, live, compliance, scales), compliance


def _principal(
    matrix: FloatArray, compliance: FloatArray | None, scale: float
) -> tuple[FloatArray, FloatArray]:
    """Eigenvalues (ascending) and unit eigenvectors (columns) of the 2x2 stiffness.

    Infinite diagonal entries (vanishing rows) are infinite eigenvalues along their axis.
    Where ``matrix`` is not a number (the held chain at a bifurcation) they come from the
    compliance, ``1 / c`` (``inf`` where ``|c|`` is rounding: below ``COMPLIANCE_RCOND``
    times ``scale``, the largest compliance scale of the coordinates); both missing: ``nan``.
    """
    size = matrix.shape[0]
    finite = np.isfinite(np.diag(matrix))
    if not np.any(np.isnan(matrix)):
        values = np.full(size, np.inf)
        vectors = np.eye(size)
        idx = np.flatnonzero(finite)
        if idx.size:
            w, v = np.linalg.eigh(matrix[np.ix_(idx, idx)])
            values[: idx.size] = w
            vectors = np.zeros((size, size))
            vectors[np.ix_(idx, np.arange(idx.size))] = v
            rest = np.flatnonzero(~finite)
            vectors[rest, idx.size + np.arange(rest.size)] = 1.0
        return _oriented(values, vectors)
    if compliance is not None:
        c, v = np.linalg.eigh(compliance)
        rigid = np.abs(c) <= COMPLIANCE_RCOND * scale
        values = np.where(rigid, np.inf, 1.0 / np.where(rigid, 1.0, c))
        order = np.argsort(values, kind="stable")
        return _oriented(values[order], v[:, order])
    return np.full(size, np.nan), np.full((size, size), np.nan)


def _oriented(values: FloatArray, vectors: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Eigenvectors with their largest component positive (a sign convention, for reproducible output)."""
    out = vectors.copy()
    for j in range(out.shape[1]):
        i = int(np.argmax(np.abs(out[:, j])))
        if out[i, j] < 0.0:
            out[:, j] = -out[:, j]
    return np.asarray(values, dtype=np.float64), np.asarray(out, dtype=np.float64)


def cartesian_stiffness(potential: Potential, theta: FloatArray, nu: FloatArray) -> CartesianStiffness:
    """The loaded Cartesian stiffness of the tip at the equilibrium ``(theta, nu)``, O(n).

    The Hessian is the potential's (its loads at this equilibrium, reactions included); the
    tip is prescribed in all its coordinates, so the result does not depend on the tip
    condition that held it.  ``matrix`` leaves the tip free to rotate (two position rows),
    ``matrix_3`` holds its angle too (three rows; it needs three independent rows, so for
    a rigid chain of one or two links it is ``nan`` while ``compliance_3`` exists).
    ``elastic`` is the same over the joint (and axial) springs alone at the same pose
    (angles and extensions): the load terms of ``H`` and of ``J`` removed.

    Examples
    --------
    A single link of length 1 on a spring k = 2, unloaded: stiffness ``k / L^2`` across
    it, infinite along it.

    >>> from stiffchain.mechanics.loading import LoadCase
    >>> pot = Potential(Chain([1.0], [2.0], [0.0], "free"), LoadCase("free"))
    >>> out = cartesian_stiffness(pot, np.array([0.0]), np.zeros(0))
    >>> out.matrix.tolist(), out.principal_stiffness.tolist()
    ([[inf, 0.0], [0.0, 2.0]], [2.0, inf])
    """
    chain = potential.chain
    length = float(np.max(chain.link_lengths))
    d, e = potential.hessian(theta, nu)
    rows = potential.tip_rows(theta, nu, orientation=True)
    corner = potential.tip_corner(theta, orientation=True)
    matrix_3, compliance_3 = tip_matrices(d, e, rows, corner, length)
    if compliance_3 is None:  # H singular; the position block alone may still have a compliance
        matrix, compliance = tip_matrices(d, e, rows[:2], corner[:2, :2], length)
    else:
        compliance = np.ascontiguousarray(compliance_3[:2, :2])
        matrix, _ = tip_matrices(d, e, rows[:2], corner[:2, :2], length, compliance)
    # the springs alone at the same pose: no load terms in H, J = (L + s) e' per link
    d0, e0 = lagrangian_hessian(chain, theta, np.zeros(2))
    rows0 = tip_jacobian_theta(chain.link_lengths + potential.extensions(theta, nu), theta)
    elastic, _ = tip_matrices(d0, e0, rows0, corner[:2, :2], length)
    with np.errstate(invalid="ignore"):
        geometric = matrix - elastic  # nan where both are infinite (the split is undefined there)
    values, vectors = _principal(
        matrix, compliance, float(np.max(coordinate_scales(d, e, rows[:2], corner[:2, :2])))
    )
    return CartesianStiffness(
        matrix=matrix,
        matrix_3=matrix_3,
        compliance=compliance,
        compliance_3=compliance_3,
        elastic=elastic,
        geometric=geometric,
        principal_stiffness=values,
        principal_directions=vectors,
    )


@dataclass(frozen=True, eq=False)
class TipStiffness:
    """The loaded Cartesian stiffness of the tip at one equilibrium (the older, smaller view).

    Attributes
    ----------
    matrix : (2, 2) or (3, 3)
        ``d(tip force)/d(tip position)`` (and the moment/orientation with ``orientation``):
        :attr:`CartesianStiffness.matrix` or ``matrix_3``.  ``inf`` on the diagonal of a
        direction the chain cannot move its tip in.
    compliance : (2, 2) or (3, 3) or None
        ``matrix^{-1} = J H^{-1} J^T``; None where ``matrix`` is singular or infinite.
    """

    matrix: FloatArray
    compliance: FloatArray | None


def tip_stiffness(
    potential: Potential, theta: FloatArray, nu: FloatArray, *, orientation: bool = False
) -> TipStiffness:
    """The tip stiffness matrix of the equilibrium ``(theta, nu)`` of ``potential``.

    :func:`cartesian_stiffness` reduced to one matrix and its inverse.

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
    rows = potential.tip_rows(theta, nu, orientation=orientation)
    corner = potential.tip_corner(theta, orientation=orientation)
    out, compliance = tip_matrices(d, e, rows, corner, float(np.max(potential.chain.link_lengths)))
    if not np.all(np.isfinite(out)):
        compliance = None
    return TipStiffness(out, compliance)


def tangent_stiffness(chain: Chain, theta: FloatArray, force: FloatArray) -> float:
    """``d f_x / d x`` at fixed ``y`` of the equilibrium ``(theta, force)``: ``K[0, 0]``.

    ``force`` is the total tip force on a chain of rigid links.  Positive when the chain
    resists shortening; ``inf`` when ``dx/dtheta = 0`` (a straight chain has no first-order
    shortening); ``nan`` when the bordered matrix is singular.
    """
    lengths = chain.link_lengths
    d, e = lagrangian_hessian(chain, theta, force)
    matrix, _ = tip_matrices(
        d, e, tip_jacobian_theta(lengths, theta), np.zeros((2, 2)), float(np.max(lengths))
    )
    return float(matrix[0, 0])
