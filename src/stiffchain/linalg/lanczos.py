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

__all__ = [
    "FusedSteps",
    "LanczosResult",
    "inner",
    "largest_eigenpairs",
    "no_convergence_error",
    "norm",
    "release_workspace",
]

FloatArray = NDArray[np.float64]
#: ``product(v, out)`` writes ``H v`` into ``out`` and returns ``v . H v`` (a fused kernel)
Product = Callable[[FloatArray, FloatArray], float]
#: ``iteration(v_raw, v_norm, v_carry, prev_raw, prev_norm, beta_prev, w, out) -> (alpha, beta,
#: out_carry)``: one fused Lanczos step on unnormalised vectors (``lanczos_iteration`` of
#: :mod:`stiffchain.linalg.compiled`), ``w`` a work vector, ``out`` the next raw vector; a carry
#: is a number the operator wants with each vector (its constraint's product with it)
Iteration = Callable[
    [FloatArray, float, float, FloatArray, float, float, FloatArray, FloatArray], tuple[float, float, float]
]
#: ``start(row) -> (norm, carry)``: the first raw vector from uniform numbers in ``row``, in place
Start = Callable[[FloatArray], tuple[float, float]]
#: ``ritz(rows, coefficients, carries, value, x, work) -> residual``: ``x`` the normalised
#: ``coefficients @ rows`` and its relative residual ``||H x - value x|| / |value|``, computed
Ritz = Callable[[FloatArray, FloatArray, FloatArray, float, FloatArray, FloatArray], float]


@dataclass(frozen=True, eq=False)
class FusedSteps:
    """The compiled kernels of one operator for a one-pair run (``FlexibilityOperator.fused_steps``)."""

    start: Start
    iteration: Iteration
    ritz: Ritz


REORTHOGONALISE = 0.7  # Kahan-Parlett: repeat Gram-Schmidt when a pass keeps less than this


def no_convergence_error() -> type[Exception]:
    """ARPACK's exception (:func:`largest_eigenpairs` falls back to ARPACK), imported on demand.

    For ``except no_convergence_error():``, which looks the class up only when an exception
    arrives, so that scipy.sparse is not imported by a solve that never needs ARPACK.
    """
    from scipy.sparse.linalg import ArpackNoConvergence

    error: type[Exception] = ArpackNoConvergence
    return error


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
    product: Product | None = None,
    fused: FusedSteps | None = None,
    guess: FloatArray | None = None,
) -> LanczosResult:
    """The ``k`` largest eigenpairs of the symmetric positive semidefinite operator ``matvec``.

    Converged when every wanted Ritz pair has ``||H x - mu x|| <= tol * mu_max``; the
    residuals returned are recomputed with one more product each, not estimated.

    For several pairs the basis is reorthogonalised in full (classical Gram-Schmidt, twice
    when needed).  For one pair (``k = 1``) only against the last vector: the largest Ritz
    value is the first to converge, and the basis loses orthogonality only as it does
    (Paige), so the stopping test comes first; this saves passes over a basis of up to 40
    vectors of ``dim`` entries.  ``product`` and ``fused`` are fused kernels of the same
    arithmetic (:mod:`stiffchain.linalg.compiled`): given, ``product`` serves the final
    checks, and ``fused`` a one-pair run from start to check.  ``guess``, a vector near the
    wanted one (the fused kernels know their own), joins the random start with equal weight:
    the random part keeps every direction present, and the run is a step shorter.
    """
    if max_basis is None:
        max_basis = min(dim, max(4 * k + 20, 40))
    workspace = _take_workspace(max_basis + 3, dim)
    try:
        return _lanczos(matvec, dim, k, tol, max_basis, seed, product, fused, guess, workspace)
    finally:
        _keep_workspace(workspace)


def _lanczos(
    matvec: Callable[[FloatArray], FloatArray],
    dim: int,
    k: int,
    tol: float,
    max_basis: int,
    seed: int,
    product: Product | None,
    fused: FusedSteps | None,
    guess: FloatArray | None,
    workspace: FloatArray,
) -> LanczosResult:
    """:func:`largest_eigenpairs` in ``workspace``: the basis rows, then two work vectors."""
    full = k > 1
    rng = np.random.default_rng(seed)
    basis = workspace[: max_basis + 1]  # row j + 1 receives the next vector before the test
    alpha = np.empty(max_basis)
    beta = np.empty(max_basis)
    # with fused kernels the rows stay unnormalised: v_j = basis[j] / scale[j]
    scale = np.ones(max_basis + 1)
    carry = np.zeros(max_basis + 1)
    v = basis[0]  # each Lanczos vector is written straight into its row (no copy, no temporary)
    rng.random(out=v)  # uniform in [0, 1), centred: a third of the cost of normal deviates
    fused_run = fused if not full else None
    if fused_run is not None:
        scale[0], carry[0] = fused_run.start(v)
    else:
        v -= 0.5
        v /= norm(v)
        if guess is not None:
            v += guess / norm(guess)
            v /= norm(v)
    w, scratch = workspace[max_basis + 1], workspace[max_basis + 2]
    matvecs = 0
    for j in range(max_basis):
        previous, beta_prev = (basis[j - 1], float(beta[j - 1])) if j else (v, 0.0)
        matvecs += 1
        if fused_run is not None:
            previous_scale = float(scale[j - 1]) if j else 1.0
            alpha[j], beta[j], carry[j + 1] = fused_run.iteration(
                v, float(scale[j]), float(carry[j]), previous, previous_scale, beta_prev, w, basis[j + 1]
            )
            scale[j + 1] = beta[j]
        else:
            if product is not None:
                alpha[j] = product(v, w)
            else:
                w = matvec(v)
                alpha[j] = inner(w, v)
            # the three-term recurrence, then reorthogonalisation by classical Gram-Schmidt;
            # a second pass only when the first cancelled most of w ("twice is enough")
            np.multiply(v, alpha[j], out=scratch)  # (w -= alpha v without a temporary)
            w -= scratch
            if j:
                np.multiply(previous, beta_prev, out=scratch)
                w -= scratch
            if full:
                before = norm(w)
                block = basis[: j + 1]
                w -= (block @ w) @ block
                beta[j] = norm(w)
                if beta[j] < REORTHOGONALISE * before:
                    w -= (block @ w) @ block
                    beta[j] = norm(w)
            else:
                drift = inner(w, v)
                np.multiply(v, drift, out=scratch)
                w -= scratch
                alpha[j] += drift
                beta[j] = norm(w)
            if beta[j] > 0.0:
                np.divide(w, beta[j], out=basis[j + 1])
        steps = j + 1
        if steps >= k and (not full or steps % 2 == 0 or steps == max_basis or beta[j] == 0.0):
            theta, s = _tridiagonal_eigh(alpha[:steps], beta[: steps - 1])
            order = np.argsort(theta)[::-1][:k]
            estimates = np.abs(beta[j] * s[-1, order])
            top = max(abs(float(theta[order[0]])), np.finfo(float).tiny)
            if np.all(estimates <= tol * top) or beta[j] <= tol * top:
                if fused_run is not None:
                    value = float(theta[order[0]])
                    coefficients = s[:, order[0]] / scale[:steps]
                    x = np.empty(dim)
                    residual = fused_run.ritz(basis[:steps], coefficients, carry[:steps], value, x, w)
                    return LanczosResult(
                        np.array([value]), x[:, None], np.array([residual]), matvecs + 1, "lanczos"
                    )
                vectors = basis[:steps].T @ (s[:, order] / scale[:steps, None])
                return _checked(matvec, product, theta[order], vectors, matvecs, "lanczos")
        if beta[j] == 0.0 or steps == dim or steps == max_basis:
            break
        v = basis[j + 1]
    from scipy.sparse.linalg import LinearOperator, eigsh

    op = LinearOperator((dim, dim), matvec=matvec, dtype=float)
    values, vectors = eigsh(op, k=k, which="LA", tol=tol)
    order = np.argsort(values)[::-1]
    return _checked(matvec, None, values[order], vectors[:, order], matvecs, "arpack")


#: the workspace of the last run (its basis rows and two work vectors), kept for the next run of the
#: same size: a fresh one's rows fault their pages in on first touch, about 1 ms per 8 MB row
#: measured (several on a busy machine), a tenth of a million-link solve.  A run takes it out of
#: this list while it works in it, so that two threads never share one.
_spare: list[FloatArray] = []
SPARE_LIMIT = 1 << 29  # bytes: a larger workspace is not kept (43 rows of up to 1.5e6 entries)


def release_workspace() -> None:
    """Free the workspace kept from the last run (see :data:`SPARE_LIMIT`)."""
    _spare.clear()


def _take_workspace(rows: int, dim: int) -> FloatArray:
    try:
        spare = _spare.pop()
    except IndexError:
        spare = None
    if spare is not None and spare.shape == (rows, dim):
        return spare
    return np.empty((rows, dim))


def _keep_workspace(workspace: FloatArray) -> None:
    if workspace.nbytes <= SPARE_LIMIT:
        _spare[:] = [workspace]


def _tridiagonal_eigh(diagonal: FloatArray, off: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Eigenpairs of the small symmetric tridiagonal matrix of the Lanczos recurrence."""
    t = np.diag(diagonal)
    if off.size:
        index = np.arange(off.size)
        t[index, index + 1] = off
        t[index + 1, index] = off
    values, vectors = np.linalg.eigh(t)
    return values, vectors


def _checked(
    matvec: Callable[[FloatArray], FloatArray],
    product: Product | None,
    values: FloatArray,
    vectors: FloatArray,
    matvecs: int,
    method: str,
) -> LanczosResult:
    vectors = vectors / np.linalg.norm(vectors, axis=0)
    # relative to each eigenvalue, so that the residual bounds its relative error
    residuals = np.empty(values.size)
    image = np.empty(vectors.shape[0])
    for i in range(values.size):
        x = np.ascontiguousarray(vectors[:, i])
        if product is not None:
            product(x, image)
        else:
            image = matvec(x)
        image -= values[i] * x
        residuals[i] = norm(image) / max(abs(float(values[i])), np.finfo(float).tiny)
    return LanczosResult(values, vectors, residuals, matvecs + values.size, method)
