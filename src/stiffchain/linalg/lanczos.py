"""Largest eigenpairs of a symmetric operator by Lanczos with full reorthogonalisation.

Written here rather than calling ARPACK (``scipy.sparse.linalg.eigsh``) because the
flexibility operators of this package have a spectrum that falls off like ``1/m^2``:
a handful of Lanczos steps give the top eigenpairs to machine precision, and at a
million links ARPACK's own bookkeeping costs more than the operator (measured: 0.45 s
against 0.14 s for the 13 operator products it needed).  ARPACK remains the fallback
when the basis limit is reached.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import eigh_tridiagonal
from scipy.sparse.linalg import LinearOperator, eigsh

__all__ = ["LanczosResult", "inner", "largest_eigenpairs", "norm"]

FloatArray = NDArray[np.float64]
REORTHOGONALISE = 0.7  # Kahan-Parlett: repeat Gram-Schmidt when a pass keeps less than this


def inner(a: FloatArray, b: FloatArray) -> float:
    """``a @ b`` of two vectors by numpy's own loop, not BLAS: OpenBLAS's threaded ``ddot``
    took 6.4 ms against 1.8 ms at n = 1e6 on the 2-core machine this was measured on."""
    return float(np.einsum("i,i->", a, b))


def norm(a: FloatArray) -> float:
    """Euclidean norm of a vector, by :func:`inner`."""
    return float(np.sqrt(inner(a, a)))


@dataclass(frozen=True, eq=False)
class LanczosResult:
    """Eigenvalues (descending), eigenvectors ``(dim, k)``, relative residuals, operator products."""

    values: FloatArray
    vectors: FloatArray
    residuals: FloatArray
    matvecs: int
    method: str


def largest_eigenpairs(
    matvec: Callable[[FloatArray], FloatArray],
    dim: int,
    k: int,
    *,
    tol: float = 1e-13,
    max_basis: int | None = None,
    seed: int = 0,
) -> LanczosResult:
    """The ``k`` largest eigenpairs of the symmetric positive semidefinite operator ``matvec``.

    Converged when every wanted Ritz pair has ``||H x - mu x|| <= tol * mu_max``; the
    residuals returned are recomputed with one more product each, not estimated.
    """
    if max_basis is None:
        max_basis = min(dim, max(4 * k + 20, 40))
    rng = np.random.default_rng(seed)
    basis = np.empty((max_basis, dim))
    alpha = np.empty(max_basis)
    beta = np.empty(max_basis)
    v = basis[0]  # each Lanczos vector is written straight into its row (no copy, no temporary)
    v[:] = rng.standard_normal(dim)
    v /= norm(v)
    matvecs = 0
    for j in range(max_basis):
        w = matvec(v)
        matvecs += 1
        alpha[j] = inner(w, v)
        # the three-term recurrence, then full reorthogonalisation by classical Gram-Schmidt;
        # a second pass only when the first cancelled most of w ("twice is enough")
        w -= alpha[j] * v
        if j:
            w -= beta[j - 1] * basis[j - 1]
        before = norm(w)
        block = basis[: j + 1]
        w -= (block @ w) @ block
        beta[j] = norm(w)
        if beta[j] < REORTHOGONALISE * before:
            w -= (block @ w) @ block
            beta[j] = norm(w)
        steps = j + 1
        if steps >= k and (steps % 2 == 0 or steps == max_basis or beta[j] == 0.0):
            theta, s = eigh_tridiagonal(alpha[:steps], beta[: steps - 1])
            order = np.argsort(theta)[::-1][:k]
            estimates = np.abs(beta[j] * s[-1, order])
            scale = max(abs(float(theta[order[0]])), np.finfo(float).tiny)
            if np.all(estimates <= tol * scale) or beta[j] <= tol * scale:
                vectors = basis[:steps].T @ s[:, order]
                return _checked(matvec, theta[order], vectors, matvecs, "lanczos")
        if beta[j] == 0.0 or steps == dim or steps == max_basis:
            break
        v = np.divide(w, beta[j], out=basis[j + 1])
    op = LinearOperator((dim, dim), matvec=matvec, dtype=float)
    values, vectors = eigsh(op, k=k, which="LA", tol=tol)
    order = np.argsort(values)[::-1]
    return _checked(matvec, values[order], vectors[:, order], matvecs, "arpack")


def _checked(
    matvec: Callable[[FloatArray], FloatArray],
    values: FloatArray,
    vectors: FloatArray,
    matvecs: int,
    method: str,
) -> LanczosResult:
    vectors = vectors / np.linalg.norm(vectors, axis=0)
    # relative to each eigenvalue, so that the residual bounds its relative error
    residuals = np.array(
        [
            np.linalg.norm(matvec(vectors[:, i]) - values[i] * vectors[:, i])
            / max(abs(float(values[i])), np.finfo(float).tiny)
            for i in range(values.size)
        ]
    )
    return LanczosResult(values, vectors, residuals, matvecs + values.size, method)
