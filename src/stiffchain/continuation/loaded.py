"""Load-controlled path following under general loads: the load factor ``lam`` grows from 0.

The equilibria of ``Potential(chain, case.scaled(lam))`` form curves in ``(theta, nu, lam)``
(``theta`` the absolute link angles, ``nu`` the tip reactions).  :func:`load_path` follows
the chain's history as ``lam`` grows from the unloaded state: pseudo-arclength continuation
(tangent predictor, Newton corrector on the plane orthogonal to the tangent), every Newton
step one O(n) bordered solve of

.. math:: \\begin{bmatrix} H & B^T & g_\\lambda \\\\ B & C & c_\\lambda \\\\
          t_\\theta^T & t_\\nu^T & t_\\lambda \\end{bmatrix},

``[[H, B^T], [B, C]]`` the potential's KKT matrix (``C`` its corner, non-zero only with axial
springs under a held tip) and ``(g_lambda, c_lambda)`` from
:meth:`~stiffchain.mechanics.loading.Potential.load_derivative`.  The corrector is the one
Newton (:func:`stiffchain.mechanics.newton.newton`) on a
:class:`~stiffchain.mechanics.newton.BorderedSystem`.

Under load control the chain stays on stable states, so where the followed path loses
stability the history leaves it:

``fold``
    ``lam`` reaches a maximum along the path (the ``lam`` part of the tangent changes sign;
    refined by Brent's method on it); the chain then ``jump`` s: it lands
    (:func:`stiffchain.mechanics.landing.land_from`) on a stable state just past that load
    and the path goes on from there;
``bifurcation``
    the stability index changes while ``lam`` keeps growing (refined by Brent's method on
    the smallest reduced eigenvalue); the path steps off along the null vector (both
    signs), corrects on the plane orthogonal to it, and goes on along a side that is stable
    (automatic branch switching).  Where both sides are stable (a symmetric pitchfork) it
    takes the side whose first non-negligible mode entry is positive; where none is (a
    subcritical bifurcation) the chain jumps as at a fold.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace

import numpy as np
from numpy.typing import NDArray

from stiffchain.errors import ConvergenceError, InputError
from stiffchain.linalg.bordered import bordered_solve, inverse_iteration, matrix_scale
from stiffchain.linalg.threads import one_blas_thread
from stiffchain.mechanics.landing import critical_direction, land_from
from stiffchain.mechanics.loading import LoadCase, Potential
from stiffchain.mechanics.newton import BorderedMatrix, KKTSystem, NewtonOptions, newton
from stiffchain.mechanics.stability import Stability, classify
from stiffchain.mechanics.stiffness import cartesian_stiffness
from stiffchain.model.chain import Chain
from stiffchain.model.kinematics import absolute_angles, relative_angles
from stiffchain.model.limits import MAGNITUDE_RANGE
from stiffchain.results import CartesianStiffness, LoadedState, LoadEvent, LoadPath, Status

__all__ = ["LoadPathOptions", "load_path", "loaded_equilibrium"]

FloatArray = NDArray[np.float64]
EXTRA_TOL = 1e-12  # the corrector's plane (or load) equation is met to this (metric units)
REFINE_TOL = 1e-9  # Brent's tolerance on the fraction of a segment at an event (a short step: lam to ~1e-12)
REFINE_ITERATIONS = 100
LOAD_SLACK = 1e-9  # a step's load change may go against both its tangents by this fraction of lam
STRETCH = 1.3  # a step may stretch by this factor to land on load_max
SINGULAR = "the tip stiffness is singular here (a critical point, or passive joints free the tip)"
LOAD_STEP_MARGIN = 1.5  # a step moves lam by at most this many nominal load steps
MODE_ENTRY = 1e-6  # a mode entry below this times the largest is negligible (the side rule)
NULL_SHIFT = -1e-9  # inverse iteration for a null vector is shifted by this times the Hessian's scale
NULL_ITERATIONS = 3  # inverse iterations for a null vector
POTENTIALS_KEPT = 4  # potentials of the family kept for reuse
START_BEND = 0.05  # rad: the bend given to a straight chain whose held tip it cannot reach straight


@dataclass(frozen=True)
class LoadPathOptions:
    """Step control of :func:`load_path` (lengths in the scaled metric: link angles weighted by
    ``L_j / L``, reactions by the force scale, the load factor by ``load_max``).

    Attributes
    ----------
    corrector_tol : float
        :meth:`~stiffchain.mechanics.loading.Potential.residual_norm` accepted (raised to
        ``4 n eps`` on long chains).
    max_corrector : int
        Newton iterations of one correction.
    corrector_reach : float
        Largest change of a link angle (rad) one correction may make.
    first_step, min_step, max_step : float
        First arclength step, the shortest before the path gives up, the longest.
    step_growth, step_shrink : float
        Next step after a correction of at most ``few_iterations`` / at least
        ``many_iterations`` Newton iterations.
    few_iterations, many_iterations : int
        See ``step_growth``.
    max_turn : float
        Largest angle (rad, scaled metric) between successive tangents.
    max_correction : float
        Largest corrector distance from the predicted point, as a fraction of the step.
    confirm_step : float
        A fold or change of index seen by a longer step is seen again by steps four times
        shorter down to this length before it is refined (a long step over a sharp knee can
        land on another branch).
    switch_step : float
        First step off a bifurcation (halved until the corrector lands off the path).
    jump_offset : float
        A jump lands at ``lam * (1 + jump_offset)`` past the fold or bifurcation (at the
        exact load the lost state is still a neutral equilibrium).
    max_events : int
        Jumps and branch switches along one path at most.
    step_allowance : int
        Accepted steps a path may take per nominal step (steps shrink near events).
    """

    corrector_tol: float = 1e-12
    max_corrector: int = 12
    corrector_reach: float = 0.6
    first_step: float = 0.02
    min_step: float = 1e-9
    max_step: float = 0.1
    step_growth: float = 1.3
    step_shrink: float = 0.7
    few_iterations: int = 4
    many_iterations: int = 7
    max_turn: float = 0.35
    max_correction: float = 0.5
    confirm_step: float = 1e-3
    switch_step: float = 0.02
    jump_offset: float = 1e-6
    max_events: int = 20
    step_allowance: int = 20

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
                raise InputError(f"options.{f.name}", value, "must be a finite number")
            if value <= 0:
                raise InputError(f"options.{f.name}", value, "must be positive")
        if not self.min_step <= self.first_step <= self.max_step:
            raise InputError("options.first_step", self.first_step, "must lie between min_step and max_step")


@dataclass(frozen=True, eq=False)
class _Family:
    """The one-parameter family ``Potential(chain, case.scaled(lam))`` and its scaled metric."""

    chain: Chain
    case: LoadCase
    load_unit: float  # the metric's unit of lam (load_max)
    weights: FloatArray  # (n + m + 1,)
    tol: float
    cache: dict[float, Potential] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return self.chain.n

    @property
    def m(self) -> int:
        return self.case.constraint_count

    def potential(self, lam: float) -> Potential:
        """``Potential(chain, case.scaled(lam))``; the last few are kept (a Newton step asks for
        the same one several times, and weight makes each cost O(n) to build)."""
        found = self.cache.get(lam)
        if found is None:
            found = Potential(self.chain, self.case.scaled(lam))
            if len(self.cache) >= POTENTIALS_KEPT:
                self.cache.pop(next(iter(self.cache)))
            self.cache[lam] = found
        return found

    def load_column(self, pot: Potential, theta: FloatArray, nu: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``d(gradient, constraints)/d lam`` at a point of ``pot`` (a member of the family)."""
        return pot.load_derivative(theta, nu, self.case)

    def dot(self, a: FloatArray, b: FloatArray) -> float:
        return float(np.sum(self.weights * a * b))  # not BLAS: its threads stall on a busy machine

    def kkt(
        self, theta: FloatArray, nu: FloatArray, lam: float
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """``d, e, B, corner, g_lam, c_lam`` at one point."""
        pot = self.potential(lam)
        d, e = pot.hessian(theta, nu)
        b = pot.constraint_rows(theta, nu)
        corner = pot.corner(theta)
        dg, dc = self.load_column(pot, theta, nu)
        return d, e, b, corner, dg, dc

    def extended(self, theta: FloatArray, nu: FloatArray, lam: float, row: FloatArray) -> BorderedMatrix:
        """``[[H, B^T, g_lam], [B, corner, c_lam], row]`` as a bordered tridiagonal matrix."""
        d, e, b, corner, dg, dc = self.kkt(theta, nu, lam)
        n, m = self.n, self.m
        c = np.column_stack([b.T, dg]) if m else dg[:, None]
        r = np.vstack([b, row[:n]]) if m else row[None, :n]
        top = np.column_stack([corner, dc]) if m else np.zeros((0, 1))
        corner_ext = np.vstack([top, row[n:]])
        return BorderedMatrix(d, e, c, r, corner_ext)

    def tangent(self, theta: FloatArray, nu: FloatArray, lam: float, previous: FloatArray) -> FloatArray:
        """The unit tangent (scaled metric) at a point, oriented along ``previous``."""
        mat = self.extended(theta, nu, lam, self.weights * previous)
        rhs = np.zeros(self.m + 1)
        rhs[-1] = 1.0
        x, z = bordered_solve(mat.d, mat.e, mat.c, mat.r, mat.corner, np.zeros(self.n), rhs)
        t = np.concatenate([x, z])
        size = np.sqrt(self.dot(t, t))
        if not np.isfinite(size) or size == 0.0:
            raise ConvergenceError("the path's tangent is not defined here")
        t /= size
        return t if self.dot(t, previous) >= 0 else -t

    def correct(
        self, x0: FloatArray, extra: Callable[[FloatArray], float], row: FloatArray, options: LoadPathOptions
    ) -> tuple[FloatArray, int] | None:
        """Newton on ``R = 0, extra = 0`` from ``x0 = (theta, nu, lam)``; the point and the iterations."""
        system = _Corrector(self, extra, row, EXTRA_TOL / self.tol)
        n = self.n
        used = 0
        for check in (False, True):
            control = NewtonOptions(
                tol=self.tol,
                max_iter=int(options.max_corrector),
                max_angle_step=float("inf"),
                line_search=False,
                settled_step=float("inf"),
                max_travel=options.corrector_reach,
                check_solves=check,
            )
            out = newton(system, x0[:n], x0[n:], control)
            used += out.iterations
            if out.converged:
                return np.concatenate([out.theta, out.z]), used
        return None

    def on_plane(
        self, xp: FloatArray, normal: FloatArray, options: LoadPathOptions
    ) -> tuple[FloatArray, int] | None:
        """The point of the path on the plane through ``xp`` orthogonal to ``normal``."""
        wn = self.weights * normal
        return self.correct(xp, lambda x: float(np.sum(wn * (x - xp))), wn, options)

    def at_load(self, xp: FloatArray, lam: float, options: LoadPathOptions) -> tuple[FloatArray, int] | None:
        """The point of the path at the load factor ``lam`` near ``xp``."""
        row = np.zeros(xp.size)
        row[-1] = 1.0 / self.load_unit
        return self.correct(xp, lambda x: (float(x[-1]) - lam) / self.load_unit, row, options)


@dataclass(frozen=True, eq=False)
class _Corrector:
    """The corrector's equations as a :class:`~stiffchain.mechanics.newton.BorderedSystem`:
    ``theta`` and ``z = (nu, lam)``; the equilibrium plus one scalar equation ``extra``."""

    family: _Family
    extra: Callable[[FloatArray], float]
    row: FloatArray  # gradient of extra in (theta, nu, lam)
    extra_scale: float

    @property
    def link_lengths(self) -> FloatArray:
        return self.family.chain.link_lengths

    def residual(self, theta: FloatArray, z: FloatArray) -> tuple[FloatArray, FloatArray]:
        nu, lam = z[:-1], float(z[-1])
        pot = self.family.potential(lam)
        x = np.concatenate([theta, z])
        gaps = pot.constraints(theta, nu) if self.family.m else np.zeros(0)  # a free tip has none
        h = np.append(gaps, self.extra(x))
        return pot.gradient(theta, nu), h

    def jacobian(self, theta: FloatArray, z: FloatArray) -> BorderedMatrix:
        return self.family.extended(theta, z[:-1], float(z[-1]), self.row)

    def norm(self, theta: FloatArray, z: FloatArray) -> float:
        nu, lam = z[:-1], float(z[-1])
        x = np.concatenate([theta, z])
        res = self.family.potential(lam).residual_norm(theta, nu)
        return max(res, abs(self.extra(x)) / self.extra_scale)


@dataclass(eq=False)
class _Node:
    """One accepted point: ``x = (theta, nu, lam)``, its oriented tangent, its classification."""

    x: FloatArray
    tangent: FloatArray
    stability: Stability

    def lam(self) -> float:
        return float(self.x[-1])


@dataclass(eq=False)
class _Walk:
    """The work of one call of :func:`load_path` (work counts; the states built)."""

    family: _Family
    options: LoadPathOptions
    steps: int
    newton_iterations: int = 0
    accepted: int = 0

    def split(self, x: FloatArray) -> tuple[FloatArray, FloatArray, float]:
        n, m = self.family.n, self.family.m
        return x[:n], x[n : n + m], float(x[-1])

    def classify(self, x: FloatArray, guess: FloatArray | None = None) -> Stability:
        theta, nu, lam = self.split(x)
        return classify(self.family.potential(lam), theta, nu, guess=guess)

    def state(self, x: FloatArray, stab: Stability, message: str = "converged") -> LoadedState:
        theta, nu, lam = self.split(x)
        pot = self.family.potential(lam)
        stiffness: CartesianStiffness | None = None
        try:
            stiffness = cartesian_stiffness(pot, theta, nu)
        except (ConvergenceError, np.linalg.LinAlgError):  # a singular tip block: no stiffness here
            stiffness = None
        residual = pot.residual_norm(theta, nu)
        ok = residual <= 10.0 * self.family.tol
        # inf entries are a straight rigid chain's stiffness along its axis; nan is 0 / 0 at a critical point
        if stiffness is None or stiffness.compliance is None or np.isnan(stiffness.matrix).any():
            message = f"{message}; {SINGULAR}"
        clamped = self.family.case.tip == "clamped"
        return LoadedState(
            chain=self.family.chain,
            load_factor=lam,
            theta=theta.copy(),
            joint_angles=relative_angles(theta),
            extensions=pot.extensions(theta, nu),
            tip=pot.tip(theta, nu),
            tip_angle=float(pot.tip_angle(theta)),
            tip_force=pot.tip_force(nu),
            reactions=nu.copy(),
            residual=residual,
            index=stab.index,
            min_eigenvalue=stab.min_eigenvalue,
            stiffness=stiffness,
            reaction_moment=pot.reaction_moment(nu) if clamped else None,
            status=Status.SUCCESS if ok else Status.UNCERTAIN,
            message=message if ok else f"residual {residual:.3g} above the tolerance",
        )


def _metric(chain: Chain, case: LoadCase, load_max: float) -> FloatArray:
    """Weights of the scaled metric: ``L_j / L`` per angle, ``1 / F^2`` per force reaction
    (``1 / (F L)^2`` for a moment), ``1 / load_max^2`` for the load factor."""
    lengths = chain.link_lengths
    total = chain.total_length
    spring_force = 10.0 * float(np.mean(chain.joint_stiffness)) * float(np.mean(lengths)) / total**2
    loads = case.scaled(load_max)
    weight = float(np.max(np.abs(loads.link_loads(chain.n)), initial=0.0))
    scale = max(spring_force, float(np.hypot(*loads.force)), weight, abs(float(loads.moment)) / total)
    m = case.constraint_count
    rows = case.position_rows
    reaction = np.full(m, 1.0 / scale**2)
    reaction[rows:] = 1.0 / (scale * total) ** 2
    return np.concatenate([lengths / total, reaction, [1.0 / load_max**2]])


def _check_inputs(chain: Chain, case: LoadCase, load_max: float, steps: int) -> tuple[float, int]:
    if not isinstance(chain, Chain):
        raise InputError("chain", chain, "must be a stiffchain.Chain")
    if not isinstance(case, LoadCase):
        raise InputError("case", case, "must be a LoadCase")
    if isinstance(load_max, bool) or not isinstance(load_max, (int, float, np.floating, np.integer)):
        raise InputError("load_max", load_max, "must be a number")
    if not np.isfinite(load_max) or load_max <= 0:
        raise InputError("load_max", load_max, "must be positive and finite")
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise InputError("steps", steps, "must be a positive whole number")
    freedom = chain.n + int(np.isfinite(chain.axial_stiffness).sum())  # angles, and sprung extensions
    if case.constraint_count > freedom:
        raise InputError(
            "case.tip",
            case.tip,
            f"holds {case.constraint_count} coordinates of a chain with {freedom} degrees of freedom",
        )
    if not case.has_loads:
        raise InputError("case", "no loads", "has no load to scale: give a force, moment or gravity")
    _check_load_range(chain, case, float(load_max))
    return float(load_max), int(steps)


def _check_load_range(chain: Chain, case: LoadCase, load_max: float) -> None:
    """``load_max`` times the largest load (link load or moment) within ``MAGNITUDE_RANGE``: beyond
    it the metric's squares and the solver's products overflow (1e300 gave an OverflowError)."""
    low, high = MAGNITUDE_RANGE
    largest = max(float(np.max(np.abs(case.link_loads(chain.n)))), abs(float(case.moment)))
    top = load_max * largest
    if not low <= top <= high:
        raise InputError(
            "load_max",
            load_max,
            f"times the largest load ({largest:.3g}) gives {top:.3g}, outside the served range "
            f"[{low:g}, {high:g}] of forces and moments",
        )


# --- the start: the unloaded chain, its tip brought to the held point --------------------


def _start(walk: _Walk) -> tuple[FloatArray, str]:
    """The equilibrium at ``lam = 0``: the unloaded state, its tip moved to a held point.

    A held tip (roller, pinned, clamped) away from the unloaded tip is brought there in
    steps (the held point and angle moved from the unloaded ones, Newton at each); a chain
    that cannot get there straight (a straight chain shortened along its axis) is first bent
    into a half sine wave (link angles :data:`START_BEND` times a cosine), to the side of
    positive deflection.  The
    message says what was done.
    """
    fam = walk.family
    chain, case = fam.chain, fam.case
    theta = absolute_angles(chain.initial_angles)
    nu = np.zeros(fam.m)
    pot = fam.potential(0.0)
    if pot.residual_norm(theta, nu) <= fam.tol:
        return np.concatenate([theta, nu, [0.0]]), "unloaded"
    # a straight chain cannot shorten to first order: it is bent a little first, to the side
    # of positive angles (one half sine wave of deflection), if the held point is short of its reach
    bump = START_BEND * np.cos(np.pi * (np.arange(chain.n) + 0.5) / chain.n)  # y ~ sin(pi s)
    starts = [theta, theta + bump]
    for t0, parts in ((t0, parts) for t0 in starts for parts in (1, 4, 16, 64)):
        t, z = t0.copy(), nu.copy()
        tip0, angle0 = Potential(chain, LoadCase("free")).tip(t0), float(t0[-1])
        ok = True
        for i in range(1, parts + 1):
            s = i / parts
            held = replace(
                case,
                point=(1 - s) * tip0 + s * case.held_point(chain),
                tip_angle=(1 - s) * angle0 + s * case.held_angle(chain),
            ).scaled(0.0)
            with np.errstate(over="ignore", invalid="ignore"):  # a Newton that runs away just fails
                out = newton(KKTSystem(Potential(chain, held)), t, z, NewtonOptions(tol=fam.tol))
            walk.newton_iterations += out.iterations
            if not out.converged:
                ok = False
                break
            t, z = out.theta, out.z
        if ok:
            return np.concatenate([t, z, [0.0]]), f"tip brought to the held point in {parts} step(s)"
    if case.point is None and case.tip_angle is not None:  # the unloaded tip, at another angle
        raise InputError(
            "case.tip_angle", case.tip_angle, "the unloaded chain cannot reach the held tip at it"
        )
    raise InputError(
        "case.point", case.held_point(chain).tolist(), "the unloaded chain cannot reach the held tip"
    )


# --- the step loop --------------------------------------------------------------------------


@dataclass(eq=False)
class _Stop:
    """Why a walk stopped: ``"end"``, ``"fold"``, ``"bifurcation"``, ``"failed"`` or ``"budget"``;
    for an event the accepted point before it (``a``) and the candidate past it (``b``)."""

    kind: str
    message: str = ""
    a: _Node | None = None
    b: _Node | None = None


def _collapsed(walk: _Walk, x: FloatArray) -> bool:
    """True when some link's loaded length ``L_j + s_j`` is not positive (axial springs only)."""
    chain = walk.family.chain
    if chain.axially_rigid:
        return False
    theta, nu, lam = walk.split(x)
    arms = chain.link_lengths + walk.family.potential(lam).extensions(theta, nu)
    return bool(np.any(arms <= 0.0))


def _node(walk: _Walk, x: FloatArray, previous: FloatArray, guess: FloatArray | None = None) -> _Node:
    theta, nu, lam = walk.split(x)
    t = walk.family.tangent(theta, nu, lam, previous)
    return _Node(x, t, walk.classify(x, guess))


def _left_branch(a: _Node, b: _Node) -> bool:
    """True when the load change from ``a`` to ``b`` contradicts the load direction of the
    tangents at both ends: no smooth branch does that within one step.

    In the scaled metric ``lam`` counts in ``load_max``, so where the path runs to ``lam = inf``
    at a finite angle (a free chain aligning with its load) a step across that angle lands,
    a short metric distance away, on the branch that comes back from ``lam = -inf``.  The
    slack is relative to ``lam`` itself, not to ``load_max``: the jump is small against it.
    """
    rise = b.lam() - a.lam()
    slack = LOAD_SLACK * max(abs(a.lam()), abs(b.lam()))
    up_a, up_b = float(a.tangent[-1]), float(b.tangent[-1])
    if up_a > 0.0 and up_b > 0.0:
        return rise < -slack
    if up_a < 0.0 and up_b < 0.0:
        return rise > slack
    return False


def _advance(
    walk: _Walk, node: _Node, end: float, budget: int, *, detect: bool, ds: float
) -> tuple[list[_Node], _Stop, float]:
    """Step from ``node`` until ``lam`` reaches ``end`` or (with ``detect``) the path folds or
    its stability index changes.  Returns the accepted nodes, why it stopped, the next step.

    A step is kept only if the corrector converged within ``max_correction`` of the step
    from the predicted point and the tangent turned by at most ``max_turn``; a fold or an
    index change seen by a step longer than ``confirm_step`` is approached in steps four
    times shorter until one that short still sees it.
    """
    fam, opt = walk.family, walk.options
    nodes: list[_Node] = []
    nominal = 1.0 / walk.steps  # the nominal load step in the metric (lam / load_max)
    cap: float | None = None  # the step cap after an unconfirmed sighting, and ...
    since = 0.0  # ... the arclength travelled since (the cap lapses past four caps)
    while walk.accepted < budget:
        t = node.tangent
        rate = float(t[-1]) / fam.load_unit  # d(lam/load_max)/ds
        if abs(rate) > 1e-14:
            ds = min(ds, LOAD_STEP_MARGIN * nominal / abs(rate))
        if cap is not None:
            ds = min(ds, cap)
        ds = min(max(ds, opt.min_step), opt.max_step)
        lam_now = node.lam()
        hit = rate > 0 and lam_now + STRETCH * ds * float(t[-1]) >= end
        step = (end - lam_now) / float(t[-1]) if hit else ds
        xp = node.x + step * t
        solved = fam.at_load(xp, end, opt) if hit else fam.on_plane(xp, t, opt)
        new: _Node | None = None
        if solved is not None:
            x_new, used = solved
            walk.newton_iterations += used
            moved = x_new - xp
            if np.sqrt(fam.dot(moved, moved)) <= opt.max_correction * step:
                try:
                    new = _node(walk, x_new, t, node.stability.eigenvector)
                except ConvergenceError:
                    new = None
                if new is not None and fam.dot(new.tangent, t) < np.cos(opt.max_turn):
                    new = None
                if new is not None and _left_branch(node, new):
                    new = None
        if new is None:
            ds = 0.5 * step
            if ds < opt.min_step:
                return (
                    nodes,
                    _Stop("failed", f"the step fell below {opt.min_step:g} at lam={lam_now:.10g}"),
                    ds,
                )
            continue
        if _collapsed(walk, new.x):
            why = f"a link's loaded length vanishes (its axial spring closes) near lam={new.lam():.6g}"
            return nodes, _Stop("failed", why), ds
        if not detect and new.lam() < 0.0:
            return nodes, _Stop("end", "the branch goes back past lam = 0"), ds
        folded = float(new.tangent[-1]) < 0.0 <= float(t[-1])
        changed = new.stability.index != node.stability.index
        if detect and (folded or changed):
            if step > opt.confirm_step:
                cap = 0.25 * step if cap is None else min(cap, 0.25 * step)
                since = 0.0
                ds = cap
                continue
            return nodes, _Stop("fold" if folded else "bifurcation", a=node, b=new), ds
        walk.accepted += 1
        nodes.append(new)
        node = new
        if cap is not None:
            since += step
            if since > 4.0 * cap:
                cap = None
        if solved is not None and solved[1] <= opt.few_iterations:
            ds = step * opt.step_growth
        elif solved is not None and solved[1] >= opt.many_iterations:
            ds = step * opt.step_shrink
        else:
            ds = step
        if hit:
            return nodes, _Stop("end"), ds
    return nodes, _Stop("budget", f"stopped after {budget} steps at lam={node.lam():.10g}"), ds


# --- events ------------------------------------------------------------------------------------


def _on_segment(walk: _Walk, a: _Node, b: _Node, tau: float) -> FloatArray | None:
    chord = b.x - a.x
    solved = walk.family.on_plane(a.x + tau * chord, chord, walk.options)
    if solved is None:
        return None
    walk.newton_iterations += solved[1]
    return solved[0]


def _refine(walk: _Walk, a: _Node, b: _Node, kind: str) -> tuple[FloatArray, bool]:
    """The point between ``a`` and ``b`` where the ``lam`` part of the tangent (``"fold"``) or the
    smallest reduced eigenvalue (``"bifurcation"``; the index change where there is none)
    vanishes; False when that failed (then ``b``)."""
    from scipy.optimize import brentq

    fam = walk.family
    chord = b.x - a.x
    chord_unit = chord / np.sqrt(fam.dot(chord, chord))

    known: dict[float, float] = {}

    def value(tau: float) -> float:
        if tau in known:
            return known[tau]
        x = _on_segment(walk, a, b, tau)
        if x is None:
            raise ConvergenceError("corrector failed while refining an event")
        if kind == "fold":
            theta, nu, lam = walk.split(x)
            known[tau] = float(fam.tangent(theta, nu, lam, chord_unit)[-1])
        else:
            stab = walk.classify(x, a.stability.eigenvector)
            # where the stability has no smooth eigenvalue (axial springs under a held tip,
            # nan) the sign of the index change is bisected instead
            smooth = np.isfinite(a.stability.min_eigenvalue) and np.isfinite(b.stability.min_eigenvalue)
            known[tau] = (
                float(stab.min_eigenvalue) if smooth else (0.5 if stab.index == a.stability.index else -0.5)
            )
        return known[tau]

    try:
        fa, fb = value(0.0), value(1.0)
        if fa == 0.0:
            tau = 0.0
        elif fb == 0.0:
            tau = 1.0
        elif fa * fb > 0 or not np.isfinite(fa * fb):
            return b.x, False
        else:
            tau = float(brentq(value, 0.0, 1.0, xtol=REFINE_TOL, rtol=REFINE_TOL, maxiter=REFINE_ITERATIONS))
        x = _on_segment(walk, a, b, tau)
    except (ConvergenceError, ValueError):
        x = None
    return (b.x, False) if x is None else (x, True)


def _unit_mode(vector: FloatArray) -> FloatArray:
    """``vector`` of unit length, signed so that its first non-negligible entry is positive."""
    v = vector / float(np.linalg.norm(vector))
    big = np.flatnonzero(np.abs(v) > MODE_ENTRY * float(np.max(np.abs(v))))
    out: FloatArray = -v if v[big[0]] < 0 else v
    return out


def _null_pair(walk: _Walk, x: FloatArray, start: FloatArray) -> tuple[FloatArray, FloatArray] | None:
    """The null vector ``(phi, psi)`` of the KKT matrix ``[[H, B^T], [B, corner]]`` at ``x``.

    Inverse iteration from ``start`` (in ``theta``), shifted a little below zero; ``phi``
    unit, its first non-negligible entry positive; None when the solves fail.
    """
    fam = walk.family
    theta, nu, lam = walk.split(x)
    pot = fam.potential(lam)
    d, e = pot.hessian(theta, nu)
    b = pot.constraint_rows(theta, nu)
    corner = pot.corner(theta)
    sigma = -NULL_SHIFT * matrix_scale(d, e)
    try:
        v, psi = inverse_iteration(d, e, b, corner, start, sigma, NULL_ITERATIONS)
    except ConvergenceError:
        return None
    phi = _unit_mode(v)
    return phi, (psi if phi @ v > 0 else -psi)


def _mode_at(walk: _Walk, x: FloatArray, stab: Stability) -> tuple[FloatArray, FloatArray] | None:
    """The critical mode (unit, in ``theta``) at an event point and its reaction part ``psi``."""
    vector = stab.eigenvector
    if vector is None:
        theta, nu, lam = walk.split(x)
        vector = critical_direction(walk.family.potential(lam), theta, nu)
    if vector is None or not np.all(np.isfinite(vector)) or float(np.max(np.abs(vector))) == 0.0:
        vector = np.cos(np.arange(walk.family.n) * 0.7) + 0.1  # a part along every mode
    return _null_pair(walk, x, np.asarray(vector, dtype=np.float64))


def _null_direction(walk: _Walk, mode: tuple[FloatArray, FloatArray]) -> FloatArray:
    """The null direction ``(phi, psi, 0)`` of the path's matrix at a bifurcation, unit in the metric."""
    v = np.concatenate([mode[0], mode[1], [0.0]])
    out: FloatArray = v / np.sqrt(walk.family.dot(v, v))
    return out


def _leave(walk: _Walk, xb: FloatArray, direction: FloatArray) -> tuple[FloatArray, int] | None:
    """The first point off the bifurcation ``xb`` along ``direction``: the corrector on the plane
    orthogonal to it, the step halved until the correction is short (the original path
    crosses that plane far away)."""
    fam, opt = walk.family, walk.options
    ds = opt.switch_step
    for _ in range(30):
        xp = xb + ds * direction
        solved = fam.on_plane(xp, direction, opt)
        if solved is not None:
            moved = solved[0] - xp
            if np.sqrt(fam.dot(moved, moved)) <= opt.max_correction * ds:
                return solved
        ds *= 0.5
        if ds < opt.min_step:
            break
    return None


# --- the front door -------------------------------------------------------------------------


@dataclass(eq=False)
class _Side:
    """One side of a bifurcation: its sign, first node, and whether the history may take it."""

    sign: int
    node: _Node
    stable: bool


def _sides(walk: _Walk, xb: FloatArray, mode: tuple[FloatArray, FloatArray]) -> list[_Side]:
    """Both sides of the bifurcation at ``xb`` along its null vector, each one corrected point."""
    fam = walk.family
    lam_b = float(xb[-1])
    v = _null_direction(walk, mode)
    out: list[_Side] = []
    for sign in (1, -1):
        solved = _leave(walk, xb, sign * v)
        if solved is None:
            continue
        walk.newton_iterations += solved[1]
        x1 = solved[0]
        chord = x1 - xb
        try:
            node = _node(walk, x1, chord / np.sqrt(fam.dot(chord, chord)), mode[0])
        except ConvergenceError:
            continue
        # the history may go on along a stable side that does not unload
        up = float(x1[-1]) >= lam_b - EXTRA_TOL * fam.load_unit
        out.append(_Side(sign, node, node.stability.index == 0 and up))
    return out


def _side_branch(walk: _Walk, start: LoadedState, side: _Side, end: float) -> list[LoadedState]:
    """A side of a bifurcation the history did not take, traced (no events) towards ``end``."""
    budget = walk.accepted + walk.options.step_allowance * walk.steps
    saved = walk.accepted
    nodes, _, _ = _advance(walk, side.node, end, budget, detect=False, ds=walk.options.first_step)
    walk.accepted = saved
    return [start, *(walk.state(nd.x, nd.stability) for nd in [side.node, *nodes])]


def _jump(walk: _Walk, x: FloatArray, end: float) -> tuple[_Node, FloatArray] | None:
    """Land from the point ``x`` where stability was lost on the state reached just past its load."""
    fam, opt = walk.family, walk.options
    theta, nu, lam = walk.split(x)
    lam_j = min(lam * (1.0 + opt.jump_offset), end) if lam < end else lam * (1.0 + opt.jump_offset)
    try:
        # a descent that runs away (overflow) ends in no landing, which is what is reported
        with np.errstate(over="ignore", invalid="ignore"):
            landing = land_from(fam.potential(lam), theta, nu, fam.potential(lam_j))
    except ConvergenceError:
        return None
    if landing is None:
        return None
    walk.newton_iterations += landing.solution.iterations
    xj = np.concatenate([landing.theta, landing.nu, [lam_j]])
    up = np.zeros(xj.size)
    up[-1] = fam.load_unit
    try:
        node = _node(walk, xj, up / np.sqrt(fam.dot(up, up)))
    except ConvergenceError:
        return None
    return node, xj


def _switch(
    walk: _Walk, xb: FloatArray, mode: tuple[FloatArray, FloatArray] | None
) -> tuple[_Node | None, str, list[_Side]]:
    """The branch the history takes at the bifurcation ``xb``: its first node (None: the chain
    jumps), what was done, and every side found (for ``branches=True``)."""
    if mode is None:
        return None, "no null vector found: the chain jumps", []
    sides = _sides(walk, xb, mode)
    stable = [s for s in sides if s.stable]
    if not stable:
        return None, "no stable side (subcritical): the chain jumps", sides
    taken = next((s for s in stable if s.sign > 0), stable[0])
    if len(stable) == 2:
        return taken.node, "both sides stable, took the side of positive first mode entry", sides
    return taken.node, f"took the stable side {'+' if taken.sign > 0 else '-'}", sides


@one_blas_thread
def load_path(
    chain: Chain,
    case: LoadCase,
    *,
    load_max: float = 1.0,
    steps: int = 100,
    branches: bool = False,
    options: LoadPathOptions | None = None,
) -> LoadPath:
    """The history of ``chain`` under ``case`` as the load factor ``lam`` grows from 0 to ``load_max``.

    Parameters
    ----------
    chain
        The chain: bent or straight, rigid links or axial springs.  Its ``tip`` is not used:
        the tip condition is ``case.tip``.
    case
        The loads at ``lam = 1`` and the tip condition (:class:`~stiffchain.mechanics.loading.
        LoadCase`); the loads at ``lam`` are ``case.scaled(lam)``.  A held tip (pinned,
        clamped) is at ``case.point`` from the start, so there ``lam`` scales only the loads
        along the chain and the moment.
    load_max : float
        The load factor to reach (positive).
    steps : int
        Nominal number of steps to ``load_max``: no step moves ``lam`` by more than 1.5
        ``load_max / steps``; steps shorten where the path turns.
    branches : bool
        Also trace the side(s) of each bifurcation that the history did not take
        (:attr:`~stiffchain.results.LoadPath.branches`).
    options
        :class:`LoadPathOptions`.

    Returns
    -------
    LoadPath
        The states in the order reached (a jump's two ends both among them), the events
        (``fold`` then ``jump``; ``bifurcation``, then ``jump`` where no side is stable), the
        critical load factor, its kind and mode.  ``SUCCESS`` when ``load_max`` was reached
        and every event refined; ``UNCERTAIN`` and why otherwise.

    Notes
    -----
    The start is the unloaded chain (``theta = cumsum(q0)``, no reactions; a held tip away
    from the unloaded one is brought there first).  At a bifurcation both sides of the null
    vector (the critical mode, unit in ``theta``, its first non-negligible entry positive)
    are tried; a side is taken if its first point is stable and does not unload.  Where both
    are (a symmetric pitchfork, e.g. a straight column past buckling) the history takes the
    ``+`` side, the one whose first non-negligible mode entry is positive: the two are
    mirror images and the rule makes the choice reproducible.  Where none is (subcritical)
    the chain jumps, landed by :func:`stiffchain.mechanics.landing.land_from`.

    Examples
    --------
    A straight free cantilever (clamp spring 2k) under a dead axial force twice its
    critical force buckles onto its stable branch with no guess:

    >>> from stiffchain.critical.modes import critical_force
    >>> chain = Chain.uniform(4, stiffness=1.0, base_stiffness=2.0, tip="free")
    >>> p_c = critical_force(chain)
    >>> path = load_path(chain, LoadCase("free", force=(-p_c, 0.0)), load_max=2.0, steps=40)
    >>> path.critical_kind, round(path.critical_load_factor, 8)
    ('bifurcation', 1.0)
    >>> path.points[-1].stable, bool(abs(path.points[-1].tip[1]) > 0.5)
    (True, True)
    """
    load_max, steps = _check_inputs(chain, case, load_max, steps)
    opt = LoadPathOptions() if options is None else options
    if not isinstance(opt, LoadPathOptions):
        raise InputError("options", opt, "must be a LoadPathOptions")
    if not isinstance(branches, bool):
        raise InputError("branches", branches, "must be True or False")
    tol = max(opt.corrector_tol, 4.0 * chain.n * float(np.finfo(float).eps))
    fam = _Family(chain, case, load_max, _metric(chain, case, load_max), tol)
    walk = _Walk(fam, opt, steps)
    budget = opt.step_allowance * steps + 200
    x, how = _start(walk)
    up = np.zeros(x.size)
    up[-1] = load_max
    up /= np.sqrt(fam.dot(up, up))
    points: list[LoadedState] = []
    events: list[LoadEvent] = []
    others: list[list[LoadedState]] = []
    doubts: list[str] = []
    critical: tuple[float, str, FloatArray | None] | None = None
    try:
        node = _node(walk, x, up)
    except ConvergenceError:
        # e.g. a rigid straight chain held at its full reach: locked, no path can be followed
        points.append(walk.state(x, walk.classify(x), f"start ({how})"))
        why = (
            "the bordered matrix is singular at the start: a rigid chain held at its full reach is "
            "locked (its axial reaction is statically indeterminate); give axial springs "
            "(axial_stiffness) or a held point within reach"
        )
        return _path(walk, points, events, others, None, Status.UNCERTAIN, why)
    if node.stability.index != 0:  # a held tip that makes the unloaded chain unstable
        unstable = walk.state(node.x, node.stability, f"start ({how}), unstable")
        points.append(unstable)
        jumped = _jump(walk, node.x, load_max)
        if jumped is None:
            return _path(walk, points, events, others, None, Status.UNCERTAIN, "the start is unstable")
        node = jumped[0]
        landed = walk.state(node.x, node.stability, "converged; the unstable start snapped to this state")
        events.append(_event("jump", unstable, "the start is unstable: landed at lam=0", True, landed))
        points.append(landed)
    else:
        points.append(walk.state(node.x, node.stability, f"start ({how})"))
    ds = opt.first_step
    status, message = Status.SUCCESS, f"reached lam = {load_max:g}"
    switches = 0
    while True:
        nodes, stop, ds = _advance(walk, node, load_max, budget, detect=True, ds=ds)
        points.extend(walk.state(nd.x, nd.stability) for nd in nodes)
        if nodes:
            node = nodes[-1]
        if stop.kind == "end":
            break
        if stop.kind in ("failed", "budget"):
            status, message = Status.UNCERTAIN, stop.message
            break
        assert stop.a is not None and stop.b is not None
        switches += 1
        if switches > opt.max_events:
            status, message = Status.UNCERTAIN, f"more than {opt.max_events} jumps or switches"
            break
        xe, refined = _refine(walk, stop.a, stop.b, stop.kind)
        stab = walk.classify(xe, stop.a.stability.eigenvector)
        lam_e = float(xe[-1])
        mode = _mode_at(walk, xe, stab)
        event_state = walk.state(xe, stab, f"converged; at the {stop.kind} (a critical point)")
        note = "" if refined else "; not refined: reported at the step's end"
        if not refined:
            doubts.append(f"{stop.kind} near lam={lam_e:.6g} not refined")
        if critical is None:
            critical = (lam_e, stop.kind, None if mode is None else mode[0])
        points.append(event_state)
        change = f"index {stop.a.stability.index} -> {stop.b.stability.index}"
        target: _Node | None = None
        if stop.kind == "fold":
            events.append(_event("fold", event_state, f"lam reaches a maximum; {change}{note}", refined))
        else:
            target, detail, sides = _switch(walk, xe, mode)
            target_state = None if target is None else walk.state(target.x, target.stability)
            events.append(
                _event("bifurcation", event_state, f"{change}; {detail}{note}", refined, target_state)
            )
            if branches:
                others.extend(
                    _side_branch(walk, event_state, s, load_max) for s in sides if s.node is not target
                )
        if target is None:
            jumped = _jump(walk, xe, load_max)
            if jumped is None:
                status, message = Status.UNCERTAIN, f"no stable state to land on past lam={lam_e:.10g}"
                events.append(_event("jump", event_state, "no stable state found", False))
                break
            target = jumped[0]
            target_state = walk.state(
                target.x,
                target.stability,
                f"converged; the chain snapped to this state at lam = {lam_e:.10g}",
            )
            events.append(
                _event("jump", event_state, f"landed at lam={target.lam():.10g}", True, target_state)
            )
        assert target_state is not None
        node = target
        points.append(target_state)
        ds = opt.first_step
        if node.lam() >= load_max:
            break
    if status == Status.SUCCESS and doubts:
        status, message = Status.UNCERTAIN, f"{message}; " + "; ".join(doubts)
    return _path(walk, points, events, others, critical, status, message)


def _event(
    kind: str, point: LoadedState, detail: str, refined: bool, target: LoadedState | None = None
) -> LoadEvent:
    return LoadEvent(
        kind=kind,  # type: ignore[arg-type]
        load_factor=point.load_factor,
        point=point,
        detail=detail,
        target=target,
        status=Status.SUCCESS if refined else Status.UNCERTAIN,
        message="located" if refined else "not refined",
    )


def _path(
    walk: _Walk,
    points: list[LoadedState],
    events: list[LoadEvent],
    others: list[list[LoadedState]],
    critical: tuple[float, str, FloatArray | None] | None,
    status: Status,
    message: str,
) -> LoadPath:
    lam_c, kind, mode = (float("inf"), None, None) if critical is None else critical
    if any(not p.success for p in points) and status == Status.SUCCESS:
        status, message = Status.UNCERTAIN, f"{message}; a point's residual is above the tolerance"
    return LoadPath(
        points=points,
        events=events,
        branches=others,
        critical_load_factor=lam_c,
        critical_kind=kind,  # type: ignore[arg-type]
        critical_mode=mode,
        steps=walk.accepted,
        newton_iterations=walk.newton_iterations,
        status=status,
        message=message,
    )


@one_blas_thread
def loaded_equilibrium(
    chain: Chain, case: LoadCase, *, steps: int = 50, options: LoadPathOptions | None = None
) -> LoadedState:
    """The stable state ``chain`` reaches under ``case`` (``lam = 1``), loaded from rest.

    The end of :func:`load_path` to ``load_max = 1``; ``UNCERTAIN`` (with the reason in
    ``message``) when that path was not sure or its end is not stable.

    Examples
    --------
    A tip moment ``m`` on a free uniform chain bends every joint by ``m / k``:

    >>> chain = Chain.uniform(5, stiffness=2.0, tip="free")
    >>> state = loaded_equilibrium(chain, LoadCase("free", moment=0.1))
    >>> np.allclose(state.joint_angles, 0.05), state.stable
    (True, True)
    """
    path = load_path(chain, case, load_max=1.0, steps=steps, options=options)
    end = path.points[-1]
    history = [
        f"the chain snapped at lam = {e.load_factor:.10g}"
        for e in path.events
        if e.kind == "jump" and e.success
    ]
    if history and end.success:
        singular = [SINGULAR] if SINGULAR in end.message else []
        end = replace(end, message="; ".join(["converged", *history, *singular]))
    doubts = [] if path.success else [path.message]
    if not end.stable:
        doubts.append(f"the end state is unstable (index {end.index})")
    if abs(end.load_factor - 1.0) > 1e-12:
        doubts.append(f"the path stopped at lam={end.load_factor:.10g}")
    if not doubts:
        return end
    return replace(end, status=Status.UNCERTAIN, message="; ".join(doubts))
