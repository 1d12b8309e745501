"""Pseudo-arclength continuation of one path: the step loop and its front door :func:`trace_path`.

:func:`advance` goes on from an accepted point by a tangent predictor and a Newton
corrector on the plane orthogonal to the tangent (or at a requested control value),
adapts the step, confirms folds with a shorter step, records the events between
consecutive points (:mod:`stiffchain.continuation.events`) and stops at the end, on lock-up or when
the branch runs away.  :func:`trace_path` validates the input and traces from the
unloaded chain or a given equilibrium; :func:`make_branch` turns the accepted points
into a :class:`~stiffchain.results.Branch`.  The small input checks here
(:func:`check_steps`, :func:`check_targets`, :func:`check_not_tilted`) are shared with
:mod:`stiffchain.continuation.branching` and :mod:`stiffchain.continuation.followed_curve`.
The step control is :class:`~stiffchain.continuation.tracer.TraceOptions`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stiffchain.continuation.events import quasi_buckling_events, record_events
from stiffchain.continuation.tracer import Control, Node, TraceOptions, Tracer, make_tracer
from stiffchain.errors import ConvergenceError, InputError
from stiffchain.model.chain import Chain, as_scalar, require_rigid
from stiffchain.model.kinematics import absolute_angles
from stiffchain.model.reach import check_shortening
from stiffchain.results import Branch, Equilibrium, Event, Status

__all__ = [
    "advance",
    "check_not_tilted",
    "check_steps",
    "check_targets",
    "completed",
    "default_max_steps",
    "make_branch",
    "trace_path",
    "with_unrefined",
]

FloatArray = NDArray[np.float64]
STRETCH = 1.3  # a step may stretch by this factor to land on the next target
CONTROL_STEP_MARGIN = 1.5  # an arclength step moves the control by at most this many largest control steps
STALL_FRACTION = 1e-3  # a stall: the control moved less than this fraction of what was asked
LAST_RESORT_STEPS = 16  # within this many shortest steps an unsure step is judged without the strict checks
START_POLISH_MOVE = 1e-6  # a given start polished by more than this (rad) is another point: not taken
START_RESIDUAL = 1e-8  # a given start with a larger residual is no equilibrium on the roller line
COMPLETED = "completed"  # the message of a path traced to its end
UNREFINED_NOTE = "event(s) not refined"  # what a message says of events that could not be refined
SAME_TARGET = 1e-14  # targets (and the end) closer than this times the control's size are one
MIN_CONTROL_STEP = 1e-12  # control steps at least this times the control's size; flatter slopes do not aim
HIT_SLACK = 1e-15  # a stretched step short of a target by less than this (times the size) reaches it
CONFIRM_SLACK = 1e-9  # relative slack of the step test that confirms a suspected event
STEP_ALLOWANCE = 20  # accepted steps a trace may take per planned step (steps shrink near events) ...
STEP_RESERVE = 200  # ... plus this many, before it gives up
AIM_BEND = 0.5  # the second-order aim at a target only while its correction to the step is below ~this/2


def default_max_steps(steps: int) -> int:
    """The accepted steps a trace of ``steps`` planned steps may take at most before it gives up."""
    return STEP_ALLOWANCE * steps + STEP_RESERVE


def advance(
    tr: Tracer, first: Node, end: float, targets: Sequence[float], steps: int, max_steps: int
) -> tuple[list[Node], Status, str]:
    """Trace from ``first`` (already a node) until the control reaches ``end``.

    Returns the accepted nodes (``first`` included), a status (``SUCCESS``: the end was
    reached; ``UNCERTAIN``: the step fell too short or ``max_steps`` ran out;
    ``TURNED_BACK``: the branch runs away past its start, or the chain locks up, so the
    end cannot be reached) and a message saying which.  A step is accepted only if it
    stays on its branch as far as can be seen (the fields of
    :class:`~stiffchain.continuation.tracer.TraceOptions`): the corrector converged within
    ``max_correction`` of the step from the predicted point, the tangent turned by at most
    ``max_turn``, the smallest reduced eigenvalue changed by at most ``max_eigen_change``
    of the Hessian's size, and a fold or a change of index was seen again by steps
    ``fold_confirm`` times shorter, down to ``crossing_step``; otherwise the step is
    shortened.
    """
    opts = tr.options
    nodes = [first]
    unit = tr.unit
    c_first = tr.value(first.u, first.lam)
    direction = 1.0 if end >= c_first else -1.0
    pending: list[float] = []
    ahead = (t for t in targets if direction * (t - c_first) > SAME_TARGET * unit)
    for t in sorted(ahead, key=lambda t: direction * t):
        if not pending or abs(t - pending[-1]) > SAME_TARGET * max(unit, abs(t)):
            pending.append(t)  # repeated targets are one point (else a zero step, a duplicate point)
    if not pending or abs(pending[-1] - end) > SAME_TARGET * max(unit, abs(end)):
        pending.append(end)
    span = abs(end - c_first)
    dc_max = max(span / max(steps, 1), MIN_CONTROL_STEP * unit)
    ds = opts.first_step
    ds_min = opts.min_step
    ds_max = opts.max_step
    node = first
    suspect: float | None = None  # length of the step that first saw an unconfirmed fold or index change
    since = 0.0  # arclength travelled since then (the suspicion lapses beyond the suspect step)
    bend: FloatArray | None = None  # the path's curvature over the last accepted step (see _bend)
    turn = 0.0  # with it, the rate of change of dc/ds over that step
    for _ in range(max_steps):
        c_now = tr.value(node.u, node.lam)
        slope = tr.rate(node.u, node.lam, node.tangent)  # dc/ds
        if abs(slope) > MIN_CONTROL_STEP * unit:
            ds = min(ds, CONTROL_STEP_MARGIN * dc_max / abs(slope))
        # relative step control where the force is large (near full extension or lock-up)
        ds = min(max(ds, ds_min), ds_max * max(1.0, float(np.hypot(node.lam, node.u[-1])) / tr.force_scale))
        target = pending[0]
        # would this step (stretched by at most STRETCH) pass the next target? then aim at it
        reach = direction * (c_now + STRETCH * ds * slope - target)
        hit = direction * slope > 0 and reach >= -HIT_SLACK * unit
        step = min(STRETCH * ds, (target - c_now) / slope) if hit else ds
        up = node.u + step * node.tangent[:-1]
        lp = node.lam + step * node.tangent[-1]
        # a step aimed at a target starts its corrector from the second-order predictor (its
        # point is the target's either way); the acceptance tests stay the first-order ones.
        # A free step keeps the first-order start: fewer iterations grow later steps sooner
        before = tr.newton_iterations
        if hit:
            su, sl = (up, lp) if bend is None else _predicted(node, bend, _aim(target - c_now, slope, turn))
            solved = tr.at_value(su, sl, target)
        else:
            solved = tr.on_plane(up, lp, node.tangent)
        new = None if solved is None else _checked(tr, node, solved, up, lp, step)
        if new == "unsure" and step <= LAST_RESORT_STEPS * ds_min:
            new = _checked(tr, node, solved, up, lp, step, strict=False)  # type: ignore[arg-type]
        if new is None or new == "unsure":
            ds, bend = 0.5 * step, None
            if ds < ds_min:
                return nodes, Status.UNCERTAIN, f"step size fell below {ds_min:g} at {tr.control}={c_now:.6g}"
            continue
        assert isinstance(new, Node)
        slope_new = tr.rate(new.u, new.lam, new.tangent)
        folded = slope * slope_new < 0
        index_a, index_b = node.point.index, new.point.index
        if folded and index_a == index_b >= 0:
            # at a real fold of the control the reduced Hessian is singular, so the index
            # changes: a turn without one is a jump onto a nearby branch (the predictor
            # overshot a knee sharper than the step, near an imperfect bifurcation)
            ds, bend = 0.5 * step, None
            if ds < ds_min:
                return nodes, Status.UNCERTAIN, f"step size fell below {ds_min:g} at {tr.control}={c_now:.6g}"
            continue
        changed = folded or (index_a != index_b and min(index_a, index_b) >= 0)
        confirm, crossing = opts.fold_confirm, opts.crossing_step
        if changed and (suspect is None or step > min(suspect / confirm * (1 + CONFIRM_SLACK), crossing)):
            # unconfirmed fold or index change: home in on it (each sighting by a step longer
            # than crossing_step asks for one fold_confirm times shorter) until a step that
            # short, and fold_confirm times shorter than the last long sighting, still sees it
            if suspect is None:
                suspect, since = step, 0.0
            elif step > crossing:
                suspect = min(suspect, step)
            ds, bend = min(0.5 * step, suspect / confirm), None
            continue
        # the suspicion holds while the path approaches the change in shorter steps (else
        # each new sighting would ask for a yet shorter step and the trace would creep)
        since += step
        if changed or suspect is None or since > suspect:
            suspect = None
        new.target = hit
        record_events(tr, node, new)
        bend, turn = (
            _bend(tr, node, new, slope_new - slope) if index_a == index_b and not changed else (None, 0.0)
        )
        nodes.append(new)
        if len(nodes) > 2:  # only the newest node's eigenvector starts anything (the next point's
            nodes[-2].vector = None  # stability test): a long chain's would take n floats a node
            nodes[-3].direction = None  # and only the newest two nodes' tangents
        node = new
        used = tr.newton_iterations - before
        if used <= opts.few_iterations:
            ds *= opts.step_growth
        elif used >= opts.many_iterations:
            ds *= opts.step_shrink
        if hit:
            pending.pop(0)
            if not pending:
                return nodes, Status.SUCCESS, COMPLETED
        elif float(np.hypot(node.lam, node.u[-1])) > opts.force_limit * tr.force_scale:
            return (
                nodes,
                Status.TURNED_BACK,  # the value of a path that goes no further
                (
                    f"the tip force passed {opts.force_limit:g} times the force scale at "
                    f"{tr.control}={tr.value(node.u, node.lam):.6g}: the chain locks up"
                ),
            )
        elif len(nodes) > opts.stall_steps and _stalled(tr, nodes, end, dc_max):
            return (
                nodes,
                Status.TURNED_BACK,  # the value of a path that goes no further
                (
                    f"{tr.control} stalled at {tr.value(node.u, node.lam):.6g} over {opts.stall_steps} "
                    f"steps while the force grew to {node.lam:.4g}: the chain locks up"
                ),
            )
        elif direction * (tr.value(node.u, node.lam) - c_first) < -span:
            away = f"the branch runs away from {tr.control}={end:g} (turned back past the start)"
            return nodes, Status.TURNED_BACK, away
    where = f"{tr.control}={tr.value(node.u, node.lam):.6g}"
    return nodes, Status.UNCERTAIN, f"stopped after {max_steps} steps at {where}"


def _checked(
    tr: Tracer,
    node: Node,
    solved: tuple[FloatArray, float],
    up: FloatArray,
    lp: float,
    step: float,
    *,
    strict: bool = True,
) -> Node | str | None:
    """The new node if the corrected point ``solved`` stays on the branch of ``node``.

    None if its tangent cannot be computed; ``"unsure"`` (with ``strict``) if the
    corrector went far, the tangent turned too much or the smallest eigenvalue jumped.
    """
    u_new, l_new = solved
    try:
        t_new = tr.tangent(u_new, l_new, node.tangent)
    except ConvergenceError:
        return None
    if strict and (
        tr.dot(t_new, node.tangent) < np.cos(tr.options.max_turn)
        or tr.distance(u_new, l_new, up, lp) > tr.options.max_correction * step
    ):
        return "unsure"
    point = tr.equilibrium(u_new, l_new, node.vector)
    change = abs(point.min_eigenvalue - node.point.min_eigenvalue)
    limit = tr.options.max_eigen_change * tr.hessian_size(node.u, node.lam)
    if strict and np.isfinite(change) and change > limit:
        return "unsure"
    return Node(u_new, l_new, t_new, point, vector=tr.last_vector, shape=tr.shape_of(u_new, l_new, point))


def _bend(tr: Tracer, old: Node, new: Node, slope_change: float) -> tuple[FloatArray | None, float]:
    """The path's curvature over the accepted step ``old`` -> ``new``, for the next predictor.

    The change of the unit tangent, and ``slope_change`` (that of ``dc/ds``), over the
    step's chord length (in the tracer's metric): the second-order predictor
    ``x + s t + s**2 / 2 * bend`` starts the corrector a step's curvature closer to the
    path, and :func:`_aim` lands it on a target to second order.  ``(None, 0)`` (the
    first-order predictor) when the chord is empty.
    """
    length = tr.distance(new.u, new.lam, old.u, old.lam)
    if not length > 0.0:
        return None, 0.0
    return (new.tangent - old.tangent) / length, slope_change / length


def _predicted(node: Node, bend: FloatArray, step: float) -> tuple[FloatArray, float]:
    """The second-order predictor ``x + step * t + step**2 / 2 * bend`` from ``node``."""
    ahead = node.tangent + (0.5 * step) * bend
    return node.u + step * ahead[:-1], float(node.lam + step * ahead[-1])


def _aim(gap: float, slope: float, turn: float) -> float:
    """The step ``s`` with ``slope * s + turn * s**2 / 2 = gap`` nearest ``gap / slope``.

    The root of the quadratic that tends to the linear one (stable form); the linear step
    where there is no such root or the quadratic term is large (the curvature estimate is
    then not to be trusted this far).
    """
    linear = gap / slope
    disc = 1.0 + 2.0 * turn * linear / slope
    if not abs(disc - 1.0) <= AIM_BEND:
        return linear
    return 2.0 * linear / (1.0 + float(np.sqrt(disc)))


def _stalled(tr: Tracer, nodes: list[Node], end: float, dc_max: float) -> bool:
    """A lock-up: the control stalls while the tip force grows far past the force scale.

    Stalled: the control moved less than :data:`STALL_FRACTION` of what was asked over
    the last ``stall_steps`` steps (the way left, or ``stall_steps`` steps of the largest
    control step ``dc_max`` if that is shorter: dense targets ask for short steps).  A
    locked chain resists with an unbounded force, so the stall counts only if the force is
    above ``stall_force`` force scales and at least doubled over those steps; a nearly
    straight chain that sits at its buckling load while dx barely moves is not locked.
    """
    opts = tr.options
    old, last = nodes[-opts.stall_steps], nodes[-1]
    now = tr.value(last.u, last.lam)
    before = tr.value(old.u, old.lam)
    if abs(now - before) >= STALL_FRACTION * min(abs(end - now), opts.stall_steps * dc_max):
        return False
    f_now = float(np.hypot(last.lam, last.u[-1]))
    f_before = float(np.hypot(old.lam, old.u[-1]))
    return f_now > opts.stall_force * tr.force_scale and f_now >= 2.0 * f_before


def check_not_tilted(chain: Chain) -> None:
    """Refuse a chain bent only at the base joint: a tilted straight chain, not an imperfect one.

    The roller reaction lines the tip force up with the chain, so it stays straight up to its
    buckling load like a perfect column, and cannot be traced from rest under ``dx``.
    """
    q0 = chain.initial_angles
    if q0[0] != 0.0 and not np.any(q0[1:]):
        raise InputError(
            "initial_angles",
            q0.tolist(),
            "bends only the base joint, which just tilts a "
            "straight chain (a perfect column, which cannot shorten before it buckles): "
            "give the base joint 0, or bend another joint for an imperfect chain",
        )


def check_steps(steps: int, name: str = "steps") -> int:
    """``steps`` as an int; an :class:`~stiffchain.errors.InputError` naming ``name`` unless positive."""
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise InputError(name, steps, "must be a positive whole number")
    return int(steps)


def check_targets(targets: ArrayLike | None) -> list[float]:
    """The requested control values as a list of floats (empty for None)."""
    if targets is None:
        return []
    try:
        values = np.atleast_1d(np.asarray(targets, dtype=float))
    except (TypeError, ValueError) as exc:
        raise InputError("targets", targets, "must be numbers") from exc
    return [as_scalar("targets", t) for t in values.ravel()]


def _start_node(tr: Tracer, u: FloatArray, lam: float, guess: FloatArray, direction: float) -> Node:
    """The first node, its tangent oriented so that the control moves in ``direction``.

    The orientation uses the real rate of the control along the tangent, ``grad(c) . t``:
    the sign of the weighted product with ``guess`` can differ and send the trace the
    wrong way (into tension instead of shortening).
    """
    try:
        t = tr.tangent(u, lam, guess / np.sqrt(tr.dot(guess, guess)))
    except ConvergenceError:
        # a nearly straight chain: the control's gradient is almost orthogonal to the path
        # (which starts along the force), so it makes a singular row; use the force instead
        along = np.zeros(u.size + 1)
        along[-1] = 1.0
        t = tr.tangent(u, lam, along / np.sqrt(tr.dot(along, along)))
    gu, gl = tr.gradient(u, lam)
    rate = float(np.dot(gu, t[:-1]) + gl * t[-1])
    if direction * rate < 0:
        t = -t
    return Node(u, lam, t, tr.equilibrium(u, lam), vector=tr.last_vector)


def trace_path(
    chain: Chain,
    *,
    control: Control = "dx",
    dx_max: float | None = None,
    force_max: float | None = None,
    steps: int = 100,
    targets: ArrayLike | None = None,
    start: Equilibrium | None = None,
    max_steps: int | None = None,
    options: TraceOptions | None = None,
) -> Branch:
    """Follow the equilibrium path of ``chain`` (tip on its roller line) from ``start``.

    Parameters
    ----------
    chain
        A chain with ``tip="roller"``.  Under ``control="dx"`` a straight chain cannot
        shorten before it buckles: use :func:`curve` or :func:`buckled_branches`.
    control : {"dx", "force"}
        Tip shortening (displacement control) or the axial force ``fx`` (dead load).
    dx_max, force_max : float
        Where to stop (``dx_max`` for ``control="dx"``, ``force_max`` = ``fx`` for
        ``control="force"``; negative ``dx_max`` is tension, negative ``force_max``
        compression).
    steps : int
        The control advances at most ``|end - start| / steps`` per step (the step is
        adaptive below that).
    targets : (k,), optional
        Control values to land on exactly (solved there, not interpolated).
    start : Equilibrium, optional
        An equilibrium on the roller line to start from (default: the unloaded chain).
    max_steps : int, optional
        Give up after this many accepted steps (default :func:`default_max_steps`).
    options : TraceOptions, optional
        The step control (default ``TraceOptions()``).

    Returns
    -------
    Branch
        Every accepted point in the order traced, with the events.  ``status`` is
        ``UNCERTAIN`` when the path stopped short of its end or an event could not be
        refined (``message`` says which).  ``targets``
        holds the indices of the points that sit exactly on ``targets`` and the end.

    Examples
    --------
    >>> from stiffchain.model.files import load_model
    >>> branch = trace_path(load_model("paper-three-link").chain, control="force", force_max=-3.5,
    ...                     steps=20)
    >>> [(e.kind, round(e.fx, 9)) for e in branch.events if e.kind == "bifurcation"]
    [('bifurcation', -1.0), ('bifurcation', -3.0)]
    """
    require_rigid(chain, "trace_path")
    if not isinstance(chain, Chain):
        raise InputError("chain", chain, "must be a stiffchain.Chain")
    tr = make_tracer(chain, control, options)
    steps = check_steps(steps)
    max_steps = default_max_steps(steps) if max_steps is None else check_steps(max_steps, "max_steps")
    if control == "dx":
        if dx_max is None:
            raise InputError("dx_max", None, "control='dx' needs dx_max")
        end = as_scalar("dx_max", dx_max)
        check_shortening(chain, end, "dx_max")
        if chain.is_straight and start is None:
            raise InputError(
                "control",
                control,
                "a straight chain cannot shorten before it buckles: "
                "use curve() or buckled_branches(), or control='force'",
            )
        if start is None:
            check_not_tilted(chain)
    else:
        if force_max is None:
            raise InputError("force_max", None, "control='force' needs force_max")
        end = as_scalar("force_max", force_max)
    goal = check_targets(targets)
    if control == "dx":
        for t in goal:
            check_shortening(chain, t, "targets")
    if start is None:
        theta = absolute_angles(chain.initial_angles)
        u, lam = np.append(theta, 0.0), 0.0
    else:
        if not isinstance(start, Equilibrium):
            raise InputError("start", start, "must be a stiffchain.results.Equilibrium")
        theta = absolute_angles(start.joint_angles)
        u, lam = np.append(theta, -start.fy), start.fx
        if tr.problem.residual_norm(u, lam) > tr.tol:  # polish it at its control value (other solvers' tests)
            polished = tr.at_value(u, lam, tr.value(u, lam))
            if polished is not None and float(np.abs(polished[0][:-1] - theta).max()) <= START_POLISH_MOVE:
                u, lam = polished
        if tr.problem.residual_norm(u, lam) > START_RESIDUAL:
            raise InputError("start", start.dx, "is not an equilibrium with the tip on the roller line")
    gu, gl = tr.gradient(u, lam)
    guess = np.append(gu, gl)
    c0 = tr.value(u, lam)
    if end < c0:
        guess = -guess
    if not np.any(guess):
        guess = np.zeros(u.size + 1)
        guess[-1] = 1.0 if end >= c0 else -1.0
    first = _start_node(tr, u, lam, guess, 1.0 if end >= c0 else -1.0)
    nodes, status, message = advance(tr, first, end, goal, steps, max_steps)
    return make_branch(tr, nodes, status, message, label=f"{control} path")


def make_branch(
    tr: Tracer,
    nodes: list[Node],
    status: Status,
    message: str,
    *,
    label: str,
    mode: int | None = None,
    sign: int = 0,
) -> Branch:
    """The branch of the accepted ``nodes``: points, the events in path order, the work counts.

    Quasi-buckling events are found here (they need the whole stable stretch).  A branch
    that carries an event that could not be refined is at least ``UNCERTAIN``
    (:func:`with_unrefined`).
    """
    events = sorted(tr.events + quasi_buckling_events(tr, nodes), key=lambda e: _order(nodes, e))
    status, message = with_unrefined(events, status, message)
    marked = [i for i, nd in enumerate(nodes) if nd.target]
    return Branch(
        points=tuple(nd.point for nd in nodes),
        events=tuple(events),
        label=label,
        mode=mode,
        sign=sign,
        status=status,
        message=message,
        steps=len(nodes) - 1,
        newton_iterations=tr.newton_iterations,
        targets=tuple(marked),
    )


def with_unrefined(events: Sequence[Event], status: Status, message: str) -> tuple[Status, str]:
    """``status`` and ``message`` of a path carrying ``events``, naming those not refined.

    A path with an event that could not be refined (its status is not a success) is at
    least ``UNCERTAIN``; the message counts and locates those events.
    """
    unrefined = [e for e in events if not e.success]
    if not unrefined:
        return status, message
    status = Status(max(int(status), int(Status.UNCERTAIN)))
    if UNREFINED_NOTE in message:  # already said (a followed curve passing a branch's message on)
        return status, message
    where = ", ".join(f"{e.kind} at dx={e.dx:.6g}, fx={e.fx:.6g}" for e in unrefined)
    return status, f"{message}; {len(unrefined)} {UNREFINED_NOTE}, reported at a step's end point: {where}"


def completed(branch: Branch) -> bool:
    """True when ``branch`` was traced to its end (whether or not each event was refined)."""
    return branch.status == Status.SUCCESS or branch.message.split(";")[0] == COMPLETED


def _order(nodes: list[Node], event: Event) -> int:
    if event.point is None:
        return 0
    # position along the path: the nearest node in joint-angle space
    q = event.point.joint_angles
    return int(np.argmin([float(np.max(np.abs(nd.point.joint_angles - q))) for nd in nodes]))
