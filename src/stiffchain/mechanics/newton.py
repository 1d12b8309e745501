"""The one Newton solver: damped Newton on a bordered (KKT) system, O(n) a step.

A :class:`BorderedSystem` is ``n`` angle unknowns ``theta`` and ``r`` border unknowns ``z``
(multipliers of the constraints, and for a path follower the load parameter) with the
equations ``g(theta, z) = 0`` (``n``) and ``h(theta, z) = 0`` (``r``) whose Jacobian is

.. math:: \\begin{bmatrix} T & C \\\\ R & \\text{corner} \\end{bmatrix},

``T`` symmetric tridiagonal.  Each step is one
:func:`stiffchain.linalg.bordered.bordered_solve`.  :class:`KKTSystem` is the equilibrium
of a :class:`~stiffchain.mechanics.loading.Potential` (``z = nu``: ``g`` the gradient of
the Lagrangian, ``h`` the constraints, ``C = B^T``, ``R = B``); a path follower adds its
own row and parameter (the tracer's plane) by writing a system of its own.

Step control (:class:`NewtonOptions`): the largest change of a link angle in a step is
limited, and a backtracking line search on the system's residual norm (for a
:class:`KKTSystem`: :meth:`Potential.residual_norm`) accepts a step that lowers it by a
sufficient fraction.  Newton stops *settled*: once the norm meets ``tol`` and the next
correction moves no link end by more than ``settled_step`` of the total length, that
correction is applied (the error after it is of its square) unless it raises the norm
above ``tol``.  A norm that meets ``tol`` but stalls (no step lowers it: rounding) also
counts as converged; one that stalls above ``tol`` does not, and so does a start that
meets ``tol`` where the Newton matrix is singular (a straight chain held at its full reach:
it is a solution, and no correction can be formed).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from stiffchain.errors import ConvergenceError, InputError
from stiffchain.linalg.bordered import bordered_solve
from stiffchain.mechanics.loading import Potential
from stiffchain.results import Outcome, Status

__all__ = ["BorderedMatrix", "BorderedSystem", "KKTSystem", "NewtonOptions", "NewtonResult", "newton"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class NewtonOptions:
    """Step control of :func:`newton`.

    Attributes
    ----------
    tol : float
        Residual norm (the system's own, dimensionless) accepted as converged.
    max_iter : int
        Newton steps at most.
    max_angle_step : float
        Largest change of a link angle in one step (rad); a longer step is scaled down.
    line_search : bool
        Backtrack (halve the step) until the norm falls by ``sufficient_decrease`` times
        the step fraction; ``False`` takes every (limited) step as it is.
    backtracks : int
        Halvings tried before the step is given up.
    sufficient_decrease : float
        Armijo fraction of the line search.
    settled_step : float
        A correction that moves no link end by more than this (of the total length) is
        the last one (its square is below rounding).
    max_travel : float
        Give up when a link angle has moved farther than this from the start (rad): a path
        corrector that wanders is off its branch.
    check_solves : bool
        Let each bordered solve verify and refine its own residual.
    """

    tol: float = 1e-12
    max_iter: int = 50
    max_angle_step: float = 0.5
    line_search: bool = True
    backtracks: int = 30
    sufficient_decrease: float = 1e-4
    settled_step: float = 1e-8
    max_travel: float = float("inf")
    check_solves: bool = True

    def __post_init__(self) -> None:
        if not (np.isfinite(self.tol) and self.tol > 0):
            raise InputError("tol", self.tol, "must be a positive number")
        if isinstance(self.max_iter, bool) or not isinstance(self.max_iter, (int, np.integer)):
            raise InputError("max_iter", self.max_iter, "must be a positive whole number")
        if self.max_iter < 1:
            raise InputError("max_iter", self.max_iter, "must be a positive whole number")
        for name in ("max_angle_step", "settled_step", "max_travel"):
            if not getattr(self, name) > 0:
                raise InputError(name, getattr(self, name), "must be positive")


@dataclass(frozen=True, eq=False)
class BorderedMatrix:
    """``[[T, C], [R, corner]]``: ``T`` tridiagonal ``(d (n,), e (n-1,))``, ``C (n, r)``, ``R (r, n)``."""

    d: FloatArray
    e: FloatArray
    c: FloatArray
    r: FloatArray
    corner: FloatArray


class BorderedSystem(Protocol):
    """Equations ``g(theta, z) = 0, h(theta, z) = 0`` with a bordered tridiagonal Jacobian."""

    @property
    def link_lengths(self) -> FloatArray:
        """``(n,)``: link lengths, to measure a step as a motion of the links' ends."""
        ...

    def residual(self, theta: FloatArray, z: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(g (n,), h (r,))``."""
        ...

    def jacobian(self, theta: FloatArray, z: FloatArray) -> BorderedMatrix:
        """The Jacobian of ``(g, h)`` in ``(theta, z)``."""
        ...

    def norm(self, theta: FloatArray, z: FloatArray) -> float:
        """The dimensionless residual norm that decides convergence."""
        ...


@dataclass(frozen=True, eq=False)
class KKTSystem:
    """The equilibrium of a :class:`Potential`: stationary Lagrangian, constraints met; ``z = nu``."""

    potential: Potential

    @property
    def link_lengths(self) -> FloatArray:
        return self.potential.chain.link_lengths

    def residual(self, theta: FloatArray, z: FloatArray) -> tuple[FloatArray, FloatArray]:
        return self.potential.gradient(theta, z), self.potential.constraints(theta, z)

    def jacobian(self, theta: FloatArray, z: FloatArray) -> BorderedMatrix:
        d, e = self.potential.hessian(theta, z)
        b = self.potential.constraint_rows(theta, z)
        return BorderedMatrix(d, e, b.T, b, self.potential.corner(theta))

    def norm(self, theta: FloatArray, z: FloatArray) -> float:
        return self.potential.residual_norm(theta, z)


@dataclass(frozen=True, eq=False)
class NewtonResult(Outcome):
    """The end of :func:`newton`.

    Attributes
    ----------
    theta : (n,)
        Link angles reached.
    z : (r,)
        Border unknowns reached (for a :class:`KKTSystem`: the multipliers ``nu``; the tip
        force is ``potential.tip_force(z)``).
    residual : float
        The system's residual norm at ``(theta, z)``.
    iterations : int
        Corrections applied to ``(theta, z)``, the last (settled) one included; 0 when
        the start already met the tolerance where the Newton matrix is singular.
    converged : bool
        The norm met ``tol`` and Newton settled (or stalled at rounding below ``tol``).
    first_step : float
        The largest link-angle change of the first full Newton step, or 0 when any step had
        to be damped: how far the guess was, in Newton steps.
    status, message
        ``SUCCESS`` when converged; otherwise ``UNCERTAIN`` and why it stopped.
    """

    theta: FloatArray
    z: FloatArray
    residual: float
    iterations: int
    converged: bool
    first_step: float
    status: Status
    message: str


def _done(
    theta: FloatArray, z: FloatArray, res: float, it: int, ok: bool, first: float, why: str
) -> NewtonResult:
    status = Status.SUCCESS if ok else Status.UNCERTAIN
    return NewtonResult(theta, z, res, it, ok, first, status, why)


def newton(
    system: BorderedSystem,
    theta: FloatArray,
    z: FloatArray,
    options: NewtonOptions | None = None,
) -> NewtonResult:
    """Solve ``system`` by damped Newton from ``(theta, z)``.

    Parameters
    ----------
    system
        A :class:`BorderedSystem` (e.g. :class:`KKTSystem`).
    theta : (n,)
        Starting link angles.
    z : (r,)
        Starting border unknowns (zeros are fine for multipliers).
    options
        Step control (:class:`NewtonOptions`; its defaults when None).

    Returns
    -------
    NewtonResult
        Never raises for lack of convergence: ``converged``/``status`` say it.

    Examples
    --------
    The three-link chain held straight at its full reach is an equilibrium at no force:

    >>> from stiffchain.model.chain import Chain
    >>> from stiffchain.mechanics.loading import LoadCase, Potential
    >>> pot = Potential(Chain.uniform(3), LoadCase("pinned", point=(2.9, 0.3)))
    >>> out = newton(KKTSystem(pot), np.array([0.1, 0.0, 0.0]), np.zeros(2))
    >>> out.converged, bool(np.allclose(pot.tip(out.theta), [2.9, 0.3]))
    (True, True)
    """
    opt = NewtonOptions() if options is None else options
    lengths = system.link_lengths
    total = float(np.sum(lengths))
    theta = np.array(theta, dtype=np.float64)
    z = np.array(z, dtype=np.float64)
    start = theta.copy()
    res = system.norm(theta, z)
    first = 0.0
    damped = False
    steps = 0  # corrections applied to (theta, z)
    why = f"no convergence in {opt.max_iter} Newton steps"
    for it in range(opt.max_iter + 1):
        if it == opt.max_iter:
            break
        if not np.isfinite(res):
            why = "the residual is not finite"
            break
        g, h = system.residual(theta, z)
        jac = system.jacobian(theta, z)
        try:
            dtheta, dz = bordered_solve(
                jac.d, jac.e, jac.c, jac.r, jac.corner, -g, -h, check=opt.check_solves
            )
        except ConvergenceError:
            if res <= opt.tol:  # already a solution where the matrix is singular (full reach)
                why = "converged (the residual meets the tolerance; the Newton matrix is singular there)"
                return _done(theta, z, res, steps, True, 0.0 if damped else first, why)
            why = "the Newton matrix is singular to working precision"
            break
        size = float(np.max(np.abs(dtheta)))
        if it == 0:
            first = size
        moved = float(np.max(np.abs(dtheta) * lengths))  # the correction as a motion of link ends
        if res <= opt.tol and moved <= opt.settled_step * total:
            t_new, z_new = theta + dtheta, z + dz
            r_new = system.norm(t_new, z_new)
            if np.isfinite(r_new) and r_new <= max(res, opt.tol):
                theta, z, res = t_new, z_new, r_new
                steps += 1
            return _done(theta, z, res, steps, True, 0.0 if damped else first, "converged")
        alpha = min(1.0, opt.max_angle_step / size) if size > 0 else 1.0
        accepted = not opt.line_search
        if opt.line_search:
            for _ in range(opt.backtracks):
                t_new, z_new = theta + alpha * dtheta, z + alpha * dz
                r_new = system.norm(t_new, z_new)
                if np.isfinite(r_new) and r_new <= (1.0 - opt.sufficient_decrease * alpha) * res:
                    accepted = True
                    break
                alpha *= 0.5
        else:
            t_new, z_new = theta + alpha * dtheta, z + alpha * dz
            r_new = system.norm(t_new, z_new)
        damped = damped or alpha < 1.0
        if not accepted:
            if res <= opt.tol:  # stalled at rounding level
                return _done(
                    theta, z, res, steps, True, 0.0 if damped else first, "converged (stalled at rounding)"
                )
            why = f"the line search found no lower residual than {res:.3g}"
            break
        if float(np.max(np.abs(t_new - start))) > opt.max_travel:
            why = f"a link angle moved more than {opt.max_travel:g} rad from the start"
            break
        theta, z, res = t_new, z_new, r_new
        steps += 1
    return _done(theta, z, res, steps, False, first, why)
