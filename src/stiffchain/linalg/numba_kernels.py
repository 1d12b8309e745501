"""The numba kernels behind :mod:`stiffchain.linalg.compiled` (imported only through its ``load``).

Module-level functions so that numba's on-disk cache finds them again in a later process;
see :mod:`stiffchain.linalg.compiled` for what each does and why.
"""
# mypy: ignore-errors

from __future__ import annotations

import numba
import numpy as np

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")


@_jit
def _constraint(i, inv_sqrt_k, normal, passive, weights):
    """Entry ``i`` of the constraint row ``d`` whose product ``d . z`` a vector carries (see ``apply``)."""
    if passive >= 0:
        return weights[i] * inv_sqrt_k[i]
    if normal.size > 0:
        return normal[i]
    return 0.0


@_jit
def carried(z, inv_sqrt_k, normal, passive, weights):
    """``d . z``, the number that travels with a vector ``z`` (see ``apply``); 0 for a free tip."""
    total = 0.0
    if passive < 0 and normal.size == 0:
        return total
    for i in range(z.size):
        total += _constraint(i, inv_sqrt_k, normal, passive, weights) * z[i]
    return total


@_jit
def apply(z, scale, carry, lengths, inv_sqrt_k, normal, passive, weights, out, defer):
    """``out = H (scale z)`` (FlexibilityOperator.matvec) in two or three passes, no temporaries.

    ``normal`` empty and ``passive < 0``: free tip; ``normal`` given: roller, projected;
    ``passive >= 0``: roller with that joint solved from the constraint (``weights``), so
    that ``z`` and ``out`` have one entry fewer than ``lengths``.  ``carry = d . z`` is the
    constraint's row applied to ``z`` (``d = c``, the projection's normal, or ``d = w K^{-1/2}``,
    whose product gives the passive joint's angle; :func:`carried`): the caller has it from the
    pass that wrote ``z``, which spares a pass here.  Returns ``(c . out, v . H v, a_p)`` for
    ``v = scale z`` (``v . H v = sum L theta^2`` over the links, summed on the forward pass).

    ``defer`` leaves the last step to the caller, who folds it into a pass of its own: with a
    normal, ``out`` is ``H z`` before its projection ``out -= c (c . out)``; with a passive
    joint, ``out`` holds the suffix sums ``a`` and ``H z = K^{-1/2} (a - w a_p)``.
    """
    n = lengths.size
    dim = z.size
    projected = normal.size > 0
    dot_c = 0.0
    quad = 0.0  # (scale z) . H (scale z) = sum L theta^2, positive terms, on the forward pass
    if passive < 0:
        shift = carry if projected else 0.0
        # forward: q = R z, theta = C q; out holds L theta for now
        theta = 0.0
        if projected:
            for i in range(n):
                theta += inv_sqrt_k[i] * (scale * (z[i] - normal[i] * shift))
                weighted = lengths[i] * theta
                out[i] = weighted
                quad += weighted * theta
        else:
            for i in range(n):
                theta += inv_sqrt_k[i] * (scale * z[i])
                weighted = lengths[i] * theta
                out[i] = weighted
                quad += weighted * theta
        # backward: C^T M theta scaled by K^{-1/2}
        acc = 0.0
        if projected:
            for i in range(n - 1, -1, -1):
                acc += out[i]
                o = inv_sqrt_k[i] * acc
                out[i] = o
                dot_c += normal[i] * o
            if not defer:
                for i in range(n):
                    out[i] -= normal[i] * dot_c
        else:
            for i in range(n - 1, -1, -1):
                acc += out[i]
                out[i] = inv_sqrt_k[i] * acc
        return dot_c, quad, 0.0
    # passive joint p: q_p = -w . q_rest; link j of the chain sits in out[j] (j < p) or
    # out[j - 1] (j > p); the passive link's entries are kept in scalars
    p = passive
    theta = 0.0
    for i in range(p):
        theta += inv_sqrt_k[i] * (scale * z[i])
        weighted = lengths[i] * theta
        out[i] = weighted
        quad += weighted * theta
    theta -= scale * carry
    at_p = lengths[p] * theta
    quad += at_p * theta
    for i in range(p, dim):
        theta += inv_sqrt_k[i] * (scale * z[i])
        weighted = lengths[i + 1] * theta
        out[i] = weighted
        quad += weighted * theta
    acc = 0.0
    for i in range(dim - 1, p - 1, -1):
        acc += out[i]
        out[i] = acc
    acc += at_p
    at_p = acc
    for i in range(p - 1, -1, -1):
        acc += out[i]
        out[i] = acc
    if not defer:
        for i in range(dim):
            out[i] = inv_sqrt_k[i] * (out[i] - weights[i] * at_p)
    return dot_c, quad, at_p


@_jit
def flexibility_product(z, lengths, inv_sqrt_k, normal, passive, weights, out):
    """``out = H z``; returns ``z . out``."""
    carry = carried(z, inv_sqrt_k, normal, passive, weights)
    apply(z, 1.0, carry, lengths, inv_sqrt_k, normal, passive, weights, out, False)
    alpha = 0.0
    for i in range(z.size):
        alpha += out[i] * z[i]
    return alpha


@_jit
def lanczos_iteration(
    v_raw,
    v_norm,
    v_carry,
    prev_raw,
    prev_norm,
    beta_prev,
    lengths,
    inv_sqrt_k,
    normal,
    passive,
    weights,
    w,
    out,
):
    """One Lanczos step on unnormalised rows: ``v = v_raw / v_norm``, ``v_prev = prev_raw / prev_norm``.

    ``alpha = v . H v`` and ``out = H v - alpha v - beta_prev v_prev``, the next row, left
    unnormalised: its norm, returned with ``alpha``, scales it in the next step, and its
    ``d . out`` (``v_carry`` is ``d . v_raw``, see ``apply``) is returned for the next step
    too.  The product's last step, ``alpha`` and the next carry ride on the product's own
    passes, so a step is three passes over the links.
    """
    dim = v_raw.size
    inv_v = 1.0 / v_norm
    dot_c, alpha, at_p = apply(v_raw, inv_v, v_carry, lengths, inv_sqrt_k, normal, passive, weights, w, True)
    projected = normal.size > 0
    step = alpha * inv_v
    scale_prev = beta_prev / prev_norm
    norm2 = 0.0
    carry = 0.0
    if passive >= 0:
        for i in range(dim):
            r = inv_sqrt_k[i] * (w[i] - weights[i] * at_p) - step * v_raw[i] - scale_prev * prev_raw[i]
            out[i] = r
            norm2 += r * r
            carry += weights[i] * inv_sqrt_k[i] * r
    elif projected:
        for i in range(dim):
            r = w[i] - step * v_raw[i] - scale_prev * prev_raw[i] - normal[i] * dot_c
            out[i] = r
            norm2 += r * r
            carry += normal[i] * r
    else:
        for i in range(dim):
            r = w[i] - step * v_raw[i] - scale_prev * prev_raw[i]
            out[i] = r
            norm2 += r * r
    return alpha, np.sqrt(norm2), carry


@_jit
def lanczos_start(row, guess, inv_sqrt_k, normal, passive, weights):
    """The first Lanczos row from uniform numbers in ``row``: ``r = row - 1/2``, then
    ``r / |r| + guess / |guess|`` (``r`` alone for an empty ``guess``), left unnormalised.

    Returns its norm and its carry ``d . row`` (see ``apply``).
    """
    dim = row.size
    r2 = 0.0
    for i in range(dim):
        r = row[i] - 0.5
        row[i] = r
        r2 += r * r
    g2 = 0.0
    for i in range(guess.size):
        g2 += guess[i] * guess[i]
    a = 1.0 / np.sqrt(r2)
    b = 1.0 / np.sqrt(g2) if g2 > 0.0 else 0.0
    norm2 = 0.0
    carry = 0.0
    for i in range(dim):
        x = a * row[i]
        if b != 0.0:
            x += b * guess[i]
        row[i] = x
        norm2 += x * x
        carry += _constraint(i, inv_sqrt_k, normal, passive, weights) * x
    return np.sqrt(norm2), carry


@_jit
def ritz_check(x, carry, value, lengths, inv_sqrt_k, normal, passive, weights, work):
    """Normalise the Ritz vector ``x`` in place; return its residual ``||H x - value x|| / |value|``.

    ``carry`` is ``d . x`` (see ``apply``), known from the basis rows' own, so that the
    product needs no pass of its own for it: three passes (forward with ``||x||``, backward,
    the residual with the normalisation); ``work`` is scratch.
    """
    dim = x.size
    projected = normal.size > 0
    norm2 = 0.0
    theta = 0.0
    at_p = 0.0
    # forward: work = L theta (per link, the passive one aside)
    if passive >= 0:
        for i in range(passive):
            norm2 += x[i] * x[i]
            theta += inv_sqrt_k[i] * x[i]
            work[i] = lengths[i] * theta
        theta -= carry  # the passive link, just before the reduced coordinate p
        at_p = lengths[passive] * theta
        for i in range(passive, dim):
            norm2 += x[i] * x[i]
            theta += inv_sqrt_k[i] * x[i]
            work[i] = lengths[i + 1] * theta
    elif projected:
        for i in range(dim):
            norm2 += x[i] * x[i]
            theta += inv_sqrt_k[i] * (x[i] - normal[i] * carry)
            work[i] = lengths[i] * theta
    else:
        for i in range(dim):
            norm2 += x[i] * x[i]
            theta += inv_sqrt_k[i] * x[i]
            work[i] = lengths[i] * theta
    acc = 0.0
    dot_c = 0.0
    if passive >= 0:
        for i in range(dim - 1, passive - 1, -1):
            acc += work[i]
            work[i] = acc
        acc += at_p
        at_p = acc
        for i in range(passive - 1, -1, -1):
            acc += work[i]
            work[i] = acc
    else:
        for i in range(dim - 1, -1, -1):
            acc += work[i]
            o = inv_sqrt_k[i] * acc
            work[i] = o
            if projected:
                dot_c += normal[i] * o
    size = np.sqrt(norm2)
    residual2 = 0.0
    if passive >= 0:
        for i in range(dim):
            r = inv_sqrt_k[i] * (work[i] - weights[i] * at_p) - value * x[i]
            residual2 += r * r
    elif projected:
        for i in range(dim):
            r = work[i] - normal[i] * dot_c - value * x[i]
            residual2 += r * r
    else:
        for i in range(dim):
            r = work[i] - value * x[i]
            residual2 += r * r
    if size > 0.0:
        for i in range(dim):
            x[i] = x[i] / size
    tiny = 2.2250738585072014e-308
    return np.sqrt(residual2) / max(size * abs(value), tiny)


@_jit
def _inverse_sqrt(k, unit, out, start, stop, offset):
    """``out[i - offset] = 1 / sqrt(k[i] / unit)`` for ``start <= i < stop`` (one vector loop)."""
    if unit != 1.0:
        for i in range(start, stop):
            out[i - offset] = 1.0 / np.sqrt(k[i] / unit)
    else:
        for i in range(start, stop):
            out[i - offset] = 1.0 / np.sqrt(k[i])


@_jit
def passive_joint(k):
    """Index of the first zero stiffness, -1 without one."""
    for j in range(k.size):
        if k[j] == 0.0:
            return j
    return -1


@_jit
def operator_arrays(
    lengths, k, length_unit, stiffness_unit, roller, passive, scaled, inv_sqrt_k, weights, normal, guess
):
    """The arrays of ``linalg.flexibility.operator_of`` in the units given, into the arrays given.

    Writes ``scaled = lengths / length_unit`` (unless ``scaled`` is empty: a unit of 1),
    ``inv_sqrt_k = K^{-1/2}`` (without the ``passive`` joint, when it is >= 0), ``weights``
    (passive joint only), ``normal`` (projected roller only, else empty) and ``guess``,
    ``K^{-1/2}`` times a smooth bending-moment shape (a Lanczos start).  The caller allocates
    them: numpy's allocations of large arrays fault their pages in faster than numba's.
    """
    n = lengths.size
    dim = inv_sqrt_k.size
    if scaled.size:
        for j in range(n):
            scaled[j] = lengths[j] / length_unit
    else:
        scaled = lengths
    if passive >= 0:
        _inverse_sqrt(k, stiffness_unit, inv_sqrt_k, 0, passive, 0)
        _inverse_sqrt(k, stiffness_unit, inv_sqrt_k, passive + 1, n, 1)
    else:
        _inverse_sqrt(k, stiffness_unit, inv_sqrt_k, 0, n, 0)
    # suffix sums s0 of the scaled lengths, held in guess until the last pass
    acc = 0.0
    at_p = 0.0
    for j in range(n - 1, passive, -1):
        acc += scaled[j]
        guess[j - 1 if passive >= 0 else j] = acc
    if passive >= 0:
        acc += scaled[passive]
        at_p = acc
        for j in range(passive - 1, -1, -1):
            acc += scaled[j]
            guess[j] = acc
    reach = acc if roller else 2.0 * acc  # moment ~ s0 (S - s0) pinned, s0 (2 S - s0) free
    if passive >= 0:
        for i in range(dim):
            weights[i] = guess[i] / at_p
    elif normal.size:
        norm2 = 0.0
        for i in range(n):
            c = inv_sqrt_k[i] * guess[i]
            normal[i] = c
            norm2 += c * c
        size = np.sqrt(norm2)
        for i in range(n):
            normal[i] = normal[i] / size
    for i in range(dim):
        guess[i] = inv_sqrt_k[i] * (guess[i] * (reach - guess[i]))


@_jit
def suffix_sums(values):
    """``out[i] = sum_{j >= i} values[j]`` (linalg.flexibility.suffix_sums, the same order)."""
    out = np.empty_like(values)
    acc = 0.0
    for i in range(values.size - 1, -1, -1):
        acc += values[i]
        out[i] = acc
    return out


@_jit
def half_wave_runs(lateral, rel_tol):
    """Lengths of the runs of one sign (model.shapes.half_wave_runs, the same rule)."""
    scale = 0.0
    for y in lateral:
        scale = max(scale, abs(y))
    runs = []
    if scale == 0.0:
        return np.array(runs, dtype=np.int64)
    limit = rel_tol * scale
    sign = 0.0
    count = 0
    for y in lateral:
        if abs(y) <= limit:
            continue
        s = 1.0 if y > 0 else -1.0
        if s != sign and count:
            runs.append(count)
            count = 0
        sign = s
        count += 1
    if count:
        runs.append(count)
    return np.array(runs, dtype=np.int64)


@_jit
def mode_sums(q, lengths, k, force, roller, s0, lateral):
    """Normalise the mode ``q`` in place (unit norm, first clear entry positive), then the sums
    of :func:`stiffchain.critical.modes._describe_modes`.

    Returns ``(m_theta, k_qq, s0_kq, s0_s0, s0_tail, w_theta2, w_theta3)`` and writes the
    lateral deflection ``cumsum(L theta)`` into ``lateral`` (n entries).
    """
    n = q.size
    norm2 = 0.0
    top = 0.0
    for i in range(n):
        norm2 += q[i] * q[i]
        top = max(top, abs(q[i]))
    if not norm2 > 0.0:
        for i in range(n):
            q[i] = 0.0
    else:
        first = 0
        for i in range(n):
            if abs(q[i]) > 1e-8 * top:
                first = i
                break
        factor = 1.0 / norm2**0.5
        if q[first] < 0:
            factor = -factor
        for i in range(n):
            q[i] *= factor
    theta = 0.0
    y = 0.0
    m_theta = 0.0
    k_qq = 0.0
    w_theta2 = 0.0
    w_theta3 = 0.0
    s0_kq = 0.0
    s0_s0 = 0.0
    s0_tail = 0.0
    prefix = 0.0
    for i in range(n):
        theta += q[i]
        weighted = lengths[i] * theta
        y += weighted
        lateral[i] = y
        m_theta += weighted * theta
        k_qq += k[i] * q[i] * q[i]
        w_theta2 += weighted * theta * theta
        w_theta3 += weighted * theta * theta * theta
        if roller:
            s0_kq += s0[i] * k[i] * q[i]
            s0_s0 += s0[i] * s0[i]
            # sum_i s0_i sum_{j >= i} L_j theta_j = sum_j L_j theta_j sum_{i <= j} s0_i
            prefix += s0[i]
            s0_tail += weighted * prefix
    return m_theta, k_qq, s0_kq, s0_s0, s0_tail, w_theta2, w_theta3
