"""Nonlinear equilibria of a chain under a tip loading: Newton on the KKT system, O(n) a step.

The unknowns are the absolute link angles ``theta = cumsum(q)`` and the multipliers
``nu = -F`` of the tip constraints (the reaction, with the sign that makes the KKT
matrix symmetric).  The equations are

.. math::

    D^T K (D\\theta - q_0) - J_\\theta^T F = 0, \\qquad c(\\theta) = 0,

with ``J_theta = dp/dtheta = [-L sin(theta); L cos(theta)]`` (one column per link) and
``c`` the tip constraints of the loading:

``"position"``
    ``p(theta) = tip``: both force components are reactions (the paper's energy method,
    displacement control of both coordinates);
``"roller"``
    ``y(theta) = y0`` (the unloaded tip's ``y``) under a given axial force ``fx``;
    ``fy`` is the reaction (the paper's buckling case);
``"free"``
    no constraint, a given force ``(fx, fy)``.

Each Newton step solves the KKT matrix ``[[H, B^T], [B, 0]]`` (``H`` tridiagonal, ``B``
the ``m x n`` constraint rows) by :func:`stiffchain.linalg.bordered.bordered_solve`: one
tridiagonal factorisation and an ``m x m`` Schur complement, O(n).  The step is damped:
the largest change of a link angle is limited and a backtracking line search on the
dimensionless KKT residual (each joint's torque imbalance over its own stiffness
``k_i + |F| R_i``, tip gaps over the length) accepts it; Newton stops once that residual
meets ``tol`` and a last full correction has been applied.  Without a starting guess the
load (or the tip position, in polar coordinates about the base) is applied in increments
from the unloaded state, so the solution found is the one connected to the unloaded
chain; a converged point far from its guess (more than ``JUMP_RATIO`` full Newton steps,
or beyond the step limit after damped steps) is flagged (``status = 1``) because it may
sit on another branch.  Where loading ends unstable or fails (a bifurcation or a fold on
the way), the chain is loaded again from rest in :data:`GRADUAL_STEPS` steps and, wherever
it is unstable on the way, landed by the core's one landing algorithm
(:func:`stiffchain.mechanics.landing.land`, both sides of the critical direction, a fixed
choice among the stable ends); the state so reached is returned, flagged.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stiffchain.errors import ConvergenceError, InputError
from stiffchain.mechanics.landing import LandingOptions, land, land_from
from stiffchain.mechanics.loading import LoadCase, Potential, load_case
from stiffchain.mechanics.newton import KKTSystem, NewtonOptions, newton
from stiffchain.mechanics.stability import classify, stability
from stiffchain.mechanics.stiffness import tip_stiffness
from stiffchain.model.chain import Chain, as_vector
from stiffchain.model.kinematics import (
    absolute_angles,
    relative_angles,
    tip_position,
    unloaded_tip,
    wrap_angle,
)
from stiffchain.results import Equilibrium, Status

__all__ = ["LOADINGS", "energy", "equilibrium_residual", "legacy_case", "solve_case"]

FloatArray = NDArray[np.float64]
LoadingName = Literal["position", "roller", "free"]
LOADINGS: tuple[str, ...] = ("position", "roller", "free")
MAX_ANGLE_STEP = NewtonOptions.max_angle_step  # largest change of a link angle in one Newton step (rad)
JUMP_RATIO = 4.0  # converged distance / first Newton step above which a point is flagged
GRADUAL_STEPS = 256  # load steps from rest when the direct ramp meets a bifurcation or a fold
POLISH_STEP = NewtonOptions.settled_step  # a last correction moving link ends by at most this is the last


def energy(chain: Chain, q: ArrayLike) -> float:
    """Strain energy ``E = 1/2 sum k (q - q0)^2`` of the relative joint angles ``q``.

    The springs' energy only, :meth:`~stiffchain.model.chain.Chain.strain_energy` (use
    that); kept because the old ``stiffchain.equilibrium.energy`` path resolves here.  Not
    :meth:`~stiffchain.mechanics.loading.Potential.energy`, the total potential (strain
    energy minus the work of the dead loads).

    >>> round(energy(Chain.uniform(2, stiffness=2.0), [0.1, -0.2]), 12)
    0.05
    """
    return chain.strain_energy(q)


def equilibrium_residual(chain: Chain, theta: FloatArray, force: FloatArray) -> FloatArray:
    """``dV/dtheta = D^T K (D theta - q0) - J_theta^T F``, ``(n,)``: zero at equilibrium.

    ``force`` is the total tip force; this is :meth:`Potential.gradient` of a free tip
    carrying it.
    """
    return Potential(chain, LoadCase("free", force=force)).gradient(theta, np.zeros(0))


@dataclass(frozen=True)
class _Case:
    """One loading case: the potential, and what its load ramp scales."""

    potential: Potential

    @property
    def chain(self) -> Chain:
        return self.potential.chain

    @property
    def loading(self) -> LoadingName:
        return self.potential.case.legacy_name

    @property
    def m(self) -> int:
        return self.potential.m

    @property
    def target(self) -> FloatArray:
        """The held point (position) or the roller's ``(y,)``; empty for a free tip."""
        point = self.potential.point
        return {"position": point, "roller": point[1:], "free": np.zeros(0)}[self.loading]

    def force(self, nu: FloatArray) -> FloatArray:
        return self.potential.tip_force(nu)

    def norm(self, theta: FloatArray, nu: FloatArray) -> float:
        """The core's residual norm (:meth:`Potential.residual_norm`)."""
        return self.potential.residual_norm(theta, nu)


def _newton(
    case: _Case, theta: FloatArray, nu: FloatArray, tol: float, max_iter: int
) -> tuple[FloatArray, FloatArray, float, int, float, bool]:
    """The core Newton (:func:`stiffchain.mechanics.newton.newton`) on the case's KKT system.

    Returns theta, nu, residual, iterations, the first full step (0 when a step was
    damped) and whether it converged.
    """
    out = newton(KKTSystem(case.potential), theta, nu, NewtonOptions(tol=tol, max_iter=max_iter))
    return out.theta, out.z, out.residual, out.iterations, out.first_step, out.converged


def _validate(
    chain: Chain,
    loading: str | None,
    tip: ArrayLike | None,
    axial_force: float | None,
    force: ArrayLike | None,
) -> _Case:
    if not isinstance(chain, Chain):
        raise InputError("chain", chain, "must be a stiffchain.Chain")
    given = {"tip": tip, "axial_force": axial_force, "force": force}
    implied = {"tip": "position", "axial_force": "roller", "force": "free"}
    present = [name for name, v in given.items() if v is not None]
    if loading is None:
        if len(present) != 1:
            raise InputError("loading", None, "give exactly one of tip=, axial_force= or force=")
        loading = implied[present[0]]
    if loading not in LOADINGS:
        raise InputError("loading", loading, f"must be one of {', '.join(LOADINGS)}")
    need = {v: k for k, v in implied.items()}[loading]
    if given[need] is None:
        raise InputError(need, None, f"loading={loading!r} needs {need}=")
    for name in present:
        if name != need:
            raise InputError(name, given[name], f"is not used by loading={loading!r}")
    if loading == "position":
        target = as_vector("tip", tip, 2)  # type: ignore[arg-type]
        reach = float(np.hypot(*target))
        if reach > chain.total_length * (1.0 + 1e-12):
            raise InputError(
                "tip",
                target.tolist(),
                f"is {reach:.6g} from the base, beyond the chain's length {chain.total_length:g}",
            )
        # the longest link minus all the others: the tip cannot come closer to the base
        inner = 2.0 * float(np.max(chain.link_lengths)) - chain.total_length
        if reach < inner * (1.0 - 1e-12):
            raise InputError(
                "tip",
                target.tolist(),
                f"is {reach:.6g} from the base, closer than the chain "
                f"can fold (its longest link exceeds the others by {inner:.6g})",
            )
        return _Case(Potential(chain, LoadCase("pinned", point=target)))
    if loading == "roller":
        if chain.tip == "free":
            # a free tip has no roller to ride on: solving it as a roller chain would be another chain
            raise InputError(
                "axial_force",
                axial_force,
                "needs a roller tip, but this chain's tip is free (Chain.tip='free'): "
                "give force=(fx, 0.0) for a dead load on the free tip",
            )
        fx = as_vector("axial_force", axial_force, 1)  # type: ignore[arg-type]
        return _Case(Potential(chain, load_case(chain, "roller", force=(float(fx[0]), 0.0))))
    if chain.tip != "free" and chain.joint_stiffness[0] == 0.0:
        raise InputError("loading", loading, "a free tip needs an elastic base (joint 1 is passive)")
    dead = as_vector("force", force, 2)  # type: ignore[arg-type]
    return _Case(Potential(chain, load_case(chain, "free", force=dead)))


def legacy_case(
    chain: Chain,
    loading: str | None = None,
    *,
    tip: ArrayLike | None = None,
    axial_force: float | None = None,
    force: ArrayLike | None = None,
) -> LoadCase:
    """The :class:`LoadCase` of :func:`stiffchain.solve_equilibrium`'s arguments, validated.

    ``tip=`` pins the tip there (``"position"``), ``axial_force=`` puts it on a roller at
    the unloaded tip's ``y`` under a dead ``fx`` (``"roller"``), ``force=`` loads a free tip
    (``"free"``); ``loading`` is implied by which is given.
    """
    return _validate(chain, loading, tip, axial_force, force).potential.case


def _start(case: _Case, t: float) -> _Case:
    """The case with its load or tip displacement scaled to the fraction ``t``.

    The held tip moves from the unloaded tip to the target in polar coordinates about
    the base (radius and angle in proportion), so every intermediate point lies in the
    annulus the chain reaches; a straight line could cross the hole a long link leaves
    around the base, or leave the reach.
    """
    if case.loading == "position":
        start = unloaded_tip(case.chain)
        r0, r1 = float(np.hypot(*start)), float(np.hypot(*case.target))
        a0, a1 = float(np.arctan2(start[1], start[0])), float(np.arctan2(case.target[1], case.target[0]))
        turn = float(wrap_angle(a1 - a0))
        r, a = r0 + t * (r1 - r0), a0 + t * turn
        point = case.target if t == 1.0 else np.array([r * np.cos(a), r * np.sin(a)])
        return _Case(replace(case.potential, case=replace(case.potential.case, point=point)))
    load = replace(case.potential.case, force=t * case.potential.case.force)
    return _Case(replace(case.potential, case=load))


def _mode_guess(case: _Case, mode: FloatArray | None) -> FloatArray:
    """A bent first guess for a straight chain held at a point: ``mode`` (a uniform bend without it)."""
    chain = case.chain
    if mode is None:
        mode = np.ones(chain.n) / np.sqrt(chain.n)
    theta = absolute_angles(mode)
    shortening = max(chain.total_length - float(case.target[0]), 1e-6 * chain.total_length)
    amplitude = np.sqrt(2.0 * shortening / float(np.dot(chain.link_lengths, theta * theta)))
    return np.asarray(min(amplitude, 1.0 / max(float(np.max(np.abs(theta))), 1e-300)) * theta)


def _check_controls(tol: float, max_iter: int) -> None:
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise InputError("max_iter", max_iter, "must be a positive whole number")
    if not (isinstance(tol, (int, float)) and np.isfinite(tol) and tol > 0):
        raise InputError("tol", tol, "must be a positive number")


def solve_case(
    chain: Chain,
    load: LoadCase,
    *,
    initial_guess: ArrayLike | None = None,
    mode: ArrayLike | None = None,
    tol: float = 1e-12,
    max_iter: int = 50,
    analyse: bool = True,
) -> Equilibrium:
    """The equilibrium of ``chain`` under ``load`` (a :class:`LoadCase`), checked and classified.

    The engine behind :func:`stiffchain.solve_equilibrium` (the front door in
    :mod:`stiffchain.continuation.solve`, which maps the old loading names onto a
    :class:`LoadCase`, see :func:`legacy_case`, and supplies ``mode``); the same parameters.

    Parameters
    ----------
    mode : (n,), optional
        Relative joint angles of a bent shape (the first buckling mode) from which a
        straight chain held at a point starts when no ``initial_guess`` is given; a uniform
        bend without it.  This module knows nothing of buckling: the caller supplies it.
    """
    _check_controls(tol, max_iter)
    case = _Case(Potential(chain, load))
    mode_angles = None if mode is None else as_vector("mode", mode, chain.n)
    m = case.m
    if initial_guess is not None:
        theta0 = absolute_angles(as_vector("initial_guess", initial_guess, chain.n))
        theta, nu, res, its, first, ok = _newton(case, theta0, np.zeros(m), tol, max_iter)
        if not ok:
            raise ConvergenceError(_failure(case, res, its))
        return _finish(case, theta, nu, res, analyse, theta0, first)
    theta_start = absolute_angles(chain.initial_angles)
    straight_held = case.loading == "position" and chain.is_straight
    unstable: tuple[FloatArray, FloatArray, float] | None = None
    reached: tuple[FloatArray, FloatArray] = (theta_start, np.zeros(m))
    for pieces in (1, 4, 16, 64):
        theta, nu = theta_start.copy(), np.zeros(m)
        ok, flagged, res, its = True, 0.0, 0.0, 0
        for i in range(1, pieces + 1):
            sub = _start(case, i / pieces)
            guess = _mode_guess(sub, mode_angles) if straight_held and i == 1 else theta
            before = nu
            theta, nu, res, its, first, ok = _newton(sub, guess, nu, tol, max_iter)
            if not ok:
                reached = (guess, before)
                break
            flagged = max(flagged, _jump(theta, guess, first))
        if ok and flagged == 0.0:
            # a long load step can land on an unstable equilibrium although the chain, loaded
            # gradually from rest, stays on a stable one: prefer finer steps that end stable
            if (
                stability(chain, theta, case.force(nu), case.loading, eigenvalue=False, stiffness=False).index
                == 0
            ):
                return _finish(case, theta, nu, res, analyse, None, 0.0)
            unstable = unstable or (theta, nu, res)
    if ok and flagged != 0.0 and unstable is None:
        return _finish(case, theta, nu, res, analyse, None, 0.0, note=flagged)
    # the load path from rest meets a bifurcation or a fold: load again in fine steps and
    # land wherever the chain loses stability on the way; failing that, land from the end
    found = _gradual(case, theta_start, mode_angles, straight_held, tol, max_iter)
    if found is None:
        start, from_equilibrium = (unstable[:2], True) if unstable is not None else (reached, False)
        found = _land(case, start[0], start[1], from_equilibrium, tol, max_iter)
    if found is not None:
        theta, nu, res = found
        return _finish(case, theta, nu, res, analyse, None, 0.0, descended=True)
    if unstable is not None:
        theta, nu, res = unstable
        return _finish(case, theta, nu, res, analyse, None, 0.0, unstable_end=True)
    raise ConvergenceError(
        _failure(case, res, its) + "; loading in up to 64 steps from the unloaded chain "
        "and lowering the energy from where that stops found no equilibrium: "
        "pass initial_guess= a shape near the one expected"
    )


def _land(
    case: _Case, theta: FloatArray, nu: FloatArray, from_equilibrium: bool, tol: float, max_iter: int
) -> tuple[FloatArray, FloatArray, float] | None:
    """The stable state the chain snaps or buckles into from ``theta``: the core's landing.

    From an unstable equilibrium :func:`stiffchain.mechanics.landing.land` starts a little
    to both sides along its critical direction (the eigenvector of the smallest reduced
    eigenvalue, :func:`~stiffchain.mechanics.stability.classify`: the buckling mode past a
    bifurcation) and keeps, of the stable ends, the first in its fixed order
    (:func:`~stiffchain.mechanics.landing.landing_order`: lowest potential, then joint
    angles); from a point where loading failed it descends from that point itself.  The
    polish is the core Newton with this call's ``tol`` and ``max_iter``.
    """
    options = LandingOptions(newton=NewtonOptions(tol=tol, max_iter=max_iter))
    if from_equilibrium:
        landing = land_from(case.potential, theta, nu, options=options)
    else:
        landing = land(case.potential, theta, nu, None, options)
    if landing is None:
        return None
    return landing.solution.theta, landing.solution.z, landing.solution.residual


def _gradual(
    case: _Case,
    theta: FloatArray,
    mode: FloatArray | None,
    straight_held: bool,
    tol: float,
    max_iter: int,
) -> tuple[FloatArray, FloatArray, float] | None:
    """The state reached by loading from rest in :data:`GRADUAL_STEPS` steps, snapping on the way.

    After each step the state is classified; where it is unstable (past a bifurcation or a
    fold) the chain buckles or snaps: it is landed there (:func:`_land`, both sides of its
    critical direction) and loading goes on from the landed state; where Newton fails (a
    fold passed within the step) the previous state is landed at the new load.  None when
    a landing finds no stable state.
    """
    nu = np.zeros(case.m)
    res = 0.0
    for i in range(1, GRADUAL_STEPS + 1):
        sub = _start(case, i / GRADUAL_STEPS)
        guess = _mode_guess(sub, mode) if straight_held and i == 1 else theta
        t1, n1, res, _, _, ok = _newton(sub, guess, nu, tol, max_iter)
        if not ok:
            landed = _land(sub, guess, nu, False, tol, max_iter)
        elif classify(sub.potential, t1, n1, eigenvalue=False).index > 0:
            landed = _land(sub, t1, n1, True, tol, max_iter)
        else:
            landed = (t1, n1, res)
        if landed is None:
            return None
        theta, nu, res = landed
    return theta, nu, res


def _jump(theta: FloatArray, guess: FloatArray, first: float) -> float:
    """The distance from the guess if it is suspicious, else 0.

    Suspicious: more than :data:`JUMP_RATIO` full Newton steps, or, when a step had to be
    damped (``first == 0``), more than the step limit :data:`MAX_ANGLE_STEP`.
    """
    distance = float(np.max(np.abs(theta - guess)))
    limit = MAX_ANGLE_STEP if first == 0.0 else JUMP_RATIO * first
    if distance > 1e-6 and distance > limit:
        return distance
    return 0.0


def _failure(case: _Case, res: float, its: int) -> str:
    if case.loading == "position":
        what = f"tip={case.target.tolist()}"
    elif case.loading == "roller":
        what = f"axial_force={float(case.potential.case.force[0]):g}"
    else:
        what = f"force={case.potential.case.force.tolist()}"
    return (
        f"equilibrium with {what} (loading {case.loading}) not found: residual {res:.3g} "
        f"after {its} Newton iterations"
    )


def _finish(
    case: _Case,
    theta: FloatArray,
    nu: FloatArray,
    res: float,
    analyse: bool,
    guess: FloatArray | None,
    first: float,
    note: float = 0.0,
    unstable_end: bool = False,
    descended: bool = False,
) -> Equilibrium:
    chain = case.chain
    f = case.force(nu)
    distance = _jump(theta, guess, first) if guess is not None else note
    status, message = (
        (0, "converged")
        if distance == 0.0
        else (
            1,
            f"converged {distance:.3g} rad from the guess, after damped steps or more than "
            f"{JUMP_RATIO:g} full Newton steps: possibly another branch",
        )
    )
    if descended:
        status, message = (
            1,
            (
                "converged to a stable equilibrium, but not by loading alone: loading from "
                "the unloaded chain meets a bifurcation or a fold (it ends unstable, or "
                "Newton fails on the way), and this is the stable state the energy "
                "descends to from there, where the chain buckles or snaps; other stable "
                "states (a mirror image) may exist"
            ),
        )
    elif unstable_end:
        advice = (
            "follow it with curve() or search all_equilibria()"
            if case.loading != "free"
            else "pass initial_guess= a buckled shape, e.g. the first buckling mode of buckling(chain) "
            "scaled to the expected tip rotation"
        )
        status, message = (
            1,
            (
                "converged, but loading in up to 64 steps from the unloaded chain ends on "
                "an unstable equilibrium, and lowering the energy from it found no stable "
                f"one: the chain may snap before this load; {advice}"
            ),
        )
    elif (
        guess is not None
        and case.loading != "position"
        and status == 0
        and stability(chain, theta, f, case.loading, eigenvalue=False, stiffness=False).index > 0
    ):
        status, message = (
            1,
            (
                "converged near the guess to an unstable equilibrium: under this dead load "
                "the chain moves away from it; without initial_guess= the solver looks for "
                "the stable state it buckles or snaps into"
            ),
        )
    q = relative_angles(theta)
    tip = tip_position(chain.link_lengths, q)
    stiffness = None
    if analyse:
        rep = stability(chain, theta, f, case.loading, stiffness=False)
        stiffness = tip_stiffness(case.potential, theta, nu).matrix
        index, mu, kt = rep.index, rep.min_eigenvalue, float(stiffness[0, 0])
    else:
        index, mu, kt = -1, float("nan"), float("nan")
    return Equilibrium(
        chain=chain,
        joint_angles=q,
        tip=tip,
        force=f,
        loading=case.loading,
        residual=res,
        index=index,
        min_eigenvalue=mu,
        tangent_stiffness=kt,
        status=Status(status),
        message=message,
        stiffness_matrix=stiffness,
    )
