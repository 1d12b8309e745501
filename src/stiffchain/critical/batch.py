"""Critical forces and lowest modes of many straight chains with the same number of links at once.

A tolerance study evaluates the same chain thousands of times with perturbed lengths and
stiffnesses.  One :func:`~stiffchain.critical.buckling` call per chain spends most of its time in
Python; here the whole batch is one stacked symmetric eigensolve.  Every row is the symmetric
flexibility form of the straight chain's buckling problem (:mod:`stiffchain.linalg.flexibility`)

.. math::  H = R^T C^T M C R, \\qquad (C^T M C)_{ij} = \\sum_{l \\ge \\max(i, j)} L_l,

formed densely for all rows, with the eigen-forces ``P = 1 / mu`` from its largest eigenvalues
``mu`` (``numpy.linalg.eigvalsh`` / ``eigh`` over the stack).  The largest eigenvalue of a
symmetric positive semi-definite matrix carries a relative error of a few ``eps`` whatever the
spread of the entries, so the critical force is accurate to rounding for any finite chain; the
higher modes lose ``eps * mu_max / mu`` (flagged above the residual limit of ``buckling``).

Rows are checked one by one: a row that :class:`~stiffchain.Chain` would refuse as a mechanism
(a passive joint under a free tip, two passive joints under a roller) gets ``nan`` forces and
``Status.UNCERTAIN`` in :attr:`BatchBuckling.row_status`, so one bad sample does not stop a sweep.
A roller row with one passive joint is solved in the reduced coordinates of that joint.  The
other roller rows are projected onto the constraint's plane; a row with a joint so much softer
than the others that the projection would cost digits (a-priori bound above
:data:`PROJECTION_BOUND`) is solved again with that joint eliminated, in a standard form that
tends to the passive one.

:func:`batch_equilibria` solves many chains with their tips held at given points (displacement
control: a roller chain at a given shortening) by one stacked Newton iteration on the dense
bordered system, and returns the tip force, the stability index and the loaded tip stiffness
matrix of every row: the tolerance study of a stiffness matrix or of a force-deflection curve.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stiffchain.critical.modes import RESIDUAL_LIMIT
from stiffchain.errors import InputError
from stiffchain.results import Outcome, Status

__all__ = ["BatchBuckling", "BatchEquilibria", "batch_buckling", "batch_critical_forces", "batch_equilibria"]

FloatArray = NDArray[np.float64]
REPEATED_GAP = 1e-8  # relative gap of two eigen-forces below which a row's mode is not unique
TIPS = ("roller", "free")
PROJECTION_BOUND = 1e-13  # a-priori relative error of the projected form above which a row is redone
BLOCK = 2048  # rows solved together: their (rows, n, n) working arrays stay in the cache


@dataclass(frozen=True, eq=False)
class BatchBuckling(Outcome):
    """Eigen-forces and modes of a batch of straight chains.

    Attributes
    ----------
    forces : (batch, modes)
        The lowest eigen-forces of every row, ascending; ``forces[:, 0]`` the critical forces.
    joint_angles : (batch, modes, n) or None
        Mode shapes in relative joint angles (unit norm, first clear entry positive, as
        :attr:`~stiffchain.critical.BucklingMode.joint_angles`); None unless asked for.
    row_status : (batch,) of int
        ``Status`` of each row: 0 resolved; 1 when the row is a mechanism (forces ``nan``), a
        mode above the residual limit, or (with modes asked for) a repeated eigen-force.
    status, message
        ``SUCCESS`` when every row is; otherwise ``UNCERTAIN`` and how many rows are not.
    """

    forces: FloatArray
    joint_angles: FloatArray | None
    row_status: NDArray[np.int8]
    status: Status = Status.SUCCESS
    message: str = "every row resolved"

    @property
    def critical_forces(self) -> FloatArray:
        """The smallest eigen-force of every row ``(batch,)``."""
        return self.forces[:, 0]

    def __repr__(self) -> str:
        """One line: the batch size, the modes, the range of critical forces, the status."""
        crit = self.critical_forces
        shown = f"{np.nanmin(crit):.6g}..{np.nanmax(crit):.6g}" if np.isfinite(crit).any() else "none"
        return (
            f"BatchBuckling(batch={self.forces.shape[0]}, modes={self.forces.shape[1]}, "
            f"critical_forces={shown}, status={int(self.status)}, message={self.message!r})"
        )


def _as_batch(name: str, value: ArrayLike, positive: bool) -> FloatArray:
    array = np.asarray(value, dtype=float)
    if array.ndim == 1:
        array = array[None, :]
    if array.ndim != 2 or array.shape[1] < 1:
        raise InputError(name, array.shape, "must have shape (batch, n)")
    if not np.isfinite(array).all():
        row = int(np.argmax(~np.isfinite(array).all(axis=1)))
        raise InputError(name, array[row].tolist(), f"row {row} is not finite")
    bad = array <= 0 if positive else array < 0
    if bad.any():
        row = int(np.argmax(bad.any(axis=1)))
        why = "positive" if positive else "zero or positive"
        raise InputError(name, array[row].tolist(), f"row {row}: every entry must be {why}")
    return array


def batch_buckling(
    link_lengths: ArrayLike,
    joint_stiffness: ArrayLike,
    *,
    tip: str = "roller",
    modes: int = 1,
    vectors: bool = False,
) -> BatchBuckling:
    """The ``modes`` lowest eigen-forces (and shapes) of every row of a batch of straight chains.

    Parameters
    ----------
    link_lengths, joint_stiffness
        ``(batch, n)`` (or ``(n,)`` for one chain); lengths positive, stiffnesses ``>= 0``.
    tip
        ``"roller"`` or ``"free"``, for every row.
    modes
        How many of the lowest eigen-forces to return (at most ``n - 1`` under a roller, ``n`` free).
    vectors
        Also return the mode shapes (``eigh`` instead of ``eigvalsh``: about twice the time).

    Examples
    --------
    The paper's four-link chain and the same chain with every spring twice as stiff:

    >>> result = batch_buckling([[1.0] * 4, [1.0] * 4], [[1.0] * 4, [2.0] * 4], modes=2)
    >>> np.round(result.forces, 4).tolist()
    [[0.924, 2.3057], [1.8481, 4.6113]]
    """
    lengths = _as_batch("link_lengths", link_lengths, positive=True)
    stiffness = _as_batch("joint_stiffness", joint_stiffness, positive=False)
    if lengths.shape != stiffness.shape:
        raise InputError(
            "joint_stiffness", stiffness.shape, f"must have the shape of link_lengths {lengths.shape}"
        )
    if tip not in TIPS:
        raise InputError("tip", tip, f"must be one of {', '.join(TIPS)}")
    batch, n = lengths.shape
    total = n - 1 if tip == "roller" else n
    if isinstance(modes, bool) or not isinstance(modes, (int, np.integer)) or not 1 <= modes <= total:
        raise InputError("modes", modes, f"must be a whole number from 1 to {total} for {n}-link chains")
    modes = int(modes)
    forces = np.full((batch, modes), np.nan)
    shapes = np.full((batch, modes, n), np.nan) if vectors else None
    row_status = np.zeros(batch, dtype=np.int8)
    # the problem is homogeneous: each row in units of its stiffest joint and its mean link
    k_ref = stiffness.max(axis=1)
    l_ref = lengths.mean(axis=1)
    passive = stiffness == 0
    count = passive.sum(axis=1)
    mechanism = (count > 0) if tip == "free" else (count > 1) | (k_ref == 0)
    if tip == "roller" and n < 2:
        mechanism[:] = True
    row_status[mechanism] = Status.UNCERTAIN
    groups: list[tuple[NDArray[np.intp], int | None]] = [(np.flatnonzero(~mechanism & (count == 0)), None)]
    if tip == "roller":
        first = np.argmax(passive, axis=1)
        for joint in range(n):
            groups.append((np.flatnonzero(~mechanism & (count == 1) & (first == joint)), joint))
    blocks = [(rows[i : i + BLOCK], p) for rows, p in groups for i in range(0, rows.size, BLOCK)]
    redo: list[NDArray[np.intp]] = []
    for rows, p in blocks:
        scaled_l = lengths[rows] / l_ref[rows, None]
        scaled_k = stiffness[rows] / k_ref[rows, None]
        h, to_angles = _flexibility_stack(scaled_l, scaled_k, tip, p)
        _solve_block(h, to_angles, rows, modes, vectors, forces, shapes, row_status, k_ref / l_ref)
        if tip == "roller" and p is None:
            # the projection onto the roller's plane subtracts entries of the size of the whole
            # G = D A D: a joint far softer than the others makes them much larger than H's top
            trace = np.sum(_suffix(scaled_l) / scaled_k, axis=1)
            with np.errstate(divide="ignore", invalid="ignore"):
                bound = np.finfo(float).eps * trace * (forces[rows, 0] * l_ref[rows] / k_ref[rows])
            redo.append(rows[~(bound <= PROJECTION_BOUND)])
    rows = np.concatenate(redo) if redo else np.zeros(0, dtype=np.intp)
    if rows.size:  # those rows again with the softest-dominated joint eliminated instead
        scaled_l = lengths[rows] / l_ref[rows, None]
        scaled_k = stiffness[rows] / k_ref[rows, None]
        eliminated = np.argmax(_suffix(scaled_l) ** 2 / scaled_k, axis=1)
        for joint in np.unique(eliminated):
            part = eliminated == joint
            h, to_angles = _eliminated_stack(scaled_l[part], scaled_k[part], int(joint))
            row_status[rows[part]] = 0
            _solve_block(h, to_angles, rows[part], modes, vectors, forces, shapes, row_status, k_ref / l_ref)
    bad = int(np.count_nonzero(row_status))
    if bad:
        return BatchBuckling(
            forces,
            shapes,
            row_status,
            Status.UNCERTAIN,
            f"{bad} of {batch} rows not resolved (a mechanism, a repeated eigen-force or a mode "
            "beyond the rounding floor): see row_status",
        )
    return BatchBuckling(forces, shapes, row_status)


def _solve_block(
    h: FloatArray,
    to_angles: Callable[[FloatArray], FloatArray],
    rows: NDArray[np.intp],
    modes: int,
    vectors: bool,
    forces: FloatArray,
    shapes: FloatArray | None,
    row_status: NDArray[np.int8],
    unit: FloatArray,
) -> None:
    """Eigen-forces (and shapes) of the stack ``h`` into ``forces[rows]``; unresolved rows flagged."""
    if vectors:
        values, basis = np.linalg.eigh(h)
    else:
        values, basis = np.linalg.eigvalsh(h), None
    top = values[:, ::-1][:, :modes]  # largest mu first = lowest force first
    with np.errstate(divide="ignore", invalid="ignore"):
        found = np.where(top > 0, 1.0 / top, np.nan) * unit[rows][:, None]
        floor = np.finfo(float).eps * top[:, :1] / top  # rounding floor of the higher modes
    forces[rows] = found
    unresolved = ~np.isfinite(found).all(axis=1) | ~(floor <= RESIDUAL_LIMIT).all(axis=1)
    if vectors:
        assert basis is not None and shapes is not None
        z = basis[:, :, ::-1][:, :, :modes]  # (rows, dim, modes)
        q = np.swapaxes(to_angles(z), 1, 2)  # (rows, modes, n)
        shapes[rows] = _normalised(q)
        following = values[:, ::-1][:, 1 : modes + 1]
        gap = np.abs(top[:, : following.shape[1]] - following)
        repeated = (gap <= REPEATED_GAP * np.abs(top[:, : following.shape[1]])).any(axis=1)
        unresolved |= repeated
    row_status[rows[unresolved]] = Status.UNCERTAIN


def batch_critical_forces(
    link_lengths: ArrayLike, joint_stiffness: ArrayLike, *, tip: str = "roller"
) -> tuple[FloatArray, NDArray[np.int8]]:
    """Critical forces ``(batch,)`` and the row status of a batch of straight chains.

    >>> forces, status = batch_critical_forces([[1.0, 1.0, 1.0]], [[0.0, 1.0, 1.0]])
    >>> round(float(forces[0]), 12), int(status[0])
    (1.0, 0)
    """
    result = batch_buckling(link_lengths, joint_stiffness, tip=tip, modes=1)
    return result.forces[:, 0], result.row_status


def _suffix(values: FloatArray) -> FloatArray:
    """``out[:, i] = sum_{j >= i} values[:, j]``."""
    return np.cumsum(values[:, ::-1], axis=1)[:, ::-1]


def _flexibility_stack(
    lengths: FloatArray, stiffness: FloatArray, tip: str, passive: int | None
) -> tuple[FloatArray, Callable[[FloatArray], FloatArray]]:
    """The dense ``H`` of every row and the map from its coordinates ``z`` to joint angles ``q``.

    ``passive`` is the index of the one passive joint of every row (roller only), or None.
    """
    b, n = lengths.shape
    s0 = _suffix(lengths)  # (b, n), decreasing along each row
    a = np.minimum(s0[:, :, None], s0[:, None, :])  # (b, n, n): C^T M C, entry s0[max(i, j)]
    if passive is None:
        d = 1.0 / np.sqrt(stiffness)
        g = a
        g *= d[:, :, None]
        g *= d[:, None, :]
        if tip == "free":
            return g, lambda z: d[:, :, None] * z
        # the constraint's unit normal c (scaled coordinates) reflected onto e_1 by the Householder
        # Q = I - beta v v^T; the rows and columns 2..n of Q G Q are H on the constraint's plane
        c = d * s0
        c /= np.linalg.norm(c, axis=1, keepdims=True)
        v = c.copy()
        v[:, 0] += 1.0  # c[:, 0] > 0: the base joint carries the whole length
        beta = 2.0 / np.einsum("bi,bi->b", v, v)
        pv = beta[:, None] * (g @ v[:, :, None])[:, :, 0]
        pv -= (0.5 * beta * np.einsum("bi,bi->b", v, pv))[:, None] * v
        outer = v[:, 1:, None] * pv[:, None, 1:]
        h = g[:, 1:, 1:]
        h -= outer
        h -= np.swapaxes(outer, 1, 2)

        def to_angles(y: FloatArray) -> FloatArray:
            z = np.concatenate([np.zeros((b, 1, y.shape[2])), y], axis=1)
            z -= (beta[:, None] * np.einsum("bi,bim->bm", v, z))[:, None, :] * v[:, :, None]
            return np.asarray(d[:, :, None] * z)

        return h, to_angles
    keep = np.delete(np.arange(n), passive)
    d = 1.0 / np.sqrt(stiffness[:, keep])  # (b, n-1)
    weights = s0[:, keep] / s0[:, passive : passive + 1]
    r = np.zeros((b, n, n - 1))
    r[:, keep, np.arange(n - 1)] = d
    r[:, passive, :] = -weights * d
    h = np.swapaxes(r, 1, 2) @ a @ r
    return h, lambda z: r @ z


def _eliminated_stack(
    lengths: FloatArray, stiffness: FloatArray, joint: int
) -> tuple[FloatArray, Callable[[FloatArray], FloatArray]]:
    """Roller rows with the constraint solved for ``q_joint``: a well-conditioned standard form.

    ``q = R y`` (``q_joint = -w . y``) turns the problem into ``B y = mu K_r y`` with
    ``B = R^T C^T M C R`` and ``K_r = diag(k_rest) + k_joint w w^T``; with ``K_r = L L^T`` the
    symmetric ``L^-1 B L^-T`` has the same eigenvalues.  It tends to the passive-joint form as
    ``k_joint -> 0``, where the projection loses digits.
    """
    b, n = lengths.shape
    s0 = _suffix(lengths)
    a = np.minimum(s0[:, :, None], s0[:, None, :])
    keep = np.delete(np.arange(n), joint)
    weights = s0[:, keep] / s0[:, joint : joint + 1]
    r = np.zeros((b, n, n - 1))
    r[:, keep, np.arange(n - 1)] = 1.0
    r[:, joint, :] = -weights
    reduced = np.swapaxes(r, 1, 2) @ a @ r
    k_rest = np.zeros((b, n - 1, n - 1))
    k_rest[:, np.arange(n - 1), np.arange(n - 1)] = stiffness[:, keep]
    k_rest += stiffness[:, joint, None, None] * weights[:, :, None] * weights[:, None, :]
    factor = np.linalg.cholesky(k_rest)
    half = np.linalg.solve(factor, reduced)  # L^-1 B
    h = np.linalg.solve(factor, np.swapaxes(half, 1, 2))  # L^-1 B^T L^-T = L^-1 B L^-T

    def to_angles(z: FloatArray) -> FloatArray:
        return np.asarray(r @ np.linalg.solve(np.swapaxes(factor, 1, 2), z))

    return np.asarray(0.5 * (h + np.swapaxes(h, 1, 2))), to_angles


def _normalised(q: FloatArray) -> FloatArray:
    """Unit rows with their first clearly non-zero entry positive (the sign rule of ``buckling``)."""
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    q = q / np.where(norm > 0, norm, 1.0)
    big = np.abs(q) > 1e-8 * np.max(np.abs(q), axis=-1, keepdims=True)
    first = np.argmax(big, axis=-1)
    sign = np.sign(np.take_along_axis(q, first[..., None], axis=-1))
    return np.asarray(q * np.where(sign == 0, 1.0, sign), dtype=float)


# --- batched equilibria with the tip held at a point ------------------------------------------

NEWTON_ITERATIONS = 30
NEWTON_TOLERANCE = 1e-12  # on the angle step (rad) and the tip error relative to the total length
MAX_ANGLE_STEP = 0.2  # rad: a longer Newton step is shortened to this (no jump to another branch)


@dataclass(frozen=True, eq=False)
class BatchEquilibria(Outcome):
    """Equilibria of a batch of chains whose tips are held at given points.

    Attributes
    ----------
    joint_angles, link_angles : (batch, n)
        Relative ``q`` and absolute ``theta = cumsum(q)``.
    tip_force : (batch, 2)
        The force applied to the tip (the reaction of the hold), base frame; ``-tip_force[:, 0]``
        is the axial load of a roller chain under displacement control.
    index : (batch,)
        Stability index: negative eigenvalues of the Hessian on the tangent space of the held
        tip (0 = stable; -1 where the row did not converge).
    stiffness : (batch, 2, 2)
        ``d(tip force)/d(tip position)`` at the equilibrium: the loaded tip stiffness matrix (the
        ``matrix`` of :class:`~stiffchain.results.CartesianStiffness`).
    residual : (batch,)
        ``||grad E - J^T f||_inf`` relative to ``max k`` of the row.
    row_status : (batch,)
        0 where Newton converged; 1 where it did not (no equilibrium near the start, an
        unreachable point, a singular bordered matrix).
    """

    joint_angles: FloatArray
    link_angles: FloatArray
    tip_force: FloatArray
    index: NDArray[np.int64]
    stiffness: FloatArray
    residual: FloatArray
    row_status: NDArray[np.int8]
    status: Status = Status.SUCCESS
    message: str = "every row converged"


def batch_equilibria(
    link_lengths: ArrayLike,
    joint_stiffness: ArrayLike,
    initial_angles: ArrayLike,
    tip_position: ArrayLike,
    start: ArrayLike,
    *,
    steps: int = 1,
) -> BatchEquilibria:
    """Equilibria of chains with their tips held at ``tip_position``, by Newton from ``start``.

    Parameters
    ----------
    link_lengths, joint_stiffness, initial_angles
        ``(batch, n)``; the strain energy is ``1/2 sum k_i (q_i - q0_i)^2``.
    tip_position
        ``(batch, 2)`` (or ``(2,)`` for all rows): where each tip is held.
    start
        ``(batch, n)`` joint angles to start Newton from (e.g. the nominal chain's equilibrium,
        for a tolerance study: the rows then land on the nearby equilibrium of the same branch).
    steps
        Bring each tip from where ``start`` puts it to ``tip_position`` in this many equal
        increments, each solved by Newton (steps of at most :data:`MAX_ANGLE_STEP` rad): more
        increments follow a branch from a start far from the target (the unloaded chain, say).

    Examples
    --------
    A two-link chain with a pinned base and a spring ``k`` between its links, its tip pushed
    to 0.9 of its length: the links fold to ``+-a`` with ``cos a = 0.9`` and the axial force
    is ``2 k a / sin a``:

    >>> solved = batch_equilibria([[1.0, 1.0]], [[0.0, 1.0]], [[0.0, 0.0]], [1.8, 0.0], [[0.3, -0.6]])
    >>> a = np.arccos(0.9)
    >>> force = -solved.tip_force[0, 0]
    >>> bool(solved.success), int(solved.index[0]), bool(np.isclose(force, 2 * a / np.sin(a)))
    (True, 0, True)
    """
    lengths = _as_batch("link_lengths", link_lengths, positive=True)
    stiffness = _as_batch("joint_stiffness", joint_stiffness, positive=False)
    rest = np.broadcast_to(np.asarray(initial_angles, dtype=float), lengths.shape)
    q = np.array(np.broadcast_to(np.asarray(start, dtype=float), lengths.shape))
    target = np.broadcast_to(np.asarray(tip_position, dtype=float), (lengths.shape[0], 2))
    if stiffness.shape != lengths.shape:
        raise InputError("joint_stiffness", stiffness.shape, f"must have the shape {lengths.shape}")
    if not (np.isfinite(rest).all() and np.isfinite(q).all() and np.isfinite(target).all()):
        raise InputError("tip_position", None, "initial angles, start and tip positions must be finite")
    batch, n = lengths.shape
    k_scale = np.maximum(stiffness.max(axis=1), np.finfo(float).tiny)
    total = lengths.sum(axis=1)
    diff = np.eye(n) - np.eye(n, k=-1)  # q = D theta
    elastic = np.einsum("ji,bj,jk->bik", diff, stiffness, diff)  # D^T K D
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise InputError("steps", steps, "must be a whole number >= 1")
    theta = np.cumsum(q, axis=1)
    force = np.zeros((batch, 2))
    origin = np.stack([np.sum(lengths * np.cos(theta), 1), np.sum(lengths * np.sin(theta), 1)], 1)
    converged = np.zeros(batch, dtype=bool)
    for increment in range(1, int(steps) + 1):
        goal = origin + (target - origin) * (increment / steps)
        for _ in range(NEWTON_ITERATIONS):
            kkt, residual = _bordered(lengths, stiffness, rest, elastic, theta, force, goal)
            with np.errstate(all="ignore"):
                step = _solve_rows(kkt, -residual)
            step = np.where(np.isfinite(step), step, 0.0)
            longest = np.abs(step[:, :n]).max(axis=1)
            step *= np.minimum(1.0, MAX_ANGLE_STEP / np.maximum(longest, np.finfo(float).tiny))[:, None]
            theta = theta + step[:, :n]
            force = force + step[:, n:] * k_scale[:, None] / total[:, None]  # the force in units of k / L
            small = longest <= NEWTON_TOLERANCE
            converged = small & (np.abs(residual[:, n:]).max(axis=1) <= NEWTON_TOLERANCE * total)
            if converged.all():
                break
    kkt, residual = _bordered(lengths, stiffness, rest, elastic, theta, force, target)
    gradient_error = np.abs(residual[:, :n]).max(axis=1) / k_scale
    converged &= np.isfinite(theta).all(axis=1) & (gradient_error <= 1e-9)
    # [[H, u J^T], [u J, 0]], congruent to [[H, J^T], [J, 0]]: its inertia counts the index
    symmetric = kkt.copy()
    symmetric[:, :n, n:] *= -1.0
    symmetric[:, n:, :n] *= (k_scale / total)[:, None, None]
    with np.errstate(all="ignore"):
        inertia = np.linalg.eigvalsh(np.where(np.isfinite(symmetric), symmetric, 0.0))
    index = np.where(converged, np.count_nonzero(inertia < 0, axis=1) - 2, -1).astype(np.int64)
    rhs = np.zeros((batch, n + 2, 2))
    rhs[:, n:, :] = np.eye(2)
    with np.errstate(all="ignore"):
        response = _solve_rows(kkt, rhs)
    tip_stiffness = response[:, n:, :] * (k_scale / total)[:, None, None]
    row_status = np.where(converged, 0, Status.UNCERTAIN).astype(np.int8)
    bad = int(np.count_nonzero(row_status))
    status, message = (Status.SUCCESS, "every row converged")
    if bad:
        status, message = Status.UNCERTAIN, f"{bad} of {batch} rows did not converge: see row_status"
    joint_angles = np.diff(theta, axis=1, prepend=0.0)
    return BatchEquilibria(
        joint_angles,
        theta,
        force,
        index,
        tip_stiffness,
        gradient_error,
        row_status,
        status,
        message,
    )


def _bordered(
    lengths: FloatArray,
    stiffness: FloatArray,
    rest: FloatArray,
    elastic: FloatArray,
    theta: FloatArray,
    force: FloatArray,
    target: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """The Newton matrix ``[[H, -J^T], [J, 0]]`` and residual ``[grad E - J^T f; tip - target]``.

    The force column is scaled by ``max k / total length`` so that the matrix is balanced; the
    caller scales the force step back.
    """
    batch, n = lengths.shape
    k_scale = np.maximum(stiffness.max(axis=1), np.finfo(float).tiny)
    unit = k_scale / lengths.sum(axis=1)
    cos, sin = np.cos(theta), np.sin(theta)
    q = np.diff(theta, axis=1, prepend=0.0)
    torque = stiffness * (q - rest)  # k (q - q0)
    grad = torque - np.concatenate([torque[:, 1:], np.zeros((batch, 1))], axis=1)  # D^T K (q - q0)
    jac = np.stack([-lengths * sin, lengths * cos], axis=1)  # (batch, 2, n)
    grad -= np.einsum("bi,bij->bj", force, jac)
    along = lengths * (force[:, :1] * cos + force[:, 1:] * sin)  # L_j f . e_j
    kkt = np.zeros((batch, n + 2, n + 2))
    kkt[:, :n, :n] = elastic
    kkt[:, np.arange(n), np.arange(n)] += along
    kkt[:, :n, n:] = -np.swapaxes(jac, 1, 2) * unit[:, None, None]
    kkt[:, n:, :n] = jac
    tip = np.stack([np.sum(lengths * cos, axis=1), np.sum(lengths * sin, axis=1)], axis=1)
    return kkt, np.concatenate([grad, tip - target], axis=1)


def _solve_rows(matrix: FloatArray, rhs: FloatArray) -> FloatArray:
    """A stacked solve that leaves ``nan`` in the rows whose matrix is singular."""
    vector = rhs.ndim == 2
    b = rhs[:, :, None] if vector else rhs
    try:
        solved = np.linalg.solve(matrix, b)
        return np.asarray(solved[:, :, 0] if vector else solved, dtype=float)
    except np.linalg.LinAlgError:
        pass  # some row is singular: solve row by row
    out = np.full(b.shape, np.nan)
    for row in range(matrix.shape[0]):
        try:
            out[row] = np.linalg.solve(matrix[row], b[row])
        except np.linalg.LinAlgError:
            continue
    return out[:, :, 0] if vector else out
