"""Forward kinematics of the chain in relative (``q``) and absolute (``theta``) joint angles.

``theta_j = q_1 + ... + q_j`` is the direction of link ``j``; the tip is
``p = sum_j L_j (cos theta_j, sin theta_j)`` (eq. 21 of the paper, written as a position
rather than a deflection).  In absolute angles ``dp/dtheta_j`` involves link ``j`` only,
which is what keeps every solver in this package O(n).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from stiffchain.model.chain import Chain

__all__ = [
    "absolute_angles",
    "joint_positions",
    "relative_angles",
    "tip_jacobian",
    "tip_jacobian_theta",
    "tip_position",
    "unloaded_tip",
    "wrap_angle",
]

FloatArray = NDArray[np.float64]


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
