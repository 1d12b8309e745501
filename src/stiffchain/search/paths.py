"""The paths a chain is observed on as its tip is moved, built on the equilibrium search.

Under displacement control the chain's state is not a function of the tip position
alone: :func:`global_path` keeps the global energy minimum at every shortening (the
paper's observed path, with Maxwell jumps), :func:`followed_path` follows the current
minimum by Newton and records where it must jump (:func:`jump_target`: the stable state
the energy descends to past a fold), and :func:`hysteresis` loads and unloads to measure
the energy a cycle dissipates.  Every candidate state comes from
:func:`stiffchain.search.equilibria.all_equilibria`; branches are followed by the core
Newton (tangent predictor, :data:`TRACK_NEWTON`) and a jump lands by the core's landing
algorithm (:func:`stiffchain.mechanics.land`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stiffchain.critical.modes import critical_force
from stiffchain.errors import ConvergenceError, InputError
from stiffchain.linalg.bordered import bordered_solve
from stiffchain.mechanics import KKTSystem, LandingOptions, NewtonOptions, land_from
from stiffchain.model.chain import Chain, as_scalar, as_vector, require_rigid
from stiffchain.model.kinematics import (
    absolute_angles,
    joint_distance,
    project_to_tip,
    relative_angles,
    tip_jacobian,
)
from stiffchain.model.reach import pinned_base_shortening
from stiffchain.results import Branch, Equilibrium, Event, Outcome, Status
from stiffchain.search.equilibria import (
    SAME_TOL,
    Method,
    all_equilibria,
    equilibrium_at,
    held_potential,
    held_tip,
    normalised,
    solve_held,
)

__all__ = [
    "Hysteresis",
    "followed_path",
    "global_path",
    "hysteresis",
    "jump_target",
]

FloatArray = NDArray[np.float64]
Direction = Literal["loading", "unloading"]

JUMP_TOL = 1e-6  # bisection width of jumps and shape changes, relative to the chain's length
TIE_TOL = 1e-9  # energy difference (of the larger of |E| and max k) below which minima tie
BRANCHING_DISTANCE = 0.05  # rad: a "jump" closer than this is a continuous branching
LANDING = LandingOptions()
"""The core landing algorithm's options for a jump of a followed path (its defaults)."""
TRACK_NEWTON = NewtonOptions(max_iter=25, max_angle_step=0.2)
"""The core Newton's step control for the corrector of :func:`track_branch` (a predicted
start is close: fewer steps, shorter steps, so it stays on its branch)."""
REACHED = 1e-15
"""A followed branch is at its target ``dx`` within this (relative to the length)."""
MIN_STEP = 1e-7
"""Shortest sub-step of :func:`track_branch` (relative to the length); also how far either
side of a pinned base the global path's turn-over is looked at."""
MAX_PREDICTION = 0.5
"""A tangent prediction that turns a joint farther (rad) is not used (start from the point)."""
CORRECTOR_DRIFT = 2e-2
"""A corrector may move the prediction this far (rad) ..."""
CORRECTOR_RATIO = 0.5
"""... or this fraction of the predicted step, whichever is more, and stay on its branch."""
SAME_BRANCH = 1e-5
"""Two points of paths closer than this (rad) are the same state."""
LEAVE_FRACTION = 1e-3
"""Where a path leaves a singular start: this fraction of the way to the next point."""
END_MIN_STEP = 1e-9
"""Shortest sub-step (relative to the length) while the end of a stable branch is bisected ..."""
END_STEP_FRACTION = 0.05
"""... or this fraction of the bisected interval, whichever is more."""
AT_START = 1e-12
"""A given start within this (relative to the length) of the first ``dx`` is already there."""
SINGULAR_JACOBIAN = 1e-9
"""Smallest singular value of the tip Jacobian (over the longest link) below which the
constraint is singular (the chain along a line through the base)."""
CANCEL_ULPS = 8
"""Roundings per trapezoid term that a reversible cycle's work may show (reported as 0)."""
CYCLE_ACCURACY = 1e-10
"""Relative accuracy of a cycle's work from its points' solves (a negative within it is 0)."""
GLOBAL_MAX_LINKS = 20
"""Longest chain :func:`global_path` takes (the multistart search of a global minimum costs
about a second a point at this size and is less likely to find it on longer chains)."""


LISTED_SHORTENINGS = 6
"""An uncertain path's message lists up to this many shortenings, else their count and range."""


def _uncertain(status: Status, message: str, where: Sequence[float]) -> tuple[Status, str]:
    """``status`` and ``message`` of a path, made ``UNCERTAIN`` if a state was picked from an
    equilibrium set that may be incomplete (at the shortenings ``where``)."""
    if not where:
        return status, message
    at = sorted(set(where))
    if len(at) > LISTED_SHORTENINGS:
        listed = f"{len(at)} shortenings, dx = {at[0]:.6g} to {at[-1]:.6g}"
    else:
        listed = "dx = " + ", ".join(f"{d:.6g}" for d in at)
    return max(status, Status.UNCERTAIN), (
        f"{message}; uncertain: the equilibrium search may be incomplete (multistart) at {listed}"
    )


@dataclass(frozen=True, eq=False)
class Hysteresis(Outcome):
    """A loading/unloading cycle under displacement control.

    Attributes
    ----------
    loading, unloading : Branch
        Followed paths, ``dx`` increasing then decreasing; their ``events`` hold the jumps.
    intervals : tuple of (float, float)
        ``dx`` intervals where the two paths sit in different equilibria.
    dissipated_energy : float
        Work done on the chain over the cycle, ``oint (-fx) d(dx)``: the area between
        the loading and unloading curves of ``-fx`` against ``dx`` (trapezoids on the
        points, with both ends of every jump inserted).  Equals the sum of the energy
        drops at the jumps; never negative up to the discretisation (a negative within
        rounding of the sum of the trapezoids is reported as 0).
    jump_energy : float
        Sum of the strain-energy drops at the jumps of both paths (the exact value the
        area approximates).
    status : Status
        The worse of the two paths' statuses (derived); ``message`` joins what they say.
    """

    loading: Branch
    unloading: Branch
    intervals: tuple[tuple[float, float], ...]
    dissipated_energy: float
    jump_energy: float
    status: Status = field(init=False)
    message: str = field(init=False)

    def __post_init__(self) -> None:
        status = max(Status(self.loading.status), Status(self.unloading.status))
        message = (
            "both paths completed"
            if status == Status.SUCCESS
            else f"loading: {self.loading.message}; unloading: {self.unloading.message}"
        )
        object.__setattr__(self, "status", Status(status))
        object.__setattr__(self, "message", message)

    def __repr__(self) -> str:
        """One line: the two paths, the jumps, the dissipated energy, the status."""
        return (
            f"Hysteresis({len(self.loading.points)} loading and {len(self.unloading.points)} unloading "
            f"points, {len(self.jumps)} jumps, {len(self.intervals)} intervals, "
            f"dissipated_energy={self.dissipated_energy:.6g}, status={int(self.status)})"
        )

    @property
    def jumps(self) -> tuple[Event, ...]:
        """Every jump of the cycle, loading first."""
        return tuple(e for e in (*self.loading.events, *self.unloading.events) if e.kind == "jump")


def _tip_motion(
    chain: Chain, q: FloatArray, force: FloatArray, tip: FloatArray, target: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """First-order change ``(dq, dF)`` of an equilibrium when its held tip moves to ``target``.

    The core's KKT matrix in ``theta`` (:class:`~stiffchain.mechanics.KKTSystem`, one bordered solve):
    ``[[H, B^T], [B, 0]] [dtheta; dnu] = [0; target - tip]``, ``dF = -dnu``; ``nan`` where
    the matrix is singular (a straight chain at full reach).
    """
    kkt = KKTSystem(held_potential(chain, tip)).jacobian(absolute_angles(q), -np.asarray(force, dtype=float))
    try:
        dtheta, dnu = bordered_solve(kkt.d, kkt.e, kkt.c, kkt.r, kkt.corner, np.zeros(chain.n), target - tip)
    except ConvergenceError:
        return np.full(chain.n, np.nan), np.full(2, np.nan)
    return relative_angles(dtheta), -dnu


def track_branch(
    chain: Chain,
    start: Equilibrium,
    dx_to: float,
    dy: float,
    *,
    require_stable: bool,
    min_step: float | None = None,
) -> tuple[Equilibrium | None, Equilibrium]:
    """Follow the branch of ``start`` to ``dx_to`` in adaptive steps.

    Returns ``(reached, last)``: ``reached`` the equilibrium at ``dx_to`` (None if the
    branch could not be followed there: a fold, or a loss of stability when
    ``require_stable``) and ``last`` the farthest point reached.  ``min_step``: the
    shortest sub-step (default ``1e-7`` of the chain's length).
    """
    done = REACHED * chain.total_length
    min_step = MIN_STEP * chain.total_length if min_step is None else min_step
    current = start
    dx_now = start.dx
    h = dx_to - dx_now
    while abs(dx_to - dx_now) > done:
        h = math.copysign(min(abs(h), abs(dx_to - dx_now)), dx_to - dx_now)
        dx_new = dx_to if abs(dx_to - dx_now - h) < done else dx_now + h
        accepted = None
        try:
            target = held_tip(chain, dx_new, dy)
        except InputError:
            target = None
        if target is not None:
            q, f = current.joint_angles, current.force
            dq, dfo = _tip_motion(chain, q, f, current.tip, target)
            if np.all(np.isfinite(dq)) and float(np.max(np.abs(dq))) < MAX_PREDICTION:
                q_pred, f_pred = q + dq, f + dfo
            else:
                q_pred, f_pred = q.copy(), f.copy()
            solve = solve_held(chain, target, q_pred, f_pred, options=TRACK_NEWTON)
            if solve.converged:
                moved = joint_distance(chain, solve.q, q_pred)
                scale = joint_distance(chain, q_pred, q)
                if moved <= max(CORRECTOR_DRIFT, CORRECTOR_RATIO * scale):
                    cand = equilibrium_at(chain, solve.q, solve.force, target)
                    if not require_stable or cand.stable:
                        accepted = cand
        if accepted is None:
            h *= 0.5
            if abs(h) < min_step:
                return None, current
            continue
        current, dx_now = accepted, dx_new
        h *= 2.0
    return current, current


def _same(chain: Chain, a: Equilibrium, b: Equilibrium) -> bool:
    return joint_distance(chain, a.joint_angles, b.joint_angles) < SAME_BRANCH


def _check_values(dx_values: ArrayLike, name: str = "dx_values") -> FloatArray:
    values = as_vector(name, dx_values)
    if values.size < 1:
        raise InputError(name, dx_values, "needs at least one value")
    return values


def _energy_after(chain: Chain, start: Equilibrium, dx: float, dy: float) -> float:
    reached, _ = track_branch(chain, start, dx, dy, require_stable=False)
    return math.inf if reached is None else chain.strain_energy(reached.joint_angles)


def global_path(chain: Chain, dx_values: ArrayLike, *, dy: float = 0.0, method: Method = "reduced") -> Branch:
    """The paper's observed path: the global energy minimum at every ``dx``.

    At each ``dx`` of ``dx_values : (m,)`` :func:`all_equilibria` is solved and its
    lowest-energy equilibrium kept.  Where consecutive minima lie on different branches
    (the first does not continue into the second), a ``"jump"`` event is located by
    bisection in ``dx`` (to ``1e-6`` of the length) on the energy difference of the two branches,
    each continued by Newton; ``point`` is the old minimum there, ``target`` the new one
    (a Maxwell point: equal energies).  Where the minimum loses stability and the path
    continues on a branch that bifurcates there (a pitchfork, no jump), a
    ``"bifurcation"`` event is bisected instead.  Where the shape label of the minimum
    changes along one branch, a ``"shape_change"`` event is bisected the same way.
    Equal-energy mirror-image minima are resolved by continuity with the previous point.

    The search at each ``dx`` is :func:`all_equilibria` with ``method``: ``"reduced"``
    (``n <= 5``) is complete up to its grid; ``"multistart"`` may miss the global minimum,
    and the path then says so (status ``UNCERTAIN``, the shortenings in its message).
    Chains of more than :data:`GLOBAL_MAX_LINKS` (20) links are refused, as on the
    command line.

    Returns
    -------
    Branch
        ``label="global minimum"``; ``points`` at ``dx_values`` exactly.
    """
    require_rigid(chain, "global_path")
    if chain.n > GLOBAL_MAX_LINKS:
        raise InputError(
            "chain",
            chain,
            f"the global-minimum search handles at most {GLOBAL_MAX_LINKS} links (the chain has {chain.n}); "
            "use followed_path or stiffchain.curve",
        )
    values = _check_values(dx_values)
    points: list[Equilibrium] = []
    unsure: list[float] = []  # shortenings whose minimum came from a set that may be incomplete
    for d in values:
        found = all_equilibria(chain, dx=float(d), dy=dy, method=method)
        if not found.equilibria:
            raise ConvergenceError(f"no equilibrium found at dx={d}")
        if not found.success:
            unsure.append(float(d))
        low = float(found.energies[0])
        ties = [
            e
            for e, en in zip(found.equilibria, found.energies, strict=True)
            if en <= low + TIE_TOL * max(abs(low), float(np.max(chain.joint_stiffness)))
        ]
        if points and len(ties) > 1:  # mirror-image minima: stay on the one continuing the path
            prev = points[-1]
            ties.sort(key=lambda e: _nearest_first(chain, e, prev))
        points.append(ties[0])
    events: list[Event] = []

    x_base = pinned_base_shortening(chain)
    kscale = float(np.max(chain.joint_stiffness))
    for i in range(len(points) - 1):
        a, b = points[i], points[i + 1]
        if x_base is not None and (a.dx - x_base) * (b.dx - x_base) <= 0:
            # the tip passes (or sits on) the pinned base: the loop turns freely about the
            # base there and the minimum on the far side is the mirror image (turned by pi)
            if a.dx != x_base and b.dx != x_base:
                events.append(_base_event(chain, a, b, x_base, dy))
            continue
        if _singular(chain, a):
            # the tip at the edge of reach (a straight chain at dx = 0): no branch passes
            # through this point; the minimum leaves it on the branch of b (followed back)
            near, _ = track_branch(chain, b, a.dx + LEAVE_FRACTION * (b.dx - a.dx), dy, require_stable=True)
            events.append(_branching_event(_at_critical_force(chain, a), near or b))
            continue
        current = a
        reached, last = track_branch(chain, current, b.dx, dy, require_stable=True)
        if reached is None:  # the minimum loses stability on the way: branching or a fold?
            good, bad = _stable_end(chain, last, b.dx, dy)
            target, picked = _jump(chain, good, bad, dy, method)
            if joint_distance(chain, good.joint_angles, target.joint_angles) < BRANCHING_DISTANCE:
                events.append(_branching_event(good, target))
                if picked:
                    unsure.append(bad)
                current = target
                reached, _ = track_branch(chain, current, b.dx, dy, require_stable=True)
        if reached is not None and not _same(chain, reached, b) and reached.stable:
            e_r, e_b = chain.strain_energy(reached.joint_angles), chain.strain_energy(b.joint_angles)
            if abs(e_r - e_b) <= TIE_TOL * max(abs(e_b), kscale):
                points[i + 1] = b = reached  # an equally low minimum (a mirror image) continues the path
        if reached is not None and _same(chain, reached, b):
            if current.shape != b.shape:
                events.append(_shape_event(chain, current, b, dy))
            continue
        lo, hi = current.dx, b.dx
        left, right = current, b
        while abs(hi - lo) > JUMP_TOL * chain.total_length:
            mid = 0.5 * (lo + hi)
            ea, eb = _energy_after(chain, left, mid, dy), _energy_after(chain, right, mid, dy)
            if ea <= eb:
                reached_a, _ = track_branch(chain, left, mid, dy, require_stable=False)
                left, lo = (reached_a if reached_a is not None else left), mid
            else:
                reached_b, _ = track_branch(chain, right, mid, dy, require_stable=False)
                right, hi = (reached_b if reached_b is not None else right), mid
        events.append(
            Event(
                "jump",
                dx=left.dx,
                fx=left.fx,
                point=left,
                target=right,
                detail=f"global minimum {left.shape} -> {right.shape}",
            )
        )
    status, message = _uncertain(Status.SUCCESS, f"global minimum at {len(points)} shortenings", unsure)
    return Branch(
        points=tuple(points),
        events=tuple(events),
        label="global minimum",
        steps=len(points),
        status=status,
        message=message,
    )


def _base_event(chain: Chain, a: Equilibrium, b: Equilibrium, x_base: float, dy: float) -> Event:
    """The ``jump`` of the global minimum where the tip passes a pinned base."""
    gap = MIN_STEP * chain.total_length
    before, _ = track_branch(chain, a, x_base - math.copysign(gap, b.dx - a.dx), dy, require_stable=False)
    after, _ = track_branch(chain, b, x_base + math.copysign(gap, b.dx - a.dx), dy, require_stable=False)
    left, right = before or a, after or b
    return Event(
        "jump",
        dx=x_base,
        fx=left.fx,
        point=left,
        target=right,
        detail=f"the tip passes the pinned base: the chain turns over about it "
        f"({left.shape} -> {right.shape}, fx {left.fx:.6g} -> {right.fx:.6g})",
    )


def _stable_end(chain: Chain, last: Equilibrium, dx_to: float, dy: float) -> tuple[Equilibrium, float]:
    """Bisect (to ``JUMP_TOL`` of the length) where the stable branch of ``last`` ends before ``dx_to``.

    Returns the last stable point and the first ``dx`` past it.
    """
    good, bad = last, dx_to
    while abs(bad - good.dx) > JUMP_TOL * chain.total_length:
        mid = 0.5 * (good.dx + bad)
        got, _ = track_branch(
            chain,
            good,
            mid,
            dy,
            require_stable=True,
            min_step=max(END_MIN_STEP * chain.total_length, END_STEP_FRACTION * abs(mid - good.dx)),
        )
        if got is None:
            bad = mid
        else:
            good = got
    return good, bad


def _at_critical_force(chain: Chain, point: Equilibrium) -> Equilibrium:
    """The straight chain of ``point`` (at full reach) under its buckling load, where a branch
    leaves it; ``point`` itself if it is not the unloaded straight chain."""
    if not chain.is_straight or np.any(point.joint_angles != 0):
        return point
    force = np.array([-critical_force(chain), 0.0])
    return equilibrium_at(chain, np.asarray(point.joint_angles, dtype=float), force, point.tip)


def _branching_event(good: Equilibrium, target: Equilibrium) -> Event:
    return Event(
        "bifurcation",
        dx=good.dx,
        fx=good.fx,
        point=good,
        target=target,
        detail=f"the minimum loses stability and the path continues on the branch that "
        f"bifurcates there ({good.shape} -> {target.shape}); no jump",
    )


def _shape_event(chain: Chain, a: Equilibrium, b: Equilibrium, dy: float) -> Event:
    """Bisect the shape change between two points of one branch."""
    left, right = a, b
    while abs(right.dx - left.dx) > JUMP_TOL * chain.total_length:
        mid, _ = track_branch(chain, left, 0.5 * (left.dx + right.dx), dy, require_stable=False)
        if mid is None:
            break
        if mid.shape == left.shape:
            left = mid
        else:
            right = mid
    return Event("shape_change", dx=right.dx, fx=right.fx, point=right, detail=f"{a.shape} -> {b.shape}")


def _landing_after_fold(chain: Chain, start: Equilibrium, dx: float, dy: float) -> Equilibrium | None:
    """Stable equilibrium the core's landing entry reaches from a point past a fold.

    :func:`stiffchain.mechanics.landing.land_from`: ``start``'s critical direction (held
    where it is), both sides landed at the tip ``(dx, dy)``, one pick
    (:func:`~stiffchain.mechanics.landing.landing_order`); None when the state reached is
    outside the search domain.
    """
    target = held_tip(chain, dx, dy)
    theta = absolute_angles(start.joint_angles)
    nu = -np.asarray(start.force, dtype=float)
    potential = held_potential(chain, target)
    landing = land_from(held_potential(chain, start.tip), theta, nu, potential, LANDING)
    q = None if landing is None else normalised(chain, relative_angles(landing.theta))
    if landing is None or q is None:
        return None
    eq = equilibrium_at(chain, q, potential.tip_force(landing.nu), target)
    return eq if eq.stable else None


def jump_target(chain: Chain, fold: Equilibrium, dx_past: float, dy: float, method: Method) -> Equilibrium:
    """The stable state a chain held at ``(dx_past, dy)`` lands on after losing ``fold``.

    The energy is descended from ``fold`` at the new tip position and the state reached
    is identified among :func:`all_equilibria` there; without a descent, the lowest stable
    equilibrium below the fold's energy is taken.  Used by :func:`followed_path` and
    :func:`global_path`.
    """
    return _jump(chain, fold, dx_past, dy, method)[0]


def _jump(
    chain: Chain, fold: Equilibrium, dx_past: float, dy: float, method: Method
) -> tuple[Equilibrium, bool]:
    """:func:`jump_target` and whether its state was picked from a set that may be incomplete
    (only without a descent: a descended state is reached, whatever the set holds)."""
    descended = _landing_after_fold(chain, fold, dx_past, dy)
    found = all_equilibria(chain, dx=dx_past, dy=dy, method=method if chain.n <= 5 else "multistart")
    if descended is not None:
        for e in found.stable:
            if _same(chain, e, descended):
                return e, False
        return descended, False
    e_fold = chain.strain_energy(fold.joint_angles)
    below = [e for e in found.stable if chain.strain_energy(e.joint_angles) < e_fold]
    if not below:
        raise ConvergenceError(f"no stable equilibrium to jump to at dx={dx_past}")
    # nearest energy below
    return max(below, key=lambda e: chain.strain_energy(e.joint_angles)), not found.success


def followed_path(
    chain: Chain,
    dx_values: ArrayLike,
    *,
    dy: float = 0.0,
    direction: Direction = "loading",
    start: Equilibrium | None = None,
    method: Method = "reduced",
) -> Branch:
    """The history-dependent path under displacement control, with its jumps.

    The shortenings ``dx_values : (m,)`` are visited in increasing order for
    ``"loading"`` and decreasing order for ``"unloading"``.  The path starts from
    ``start`` if given, otherwise from the stable equilibrium nearest the unloaded shape
    (loading) or the global minimum (unloading) at the first value.  Each step follows
    the current minimum by Newton (tangent predictor, adaptive sub-steps).  When the
    minimum cannot be followed stably (a fold under displacement control: it merges with
    a saddle, or it loses stability), the last stable ``dx`` is bisected to ``1e-6`` of the length, the
    chain drops to the stable equilibrium reached by lowering the energy from just past
    that point (constrained descent, identified among :func:`all_equilibria`; if descent
    fails, the stable equilibrium nearest in energy below), and a ``"jump"`` event is
    recorded (``point``: before, ``target``: after).  If the new state is within
    0.05 rad of the old one the minimum branched continuously (a pitchfork) and the event
    is a ``"bifurcation"``.  Shape-label changes along the path are ``"shape_change"``
    events.  A start where the constraint is singular (a straight chain at ``dx = 0``)
    leaves on the nearest stable equilibrium at the next value (``"bifurcation"``).

    A state picked from an equilibrium set that may be incomplete (``"multistart"``, always
    for ``n > 5``: the start when Newton from the unloaded shape does not identify it, the
    state after a singular start, a jump target without a descent) makes the path
    ``UNCERTAIN``, its message naming those shortenings.  At a symmetric pitchfork the two
    mirror branches have equal energies; which one the path takes is a fixed convention
    (the landing's order of joint angles), not a property of the chain, and may differ from
    :func:`stiffchain.continuation.curve`'s (it leaves a straight chain on U+).

    Returns
    -------
    Branch
        ``label`` is ``"loading"`` or ``"unloading"``; ``points`` at the visited ``dx``.
    """
    require_rigid(chain, "followed_path")
    if direction not in ("loading", "unloading"):
        raise InputError("direction", direction, "must be 'loading' or 'unloading'")
    values = np.sort(_check_values(dx_values))
    if direction == "unloading":
        values = values[::-1]
    unsure: list[float] = []  # shortenings where a state was picked from a possibly incomplete set
    if start is None:
        found = all_equilibria(
            chain, dx=float(values[0]), dy=dy, method=method if chain.n <= 5 else "multistart"
        )
        if not found.stable:
            raise ConvergenceError(f"no stable equilibrium at dx={values[0]}")
        current = found.stable[0]
        reached_by_newton = False
        if direction == "loading":
            # the state reached from the unloaded chain: Newton from the projected unloaded shape
            current = min(
                found.stable, key=lambda e: joint_distance(chain, e.joint_angles, chain.initial_angles)
            )
            first = held_tip(chain, values[0], dy)
            projected = project_to_tip(chain.link_lengths, chain.initial_angles, first)
            if projected is not None:
                solve = solve_held(chain, first, projected)
                qn = normalised(chain, solve.q) if solve.converged else None
                if qn is not None:
                    near = [e for e in found.stable if joint_distance(chain, e.joint_angles, qn) < SAME_TOL]
                    current = near[0] if near else current
                    reached_by_newton = bool(near)
        if not reached_by_newton and not found.success:
            unsure.append(float(values[0]))
    else:
        current = start
        if abs(current.dx - values[0]) > AT_START * chain.total_length:
            reached, _ = track_branch(chain, current, float(values[0]), dy, require_stable=True)
            if reached is None:
                raise InputError("start", start.dx, f"cannot be followed to dx={values[0]}")
            current = reached
    points = [current]
    events: list[Event] = []
    for d in values[1:]:
        if _singular(chain, current):
            # the tip at the edge of reach (a straight chain at dx = 0): no branch through
            # this point to follow; take the nearest stable equilibrium at the next value
            nxt = all_equilibria(chain, dx=float(d), dy=dy, method=method if chain.n <= 5 else "multistart")
            if nxt.stable:
                chosen = min(nxt.stable, key=lambda e: _nearest_first(chain, e, current))
                if not nxt.success:
                    unsure.append(float(d))
                at = _at_critical_force(chain, current)
                events.append(
                    Event(
                        "bifurcation",
                        dx=at.dx,
                        fx=at.fx,
                        point=at,
                        target=chosen,
                        detail=f"constraint singular at the start; leaves on {chosen.shape}",
                    )
                )
                current = chosen
                points.append(current)
                continue
        while True:
            reached, last = track_branch(chain, current, float(d), dy, require_stable=True)
            if reached is not None:
                break
            good, bad = _stable_end(chain, last, float(d), dy)
            target, picked = _jump(chain, good, bad, dy, method)
            if picked:
                unsure.append(bad)
            if joint_distance(chain, good.joint_angles, target.joint_angles) < BRANCHING_DISTANCE:
                events.append(_branching_event(good, target))
            else:
                events.append(
                    Event(
                        "jump",
                        dx=good.dx,
                        fx=good.fx,
                        point=good,
                        target=target,
                        detail=f"{good.shape} -> {target.shape} ({direction})",
                    )
                )
            current = target
        if reached.shape != current.shape and not _landed(events, current):
            events.append(_shape_event(chain, current, reached, dy))
        current = reached
        points.append(current)
    jumps = sum(e.kind == "jump" for e in events)
    status, message = _uncertain(
        Status.SUCCESS, f"followed over {len(points)} shortenings, {jumps} jumps", unsure
    )
    return Branch(
        points=tuple(points),
        events=tuple(events),
        label=direction,
        steps=len(points),
        status=status,
        message=message,
    )


def _singular(chain: Chain, point: Equilibrium) -> bool:
    """True where the ``2 x n`` constraint Jacobian loses rank (the chain lies along a line
    through the base)."""
    s = np.linalg.svd(tip_jacobian(chain.link_lengths, point.joint_angles), compute_uv=False)
    return bool(s[-1] < SINGULAR_JACOBIAN * float(np.max(chain.link_lengths)))


def _nearest_first(chain: Chain, e: Equilibrium, ref: Equilibrium) -> tuple[float, tuple[float, ...]]:
    """Sort key: distance from ``ref``; equally distant states (mirror images) in a fixed
    order of their joint angles, not in the order rounding happens to give."""
    return round(joint_distance(chain, e.joint_angles, ref.joint_angles), 6), tuple(
        np.round(e.joint_angles, 6)
    )


def _landed(events: Sequence[Event], point: Equilibrium) -> bool:
    """True if a jump in ``events`` landed on ``point`` (no shape change reported for it)."""
    return any(e.kind == "jump" and e.target is point for e in events)


def _curve(branch: Branch) -> tuple[FloatArray, FloatArray]:
    """``dx`` and ``-fx`` along a followed path with both ends of each jump inserted, and of
    each bifurcation (the straight start leaves at its buckling load: a vertical step)."""
    xs: list[float] = []
    fs: list[float] = []
    jumps = [e for e in branch.events if e.kind in ("jump", "bifurcation")]
    pts = list(branch.points)
    for i, p in enumerate(pts):
        if i > 0:
            for e in jumps:
                assert e.point is not None and e.target is not None
                lo, hi = sorted((pts[i - 1].dx, p.dx))
                if lo <= e.dx <= hi and (e.dx - pts[i - 1].dx) * (p.dx - e.dx) >= 0:
                    xs += [e.point.dx, e.target.dx]
                    fs += [-e.point.fx, -e.target.fx]
        xs.append(p.dx)
        fs.append(-p.fx)
    return np.array(xs), np.array(fs)


def _trapezoid(values: FloatArray, x: FloatArray) -> float:
    return float(np.sum(0.5 * (values[1:] + values[:-1]) * np.diff(x)))


def hysteresis(
    chain: Chain, dx_max: float, points: int = 81, *, dy: float = 0.0, method: Method = "reduced"
) -> Hysteresis:
    """Load from ``dx = 0`` to ``dx_max`` and back, following the chain's history.

    Parameters
    ----------
    dx_max : float
        Largest shortening (nonzero, reachable).
    points : int
        Shortenings per direction (``>= 2``), evenly spaced.

    Returns
    -------
    Hysteresis
    """
    require_rigid(chain, "hysteresis")
    top = as_scalar("dx_max", dx_max)
    if top == 0:
        raise InputError("dx_max", dx_max, "must be nonzero")
    held_tip(chain, top, dy)
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or points < 2:
        raise InputError("points", points, "must be a whole number >= 2")
    grid = np.linspace(0.0, top, int(points))
    sign = 1.0 if top > 0 else -1.0
    load = followed_path(
        chain,
        sign * grid if sign > 0 else grid,
        dy=dy,
        direction="loading" if sign > 0 else "unloading",
        method=method,
    )
    back = followed_path(
        chain,
        grid,
        dy=dy,
        direction="unloading" if sign > 0 else "loading",
        start=load.points[-1],
        method=method,
    )
    intervals: list[tuple[float, float]] = []
    back_at = {round(p.dx / chain.total_length, 12): p for p in back.points}
    open_lo: float | None = None
    for p in load.points:
        other = back_at.get(round(p.dx / chain.total_length, 12))
        differ = other is not None and not _same(chain, p, other)
        if differ and open_lo is None:
            open_lo = p.dx
        if not differ and open_lo is not None:
            intervals.append((open_lo, p.dx))
            open_lo = None
    if open_lo is not None:
        intervals.append((open_lo, load.points[-1].dx))
    x1, f1 = _curve(load)
    x2, f2 = _curve(back)
    work = _trapezoid(f1, x1) + _trapezoid(f2, x2)
    # a reversible cycle cancels to the accuracy of its points: rounding (eps per term of the
    # sum of |terms|) or the points' own solve (CYCLE_ACCURACY of it: Newton at the singular
    # straight end dx = 0 leaves force errors there), whichever is larger
    size = sum(float(np.sum(np.abs(0.5 * (f[1:] + f[:-1]) * np.diff(x)))) for x, f in ((x1, f1), (x2, f2)))
    bound = max(CANCEL_ULPS * (x1.size + x2.size) * np.finfo(float).eps, CYCLE_ACCURACY) * size
    if -bound <= work < 0:  # a negative within that accuracy is 0, not an energy gained
        work = 0.0
    drops = sum(
        chain.strain_energy(e.point.joint_angles) - chain.strain_energy(e.target.joint_angles)
        for e in (*load.events, *back.events)
        if e.kind == "jump" and e.point and e.target
    )
    return Hysteresis(
        loading=load,
        unloading=back,
        intervals=tuple(intervals),
        dissipated_energy=work,
        jump_energy=float(drops),
    )
