"""Path following: pseudo-arclength continuation of equilibria, events, branch switching.

The equilibria of a chain whose tip slides on the roller line ``y = y0`` form curves in
the space of ``(theta, nu, fx)`` (``nu = -fy`` the lateral reaction).  The same curve
serves both controls:

``control="dx"``
    tip shortening under displacement control (``y`` held): the points are reported
    with ``loading="position"`` and their index counts unstable directions with the tip
    held at its point;
``control="force"``
    axial force under the roller: ``loading="roller"``, the index is the one under a
    dead axial load.

The curve is traced by pseudo-arclength continuation (tangent predictor, Newton
corrector on the plane orthogonal to the tangent, adaptive step), so it passes folds in
either control.  Requested control values are hit exactly: when a step would pass one,
the corrector's extra equation becomes ``control = value``.  Every Newton step is one
O(n) bordered solve (:func:`stiffchain.stability.bordered_solve`) through the
:class:`ContinuationProblem` protocol.

Events (kinds of :data:`stiffchain.path.EVENT_KINDS`), found between accepted points
and refined along the path by bracketing root finders:

``bifurcation``
    the index changes while the control keeps its direction (a reduced-Hessian
    eigenvalue crosses zero; refined by :func:`scipy.optimize.brentq` on that
    eigenvalue);
``fold``
    the control turns back (refined by ``brentq`` on the control component of the
    tangent);
``stability_change``
    the point changes between stable (index 0) and unstable, at the same location as
    the bifurcation or fold that causes it;
``shape_change``
    the shape label (:mod:`stiffchain.shapes`) changes (refined by bisection);
``quasi_buckling``
    on a stable stretch (index 0 at the point and both neighbours), a local minimum
    ``mu*`` of the smallest reduced eigenvalue that stays above zero and is sharp:
    ``mu* <= QUASI_BUCKLING_FRACTION * min(peak_left, peak_right)``, the peaks being the
    largest values of that eigenvalue on the stable stretch on each side of the minimum
    (:data:`QUASI_BUCKLING_FRACTION` = 0.5: the stability margin at least halves and
    comes back).  The minimum is refined by bounded Brent minimisation over the
    control.  For the paper's four-link Z chain (Table 1, case 2) the minimum is about
    0.10 against peaks 0.93 and 1.6, at ``dx = 0.160 L``, just before the tangent
    stiffness falls from about 9 to 0.15 k/L (Fig. 14); the U chain's eigenvalue
    decreases monotonically and no event is reported.

Branch switching: a straight chain bifurcates at every eigen-force ``P_i`` of
:func:`stiffchain.buckling.buckling`; :func:`buckled_branches` starts a branch from each
along ``+mode`` and ``-mode`` (a symmetric pitchfork: the buckled branch leaves the
straight path orthogonally to it), so no seed is needed.  At a bifurcation of a bent
chain, :func:`bifurcation_branches` leaves along the null vector of the reduced Hessian
(inverse iteration on the bordered matrix).  :func:`curve` uses the same switch to
follow the chain's history: where its path loses stability at a bifurcation it goes on
along a stable branch leaving there; where it loses stability at a fold (a snap) it
says so in ``message``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq, minimize_scalar

from .equilibrium import equilibrium_residual
from .errors import ConvergenceError, InputError
from .kinematics import absolute_angles, relative_angles
from .model import Chain
from .path import Branch, Equilibrium, Event, unloaded_tip
from .reach import at_pinned_base, check_shortening
from .stability import (
    bordered_solve,
    constraint_rows,
    lagrangian_hessian,
    reduced_count,
    reduced_eigenvalue,
    stability,
    tangent_stiffness,
)

__all__ = [
    "QUASI_BUCKLING_FRACTION",
    "ContinuationProblem",
    "RollerProblem",
    "bifurcation_branches",
    "buckled_branches",
    "curve",
    "snap_target",
    "trace_path",
]

FloatArray = NDArray[np.float64]
Control = Literal["dx", "force"]
QUASI_BUCKLING_FRACTION = 0.5
CORRECTOR_TOL = 1e-13
MAX_CORRECTOR = 12
FORCE_LIMIT = 1e4  # stop when the tip force exceeds this many force scales (a locked chain)
MAX_SWITCHES = 8  # branch switches at stability-losing bifurcations along one followed curve
STALL_STEPS = 40  # stop when the control moved less than 1e-3 of the way left in this many steps
MAX_TURN = 0.35  # largest angle (rad, in the scaled metric) between successive tangents
# A step across which the control turns back is accepted only once a step this many times
# shorter sees the same fold: a long predictor step over a sharp knee can land on another
# branch, and the apparent fold is then the jump (an imperfect column near its Euler load).
FOLD_CONFIRM = 4.0


class ContinuationProblem(Protocol):
    """A one-parameter family ``R(u, lam) = 0`` with ``size`` equations in ``size`` unknowns ``u``."""

    @property
    def size(self) -> int:
        """Number of unknowns ``u`` (and of equations)."""
        ...

    def residual(self, u: FloatArray, lam: float) -> FloatArray:
        """``R(u, lam) : (size,)``."""
        ...

    def residual_norm(self, u: FloatArray, lam: float, r: FloatArray | None = None) -> float:
        """Scaled norm of ``R`` (given as ``r`` when already computed) used for convergence."""
        ...

    def parameter_derivative(self, u: FloatArray, lam: float) -> FloatArray:
        """``dR/dlam : (size,)``."""
        ...

    def solve(self, u: FloatArray, lam: float, row_u: FloatArray, row_lam: float,
              rhs: FloatArray, rhs_last: float, *, check: bool = True) -> tuple[FloatArray, float]:
        """Solve ``[[R_u, R_lam], [row_u^T, row_lam]] [du; dlam] = [rhs; rhs_last]``.

        ``check=False`` may skip the residual check of the linear solve (Newton steps).
        """
        ...


@dataclass(frozen=True)
class RollerProblem:
    """Equilibria with the tip on the line ``y = y_line``; ``u = (theta, nu)``, ``lam = fx``.

    ``R = (D^T K (D theta - q0) - J_theta^T (fx, -nu), y(theta) - y_line)``.
    """

    chain: Chain
    y_line: float

    @property
    def size(self) -> int:
        return self.chain.n + 1

    def force(self, u: FloatArray, lam: float) -> FloatArray:
        return np.array([lam, -u[-1]])

    def residual(self, u: FloatArray, lam: float) -> FloatArray:
        theta = u[:-1]
        out = np.empty(u.size)
        out[:-1] = equilibrium_residual(self.chain, theta, self.force(u, lam))
        out[-1] = float(np.dot(self.chain.link_lengths, np.sin(theta))) - self.y_line
        return out

    def residual_norm(self, u: FloatArray, lam: float, r: FloatArray | None = None) -> float:
        if r is None:
            r = self.residual(u, lam)
        chain = self.chain
        torque = max(self._k_max, float(np.hypot(lam, u[-1])) * self._l_max)
        return max(float(np.abs(r[:-1]).max()) / torque, abs(float(r[-1])) / chain.total_length)

    @property
    def _k_max(self) -> float:
        return float(self.chain.joint_stiffness.max())

    @property
    def _l_max(self) -> float:
        return float(self.chain.link_lengths.max())

    def parameter_derivative(self, u: FloatArray, lam: float) -> FloatArray:
        theta = u[:-1]
        return np.append(self.chain.link_lengths * np.sin(theta), 0.0)

    def solve(self, u: FloatArray, lam: float, row_u: FloatArray, row_lam: float,
              rhs: FloatArray, rhs_last: float, *, check: bool = True) -> tuple[FloatArray, float]:
        theta = u[:-1]
        lengths = self.chain.link_lengths
        d, e = lagrangian_hessian(self.chain, theta, self.force(u, lam))
        jy = lengths * np.cos(theta)
        c = np.column_stack([jy, lengths * np.sin(theta)])
        r = np.vstack([jy, row_u[:-1]])
        corner = np.array([[0.0, 0.0], [row_u[-1], row_lam]])
        x, z = bordered_solve(d, e, c, r, corner, rhs[:-1], np.array([rhs[-1], rhs_last]), check=check)
        return np.append(x, z[0]), float(z[1])


# --- the tracer ---------------------------------------------------------------------------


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

    def correct(self, u: FloatArray, lam: float, extra: Callable[[FloatArray, float], float],
                row: Callable[[FloatArray, float], tuple[FloatArray, float]],
                limit: float = 0.6) -> tuple[FloatArray, float] | None:
        """Newton on ``R = 0, extra = 0`` from ``(u, lam)``; None if it fails.

        The linear solves skip their own residual check; if Newton fails that way it is
        run again with checked (refined) solves.
        """
        for check in (False, True):
            solved = self._newton(u, lam, extra, row, limit, check)
            if solved is not None:
                return solved
        return None

    def _newton(self, u: FloatArray, lam: float, extra: Callable[[FloatArray, float], float],
                row: Callable[[FloatArray, float], tuple[FloatArray, float]],
                limit: float, check: bool) -> tuple[FloatArray, float] | None:
        prob = self.problem
        u, lam = u.copy(), float(lam)
        start = u[:-1].copy()
        for _ in range(MAX_CORRECTOR):
            r = prob.residual(u, lam)
            res = prob.residual_norm(u, lam, r)
            ex = extra(u, lam)
            if not np.isfinite(res):
                return None
            if res <= CORRECTOR_TOL and abs(ex) <= 1e-12:
                return u, lam
            ru, rl = row(u, lam)
            try:
                du, dl = prob.solve(u, lam, ru, rl, -r, -ex, check=check)
            except ConvergenceError:
                return None
            self.newton_iterations += 1
            u, lam = u + du, lam + dl
            if float(np.abs(u[:-1] - start).max()) > limit:
                return None
        res = prob.residual_norm(u, lam)
        return (u, lam) if res <= 1e-11 and abs(extra(u, lam)) <= 1e-10 else None

    def equilibrium(self, u: FloatArray, lam: float, guess: FloatArray | None = None,
                    tangent: FloatArray | None = None, *, light: bool = False) -> Equilibrium:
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
            tip = np.array([float(np.dot(chain.link_lengths, np.cos(theta))),
                            float(np.dot(chain.link_lengths, np.sin(theta)))])
            return Equilibrium(chain=chain, joint_angles=q, tip=tip, force=force, loading=self.loading,
                               residual=prob.residual_norm(u, lam), index=-1)
        rep = stability(chain, theta, force, self.loading, guess=guess, stiffness=tangent is None)
        kt = rep.tangent_stiffness
        if tangent is not None:
            dx_ds = float(np.dot(-chain.link_lengths * np.sin(theta), tangent[:-2]))
            kt = float(tangent[-1]) / dx_ds if dx_ds != 0.0 else float("inf")
            if not np.isfinite(kt) or abs(dx_ds) <= 1e-9 * float(np.abs(tangent[:-2]).max(initial=0.0)):
                kt = tangent_stiffness(chain, theta, force)
        self.last_vector = rep.eigenvector
        q = relative_angles(theta)
        tip = np.array([float(np.dot(chain.link_lengths, np.cos(theta))),
                        float(np.dot(chain.link_lengths, np.sin(theta)))])
        return Equilibrium(chain=chain, joint_angles=q, tip=tip, force=force, loading=self.loading,
                           residual=prob.residual_norm(u, lam), index=rep.index,
                           min_eigenvalue=rep.min_eigenvalue, tangent_stiffness=kt)

    def on_plane(self, u: FloatArray, lam: float, normal: FloatArray) -> tuple[FloatArray, float] | None:
        wn = self.weights * normal
        base = np.append(u, lam)

        def extra(uu: FloatArray, ll: float) -> float:
            return float(np.dot(wn, np.append(uu, ll) - base))

        return self.correct(u, lam, extra, lambda uu, ll: (wn[:-1], float(wn[-1])))

    def at_value(self, u: FloatArray, lam: float, value: float) -> tuple[FloatArray, float] | None:
        return self.correct(u, lam, lambda uu, ll: self.value(uu, ll) - value, self.gradient)


def _scale_force(chain: Chain) -> float:
    k = chain.joint_stiffness
    return float(10.0 * np.mean(k) * np.mean(chain.link_lengths) / chain.total_length ** 2)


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


def _run(tr: _Tracer, first: _Node, end: float, targets: Sequence[float], steps: int,
         max_steps: int) -> tuple[list[_Node], int, str]:
    """Trace from ``first`` (already a node) until the control reaches ``end``."""
    nodes = [first]
    direction = 1.0 if end >= tr.value(first.u, first.lam) else -1.0
    pending = sorted((t for t in targets if direction * (t - tr.value(first.u, first.lam)) > 1e-14),
                     key=lambda t: direction * t)
    if not pending or abs(pending[-1] - end) > 1e-14 * max(1.0, abs(end)):
        pending.append(end)
    c_first = tr.value(first.u, first.lam)
    span = abs(end - c_first)
    dc_max = max(span / max(steps, 1), 1e-12)
    ds = 0.05
    ds_min = 1e-9
    ds_max = 0.25
    node = first
    fold_step: float | None = None  # length of the step that first saw an unconfirmed fold
    for _ in range(max_steps):
        c_now = tr.value(node.u, node.lam)
        gu, gl = tr.gradient(node.u, node.lam)
        slope = float(np.dot(gu, node.tangent[:-1]) + gl * node.tangent[-1])  # dc/ds
        if abs(slope) > 1e-12:
            ds = min(ds, 1.5 * dc_max / abs(slope))
        # relative step control where the force is large (near full extension or lock-up)
        ds = min(max(ds, ds_min), ds_max * max(1.0, float(np.hypot(node.lam, node.u[-1])) / tr.force_scale))
        target = pending[0]
        # would this step (stretched by at most 30 %) pass the next target? then aim at it
        hit = direction * slope > 0 and direction * (c_now + 1.3 * ds * slope - target) >= -1e-15
        step = min(1.3 * ds, (target - c_now) / slope) if hit else ds
        up = node.u + step * node.tangent[:-1]
        lp = node.lam + step * node.tangent[-1]
        before = tr.newton_iterations
        if hit:
            solved = tr.at_value(up, lp, target)
        else:
            solved = tr.on_plane(up, lp, node.tangent)
        turned = False
        if solved is not None:
            u_new, l_new = solved
            try:
                t_new = tr.tangent(u_new, l_new, node.tangent)
            except ConvergenceError:
                solved = None
            else:
                turned = tr.dot(t_new, node.tangent) < np.cos(MAX_TURN)
                gun, gln = tr.gradient(u_new, l_new)
                folded = slope * float(np.dot(gun, t_new[:-1]) + gln * t_new[-1]) < 0
                if folded and (fold_step is None or step > fold_step / FOLD_CONFIRM * (1 + 1e-9)):
                    # unconfirmed fold: retry FOLD_CONFIRM times shorter before believing it
                    fold_step = step if fold_step is None else fold_step
                    ds = min(0.5 * step, fold_step / FOLD_CONFIRM)
                    continue
        if solved is None or (turned and step > 16 * ds_min):
            ds = 0.5 * step
            if ds < ds_min:
                return nodes, 1, f"step size fell below {ds_min:g} at {tr.control}={c_now:.6g}"
            continue
        fold_step = None
        point = tr.equilibrium(u_new, l_new, node.vector, t_new)
        new = _Node(u_new, l_new, t_new, point, target=hit, vector=tr.last_vector)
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
            return nodes, 2, (f"the tip force passed {FORCE_LIMIT:g} times the force scale at "
                              f"{tr.control}={tr.value(node.u, node.lam):.6g}: the chain locks up")
        elif len(nodes) > STALL_STEPS and _stalled(tr, nodes, end):
            return nodes, 2, (f"{tr.control} stalled at {tr.value(node.u, node.lam):.6g} over {STALL_STEPS} "
                              f"steps while the force grew to {node.lam:.4g}: the chain locks up")
        elif direction * (tr.value(node.u, node.lam) - c_first) < -span:
            return nodes, 2, f"the branch runs away from {tr.control}={end:g} (turned back past the start)"
    return nodes, 1, f"stopped after {max_steps} steps at {tr.control}={tr.value(node.u, node.lam):.6g}"


def _stalled(tr: _Tracer, nodes: list[_Node], end: float) -> bool:
    """The control moved less than 1e-3 of the way left over the last ``STALL_STEPS`` steps."""
    now = tr.value(nodes[-1].u, nodes[-1].lam)
    before = tr.value(nodes[-STALL_STEPS].u, nodes[-STALL_STEPS].lam)
    return abs(now - before) < 1e-3 * abs(end - now)


# --- events -------------------------------------------------------------------------------


def _segment(tr: _Tracer, a: _Node, b: _Node, tau: float) -> tuple[FloatArray, float] | None:
    xa, xb = np.append(a.u, a.lam), np.append(b.u, b.lam)
    xp = (1 - tau) * xa + tau * xb
    return tr.on_plane(xp[:-1], float(xp[-1]), xb - xa)


def _control_slope(tr: _Tracer, a: _Node, b: _Node, u: FloatArray, lam: float) -> float:
    secant = np.append(b.u, b.lam) - np.append(a.u, a.lam)
    t = tr.tangent(u, lam, secant / np.sqrt(tr.dot(secant, secant)))
    gu, gl = tr.gradient(u, lam)
    return float(np.dot(gu, t[:-1]) + gl * t[-1])


def _reduced(tr: _Tracer, u: FloatArray, lam: float, k: int) -> float:
    chain = tr.problem.chain
    theta = u[:-1]
    d, e = lagrangian_hessian(chain, theta, tr.problem.force(u, lam))
    b = constraint_rows(chain, theta, tr.loading)
    if tr.loading == "position" and float(np.max(np.abs(b[0]))) <= 1e-13 * float(np.max(chain.link_lengths)):
        b = b[1:]
    return reduced_eigenvalue(d, e, b, k)


def _refine(tr: _Tracer, a: _Node, b: _Node, f: Callable[[FloatArray, float], float]) -> Equilibrium:
    """The point between ``a`` and ``b`` where ``f`` (signs differ at the ends) vanishes."""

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
            tau = brentq(g, 0.0, 1.0, xtol=1e-13, rtol=1e-13, maxiter=100)
        solved = _segment(tr, a, b, tau)
    except (ConvergenceError, ValueError):
        solved = None
    if solved is None:
        return b.point
    return tr.equilibrium(*solved)


def _bisect_shape(tr: _Tracer, a: _Node, b: _Node) -> Equilibrium:
    lo, hi = 0.0, 1.0
    shape_a = a.shape
    best: tuple[FloatArray, float] | None = None
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        solved = _segment(tr, a, b, mid)
        if solved is None:
            break
        if tr.equilibrium(*solved, light=True).shape == shape_a:
            lo = mid
        else:
            hi, best = mid, solved
        if hi - lo < 1e-10:
            break
    return b.point if best is None else tr.equilibrium(*best)


def _events(tr: _Tracer, a: _Node, b: _Node) -> None:
    pa, pb = a.point, b.point
    gua, gla = tr.gradient(a.u, a.lam)
    gub, glb = tr.gradient(b.u, b.lam)
    sa = float(np.dot(gua, a.tangent[:-1]) + gla * a.tangent[-1])
    sb = float(np.dot(gub, b.tangent[:-1]) + glb * b.tangent[-1])
    fold = sa * sb < 0
    where: Equilibrium | None = None
    if fold:
        where = _refine(tr, a, b, lambda u, lam: _control_slope(tr, a, b, u, lam))
        detail = f"{tr.control} turns back; index {pa.index} -> {pb.index}"
        tr.events.append(_event("fold", tr, where, detail))
    elif pa.index != pb.index and pa.index >= 0 and pb.index >= 0:
        k = max(pa.index, pb.index)
        where = _refine(tr, a, b, lambda u, lam: _reduced(tr, u, lam, k))
        tr.events.append(_event("bifurcation", tr, where, f"index {pa.index} -> {pb.index}"))
    if (pa.index == 0) != (pb.index == 0):
        if where is None:
            k = max(pa.index, pb.index, 1)
            where = _refine(tr, a, b, lambda u, lam: _reduced(tr, u, lam, k))
        tr.events.append(_event("stability_change", tr, where,
                                f"{'stable' if pa.index == 0 else 'unstable'} -> "
                                f"{'stable' if pb.index == 0 else 'unstable'}"))
    if a.shape != b.shape:
        point = _bisect_shape(tr, a, b)
        tr.events.append(_event("shape_change", tr, point, f"{a.shape} -> {b.shape}"))


def _event(kind: str, tr: _Tracer, point: Equilibrium, detail: str) -> Event:
    return Event(kind=kind, dx=point.dx, fx=point.fx, point=point, detail=detail)  # type: ignore[arg-type]


def _quasi_buckling(tr: _Tracer, nodes: list[_Node]) -> list[Event]:
    """Sharp positive local minima of the smallest eigenvalue on stable stretches."""
    out: list[Event] = []
    mu = np.array([nd.point.min_eigenvalue for nd in nodes])
    stable = np.array([nd.point.index == 0 for nd in nodes])
    for i in range(1, len(nodes) - 1):
        if not (stable[i - 1] and stable[i] and stable[i + 1]):
            continue
        if not (mu[i] < mu[i - 1] and mu[i] <= mu[i + 1] and mu[i] > 0):
            continue
        lo = i
        while lo > 0 and stable[lo - 1]:
            lo -= 1
        hi = i
        while hi < len(nodes) - 1 and stable[hi + 1]:
            hi += 1
        left, right = float(np.max(mu[lo:i + 1])), float(np.max(mu[i:hi + 1]))
        if mu[i] > QUASI_BUCKLING_FRACTION * min(left, right):
            continue
        point = _minimise_eigenvalue(tr, nodes[i - 1], nodes[i], nodes[i + 1])
        out.append(_event("quasi_buckling", tr, point,
                          f"smallest eigenvalue {point.min_eigenvalue:.4g} (left peak {left:.4g}, "
                          f"right peak {right:.4g}); tangent stiffness {point.tangent_stiffness:.4g}"))
    return out


def _minimise_eigenvalue(tr: _Tracer, a: _Node, m: _Node, b: _Node) -> Equilibrium:
    ca, cm, cb = (tr.value(nd.u, nd.lam) for nd in (a, m, b))
    if not (min(ca, cb) < cm < max(ca, cb)):
        return m.point
    cache: dict[float, tuple[FloatArray, float]] = {}

    def solve_at(c: float) -> tuple[FloatArray, float] | None:
        if (c - cm) * (ca - cm) > 0:
            start = a if abs(c - ca) < abs(c - cm) else m
        else:
            start = b if abs(c - cb) < abs(c - cm) else m
        w = (c - tr.value(start.u, start.lam))
        gu, gl = tr.gradient(start.u, start.lam)
        slope = float(np.dot(gu, start.tangent[:-1]) + gl * start.tangent[-1])
        step = w / slope if abs(slope) > 1e-12 else 0.0
        solved = tr.at_value(start.u + step * start.tangent[:-1], start.lam + step * start.tangent[-1], c)
        if solved is not None:
            cache[c] = solved
        return solved

    def f(c: float) -> float:
        solved = solve_at(c)
        if solved is None:
            return float("inf")
        return _reduced(tr, solved[0], solved[1], 1)

    res = minimize_scalar(f, bounds=(min(ca, cb), max(ca, cb)), method="bounded",
                          options={"xatol": 1e-10 * max(1.0, abs(cm))})
    best = cache.get(float(res.x)) or solve_at(float(res.x))
    return m.point if best is None else tr.equilibrium(*best)


# --- front doors ----------------------------------------------------------------------------


def _check_steps(steps: int, name: str = "steps") -> int:
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise InputError(name, steps, "must be a positive whole number")
    return int(steps)


def _finite(name: str, value: object) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise InputError(name, value, "must be a number") from exc
    if not np.isfinite(v):
        raise InputError(name, value, "must be finite")
    return v


def _targets(targets: ArrayLike | None) -> list[float]:
    if targets is None:
        return []
    try:
        values = np.atleast_1d(np.asarray(targets, dtype=float))
    except (TypeError, ValueError) as exc:
        raise InputError("targets", targets, "must be numbers") from exc
    return [_finite("targets", t) for t in values.ravel()]


def _start_node(tr: _Tracer, u: FloatArray, lam: float, guess: FloatArray) -> _Node:
    t = tr.tangent(u, lam, guess / np.sqrt(tr.dot(guess, guess)))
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
    >>> from stiffchain.io import load_model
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
        end = _finite("dx_max", dx_max)
        check_shortening(chain, end, "dx_max")
        if chain.is_straight and start is None:
            raise InputError("control", control, "a straight chain cannot shorten before it buckles: "
                             "use curve() or buckled_branches(), or control='force'")
    else:
        if force_max is None:
            raise InputError("force_max", None, "control='force' needs force_max")
        end = _finite("force_max", force_max)
    goal = _targets(targets)
    if control == "dx":
        for t in goal:
            check_shortening(chain, t, "targets")
    if start is None:
        theta = absolute_angles(chain.initial_angles)
        u, lam = np.append(theta, 0.0), 0.0
    else:
        if not isinstance(start, Equilibrium):
            raise InputError("start", start, "must be a stiffchain.path.Equilibrium")
        theta = absolute_angles(start.joint_angles)
        u, lam = np.append(theta, -start.fy), start.fx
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
    first = _start_node(tr, u, lam, guess)
    nodes, status, message = _run(tr, first, end, goal, steps, max_steps)
    return _branch(tr, nodes, status, message, label=f"{control} path")


def _branch(tr: _Tracer, nodes: list[_Node], status: int, message: str, *, label: str,
            mode: int | None = None, sign: int = 0) -> Branch:
    events = sorted(tr.events + _quasi_buckling(tr, nodes), key=lambda e: _order(nodes, e))
    marked = [i for i, nd in enumerate(nodes) if nd.target]
    return Branch(points=tuple(nd.point for nd in nodes), events=tuple(events), label=label, mode=mode,
                  sign=sign, status=status, message=message, steps=len(nodes) - 1,
                  newton_iterations=tr.newton_iterations, extra={"targets": marked})


def _order(nodes: list[_Node], event: Event) -> int:
    if event.point is None:
        return 0
    # position along the path: the nearest node in joint-angle space
    q = event.point.joint_angles
    return int(np.argmin([float(np.max(np.abs(nd.point.joint_angles - q))) for nd in nodes]))


def buckled_branches(
    chain: Chain,
    *,
    modes: Sequence[int] | int | None = None,
    dx_max: float,
    steps: int = 100,
    targets: ArrayLike | None = None,
    max_steps: int | None = None,
    signs: Sequence[int] = (1, -1),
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

    Returns
    -------
    tuple of Branch
        Labelled ``"<shape><sign>"`` (``"U+"``, ``"U-"``, ``"Z+"``, ...) with ``mode`` and
        ``sign``; the first point is the bifurcation point on the straight chain, the first
        event the ``bifurcation`` there.

    Examples
    --------
    The exact symmetric 3-link branch ``P = k phi / (L sin phi)``:

    >>> from stiffchain.io import load_model
    >>> u_plus = buckled_branches(load_model("paper-three-link").chain, modes=1, dx_max=0.5)[0]
    >>> u_plus.label, round(u_plus.points[0].fx, 9), u_plus.points[-1].index
    ('U+', -1.0, 0)
    """
    from .buckling import buckling

    if not isinstance(chain, Chain):
        raise InputError("chain", chain, "must be a stiffchain.Chain")
    if not chain.is_straight:
        raise InputError("chain", chain.initial_angles.tolist(),
                         "buckled branches start from a straight chain")
    tr0 = _tracer(chain, "dx")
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
    end = _finite("dx_max", dx_max)
    if end <= 0:
        raise InputError("dx_max", dx_max, "a buckled branch shortens the chain: dx_max must be positive")
    check_shortening(chain, end, "dx_max")
    steps = _check_steps(steps)
    max_steps = 20 * steps + 200 if max_steps is None else _check_steps(max_steps, "max_steps")
    goal = _targets(targets)
    if not signs or any(s not in (1, -1) for s in signs):
        raise InputError("signs", signs, "must be a non-empty selection of 1 and -1")
    result = buckling(chain, modes=max(wanted))
    out: list[Branch] = []
    for mode_no in wanted:
        mode = result.modes[mode_no - 1]
        for sign in signs:
            tr = _Tracer(tr0.problem, "dx", tr0.weights, "position", x0=tr0.x0, force_scale=tr0.force_scale)
            out.append(_switch(tr, mode, mode_no, sign, end, goal, steps, max_steps))
    return tuple(out)


def _switch(tr: _Tracer, mode: object, mode_no: int, sign: int, end: float, goal: list[float],
            steps: int, max_steps: int) -> Branch:
    from .buckling import BucklingMode

    assert isinstance(mode, BucklingMode)
    chain = tr.problem.chain
    n = chain.n
    u_b, lam_b = np.zeros(n + 1), -mode.force
    direction = np.append(sign * absolute_angles(mode.joint_angles), [-sign * mode.tip_reaction, 0.0])
    direction /= np.sqrt(tr.dot(direction, direction))
    bif_point = tr.equilibrium(u_b, lam_b)
    label = f"{mode.shape}{'+' if sign > 0 else '-'}"
    span = end
    # first step off the straight path along the mode (a pitchfork leaves it orthogonally)
    ds = min(0.05, np.sqrt(2.0 * span / max(steps, 1) / chain.total_length) + 1e-3)
    solved = None
    for _ in range(30):
        solved = tr.on_plane(u_b + ds * direction[:-1], lam_b + ds * direction[-1], direction)
        if solved is not None and float(np.max(np.abs(solved[0][:-1]))) > 0.1 * ds * float(
                np.max(np.abs(direction[:-1]))):
            break
        solved = None
        ds *= 0.5
    bif = Event(kind="bifurcation", dx=bif_point.dx, fx=bif_point.fx, point=bif_point,
                detail=f"mode {mode_no} ({mode.shape}) at P = {mode.force:.10g}")
    if solved is None:
        return Branch(points=(bif_point,), events=(bif,), label=label, mode=mode_no, sign=sign, status=1,
                      message="could not leave the straight path along the mode")
    u1, l1 = solved
    t1 = tr.tangent(u1, l1, direction)
    first = _Node(u1, l1, t1, tr.equilibrium(u1, l1), vector=tr.last_vector)
    start = _Node(u_b, lam_b, direction, bif_point)
    nodes, status, message = _run(tr, first, end, goal, steps, max_steps)
    branch = _branch(tr, [start, *nodes], status, message, label=label, mode=mode_no, sign=sign)
    return Branch(points=branch.points, events=(bif, *branch.events), label=label, mode=mode_no, sign=sign,
                  status=status, message=message, steps=branch.steps,
                  newton_iterations=branch.newton_iterations, extra=branch.extra)


def curve(
    chain: Chain,
    dx_values: ArrayLike | None = None,
    *,
    dx_max: float | None = None,
    points: int = 51,
    steps: int | None = None,
) -> Branch:
    """The followed force-deflection curve of a roller chain at the requested shortenings.

    A straight chain stays straight up to its first eigen-force (the points at
    ``dx = 0`` are the unloaded chain and the bifurcation point), then follows the stable
    buckled branch ``+mode 1``; any other chain is followed from its unloaded state
    (negative ``dx``, tension, too); where that path loses stability at a bifurcation the
    curve goes on along a stable branch leaving there (the chain's history), where it
    loses stability at a fold the curve goes on along the connected path and ``message``
    says the chain would snap (the global-minimum path of :mod:`stiffchain.equilibria`
    is the other view).  Each returned point is solved exactly at its ``dx``, not
    interpolated.

    Parameters
    ----------
    chain
        A chain with ``tip="roller"``.
    dx_values : (k,), optional
        Shortenings ``x0 - x`` to report.
    dx_max, points
        Instead of ``dx_values``: ``points`` values from 0 to ``dx_max``.
    steps : int, optional
        Continuation steps over the range (default ``max(50, 2 * points)``).

    Returns
    -------
    Branch
        ``label="followed"``; points in the order of ``dx_values``, the events of the
        traced path; ``extra["trace"]`` holds every traced point.

    Examples
    --------
    >>> from stiffchain.io import load_model
    >>> branch = curve(load_model("paper-three-link").chain, [0.0, 2 * (1 - np.cos(0.5))])
    >>> [round(p.fx, 9) for p in branch.points] == [0.0, -1.0, round(-0.5 / np.sin(0.5), 9)]
    True
    """
    if not isinstance(chain, Chain):
        raise InputError("chain", chain, "must be a stiffchain.Chain")
    if dx_values is None:
        if dx_max is None:
            raise InputError("dx_values", None, "give dx_values or dx_max")
        end = _finite("dx_max", dx_max)
        points = _check_steps(points, "points")
        values = np.linspace(0.0, end, points) if points > 1 else np.array([end])
    else:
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
    steps = max(50, 2 * values.size) if steps is None else _check_steps(steps)
    positive = values[values > 0]
    negative = values[values < 0]
    traces: list[Branch] = []
    finals: list[Branch] = []
    chosen: dict[float, list[Equilibrium]] = {}
    if chain.is_straight:
        tr = _tracer(chain, "dx")
        unloaded = tr.equilibrium(np.zeros(chain.n + 1), 0.0)
        notes: list[str] = []
        if positive.size:
            end = float(positive.max())
            branch = buckled_branches(chain, modes=1, dx_max=end, steps=steps, targets=positive)[0]
            bif = branch.points[0]
            traces, landed, events, note = _follow(chain, positive, end, steps, first=branch)
            notes.extend([note] if note else [])
            finals.append(traces[-1])
        else:
            from .buckling import buckling

            bif = tr.equilibrium(np.zeros(chain.n + 1), -buckling(chain, modes=1).critical_force)
            events = [Event("bifurcation", 0.0, bif.fx, bif, "mode 1 (straight chain buckles)")]
            landed = []
        chosen[0.0] = [unloaded, bif]
    else:
        chosen[0.0] = [_tracer(chain, "dx").equilibrium(
            np.append(absolute_angles(chain.initial_angles), 0.0), 0.0)]
        events, landed, notes = [], [], []
        for part in (positive, negative):
            if part.size:
                end = float(part.max() if part is positive else part.min())
                found_traces, found_points, found_events, note = _follow(chain, part, end, steps)
                traces.extend(found_traces)
                finals.append(found_traces[-1])
                landed.extend(found_points)
                events.extend(found_events)
                notes.extend([note] if note else [])
    out: list[Equilibrium] = []
    status, message = 0, "; ".join(["completed", *notes])
    for v in values:
        found = chosen[0.0] if v == 0 else [
            min((p for p in landed if abs(p.dx - v) <= 1e-9 * max(1.0, abs(v))), key=lambda p: abs(p.dx - v),
                default=None)]
        if not found or found[0] is None:
            status, message = 1, f"the path did not reach dx={v:g}"
            continue
        out.extend(p for p in found if p is not None)
    for branch in finals:  # the earlier traces were left at a switch or a jump
        if branch.status:
            status, message = branch.status, branch.message
    return Branch(points=tuple(out), events=tuple(events), label="followed", status=status, message=message,
                  steps=sum(b.steps for b in traces),
                  newton_iterations=sum(b.newton_iterations for b in traces), extra={"trace": tuple(traces)})



def _follow(chain: Chain, targets: FloatArray, end: float, steps: int, first: Branch | None = None
            ) -> tuple[list[Branch], list[Equilibrium], list[Event], str]:
    """Trace from the unloaded state (or take ``first``, already traced) and follow the
    chain's history: where stability is lost at a bifurcation, go on along a stable branch
    leaving it; where no stable branch leaves (a fold, or an unstable pitchfork), the chain
    snaps: a ``jump`` event to the stable state the energy descends to just past that
    point (:func:`snap_target`), and the trace goes on from there.  Returns the traces,
    the points on the targets, the events, and a note when the path had to stop."""
    direction = 1.0 if end > 0 else -1.0
    max_steps = 20 * steps + 200
    branch = first if first is not None else trace_path(chain, control="dx", dx_max=end, steps=steps,
                                                        targets=targets)
    traces: list[Branch] = []
    landed: list[Equilibrium] = []
    events: list[Event] = []
    note = ""
    for _ in range(MAX_SWITCHES + 1):
        traces.append(branch)
        marked_idx: list[int] = list(branch.extra.get("targets", []))  # type: ignore[call-overload]
        marked = [branch.points[i] for i in marked_idx]
        loss = next((e for e in branch.events
                     if e.kind == "stability_change" and e.detail.startswith("stable")), None)
        if loss is None:
            landed.extend(marked)
            events.extend(branch.events)
            break
        bif = next((e for e in branch.events if e.kind == "bifurcation" and e.point is not None
                    and abs(e.dx - loss.dx) <= 1e-9 * max(1.0, abs(loss.dx))), None)
        switched = None
        if bif is not None and not at_pinned_base(chain, bif.dx):
            remaining = [t for t in targets if direction * (t - bif.dx) > 0]
            for sign in (1, -1):
                candidate = _switch_at(_tracer(chain, "dx"), bif, sign, end, steps, max_steps, remaining)
                if candidate.status == 0 and len(candidate.points) > 1 and candidate.points[1].stable:
                    switched = candidate
                    break
        if switched is not None and bif is not None:
            landed.extend(p for p in marked if direction * (p.dx - bif.dx) < 0)
            events.extend(e for e in branch.events
                          if direction * (e.dx - bif.dx) <= 1e-12 and e is not bif and e is not loss)
            detail = f"{bif.detail}; the path goes on along the stable branch {switched.label}"
            events.append(Event(kind="bifurcation", dx=bif.dx, fx=bif.fx, point=bif.point, detail=detail))
            events.append(loss)
            branch = Branch(points=switched.points, events=switched.events[1:], label=switched.label,
                            sign=switched.sign, status=switched.status, message=switched.message,
                            steps=switched.steps, newton_iterations=switched.newton_iterations,
                            extra=switched.extra)
            continue
        # no stable branch goes on: the chain snaps.  Keep what lies before the loss of
        # stability along the trace (a fold turns back: later points may have smaller dx)
        assert loss.point is not None
        cut = _order_in(branch.points, loss.point)
        landed.extend(p for i, p in zip(marked_idx, marked, strict=True) if i <= cut
                      and direction * (p.dx - loss.dx) <= 1e-12 * max(1.0, abs(loss.dx)))
        kept = [e for e in branch.events if _order_in(branch.points, e.point) <= cut
                and direction * (e.dx - loss.dx) <= 1e-9 * max(1.0, abs(loss.dx))]
        events.extend(kept)
        if direction * (end - loss.dx) <= 0:
            break
        target = snap_target(chain, loss.point, direction=int(direction))
        at_fold = any(e.kind == "fold" and abs(e.dx - loss.dx) <= 1e-9 * max(1.0, abs(loss.dx)) for e in kept)
        why = "a fold" if at_fold else "a bifurcation with no stable branch"
        if at_pinned_base(chain, loss.dx):
            why = "the tip passing the pinned base (the chain turns over about it)"
        if target is None:
            note = (f"stability is lost at {why} at dx={loss.dx:.6g} and no stable state was found to "
                    "snap to: the followed path stops there")
            break
        events.append(Event(kind="jump", dx=loss.dx, fx=loss.fx, point=loss.point, target=target,
                            detail=f"{loss.point.shape} -> {target.shape}: the chain snaps at {why} to the "
                            f"stable state at dx={target.dx:.6g}, fx={target.fx:.6g}"))
        remaining = [t for t in targets if direction * (t - target.dx) > 0]
        if direction * (end - target.dx) <= 0:
            break
        branch = trace_path(chain, control="dx", dx_max=end, steps=steps, targets=remaining, start=target,
                            max_steps=max_steps)
    else:
        note = f"more than {MAX_SWITCHES} branch switches or jumps: the followed path stops there"
    events.sort(key=lambda e: direction * e.dx)
    return traces, landed, events, note


def _order_in(points: Sequence[Equilibrium], point: Equilibrium | None) -> int:
    """Index of the point of ``points`` nearest ``point`` in joint-angle space."""
    if point is None:
        return 0
    q = point.joint_angles
    return int(np.argmin([float(np.max(np.abs(p.joint_angles - q))) for p in points]))


SNAP_STEP = 1e-5  # how far past the point of lost stability (in units of the total length) a snap lands


def snap_target(chain: Chain, point: Equilibrium, *, direction: int = 1) -> Equilibrium | None:
    """The stable state a chain under displacement control snaps to from ``point``.

    ``point`` is where the followed path loses stability (a fold, or a bifurcation with no
    stable branch leaving it).  The tip is moved ``SNAP_STEP`` times the total length
    further in ``direction`` (+1: more shortening) and the energy is lowered from
    ``point`` pushed along its critical direction (both signs).  For ``n <= 5`` this is
    the constrained descent of :func:`stiffchain.equilibria.followed_path` identified
    among all equilibria; for larger chains a damped descent (:func:`_descent`: implicit
    steps of the constrained gradient flow, the Hessian shifted until it is positive on
    the constraint set, O(n) each) ends in Newton.  Returns the stable equilibrium
    reached (index 0, residual checked), or None if none was found.
    """
    if direction not in (1, -1):
        raise InputError("direction", direction, "must be 1 or -1")
    dx_past = point.dx + direction * SNAP_STEP * chain.total_length
    try:
        check_shortening(chain, dx_past, "dx")
    except InputError:
        return None
    if chain.n <= 5:
        from .equilibria import jump_target

        try:
            found = jump_target(chain, point, dx_past, 0.0, "reduced")
        except ConvergenceError:
            found = None
        if found is not None and found.stable:
            return found
    return _descent(chain, point, dx_past)


def _descent(chain: Chain, point: Equilibrium, dx: float, max_iter: int = 400) -> Equilibrium | None:
    """Lowest stable equilibrium reached at ``dx`` by damped descent from ``point``.

    Each iteration solves ``[[H + sigma I, B^T], [B, 0]] (dtheta, dnu) = -(g, c)``, ``g``
    the gradient of the total potential, ``c`` the tip-constraint violation; ``sigma``
    starts at the torque scale, shrinks by 3 per step, and is doubled until the shifted
    Hessian has no negative direction on the constraint set (Sturm count), so each step
    descends; angle steps are limited to 0.2 rad.  The end is polished by Newton
    (:func:`stiffchain.equilibrium.solve_equilibrium`) and kept if stable.
    """
    from .equilibrium import solve_equilibrium

    n = chain.n
    x0, y0 = unloaded_tip(chain)
    target = np.array([x0 - dx, y0])
    theta_p = absolute_angles(point.joint_angles)
    tr = _tracer(chain, "dx")
    u_p = np.append(theta_p, -point.fy)
    try:
        v = _critical_direction(tr, u_p, point.fx)[:n]
    except (ConvergenceError, np.linalg.LinAlgError):
        return None
    v = v / float(np.max(np.abs(v)))
    l_max = float(chain.link_lengths.max())
    scale = max(float(chain.joint_stiffness.max()), float(np.hypot(*point.force)) * l_max)
    best: Equilibrium | None = None
    best_energy = np.inf
    for sign in (1.0, -1.0):
        theta = theta_p + sign * 0.05 * v
        force = point.force.copy()
        sigma = scale
        ok = False
        for _ in range(max_iter):
            g = equilibrium_residual(chain, theta, force)
            tip = np.array([float(np.dot(chain.link_lengths, np.cos(theta))),
                            float(np.dot(chain.link_lengths, np.sin(theta)))])
            c = tip - target
            torque = max(scale, float(np.hypot(*force)) * float(chain.link_lengths.max()))
            if (float(np.abs(g).max()) <= 1e-10 * torque
                    and float(np.abs(c).max()) <= 1e-12 * chain.total_length):
                ok = True
                break
            d, e = lagrangian_hessian(chain, theta, force)
            b = constraint_rows(chain, theta, "position")
            for _ in range(60):
                if reduced_count(d + sigma, e, b, 0.0) == 0:
                    break
                sigma = 2.0 * sigma + 1e-12 * scale
            try:
                dtheta, dnu = bordered_solve(d + sigma, e, b.T, b, np.zeros((2, 2)), -g, -c)
            except ConvergenceError:
                break
            big = float(np.abs(dtheta).max())
            t = min(1.0, 0.2 / big) if big > 0 else 1.0
            theta = theta + t * dtheta
            force = force - t * dnu
            sigma /= 3.0
        if not ok:
            continue
        try:
            eq = solve_equilibrium(chain, tip=target, initial_guess=relative_angles(theta))
        except (ConvergenceError, InputError):
            continue
        if eq.stable:
            from .equilibrium import energy

            en = energy(chain, eq.joint_angles)
            if en < best_energy:
                best, best_energy = eq, en
    return best


def bifurcation_branches(
    chain: Chain,
    *,
    dx_max: float,
    steps: int = 100,
    max_steps: int | None = None,
) -> tuple[Branch, ...]:
    """The followed path of a roller chain and every branch leaving its bifurcations.

    The path from the unloaded state is traced to ``dx_max``; at each ``bifurcation``
    event the critical direction (the null vector of the reduced Hessian, by inverse
    iteration on the bordered system) is followed with both signs, towards ``dx_max``.
    For a straight chain this is :func:`buckled_branches`.

    Returns
    -------
    tuple of Branch
        The followed path first (``label="followed"``), then two branches per
        bifurcation, labelled by their shape and sign (``mode`` is None, ``sign`` +-1).
    """
    if not isinstance(chain, Chain):
        raise InputError("chain", chain, "must be a stiffchain.Chain")
    if chain.is_straight:
        return buckled_branches(chain, dx_max=dx_max, steps=steps, max_steps=max_steps)
    end = _finite("dx_max", dx_max)
    steps = _check_steps(steps)
    max_steps = 20 * steps + 200 if max_steps is None else _check_steps(max_steps, "max_steps")
    main = trace_path(chain, control="dx", dx_max=end, steps=steps, max_steps=max_steps)
    followed = Branch(points=main.points, events=main.events, label="followed", status=main.status,
                      message=main.message, steps=main.steps, newton_iterations=main.newton_iterations,
                      extra=main.extra)
    base = [e for e in main.events if e.kind == "bifurcation" and at_pinned_base(chain, e.dx)]
    if base:  # not a buckling: the loop closed at a pinned base turns freely (a continuum at one dx)
        note = (f"; at dx={base[0].dx:.6g} the tip passes the pinned base: the closed chain turns "
                "freely about it there (a continuum of equilibria at that dx), so no branch is switched to")
        events = tuple(Event(e.kind, e.dx, e.fx, e.point, e.detail + "; the tip is on the pinned base",
                             e.target) if e in base else e for e in main.events)
        followed = Branch(points=main.points, events=events, label="followed", status=main.status,
                          message=main.message + note, steps=main.steps,
                          newton_iterations=main.newton_iterations, extra=main.extra)
    out: list[Branch] = [followed]
    for event in main.events:
        if event.kind != "bifurcation" or event.point is None or event in base:
            continue
        for sign in (1, -1):
            tr = _tracer(chain, "dx")
            out.append(_switch_at(tr, event, sign, end, steps, max_steps))
    return tuple(out)


def _critical_direction(tr: _Tracer, u: FloatArray, lam: float) -> FloatArray:
    """Null direction ``(dtheta, dnu, dfx)`` of the reduced Hessian at a bifurcation point."""
    chain = tr.problem.chain
    theta = u[:-1]
    force = tr.problem.force(u, lam)
    d, e = lagrangian_hessian(chain, theta, force)
    b = constraint_rows(chain, theta, "position")
    scale = float(np.max(np.abs(d))) + 1e-300
    shift = 1e-7 * scale
    x = np.cos(np.arange(chain.n) * 0.7) + 0.1
    zero = np.zeros((2, 2))
    for _ in range(4):
        y, _ = bordered_solve(d - shift, e, b.T, b, zero, x, np.zeros(2))
        x = y / float(np.linalg.norm(y))
    hx = d * x
    hx[:-1] += e * x[1:]
    hx[1:] += e * x[:-1]
    nu = -np.linalg.solve(b @ b.T, b @ hx)  # H x + B^T nu = 0 (up to the tiny eigenvalue)
    direction = np.concatenate([x, [nu[1], -nu[0]]])
    return np.asarray(direction / np.sqrt(tr.dot(direction, direction)))


def _switch_at(tr: _Tracer, event: Event, sign: int, end: float, steps: int, max_steps: int,
               targets: Sequence[float] = ()) -> Branch:
    point = event.point
    assert point is not None
    u_b = np.append(absolute_angles(point.joint_angles), -point.fy)
    lam_b = point.fx
    direction = sign * _critical_direction(tr, u_b, lam_b)
    ds = 0.02
    solved = None
    for _ in range(20):
        solved = tr.on_plane(u_b + ds * direction[:-1], lam_b + ds * direction[-1], direction)
        if solved is not None:
            step = np.append(*solved) - np.append(u_b, lam_b)
            if tr.dot(step, direction) > 0.5 * ds:
                break
        solved = None
        ds *= 0.5
    if solved is None:
        label = f"from dx={point.dx:.4g}{'+' if sign > 0 else '-'}"
        return Branch(points=(point,), events=(event,), label=label, sign=sign, status=1,
                      message="could not leave the path along the critical direction")
    u1, l1 = solved
    t1 = tr.tangent(u1, l1, direction)
    first = _Node(u1, l1, t1, tr.equilibrium(u1, l1), vector=tr.last_vector)
    start = _Node(u_b, lam_b, direction, point)
    nodes, status, message = _run(tr, first, end, list(targets), steps, max_steps)
    label = f"{nodes[-1].shape}{'+' if sign > 0 else '-'}"
    branch = _branch(tr, [start, *nodes], status, message, label=label, sign=sign)
    return Branch(points=branch.points, events=(event, *branch.events), label=label, sign=sign,
                  status=status, message=message, steps=branch.steps,
                  newton_iterations=branch.newton_iterations, extra=branch.extra)
