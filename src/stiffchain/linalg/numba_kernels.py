"""The numba kernels behind :mod:`stiffchain.linalg.compiled` (imported only through its ``load``).

Module-level functions so that numba's on-disk cache finds them again in a later process;
see :mod:`stiffchain.linalg.compiled` for what each does and why.
"""
# mypy: ignore-errors

from __future__ import annotations

import numba
import numpy as np

_jit = numba.njit(cache=True, nogil=True)


@_jit
def apply(z, scale, lengths, inv_sqrt_k, normal, passive, weights, out, defer_projection):
    """``out = H (scale z)`` (FlexibilityOperator.matvec) in two or three passes, no temporaries.

    ``normal`` empty and ``passive < 0``: free tip; ``normal`` given: roller, projected;
    ``passive >= 0``: roller with that joint solved from the constraint (``weights``), so
    that ``z`` and ``out`` have one entry fewer than ``lengths``.  Returns
    ``(c . out, out . z, c . z)`` (``c`` the projection's normal, zeros without one), with
    ``out`` before its last projection ``out -= c (c . out)``; ``defer_projection`` leaves that
    projection to the caller, who folds it into a pass of its own.
    """
    n = lengths.size
    dim = z.size
    projected = normal.size > 0
    dot_c = 0.0
    dot_z = 0.0
    shift = 0.0
    if passive < 0:
        if projected:
            for i in range(dim):
                shift += normal[i] * z[i]
        # forward: q = R z, theta = C q; out holds L theta for now
        theta = 0.0
        for i in range(n):
            zi = z[i] - normal[i] * shift if projected else z[i]
            theta += inv_sqrt_k[i] * (scale * zi)
            out[i] = lengths[i] * theta
        # backward: C^T M theta scaled by K^{-1/2}
        acc = 0.0
        for i in range(n - 1, -1, -1):
            acc += out[i]
            o = inv_sqrt_k[i] * acc
            out[i] = o
            dot_z += o * z[i]
            if projected:
                dot_c += normal[i] * o
        if projected and not defer_projection:
            for i in range(n):
                out[i] -= normal[i] * dot_c
        return dot_c, dot_z, shift
    # passive joint p: q_p = -w . q_rest; link j of the chain sits in out[j] (j < p) or
    # out[j - 1] (j > p); the passive link's entries are kept in scalars
    p = passive
    qp = 0.0
    for i in range(dim):
        qp -= weights[i] * inv_sqrt_k[i] * (scale * z[i])
    theta = 0.0
    at_p = 0.0
    for j in range(n):
        if j == p:
            theta += qp
            at_p = lengths[j] * theta
        else:
            i = j if j < p else j - 1
            theta += inv_sqrt_k[i] * (scale * z[i])
            out[i] = lengths[j] * theta
    acc = 0.0
    for j in range(n - 1, -1, -1):
        if j == p:
            acc += at_p
            at_p = acc
        else:
            i = j if j < p else j - 1
            acc += out[i]
            out[i] = acc
    for i in range(dim):
        o = inv_sqrt_k[i] * (out[i] - weights[i] * at_p)
        out[i] = o
        dot_z += o * z[i]
    return dot_c, dot_z, shift


@_jit
def flexibility_product(z, lengths, inv_sqrt_k, normal, passive, weights, out):
    """``out = H z``; returns ``z . out``."""
    apply(z, 1.0, lengths, inv_sqrt_k, normal, passive, weights, out, False)
    alpha = 0.0
    for i in range(z.size):
        alpha += out[i] * z[i]
    return alpha


@_jit
def lanczos_iteration(
    v_raw, v_norm, prev_raw, prev_norm, beta_prev, lengths, inv_sqrt_k, normal, passive, weights, w, out
):
    """One Lanczos step on unnormalised rows: ``v = v_raw / v_norm``, ``v_prev = prev_raw / prev_norm``.

    ``alpha = v . H v`` and ``out = H v - alpha v - beta_prev v_prev``, the next row, left
    unnormalised: its norm, returned with ``alpha``, scales it in the next step.  The
    product's last projection and ``alpha`` ride on the product's own passes, so a step
    is four passes over the links (three for a free tip).
    """
    dim = v_raw.size
    inv_v = 1.0 / v_norm
    dot_c, dot_v, shift = apply(v_raw, inv_v, lengths, inv_sqrt_k, normal, passive, weights, w, True)
    projected = normal.size > 0
    # H v = w - c dot_c (projected), so v . H v = (w . v_raw - dot_c c . v_raw) / |v_raw|
    alpha = (dot_v - dot_c * shift) * inv_v
    step = alpha * inv_v
    scale_prev = beta_prev / prev_norm
    norm2 = 0.0
    for i in range(dim):
        r = w[i] - step * v_raw[i] - scale_prev * prev_raw[i]
        if projected:
            r -= normal[i] * dot_c
        out[i] = r
        norm2 += r * r
    return alpha, norm2**0.5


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
