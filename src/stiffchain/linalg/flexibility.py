"""The linearised buckling problem of a straight chain in its well-conditioned form.

In joint angles ``q`` the straight chain's buckling problem (eq. 29-30 of the paper) is

.. math::  K q = P\\, C^T M C\\, q + f_y S_0, \\qquad S_0^T q = 0 \\ (\\text{roller only}),

with ``K = diag(k)``, ``M = diag(L)``, ``C`` the lower-triangular matrix of ones
(``theta = C q``) and ``S_0 = C^T L``.  ``C^T M C`` is the paper's ``-S_1``.  This
module writes it as a symmetric *flexibility* operator ``H = R^T C^T M C R`` on reduced
coordinates ``z`` (``q = R z``) whose eigenvalues are ``1 / P``:

* free tip: ``R = K^{-1/2}``;
* roller, one passive joint ``p``: the constraint is solved for ``q_p`` and the other
  angles are scaled by ``K^{-1/2}``;
* roller, no passive joint: ``R = K^{-1/2} (I - c c^T)`` with ``c`` the unit normal of
  the constraint in scaled coordinates.

Why this form: the stiffness form ``D^T K D`` has entries of order ``k / L``, which grow
like ``n^2`` for a chain that approximates a column, while the buckling loads stay of
order one, so any method that works on it loses ``n^2`` times machine precision.  The
flexibility operator's *largest* eigenvalues are the ones wanted, and a Lanczos
iteration finds those with relative accuracy near machine precision.  Applying ``H``
costs two cumulative sums, O(n).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stiffchain.linalg import compiled
from stiffchain.linalg.lanczos import FusedSteps, inner, norm
from stiffchain.model.chain import Chain

__all__ = [
    "FlexibilityOperator",
    "FoldedRollerOperator",
    "dense_flexibility",
    "flexibility_operator",
    "folded_roller_flexibility",
    "folded_roller_operator",
    "operator_of",
    "suffix_sums",
]

FloatArray = NDArray[np.float64]


def suffix_sums(values: FloatArray) -> FloatArray:
    """``out[i] = sum_{j >= i} values[j]`` along axis 0 (``C^T`` applied to ``values``)."""
    return values[::-1].cumsum(axis=0)[::-1]  # the method: np.cumsum's wrapper costs more at n = 10


@dataclass(frozen=True, eq=False)
class FlexibilityOperator:
    """``H = R^T C^T M C R`` and the maps ``R`` (reduced -> joint angles) and ``R^T``.

    Every method accepts a vector ``(dim,)`` or a block of columns ``(dim, m)``.
    """

    link_lengths: FloatArray
    inv_sqrt_k: FloatArray  # (dim,) K^{-1/2} on the reduced coordinates
    passive: int | None  # index of the joint solved from the constraint, if any
    weights: FloatArray | None  # S0 of the other joints / S0[passive]
    normal: FloatArray | None  # unit normal of the constraint in z, no-passive roller case
    guess: FloatArray | None = None  # a smooth Lanczos start (see start_guess), when built with the arrays

    @property
    def dim(self) -> int:
        """Number of reduced coordinates."""
        return int(self.inv_sqrt_k.size)

    def _scale(self, x: FloatArray) -> FloatArray:
        return x * (self.inv_sqrt_k if x.ndim == 1 else self.inv_sqrt_k[:, None])

    def _project(self, z: FloatArray) -> FloatArray:
        if self.normal is None:
            return z
        c = self.normal
        return z - c * inner(c, z) if z.ndim == 1 else z - np.outer(c, c @ z)

    def start_guess(self) -> FloatArray:
        """A vector near the top eigenvector: ``K^{-1/2}`` times a bending-moment hump along the chain.

        The moment of a pinned-pinned column's first mode is near ``s0 (S - s0)``, a cantilever's
        near ``s0 (2 S - s0)`` (``s0`` the length from a joint to the tip, ``S`` the whole), and
        ``z = K^{1/2} q = K^{-1/2} M``; a Lanczos start with it converges a step sooner.
        """
        if self.guess is not None:
            return self.guess
        s0 = suffix_sums(self.link_lengths)
        reach = s0[0] if self.normal is not None or self.passive is not None else 2.0 * s0[0]
        moment: FloatArray = s0 * (reach - s0)
        if self.passive is not None:
            moment = _without(moment, self.passive)
        guess: FloatArray = moment * self.inv_sqrt_k
        return guess

    def to_joint_angles(self, z: FloatArray) -> FloatArray:
        """``q = R z``."""
        if self.passive is None:
            return self._scale(self._project(z))
        assert self.weights is not None
        p, s, w = self.passive, self.inv_sqrt_k, self.weights
        if z.ndim == 2:
            s = s[:, None]
        q = np.empty((z.shape[0] + 1, *z.shape[1:]))  # filled by slices: no np.insert, no temporaries
        vector = z.ndim == 1
        before: float | FloatArray = 0.0  # (a passive base joint, the usual case: no empty slices)
        if p:
            np.multiply(z[:p], s[:p], out=q[:p])
            before = inner(w[:p], q[:p]) if vector else w[:p] @ q[:p]
        np.multiply(z[p:], s[p:], out=q[p + 1 :])
        q[p] = -(before + (inner(w[p:], q[p + 1 :]) if vector else w[p:] @ q[p + 1 :]))
        return q

    def from_joint_angles_transposed(self, q: FloatArray) -> FloatArray:
        """``R^T q``."""
        if self.passive is not None:
            assert self.weights is not None
            p = self.passive
            rest: FloatArray = np.outer(self.weights, -q[p]).reshape(q.shape[0] - 1, *q.shape[1:])
            rest[:p] += q[:p]
            rest[p:] += q[p + 1 :]
            rest *= self.inv_sqrt_k if rest.ndim == 1 else self.inv_sqrt_k[:, None]
            return rest
        return self._project(self._scale(q))

    def from_joint_angles(self, q: FloatArray) -> FloatArray:
        """``z`` with ``R z = q``, for joint angles ``q`` that meet the tip constraint."""
        if self.passive is not None:
            q = _without(q, self.passive)
        return self._project(q / (self.inv_sqrt_k if q.ndim == 1 else self.inv_sqrt_k[:, None]))

    def matvec(self, z: FloatArray) -> FloatArray:
        """``H z`` in O(n)."""
        if z.ndim == 1 and self.passive is None:
            return self._vector_matvec(z)
        work = self.to_joint_angles(z)  # a fresh array: the sums below run in place in it
        np.cumsum(work, axis=0, out=work)  # theta = C q
        work *= self.link_lengths if work.ndim == 1 else self.link_lengths[:, None]
        backwards = work[::-1]
        np.cumsum(backwards, axis=0, out=backwards)  # C^T M theta
        return self.from_joint_angles_transposed(work)

    def _vector_matvec(self, z: FloatArray) -> FloatArray:
        """:meth:`matvec` of one vector without a passive joint: the same operations, in place in
        one array (a temporary fewer per step, each a fresh 8 MB at a million links)."""
        s, c = self.inv_sqrt_k, self.normal
        work = np.empty_like(z)
        if c is None:
            np.multiply(z, s, out=work)
        else:  # s (z - c (c . z))
            np.multiply(c, -inner(c, z), out=work)
            work += z
            work *= s
        np.cumsum(work, out=work)
        work *= self.link_lengths
        backwards = work[::-1]
        np.cumsum(backwards, out=backwards)
        work *= s
        if c is not None:
            work -= c * inner(c, work)
        return work

    def dense(self) -> FloatArray:
        """``H`` as a dense symmetric matrix (for small chains and for all modes at once).

        A free tip's is written entry by entry, ``H_ij = S0[max(i, j)] / sqrt(k_i k_j)`` (``S0``
        the suffix sums of the link lengths), a handful of array operations; a roller's goes
        through :meth:`matvec` on the identity, whose order of rounding the residual checks of
        chains with a huge force range were calibrated on (eliminating the border in closed
        form cancels more).
        """
        if self.normal is None and self.passive is None:
            n = self.link_lengths.size
            index = np.arange(n)
            h = suffix_sums(self.link_lengths)[np.maximum.outer(index, index)]
            h *= np.outer(self.inv_sqrt_k, self.inv_sqrt_k)
            return h
        # matvec(I) written out for the block (the same operations, fewer calls)
        s, lengths, dim = self.inv_sqrt_k[:, None], self.link_lengths[:, None], self.dim
        if self.passive is None:
            assert self.normal is not None
            c = self.normal
            work = np.eye(dim) - np.outer(c, c)  # (c @ I is c exactly)
            work *= s
        else:
            assert self.weights is not None
            p, w = self.passive, self.weights
            work = np.zeros((dim + 1, dim))
            # R's entries: row i (i < p) and row i + 1 (i >= p) of column i, two strided slices
            diagonal = work.reshape(-1)
            if p:
                diagonal[: p * (dim + 1) : dim + 1] = self.inv_sqrt_k[:p]
            diagonal[p * (dim + 1) + dim :: dim + 1] = self.inv_sqrt_k[p:]
            work[p] = -(w * self.inv_sqrt_k)  # the dot product of w with one non-zero per column
        work.cumsum(axis=0, out=work)
        work *= lengths
        backwards = work[::-1]
        backwards.cumsum(axis=0, out=backwards)
        if self.passive is None:
            work *= s
            h = work - np.outer(c, c @ work)
        else:
            h = w[:, None] * -work[p]  # np.outer's products, one call fewer
            if p:
                h[:p] += work[:p]
            h[p:] += work[p + 1 :]
            h *= s
        symmetric: FloatArray = h + h.T
        symmetric *= 0.5
        return symmetric

    def fused_product(
        self, kernels: dict[str, Callable[..., Any]]
    ) -> Callable[[FloatArray, FloatArray], float]:
        """``product(z, out)``: ``out = H z`` by the compiled kernel, returning ``z . H z``."""
        kernel = kernels["flexibility_product"]
        lengths, scale, normal, passive, weights = self._kernel_arguments()
        dim = self.dim

        def product(z: FloatArray, out: FloatArray) -> float:
            if z.shape != (dim,) or out.shape != (dim,):  # the loops do not check their bounds
                raise ValueError(f"vectors of {dim} entries expected, not {z.shape} and {out.shape}")
            return float(kernel(z, lengths, scale, normal, passive, weights, out))

        return product

    def fused_steps(self, kernels: dict[str, Callable[..., Any]]) -> FusedSteps:
        """A one-pair Lanczos run on this operator by the compiled kernels (see ``largest_eigenpairs``)."""
        step, begin, ritz_kernel = (
            kernels["lanczos_iteration"],
            kernels["lanczos_start"],
            kernels["ritz_check"],
        )
        lengths, scale, normal, passive, weights = self._kernel_arguments()
        guess = self.start_guess()
        dim = self.dim

        def start(row: FloatArray) -> tuple[float, float]:
            if row.shape != (dim,):
                raise ValueError(f"a vector of {dim} entries expected")
            size, carry = begin(row, guess, scale, normal, passive, weights)
            return float(size), float(carry)

        def iteration(
            v: FloatArray,
            v_norm: float,
            v_carry: float,
            prev: FloatArray,
            prev_norm: float,
            beta: float,
            w: FloatArray,
            out: FloatArray,
        ) -> tuple[float, float, float]:
            if not v.shape == prev.shape == w.shape == out.shape == (dim,):
                raise ValueError(f"vectors of {dim} entries expected")
            alpha, size, carry = step(
                v, v_norm, v_carry, prev, prev_norm, beta, lengths, scale, normal, passive, weights, w, out
            )
            return float(alpha), float(size), float(carry)

        def ritz(
            rows: FloatArray,
            coefficients: FloatArray,
            carries: FloatArray,
            value: float,
            x: FloatArray,
            work: FloatArray,
        ) -> float:
            if not (rows.shape == (coefficients.size, dim) and x.shape == work.shape == (dim,)):
                raise ValueError(f"{coefficients.size} rows of {dim} entries expected")
            np.dot(coefficients, rows, out=x)  # BLAS streams the rows faster than a loop
            carry = float(coefficients @ carries)
            return float(ritz_kernel(x, carry, value, lengths, scale, normal, passive, weights, work))

        return FusedSteps(start, iteration, ritz)

    def _kernel_arguments(self) -> tuple[FloatArray, FloatArray, FloatArray, int, FloatArray]:
        empty = np.empty(0)
        normal = self.normal if self.normal is not None else empty
        weights = self.weights if self.weights is not None else empty
        passive = -1 if self.passive is None else self.passive
        return self.link_lengths, self.inv_sqrt_k, normal, passive, weights


def _without(x: FloatArray, p: int) -> FloatArray:
    """``x`` without row ``p`` (``np.delete`` builds an index mask, several times slower at n = 1e6)."""
    return np.concatenate([x[:p], x[p + 1 :]])


def flexibility_operator(chain: Chain) -> FlexibilityOperator:
    """The flexibility operator of a straight ``chain`` (see the module docstring)."""
    return operator_of(chain.link_lengths, chain.joint_stiffness, chain.tip)


def operator_of(
    lengths: FloatArray, k: FloatArray, tip: str, length_unit: float = 1.0, stiffness_unit: float = 1.0
) -> FlexibilityOperator:
    """:func:`flexibility_operator` from a chain's arrays (already checked), in the units given.

    ``lengths / length_unit`` and ``k / stiffness_unit`` are the arrays the operator is built
    on; the compiled kernels do that and the rest in two passes over the links.
    """
    kernels = compiled.load(lengths.size)
    if kernels is not None:
        n = lengths.size
        p = int(kernels["passive_joint"](k)) if tip != "free" else -1
        dim = n - 1 if p >= 0 else n
        scaled = np.empty(n if length_unit != 1.0 else 0)
        inv_sqrt_k, guess = np.empty(dim), np.empty(dim)
        weights, normal = np.empty(dim if p >= 0 else 0), np.empty(n if tip != "free" and p < 0 else 0)
        kernels["operator_arrays"](
            lengths,
            k,
            float(length_unit),
            float(stiffness_unit),
            tip != "free",
            p,
            scaled,
            inv_sqrt_k,
            weights,
            normal,
            guess,
        )
        return FlexibilityOperator(
            scaled if scaled.size else lengths,
            inv_sqrt_k,
            None if p < 0 else p,
            weights if p >= 0 else None,
            normal if normal.size else None,
            guess,
        )
    if length_unit != 1.0:
        lengths = lengths / length_unit
    if stiffness_unit != 1.0:
        k = k / stiffness_unit
    if tip == "free":
        return FlexibilityOperator(lengths, _inverse_sqrt(k), None, None, None)
    s0 = suffix_sums(lengths)
    p = int(k.argmin())  # the first passive joint, if any (k >= 0)
    if k[p] == 0:  # (a passive base joint, the usual case, leaves one slice: no concatenation)
        weights = s0[1:] / s0[0] if p == 0 else _without(s0, p) / s0[p]
        return FlexibilityOperator(
            lengths, _inverse_sqrt(k[1:] if p == 0 else _without(k, p)), p, weights, None
        )
    inv_sqrt_k = _inverse_sqrt(k)
    normal = inv_sqrt_k * s0
    normal /= norm(normal)
    return FlexibilityOperator(lengths, inv_sqrt_k, None, None, normal)


_INDEX_PAIRS: dict[int, tuple[NDArray[np.intp], NDArray[np.intp]]] = {}  # per size asked, up to:
INDEX_CACHE_SIZE = 64  # (longer chains make theirs: the eigenvalues cost far more than the indices)


def _index_pair(n: int) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """``max(i, j)`` and ``min(i, j)`` as ``(n, n)`` index arrays, made once per short size."""
    pair = _INDEX_PAIRS.get(n)
    if pair is None:
        rows = np.arange(n)
        pair = (np.maximum.outer(rows, rows), np.minimum.outer(rows, rows))
        if n <= INDEX_CACHE_SIZE:
            _INDEX_PAIRS[n] = pair
    return pair


def dense_flexibility(
    lengths: FloatArray, k: FloatArray, tip: str, length_unit: float = 1.0, stiffness_unit: float = 1.0
) -> FloatArray:
    """A matrix with the eigenvalues of ``operator_of(...).dense()``, written entry by entry (small chains).

    A free tip's ``H`` is ``s_i s_j S0[max(i, j)]`` (``s = K^{-1/2}``).  Under a roller one joint
    ``p`` is solved from the constraint (:func:`_solved_for`); with a passive joint that is the
    operator's own ``H``.  A roller without one takes ``p`` where ``S0_p^2 / k_p`` is largest and
    is an ``(n - 1)``-square matrix with the operator's non-zero eigenvalues (:func:`_spring_folded_in`):
    eliminating the constraint through its unit normal instead cancels, by up to ``1e-12``
    relative in the top eigenvalue when one joint dominates it.  ``critical_force`` uses it:
    at 10 links it takes a fraction of the operator's time.
    """
    if tip == "free":
        lengths, k = _in_units(lengths, k, length_unit, stiffness_unit)
        s0 = suffix_sums(lengths)
        s = _inverse_sqrt(k)
        h: FloatArray = s0[_index_pair(lengths.size)[0]]
        h *= s[:, None] * s  # (np.outer's wrapper costs more at 10 links)
        return h
    lengths, s0, s, p, spring = _roller_fold(lengths, k, length_unit, stiffness_unit)
    h = _solved_for(lengths, s0, s, p)
    return h if spring == 0 else _spring_folded_in(h, s0, s, spring, p)


def _solved_for(lengths: FloatArray, s0: FloatArray, s: FloatArray, p: int) -> FloatArray:
    """``H`` of a roller chain whose joint ``p`` is solved from the constraint, its spring left out.

    The joints on either side of ``p`` decouple, and each block is a product of a suffix sum and
    a partial sum of the link lengths (between the later joint and ``p``, or ``p`` and the earlier
    one), over ``S0[p]``, scaled by ``s`` (``K^{-1/2}`` of the other joints): no difference of
    near-equal numbers.
    """
    n = lengths.size
    later, earlier = _index_pair(n - 1 - p)  # joints p + 1 .. n - 1
    # S0[b] (S0[p] - S0[a]) / S0[p], a <= b, with S0[p] - S0[a] = L[p] + ... + L[a - 1]
    right = s0[p + 1 :][later]
    right *= lengths[p:-1].cumsum()[earlier]
    if p == 0:
        h = right
    else:  # joints 0 .. p - 1: S0[a] (L[b] + ... + L[p - 1]) / S0[p], a <= b; none across p
        later, earlier = _index_pair(p)
        h = np.zeros((n - 1, n - 1))
        h[p:, p:] = right
        left = h[:p, :p]
        np.multiply(s0[:p][earlier], suffix_sums(lengths[:p])[later], out=left)
    h *= s[:, None] * s  # s_a s_b, exactly symmetric
    h /= s0[p]
    return h


def folded_roller_flexibility(
    lengths: FloatArray, k: FloatArray, length_unit: float = 1.0, stiffness_unit: float = 1.0
) -> tuple[FloatArray, Callable[[FloatArray], FloatArray]]:
    """:func:`dense_flexibility` of a roller chain without a passive joint, and the map ``q = R y``
    from its coordinates to joint angles (columns of ``y`` to columns of ``q``).

    The operator's own ``R`` projects on the constraint through its unit normal in ``K^{1/2} q``;
    when the joints' ``S0^2 / k`` span many orders its modes (and the residual computed with the
    same rounding) can be far off.  Here ``q'`` (the joints but ``p``) is ``K'^{-1/2} Q y`` and
    ``q_p = -w^T q'`` (see :func:`_spring_folded_in`): the constraint holds by construction.
    """
    lengths, s0, s, p, spring = _roller_fold(lengths, k, length_unit, stiffness_unit)
    _without_passive_joint(spring)
    h = _spring_folded_in(_solved_for(lengths, s0, s, p), s0, s, spring, p)
    v = _fold_vector(s0, s, spring, p)
    weights = (s0[1:] if p == 0 else _without(s0, p)) / s0[p]

    def to_joint_angles(y: FloatArray) -> FloatArray:
        scaled = s if y.ndim == 1 else s[:, None]
        others = (y - (v * (v @ y) if y.ndim == 1 else np.outer(v, v @ y))) * scaled
        q = np.empty((y.shape[0] + 1, *y.shape[1:]))
        q[:p], q[p + 1 :] = others[:p], others[p:]
        q[p] = -(weights @ others)
        return q

    return h, to_joint_angles


@dataclass(frozen=True, eq=False)
class FoldedRollerOperator:
    """:func:`folded_roller_flexibility` as an O(n) operator: ``Q H_p Q`` (``Q = I - v v^T``).

    ``H_p`` is the operator with joint ``p`` solved from the constraint and its spring left
    out (``q_p = -w^T q'``), ``Q`` puts that spring back (see :func:`_spring_folded_in`): the
    constraint holds in every product, where the unit-normal projection loses it when the
    joints' ``S0^2 / k`` span many orders.  Vectors ``(dim,)`` or blocks ``(dim, m)``.
    """

    solved: FlexibilityOperator  # H_p: joint p solved from the constraint, its spring left out
    fold: FloatArray  # v

    @property
    def dim(self) -> int:
        """Number of reduced coordinates (``n - 1``)."""
        return self.solved.dim

    def _folded(self, y: FloatArray) -> FloatArray:
        v = self.fold
        return y - v * inner(v, y) if y.ndim == 1 else y - np.outer(v, v @ y)

    def matvec(self, y: FloatArray) -> FloatArray:
        """``Q H_p Q y`` in O(n)."""
        return self._folded(self.solved.matvec(self._folded(y)))

    def to_joint_angles(self, y: FloatArray) -> FloatArray:
        """``q = R_p Q y``: the constraint met by construction."""
        return self.solved.to_joint_angles(self._folded(y))

    def start_guess(self) -> FloatArray:
        """``H_p``'s start folded (a start, near the top eigenvector, need not be exact)."""
        return self._folded(self.solved.start_guess())


def folded_roller_operator(
    lengths: FloatArray, k: FloatArray, length_unit: float = 1.0, stiffness_unit: float = 1.0
) -> FoldedRollerOperator:
    """The operator of :func:`folded_roller_flexibility` (the same joint ``p``, ``w`` and ``v``)."""
    lengths, s0, s, p, spring = _roller_fold(lengths, k, length_unit, stiffness_unit)
    _without_passive_joint(spring)
    weights = (s0[1:] if p == 0 else _without(s0, p)) / s0[p]
    solved = FlexibilityOperator(lengths, s, p, weights, None)
    return FoldedRollerOperator(solved, _fold_vector(s0, s, spring, p))


def _roller_fold(
    lengths: FloatArray, k: FloatArray, length_unit: float, stiffness_unit: float
) -> tuple[FloatArray, FloatArray, FloatArray, int, float]:
    """Lengths and suffix sums in the units given, ``K'^{-1/2}`` of the joints but ``p``, ``p`` and ``k_p``.

    ``p`` is the first passive joint if any (``k_p = 0``), else where ``S0^2 / k`` is largest
    (no underflow: ``k >= 1e-50``, ``L <= 1e50``).
    """
    lengths, k = _in_units(lengths, k, length_unit, stiffness_unit)
    s0 = suffix_sums(lengths)
    weakest = s0 * s0
    np.divide(k, weakest, out=weakest)
    p = int(weakest.argmin())
    s = _inverse_sqrt(k[1:] if p == 0 else _without(k, p))
    return lengths, s0, s, p, float(k[p])


def _in_units(
    lengths: FloatArray, k: FloatArray, length_unit: float, stiffness_unit: float
) -> tuple[FloatArray, FloatArray]:
    """``lengths`` and ``k`` in the units given (the arrays themselves where a unit is 1)."""
    if length_unit != 1.0:
        lengths = lengths / length_unit
    if stiffness_unit != 1.0:
        k = k / stiffness_unit
    return lengths, k


def _without_passive_joint(spring: float) -> None:
    """Refuse the fold of a chain with a passive joint (its operator is already exact)."""
    if spring == 0:
        raise ValueError("the fold serves roller chains without a passive joint")


def _fold_vector(s0: FloatArray, s: FloatArray, spring: float, p: int) -> FloatArray:
    """``v`` of :func:`_spring_folded_in` (``Q = I - v v^T``)."""
    v: FloatArray = (s0[1:] if p == 0 else _without(s0, p)) * s  # u = sqrt(k_p) / S0[p] times this
    to_u = spring / float(s0[p]) ** 2
    root = math.sqrt(1.0 + to_u * float(v.dot(v)))
    v *= math.sqrt(to_u / (root * (root + 1.0)))
    return v


def _spring_folded_in(h: FloatArray, s0: FloatArray, s: FloatArray, spring: float, p: int) -> FloatArray:
    """``H`` of :func:`_solved_for` (in place) with the spring ``k_p`` of the solved joint put back.

    Solving ``q_p = -w^T q'`` (``w`` the other joints' ``S0 / S0[p]``) makes the stiffness
    ``K' + k_p w w^T = K'^{1/2} (I + u u^T) K'^{1/2}``, ``u = sqrt(k_p) s w``, so the flexibility
    is ``Q h Q`` with ``Q = (I + u u^T)^{-1/2} = I - v v^T``, ``v = u / sqrt(r (r + 1))``,
    ``r = sqrt(1 + u.u)``: a rank-two update.  With ``p`` where ``S0_p^2 / k_p`` is largest every
    ``u_i`` is at most 1, so ``Q`` shrinks no direction by more than ``1 / sqrt(n)``: the top
    eigenvalue is at least ``h``'s over ``n`` and ``h``'s rounding (that of products) costs at most
    that factor against it (in practice nothing: within 2e-15 of a 60-digit reference).
    """
    rows = np.empty((3, h.shape[0]))  # v, x, v: one product below gives v x^T + x v^T
    v, x = rows[0], rows[1]
    v[:] = _fold_vector(s0, s, spring, p)
    # Q h Q = h - (v x^T + x v^T), x = h v - (v . h v / 2) v
    np.dot(h, v, out=x)
    x -= v * (0.5 * float(v.dot(x)))
    rows[2] = v
    h -= np.dot(rows[:2].T, rows[1:])
    return h


def _inverse_sqrt(values: FloatArray) -> FloatArray:
    """``1 / sqrt(values)``, the division in place (the same numbers, one temporary fewer)."""
    out: FloatArray = np.sqrt(values)
    np.divide(1.0, out, out=out)
    return out
