"""Pseudo-arclength continuation of one path: the step loop and its front door :func:`trace_path`.

:func:`_run` advances from an accepted point by a tangent predictor and a Newton
corrector on the plane orthogonal to the tangent (or at a requested control value),
adapts the step, confirms folds with a shorter step, records the events between
consecutive points (:mod:`stiffchain.continuation.events`) and stops at the end, on lock-up or when
the branch runs away.  :func:`trace_path` validates the input and traces from the
unloaded chain or a given equilibrium; the small input checks here are shared with
:mod:`stiffchain.continuation.branching` and :mod:`stiffchain.continuation.followed_curve`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stiffchain.continuation.events import _events, _quasi_buckling
from stiffchain.continuation.tracer import Control, _Node, _Tracer, _tracer
from stiffchain.errors import ConvergenceError, InputError
from stiffchain.model.chain import Chain, as_scalar
from stiffchain.model.kinematics import absolute_angles
from stiffchain.model.reach import check_shortening
from stiffchain.results import Branch, Equilibrium, Event

__all__ = ["trace_path"]

FloatArray = NDArray[np.float64]
FORCE_LIMIT = 1e4  # stop when the tip force exceeds this many force scales (a locked chain)
STALL_STEPS = 40  # stop when the control moved less than 1e-3 of what was asked in this many steps
STALL_FORCE = 10.0  # ... while the tip force, above this many force scales, at least doubled
MAX_TURN = 0.35  # largest angle (rad, in the scaled metric) between successive tangents
MAX_CORRECTION = 0.5  # largest corrector distance from the predicted point, as a fraction of the step
MAX_EIGEN_CHANGE = 0.05  # largest change of the smallest reduced eigenvalue in one step, relative to |H|
# A step across which the control turns back, or the stability index changes, is accepted
# only once a step this many times shorter sees the same change: a long predictor step
# over a sharp knee can land on another branch, and the apparent fold or bifurcation is
# then the jump (an imperfect column near its Euler load).
FOLD_CONFIRM = 4.0
# Near an imperfect bifurcation the stable path turns sharply past a nearby unstable branch,
# and a step several times shorter can still land on it: a fold or an index change is
# believed only when a step this short (in the scaled metric) still sees it, so a near miss
# is resolved by steps that follow the turn.
CROSSING_STEP = 1e-3


def _run(
    tr: _Tracer, first: _Node, end: float, targets: Sequence[float], steps: int, max_steps: int
) -> tuple[list[_Node], int, str]:
    """Trace from ``first`` (already a node) until the control reaches ``end``.

    A step is accepted only if it stays on its branch as far as can be seen: the corrector
    converged within :data:`MAX_CORRECTION` of the step from the predicted point, the
    tangent turned by at most :data:`MAX_TURN`, the smallest reduced eigenvalue changed by
    at most :data:`MAX_EIGEN_CHANGE` of the Hessian's size, and a fold or a change of
    index was seen again by steps :data:`FOLD_CONFIRM` times shorter, down to
    :data:`CROSSING_STEP`; otherwise the step is shortened.
    """
    nodes = [first]
    unit = tr.unit
    c_first = tr.value(first.u, first.lam)
    direction = 1.0 if end >= c_first else -1.0
    pending: list[float] = []
    ahead = (t for t in targets if direction * (t - c_first) > 1e-14 * unit)
    for t in sorted(ahead, key=lambda t: direction * t):
        if not pending or abs(t - pending[-1]) > 1e-14 * max(unit, abs(t)):
            pending.append(t)  # repeated targets are one point (else a zero step, a duplicate point)
    if not pending or abs(pending[-1] - end) > 1e-14 * max(unit, abs(end)):
        pending.append(end)
    span = abs(end - c_first)
    dc_max = max(span / max(steps, 1), 1e-12 * unit)
    ds = 0.05
    ds_min = 1e-9
    ds_max = 0.25
    node = first
    suspect: float | None = None  # length of the step that first saw an unconfirmed fold or index change
    since = 0.0  # arclength travelled since then (the suspicion lapses beyond the suspect step)
    for _ in range(max_steps):
        c_now = tr.value(node.u, node.lam)
        gu, gl = tr.gradient(node.u, node.lam)
        slope = float(np.dot(gu, node.tangent[:-1]) + gl * node.tangent[-1])  # dc/ds
        if abs(slope) > 1e-12 * unit:
            ds = min(ds, 1.5 * dc_max / abs(slope))
        # relative step control where the force is large (near full extension or lock-up)
        ds = min(max(ds, ds_min), ds_max * max(1.0, float(np.hypot(node.lam, node.u[-1])) / tr.force_scale))
        target = pending[0]
        # would this step (stretched by at most 30 %) pass the next target? then aim at it
        hit = direction * slope > 0 and direction * (c_now + 1.3 * ds * slope - target) >= -1e-15 * unit
        step = min(1.3 * ds, (target - c_now) / slope) if hit else ds
        up = node.u + step * node.tangent[:-1]
        lp = node.lam + step * node.tangent[-1]
        before = tr.newton_iterations
        solved = tr.at_value(up, lp, target) if hit else tr.on_plane(up, lp, node.tangent)
        new = None if solved is None else _checked(tr, node, solved, up, lp, step)
        if new == "unsure" and step <= 16 * ds_min:
            new = _checked(tr, node, solved, up, lp, step, strict=False)  # type: ignore[arg-type]
        if new is None or new == "unsure":
            ds = 0.5 * step
            if ds < ds_min:
                return nodes, 1, f"step size fell below {ds_min:g} at {tr.control}={c_now:.6g}"
            continue
        assert isinstance(new, _Node)
        gun, gln = tr.gradient(new.u, new.lam)
        folded = slope * float(np.dot(gun, new.tangent[:-1]) + gln * new.tangent[-1]) < 0
        index_a, index_b = node.point.index, new.point.index
        if folded and index_a == index_b >= 0:
            # at a real fold of the control the reduced Hessian is singular, so the index
            # changes: a turn without one is a jump onto a nearby branch (the predictor
            # overshot a knee sharper than the step, near an imperfect bifurcation)
            ds = 0.5 * step
            if ds < ds_min:
                return nodes, 1, f"step size fell below {ds_min:g} at {tr.control}={c_now:.6g}"
            continue
        changed = folded or (index_a != index_b and min(index_a, index_b) >= 0)
        if changed and (suspect is None or step > min(suspect / FOLD_CONFIRM * (1 + 1e-9), CROSSING_STEP)):
            # unconfirmed fold or index change: home in on it (each sighting by a step longer
            # than CROSSING_STEP asks for one FOLD_CONFIRM times shorter) until a step that
            # short, and FOLD_CONFIRM times shorter than the last long sighting, still sees it
            if suspect is None:
                suspect, since = step, 0.0
            elif step > CROSSING_STEP:
                suspect = min(suspect, step)
            ds = min(0.5 * step, suspect / FOLD_CONFIRM)
            continue
        # the suspicion holds while the path approaches the change in shorter steps (else
        # each new sighting would ask for a yet shorter step and the trace would creep)
        since += step
        if changed or suspect is None or since > suspect:
            suspect = None
        new.target = hit
        _events(tr, node, new)
        nodes.append(new)
        node = new
        used = tr.newton_iterations - before
        ds *= 1.3 if used <= 3 else (0.7 if used >= 6 else 1.0)
        if hit:
            pending.pop(0)
            if not pending:
                return nodes, 0, "completed"
        elif float(np.hypot(node.lam, node.u[-1])) > FORCE_LIMIT * tr.force_scale:
            return (
                nodes,
                2,
                (
                    f"the tip force passed {FORCE_LIMIT:g} times the force scale at "
                    f"{tr.control}={tr.value(node.u, node.lam):.6g}: the chain locks up"
                ),
            )
        elif len(nodes) > STALL_STEPS and _stalled(tr, nodes, end, dc_max):
            return (
                nodes,
                2,
                (
                    f"{tr.control} stalled at {tr.value(node.u, node.lam):.6g} over {STALL_STEPS} "
                    f"steps while the force grew to {node.lam:.4g}: the chain locks up"
                ),
            )
        elif direction * (tr.value(node.u, node.lam) - c_first) < -span:
            return nodes, 2, f"the branch runs away from {tr.control}={end:g} (turned back past the start)"
    return nodes, 1, f"stopped after {max_steps} steps at {tr.control}={tr.value(node.u, node.lam):.6g}"


def _checked(
    tr: _Tracer,
    node: _Node,
    solved: tuple[FloatArray, float],
    up: FloatArray,
    lp: float,
    step: float,
    *,
    strict: bool = True,
) -> _Node | str | None:
    """The new node if the corrected point ``solved`` stays on the branch of ``node``.

    None if its tangent cannot be computed; ``"unsure"`` (with ``strict``) if the
    corrector went far, the tangent turned too much or the smallest eigenvalue jumped.
    """
    u_new, l_new = solved
    try:
        t_new = tr.tangent(u_new, l_new, node.tangent)
    except ConvergenceError:
        return None
    moved = np.append(u_new - up, l_new - lp)
    if strict and (
        tr.dot(t_new, node.tangent) < np.cos(MAX_TURN)
        or np.sqrt(tr.dot(moved, moved)) > MAX_CORRECTION * step
    ):
        return "unsure"
    point = tr.equilibrium(u_new, l_new, node.vector, t_new)
    change = abs(point.min_eigenvalue - node.point.min_eigenvalue)
    if strict and np.isfinite(change) and change > MAX_EIGEN_CHANGE * tr.hessian_size(node.u, node.lam):
        return "unsure"
    return _Node(u_new, l_new, t_new, point, vector=tr.last_vector)


def _stalled(tr: _Tracer, nodes: list[_Node], end: float, dc_max: float) -> bool:
    """A lock-up: the control stalls while the tip force grows far past the force scale.

    Stalled: the control moved less than 1e-3 of what was asked over the last
    ``STALL_STEPS`` steps (the way left, or ``STALL_STEPS`` steps of the largest control
    step ``dc_max`` if that is shorter: dense targets ask for short steps).  A locked
    chain resists with an unbounded force, so the stall counts only if the force is
    above ``STALL_FORCE`` force scales and at least doubled over those steps; a nearly
    straight chain that sits at its buckling load while dx barely moves is not locked.
    """
    old, last = nodes[-STALL_STEPS], nodes[-1]
    now = tr.value(last.u, last.lam)
    before = tr.value(old.u, old.lam)
    if abs(now - before) >= 1e-3 * min(abs(end - now), STALL_STEPS * dc_max):
        return False
    f_now = float(np.hypot(last.lam, last.u[-1]))
    f_before = float(np.hypot(old.lam, old.u[-1]))
    return f_now > STALL_FORCE * tr.force_scale and f_now >= 2.0 * f_before


def _check_not_tilted(chain: Chain) -> None:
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


def _check_steps(steps: int, name: str = "steps") -> int:
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise InputError(name, steps, "must be a positive whole number")
    return int(steps)


def _targets(targets: ArrayLike | None) -> list[float]:
    if targets is None:
        return []
    try:
        values = np.atleast_1d(np.asarray(targets, dtype=float))
    except (TypeError, ValueError) as exc:
        raise InputError("targets", targets, "must be numbers") from exc
    return [as_scalar("targets", t) for t in values.ravel()]


def _start_node(tr: _Tracer, u: FloatArray, lam: float, guess: FloatArray, direction: float) -> _Node:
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
    return _Node(u, lam, t, tr.equilibrium(u, lam), vector=tr.last_vector)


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
        Give up after this many accepted steps (default ``20 * steps + 200``).

    Returns
    -------
    Branch
        Every accepted point in the order traced, with the events.  ``extra["targets"]``
        holds the indices of the points that sit exactly on ``targets`` and the end.

    Examples
    --------
    >>> from stiffchain.model.files import load_model
    >>> branch = trace_path(load_model("paper-three-link").chain, control="force", force_max=-3.5,
    ...                     steps=20)
    >>> [(e.kind, round(e.fx, 9)) for e in branch.events if e.kind == "bifurcation"]
    [('bifurcation', -1.0), ('bifurcation', -3.0)]
    """
    if not isinstance(chain, Chain):
        raise InputError("chain", chain, "must be a stiffchain.Chain")
    tr = _tracer(chain, control)
    steps = _check_steps(steps)
    max_steps = 20 * steps + 200 if max_steps is None else _check_steps(max_steps, "max_steps")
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
            _check_not_tilted(chain)
    else:
        if force_max is None:
            raise InputError("force_max", None, "control='force' needs force_max")
        end = as_scalar("force_max", force_max)
    goal = _targets(targets)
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
            if polished is not None and float(np.abs(polished[0][:-1] - theta).max()) <= 1e-6:
                u, lam = polished
        if tr.problem.residual_norm(u, lam) > 1e-8:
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
    nodes, status, message = _run(tr, first, end, goal, steps, max_steps)
    return _branch(tr, nodes, status, message, label=f"{control} path")


def _branch(
    tr: _Tracer,
    nodes: list[_Node],
    status: int,
    message: str,
    *,
    label: str,
    mode: int | None = None,
    sign: int = 0,
) -> Branch:
    events = sorted(tr.events + _quasi_buckling(tr, nodes), key=lambda e: _order(nodes, e))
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
        extra={"targets": marked},
    )


def _order(nodes: list[_Node], event: Event) -> int:
    if event.point is None:
        return 0
    # position along the path: the nearest node in joint-angle space
    q = event.point.joint_angles
    return int(np.argmin([float(np.max(np.abs(nd.point.joint_angles - q))) for nd in nodes]))
