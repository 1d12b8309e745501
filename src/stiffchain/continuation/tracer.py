"""The tracer: the state and the kernels shared by every pseudo-arclength path of a roller chain.

A :class:`Tracer` holds the :class:`~stiffchain.mechanics.problem.RollerProblem`, the
control (tip shortening or axial force), the scaled metric in ``(u, lam)``, the step
control (:class:`TraceOptions`) and the work counts; it computes the oriented unit
tangent (the predictor), runs the Newton corrector on a plane or at a control value, and
classifies a solved point as an :class:`~stiffchain.results.Equilibrium`.  :class:`Node`
is one accepted point of a trace.  The step loop (:mod:`stiffchain.continuation.arclength`),
the events (:mod:`stiffchain.continuation.events`) and branch switching
(:mod:`stiffchain.continuation.branching`) all work through it, which is why it has a module
of its own below them.  These names are shared inside the folder; the package's public face
is :mod:`stiffchain.continuation`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import NDArray

from stiffchain.errors import InputError
from stiffchain.mechanics.loading import LoadCase, Potential
from stiffchain.mechanics.newton import NewtonOptions, newton
from stiffchain.mechanics.problem import CorrectorSystem, RollerProblem
from stiffchain.mechanics.stability import Stability, classify
from stiffchain.mechanics.stiffness import tip_stiffness
from stiffchain.model.chain import Chain
from stiffchain.model.kinematics import relative_angles, tip_position, unloaded_tip
from stiffchain.results import Equilibrium, Event

if TYPE_CHECKING:
    from stiffchain.continuation.fast import FastRoller

__all__ = ["Control", "Node", "TraceOptions", "Tracer", "make_tracer"]

FloatArray = NDArray[np.float64]
Control = Literal["dx", "force"]
EXTRA_TOL = 1e-12  # the corrector's extra (dimensionless) equation is met to this


@dataclass(frozen=True)
class TraceOptions:
    """The step control of path following: what a trace accepts, how it steps, when it stops.

    Every field has a default that serves the paper's chains and chains of 2 to 20,000
    links; change one with :func:`dataclasses.replace` and pass it as ``options=`` to
    :func:`~stiffchain.continuation.trace_path`, :func:`~stiffchain.continuation.curve`,
    :func:`~stiffchain.continuation.buckled_branches` and the others.  Step lengths are
    arclengths in the scaled metric (link angles weighted by ``L_i / L``, forces by the
    force scale ``10 mean(k) mean(L) / L^2``).

    Attributes
    ----------
    corrector_tol : float
        Largest joint torque imbalance accepted, relative to that joint's own torques
        (:meth:`~stiffchain.mechanics.problem.RollerProblem.residual_norm`); raised to the
        rounding of sums, ``4 n eps``, on long chains.
    max_corrector : int
        Newton iterations of one correction.
    corrector_reach : float
        Largest change of a link angle (rad) one correction may make before it is refused.
    first_step, min_step, max_step : float
        The first arclength step, the shortest before the trace gives up, and the longest
        (relative to the force scale where the force is larger than it).
    step_growth, step_shrink : float
        Factors of the next step after a correction of at most ``few_iterations`` or at
        least ``many_iterations`` Newton iterations.
    few_iterations, many_iterations : int
        See ``step_growth``.  Counted as :attr:`~stiffchain.mechanics.newton.NewtonResult.
        iterations` counts, the last (settled) correction included: 4 and 7 are the 3 and 6
        of the count that left that correction out (the step sequence is unchanged).
    max_turn : float
        Largest angle (rad, in the scaled metric) between successive tangents.
    max_correction : float
        Largest corrector distance from the predicted point, as a fraction of the step.
    max_eigen_change : float
        Largest change of the smallest reduced eigenvalue in one step, relative to the
        Hessian's size.
    fold_confirm : float
        A step across which the control turns back or the stability index changes is
        accepted only once a step this many times shorter sees the same change (a long
        predictor step over a sharp knee can land on another branch).
    crossing_step : float
        ... and only once a step this short still sees it (near an imperfect bifurcation
        the stable path turns sharply past a nearby unstable branch).
    force_limit : float
        Stop when the tip force exceeds this many force scales (a locked chain).
    stall_steps : int
        Stop when the control moved less than 1e-3 of what was asked in this many steps ...
    stall_force : float
        ... while the tip force, above this many force scales, at least doubled.
    quasi_buckling_fraction : float
        A quasi-buckling event is a positive minimum of the smallest reduced eigenvalue on a
        stable stretch that is at most this fraction of the peaks on both sides.
    max_switches : int
        Branch switches or snaps along one followed curve (:func:`~stiffchain.continuation.curve`).
    snap_step : float
        How far past the point of lost stability (in units of the total length) a snap
        lands (:func:`~stiffchain.continuation.snap_target`).
    """

    corrector_tol: float = 1e-13
    max_corrector: int = 12
    corrector_reach: float = 0.6
    first_step: float = 0.05
    min_step: float = 1e-9
    max_step: float = 0.25
    step_growth: float = 1.3
    step_shrink: float = 0.7
    few_iterations: int = 4
    many_iterations: int = 7
    max_turn: float = 0.35
    max_correction: float = 0.5
    max_eigen_change: float = 0.05
    fold_confirm: float = 4.0
    crossing_step: float = 1e-3
    force_limit: float = 1e4
    stall_steps: int = 40
    stall_force: float = 10.0
    quasi_buckling_fraction: float = 0.5
    max_switches: int = 8
    snap_step: float = 1e-5

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.type == "int":
                ok = isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value >= 1
                if not ok:
                    raise InputError(f"options.{f.name}", value, "must be a positive whole number")
            elif not (isinstance(value, (int, float)) and not isinstance(value, bool) and np.isfinite(value)):
                raise InputError(f"options.{f.name}", value, "must be a finite number")
            elif value <= 0:
                raise InputError(f"options.{f.name}", value, "must be positive")
        if not self.min_step <= self.first_step <= self.max_step:
            raise InputError(
                "options.first_step",
                self.first_step,
                "must lie between options.min_step and options.max_step",
            )


@dataclass(eq=False)
class Node:
    """One accepted point of a trace: ``(u, lam)``, its oriented unit tangent and its classification."""

    u: FloatArray
    lam: float
    # the tangent (size + 1,), unit in the scaled metric, oriented along travel; None once two
    # newer nodes exist (the trace steps from the newest two; the events recompute what they need)
    direction: FloatArray | None
    point: Equilibrium
    target: bool = False
    shape: str = ""
    vector: FloatArray | None = None  # the eigenvector that warm-starts the next point (newest node only)

    def __post_init__(self) -> None:
        if not self.shape:  # given when already known (the compiled path computes it cheaply)
            self.shape = self.point.shape

    @property
    def tangent(self) -> FloatArray:
        """The kept tangent (a node two behind the newest has none: see ``direction``)."""
        if self.direction is None:
            raise RuntimeError("the tangent of an older node is not kept")
        return self.direction


@dataclass(eq=False)
class Tracer:
    """The state of one trace: problem, control, metric, step control, events and work counts."""

    problem: RollerProblem
    control: Control
    weights: FloatArray  # metric weights (size + 1,)
    loading: Literal["position", "roller"]
    newton_iterations: int = 0
    x0: float = 0.0
    events: list[Event] = field(default_factory=list)
    last_vector: FloatArray | None = None
    force_scale: float = 1.0
    options: TraceOptions = field(default_factory=TraceOptions)
    fast: FastRoller | None = field(default=None, repr=False)  # the compiled path (long chains)

    def fresh(self) -> Tracer:
        """A tracer of the same problem and control with no events and no work done."""
        return Tracer(
            self.problem,
            self.control,
            self.weights,
            self.loading,
            x0=self.x0,
            force_scale=self.force_scale,
            options=self.options,
            fast=self.fast,
        )

    @property
    def unit(self) -> float:
        """The size of the control: the total length (``dx``) or the force scale (``force``)."""
        return self.force_scale if self.control == "force" else self.problem.chain.total_length

    @property
    def tol(self) -> float:
        """Corrector tolerance: ``options.corrector_tol``, or the rounding of sums over long chains."""
        return max(self.options.corrector_tol, 4.0 * self.problem.chain.n * float(np.finfo(float).eps))

    # control value and its gradient in (u, lam)
    def value(self, u: FloatArray, lam: float) -> float:
        if self.control == "force":
            return lam
        known = self.fast.cached(u, lam) if self.fast is not None else None
        if known is not None:
            return self.x0 - known.tip_x
        return self.x0 - float(np.dot(self.problem.chain.link_lengths, np.cos(u[:-1])))

    def gradient(self, u: FloatArray, lam: float) -> tuple[FloatArray, float]:
        if self.control == "force":
            return np.zeros(u.size), 1.0
        known = self.fast.cached(u, lam) if self.fast is not None else None
        if known is not None and known.jx is not None:  # L sin(theta), made by the factorisation
            return np.append(known.jx, 0.0), 0.0
        sines = np.sin(u[:-1]) if known is None else known.s
        g = np.append(self.problem.chain.link_lengths * sines, 0.0)
        return g, 0.0

    def potential(
        self, u: FloatArray, lam: float, loading: Literal["position", "roller"] | None = None
    ) -> tuple[Potential, FloatArray]:
        """The point ``(u, lam)`` through the core's loading seam: its potential and multipliers.

        ``loading`` (default the tracer's): ``"position"``, the tip held at its point (both
        force components are reactions: ``control="dx"``), or ``"roller"``, the tip on its
        roller line under the dead axial force ``lam`` (``fy`` the reaction:
        ``control="force"``).  The Hessian of either is that of the total tip force
        ``(lam, -nu)``.
        """
        chain, theta = self.problem.chain, u[:-1]
        y_line = self.problem.y_line
        if (loading or self.loading) == "position":
            tip = (float(tip_position(chain.link_lengths, relative_angles(theta))[0]), y_line)
            return Potential(chain, LoadCase("pinned", point=tip)), -self.problem.force(u, lam)
        case = LoadCase("roller", force=(lam, 0.0), point=(self.x0, y_line))
        return Potential(chain, case), np.array([u[-1]])

    def hessian_size(self, u: FloatArray, lam: float) -> float:
        """A bound on the norm of the Hessian of the energy at ``(u, lam)`` (the eigenvalue scale)."""
        if self.fast is not None:
            known = self.fast.point(u, lam)
            self.fast.factored(known)
            return known.hessian_size
        potential, nu = self.potential(u, lam)
        d, e = potential.hessian(u[:-1], nu)
        return float(np.abs(d).max() + 2.0 * np.abs(e).max(initial=0.0))

    def shape_of(self, u: FloatArray, lam: float, point: Equilibrium) -> str:
        """The shape label of ``point`` (at ``(u, lam)``): :attr:`Equilibrium.shape`."""
        if self.fast is not None:
            return self.fast.shape(self.fast.point(u, lam))
        return point.shape

    def rate(self, u: FloatArray, lam: float, direction: FloatArray) -> float:
        """The rate of the control along ``direction`` (in ``(u, lam)``) at ``(u, lam)``: ``dc/ds``
        along a tangent (without the gradient vector where the compiled path has its entries)."""
        if self.control == "dx" and self.fast is not None:
            known = self.fast.cached(u, lam)
            if known is not None and known.jx is not None:  # the gradient is [L sin(theta), 0, 0]
                return self.fast.dot(known.jx, direction)
        gu, gl = self.gradient(u, lam)
        return float(np.dot(gu, direction[:-1]) + gl * direction[-1])

    def distance(self, u_a: FloatArray, lam_a: float, u_b: FloatArray, lam_b: float) -> float:
        """The distance of the points ``(u_a, lam_a)`` and ``(u_b, lam_b)`` in the scaled metric."""
        if self.fast is not None:
            return float(self.fast.k["weighted_distance"](self.weights, u_a, float(lam_a), u_b, float(lam_b)))
        moved = np.append(u_a - u_b, lam_a - lam_b)
        return float(np.sqrt(self.dot(moved, moved)))

    def dot(self, a: FloatArray, b: FloatArray) -> float:
        if self.fast is not None:
            return self.fast.weighted_dot(self.weights, a, b)
        return float(np.dot(self.weights * a, b))

    def tangent(self, u: FloatArray, lam: float, previous: FloatArray) -> FloatArray:
        if self.fast is not None:
            return self.fast.tangent(self, u, lam, previous)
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
    ) -> tuple[FloatArray, float] | None:
        """Newton on ``R = 0, extra = 0`` from ``(u, lam)``; None if it fails.

        The core Newton (:func:`stiffchain.mechanics.newton.newton`) on the
        :class:`~stiffchain.mechanics.problem.CorrectorSystem`: full steps (a corrector
        that needs damping is off its branch: the step loop shortens the step instead), at
        most ``options.max_corrector`` of them, none moving a link angle farther than
        ``options.corrector_reach`` from the start.  ``extra`` is dimensionless (``row``
        its gradient).  Converged when every joint's torque imbalance is below :attr:`tol`
        of that joint's torques and ``|extra| <= EXTRA_TOL``; the next correction is then
        applied unless it raises the residual above that (at a singular point, where further
        steps only wander), and Newton stops.  The linear solves skip their own residual
        check; if Newton fails that way it is run again with checked (refined) solves.
        """
        opts = self.options
        system = CorrectorSystem(self.problem, extra, row, extra_scale=EXTRA_TOL / self.tol)
        theta, z = u[:-1], np.array([u[-1], lam])
        for check in (False, True):
            control = NewtonOptions(
                tol=self.tol,
                max_iter=opts.max_corrector,
                max_angle_step=float("inf"),
                line_search=False,
                settled_step=float("inf"),  # met the tolerance: one more (guarded) correction
                max_travel=opts.corrector_reach,
                check_solves=check,
            )
            out = newton(system, theta, z, control)
            self.newton_iterations += out.iterations
            if out.converged:
                return np.append(out.theta, out.z[0]), float(out.z[1])
        return None

    def equilibrium(
        self,
        u: FloatArray,
        lam: float,
        guess: FloatArray | None = None,
        *,
        light: bool = False,
    ) -> Equilibrium:
        """The classified point with its loaded stiffness matrix (the core's
        :func:`~stiffchain.mechanics.stiffness.tip_stiffness`); the tangent stiffness
        ``d fx / d x`` at fixed ``y`` is its ``xx`` entry, the slope of the path where the
        path is smooth (they agree to rounding).

        ``light=True`` skips the stability analysis (``index = -1``): for bisections that
        only look at the shape.
        """
        if self.fast is not None:
            return self._fast_equilibrium(self.fast, u, lam, guess, light)
        prob = self.problem
        chain = prob.chain
        theta = u[:-1]
        force = prob.force(u, lam)
        # the residual reported is the core's one norm of the point's potential (the
        # corrector converges on RollerProblem.residual_norm, which is not reported)
        potential, nu = self.potential(u, lam)
        q = relative_angles(theta)
        tip = potential.tip(theta)
        residual = potential.residual_norm(theta, nu)
        if light:
            return Equilibrium(
                chain=chain,
                joint_angles=q,
                tip=tip,
                force=force,
                loading=self.loading,
                residual=residual,
                index=-1,
            )
        rep = classify(potential, theta, nu, guess=guess)
        stiffness = tip_stiffness(potential, theta, nu).matrix
        return self._classified(chain, q, tip, force, residual, rep, stiffness)

    def _fast_equilibrium(
        self, fast: FastRoller, u: FloatArray, lam: float, guess: FloatArray | None, light: bool
    ) -> Equilibrium:
        """:meth:`equilibrium` by the compiled kernels (the same numbers to rounding)."""
        prob = self.problem
        chain = prob.chain
        p = fast.point(u, lam)
        theta = u[:-1]
        force = prob.force(u, lam)
        q = relative_angles(theta)
        tip = np.array([p.tip_x, p.tip_y])
        residual = max(p.core_norm, abs(p.y_gap) / chain.total_length)
        if light:
            return Equilibrium(
                chain=chain,
                joint_angles=q,
                tip=tip,
                force=force,
                loading=self.loading,
                residual=residual,
                index=-1,
            )
        rep = fast.classify(self, p, guess)
        stiffness = fast.stiffness(p)
        if stiffness is None:
            potential, nu = self.potential(u, lam)
            stiffness = tip_stiffness(potential, theta, nu).matrix
        return self._classified(chain, q, tip, force, residual, rep, stiffness)

    def _classified(
        self,
        chain: Chain,
        q: FloatArray,
        tip: FloatArray,
        force: FloatArray,
        residual: float,
        rep: Stability,
        stiffness: FloatArray,
    ) -> Equilibrium:
        """The classified point both builders return; its eigenvector warm-starts the next one."""
        self.last_vector = rep.eigenvector
        return Equilibrium(
            chain=chain,
            joint_angles=q,
            tip=tip,
            force=force,
            loading=self.loading,
            residual=residual,
            index=rep.index,
            min_eigenvalue=rep.min_eigenvalue,
            tangent_stiffness=float(stiffness[0, 0]),
            stiffness_matrix=stiffness,
        )

    def on_plane(self, u: FloatArray, lam: float, normal: FloatArray) -> tuple[FloatArray, float] | None:
        wn = self.weights * normal
        base = np.append(u, lam)
        if self.fast is not None:
            return self.fast.correct(self, u, lam, "plane", plane=(wn, base))

        def extra(uu: FloatArray, ll: float) -> float:
            return float(np.dot(wn, np.append(uu, ll) - base))

        return self.correct(u, lam, extra, lambda uu, ll: (wn[:-1], float(wn[-1])))

    def at_value(self, u: FloatArray, lam: float, value: float) -> tuple[FloatArray, float] | None:
        if self.fast is not None:
            return self.fast.correct(self, u, lam, "value", value=value)
        unit = self.unit

        def row(uu: FloatArray, ll: float) -> tuple[FloatArray, float]:
            gu, gl = self.gradient(uu, ll)
            return gu / unit, gl / unit

        return self.correct(u, lam, lambda uu, ll: (self.value(uu, ll) - value) / unit, row)


def _scale_force(chain: Chain) -> float:
    k = chain.joint_stiffness
    return float(10.0 * np.mean(k) * np.mean(chain.link_lengths) / chain.total_length**2)


def make_tracer(chain: Chain, control: Control, options: TraceOptions | None = None) -> Tracer:
    """The tracer of a roller chain under ``control``, with its metric and force scale."""
    if control not in ("dx", "force"):
        raise InputError("control", control, "must be 'dx' or 'force'")
    if chain.tip != "roller":
        raise InputError("chain.tip", chain.tip, "path following needs the tip on a roller")
    y0 = float(unloaded_tip(chain)[1])
    problem = RollerProblem(chain, y0)
    sf = _scale_force(chain)
    weights = np.concatenate([chain.link_lengths / chain.total_length, [1.0 / sf**2, 1.0 / sf**2]])
    loading: Literal["position", "roller"] = "position" if control == "dx" else "roller"
    if options is None:
        options = TraceOptions()
    elif not isinstance(options, TraceOptions):
        raise InputError("options", options, "must be a stiffchain.continuation.TraceOptions")
    tracer = Tracer(
        problem,
        control,
        weights,
        loading,
        x0=float(unloaded_tip(chain)[0]),
        force_scale=sf,
        options=options,
    )
    tracer.fast = _fast_roller(tracer)
    return tracer


def _fast_roller(tracer: Tracer) -> FastRoller | None:
    """The compiled path for a chain of at least :data:`~stiffchain.continuation.kernels.MIN_LINKS`
    links when numba is there (and not turned off); None keeps the numpy path."""
    from stiffchain.continuation import kernels

    if tracer.problem.chain.n < kernels.min_links():
        return None
    compiled = kernels.load()
    if compiled is None:
        return None
    from stiffchain.continuation.fast import FastRoller

    return FastRoller(compiled, tracer)
