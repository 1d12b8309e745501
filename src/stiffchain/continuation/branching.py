"""Branch switching: the branches that leave a path where it bifurcates.

A straight chain bifurcates at each eigen-force of :func:`stiffchain.critical.modes.buckling`;
:func:`buckled_branches` leaves the straight path along ``+mode`` and ``-mode`` (a
symmetric pitchfork).  At a bifurcation of a bent chain :func:`bifurcation_branches`
leaves along the null vector of the reduced Hessian (:func:`bifurcation_direction`, inverse
iteration on the bordered matrix), with both signs (:func:`switch_at`).  Each branch is then traced by the
step loop of :mod:`stiffchain.continuation.arclength`; the followed curve
(:mod:`stiffchain.continuation.followed_curve`) uses the same switch.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stiffchain.continuation.arclength import (
    advance,
    check_steps,
    check_targets,
    default_max_steps,
    make_branch,
    trace_path,
)
from stiffchain.continuation.tracer import Node, TraceOptions, Tracer, make_tracer
from stiffchain.critical.modes import BucklingMode, buckling
from stiffchain.errors import InputError
from stiffchain.linalg.bordered import inverse_iteration, tri_matvec
from stiffchain.linalg.threads import one_blas_thread
from stiffchain.model.chain import Chain, as_scalar, require_rigid
from stiffchain.model.kinematics import absolute_angles
from stiffchain.model.reach import at_pinned_base, check_shortening
from stiffchain.results import Branch, Event, Status

__all__ = ["bifurcation_branches", "bifurcation_direction", "buckled_branches", "switch_at"]

FloatArray = NDArray[np.float64]
FIRST_SWITCH_STEP = 0.02  # first step (scaled arclength) off a bifurcation of a bent chain, halved on failure
FIRST_MODE_STEP = 0.05  # the longest first step (scaled arclength) off the straight chain along a mode
MODE_STEP_FLOOR = 1e-3  # ... and what is added to the step that shortens by one control step
OFF_PATH_FRACTION = 0.1  # a first point off the straight path keeps this part of its predicted angles
NULL_START_FREQUENCY = 0.7  # the null-vector iteration starts at cos(0.7 i) + 0.1: a part along every mode
NULL_START_OFFSET = 0.1
SCALE_FLOOR = 1e-300  # keeps the shift's scale positive for an all-zero Hessian
ALONG_FRACTION = 0.5  # a first point off a bent bifurcation moves at least this part of the step along it
LEAVE_HALVINGS = 30  # halvings of the first step off the straight path before giving up
SWITCH_HALVINGS = 20  # halvings of the first step off a bent chain's bifurcation before giving up
FIRST_POINT_SHORTENINGS = 8  # shortenings of the first step until it stays short of the nearest target
NULL_SHIFT = 1e-7  # inverse iteration for the null vector is shifted by this fraction of |H|
NULL_ITERATIONS = 4  # inverse iterations for the null vector


@one_blas_thread
def buckled_branches(
    chain: Chain,
    *,
    modes: Sequence[int] | int | None = None,
    dx_max: float,
    steps: int = 100,
    targets: ArrayLike | None = None,
    max_steps: int | None = None,
    signs: Sequence[int] = (1, -1),
    options: TraceOptions | None = None,
) -> tuple[Branch, ...]:
    """Every post-buckling branch of a straight roller chain, both signs of each mode.

    Parameters
    ----------
    chain
        A straight chain with ``tip="roller"``.
    modes : int or sequence of int, optional
        1-based mode numbers (default: all ``n - 1``); an int ``m`` means modes ``1..m``.
    dx_max : float
        Shortening to trace each branch to (displacement control, ``y`` held).
    steps, targets, max_steps
        As for :func:`trace_path`.
    signs : sequence of {1, -1}
        Which signs of each mode to follow (default both).
    options : TraceOptions, optional
        The step control (default ``TraceOptions()``).

    Returns
    -------
    tuple of Branch
        Labelled ``"<shape><sign>"`` (``"U+"``, ``"U-"``, ``"Z+"``, ...) with ``mode`` and
        ``sign``; the first point is the bifurcation point on the straight chain, the first
        event the ``bifurcation`` there.

    Examples
    --------
    The exact symmetric 3-link branch ``P = k phi / (L sin phi)``:

    >>> from stiffchain.model.files import load_model
    >>> u_plus = buckled_branches(load_model("paper-three-link").chain, modes=1, dx_max=0.5)[0]
    >>> u_plus.label, round(u_plus.points[0].fx, 9), u_plus.points[-1].index
    ('U+', -1.0, 0)
    """
    require_rigid(chain, "buckled_branches")
    if not isinstance(chain, Chain):
        raise InputError("chain", chain, "must be a stiffchain.Chain")
    if not chain.is_straight:
        raise InputError(
            "chain", chain.initial_angles.tolist(), "buckled branches start from a straight chain"
        )
    tr0 = make_tracer(chain, "dx", options)
    total = chain.n - 1
    if modes is None:
        wanted = list(range(1, total + 1))
    elif isinstance(modes, (int, np.integer)) and not isinstance(modes, bool):
        if not 1 <= modes <= total:
            raise InputError("modes", modes, f"must be from 1 to {total}")
        wanted = list(range(1, int(modes) + 1))
    else:
        wanted = [int(m) for m in modes]  # type: ignore[union-attr]
        bad = [m for m in wanted if not 1 <= m <= total]
        if bad:
            raise InputError("modes", modes, f"mode numbers must be from 1 to {total}")
    end = as_scalar("dx_max", dx_max)
    if end <= 0:
        raise InputError("dx_max", dx_max, "a buckled branch shortens the chain: dx_max must be positive")
    check_shortening(chain, end, "dx_max")
    steps = check_steps(steps)
    max_steps = default_max_steps(steps) if max_steps is None else check_steps(max_steps, "max_steps")
    goal = check_targets(targets)
    if not signs or any(s not in (1, -1) for s in signs):
        raise InputError("signs", signs, "must be a non-empty selection of 1 and -1")
    result = buckling(chain, modes=max(wanted))
    out: list[Branch] = []
    for mode_no in wanted:
        mode = result.modes[mode_no - 1]
        for sign in signs:
            out.append(_switch(tr0.fresh(), mode, mode_no, sign, end, goal, steps, max_steps))
    return tuple(out)


def _switch(
    tr: Tracer,
    mode: BucklingMode,
    mode_no: int,
    sign: int,
    end: float,
    goal: list[float],
    steps: int,
    max_steps: int,
) -> Branch:
    chain = tr.problem.chain
    n = chain.n
    u_b, lam_b = np.zeros(n + 1), -mode.load
    direction = np.append(sign * absolute_angles(mode.joint_angles), [-sign * mode.tip_reaction, 0.0])
    direction /= np.sqrt(tr.dot(direction, direction))
    bif_point = tr.equilibrium(u_b, lam_b)
    label = f"{mode.shape}{'+' if sign > 0 else '-'}"
    span = end
    # first step off the straight path along the mode (a pitchfork leaves it orthogonally)
    ds = min(FIRST_MODE_STEP, np.sqrt(2.0 * span / max(steps, 1) / chain.total_length) + MODE_STEP_FLOOR)
    solved = _leave(tr, u_b, lam_b, direction, ds)
    # the shortening grows like ds^2 off a pitchfork: a first point past the smallest
    # requested shortening would skip it, so shorten the first step until it does not
    nearest = min((t for t in [*goal, end] if t > 0), default=end)
    for _ in range(FIRST_POINT_SHORTENINGS):
        if solved is None or tr.value(*solved) < nearest:
            break
        ds *= float(np.sqrt(0.5 * nearest / tr.value(*solved)))
        solved = _leave(tr, u_b, lam_b, direction, ds)
    bif = Event(
        kind="bifurcation",
        dx=bif_point.dx,
        fx=bif_point.fx,
        point=bif_point,
        detail=f"mode {mode_no} ({mode.shape}) at P = {mode.load:.10g}",
    )
    if solved is None:
        return Branch(
            points=(bif_point,),
            events=(bif,),
            label=label,
            mode=mode_no,
            sign=sign,
            status=Status.UNCERTAIN,
            message="could not leave the straight path along the mode",
        )
    u1, l1 = solved
    t1 = tr.tangent(u1, l1, direction)
    first = Node(u1, l1, t1, tr.equilibrium(u1, l1), vector=tr.last_vector)
    start = Node(u_b, lam_b, direction, bif_point)
    nodes, status, message = advance(tr, first, end, goal, steps, max_steps)
    branch = make_branch(tr, [start, *nodes], status, message, label=label, mode=mode_no, sign=sign)
    return replace(branch, events=(bif, *branch.events))


def _leave(
    tr: Tracer, u_b: FloatArray, lam_b: float, direction: FloatArray, ds: float
) -> tuple[FloatArray, float] | None:
    """The first point off a bifurcation at ``(u_b, lam_b)`` along ``direction``, or None.

    The step is halved until the corrector lands off the original path: its link angles
    (the straight path has none) must keep a tenth of the predicted ones.  Only angles
    are compared, so the test is dimensionless (the direction's multiplier entries are
    forces, whose size follows the stiffness scale).
    """
    angles = float(np.max(np.abs(direction[:-2])))
    for _ in range(LEAVE_HALVINGS):
        solved = tr.on_plane(u_b + ds * direction[:-1], lam_b + ds * direction[-1], direction)
        moved = float(np.max(np.abs(solved[0][:-1] - u_b[:-1]))) if solved is not None else 0.0
        if solved is not None and moved > OFF_PATH_FRACTION * ds * angles:
            return solved
        ds *= 0.5
    return None


@one_blas_thread
def bifurcation_branches(
    chain: Chain,
    *,
    dx_max: float,
    steps: int = 100,
    max_steps: int | None = None,
    options: TraceOptions | None = None,
) -> tuple[Branch, ...]:
    """The followed path of a roller chain and every branch leaving its bifurcations.

    The path from the unloaded state is traced to ``dx_max``; at each ``bifurcation``
    event the critical direction (the null vector of the reduced Hessian, by inverse
    iteration on the bordered system) is followed with both signs, towards ``dx_max``.
    For a straight chain this is :func:`buckled_branches`.  ``options`` is the step
    control (default ``TraceOptions()``).

    Returns
    -------
    tuple of Branch
        The followed path first (``label="followed"``), then two branches per
        bifurcation, labelled by their shape and sign (``mode`` is None, ``sign`` +-1).
    """
    if not isinstance(chain, Chain):
        raise InputError("chain", chain, "must be a stiffchain.Chain")
    if chain.is_straight:
        return buckled_branches(chain, dx_max=dx_max, steps=steps, max_steps=max_steps, options=options)
    end = as_scalar("dx_max", dx_max)
    steps = check_steps(steps)
    max_steps = default_max_steps(steps) if max_steps is None else check_steps(max_steps, "max_steps")
    main = trace_path(chain, control="dx", dx_max=end, steps=steps, max_steps=max_steps, options=options)
    followed = replace(main, label="followed", mode=None, sign=0)
    base = [e for e in main.events if e.kind == "bifurcation" and at_pinned_base(chain, e.dx)]
    if base:  # not a buckling: the loop closed at a pinned base turns freely (a continuum at one dx)
        note = (
            f"; at dx={base[0].dx:.6g} the tip passes the pinned base: the closed chain turns "
            "freely about it there (a continuum of equilibria at that dx), so no branch is switched to"
        )
        events = tuple(
            Event(e.kind, e.dx, e.fx, e.point, e.detail + "; the tip is on the pinned base", e.target)
            if e in base
            else e
            for e in main.events
        )
        followed = replace(
            main, events=events, label="followed", mode=None, sign=0, message=main.message + note
        )
    out: list[Branch] = [followed]
    for event in main.events:
        if event.kind != "bifurcation" or event.point is None or event in base:
            continue
        for sign in (1, -1):
            tr = make_tracer(chain, "dx", options)
            out.append(switch_at(tr, event, sign, end, steps, max_steps))
    return tuple(out)


def bifurcation_direction(tr: Tracer, u: FloatArray, lam: float) -> FloatArray:
    """Null direction ``(dtheta, dnu, dfx)`` of the reduced Hessian at a bifurcation point."""
    chain = tr.problem.chain
    theta = u[:-1]
    potential, nu = tr.potential(u, lam, "position")  # the tip held at its point
    d, e = potential.hessian(theta, nu)
    b = potential.constraint_rows(theta)
    scale = float(np.max(np.abs(d))) + SCALE_FLOOR
    start = np.cos(np.arange(chain.n) * NULL_START_FREQUENCY) + NULL_START_OFFSET
    x, _ = inverse_iteration(d, e, b, np.zeros((2, 2)), start, NULL_SHIFT * scale, NULL_ITERATIONS)
    hx = tri_matvec(d, e, x)
    nu = -np.linalg.solve(b @ b.T, b @ hx)  # H x + B^T nu = 0 (up to the tiny eigenvalue)
    direction = np.concatenate([x, [nu[1], -nu[0]]])
    return np.asarray(direction / np.sqrt(tr.dot(direction, direction)))


def switch_at(
    tr: Tracer,
    event: Event,
    sign: int,
    end: float,
    steps: int,
    max_steps: int,
    targets: Sequence[float] = (),
) -> Branch:
    """The branch leaving the bifurcation ``event`` along ``sign`` times its critical direction.

    The first step is halved until the corrector lands at least half the step along the
    direction; the branch is then traced towards ``end`` through ``targets``.  Its first
    point is the bifurcation point and its first event ``event``.
    """
    point = event.point
    assert point is not None
    u_b = np.append(absolute_angles(point.joint_angles), -point.fy)
    lam_b = point.fx
    direction = sign * bifurcation_direction(tr, u_b, lam_b)
    ds = FIRST_SWITCH_STEP
    solved = None
    for _ in range(SWITCH_HALVINGS):
        solved = tr.on_plane(u_b + ds * direction[:-1], lam_b + ds * direction[-1], direction)
        if solved is not None:
            step = np.append(*solved) - np.append(u_b, lam_b)
            if tr.dot(step, direction) > ALONG_FRACTION * ds:
                break
        solved = None
        ds *= 0.5
    if solved is None:
        label = f"from dx={point.dx:.4g}{'+' if sign > 0 else '-'}"
        return Branch(
            points=(point,),
            events=(event,),
            label=label,
            sign=sign,
            status=Status.UNCERTAIN,
            message="could not leave the path along the critical direction",
        )
    u1, l1 = solved
    t1 = tr.tangent(u1, l1, direction)
    first = Node(u1, l1, t1, tr.equilibrium(u1, l1), vector=tr.last_vector)
    start = Node(u_b, lam_b, direction, point)
    nodes, status, message = advance(tr, first, end, list(targets), steps, max_steps)
    label = f"{nodes[-1].shape}{'+' if sign > 0 else '-'}"
    branch = make_branch(tr, [start, *nodes], status, message, label=label, sign=sign)
    return replace(branch, events=(event, *branch.events))
