"""Forward kinematics of the chain in relative (``q``) and absolute (``theta``) joint angles.

``theta_j = q_1 + ... + q_j`` is the direction of link ``j``; the tip is
``p = sum_j L_j (cos theta_j, sin theta_j)`` (eq. 21 of the paper, written as a position
rather than a deflection).  In absolute angles ``dp/dtheta_j`` involves link ``j`` only,
which is what keeps every solver in this package O(n).

Inverse kinematics, written once here: :func:`inverse_kinematics` closes a chain on a tip
point with the two-link formula (the paper's reduced coordinates, eq. 9-10, used by the
equilibrium search, the energy maps and the report), :func:`project_to_tip` moves any
configuration onto a tip point by minimum-norm Gauss-Newton steps; :func:`wrap_angle` is
the one angle wrap and :func:`joint_distance` the one distance between configurations.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from stiffchain.model.chain import Chain

__all__ = [
    "REACH_SLACK",
    "absolute_angles",
    "inverse_kinematics",
    "joint_distance",
    "joint_positions",
    "project_to_tip",
    "relative_angles",
    "tip_jacobian",
    "tip_jacobian_theta",
    "tip_position",
    "unloaded_tip",
    "wrap_angle",
]

FloatArray = NDArray[np.float64]

REACH_SLACK = 1e-12
"""Relative slack of the two-link reach test ``|cos q_n| <= 1``: a tip at full reach whose
position carries rounding is still reached (the cosine is clipped to 1)."""

PROJECT_ITERATIONS = 30
"""Gauss-Newton steps :func:`project_to_tip` takes at most."""
PROJECT_MAX_STEP = 0.5
"""Largest joint-angle change (rad, infinity norm) of one projection step."""
PROJECT_DONE = 1e-13
"""Tip gap (relative to the longest link) at which the projection stops early."""
PROJECT_ACCEPT = 1e-10
"""Tip gap (relative to the longest link) the projection must reach to succeed."""


def absolute_angles(q: ArrayLike) -> FloatArray:
    """Link directions ``theta : (n,)`` from relative joint angles ``q : (n,)``."""
    return np.cumsum(np.asarray(q, dtype=float))


def relative_angles(theta: ArrayLike) -> FloatArray:
    """Relative joint angles ``q : (n,)`` from link directions ``theta : (n,)``."""
    theta = np.asarray(theta, dtype=float)
    return np.diff(theta, prepend=0.0)


def joint_positions(link_lengths: ArrayLike, q: ArrayLike) -> FloatArray:
    """Positions ``(n + 1, 2)`` of the base, every joint and the tip.

    Examples
    --------
    >>> joint_positions([1.0, 1.0], [0.0, np.pi / 2]).round(12).tolist()
    [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]
    """
    lengths = np.asarray(link_lengths, dtype=float)
    theta = absolute_angles(q)
    points = np.zeros((lengths.size + 1, 2))
    points[1:, 0] = np.cumsum(lengths * np.cos(theta))
    points[1:, 1] = np.cumsum(lengths * np.sin(theta))
    return points


def tip_position(link_lengths: ArrayLike, q: ArrayLike) -> FloatArray:
    """Tip position ``(2,)`` for relative joint angles ``q``."""
    lengths = np.asarray(link_lengths, dtype=float)
    theta = absolute_angles(q)
    return np.array([np.dot(lengths, np.cos(theta)), np.dot(lengths, np.sin(theta))])


def tip_jacobian_theta(link_lengths: ArrayLike, theta: ArrayLike) -> FloatArray:
    """``dp/dtheta : (2, n)``; column ``j`` is ``L_j (-sin theta_j, cos theta_j)``."""
    lengths = np.asarray(link_lengths, dtype=float)
    theta = np.asarray(theta, dtype=float)
    return np.vstack([-lengths * np.sin(theta), lengths * np.cos(theta)])


def tip_jacobian(link_lengths: ArrayLike, q: ArrayLike) -> FloatArray:
    """``dp/dq : (2, n)`` (eq. 23 of the paper): reverse cumulative sums of ``dp/dtheta``."""
    jt = tip_jacobian_theta(link_lengths, absolute_angles(q))
    return np.cumsum(jt[:, ::-1], axis=1)[:, ::-1]


def unloaded_tip(chain: Chain) -> FloatArray:
    """The tip ``(x0, y0)`` of the unloaded chain."""
    return tip_position(chain.link_lengths, chain.initial_angles)


def wrap_angle(angle: ArrayLike, centre: ArrayLike = 0.0) -> FloatArray:
    """``angle`` moved by whole turns into ``[centre - pi, centre + pi)``.

    >>> float(wrap_angle(3 * np.pi / 2))
    -1.5707963267948966
    """
    c = np.asarray(centre, dtype=float)
    return np.asarray(c + (np.asarray(angle, dtype=float) - c + np.pi) % (2.0 * np.pi) - np.pi, dtype=float)


def inverse_kinematics(
    link_lengths: ArrayLike,
    head: ArrayLike,
    target: ArrayLike,
    elbow: ArrayLike = 1,
    initial_angles: ArrayLike | None = None,
) -> FloatArray:
    """Relative joint angles ``(..., n)`` that put the tip at ``target``, given the first ``n - 2``.

    The last two links close the chain by the two-link formula: with ``d`` the vector from
    joint ``n - 1`` to the target and ``a, b`` the last two lengths,
    ``cos q_n = (|d|^2 - a^2 - b^2) / (2 a b)`` and ``q_n = elbow * arccos(.)``.  Stacks of
    configurations are solved at once (the energy maps, the reduced-coordinate scan).

    Parameters
    ----------
    link_lengths : (n,)
    head : (..., n - 2)
        The first ``n - 2`` relative joint angles (empty last axis for two links).
    target : (2,) or (..., 2)
        The tip point, broadcast against ``head``.
    elbow : +1 or -1, or an array of them broadcast against ``head[..., 0]``
        Sign of ``q_n`` before wrapping (``+1``: ``q_n`` in ``[0, pi]``).
    initial_angles : (n,), optional
        If given, the two computed angles are wrapped into ``q0 +- pi`` (:func:`wrap_angle`).

    Returns
    -------
    (..., n)
        ``nan`` in every entry of a configuration whose tip the last two links cannot reach
        (beyond :data:`REACH_SLACK`).

    Examples
    --------
    >>> inverse_kinematics([1.0, 1.0], [], [1.0, 1.0]).round(12).tolist()
    [0.0, 1.570796326795]
    """
    lengths = np.asarray(link_lengths, dtype=float)
    n = lengths.size
    lead = np.asarray(head, dtype=float)
    theta = np.cumsum(lead, axis=-1)
    base = np.stack([np.cos(theta) @ lengths[: n - 2], np.sin(theta) @ lengths[: n - 2]], axis=-1)
    previous = theta[..., -1] if n > 2 else np.zeros(lead.shape[:-1])
    d = np.asarray(target, dtype=float) - base
    a, b = float(lengths[n - 2]), float(lengths[n - 1])
    c = (d[..., 0] ** 2 + d[..., 1] ** 2 - a * a - b * b) / (2.0 * a * b)
    reached = np.abs(c) <= 1.0 + REACH_SLACK
    last = np.asarray(elbow, dtype=float) * np.arccos(np.clip(c, -1.0, 1.0))
    link = np.arctan2(d[..., 1], d[..., 0]) - np.arctan2(b * np.sin(last), a + b * np.cos(last))
    second = link - previous
    if initial_angles is not None:
        q0 = np.asarray(initial_angles, dtype=float)
        second = wrap_angle(second, q0[n - 2])
        last = wrap_angle(last, q0[n - 1])
    shape = np.broadcast_shapes(lead.shape[:-1], np.shape(second), np.shape(last))
    q = np.concatenate(
        [
            np.broadcast_to(lead, (*shape, n - 2)),
            np.broadcast_to(second, shape)[..., None],
            np.broadcast_to(last, shape)[..., None],
        ],
        axis=-1,
    )
    return np.where(np.broadcast_to(reached, shape)[..., None], q, np.nan)


def project_to_tip(link_lengths: ArrayLike, q: ArrayLike, target: ArrayLike) -> FloatArray | None:
    """``q : (n,)`` moved onto ``p(q) = target`` by minimum-norm Gauss-Newton steps.

    Each step is the least-squares solution of ``J(q) dq = target - p(q)``, limited to
    :data:`PROJECT_MAX_STEP`; at most :data:`PROJECT_ITERATIONS` steps.

    Returns
    -------
    (n,) or None
        None if the tip does not come within :data:`PROJECT_ACCEPT` of the longest link.

    Examples
    --------
    >>> q = project_to_tip([1.0, 1.0], [0.1, 0.1], [1.5, 0.0])
    >>> bool(np.allclose(tip_position([1.0, 1.0], q), [1.5, 0.0]))
    True
    """
    lengths = np.asarray(link_lengths, dtype=float)
    point = np.asarray(target, dtype=float)
    angles: FloatArray = np.array(q, dtype=float)
    lscale = float(np.max(lengths))
    for _ in range(PROJECT_ITERATIONS):
        gap = tip_position(lengths, angles) - point
        if np.max(np.abs(gap)) < PROJECT_DONE * lscale:
            return angles
        step = np.linalg.lstsq(tip_jacobian(lengths, angles), -gap, rcond=None)[0]
        size = float(np.max(np.abs(step)))
        if size > PROJECT_MAX_STEP:
            step *= PROJECT_MAX_STEP / size
        angles = angles + step
    gap = tip_position(lengths, angles) - point
    return angles if np.max(np.abs(gap)) < PROJECT_ACCEPT * lscale else None


def joint_distance(chain: Chain, a: ArrayLike, b: ArrayLike) -> float:
    """Largest joint-angle difference between configurations ``a, b : (n,)`` (rad).

    A passive joint (``k_i = 0``) has no spring to count its turns, so its difference is
    taken modulo a whole turn (:func:`wrap_angle`); an elastic joint's is not (a spring
    wound once more is another state).
    """
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    d = np.where(chain.joint_stiffness == 0, wrap_angle(d), d)
    return float(np.max(np.abs(d)))
