"""The one landing-state (snap) algorithm: the stable state the energy descends to from a point.

Where a chain loses stability (a fold, or a bifurcation with no stable branch leaving it)
it snaps: it moves, at the new load or tip position, to a stable equilibrium that its
potential descends to.  :func:`land` finds it from the point of lost stability pushed a
little (``offset``) to both sides along its critical direction:

1. *damped descent*, O(n) a step: implicit steps of the constrained gradient flow,
   ``[[H + sigma I, B^T], [B, 0]] (dtheta, dnu) = -(g, c)`` with ``g`` the gradient of the
   Lagrangian and ``c`` the constraint gaps of the :class:`~stiffchain.mechanics.loading.
   Potential`.  ``sigma`` starts at the torque scale, shrinks by ``shrink`` per step and is
   doubled until the shifted Hessian has no negative direction on the constraint set
   (a Sturm count), so each step descends; angle steps are limited to ``step_limit``;
2. *polish* by the core :func:`~stiffchain.mechanics.newton.newton`, and
3. *keep* the end if :func:`~stiffchain.mechanics.stability.classify` finds it stable.

Of the stable ends one is returned by a fixed rule (:func:`landing_order`): the lowest
potential, compared to :data:`ENERGY_DIGITS` digits of the torque scale, and between ends
of equal potential (the two sides of a mirror pair past a pitchfork) the one whose relative
joint angles, rounded to :data:`ANGLE_DIGITS` digits, come first in lexicographic order; so
the choice does not hang on rounding.

:func:`land_from` is the one entry for a snap or a buckle from a point that lost
stability: the critical direction there (:func:`critical_direction`), both sides, one
pick.  The engine (:func:`stiffchain.mechanics.equilibrium.solve_case`), the followed
curve's snaps (:func:`stiffchain.continuation.snap_target`) and the search paths' jumps
all land through it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import eigh_tridiagonal, null_space

from stiffchain.errors import ConvergenceError, InputError
from stiffchain.linalg.bordered import bordered_solve, project_null, reduced_count
from stiffchain.mechanics.loading import Potential, active_rows
from stiffchain.mechanics.newton import KKTSystem, NewtonOptions, NewtonResult, newton
from stiffchain.mechanics.stability import Stability, classify
from stiffchain.model.kinematics import absolute_angles, relative_angles

__all__ = [
    "ANGLE_DIGITS",
    "ENERGY_DIGITS",
    "Landing",
    "LandingOptions",
    "critical_direction",
    "land",
    "land_from",
    "landing_order",
]

FloatArray = NDArray[np.float64]
ENERGY_DIGITS = 10  # potentials of two landings equal to this many digits of the torque scale tie
ANGLE_DIGITS = 6  # digits (rad) of the joint angles that break a tie in a fixed order
# chains up to this size get a fallback critical direction from their dense reduced Hessian
# (the projected lowest eigenvector of H vanishes when it is a rigid motion the tip rows forbid)
DENSE_DIRECTION_LINKS = 64


@dataclass(frozen=True)
class LandingOptions:
    """Knobs of :func:`land`.

    Attributes
    ----------
    offset : float
        Largest link rotation (rad) of the start off the point, along its direction.
    max_iter : int
        Descent steps at most, per side.
    step_limit : float
        Largest change of a link angle in one descent step (rad).
    shrink : float
        Factor by which the shift ``sigma`` falls after each step.
    shift_doublings : int
        Doublings of ``sigma`` tried to make the shifted Hessian positive on the constraints.
    gradient_tol : float
        Descent ends when the gradient is below this times the torque scale ...
    gap_tol : float
        ... and the constraint gaps below this times the total length.
    newton : NewtonOptions
        The polish.
    """

    offset: float = 0.05
    max_iter: int = 400
    step_limit: float = 0.2
    shrink: float = 3.0
    shift_doublings: int = 60
    gradient_tol: float = 1e-10
    gap_tol: float = 1e-12
    newton: NewtonOptions = field(default_factory=NewtonOptions)


@dataclass(frozen=True, eq=False)
class Landing:
    """A stable state reached by :func:`land`.

    Attributes
    ----------
    solution : NewtonResult
        The polished equilibrium (``theta``, multipliers ``z``, residual).
    stability : Stability
        Its classification (index 0).
    energy : float
        Its total potential.
    sign : int
        The side of the direction it was reached from (+1 or -1).
    """

    solution: NewtonResult
    stability: Stability
    energy: float
    sign: int

    @property
    def theta(self) -> FloatArray:
        return self.solution.theta

    @property
    def joint_angles(self) -> FloatArray:
        """Relative joint angles ``q`` of the state reached, ``(n,)``."""
        return relative_angles(self.solution.theta)

    @property
    def nu(self) -> FloatArray:
        return self.solution.z


def landing_order(landing: Landing, scale: float) -> tuple[float, tuple[float, ...]]:
    """The sort key of a stable end: potential over ``scale`` (a torque) rounded to
    :data:`ENERGY_DIGITS`, then the joint angles rounded to :data:`ANGLE_DIGITS`; the
    smallest key is the one kept."""
    return (
        round(landing.energy / max(scale, float(np.finfo(float).tiny)), ENERGY_DIGITS),
        tuple(float(a) for a in np.round(landing.joint_angles, ANGLE_DIGITS)),
    )


def _shifted_descent(
    potential: Potential, theta: FloatArray, nu: FloatArray, scale: float, opt: LandingOptions
) -> tuple[FloatArray, FloatArray] | None:
    """Damped descent to a stationary point; None if it does not get there in ``max_iter`` steps."""
    chain = potential.chain
    l_max = float(chain.link_lengths.max())
    sigma = scale
    for _ in range(opt.max_iter):
        g = potential.gradient(theta, nu)
        c = potential.constraints(theta, nu)
        force = potential.tip_force(nu)
        torque = max(scale, float(np.hypot(*force)) * l_max)
        if (
            float(np.abs(g).max()) <= opt.gradient_tol * torque
            and float(np.abs(c).max(initial=0.0)) <= opt.gap_tol * chain.total_length
        ):
            return theta, nu
        d, e = potential.hessian(theta, nu)
        b = potential.constraint_rows(theta, nu)
        corner = potential.corner(theta)  # axial springs under a held tip (zero when rigid)
        for _ in range(opt.shift_doublings):
            if reduced_count(d + sigma, e, b, 0.0, corner) == 0:
                break
            sigma = 2.0 * sigma + 1e-12 * scale
        try:
            dtheta, dnu = bordered_solve(d + sigma, e, b.T, b, corner, -g, -c)
        except ConvergenceError:
            # nearly dependent tip rows (a chain at the edge of its reach): the unrefined
            # step still descends, and the polish checks where the descent ends
            try:
                dtheta, dnu = bordered_solve(d + sigma, e, b.T, b, corner, -g, -c, check=False)
            except ConvergenceError:
                return None
            if not (np.all(np.isfinite(dtheta)) and np.all(np.isfinite(dnu))):
                return None
        big = float(np.abs(dtheta).max())
        t = min(1.0, opt.step_limit / big) if big > 0 else 1.0
        theta = theta + t * dtheta
        nu = nu + t * dnu
        sigma /= opt.shrink
    return None


def land(
    potential: Potential,
    theta: FloatArray,
    nu: FloatArray,
    direction: FloatArray | None,
    options: LandingOptions | None = None,
) -> Landing | None:
    """The lowest stable state the potential descends to from ``theta`` pushed along ``direction``.

    Parameters
    ----------
    potential
        The chain under the loading it lands at (e.g. the tip held a little past a fold).
    theta : (n,)
        Link angles where stability was lost.
    nu : (m,)
        Multipliers there (the descent's start; zeros are fine).
    direction : (n,) or None
        The critical direction in ``theta`` (e.g. the unstable mode); both signs are tried,
        scaled so that the largest link rotation is ``offset``.  None starts at ``theta``.
    options
        :class:`LandingOptions`.

    Returns
    -------
    Landing or None
        The first in :func:`landing_order` of the stable ends; None when no side ends in a
        stable, converged equilibrium.

    Examples
    --------
    The three-link chain (pinned base) under a dead compression past its critical force
    ``k/L = 1`` buckles; from the straight state pushed along its mode it lands bent:

    >>> from stiffchain.model.chain import Chain
    >>> from stiffchain.mechanics.loading import LoadCase
    >>> chain = Chain.uniform(3, stiffness=1.0, base_stiffness=0.0)
    >>> pot = Potential(chain, LoadCase("roller", force=(-1.2, 0.0), point=(3.0, 0.0)))
    >>> out = land(pot, np.zeros(3), np.zeros(1), np.array([1.0, 0.0, -1.0]))
    >>> out is not None and out.stability.index == 0 and bool(abs(out.theta[0]) > 0.1)
    True
    """
    opt = LandingOptions() if options is None else options
    chain = potential.chain
    theta = np.asarray(theta, dtype=np.float64)
    nu = np.asarray(nu, dtype=np.float64)
    if theta.shape != (chain.n,) or nu.shape != (potential.m,):
        raise InputError("theta", theta.shape, f"must be ({chain.n},) with nu ({potential.m},)")
    if direction is None:
        starts: list[tuple[int, FloatArray]] = [(1, theta)]
    else:
        v = np.asarray(direction, dtype=np.float64)
        big = float(np.max(np.abs(v)))
        if v.shape != theta.shape or not np.isfinite(big) or big == 0.0:
            return None
        v = v / big
        starts = [(1, theta + opt.offset * v), (-1, theta - opt.offset * v)]
    force = potential.tip_force(nu)
    l_max = float(chain.link_lengths.max())
    scale = max(float(chain.joint_stiffness.max()), float(np.hypot(*force)) * l_max)
    best: Landing | None = None
    for sign, t0 in starts:
        reached = _shifted_descent(potential, t0, nu.copy(), scale, opt)
        if reached is None:
            continue
        # the polish starts from the relative angles of the descent's end, as a user's guess would
        t1 = absolute_angles(relative_angles(reached[0]))
        sol = newton(KKTSystem(potential), t1, np.zeros(potential.m), opt.newton)
        if not sol.converged:  # e.g. nearly dependent tip rows: start from the descent's multipliers
            sol = newton(KKTSystem(potential), reached[0], reached[1], opt.newton)
        if not sol.converged:
            continue
        cls = classify(potential, sol.theta, sol.z, eigenvalue=False)
        if cls.index != 0:
            continue
        found = Landing(sol, cls, potential.energy(sol.theta), sign)
        if best is None or landing_order(found, scale) < landing_order(best, scale):
            best = found
    return best


def critical_direction(potential: Potential, theta: FloatArray, nu: FloatArray) -> FloatArray | None:
    """The critical direction at ``(theta, nu)``: the eigenvector of the smallest reduced eigenvalue.

    :func:`~stiffchain.mechanics.stability.classify`'s (in ``theta``); where it has none
    (two links, or Rayleigh-quotient iteration not verified) the lowest eigenvector of the
    reduced Hessian, dense up to :data:`DENSE_DIRECTION_LINKS` links, beyond that the lowest
    eigenvector of the tridiagonal Hessian projected on the constraint set; None when that
    vanishes too.
    """
    vector = classify(potential, theta, nu).eigenvector
    if vector is not None:
        return vector
    d, e = potential.hessian(theta, nu)
    if d.size == 1:
        return None
    rows = potential.constraint_rows(theta)
    rows = active_rows(rows, float(np.max(potential.chain.link_lengths)), potential.case.constraint_count)
    if d.size <= DENSE_DIRECTION_LINKS:
        basis = null_space(rows) if rows.size else np.eye(d.size)
        if basis.shape[1] == 0:
            return None
        hessian = np.diag(d) + np.diag(e, 1) + np.diag(e, -1)
        _, vectors = np.linalg.eigh(basis.T @ hessian @ basis)
        return np.asarray(basis @ vectors[:, 0], dtype=np.float64)
    _, lowest = eigh_tridiagonal(d, e, select="i", select_range=(0, 0))
    v = project_null(rows, lowest[:, 0])
    return None if float(np.max(np.abs(v))) == 0.0 else np.asarray(v, dtype=np.float64)


def land_from(
    here: Potential,
    theta: FloatArray,
    nu: FloatArray,
    there: Potential | None = None,
    options: LandingOptions | None = None,
) -> Landing | None:
    """The stable state a chain snaps or buckles into from the point ``(theta, nu)`` of ``here``.

    The one landing policy: the critical direction at the point under its own loading
    ``here`` (:func:`critical_direction`), both signs of it, each landed by :func:`land`
    under ``there`` (default ``here``; e.g. the tip held a little past a fold), and of the
    stable ends the first in :func:`landing_order`.  None when the point has no critical
    direction or no side ends stable.
    """
    direction = critical_direction(here, theta, nu)
    if direction is None:
        return None
    return land(here if there is None else there, theta, nu, direction, options)
