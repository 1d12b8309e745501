"""Events along a traced path: detection between accepted points, refinement, quasi-buckling.

Between two accepted points of a trace the index, the direction of the control and the
shape label are compared; a change is located by a bracketing root finder along the path
(``brentq`` on the control slope for a fold, on the critical reduced-Hessian eigenvalue
for a bifurcation, bisection for a shape change) and reported as an
:class:`~stiffchain.results.Event`.  Quasi-buckling is a sharp positive minimum of the
smallest eigenvalue on a stable stretch (``TraceOptions.quasi_buckling_fraction``), refined by
bounded Brent minimisation over the control.  Kept apart from the step loop so that what
counts as an event can be read in one place.

An event whose refinement fails (the corrector does not converge between the two points,
or the root finder gives up) is still reported, at the step's end point, but says so: its
``status`` is ``UNCERTAIN``, its ``message`` and ``detail`` say it was not refined, and the
branch that carries it is ``UNCERTAIN`` too (:func:`stiffchain.continuation.arclength.make_branch`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from stiffchain.continuation.tracer import Node, Tracer
from stiffchain.errors import ConvergenceError
from stiffchain.linalg.bordered import reduced_eigenvalue
from stiffchain.mechanics.loading import active_rows
from stiffchain.results import Equilibrium, Event, EventKind, Status

__all__ = ["NOT_REFINED", "quasi_buckling_events", "record_events"]

FloatArray = NDArray[np.float64]
NOT_REFINED = "not refined (the corrector failed between the points): reported at the step's end point"
REFINE_TOL = 1e-13  # brentq's tolerance on the fraction of the segment between two points
SHAPE_BISECTIONS = 40  # at most this many bisections locate a shape change ...
SHAPE_TOL = 1e-8  # ... to this fraction of the segment
REFINE_ITERATIONS = 100  # brentq's iterations at most
EXTREMUM_TOL = 1e-10  # Brent's absolute tolerance on the control at an eigenvalue extremum, per control unit
FLAT_SLOPE = 1e-12  # a control slope below this times the control size takes no Newton step on it


def brentq(f: Callable[[float], float], a: float, b: float, **options: float) -> float:
    """:func:`scipy.optimize.brentq`, imported on first use: ``scipy.optimize`` takes 0.6 s to import."""
    from scipy.optimize import brentq as scipy_brentq

    return float(scipy_brentq(f, a, b, **options))


def _segment(tr: Tracer, a: Node, b: Node, tau: float) -> tuple[FloatArray, float] | None:
    xa, xb = np.append(a.u, a.lam), np.append(b.u, b.lam)
    xp = (1 - tau) * xa + tau * xb
    return tr.on_plane(xp[:-1], float(xp[-1]), xb - xa)


def _control_slope(tr: Tracer, a: Node, b: Node, u: FloatArray, lam: float) -> float:
    secant = np.append(b.u, b.lam) - np.append(a.u, a.lam)
    t = tr.tangent(u, lam, secant / np.sqrt(tr.dot(secant, secant)))
    gu, gl = tr.gradient(u, lam)
    return float(np.dot(gu, t[:-1]) + gl * t[-1])


def _reduced(tr: Tracer, u: FloatArray, lam: float, k: int) -> float:
    """The ``k``-th smallest reduced eigenvalue at ``(u, lam)``, on the core's constraint set."""
    theta = u[:-1]
    potential, nu = tr.potential(u, lam)
    d, e = potential.hessian(theta, nu)
    b = potential.constraint_rows(theta)
    b = active_rows(b, float(np.max(potential.chain.link_lengths)), potential.case.constraint_count)
    return reduced_eigenvalue(d, e, b, k)


def _refine(
    tr: Tracer, a: Node, b: Node, f: Callable[[FloatArray, float], float]
) -> tuple[Equilibrium, bool]:
    """The point between ``a`` and ``b`` where ``f`` (signs differ at the ends) vanishes.

    The second value is False when the refinement failed; the point is then ``b``'s.
    """

    def g(tau: float) -> float:
        solved = _segment(tr, a, b, tau)
        if solved is None:
            raise ConvergenceError("corrector failed while refining an event")
        return f(*solved)

    try:
        fa, fb = g(0.0), g(1.0)
        if fa == 0.0:
            tau = 0.0
        elif fb == 0.0 or fa * fb > 0:
            tau = 1.0 if abs(fb) < abs(fa) else 0.0
        else:
            tau = brentq(g, 0.0, 1.0, xtol=REFINE_TOL, rtol=REFINE_TOL, maxiter=REFINE_ITERATIONS)
        solved = _segment(tr, a, b, tau)
    except (ConvergenceError, ValueError):
        solved = None
    if solved is None:
        return b.point, False
    return tr.equilibrium(*solved), True


def _bisect_shape(tr: Tracer, a: Node, b: Node) -> tuple[Equilibrium, bool]:
    """Where the shape label changes between ``a`` and ``b``; False when the corrector failed
    before a point of the new shape was found (the point is then ``b``'s)."""
    lo, hi = 0.0, 1.0
    shape_a = a.shape
    best: tuple[FloatArray, float] | None = None
    failed = False
    for _ in range(SHAPE_BISECTIONS):
        mid = 0.5 * (lo + hi)
        solved = _segment(tr, a, b, mid)
        if solved is None:
            failed = True
            break
        if tr.equilibrium(*solved, light=True).shape == shape_a:
            lo = mid
        else:
            hi, best = mid, solved
        if hi - lo < SHAPE_TOL:
            break
    if best is None:
        return b.point, not failed
    return tr.equilibrium(*best), True


def record_events(tr: Tracer, a: Node, b: Node) -> None:
    """Append to ``tr.events`` what happens between the accepted points ``a`` and ``b``."""
    pa, pb = a.point, b.point
    sa = tr.rate(a.u, a.lam, a.tangent)
    sb = tr.rate(b.u, b.lam, b.tangent)
    fold = sa * sb < 0
    where: Equilibrium | None = None
    refined = True
    if fold:
        where, refined = _refine(tr, a, b, lambda u, lam: _control_slope(tr, a, b, u, lam))
        detail = f"{tr.control} turns back; index {pa.index} -> {pb.index}"
        tr.events.append(_event("fold", where, detail, refined))
    elif pa.index != pb.index and pa.index >= 0 and pb.index >= 0:
        k = max(pa.index, pb.index)
        where, refined = _refine(tr, a, b, lambda u, lam: _reduced(tr, u, lam, k))
        tr.events.append(_event("bifurcation", where, f"index {pa.index} -> {pb.index}", refined))
    if (pa.index == 0) != (pb.index == 0):
        if where is None:
            k = max(pa.index, pb.index, 1)
            where, refined = _refine(tr, a, b, lambda u, lam: _reduced(tr, u, lam, k))
        tr.events.append(
            _event(
                "stability_change",
                where,
                f"{'stable' if pa.index == 0 else 'unstable'} -> {'stable' if pb.index == 0 else 'unstable'}",
                refined,
            )
        )
    if a.shape != b.shape:
        point, refined = _bisect_shape(tr, a, b)
        tr.events.append(_event("shape_change", point, f"{a.shape} -> {b.shape}", refined))


def _event(kind: EventKind, point: Equilibrium, detail: str, refined: bool = True) -> Event:
    """The event at ``point``; one that could not be refined says so (``UNCERTAIN``)."""
    if refined:
        return Event(kind=kind, dx=point.dx, fx=point.fx, point=point, detail=detail)
    return Event(
        kind=kind,
        dx=point.dx,
        fx=point.fx,
        point=point,
        detail=f"{detail}; {NOT_REFINED}",
        status=Status.UNCERTAIN,
        message=f"{kind} {NOT_REFINED}",
    )


def quasi_buckling_events(tr: Tracer, nodes: list[Node]) -> list[Event]:
    """Sharp positive local minima of the smallest eigenvalue on stable stretches.

    A minimum seen on the points is believed only if refinement between its neighbours
    finds it strictly inside (not at a neighbour: coincident or badly placed points are no
    minimum); the peaks it is compared with are refined too where they lie between points,
    so that neither depends on where the requested points fall.
    """
    out: list[Event] = []
    mu = np.array([nd.point.min_eigenvalue for nd in nodes])
    stable = np.array([nd.point.index == 0 for nd in nodes])
    for i in range(1, len(nodes) - 1):
        if not (stable[i - 1] and stable[i] and stable[i + 1]):
            continue
        if not (mu[i] < mu[i - 1] and mu[i] <= mu[i + 1] and mu[i] > 0):
            continue
        point = _extremum(tr, nodes[i - 1], nodes[i], nodes[i + 1], 1.0)
        if point is None or not 0 < point.min_eigenvalue <= mu[i]:
            continue
        lo = i
        while lo > 0 and stable[lo - 1]:
            lo -= 1
        hi = i
        while hi < len(nodes) - 1 and stable[hi + 1]:
            hi += 1
        left, right = (_peak(tr, nodes, mu, a, b) for a, b in ((lo, i), (i, hi)))
        if point.min_eigenvalue > tr.options.quasi_buckling_fraction * min(left, right):
            continue
        out.append(
            _event(
                "quasi_buckling",
                point,
                f"smallest eigenvalue {point.min_eigenvalue:.4g} (left peak {left:.4g}, "
                f"right peak {right:.4g}); tangent stiffness {point.tangent_stiffness:.4g}",
            )
        )
    return out


def _peak(tr: Tracer, nodes: list[Node], mu: FloatArray, lo: int, hi: int) -> float:
    """The largest smallest-eigenvalue on nodes ``lo..hi``, refined if it lies between nodes."""
    j = lo + int(np.argmax(mu[lo : hi + 1]))
    if lo < j < hi:
        point = _extremum(tr, nodes[j - 1], nodes[j], nodes[j + 1], -1.0)
        if point is not None:
            return max(float(mu[j]), point.min_eigenvalue)
    return float(mu[j])


def _extremum(tr: Tracer, a: Node, m: Node, b: Node, sign: float) -> Equilibrium | None:
    """The minimum (``sign = 1``) or maximum (-1) of the smallest eigenvalue between ``a`` and ``b``.

    None unless the control at ``m`` lies strictly between those at ``a`` and ``b`` and
    the extremum found lies strictly inside (a minimum at an end is not a local one).
    """
    ca, cm, cb = (tr.value(nd.u, nd.lam) for nd in (a, m, b))
    tol = EXTREMUM_TOL * max(tr.unit, abs(cm))
    if not (min(ca, cb) + tol < cm < max(ca, cb) - tol):
        return None
    cache: dict[float, tuple[FloatArray, float]] = {}
    tangents: dict[int, FloatArray] = {}

    def tangent_of(nd: Node) -> FloatArray:  # kept, or solved again (an older node keeps none)
        if nd.direction is not None:
            return nd.direction
        if id(nd) not in tangents:
            chord = np.append(b.u - a.u, b.lam - a.lam)  # along travel
            tangents[id(nd)] = tr.tangent(nd.u, nd.lam, chord / np.sqrt(tr.dot(chord, chord)))
        return tangents[id(nd)]

    def solve_at(c: float) -> tuple[FloatArray, float] | None:
        if (c - cm) * (ca - cm) > 0:
            start = a if abs(c - ca) < abs(c - cm) else m
        else:
            start = b if abs(c - cb) < abs(c - cm) else m
        w = c - tr.value(start.u, start.lam)
        t = tangent_of(start)
        slope = tr.rate(start.u, start.lam, t)
        step = w / slope if abs(slope) > FLAT_SLOPE * tr.unit else 0.0
        solved = tr.at_value(start.u + step * t[:-1], start.lam + step * t[-1], c)
        if solved is not None:
            cache[c] = solved
        return solved

    def f(c: float) -> float:
        solved = solve_at(c)
        if solved is None:
            return float("inf")
        return sign * _reduced(tr, solved[0], solved[1], 1)

    from scipy.optimize import minimize_scalar  # here: scipy.optimize costs 0.6 s to import

    lo, hi = min(ca, cb), max(ca, cb)
    res = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": tol})
    x = float(res.x)
    if not (lo + 10 * tol < x < hi - 10 * tol) or f(x) > f(cm):
        return None
    best = cache.get(x) or solve_at(x)
    return None if best is None else tr.equilibrium(*best)
