"""The followed force-deflection curve: the chain's history under displacement control, and snaps.

:func:`curve` reports the chain's state at requested shortenings as it is loaded from
rest: it traces the path (:mod:`stiffchain.continuation.arclength`), goes on along a stable branch
where the path loses stability at a bifurcation (:mod:`stiffchain.continuation.branching`), and where
no stable branch goes on the chain snaps: :func:`snap_target` finds the stable state the
energy descends to just past that point (the core's landing algorithm,
:func:`stiffchain.mechanics.landing.land`, from the point pushed along its critical
direction) and the trace goes on from there.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stiffchain.continuation.arclength import (
    COMPLETED,
    check_not_tilted,
    check_steps,
    completed,
    default_max_steps,
    trace_path,
    with_unrefined,
)
from stiffchain.continuation.branching import buckled_branches, switch_at
from stiffchain.continuation.tracer import TraceOptions, make_tracer
from stiffchain.critical.modes import buckling
from stiffchain.errors import InputError
from stiffchain.linalg.threads import one_blas_thread
from stiffchain.mechanics.landing import land_from
from stiffchain.mechanics.loading import LoadCase, Potential
from stiffchain.model.chain import Chain, as_scalar, require_rigid
from stiffchain.model.kinematics import absolute_angles, unloaded_tip
from stiffchain.model.reach import at_pinned_base, check_shortening
from stiffchain.results import Branch, Equilibrium, Event, Status

__all__ = ["DEFAULT_DX_FRACTION", "curve", "default_dx_max", "snap_target"]

FloatArray = NDArray[np.float64]
DEFAULT_DX_FRACTION = 0.5  # default range of curve(), `stiffchain curve` and `plot`: half the total length
SAME_DX = 1e-9  # shortenings closer than this times the total length (or |dx|) are the same point or event
BEFORE_DX = 1e-12  # a point or event at most this (times the length) past another counts as before it


def default_dx_max(chain: Chain) -> float:
    """The largest shortening of a curve when none is asked for: half the chain's total length."""
    return DEFAULT_DX_FRACTION * chain.total_length


@one_blas_thread
def curve(
    chain: Chain,
    dx_values: ArrayLike | None = None,
    *,
    dx_max: float | None = None,
    points: int = 51,
    steps: int | None = None,
    options: TraceOptions | None = None,
) -> Branch:
    """The followed force-deflection curve of a roller chain at the requested shortenings.

    A straight chain stays straight up to its first eigen-force (the points at
    ``dx = 0`` are the unloaded chain and the bifurcation point), then follows the stable
    buckled branch ``+mode 1``; any other chain is followed from its unloaded state
    (negative ``dx``, tension, too); where that path loses stability at a bifurcation the
    curve goes on along a stable branch leaving there (the chain's history), where it
    loses stability at a fold the curve goes on along the connected path and ``message``
    says the chain would snap (the global-minimum path of :mod:`stiffchain.search`
    is the other view).  Each returned point is solved exactly at its ``dx``, not
    interpolated.

    Parameters
    ----------
    chain
        A chain with ``tip="roller"``.
    dx_values : (k,), optional
        Shortenings ``x0 - x`` to report.
    dx_max, points
        Instead of ``dx_values``: ``points`` values from 0 to ``dx_max`` (default
        :func:`default_dx_max`, half the total length, as on the command line).
    steps : int, optional
        Continuation steps over the range (default ``max(50, 2 * points)``, at most 1000:
        denser targets bound the step themselves).
    options : TraceOptions, optional
        The step control (default ``TraceOptions()``), also the number of branch switches
        and snaps allowed (``max_switches``) and how far past a lost stability a snap lands
        (``snap_step``).

    Returns
    -------
    Branch
        ``label="followed"``; points in the order of ``dx_values``, the events of the
        traced path; ``trace`` holds every branch traced on the way.

    Examples
    --------
    >>> from stiffchain.model.files import load_model
    >>> branch = curve(load_model("paper-three-link").chain, [0.0, 2 * (1 - np.cos(0.5))])
    >>> [round(p.fx, 9) for p in branch.points] == [0.0, -1.0, round(-0.5 / np.sin(0.5), 9)]
    True
    """
    require_rigid(chain, "curve")
    if not isinstance(chain, Chain):
        raise InputError("chain", chain, "must be a stiffchain.Chain")
    if dx_values is None:
        end = default_dx_max(chain) if dx_max is None else as_scalar("dx_max", dx_max)
        check_shortening(chain, end, "dx_max")
        points = check_steps(points, "points")
        values = np.linspace(0.0, end, points) if points > 1 else np.array([end])
    else:
        if dx_max is not None:
            raise InputError("dx_max", dx_max, "sets a range from 0 instead of dx_values: give one of them")
        try:
            values = np.atleast_1d(np.asarray(dx_values, dtype=float))
        except (TypeError, ValueError) as exc:
            raise InputError("dx_values", dx_values, "must be numbers") from exc
        if values.ndim != 1 or values.size == 0:
            raise InputError("dx_values", dx_values, "must be a non-empty list of numbers")
        if not np.all(np.isfinite(values)):
            raise InputError("dx_values", values.tolist(), "must be finite")
    for v in values:
        check_shortening(chain, float(v), "dx_values")
    check_not_tilted(chain)
    if options is None:
        options = TraceOptions()
    # dense targets bound the step themselves (each is solved exactly): no more than 1000 steps asked
    steps = max(50, min(2 * values.size, 1000)) if steps is None else check_steps(steps)
    positive = values[values > 0]
    negative = values[values < 0]
    traces: list[Branch] = []
    finals: list[Branch] = []
    chosen: dict[float, list[Equilibrium]] = {}
    if chain.is_straight:
        tr = make_tracer(chain, "dx", options)
        unloaded = tr.equilibrium(np.zeros(chain.n + 1), 0.0)
        notes: list[str] = []
        if positive.size:
            end = float(positive.max())
            branch = buckled_branches(
                chain, modes=1, dx_max=end, steps=steps, targets=positive, options=options
            )[0]
            bif = branch.points[0]
            traces, landed, events, note = _follow(chain, positive, end, steps, options, first=branch)
            notes.extend([note] if note else [])
            finals.append(traces[-1])
        else:
            bif = tr.equilibrium(np.zeros(chain.n + 1), -buckling(chain, modes=1).critical_force)
            events = [Event("bifurcation", 0.0, bif.fx, bif, "mode 1 (straight chain buckles)")]
            landed = []
        chosen[0.0] = [unloaded, bif]
    else:
        chosen[0.0] = [
            make_tracer(chain, "dx", options).equilibrium(
                np.append(absolute_angles(chain.initial_angles), 0.0), 0.0
            )
        ]
        events, landed, notes = [], [], []
        for part in (positive, negative):
            if part.size:
                end = float(part.max() if part is positive else part.min())
                found_traces, found_points, found_events, note = _follow(chain, part, end, steps, options)
                traces.extend(found_traces)
                finals.append(found_traces[-1])
                landed.extend(found_points)
                events.extend(found_events)
                notes.extend([note] if note else [])
    out: list[Equilibrium] = []
    status, message = Status.SUCCESS, "; ".join([COMPLETED, *notes])
    landed.sort(key=lambda p: p.dx)
    landed_dx = np.array([p.dx for p in landed])
    for v in values:
        tol = SAME_DX * max(chain.total_length, abs(v))
        found = chosen[0.0] if v == 0 else [_nearest(landed, landed_dx, float(v), tol)]
        if not found or found[0] is None:
            # keep why the path stopped (a snap with nowhere to land, too many switches)
            reason = "".join(f"; {note}" for note in notes)
            status, message = Status.UNCERTAIN, f"the path did not reach dx={v:g}{reason}"
            continue
        out.extend(p for p in found if p is not None)
    for branch in finals:  # the earlier traces were left at a switch or a jump
        if branch.status:
            status, message = branch.status, branch.message
    status, message = with_unrefined(events, status, message)  # also those of the earlier traces
    return Branch(
        points=tuple(out),
        events=tuple(events),
        label="followed",
        status=status,
        message=message,
        steps=sum(b.steps for b in traces),
        newton_iterations=sum(b.newton_iterations for b in traces),
        trace=tuple(traces),
    )


def _nearest(points: list[Equilibrium], dxs: FloatArray, v: float, tol: float) -> Equilibrium | None:
    """The point of ``points`` (sorted by ``dx``, given as ``dxs``) nearest ``dx = v``, within ``tol``."""
    i = int(np.searchsorted(dxs, v))
    near = [j for j in (i - 1, i) if 0 <= j < dxs.size and abs(dxs[j] - v) <= tol]
    return min((points[j] for j in near), key=lambda p: abs(p.dx - v), default=None)


def _follow(
    chain: Chain,
    targets: FloatArray,
    end: float,
    steps: int,
    options: TraceOptions,
    first: Branch | None = None,
) -> tuple[list[Branch], list[Equilibrium], list[Event], str]:
    """Trace from the unloaded state (or take ``first``, already traced) and follow the
    chain's history: where stability is lost at a bifurcation, go on along a stable branch
    leaving it; where no stable branch leaves (a fold, or an unstable pitchfork), the chain
    snaps: a ``jump`` event to the stable state the energy descends to just past that
    point (:func:`snap_target`), and the trace goes on from there.  Returns the traces,
    the points on the targets, the events, and a note when the path had to stop."""
    direction = 1.0 if end > 0 else -1.0
    unit = chain.total_length  # tolerances on dx are relative to it
    max_steps = default_max_steps(steps)
    branch = (
        first
        if first is not None
        else trace_path(chain, control="dx", dx_max=end, steps=steps, targets=targets, options=options)
    )
    traces: list[Branch] = []
    landed: list[Equilibrium] = []
    events: list[Event] = []
    note = ""
    for _ in range(options.max_switches + 1):
        traces.append(branch)
        marked_idx: list[int] = list(branch.targets)
        marked = [branch.points[i] for i in marked_idx]
        loss = next(
            (e for e in branch.events if e.kind == "stability_change" and e.detail.startswith("stable")), None
        )
        if loss is None:
            landed.extend(marked)
            events.extend(branch.events)
            break
        bif = next(
            (
                e
                for e in branch.events
                if e.kind == "bifurcation"
                and e.point is not None
                and abs(e.dx - loss.dx) <= SAME_DX * max(unit, abs(loss.dx))
            ),
            None,
        )
        switched = None
        if bif is not None and not at_pinned_base(chain, bif.dx):
            remaining = [t for t in targets if direction * (t - bif.dx) > 0]
            for sign in (1, -1):
                tr = make_tracer(chain, "dx", options)
                candidate = switch_at(tr, bif, sign, end, steps, max_steps, remaining)
                if completed(candidate) and len(candidate.points) > 1 and candidate.points[1].stable:
                    switched = candidate
                    break
        if switched is not None and bif is not None:
            landed.extend(p for p in marked if direction * (p.dx - bif.dx) < 0)
            events.extend(
                e
                for e in branch.events
                if direction * (e.dx - bif.dx) <= BEFORE_DX * unit and e is not bif and e is not loss
            )
            detail = f"{bif.detail}; the path goes on along the stable branch {switched.label}"
            events.append(Event(kind="bifurcation", dx=bif.dx, fx=bif.fx, point=bif.point, detail=detail))
            events.append(loss)
            branch = Branch(
                points=switched.points,
                events=switched.events[1:],
                label=switched.label,
                sign=switched.sign,
                status=switched.status,
                message=switched.message,
                steps=switched.steps,
                newton_iterations=switched.newton_iterations,
                targets=switched.targets,
                trace=switched.trace,
            )
            continue
        # no stable branch goes on: the chain snaps.  Keep what lies before the loss of
        # stability along the trace (a fold turns back: later points may have smaller dx)
        assert loss.point is not None
        cut = _order_in(branch.points, loss.point)
        landed.extend(
            p
            for i, p in zip(marked_idx, marked, strict=True)
            if i <= cut and direction * (p.dx - loss.dx) <= BEFORE_DX * max(unit, abs(loss.dx))
        )
        kept = [
            e
            for e in branch.events
            if _order_in(branch.points, e.point) <= cut
            and direction * (e.dx - loss.dx) <= SAME_DX * max(unit, abs(loss.dx))
        ]
        events.extend(kept)
        if direction * (end - loss.dx) <= 0:
            break
        target = snap_target(chain, loss.point, direction=int(direction), options=options)
        at_fold = any(
            e.kind == "fold" and abs(e.dx - loss.dx) <= SAME_DX * max(unit, abs(loss.dx)) for e in kept
        )
        why = "a fold" if at_fold else "a bifurcation with no stable branch"
        if at_pinned_base(chain, loss.dx):
            why = "the tip passing the pinned base (the chain turns over about it)"
        if target is None:
            note = (
                f"stability is lost at {why} at dx={loss.dx:.6g} and no stable state was found to "
                "snap to: the followed path stops there"
            )
            break
        events.append(
            Event(
                kind="jump",
                dx=loss.dx,
                fx=loss.fx,
                point=loss.point,
                target=target,
                detail=f"{loss.point.shape} -> {target.shape}: the chain snaps at {why} to the "
                f"stable state at dx={target.dx:.6g}, fx={target.fx:.6g}",
            )
        )
        remaining = [t for t in targets if direction * (t - target.dx) > 0]
        if direction * (end - target.dx) <= 0:
            break
        branch = trace_path(
            chain,
            control="dx",
            dx_max=end,
            steps=steps,
            targets=remaining,
            start=target,
            max_steps=max_steps,
            options=options,
        )
    else:
        note = f"more than {options.max_switches} branch switches or jumps: the followed path stops there"
    events.sort(key=lambda e: direction * e.dx)
    return traces, landed, events, note


def _order_in(points: Sequence[Equilibrium], point: Equilibrium | None) -> int:
    """Index of the point of ``points`` nearest ``point`` in joint-angle space."""
    if point is None:
        return 0
    q = point.joint_angles
    return int(np.argmin([float(np.max(np.abs(p.joint_angles - q))) for p in points]))


def snap_target(
    chain: Chain, point: Equilibrium, *, direction: int = 1, options: TraceOptions | None = None
) -> Equilibrium | None:
    """The stable state a chain under displacement control snaps to from ``point``.

    ``point`` is where the followed path loses stability (a fold, or a bifurcation with no
    stable branch leaving it).  The tip is moved ``options.snap_step`` times the total length
    further in ``direction`` (+1: more shortening) and the energy is lowered from
    ``point`` pushed along its critical direction (both signs) by the core's landing
    algorithm (:func:`stiffchain.mechanics.landing.land`: a damped constrained descent,
    O(n) a step, polished by Newton).  Returns the stable equilibrium reached (index 0,
    residual checked, the lower of the two sides), or None if none was found.
    """
    if direction not in (1, -1):
        raise InputError("direction", direction, "must be 1 or -1")
    if options is None:
        options = TraceOptions()
    dx_past = point.dx + direction * options.snap_step * chain.total_length
    try:
        check_shortening(chain, dx_past, "dx")
    except InputError:
        return None
    return land_at(chain, point, dx_past)


def land_at(chain: Chain, point: Equilibrium, dx: float) -> Equilibrium | None:
    """The lowest stable equilibrium with the tip held at shortening ``dx`` reached from ``point``.

    The core's one landing entry (:func:`stiffchain.mechanics.landing.land_from`): ``point``,
    held where it is, gives the critical direction; both sides of it are landed with the
    tip held at ``dx``.  The polished state is returned as a path point (classified, the
    core's residual), with no second Newton.
    """
    x0, y0 = unloaded_tip(chain)
    target = np.array([x0 - dx, y0])
    theta_p = absolute_angles(point.joint_angles)
    here = Potential(chain, LoadCase("pinned", point=np.asarray(point.tip, dtype=float)))
    there = Potential(chain, LoadCase("pinned", point=target))
    landing = land_from(here, theta_p, -np.asarray(point.force, dtype=float), there)
    if landing is None:
        return None
    fx, fy = there.tip_force(landing.nu)
    return make_tracer(chain, "dx").equilibrium(np.append(landing.theta, -fy), float(fx))
