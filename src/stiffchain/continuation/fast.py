"""The tracer's compiled path for long chains: the same corrector, tangent and classification, fused.

:class:`FastRoller` does what :class:`~stiffchain.continuation.tracer.Tracer` does with
numpy (the corrector's Newton iterations, the tangent, the stability index and smallest
reduced eigenvalue, the loaded stiffness matrix, the reported residual) with the kernels of
:mod:`stiffchain.continuation.kernels`, and shares the work between them at an accepted
point: one factorisation ``T = L D L^T`` of the Hessian there gives the tangent, the
inertia, and the compliance ``J T^{-1} J^T`` (the tip rows of a roller chain are the
tangent's border columns), so a step costs a few passes over the links instead of some
fifty.

Where the unpivoted factorisation is not backward stable (a pivot near zero: a
bifurcation point, a singular Hessian) or a refined solve does not reach the tolerance, it
hands the work to the numpy path, which is the reference (the tests run both).
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from stiffchain.errors import ConvergenceError
from stiffchain.linalg.bordered import ACCEPT_TOL, REFINE_STEPS, REFINE_TOL, bordered_solve
from stiffchain.mechanics.loading import live_rows
from stiffchain.mechanics.stability import NEUTRAL, VERIFY_RELATIVE, VERIFY_SCALE, Stability, classify_matrix
from stiffchain.mechanics.stiffness import (
    COMPLIANCE_RCOND,
    coordinate_scales,
    scaled_eigenvalues,
    tip_matrices,
)

if TYPE_CHECKING:
    from stiffchain.continuation.tracer import Tracer

__all__ = ["GROWTH_LIMIT", "FastRoller", "PointData"]

FloatArray = NDArray[np.float64]
GROWTH_LIMIT = 1e6  # element growth of L D L^T (relative to |T|) above which the pivoted path is used
CACHE_SIZE = 6  # accepted or trial points whose factorisation is kept
SETTLED_FLOOR = float(np.finfo(np.float64).eps)  # residuals this small are rounding: no settling step
EXTRAPOLATION_REACH = 8.0  # the eigenvector extrapolation is used at most this many spans ahead
CLOSE_RESIDUAL = 1e-10  # an eigenvector guess this close (residual / scale) is shifted at the margin
_TINY = float(np.finfo(np.float64).tiny)  # the floor of a matrix's size (linalg.bordered.matrix_scale)


@dataclass(eq=False)
class PointData:
    """What the kernels know of one point ``(u, lam)``: trigonometry, norms, tip, Hessian and factor."""

    u: FloatArray
    lam: float
    s: FloatArray
    c: FloatArray
    roller_norm: float  # RollerProblem.residual_norm without the roller row
    y_gap: float  # tip y minus the roller line
    core_norm: float  # Potential.residual_norm without the tip gaps
    tip_x: float
    tip_y: float
    r: FloatArray  # the equilibrium residual in link angles
    d: FloatArray | None = None
    hessian_size: float = 0.0
    scale: float = 0.0
    inv: FloatArray | None = None  # 1 / D of T = L D L^T
    mult: FloatArray | None = None  # the unit lower factor's subdiagonal
    negative: int = -1
    border: FloatArray | None = None  # T^{-1} [L c, L s], (n, 2); None where the factor is unsafe
    jy: FloatArray | None = None  # L c, the roller row (d tip_y / d theta)
    jx: FloatArray | None = None  # L s (= -d tip_x / d theta)
    rows: FloatArray | None = None  # the tip rows [-jx; jy], (2, n); jy is its second row
    sizes: FloatArray | None = None  # (max|jy|, max|jx|, jy.jy, jx.jx, jy.jx), made by the factorisation
    products: FloatArray | None = None  # [jy; jx] border (2, 2); None where the factor is unsafe


ExtraRow = tuple[FloatArray, float, float, float]  # the extra row (r, s, nu, lam): theta part s * r
# the eigenvector start (last, before, a, older, q): last + a (last - before) + q (before - older),
# older None: the secant without the last term
Ahead = tuple[FloatArray, FloatArray, float, FloatArray | None, float]


@dataclass(eq=False)
class Seed:
    """One point's smallest reduced eigenvector, found by an inverse step, and the control there."""

    control: float
    vector: FloatArray


class FastRoller:
    """The compiled kernels bound to one chain's arrays (see the module docstring)."""

    def __init__(self, kernels: dict[str, Any], tracer: Tracer) -> None:
        chain = tracer.problem.chain
        self.k = kernels
        self.lengths = np.ascontiguousarray(chain.link_lengths, dtype=np.float64)
        self.joint_k = np.ascontiguousarray(chain.joint_stiffness, dtype=np.float64)
        self.q0 = np.ascontiguousarray(chain.initial_angles, dtype=np.float64)
        self.e = np.ascontiguousarray(-self.joint_k[1:])
        self.total = float(chain.total_length)
        self.longest = float(np.max(self.lengths))
        self.y_line = float(tracer.problem.y_line)
        self.cache: list[PointData] = []
        # the eigenvector extrapolation: the vector the last stability test returned, and the
        # last three of its chain (each test started from the one before) found by an inverse step
        self.newest: FloatArray | None = None
        self.seeds: list[Seed] = []

    # --- one point ----------------------------------------------------------------------
    def evaluate(self, theta: FloatArray, nu: float, lam: float, u: FloatArray | None = None) -> PointData:
        n = theta.size
        s, c, r = np.empty(n), np.empty(n), np.empty(n)
        roller, y_gap, core, tx, ty = self.k["roller_state"](
            theta, self.lengths, self.joint_k, self.q0, float(lam), float(-nu), self.y_line, s, c, r
        )
        if u is None:
            u = np.append(theta, nu)
        return PointData(u, float(lam), s, c, roller, y_gap, core, tx, ty, r)

    def point(self, u: FloatArray, lam: float) -> PointData:
        """The data of ``(u, lam)``, from the cache when the same array was seen (else evaluated)."""
        found = self.cached(u, lam)
        if found is not None:
            return found
        p = self.evaluate(np.ascontiguousarray(u[:-1]), float(u[-1]), lam, u)
        self.remember(p)
        return p

    def cached(self, u: FloatArray, lam: float) -> PointData | None:
        """The data of ``(u, lam)`` if this very array is in the cache (no evaluation)."""
        for p in self.cache:
            if p.u is u and p.lam == lam:
                return p
        return None

    def remember(self, p: PointData) -> None:
        self.cache.insert(0, p)
        del self.cache[CACHE_SIZE:]

    def factored(self, p: PointData, f: FloatArray | None = None) -> FloatArray | None:
        """Fill the Hessian, its ``L D L^T`` and the border solves of ``p`` (once).

        With ``f``, also return ``T^{-1} f`` (None where the factor is unsafe): the same
        passes over the links as the factorisation.
        """
        if p.d is not None and f is None:
            return None
        if p.d is not None:  # factored already: solve f alone
            if p.inv is None or p.mult is None or f is None:
                return None
            y = np.array(f, dtype=np.float64)
            self.k["ldl_solve_vector"](p.inv, p.mult, y)
            return y
        n = p.s.size
        d, inv, mult = np.empty(n), np.empty(n), np.empty(max(n - 1, 0))
        rows, jx, border = np.empty((2, n)), np.empty(n), np.empty((n, 2))
        jy = rows[1]  # the tip rows [-jx; jy], made in the same pass
        sizes, products = np.empty(5), np.empty((2, 2))
        solved = None if f is None else np.empty(n)
        fc = None if f is None else np.ascontiguousarray(f, dtype=np.float64)
        negative, growth, ok, p.hessian_size, p.scale = self.k["roller_factor"](
            *(p.s, p.c, self.lengths, self.joint_k, p.lam, -float(p.u[-1]), fc),
            *(d, inv, mult, jy, jx, rows[0], border, solved, sizes, products),
        )
        p.d, p.jy, p.jx, p.sizes, p.rows = d, jy, jx, sizes, rows
        if ok and growth <= GROWTH_LIMIT * max(p.scale, 1e-300):
            p.inv, p.mult, p.negative = inv, mult, int(negative)
            p.border, p.products = border, products
            return solved
        return None

    def dot(self, a: FloatArray, b: FloatArray) -> float:
        """``a . b[:a.size]`` in one compiled pass (``b`` may be longer: a tangent's angle part)."""
        return float(self.k["dot_prefix"](a, b))

    def weighted_dot(self, w: FloatArray, a: FloatArray, b: FloatArray) -> float:
        """``(w * a) . b`` in one compiled pass, without the product vector."""
        return float(self.k["weighted_dot"](w, a, b))

    # --- bordered solves with a known factor ----------------------------------------------
    def bordered(
        self,
        p: PointData,
        row: FloatArray,
        corner: FloatArray,
        f: FloatArray | None,
        g: FloatArray,
        *,
        check: bool,
        solved_f: FloatArray | None = None,
        row_scale: float = 1.0,
    ) -> tuple[FloatArray, FloatArray] | None:
        """``[[T, C], [R, corner]] [x; z] = [f; g]`` with ``C = [L c, L s]``, ``R = [L c; s row]``.

        ``s`` is ``row_scale``; ``f`` None means zero.  None when the factor is unsafe or the
        refined residual stays above :data:`~stiffchain.linalg.bordered.ACCEPT_TOL` (the
        caller uses the numpy path).
        """
        self.factored(p)
        if p.border is None or p.inv is None or p.mult is None or p.d is None or p.jy is None or p.jx is None:
            return None
        n = p.s.size
        xc = p.border
        jy = p.jy
        row = np.ascontiguousarray(row, dtype=np.float64)
        if not check:  # a Newton step: the elimination in one compiled pass
            y = np.zeros(n) if solved_f is None else solved_f
            x = np.empty(n)
            z0, z1, ok = self.k["corrector_combine"](jy, row, float(row_scale), xc, y, corner, g, x)
            return (x, np.array([z0, z1])) if ok else None
        if row_scale != 1.0:
            row = row_scale * row

        def times_rows(v: FloatArray) -> FloatArray:  # R v
            return np.array([jy @ v, row @ v])

        known = p.products  # jy . T^{-1} [jy, jx], summed by the factorisation
        schur = corner - (times_rows(xc) if known is None else np.array([known[0], row @ xc]))
        try:
            inv = np.linalg.inv(schur)
        except np.linalg.LinAlgError:
            return None
        if not np.all(np.isfinite(inv)):
            return None
        inv_d, mult = p.inv, p.mult

        def apply(rf: FloatArray | None, rg: FloatArray) -> tuple[FloatArray, FloatArray]:
            if rf is None:
                z = inv @ rg
                return -(xc @ z), z
            y1 = np.array(rf, dtype=np.float64)
            self.k["ldl_solve_vector"](inv_d, mult, y1)
            z = inv @ (rg - times_rows(y1))
            return y1 - xc @ z, z

        if solved_f is not None:
            z = inv @ (g - times_rows(solved_f))
            x = solved_f - xc @ z
        else:
            x, z = apply(f, g)
        f_in = None if f is None else np.ascontiguousarray(f, dtype=np.float64)
        residual = self.k["bordered_residual"]
        tnorm = p.scale
        previous = np.inf
        rf = np.empty(n)
        for _ in range(REFINE_STEPS + 1):
            rf_max, rg0, rg1, xnorm, cnorm, fnorm = residual(
                p.d, self.e, jy, p.jx, row, corner, f_in, g, x, z, rf
            )
            rg = np.array([rg0, rg1])
            bnorm = max(fnorm, float(np.abs(g).max()))
            znorm = float(np.abs(z).max())
            err = max(rf_max, float(np.abs(rg).max())) / (
                tnorm * xnorm + cnorm * (xnorm + znorm) + bnorm + 1e-300
            )
            if not np.isfinite(err):
                return None
            if err <= REFINE_TOL:
                return x, z
            if err > 0.9 * previous:
                return None if err > ACCEPT_TOL else (x, z)
            previous = err
            dx, dz = apply(rf, rg)
            x, z = x + dx, z + dz
        return (x, z) if err <= ACCEPT_TOL else None

    # --- the corrector ------------------------------------------------------------------
    def correct(
        self,
        tr: Tracer,
        u: FloatArray,
        lam: float,
        kind: Literal["plane", "value"],
        plane: tuple[FloatArray, FloatArray] | None = None,
        value: float = 0.0,
    ) -> tuple[FloatArray, float] | None:
        """:meth:`Tracer.correct` with the kernels: the same Newton, the same acceptance.

        Two changes save work, each by rounding: the settling correction (the one after the
        tolerance is met) is a chord step with the factor of the point before, and it is
        skipped (but counted) when every equation is already met to :data:`SETTLED_FLOOR` (the
        extra one, a sum over the links unless it fixes the force, to ``sqrt(n)`` times that).
        """
        from stiffchain.continuation.tracer import EXTRA_TOL

        opts = tr.options
        tol = tr.tol
        extra_scale = EXTRA_TOL / tol
        unit = tr.unit
        n = u.size - 1
        force_control = tr.control == "force"
        # the extra equation of a plane or of dx is a sum over the links: rounding at ~sqrt(n) eps
        extra_floor = SETTLED_FLOOR * (1.0 if kind == "value" and force_control else float(np.sqrt(n)))

        def extra(p: PointData, theta: FloatArray, nu: float, lm: float, moved: float | None = None) -> float:
            if kind == "plane":
                assert plane is not None
                wn, base = plane
                along = float(np.dot(wn[:n], theta - base[:n])) if moved is None else moved
                return float(along + wn[n] * (nu - base[n]) + wn[n + 1] * (lm - base[n + 1]))
            if force_control:
                return (lm - value) / unit
            return (tr.x0 - p.tip_x - value) / unit

        def settled(p: PointData, ex: float) -> bool:
            return max(p.roller_norm, abs(p.y_gap) / self.total) <= SETTLED_FLOOR and abs(ex) <= extra_floor

        def row(p: PointData) -> ExtraRow:
            if kind == "plane":
                assert plane is not None
                return plane[0][:n], 1.0, float(plane[0][n]), float(plane[0][n + 1])
            if force_control:
                return np.zeros(n), 1.0, 0.0, 1.0 / unit
            self.factored(p)
            assert p.jx is not None
            return p.jx, 1.0 / unit, 0.0, 0.0  # d dx / d theta = L sin(theta), made by the factor

        update = self.k["corrector_update"]
        plane_w, plane_base = (None, None)
        if plane is not None and kind == "plane":
            plane_w, plane_base = plane[0][:n], plane[1][:n]
        for check in (False, True):
            uu = np.array(u, dtype=np.float64)
            theta, start = uu[:n], uu[:n]
            nu, lm = float(u[-1]), float(lam)
            p = self.evaluate(theta, nu, lm, uu)
            ex = extra(p, theta, nu, lm)
            res = max(p.roller_norm, abs(p.y_gap) / self.total, abs(ex) / extra_scale)
            steps = 0
            done = False
            before: PointData | None = None  # the last point whose factor solved a step
            for _ in range(opts.max_corrector):
                if not np.isfinite(res):
                    break
                if res <= tol and settled(p, ex):
                    # every equation met to rounding: the settling correction would move the
                    # point by rounding only; counted as made (the step control counts it)
                    steps += 1
                    done = True
                    break
                # met the tolerance: the last (guarded) correction is a chord step with the
                # factor of the point before (the accepted point is factored once, afterwards),
                # made again with the point's own factor if it leaves more than rounding
                base = before if res <= tol and before is not None else p
                solved = self._newton_step(base, p, ex, row, check)
                if solved is None:
                    if res <= tol:
                        done = True
                    break
                while True:
                    before = base
                    dtheta, dz = solved
                    u_new = np.empty(n + 1)
                    t_new = u_new[:n]
                    nu_new, lm_new = nu + float(dz[0]), lm + float(dz[1])
                    u_new[n] = nu_new
                    reach, moved = update(theta, dtheta, start, plane_w, plane_base, t_new)
                    q = self.evaluate(t_new, nu_new, lm_new, u_new)
                    ex_new = extra(q, t_new, nu_new, lm_new, moved)
                    r_new = max(q.roller_norm, abs(q.y_gap) / self.total, abs(ex_new) / extra_scale)
                    rounding = settled(q, ex_new)
                    if res > tol or base is p or rounding:
                        break
                    base = p
                    again = self._newton_step(base, p, ex, row, check)
                    if again is None:
                        break
                    solved = again
                if res <= tol:
                    if np.isfinite(r_new) and r_new <= max(res, tol):
                        theta, nu, lm, p = t_new, nu_new, lm_new, q
                        steps += 1
                    done = True
                    break
                if reach > opts.corrector_reach:
                    break
                theta, nu, lm, p, ex, res = t_new, nu_new, lm_new, q, ex_new, r_new
                steps += 1
            tr.newton_iterations += steps
            if done:
                p.lam = lm
                self.remember(p)
                return p.u, lm
        return None

    def _newton_step(
        self,
        base: PointData,
        p: PointData,
        ex: float,
        row: Callable[[PointData], ExtraRow],
        check: bool,
    ) -> tuple[FloatArray, FloatArray] | None:
        """The correction of ``p`` (residuals ``p.r``, ``p.y_gap``, ``ex``) with the Jacobian at
        ``base`` (``p`` itself: Newton; the point before: a chord step); None if it fails."""
        f, g = -p.r, -np.array([p.y_gap, ex])
        solved_f = self.factored(base, f)
        ru, factor, r_nu, rl = row(base)
        corner = np.array([[0.0, 0.0], [r_nu, rl]])
        solved = (
            self.bordered(base, ru, corner, f, g, check=check, solved_f=solved_f, row_scale=factor)
            if solved_f is not None
            else None
        )
        if solved is None:
            m = self._matrix(base, np.append(factor * ru, r_nu), rl)
            try:
                solved = bordered_solve(m[0], self.e, m[1], m[2], m[3], f, g, check=check)
            except ConvergenceError:
                return None
        return solved

    def _matrix(
        self, p: PointData, ru: FloatArray, rl: float
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """``(d, C, R, corner)`` of the corrector's bordered matrix, for the numpy solve."""
        self.factored(p)
        assert p.d is not None
        jy = self.lengths * p.c
        c = np.column_stack([jy, self.lengths * p.s])
        r = np.vstack([jy, ru[:-1]])
        corner = np.array([[0.0, 0.0], [ru[-1], rl]])
        return p.d, c, r, corner

    # --- the tangent ----------------------------------------------------------------------
    def tangent(self, tr: Tracer, u: FloatArray, lam: float, previous: FloatArray) -> FloatArray:
        p = self.point(u, lam)
        n = u.size - 1
        self.factored(p)
        if p.border is not None and p.products is not None and p.sizes is not None and p.d is not None:
            assert p.jy is not None and p.jx is not None
            t = np.empty(n + 2)  # the bordered solve, its check and the normalisation in one kernel
            c_size = max(float(p.sizes[0]), float(p.sizes[1]))
            err = self.k["tangent_solve"](
                *(p.d, self.e, p.jy, p.jx, p.border, tr.weights, previous, p.products[0]),
                *(p.scale, c_size, REFINE_TOL, t),
            )
            if err <= REFINE_TOL:
                return t
        wp = tr.weights * previous  # refined (or the numpy path)
        corner = np.array([[0.0, 0.0], [wp[n], wp[n + 1]]])
        g = np.array([0.0, 1.0])
        solved = self.bordered(p, wp[:n], corner, None, g, check=True)
        if solved is None:
            du, dl = tr.problem.solve(u, lam, wp[:-1], float(wp[-1]), np.zeros(u.size), 1.0)
            t = np.append(du, dl)
        else:
            x, z = solved
            t = np.concatenate([x, z])
        t /= np.sqrt(tr.dot(t, t))
        if tr.dot(t, previous) < 0:
            t = -t
        return t

    # --- classification -------------------------------------------------------------------
    def rows(self, tr: Tracer, p: PointData) -> FloatArray:
        """The constraint rows of the point's potential (tip held: both; roller: the ``y`` row)."""
        if tr.loading == "position":
            return self.tip_rows(p)
        self.factored(p)
        assert p.jy is not None
        return p.jy.reshape(1, -1)

    def tip_rows(self, p: PointData) -> FloatArray:
        """``J``, the rows ``[-L s; L c]`` of the tip's ``(x, y)`` (made by the factorisation)."""
        self.factored(p)
        assert p.rows is not None
        return p.rows

    def row_sizes(self, p: PointData, tip: bool) -> tuple[list[float], FloatArray]:
        """The largest absolute entry of each row and the Gram matrix ``rows rows^T`` of the tip
        rows (``tip``: :meth:`tip_rows`) or of the roller row ``jy``, from the sums the
        factorisation made (no pass over the links)."""
        self.factored(p)
        assert p.sizes is not None
        big_y, big_x, syy, sxx, syx = (float(v) for v in p.sizes)
        if tip:  # [-jx; jy]
            return [big_x, big_y], np.array([[sxx, -syx], [-syx, syy]])
        return [big_y], np.array([[syy]])

    def classify(self, tr: Tracer, p: PointData, guess: FloatArray | None) -> Stability:
        """:func:`~stiffchain.mechanics.stability.classify_matrix` with the kernels."""
        self.factored(p)
        assert p.d is not None
        d, e = p.d, self.e
        m_all = 2 if tr.loading == "position" else 1
        rows = self.rows(tr, p)
        largest, gram = self.row_sizes(p, tr.loading == "position")
        keep = live_rows(rows, self.longest, m_all, largest)  # active_rows, from the known sizes
        b = rows if len(keep) == rows.shape[0] else rows[keep]
        n = d.size
        control = tr.value(p.u, p.lam)
        near = None
        if guess is not None and n > b.shape[0]:
            ahead = self.secant(guess, control)
            gram = gram[np.ix_(keep, keep)]
            near = self.eigenpair_near(p, b, guess, gram, ahead)
            if near is None and ahead is not None:
                near = self.eigenpair_near(p, b, guess, gram)
        if near is None:
            self.seeds, self.newest = [], None
            return classify_matrix(d, e, b, guess=None)
        mu, vector, stepped = near
        if guess is not self.newest:  # a new chain
            self.seeds = []
        if stepped:
            self.seeds = [*self.seeds[-2:], Seed(control, vector)]
        self.newest = vector
        neutral = NEUTRAL * p.scale
        margin = VERIFY_RELATIVE * abs(mu) + VERIFY_SCALE * p.scale
        index = 0 if mu - margin > -neutral else self.reduced_count(p, b, -neutral)
        return Stability(index, mu, vector, neutral)

    def extrapolated(self, guess: FloatArray, control: float) -> FloatArray:
        """The eigenvector guess at ``control``: the parabola through the last three vectors of
        ``guess``'s chain that an inverse step found (the secant through two where there are
        two) when ``guess`` is the vector the last stability test returned, else ``guess``
        itself.  A closer start saves the inverse iteration.
        """
        ahead = self.secant(guess, control)
        if ahead is None:
            return guess
        start, behind, a, older, q = ahead
        if older is None:
            return start + a * (start - behind)
        return start + a * (start - behind) + q * (behind - older)

    def secant(self, guess: FloatArray, control: float) -> Ahead | None:
        """:meth:`extrapolated` as ``(last, before, a, older, q)``, the newest seeds' vectors
        first: the start is then ``last + a (last - before) + q (before - older)`` (formed by
        the first pass of the Rayleigh quotient); None where the guess itself is the start.

        Only vectors an inverse step made are extrapolated: one accepted as it started keeps
        its start's error, which the next extrapolation would double (the secant's) or treble
        (the parabola's), so that every second start failed the residual test.  The parabola's
        Newton form: the secant's ratio ``r = (c - c2) / (c2 - c1)`` plus
        ``w = r (r + 1) (c2 - c1) / (c2 - c0)`` times the change of slope, so ``a = r + w`` and
        ``q = -w (c2 - c1) / (c1 - c0)``.
        """
        if guess is not self.newest or len(self.seeds) < 2:
            return None
        before, last = self.seeds[-2:]
        span = last.control - before.control
        if span == 0.0:
            return None
        ratio = (control - last.control) / span
        if not 0.0 < ratio <= EXTRAPOLATION_REACH:
            return None
        if len(self.seeds) == 3:
            first = self.seeds[0]
            span_before = before.control - first.control
            if span_before != 0.0 and 0.0 < span / span_before <= EXTRAPOLATION_REACH:
                bend = ratio * (ratio + 1.0) * span / (last.control - first.control)
                q = -bend * span / span_before
                return last.vector, before.vector, ratio + bend, first.vector, q
        return last.vector, before.vector, ratio, None, 0.0

    def shifted_solve(
        self, p: PointData, sigma: float, x: FloatArray | None, b: FloatArray
    ) -> tuple[FloatArray, int] | None:
        """``(T - sigma I)^{-1} [x, b^T]`` (``x`` None: ``b^T`` alone) and the negative pivots
        (the Sturm count below ``sigma``)."""
        assert p.d is not None
        n = p.d.size
        inv, mult = np.empty(n), np.empty(max(n - 1, 0))
        out = np.empty((n, b.shape[0] + (x is not None)))
        negative, growth, ok = self.k["ldl_factor_solve"](p.d, self.e, float(sigma), inv, mult, x, b, out)
        if not ok:
            return None
        if growth <= GROWTH_LIMIT * p.scale:
            return out, int(negative)
        from scipy.linalg import lapack

        dl, dd, du, du2, ipiv, info = lapack.dgttrf(self.e, p.d - sigma, self.e)
        if info != 0:
            return None
        rhs = b.T if x is None else np.column_stack([x, b.T])
        sol, _ = lapack.dgttrs(dl, dd, du, du2, ipiv, rhs)
        return np.asarray(sol), int(negative)

    def reduced_count(self, p: PointData, b: FloatArray, mu: float) -> int:
        """:func:`~stiffchain.linalg.bordered.reduced_count` (no corner) with the kernels."""
        from stiffchain.linalg.bordered import reduced_count

        assert p.d is not None
        m = b.shape[0]
        for nudge in (0.0, 1e-13, -1e-13, 1e-11):
            shifted = mu + nudge * p.scale
            out = self.shifted_solve(p, shifted, None, np.ascontiguousarray(b))
            if out is None:
                continue
            y, negative = out
            s = b @ y
            s = 0.5 * (s + s.T)
            if np.all(np.isfinite(s)):
                return int(negative + int(np.sum(np.linalg.eigvalsh(s) > 0.0)) - m)
        return reduced_count(p.d, self.e, b, mu)

    def eigenpair_near(
        self,
        p: PointData,
        b: FloatArray,
        vector: FloatArray,
        gram: FloatArray | None = None,
        ahead: Ahead | None = None,
    ) -> tuple[float, FloatArray, bool] | None:
        """:func:`~stiffchain.linalg.bordered.reduced_eigenpair_near` with the kernels.

        The same iteration, the same acceptance, with one change that saves a factorisation:
        each inverse-iteration step is shifted just *below* the Rayleigh quotient
        (``mu - eps/2``, ``eps`` the margin of the final check, without its residual term
        when the residual is already below :data:`CLOSE_RESIDUAL` of the scale) instead of
        just above it, so the inertia of that factorisation (:meth:`reduced_count` from its
        pivots and border solves) is the final check itself: no reduced eigenvalue below the
        shift, and the shift within ``eps`` of the final ``mu``, prove that no eigenvalue
        lies below ``mu - eps``.  When that does not hold the check is made as before.
        ``gram``: ``b b^T`` when known (:meth:`row_sizes`); ``ahead``: start from the
        extrapolation :meth:`secant` gives instead of ``vector``.  Returns ``(mu, vector, stepped)``,
        ``stepped`` True where an inverse step made the vector (else it is the start).
        """
        assert p.d is not None
        d, e = p.d, self.e
        n, m = d.size, b.shape[0]
        if vector.shape != (n,) or n <= 2 or m not in (1, 2):  # (a non-finite vector: mu is nan)
            return None
        scale = p.scale
        b = np.ascontiguousarray(b)
        gram_inv = np.linalg.inv(b @ b.T if gram is None else gram)
        rayleigh, inverse_step = self.k["rayleigh"], self.k["inverse_step"]

        def margin(mu: float, rn: float) -> float:
            return 1e-9 * abs(mu) + 1e-12 * scale + 2.0 * rn

        x, tx = np.empty(n), np.empty(n)
        start, behind, ratio, older, bend = (vector, None, 0.0, None, 0.0) if ahead is None else ahead
        if any(v is not None and v.shape != (n,) for v in (start, behind, older)):
            return None
        start = np.ascontiguousarray(start)
        mu, rn = rayleigh(d, e, b, gram_inv, start, behind, float(ratio), older, float(bend), x, tx)
        if not np.isfinite(mu):
            return None
        previous = np.inf
        below: tuple[float, int | None] | None = None  # (shift, reduced count below it) of the last step
        steps = 0
        for _ in range(10):
            if rn <= 1e-13 * scale or (rn > 0.5 * previous and rn <= 1e-10 * scale):
                break
            previous = rn
            # a close start (rn within the acceptance below) has mu within about rn^2 / gap of
            # the eigenvalue, far inside the margin: the shift need not stay rn below mu, and
            # then lies above the final mu - eps (the count below it is the final check)
            sigma = mu - 0.5 * margin(mu, rn if rn > CLOSE_RESIDUAL * scale else 0.0)
            out = self.shifted_solve(p, sigma, x, b)
            if out is None:
                below = None
                break
            sol, negative = out
            schur, ok, mu, rn = inverse_step(sol, b, gram_inv, d, e, x, tx)
            if not ok:
                below = None
                break
            sym = 0.5 * (schur + schur.T)
            count = (
                int(negative + int(np.sum(np.linalg.eigvalsh(sym) > 0.0)) - m)
                if np.all(np.isfinite(sym))
                else None
            )
            below = (sigma, count)
            steps += 1
            if not np.isfinite(mu):
                return None
        else:
            return None
        if rn > 1e-10 * scale:
            return None
        eps = margin(mu, rn)
        if below is not None and below[1] == 0 and below[0] >= mu - eps:
            return mu, x, steps > 0  # nothing below the last shift, which is above mu - eps
        if self.reduced_count(p, b, mu - eps) != 0:
            return None
        return mu, x, steps > 0

    def shape(self, p: PointData) -> str:
        """:attr:`Equilibrium.shape` of the point from its kernels' link vectors."""
        from stiffchain.model.shapes import label_of_runs

        self.factored(p)
        assert p.jx is not None and p.jy is not None
        n = p.jy.size
        rel_tol = _shape_tolerance()
        runs = np.empty(max(n, 1), dtype=np.int64)
        count = self.k["lateral_runs"](p.jy, p.jx, float(rel_tol), np.empty(max(n - 1, 1)), runs)
        return label_of_runs([int(r) for r in runs[:count]])

    # --- the loaded stiffness -------------------------------------------------------------
    def stiffness(self, p: PointData) -> FloatArray | None:
        """The 2x2 tip stiffness from the point's factor (None: use the numpy path)."""
        self.factored(p)
        if p.border is None or p.d is None or p.products is None:
            return None
        rows = self.tip_rows(p)
        corner = np.zeros((2, 2))
        largest, gram = self.row_sizes(p, True)
        live = live_rows(rows, self.longest, 2, largest)
        scales = coordinate_scales(p.d, self.e, rows, corner, (np.diag(gram), max(p.scale, _TINY)))
        # R T^{-1} [jy, jx] from the factorisation's [jy; jx] border, R = [-jx; jy]; and
        # T^{-1} R^T = [-border[:, 1], border[:, 0]]
        product = np.array([-p.products[1], p.products[0]])
        compliance = np.zeros((2, 2))
        if live:
            sub = np.ix_(live, live)
            part = np.column_stack([-product[:, 1], product[:, 0]])[sub]
            part = 0.5 * (part + part.T)
            if not np.all(np.isfinite(part)):
                return None
            scaled = scaled_eigenvalues(part, scales[live])
            if float(np.max(np.abs(scaled))) * COMPLIANCE_RCOND > 1.0:
                return None
            compliance[sub] = part
        matrix, _ = tip_matrices(p.d, self.e, rows, corner, self.longest, compliance, (live, scales))
        if not np.all(np.isfinite(matrix)) and np.any(np.isnan(matrix)):
            return None
        return np.asarray(matrix, dtype=np.float64)


@functools.cache
def _shape_tolerance() -> float:
    """The default ``rel_tol`` of :func:`~stiffchain.model.shapes.half_wave_runs` (read once)."""
    from stiffchain.model.shapes import half_wave_runs

    return float(inspect.signature(half_wave_runs).parameters["rel_tol"].default)
