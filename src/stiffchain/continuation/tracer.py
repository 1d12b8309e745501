"""The tracer: the state and the kernels shared by every pseudo-arclength path of a roller chain.

A :class:`_Tracer` holds the :class:`~stiffchain.mechanics.problem.RollerProblem`, the
control (tip shortening or axial force), the scaled metric in ``(u, lam)`` and the work
counts; it computes the oriented unit tangent (the predictor), runs the Newton corrector
on a plane or at a control value, and classifies a solved point as an
:class:`~stiffchain.results.Equilibrium`.  :class:`_Node` is one accepted point of a trace.
The step loop (:mod:`stiffchain.continuation.arclength`), the events
(:mod:`stiffchain.continuation.events`) and
branch switching (:mod:`stiffchain.continuation.branching`) all work through it, which is why it has
a module of its own below them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from stiffchain.errors import ConvergenceError, InputError
from stiffchain.mechanics.problem import RollerProblem
from stiffchain.mechanics.stability import lagrangian_hessian, stability, tangent_stiffness
from stiffchain.model.chain import Chain
from stiffchain.model.kinematics import relative_angles, unloaded_tip
from stiffchain.results import Equilibrium, Event

__all__: list[str] = []

FloatArray = NDArray[np.float64]
Control = Literal["dx", "force"]
CORRECTOR_TOL = 1e-13  # largest relative joint torque imbalance (RollerProblem.residual_norm) accepted
MAX_CORRECTOR = 12
SETTLED = 1e-8  # a Newton step this small (rad, and force scales) leaves only rounding for the next


@dataclass
class _Node:
    u: FloatArray
    lam: float
    tangent: FloatArray  # (size + 1,), unit in the scaled metric, oriented along travel
    point: Equilibrium
    target: bool = False
    shape: str = ""
    vector: FloatArray | None = None

    def __post_init__(self) -> None:
        self.shape = self.point.shape


@dataclass
class _Tracer:
    problem: RollerProblem
    control: Control
    weights: FloatArray  # metric weights (size + 1,)
    loading: Literal["position", "roller"]
    newton_iterations: int = 0
    x0: float = 0.0
    events: list[Event] = field(default_factory=list)
    last_vector: FloatArray | None = None
    force_scale: float = 1.0

    @property
    def unit(self) -> float:
        """The size of the control: the total length (``dx``) or the force scale (``force``)."""
        return self.force_scale if self.control == "force" else self.problem.chain.total_length

    @property
    def tol(self) -> float:
        """Corrector tolerance: :data:`CORRECTOR_TOL`, or the rounding of sums over long chains."""
        return max(CORRECTOR_TOL, 4.0 * self.problem.chain.n * float(np.finfo(float).eps))

    # control value and its gradient in (u, lam)
    def value(self, u: FloatArray, lam: float) -> float:
        if self.control == "force":
            return lam
        return self.x0 - float(np.dot(self.problem.chain.link_lengths, np.cos(u[:-1])))

    def gradient(self, u: FloatArray, lam: float) -> tuple[FloatArray, float]:
        if self.control == "force":
            return np.zeros(u.size), 1.0
        g = np.append(self.problem.chain.link_lengths * np.sin(u[:-1]), 0.0)
        return g, 0.0

    def hessian_size(self, u: FloatArray, lam: float) -> float:
        """A bound on the norm of the Hessian of the energy at ``(u, lam)`` (the eigenvalue scale)."""
        d, e = lagrangian_hessian(self.problem.chain, u[:-1], self.problem.force(u, lam))
        return float(np.abs(d).max() + 2.0 * np.abs(e).max(initial=0.0))

    def dot(self, a: FloatArray, b: FloatArray) -> float:
        return float(np.dot(self.weights * a, b))

    def tangent(self, u: FloatArray, lam: float, previous: FloatArray) -> FloatArray:
        wp = self.weights * previous
        du, dl = self.problem.solve(u, lam, wp[:-1], float(wp[-1]), np.zeros(u.size), 1.0)
        t = np.append(du, dl)
        t /= np.sqrt(self.dot(t, t))
        if self.dot(t, previous) < 0:
            t = -t
        return t

    def correct(
        self,
        u: FloatArray,
        lam: float,
        extra: Callable[[FloatArray, float], float],
        row: Callable[[FloatArray, float], tuple[FloatArray, float]],
        limit: float = 0.6,
    ) -> tuple[FloatArray, float] | None:
        """Newton on ``R = 0, extra = 0`` from ``(u, lam)``; None if it fails.

        ``extra`` is dimensionless (``row`` its gradient).  Converged when every joint's
        torque imbalance is below :attr:`tol` of that joint's torques, ``|extra| <= 1e-12``
        and Newton gains no more: the last step was at most :data:`SETTLED` (the next would
        be rounding) or it did not lower the residual tenfold; a further step that spoils a
        converged point (at a singular point, where steps only wander) is undone.
        The linear solves skip their own residual check; if Newton fails that way it is
        run again with checked (refined) solves.
        """
        for check in (False, True):
            solved = self._newton(u, lam, extra, row, limit, check)
            if solved is not None:
                return solved
        return None

    def _newton(
        self,
        u: FloatArray,
        lam: float,
        extra: Callable[[FloatArray, float], float],
        row: Callable[[FloatArray, float], tuple[FloatArray, float]],
        limit: float,
        check: bool,
    ) -> tuple[FloatArray, float] | None:
        prob = self.problem
        u, lam = u.copy(), float(lam)
        start = u[:-1].copy()
        tol = self.tol
        last = np.inf  # size of the last Newton step
        before = np.inf  # residual before it
        kept: tuple[FloatArray, float] | None = None  # a converged point that Newton may still improve
        for _ in range(MAX_CORRECTOR):
            r = prob.residual(u, lam)
            res = prob.residual_norm(u, lam, r)
            ex = extra(u, lam)
            if not np.isfinite(res):
                return kept
            if res <= tol and abs(ex) <= 1e-12:
                # go on while Newton still gains (one step short of rounding is not enough)
                if last <= SETTLED or res > 0.1 * before:
                    return u, lam
                kept = (u, lam)
            elif kept is not None:  # the extra step spoiled a converged point (a singular direction)
                return kept
            before = res
            ru, rl = row(u, lam)
            try:
                du, dl = prob.solve(u, lam, ru, rl, -r, -ex, check=check)
            except ConvergenceError:
                return kept
            self.newton_iterations += 1
            u, lam = u + du, lam + dl
            last = max(
                float(np.abs(du[:-1]).max()),
                abs(float(du[-1])) / self.force_scale,
                abs(dl) / self.force_scale,
            )
            if not np.isfinite(last) or float(np.abs(u[:-1] - start).max()) > limit:
                return kept
        res = prob.residual_norm(u, lam)
        if res <= 100 * tol and abs(extra(u, lam)) <= 1e-10:
            return u, lam
        return kept

    def equilibrium(
        self,
        u: FloatArray,
        lam: float,
        guess: FloatArray | None = None,
        tangent: FloatArray | None = None,
        *,
        light: bool = False,
    ) -> Equilibrium:
        """The classified point; with the path ``tangent`` its stiffness is ``dfx/ds / (dx/ds)``.

        ``light=True`` skips the stability analysis (``index = -1``): for bisections that
        only look at the shape.
        """
        prob = self.problem
        chain = prob.chain
        theta = u[:-1]
        force = prob.force(u, lam)
        if light:
            q = relative_angles(theta)
            tip = np.array(
                [
                    float(np.dot(chain.link_lengths, np.cos(theta))),
                    float(np.dot(chain.link_lengths, np.sin(theta))),
                ]
            )
            return Equilibrium(
                chain=chain,
                joint_angles=q,
                tip=tip,
                force=force,
                loading=self.loading,
                residual=prob.residual_norm(u, lam),
                index=-1,
            )
        rep = stability(chain, theta, force, self.loading, guess=guess, stiffness=tangent is None)
        kt = rep.tangent_stiffness
        if tangent is not None:
            dx_ds = float(np.dot(-chain.link_lengths * np.sin(theta), tangent[:-2]))
            kt = float(tangent[-1]) / dx_ds if dx_ds != 0.0 else float("inf")
            if not np.isfinite(kt) or abs(dx_ds) <= 1e-9 * chain.total_length * float(
                np.abs(tangent[:-2]).max(initial=0.0)
            ):
                kt = tangent_stiffness(chain, theta, force)
        self.last_vector = rep.eigenvector
        q = relative_angles(theta)
        tip = np.array(
            [
                float(np.dot(chain.link_lengths, np.cos(theta))),
                float(np.dot(chain.link_lengths, np.sin(theta))),
            ]
        )
        return Equilibrium(
            chain=chain,
            joint_angles=q,
            tip=tip,
            force=force,
            loading=self.loading,
            residual=prob.residual_norm(u, lam),
            index=rep.index,
            min_eigenvalue=rep.min_eigenvalue,
            tangent_stiffness=kt,
        )

    def on_plane(self, u: FloatArray, lam: float, normal: FloatArray) -> tuple[FloatArray, float] | None:
        wn = self.weights * normal
        base = np.append(u, lam)

        def extra(uu: FloatArray, ll: float) -> float:
            return float(np.dot(wn, np.append(uu, ll) - base))

        return self.correct(u, lam, extra, lambda uu, ll: (wn[:-1], float(wn[-1])))

    def at_value(self, u: FloatArray, lam: float, value: float) -> tuple[FloatArray, float] | None:
        unit = self.unit

        def row(uu: FloatArray, ll: float) -> tuple[FloatArray, float]:
            gu, gl = self.gradient(uu, ll)
            return gu / unit, gl / unit

        return self.correct(u, lam, lambda uu, ll: (self.value(uu, ll) - value) / unit, row)


def _scale_force(chain: Chain) -> float:
    k = chain.joint_stiffness
    return float(10.0 * np.mean(k) * np.mean(chain.link_lengths) / chain.total_length**2)


def _tracer(chain: Chain, control: Control) -> _Tracer:
    if control not in ("dx", "force"):
        raise InputError("control", control, "must be 'dx' or 'force'")
    if chain.tip != "roller":
        raise InputError("chain.tip", chain.tip, "path following needs the tip on a roller")
    y0 = float(unloaded_tip(chain)[1])
    problem = RollerProblem(chain, y0)
    sf = _scale_force(chain)
    weights = np.concatenate([chain.link_lengths / chain.total_length, [1.0 / sf**2, 1.0 / sf**2]])
    loading: Literal["position", "roller"] = "position" if control == "dx" else "roller"
    return _Tracer(problem, control, weights, loading, x0=float(unloaded_tip(chain)[0]), force_scale=sf)
