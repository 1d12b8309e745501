"""The compiled loops of :mod:`stiffchain.continuation.kernels` (imports numba: load it through there).

Module-level functions with ``cache=True`` so that a later process loads their machine code
from the on-disk cache instead of compiling them (closures would be compiled every time).
"""

# mypy: disable-error-code="misc,no-untyped-def"

from __future__ import annotations

import math

import numba
import numpy as np

_njit = numba.njit(cache=True, fastmath=False, nogil=True)

# sin and cos by Cody-Waite reduction by pi/2 and the polynomial kernels of fdlibm (FreeBSD's
# k_sin.c and k_cos.c): within one unit in the last place of libm's, and without branches, so
# that the loop vectorises (libm's sin and cos cost about five times as much per link)
_INVPIO2 = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e00  # the first 33 bits of pi/2
_PIO2_2 = 6.07710050630396597660e-11  # the next 33 bits
_PIO2_2T = 2.02226624879595063154e-21  # pi/2 - _PIO2_1 - _PIO2_2
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
_ROUND = 6755399441055744.0  # 1.5 * 2^52: x + _ROUND - _ROUND rounds x to an integer
SINCOS_RANGE = 1e5  # |angle| up to which the reduction is exact; beyond, libm's functions


@_njit
def sincos(theta, s, c):
    """``s = sin(theta)``, ``c = cos(theta)`` (see the constants above); True if every
    ``|theta| <= SINCOS_RANGE`` (else the caller's libm values are used)."""
    n = theta.size
    inside = True
    for i in range(n):
        x = theta[i]
        inside &= abs(x) <= SINCOS_RANGE
        fn = (x * _INVPIO2 + _ROUND) - _ROUND
        t = x - fn * _PIO2_1
        w = fn * _PIO2_2
        r = t - w
        w2 = fn * _PIO2_2T - ((t - r) - w)
        y0 = r - w2
        y1 = (r - y0) - w2
        z = y0 * y0
        ww = z * z
        rs = _S2 + z * (_S3 + z * _S4) + z * ww * (_S5 + z * _S6)
        v = z * y0
        ks = y0 - ((z * (0.5 * y1 - v * rs) - y1) - v * _S1)
        rc = z * (_C1 + z * (_C2 + z * _C3)) + ww * ww * (_C4 + z * (_C5 + z * _C6))
        hz = 0.5 * z
        w3 = 1.0 - hz
        kc = w3 + (((1.0 - w3) - hz) + (z * rc - y0 * y1))
        q = int(fn) & 3
        swap = q & 1
        a = kc if swap else ks
        b = ks if swap else kc
        s[i] = (1.0 - (q & 2)) * a
        c[i] = (1.0 - ((q + 1) & 2)) * b
    return inside


@_njit
def roller_state(theta, lengths, k, q0, fx, fy, y_line, s, c, r):
    """Fill ``s, c`` (sin, cos) and ``r`` (the residual in link angles); return the norms and tip.

    The sines and cosines in one vectorised pass, then one pass from the tip to the base.
    Returns ``(roller_norm_without_row, y_gap, core_norm_without_row, tip_x, tip_y)``.
    """
    n = theta.size
    force = (fx * fx + fy * fy) ** 0.5
    prev_tau = 0.0
    # the roller problem's norm (RollerProblem.residual_norm): tail sums from the tip
    tail_r = 0.0
    tail_arm = 0.0
    tail_springs = 0.0
    worst = 0.0
    # the core's norm (Potential.residual_norm, rigid links, tip force F): imbalance = spring
    # torque minus the tail sum of the load moments, over k + |F| * tail of the arms
    tail_moment = 0.0
    worst_core = 0.0
    # the tip by Neumaier's compensated sums (the control value dx is read from it)
    tx, cx, ty, cy = 0.0, 0.0, 0.0, 0.0
    if not sincos(theta, s, c):
        for i in range(n):
            s[i] = math.sin(theta[i])
            c[i] = math.cos(theta[i])
    for i in range(n - 1, -1, -1):
        th = theta[i]
        si = s[i]
        ci = c[i]
        li = lengths[i]
        before = theta[i - 1] if i > 0 else 0.0
        spring = k[i] * (th - before - q0[i])
        ri = spring - prev_tau - li * (-si * fx + ci * fy)
        r[i] = ri
        prev_tau = spring
        tail_r += ri
        tail_arm += li
        tail_springs += abs(spring)
        angles = abs(th) + abs(q0[i]) + abs(before)
        scale = force * tail_arm + k[i] * angles + tail_springs
        imbalance = abs(tail_r)
        # the largest ratio imbalance / scale, divided only where it may grow
        if imbalance > worst * scale or imbalance != imbalance or scale != scale:
            if scale > 0.0:
                ratio = imbalance / scale
            elif imbalance > 0.0:
                ratio = math.inf
            else:
                ratio = 0.0
            if ratio > worst or ratio != ratio:
                worst = ratio
        tail_moment += li * (ci * fy - si * fx)
        core_imbalance = abs(spring - tail_moment)
        stiff = k[i] + force * tail_arm
        if core_imbalance > worst_core * stiff or core_imbalance != core_imbalance or stiff != stiff:
            if stiff > 0.0:
                core = core_imbalance / stiff
            elif core_imbalance != 0.0:
                core = math.inf
            else:
                core = 0.0
            if core > worst_core or core != core:
                worst_core = core
        a = li * ci
        t = tx + a
        if abs(tx) >= abs(a):
            cx += (tx - t) + a
        else:
            cx += (a - t) + tx
        tx = t
        b = li * si
        t = ty + b
        if abs(ty) >= abs(b):
            cy += (ty - t) + b
        else:
            cy += (b - t) + ty
        ty = t
    tip_y = ty + cy
    return worst, tip_y - y_line, worst_core, tx + cx, tip_y


@_njit
def ldl_factor_solve(d, e, shift, inv, mult, x, b, out):
    """``T - shift I = L D L^T`` and its solve of the columns ``[x, b^T]`` into ``out``, in two passes.

    ``x`` (n,) or None, ``b`` (m, n) rows; ``out`` (n, 1 + m) or (n, m); ``inv = 1 / D``,
    ``mult`` the unit lower factor's subdiagonal ``e / D[:-1]``.  The forward elimination rides
    on the factor's pass; the inputs are left as they were (for the pivoted fallback).  Returns
    ``(negative pivots, growth, ok)``: the pivots give the inertia (Sylvester: a Sturm count
    below ``shift``); ``growth = max_i (|D_i| + e_{i-1}^2 / |D_{i-1}|)``, the size of
    ``|L| |D| |L^T|``, says whether the solve is backward stable; ``ok`` is False at a zero or
    non-finite pivot, and ``out`` is then unset.
    """
    m, n = b.shape
    first = 0 if x is None else 1
    p_cols = first + m
    negative = 0
    growth = 0.0
    carry = 0.0
    for i in range(n):
        p = d[i] - shift - carry
        if p == 0.0 or p != p or abs(p) == math.inf:
            return negative, math.inf, False
        if p < 0.0:
            negative += 1
        g = abs(p) + abs(carry)
        if g > growth:
            growth = g
        q = 1.0 / p
        inv[i] = q
        if i > 0:
            mi = mult[i - 1]
            if x is not None:
                out[i, 0] = x[i] - mi * out[i - 1, 0]
            for j in range(m):
                out[i, first + j] = b[j, i] - mi * out[i - 1, first + j]
        else:
            if x is not None:
                out[0, 0] = x[0]
            for j in range(m):
                out[0, first + j] = b[j, 0]
        if i + 1 < n:
            mi = e[i] * q
            mult[i] = mi
            carry = mi * e[i]
    q = inv[n - 1]
    for j in range(p_cols):
        out[n - 1, j] *= q
    for i in range(n - 2, -1, -1):
        mi = mult[i]
        q = inv[i]
        for j in range(p_cols):
            out[i, j] = out[i, j] * q - mi * out[i + 1, j]
    return negative, growth, True


@_njit
def ldl_solve_vector(inv, mult, b):
    """Solve ``L D L^T x = b`` in place for ``b`` of shape ``(n,)``."""
    n = b.size
    for i in range(1, n):
        b[i] -= mult[i - 1] * b[i - 1]
    b[n - 1] *= inv[n - 1]
    for i in range(n - 2, -1, -1):
        b[i] = b[i] * inv[i] - mult[i] * b[i + 1]


@_njit
def roller_factor(s, c, lengths, k, fx, fy, f, d, inv, mult, jy, jx, jx_neg, border, y, sizes, products):
    """Hessian, its ``L D L^T`` and the solves of the tip columns (and of ``f``) in two passes.

    Fills ``d`` (diagonal; off-diagonal ``-k[1:]``), ``inv``, ``mult``, the tip columns
    ``jy = L c`` and ``jx = L s``, ``border = T^{-1} [jy, jx]`` (n, 2) and, unless ``f`` is
    None, ``y = T^{-1} f``, and ``jx_neg = -jx`` (the first tip row); with them the sizes of
    the tip columns, ``sizes = (max|jy|,
    max|jx|, jy.jy, jx.jx, jy.jx)``, and (where ``ok``) ``products = [jy; jx] border`` (2, 2):
    what the stability test and the loaded stiffness would otherwise read the links again for.
    Returns ``(negative pivots, growth, ok, hessian size, scale)``: ``max|d| + 2 max|e|`` and
    ``max(|d|, |e|)``; ``ok`` is False at a zero or non-finite pivot or a non-finite solve.
    """
    n = s.size
    big_y = 0.0
    big_x = 0.0
    syy = 0.0
    sxx = 0.0
    syx = 0.0
    big_d = 0.0
    big_e = 0.0
    negative = 0
    growth = 0.0
    carry = 0.0
    ok = True
    b0 = 0.0
    b1 = 0.0
    b2 = 0.0
    for i in range(n):
        li = lengths[i]
        ci = c[i]
        si = s[i]
        v = k[i] + li * (fx * ci + fy * si)
        if i + 1 < n:
            v += k[i + 1]
            if abs(k[i + 1]) > big_e:
                big_e = abs(k[i + 1])
        d[i] = v
        if abs(v) > big_d:
            big_d = abs(v)
        a0 = li * ci
        a1 = li * si
        jy[i] = a0
        jx[i] = a1
        jx_neg[i] = -a1
        if abs(a0) > big_y or a0 != a0:
            big_y = abs(a0)
        if abs(a1) > big_x or a1 != a1:
            big_x = abs(a1)
        syy += a0 * a0
        sxx += a1 * a1
        syx += a0 * a1
        if not ok:
            continue
        p = v - carry
        if p == 0.0 or p != p or abs(p) == math.inf:
            ok = False
            continue
        if p < 0.0:
            negative += 1
        g = abs(p) + abs(carry)
        if g > growth:
            growth = g
        q = 1.0 / p
        inv[i] = q
        if i > 0:
            m = mult[i - 1]
            b0 = a0 - m * b0
            b1 = a1 - m * b1
            if f is not None:
                b2 = f[i] - m * b2
        else:
            b0 = a0
            b1 = a1
            if f is not None:
                b2 = f[0]
        border[i, 0] = b0
        border[i, 1] = b1
        if f is not None:
            y[i] = b2
        if i + 1 < n:
            m = -k[i + 1] * q
            mult[i] = m
            carry = -m * k[i + 1]
    sizes[0] = big_y
    sizes[1] = big_x
    sizes[2] = syy
    sizes[3] = sxx
    sizes[4] = syx
    if ok:
        q = inv[n - 1]
        b0 = border[n - 1, 0] * q
        b1 = border[n - 1, 1] * q
        border[n - 1, 0] = b0
        border[n - 1, 1] = b1
        finite = abs(b0) + abs(b1)
        p00 = jy[n - 1] * b0
        p01 = jy[n - 1] * b1
        p10 = jx[n - 1] * b0
        p11 = jx[n - 1] * b1
        if f is not None:
            b2 = y[n - 1] * q
            y[n - 1] = b2
            finite += abs(b2)
        for i in range(n - 2, -1, -1):
            m = mult[i]
            q = inv[i]
            b0 = border[i, 0] * q - m * b0
            b1 = border[i, 1] * q - m * b1
            border[i, 0] = b0
            border[i, 1] = b1
            finite += abs(b0) + abs(b1)
            p00 += jy[i] * b0
            p01 += jy[i] * b1
            p10 += jx[i] * b0
            p11 += jx[i] * b1
            if f is not None:
                b2 = y[i] * q - m * b2
                y[i] = b2
                finite += abs(b2)
        ok = finite < math.inf  # False for an inf or a nan anywhere
        products[0, 0] = p00
        products[0, 1] = p01
        products[1, 0] = p10
        products[1, 1] = p11
    if not ok:
        growth = math.inf
    return negative, growth, ok, big_d + 2.0 * big_e, max(big_d, big_e)


@_njit
def rayleigh(d, e, b, gram_inv, start, behind, ratio, older, bend, x, tx):
    """Set ``x = start + ratio (start - behind) + bend (behind - older)`` (``behind`` None:
    ``start``; ``older`` None: without the last term; the eigenvector's extrapolation), project
    it on the null space of the rows ``b`` and normalise it, fill ``tx = T x``; return
    ``(mu, rn)``: the Rayleigh quotient ``x . T x`` and the norm of the projected residual
    ``P T x - mu x`` (``mu`` nan when the projection vanishes)."""
    m, n = b.shape
    coef = np.zeros(m)
    for i in range(n):
        if behind is None:
            v = start[i]
        elif older is None:
            v = start[i] + ratio * (start[i] - behind[i])
        else:
            v = start[i] + ratio * (start[i] - behind[i]) + bend * (behind[i] - older[i])
        x[i] = v
        for k in range(m):
            coef[k] += b[k, i] * v
    return _projected_rayleigh(d, e, b, gram_inv, x, tx, coef)


@_njit
def _projected_rayleigh(d, e, b, gram_inv, x, tx, coef):
    """:func:`rayleigh` once ``coef = b x`` is known."""
    m, n = b.shape
    coef = gram_inv @ coef
    norm2 = 0.0
    for i in range(n):
        v = x[i]
        for k in range(m):
            v -= b[k, i] * coef[k]
        x[i] = v
        norm2 += v * v
    norm = norm2**0.5
    if not (norm > 0.0) or norm == math.inf:
        return math.nan, math.nan
    inv = 1.0 / norm
    mu = 0.0
    btx = np.zeros(m)
    x[0] *= inv
    for i in range(n):  # normalised one entry ahead of its use
        if i + 1 < n:
            x[i + 1] *= inv
        v = d[i] * x[i]
        if i > 0:
            v += e[i - 1] * x[i - 1]
        if i + 1 < n:
            v += e[i] * x[i + 1]
        tx[i] = v
        mu += x[i] * v
        for k in range(m):
            btx[k] += b[k, i] * v
    coef = gram_inv @ btx
    rn2 = 0.0
    for i in range(n):
        v = tx[i] - mu * x[i]
        for k in range(m):
            v -= b[k, i] * coef[k]
        rn2 += v * v
    return mu, rn2**0.5


@_njit
def inverse_step(sol, b, gram_inv, d, e, x, tx):
    """One reduced inverse-iteration step and the :func:`rayleigh` quotient of its result.

    ``sol = (T - sigma I)^{-1} [x, b^T]``: ``S = b @ sol[:, 1:]`` (m x m) and
    ``x = sol[:, 0] - sol[:, 1:] @ S^{-1} (b @ sol[:, 0])``, then :func:`rayleigh` of ``x``
    (its ``b x`` summed while ``x`` is formed).  Returns ``(S, ok, mu, rn)``; ``ok`` False
    where ``S`` is singular (``x`` is then unchanged, ``mu`` and ``rn`` nan).
    """
    m, n = b.shape
    schur = np.zeros((m, m))
    by = np.zeros(m)
    for i in range(n):
        for k in range(m):
            bk = b[k, i]
            by[k] += bk * sol[i, 0]
            for j in range(m):
                schur[k, j] += bk * sol[i, 1 + j]
    if m == 1:
        if schur[0, 0] == 0.0 or schur[0, 0] != schur[0, 0]:
            return schur, False, math.nan, math.nan
        coef = np.array([by[0] / schur[0, 0]])
    else:
        det = schur[0, 0] * schur[1, 1] - schur[0, 1] * schur[1, 0]
        if det == 0.0 or det != det:
            return schur, False, math.nan, math.nan
        coef = np.array(
            [
                (schur[1, 1] * by[0] - schur[0, 1] * by[1]) / det,
                (schur[0, 0] * by[1] - schur[1, 0] * by[0]) / det,
            ]
        )
    bx = np.zeros(m)
    for i in range(n):
        v = sol[i, 0]
        for k in range(m):
            v -= sol[i, 1 + k] * coef[k]
        x[i] = v
        for k in range(m):
            bx[k] += b[k, i] * v
    mu, rn = _projected_rayleigh(d, e, b, gram_inv, x, tx, bx)
    return schur, True, mu, rn


@_njit
def corrector_combine(jy, row, row_scale, xc, y, corner, g, x):
    """The block elimination of ``[[T, C], [R, corner]] [x; z] = [f; g]`` for two border rows.

    ``C = [L c, L s]`` with ``xc = T^{-1} C`` (n, 2), ``R = [jy; row_scale row]``, ``y = T^{-1} f``:
    ``S = corner - R xc``, ``z = S^{-1} (g - R y)``, ``x = y - xc z`` (into ``x``).
    Returns ``(z0, z1, ok)``; ``ok`` False where ``S`` is singular or ``x`` not finite.
    """
    n = jy.size
    a00 = 0.0
    a01 = 0.0
    a10 = 0.0
    a11 = 0.0
    r0 = 0.0
    r1 = 0.0
    for i in range(n):
        u0 = xc[i, 0]
        u1 = xc[i, 1]
        a00 += jy[i] * u0
        a01 += jy[i] * u1
        a10 += row[i] * u0
        a11 += row[i] * u1
        r0 += jy[i] * y[i]
        r1 += row[i] * y[i]
    s00 = corner[0, 0] - a00
    s01 = corner[0, 1] - a01
    s10 = corner[1, 0] - row_scale * a10
    s11 = corner[1, 1] - row_scale * a11
    det = s00 * s11 - s01 * s10
    if det == 0.0 or det != det or abs(det) == math.inf:
        return 0.0, 0.0, False
    h0 = g[0] - r0
    h1 = g[1] - row_scale * r1
    z0 = (s11 * h0 - s01 * h1) / det
    z1 = (s00 * h1 - s10 * h0) / det
    if z0 != z0 or z1 != z1:
        return 0.0, 0.0, False
    size = 0.0
    for i in range(n):
        v = y[i] - xc[i, 0] * z0 - xc[i, 1] * z1
        x[i] = v
        size += abs(v)
    return z0, z1, size < math.inf  # False for an inf or a nan in x


@_njit
def corrector_update(theta, step, start, w, base, out):
    """``out = theta + step``; returns ``max |out - start|`` (the corrector's reach) and
    ``w . (out - base)`` (the plane's equation; 0 when ``w`` is None)."""
    n = theta.size
    reach = 0.0
    for i in range(n):
        v = theta[i] + step[i]
        out[i] = v
        a = abs(v - start[i])
        if a > reach or a != a:
            reach = a
    moved = 0.0
    if w is not None:
        a0, a1, a2, a3 = 0.0, 0.0, 0.0, 0.0
        m = n - n % 4
        for i in range(0, m, 4):
            a0 += w[i] * (out[i] - base[i])
            a1 += w[i + 1] * (out[i + 1] - base[i + 1])
            a2 += w[i + 2] * (out[i + 2] - base[i + 2])
            a3 += w[i + 3] * (out[i + 3] - base[i + 3])
        for i in range(m, n):
            a0 += w[i] * (out[i] - base[i])
        moved = (a0 + a1) + (a2 + a3)
    return reach, moved


@_njit
def lateral_runs(jy, jx, rel_tol, lateral, runs):
    """:func:`~stiffchain.model.shapes.half_wave_runs` of the joints' lateral deflection.

    The joints are the running sums of the link vectors ``(jy, jx)`` (the order of
    ``np.cumsum``), the deflection is taken normal to the chord, into ``lateral``
    (n - 1); the run lengths go into ``runs``, their number is returned.
    """
    n = jy.size
    sx = 0.0
    sy = 0.0
    for i in range(n):
        sx += jy[i]
        sy += jx[i]
    length = math.hypot(sx, sy)
    if length < 1e-12:
        sx, sy, length = 1.0, 0.0, 1.0
    n0 = -sy / length
    n1 = sx / length
    m = n - 1
    if m <= 0:
        return 0
    xs = 0.0
    ys = 0.0
    scale = 0.0
    for i in range(m):
        xs += jy[i]
        ys += jx[i]
        v = xs * n0 + ys * n1
        lateral[i] = v
        a = abs(v)
        if a > scale or a != a:
            scale = a
    if scale == 0.0:
        return 0
    tol = rel_tol * scale
    count = 0
    last = 0.0
    for i in range(m):
        v = lateral[i]
        if abs(v) > tol:
            sign = 1.0 if v > 0.0 else -1.0
            if count > 0 and sign == last:
                runs[count - 1] += 1
            else:
                runs[count] = 1
                count += 1
                last = sign
    if count == 0:  # nothing above the tolerance (a nan scale): one empty run, as numpy's
        runs[0] = 0
        return 1
    return count


@_njit
def bordered_residual(d, e, jy, jx, row, corner, f, g, x, z, rf):
    """The residual of ``[[T, C], [R, corner]] [x; z] = [f; g]``, ``C = [jy, jx]``, ``R = [jy; row]``.

    Fills ``rf = f - T x - C z`` (``f`` None: zero) and returns ``(max|rf|, rg0, rg1,
    max|x|, max|C|, max|f|)`` with ``rg = g - R x - corner z``; the maxima are nan where an
    entry is.
    """
    n = d.size
    z0 = z[0]
    z1 = z[1]
    rf_max = 0.0
    x_max = 0.0
    c_max = 0.0
    f_max = 0.0
    r0 = 0.0
    r1 = 0.0
    for i in range(n):
        xi = x[i]
        v = d[i] * xi
        if i > 0:
            v += e[i - 1] * x[i - 1]
        if i + 1 < n:
            v += e[i] * x[i + 1]
        fi = 0.0 if f is None else f[i]
        a = jy[i]
        b = jx[i]
        res = (fi - v) - (a * z0 + b * z1)
        rf[i] = res
        r0 += a * xi
        r1 += row[i] * xi
        m = abs(res)
        if m > rf_max or m != m:
            rf_max = m
        m = abs(xi)
        if m > x_max or m != m:
            x_max = m
        m = max(abs(a), abs(b))
        if m > c_max or m != m:
            c_max = m
        m = abs(fi)
        if m > f_max or m != m:
            f_max = m
    rg0 = g[0] - r0 - (corner[0, 0] * z0 + corner[0, 1] * z1)
    rg1 = g[1] - r1 - (corner[1, 0] * z0 + corner[1, 1] * z1)
    return rf_max, rg0, rg1, x_max, c_max, f_max


@_njit
def tangent_solve(d, e, jy, jx, border, w, previous, jy_border, scale, c_size, tol, t):
    """The unit tangent ``t`` (n + 2) of a roller point from its factor, in three passes.

    The bordered system ``[[T, C], [jy, 0, 0], [w p]] t = [0, 0, 1]`` (``C = [jy, jx]``, the
    last row the metric product with the previous tangent ``p``) by block elimination with
    ``border = T^{-1} C`` and ``jy_border = jy . border`` (2,), its residual relative to the
    sizes as :meth:`FastRoller.bordered` measures it (``scale = |T|``, ``c_size = |C|``), then
    ``t`` scaled to unit length in the metric ``w`` and oriented along ``p``.  Returns that
    relative residual; ``t`` is set only where it is at most ``tol`` (else the caller refines).
    """
    n = d.size
    a10 = 0.0
    a11 = 0.0
    for i in range(n):
        ri = w[i] * previous[i]
        a10 += ri * border[i, 0]
        a11 += ri * border[i, 1]
    w_nu = w[n] * previous[n]
    w_lam = w[n + 1] * previous[n + 1]
    s00 = -jy_border[0]
    s01 = -jy_border[1]
    s10 = w_nu - a10
    s11 = w_lam - a11
    det = s00 * s11 - s01 * s10
    if det == 0.0 or det != det or abs(det) == math.inf:
        return math.inf
    z0 = -s01 / det  # the second column of the Schur complement's inverse
    z1 = s00 / det
    if abs(z0) + abs(z1) == math.inf or z0 != z0 or z1 != z1:
        return math.inf
    x_prev = 0.0
    x_now = -(border[0, 0] * z0 + border[0, 1] * z1)
    rf_max = 0.0
    x_max = 0.0
    r0 = 0.0
    r1 = 0.0
    norm2 = 0.0
    along = 0.0
    for i in range(n):
        x_next = -(border[i + 1, 0] * z0 + border[i + 1, 1] * z1) if i + 1 < n else 0.0
        t[i] = x_now
        v = d[i] * x_now
        if i > 0:
            v += e[i - 1] * x_prev
        if i + 1 < n:
            v += e[i] * x_next
        res = -v - (jy[i] * z0 + jx[i] * z1)
        m = abs(res)
        if m > rf_max or m != m:
            rf_max = m
        m = abs(x_now)
        if m > x_max or m != m:
            x_max = m
        wp = w[i] * previous[i]
        r0 += jy[i] * x_now
        r1 += wp * x_now
        norm2 += w[i] * x_now * x_now
        along += wp * x_now
        x_prev = x_now
        x_now = x_next
    rg0 = -r0
    rg1 = 1.0 - r1 - (w_nu * z0 + w_lam * z1)
    worst = max(rf_max, abs(rg0), abs(rg1))
    err = worst / (scale * x_max + c_size * (x_max + max(abs(z0), abs(z1))) + 1.0 + 1e-300)
    if not err <= tol:
        return err if err == err else math.inf
    t[n] = z0
    t[n + 1] = z1
    norm2 += w[n] * z0 * z0 + w[n + 1] * z1 * z1
    along += w_nu * z0 + w_lam * z1
    factor = 1.0 / norm2**0.5
    if along < 0.0:
        factor = -factor
    for i in range(n + 2):
        t[i] *= factor
    return err


@_njit
def weighted_dot(w, a, b):
    """``sum(w * a * b)`` (the tracer's metric), in four interleaved partial sums (vectorised)."""
    n = a.size
    a0, a1, a2, a3 = 0.0, 0.0, 0.0, 0.0
    m = n - n % 4
    for i in range(0, m, 4):
        a0 += w[i] * a[i] * b[i]
        a1 += w[i + 1] * a[i + 1] * b[i + 1]
        a2 += w[i + 2] * a[i + 2] * b[i + 2]
        a3 += w[i + 3] * a[i + 3] * b[i + 3]
    for i in range(m, n):
        a0 += w[i] * a[i] * b[i]
    return (a0 + a1) + (a2 + a3)


@_njit
def weighted_distance(w, ua, lam_a, ub, lam_b):
    """``sqrt(sum(w * d * d))`` with ``d = [ua - ub, lam_a - lam_b]``: the tracer's metric distance
    of two points ``(u, lam)`` without the difference vector (four partial sums, vectorised)."""
    n = ua.size
    a0, a1, a2, a3 = 0.0, 0.0, 0.0, 0.0
    m = n - n % 4
    for i in range(0, m, 4):
        d0 = ua[i] - ub[i]
        d1 = ua[i + 1] - ub[i + 1]
        d2 = ua[i + 2] - ub[i + 2]
        d3 = ua[i + 3] - ub[i + 3]
        a0 += w[i] * d0 * d0
        a1 += w[i + 1] * d1 * d1
        a2 += w[i + 2] * d2 * d2
        a3 += w[i + 3] * d3 * d3
    for i in range(m, n):
        d0 = ua[i] - ub[i]
        a0 += w[i] * d0 * d0
    dl = lam_a - lam_b
    return ((a0 + a1) + (a2 + a3) + w[n] * dl * dl) ** 0.5


@_njit
def dot_prefix(a, b):
    """``a . b[:a.size]``, in four interleaved partial sums (vectorised)."""
    n = a.size
    a0, a1, a2, a3 = 0.0, 0.0, 0.0, 0.0
    m = n - n % 4
    for i in range(0, m, 4):
        a0 += a[i] * b[i]
        a1 += a[i + 1] * b[i + 1]
        a2 += a[i + 2] * b[i + 2]
        a3 += a[i + 3] * b[i + 3]
    for i in range(m, n):
        a0 += a[i] * b[i]
    return (a0 + a1) + (a2 + a3)


KERNELS = {
    "weighted_dot": weighted_dot,
    "dot_prefix": dot_prefix,
    "weighted_distance": weighted_distance,
    "tangent_solve": tangent_solve,
    "roller_state": roller_state,
    "sincos": sincos,
    "roller_factor": roller_factor,
    "ldl_factor_solve": ldl_factor_solve,
    "ldl_solve_vector": ldl_solve_vector,
    "bordered_residual": bordered_residual,
    "lateral_runs": lateral_runs,
    "corrector_combine": corrector_combine,
    "corrector_update": corrector_update,
    "rayleigh": rayleigh,
    "inverse_step": inverse_step,
}
