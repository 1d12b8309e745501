"""The continuation problem: a one-parameter family of equations and the roller chain's instance.

:class:`ContinuationProblem` is the typed contract a path follower needs (residual,
parameter derivative, bordered linear solve); :class:`RollerProblem` states it for a chain
whose tip slides on the line ``y = y_line``, with unknowns ``u = (theta, nu)`` and
parameter ``lam = fx``, and solves each bordered system in O(n).  Kept apart from the
tracer so the equations can be read (and tested) without the stepping machinery.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from stiffchain.linalg.bordered import bordered_solve
from stiffchain.mechanics.equilibrium import equilibrium_residual
from stiffchain.mechanics.loading import lagrangian_hessian
from stiffchain.mechanics.newton import BorderedMatrix
from stiffchain.model.chain import Chain

__all__ = ["ContinuationProblem", "CorrectorSystem", "RollerProblem"]

FloatArray = NDArray[np.float64]


class ContinuationProblem(Protocol):
    """A one-parameter family ``R(u, lam) = 0`` with ``size`` equations in ``size`` unknowns ``u``."""

    @property
    def size(self) -> int:
        """Number of unknowns ``u`` (and of equations)."""
        ...

    def residual(self, u: FloatArray, lam: float) -> FloatArray:
        """``R(u, lam) : (size,)``."""
        ...

    def residual_norm(self, u: FloatArray, lam: float, r: FloatArray | None = None) -> float:
        """Scaled norm of ``R`` (given as ``r`` when already computed) used for convergence."""
        ...

    def parameter_derivative(self, u: FloatArray, lam: float) -> FloatArray:
        """``dR/dlam : (size,)``."""
        ...

    def solve(
        self,
        u: FloatArray,
        lam: float,
        row_u: FloatArray,
        row_lam: float,
        rhs: FloatArray,
        rhs_last: float,
        *,
        check: bool = True,
    ) -> tuple[FloatArray, float]:
        """Solve ``[[R_u, R_lam], [row_u^T, row_lam]] [du; dlam] = [rhs; rhs_last]``.

        ``check=False`` may skip the residual check of the linear solve (Newton steps).
        """
        ...


@dataclass(frozen=True)
class RollerProblem:
    """Equilibria with the tip on the line ``y = y_line``; ``u = (theta, nu)``, ``lam = fx``.

    ``R = (D^T K (D theta - q0) - J_theta^T (fx, -nu), y(theta) - y_line)``.
    """

    chain: Chain
    y_line: float

    @property
    def size(self) -> int:
        return self.chain.n + 1

    def force(self, u: FloatArray, lam: float) -> FloatArray:
        return np.array([lam, -u[-1]])

    def residual(self, u: FloatArray, lam: float) -> FloatArray:
        theta = u[:-1]
        out = np.empty(u.size)
        out[:-1] = equilibrium_residual(self.chain, theta, self.force(u, lam))
        out[-1] = float(np.dot(self.chain.link_lengths, np.sin(theta))) - self.y_line
        return out

    def residual_norm(self, u: FloatArray, lam: float, r: FloatArray | None = None) -> float:
        """The largest joint torque imbalance, each relative to that joint's own torques.

        ``r`` is in link angles; the imbalance at joint ``i`` is its tail sum
        ``sum_{j >= i} r_j``.  Joint ``i`` is measured against the moment of the tip
        force about it (``|F| sum_{j >= i} L_j``), its spring torque at the size of its
        angles (``k_i (|theta_i| + |theta_{i-1}| + |q0_i|)``, the rounding of the spring
        term) and the spring torques the tail sum adds up: a soft joint is not judged by
        the stiffest one.  The roller row is relative to the total length.
        """
        if r is None:
            r = self.residual(u, lam)
        chain = self.chain
        theta = u[:-1]
        imbalance = np.abs(np.cumsum(r[-2::-1])[::-1])
        arm = np.cumsum(chain.link_lengths[::-1])[::-1]
        angles = np.abs(theta) + np.abs(chain.initial_angles)
        angles[1:] += np.abs(theta[:-1])
        springs = np.abs(chain.joint_stiffness * (np.diff(theta, prepend=0.0) - chain.initial_angles))
        # the tail sum carries the rounding of the spring torques it adds up (a passive joint at no load)
        scale = (
            float(np.hypot(lam, u[-1])) * arm
            + chain.joint_stiffness * angles
            + np.cumsum(springs[::-1])[::-1]
        )
        ratio = np.divide(imbalance, scale, out=np.where(imbalance > 0, np.inf, 0.0), where=scale > 0)
        return max(float(ratio.max()), abs(float(r[-1])) / chain.total_length)

    def parameter_derivative(self, u: FloatArray, lam: float) -> FloatArray:
        theta = u[:-1]
        return np.append(self.chain.link_lengths * np.sin(theta), 0.0)

    def solve(
        self,
        u: FloatArray,
        lam: float,
        row_u: FloatArray,
        row_lam: float,
        rhs: FloatArray,
        rhs_last: float,
        *,
        check: bool = True,
    ) -> tuple[FloatArray, float]:
        m = self.bordered(u, lam, row_u, row_lam)
        last = np.array([rhs[-1], rhs_last])
        x, z = bordered_solve(m.d, m.e, m.c, m.r, m.corner, rhs[:-1], last, check=check)
        return np.append(x, z[0]), float(z[1])

    def bordered(self, u: FloatArray, lam: float, row_u: FloatArray, row_lam: float) -> BorderedMatrix:
        """``[[R_u, R_lam], [row_u^T, row_lam]]`` as a bordered tridiagonal matrix, built once here.

        The Hessian of the Lagrangian, bordered by the roller row ``dy/dtheta`` and the
        parameter column ``dR/dfx``; the last row is ``(row_u, row_lam)``.
        """
        theta = u[:-1]
        lengths = self.chain.link_lengths
        d, e = lagrangian_hessian(self.chain, theta, self.force(u, lam))
        jy = lengths * np.cos(theta)
        c = np.column_stack([jy, lengths * np.sin(theta)])
        r = np.vstack([jy, row_u[:-1]])
        corner = np.array([[0.0, 0.0], [row_u[-1], row_lam]])
        return BorderedMatrix(d, e, c, r, corner)


@dataclass(frozen=True, eq=False)
class CorrectorSystem:
    """A path corrector's equations as a :class:`~stiffchain.mechanics.newton.BorderedSystem`.

    The roller chain's ``R(u, lam) = 0`` plus one scalar equation ``extra(u, lam) = 0`` (the
    tracer's plane, or a control value), solved for ``theta`` and the border unknowns
    ``z = (nu, lam)`` by :func:`stiffchain.mechanics.newton.newton`.  ``row`` is the gradient
    of ``extra`` in ``(u, lam)``.  The norm is the larger of
    :meth:`RollerProblem.residual_norm` and ``|extra| / extra_scale``.
    """

    problem: RollerProblem
    extra: Callable[[FloatArray, float], float]
    row: Callable[[FloatArray, float], tuple[FloatArray, float]]
    extra_scale: float = 1.0

    @property
    def link_lengths(self) -> FloatArray:
        return self.problem.chain.link_lengths

    def residual(self, theta: FloatArray, z: FloatArray) -> tuple[FloatArray, FloatArray]:
        u, lam = np.append(theta, z[0]), float(z[1])
        r = self.problem.residual(u, lam)
        return r[:-1], np.array([r[-1], self.extra(u, lam)])

    def jacobian(self, theta: FloatArray, z: FloatArray) -> BorderedMatrix:
        u, lam = np.append(theta, z[0]), float(z[1])
        return self.problem.bordered(u, lam, *self.row(u, lam))

    def norm(self, theta: FloatArray, z: FloatArray) -> float:
        u, lam = np.append(theta, z[0]), float(z[1])
        return max(self.problem.residual_norm(u, lam), abs(self.extra(u, lam)) / self.extra_scale)
