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
the ``m x n`` constraint rows) by :func:`stiffchain.stability.bordered_solve`: one
tridiagonal factorisation and an ``m x m`` Schur complement, O(n).  The step is damped:
the largest change of a link angle is limited and a backtracking line search on the
scaled KKT residual accepts it.  Without a starting guess the load (or the tip position)
is applied in increments from the unloaded state, so the solution found is the one
connected to the unloaded chain; a converged point far from its guess (more than
``JUMP_RATIO`` full Newton steps, or beyond the step limit after damped steps) is
flagged (``status = 1``) because it may sit on another branch.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .buckling import buckling
from .errors import ConvergenceError, InputError
from .kinematics import absolute_angles, relative_angles, tip_position
from .model import Chain, as_vector
from .path import Equilibrium, unloaded_tip
from .stability import bordered_solve, constraint_rows, lagrangian_hessian, stability

__all__ = ["LOADINGS", "energy", "equilibrium_residual", "solve_equilibrium"]

FloatArray = NDArray[np.float64]
LoadingName = Literal["position", "roller", "free"]
LOADINGS: tuple[str, ...] = ("position", "roller", "free")
MAX_ANGLE_STEP = 0.5  # largest change of a link angle in one Newton step (rad)
JUMP_RATIO = 4.0  # converged distance / first Newton step above which a point is flagged


def energy(chain: Chain, q: ArrayLike) -> float:
    """Strain energy ``E = 1/2 sum k (q - q0)^2`` of the relative joint angles ``q``.

    >>> round(energy(Chain.uniform(2, stiffness=2.0), [0.1, -0.2]), 12)
    0.05
    """
    return chain.strain_energy(q)


def equilibrium_residual(chain: Chain, theta: FloatArray, force: FloatArray) -> FloatArray:
    """``dV/dtheta = D^T K (D theta - q0) - J_theta^T F``, ``(n,)``: zero at equilibrium."""
    q = theta.copy()
    q[1:] -= theta[:-1]
    w = chain.joint_stiffness * (q - chain.initial_angles)
    grad = w.copy()
    grad[:-1] -= w[1:]
    lengths = chain.link_lengths
    out: FloatArray = grad - lengths * (-np.sin(theta) * force[0] + np.cos(theta) * force[1])
    return out


@dataclass(frozen=True)
class _Case:
    """One loading case: what is given, what is a reaction, and the targets."""

    chain: Chain
    loading: LoadingName
    target: FloatArray  # position: tip (2,); roller: (y,); free: empty
    given: FloatArray  # roller: (fx,); free: (fx, fy); position: empty

    @property
    def m(self) -> int:
        return int(self.target.size)

    def force(self, nu: FloatArray) -> FloatArray:
        if self.loading == "position":
            return np.asarray(-nu, dtype=float)
        if self.loading == "roller":
            return np.array([self.given[0], -nu[0]], dtype=np.float64)
        return np.array(self.given, dtype=np.float64)

    def residual(self, theta: FloatArray, nu: FloatArray) -> tuple[FloatArray, FloatArray]:
        g = equilibrium_residual(self.chain, theta, self.force(nu))
        p = tip_position(self.chain.link_lengths, relative_angles(theta))
        c = p - self.target if self.loading == "position" else (
            p[1:] - self.target if self.loading == "roller" else np.zeros(0))
        return g, c

    def torque_scale(self, nu: FloatArray) -> float:
        f = float(np.hypot(*self.force(nu)))
        return max(float(np.max(self.chain.joint_stiffness)), f * float(np.max(self.chain.link_lengths)),
                   np.finfo(float).tiny)

    def norm(self, theta: FloatArray, nu: FloatArray) -> float:
        g, c = self.residual(theta, nu)
        rg = float(np.max(np.abs(g))) / self.torque_scale(nu)
        rc = float(np.max(np.abs(c), initial=0.0)) / self.chain.total_length
        return max(rg, rc)


def _newton(case: _Case, theta: FloatArray, nu: FloatArray, tol: float, max_iter: int
            ) -> tuple[FloatArray, FloatArray, float, int, float, bool]:
    """Damped Newton; returns theta, nu, residual, iterations, step scale, converged.

    The step scale is the first full Newton step, or 0 when any step had to be damped
    (then the distance travelled alone decides whether the point is flagged).
    """
    chain = case.chain
    res = case.norm(theta, nu)
    first = 0.0
    damped = False
    for it in range(max_iter + 1):
        if res <= tol:
            return theta, nu, res, it, 0.0 if damped else first, True
        if it == max_iter or not np.isfinite(res):
            break
        g, c = case.residual(theta, nu)
        d, e = lagrangian_hessian(chain, theta, case.force(nu))
        b = constraint_rows(chain, theta, case.loading)
        try:
            dtheta, dnu = bordered_solve(d, e, b.T, b, np.zeros((case.m, case.m)), -g, -c)
        except ConvergenceError:
            break
        size = float(np.max(np.abs(dtheta)))
        if it == 0:
            first = size
        alpha = min(1.0, MAX_ANGLE_STEP / size) if size > 0 else 1.0
        accepted = False
        for _ in range(30):
            t_new, n_new = theta + alpha * dtheta, nu + alpha * dnu
            r_new = case.norm(t_new, n_new)
            if np.isfinite(r_new) and r_new <= (1.0 - 1e-4 * alpha) * res:
                accepted = True
                break
            alpha *= 0.5
        damped = damped or alpha < 1.0
        if not accepted:
            if res <= 1e3 * tol:  # stagnation at rounding level
                return theta, nu, res, it, 0.0 if damped else first, True
            break
        theta, nu, res = t_new, n_new, r_new
    return theta, nu, res, max_iter, first, False


def _validate(chain: Chain, loading: str | None, tip: ArrayLike | None, axial_force: float | None,
              force: ArrayLike | None) -> _Case:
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
            raise InputError("tip", target.tolist(), f"is {reach:.6g} from the base, beyond the chain's "
                             f"length {chain.total_length:g}")
        # the longest link minus all the others: the tip cannot come closer to the base
        inner = 2.0 * float(np.max(chain.link_lengths)) - chain.total_length
        if reach < inner * (1.0 - 1e-12):
            raise InputError("tip", target.tolist(), f"is {reach:.6g} from the base, closer than the chain "
                             f"can fold (its longest link exceeds the others by {inner:.6g})")
        return _Case(chain, "position", target, np.zeros(0))
    if loading == "roller":
        fx = as_vector("axial_force", axial_force, 1)  # type: ignore[arg-type]
        return _Case(chain, "roller", unloaded_tip(chain)[1:].copy(), fx)
    if chain.tip != "free" and chain.joint_stiffness[0] == 0.0:
        raise InputError("loading", loading, "a free tip needs an elastic base (joint 1 is passive)")
    return _Case(chain, "free", np.zeros(0), as_vector("force", force, 2))  # type: ignore[arg-type]


def _start(case: _Case, t: float) -> _Case:
    """The case with its load or tip displacement scaled to the fraction ``t``."""
    if case.loading == "position":
        start = unloaded_tip(case.chain)
        return _Case(case.chain, "position", start + t * (case.target - start), case.given)
    return _Case(case.chain, case.loading, case.target, t * case.given)


def _mode_guess(case: _Case) -> FloatArray:
    """A bent first guess for a straight chain held at a point: the first buckling mode."""

    chain = case.chain
    try:
        mode = buckling(chain, modes=1).modes[0].joint_angles
    except InputError:
        mode = np.ones(chain.n) / np.sqrt(chain.n)
    theta = absolute_angles(mode)
    shortening = max(chain.total_length - float(case.target[0]), 1e-6 * chain.total_length)
    amplitude = np.sqrt(2.0 * shortening / float(np.dot(chain.link_lengths, theta * theta)))
    return np.asarray(min(amplitude, 1.0 / max(float(np.max(np.abs(theta))), 1e-300)) * theta)


def solve_equilibrium(
    chain: Chain,
    *,
    tip: ArrayLike | None = None,
    axial_force: float | None = None,
    force: ArrayLike | None = None,
    loading: LoadingName | None = None,
    initial_guess: ArrayLike | None = None,
    tol: float = 1e-12,
    max_iter: int = 50,
    analyse: bool = True,
) -> Equilibrium:
    """An equilibrium of ``chain`` under one tip loading, checked and classified.

    Parameters
    ----------
    chain
    tip : (2,), optional
        Tip position ``(x, y)`` (``loading="position"``).
    axial_force : float, optional
        ``fx`` with the tip on a roller at the unloaded tip's ``y`` (``loading="roller"``);
        compression is negative.
    force : (2,), optional
        Tip force ``(fx, fy)`` on a free tip (``loading="free"``).
    loading : {"position", "roller", "free"}, optional
        Implied by which of the three is given.
    initial_guess : (n,), optional
        Relative joint angles to start Newton from.  Without it the load is applied in
        increments from the unloaded chain (a straight chain held at a point starts from
        its first buckling mode).
    tol : float
        Tolerance on the scaled KKT residual (torques over ``max(k, |F| L)``, positions
        over the total length).
    max_iter : int
        Newton iterations per increment.
    analyse : bool
        Compute the stability index, smallest reduced eigenvalue and tangent stiffness.

    Returns
    -------
    Equilibrium
        ``status = 1`` when the point converged far from its guess (maybe another branch),
        or when, without a guess, no load stepping from the unloaded chain ends stable.

    Raises
    ------
    InputError
        Unreachable tip positions, non-finite values, a loading that does not fit.
    ConvergenceError
        Newton did not reach ``tol``; the message names the load and the residual.

    Examples
    --------
    The two-link chain of the paper (eq. 1) at ``q = 0.5`` of the spring:

    >>> from stiffchain.io import load_model
    >>> chain = load_model("paper-two-link").chain
    >>> eq = solve_equilibrium(chain, tip=(2 * np.cos(0.5), 0.0), initial_guess=[0.5, -1.0])
    >>> print(round(-eq.fx, 12), round(float(2 * 0.5 / np.sin(0.5)), 12))
    2.085829642933 2.085829642933
    """
    case = _validate(chain, loading, tip, axial_force, force)
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise InputError("max_iter", max_iter, "must be a positive whole number")
    if not (isinstance(tol, (int, float)) and np.isfinite(tol) and tol > 0):
        raise InputError("tol", tol, "must be a positive number")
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
    for pieces in (1, 4, 16, 64):
        theta, nu = theta_start.copy(), np.zeros(m)
        ok, flagged, res, its = True, 0.0, 0.0, 0
        for i in range(1, pieces + 1):
            sub = _start(case, i / pieces)
            guess = _mode_guess(sub) if straight_held and i == 1 else theta
            theta, nu, res, its, first, ok = _newton(sub, guess, nu, tol, max_iter)
            if not ok:
                break
            flagged = max(flagged, _jump(theta, guess, first))
        if ok and flagged == 0.0:
            # a long load step can land on an unstable equilibrium although the chain, loaded
            # gradually from rest, stays on a stable one: prefer finer steps that end stable
            if stability(chain, theta, case.force(nu), case.loading, eigenvalue=False,
                         stiffness=False).index == 0:
                return _finish(case, theta, nu, res, analyse, None, 0.0)
            unstable = unstable or (theta, nu, res)
    if unstable is not None:
        theta, nu, res = unstable
        return _finish(case, theta, nu, res, analyse, None, 0.0, unstable_end=True)
    if ok:
        return _finish(case, theta, nu, res, analyse, None, 0.0, note=flagged)
    raise ConvergenceError(_failure(case, res, its))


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
        what = f"axial_force={float(case.given[0]):g}"
    else:
        what = f"force={case.given.tolist()}"
    return (f"equilibrium with {what} (loading {case.loading}) not found: residual {res:.3g} "
            f"after {its} Newton iterations")


def _finish(case: _Case, theta: FloatArray, nu: FloatArray, res: float, analyse: bool,
            guess: FloatArray | None, first: float, note: float = 0.0,
            unstable_end: bool = False) -> Equilibrium:
    chain = case.chain
    f = case.force(nu)
    distance = _jump(theta, guess, first) if guess is not None else note
    status, message = (0, "converged") if distance == 0.0 else (
        1, f"converged {distance:.3g} rad from the guess, after damped steps or more than "
           f"{JUMP_RATIO:g} full Newton steps: possibly another branch")
    if unstable_end:
        status, message = 1, ("converged, but loading in up to 64 steps from the unloaded chain "
                              "ends on an unstable equilibrium: the chain may snap before this "
                              "load; follow it with curve() or search all_equilibria()")
    q = relative_angles(theta)
    tip = tip_position(chain.link_lengths, q)
    if analyse:
        rep = stability(chain, theta, f, case.loading)
        index, mu, kt = rep.index, rep.min_eigenvalue, rep.tangent_stiffness
    else:
        index, mu, kt = -1, float("nan"), float("nan")
    return Equilibrium(chain=chain, joint_angles=q, tip=tip, force=f, loading=case.loading,
                       residual=res, index=index, min_eigenvalue=mu, tangent_stiffness=kt,
                       status=status, message=message)

