"""Bordered tridiagonal linear algebra: solves, inertia (Sturm) counts, reduced eigenvalues.

Chain-free kernels on a symmetric tridiagonal ``T`` (diagonal ``d : (n,)``, off-diagonal
``e : (n-1,)``) with a border of ``m`` rows ``B : (m, n)``, the shape every Newton step and
every stability test of a Hencky chain takes in absolute link angles.

* :func:`bordered_solve` solves ``[[T, C], [R, corner]] [x; z] = [f; g]`` by block
  elimination: one tridiagonal factorisation (LAPACK ``dgttrf``/``dgttrs``, O(n)) and an
  ``m x m`` Schur complement, with iterative refinement on the full residual.  When ``T``
  is singular or nearly so (a passive joint at no load, a bifurcation point) it is shifted
  by :data:`SHIFT` times its scale and refinement restores the solution of the unshifted
  bordered system.
* :func:`count_below` is the Sturm count of ``T - mu I`` (LAPACK ``dstebz``);
  :func:`reduced_count` the number of eigenvalues of the reduced matrix ``Z^T T Z``
  (``Z`` spanning the null space of ``B``) below ``mu``, by Sylvester's law of inertia
  on the bordered matrix:

  .. math:: N(\\mu) = \\nu_-(T - \\mu I) + \\nu_+(S(\\mu)) - m, \\qquad
            S(\\mu) = B (T - \\mu I)^{-1} B^T.

* :func:`reduced_eigenvalue` finds the k-th reduced eigenvalue by interlacing (it lies
  between eigenvalues ``k`` and ``k + m`` of ``T``, :func:`tridiagonal_eigenvalues`) and
  the secular equation (an eigenvalue of ``S(mu)`` crosses zero there, monotonically);
  :func:`reduced_eigenpair_near` refines a known nearby eigenvector by Rayleigh-quotient
  iteration on the constrained problem, and :func:`inverse_iteration` finds the vector of
  the bordered matrix nearest a fixed shift (a null vector at a critical point).

Nothing here knows about chains.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import lapack

from stiffchain.errors import ConvergenceError, InputError

__all__ = [
    "ACCEPT_TOL",
    "REFINE_STEPS",
    "REFINE_TOL",
    "SHIFT",
    "SHIFTED_REFINE_STEPS",
    "TridiagonalFactor",
    "bordered_solve",
    "count_below",
    "factor_tridiagonal",
    "inverse_iteration",
    "matrix_scale",
    "project_null",
    "reduced_count",
    "reduced_eigenpair_near",
    "reduced_eigenvalue",
    "schur_complement",
    "tri_matvec",
    "tridiagonal_eigenvalues",
]

FloatArray = NDArray[np.float64]
REFINE_TOL = 1e-14  # relative residual at which refinement of a bordered solve stops
ACCEPT_TOL = 1e-10  # relative residual a bordered solve must reach to be returned at all
SHIFT = 1e-7  # relative shift of a singular tridiagonal block
REFINE_STEPS = 8  # refinement steps of an unshifted solve
SHIFTED_REFINE_STEPS = 60  # refinement steps that restore the unshifted solution after a shift


def tri_matvec(d: FloatArray, e: FloatArray, x: FloatArray) -> FloatArray:
    """``T x`` for the symmetric tridiagonal ``T`` and ``x`` of shape ``(n,)`` or ``(n, r)``."""
    y: FloatArray = (d * x.T).T
    if e.size:
        y[:-1] += (e * x[1:].T).T
        y[1:] += (e * x[:-1].T).T
    return y


# --- bordered solves ------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class TridiagonalFactor:
    """An LU factorisation of ``T + shift I`` (LAPACK ``dgttrf``; a dense inverse for ``n <= 2``)."""

    d: FloatArray
    e: FloatArray
    lu: tuple[FloatArray, FloatArray, FloatArray, FloatArray, NDArray[np.int32]]
    shift: float

    def solve(self, b: FloatArray) -> FloatArray:
        dl, dd, du, du2, ipiv = self.lu
        if ipiv.size <= 2:  # dd holds the dense inverse (the LAPACK wrapper needs n >= 3)
            inverse = dd.reshape(ipiv.size, ipiv.size)
            return np.asarray((inverse @ b.reshape(b.shape[0], -1)).reshape(b.shape))
        x, _info = lapack.dgttrs(dl, dd, du, du2, ipiv, b.reshape(b.shape[0], -1))
        return np.asarray(x).reshape(b.shape)


def factor_tridiagonal(d: FloatArray, e: FloatArray, shift: float = 0.0) -> TridiagonalFactor | None:
    """Factor ``T + shift I``; None when it has a zero pivot or is singular to working precision."""
    dd = d + shift
    if dd.size <= 2:
        dense = np.diag(dd) + np.diag(e, 1) + np.diag(e, -1)
        if abs(np.linalg.det(dense)) <= 1e-300 * max(1.0, float(np.max(np.abs(dense)))):
            return None
        empty = np.zeros(0)
        inverse = np.asarray(np.linalg.inv(dense), dtype=np.float64).ravel()
        return TridiagonalFactor(
            d, e, (empty, inverse, empty, empty, np.ones(dd.size, dtype=np.int32)), shift
        )
    dl, dd, du, du2, ipiv, info = lapack.dgttrf(e, dd, e)
    if info != 0 or not np.all(np.isfinite(dd)):
        return None
    return TridiagonalFactor(d, e, (dl, dd, du, du2, ipiv), shift)


def matrix_scale(d: FloatArray, e: FloatArray) -> float:
    """The size of ``T``: its largest absolute entry (never below the smallest normal float)."""
    return max(_amax(d), _amax(e), _TINY)


_TINY = float(np.finfo(float).tiny)


def _amax(a: FloatArray) -> float:
    """Largest absolute entry (0 for an empty array)."""
    return float(np.abs(a).max()) if a.size else 0.0


def bordered_solve(
    d: FloatArray,
    e: FloatArray,
    c: FloatArray,
    r: FloatArray,
    corner: FloatArray,
    f: FloatArray,
    g: FloatArray,
    *,
    check: bool = True,
) -> tuple[FloatArray, FloatArray]:
    """Solve ``[[T, C], [R, corner]] [x; z] = [f; g]`` with ``T`` symmetric tridiagonal.

    Parameters
    ----------
    d, e : (n,), (n-1,)
        Diagonal and off-diagonal of ``T``.
    c : (n, m)
        Border columns.
    r : (m, n)
        Border rows.
    corner : (m, m)
    f : (n,) or (n, s)
    g : (m,) or (m, s)
    check : bool
        Verify the residual and refine (default).  ``False`` skips that when the
        tridiagonal block factors without a zero pivot, for Newton steps whose own
        residual is the check.

    Returns
    -------
    x : like ``f``
    z : like ``g``

    Raises
    ------
    ConvergenceError
        If the bordered matrix is singular to working precision.

    Examples
    --------
    >>> d, e = np.array([2.0, 2.0]), np.array([-1.0])
    >>> x, z = bordered_solve(d, e, np.ones((2, 1)), np.ones((1, 2)), np.zeros((1, 1)),
    ...                       np.zeros(2), np.ones(1))
    >>> x.round(12).tolist(), z.round(12).tolist()
    ([0.5, 0.5], [-0.5])
    """
    m = c.shape[1]
    scale = matrix_scale(d, e)
    if scale == _TINY and m:  # T = 0: every joint passive and no load, so at most 3 links
        return _solve_on_border(c, r, corner, f, g)
    for shift in (0.0, SHIFT * scale, -SHIFT * scale * 3.0):
        fac = factor_tridiagonal(d, e, shift)
        if fac is None:
            continue
        solved = _solve_with(
            fac,
            c,
            r,
            corner,
            f,
            g,
            m,
            refine=REFINE_STEPS if shift == 0.0 else SHIFTED_REFINE_STEPS,
            check=check or shift != 0.0,
        )
        if solved is not None:
            return solved
    raise ConvergenceError(f"the bordered (KKT) matrix of size {d.size + m} is singular to working precision")


def _solve_on_border(
    c: FloatArray, r: FloatArray, corner: FloatArray, f: FloatArray, g: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """``[[0, C], [R, corner]] [x; z] = [f; g]``, the border alone (a few unknowns): dense, rank checked."""
    n, m = r.shape[1], r.shape[0]
    full = np.block([[np.zeros((n, n)), c], [r, corner]])
    if np.linalg.matrix_rank(full) < n + m:
        raise ConvergenceError(f"the bordered (KKT) matrix of size {n + m} is singular to working precision")
    solved = np.linalg.solve(full, np.concatenate([f, g]))
    return solved[:n], solved[n:]


def _solve_with(
    fac: TridiagonalFactor,
    c: FloatArray,
    r: FloatArray,
    corner: FloatArray,
    f: FloatArray,
    g: FloatArray,
    m: int,
    refine: int,
    check: bool = True,
) -> tuple[FloatArray, FloatArray] | None:
    n = fac.d.size
    vec = f.ndim == 1
    f2 = f.reshape(n, -1)
    s = f2.shape[1]
    g2 = g.reshape(m, s)
    tc = fac.solve(np.hstack([f2, c])) if m else fac.solve(f2)
    xc = tc[:, s:]
    if m:
        schur = corner - r @ xc
        try:
            lu_s = np.linalg.inv(schur)
        except np.linalg.LinAlgError:
            return None
        if not np.all(np.isfinite(lu_s)):
            return None
    else:
        lu_s = np.zeros((0, 0))

    def apply(rf: FloatArray, rg: FloatArray, x0: FloatArray | None = None) -> tuple[FloatArray, FloatArray]:
        y = fac.solve(rf) if x0 is None else x0
        if m:
            z = lu_s @ (rg - r @ y)
            return y - xc @ z, z
        return y, np.zeros((0, rf.shape[1]))

    x, z = apply(f2, g2, tc[:, :s])
    if not check:
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(z))):
            return None
        return x.reshape(f.shape) if vec else x, z.reshape(g.shape) if vec else z
    bnorm = max(_amax(f2), _amax(g2))
    tnorm = matrix_scale(fac.d, fac.e)
    cnorm = _amax(c)
    previous = np.inf
    for _ in range(refine + 1):
        rf = f2 - tri_matvec(fac.d, fac.e, x) - c @ z
        rg = g2 - r @ x - corner @ z
        xnorm, znorm = _amax(x), _amax(z)
        denom = tnorm * xnorm + cnorm * (xnorm + znorm) + bnorm + _TINY
        err = max(_amax(rf), _amax(rg)) / denom
        if not np.isfinite(err):
            return None
        if err <= REFINE_TOL:
            break
        if err > 0.9 * previous and fac.shift == 0.0:
            # no progress: the unshifted block is too ill-conditioned
            return None if err > ACCEPT_TOL else (x.reshape(f.shape), z.reshape(g.shape))
        previous = err
        dx, dz = apply(rf, rg)
        x, z = x + dx, z + dz
    else:
        if err > ACCEPT_TOL:
            return None
    return x.reshape(f.shape) if vec else x, z.reshape(g.shape) if vec else z


# --- eigenvalue counts and reduced eigenvalues ------------------------------------------


def tridiagonal_eigenvalues(d: FloatArray, e: FloatArray, first: int, last: int) -> FloatArray:
    """Eigenvalues ``first..last`` (1-based, ascending) of the symmetric tridiagonal ``T``.

    LAPACK ``dstebz`` bisection on Sturm counts: O(n) per eigenvalue.
    """
    n = d.size
    if n == 1:
        return np.array(d[first - 1 : last], dtype=float)
    count, w, _, _, info = lapack.dstebz(d, e, 2, 0.0, 0.0, first, last, 0.0, "E")  # index mode
    if info != 0:
        raise ConvergenceError(f"tridiagonal eigenvalue bisection failed (dstebz info {info})")
    return np.sort(np.asarray(w[:count]))


def count_below(d: FloatArray, e: FloatArray, mu: float) -> int:
    """Number of eigenvalues of ``T`` below ``mu`` (Sturm count; dstebz in range mode)."""
    if d.size == 1:
        return int(d[0] < mu)
    ae = np.abs(e)
    lower = d.copy()
    lower[:-1] -= ae
    lower[1:] -= ae
    low = float(lower.min())
    if mu <= low:
        return 0
    # range mode (1 in scipy's wrapper); a coarse tolerance keeps it to the Sturm counts
    tol = 10.0 * (mu - low) + 1.0
    count, _, _, _, info = lapack.dstebz(d, e, 1, low - 1.0, mu, 1, 1, tol, "E")
    if info != 0:
        raise ConvergenceError(f"Sturm count failed (dstebz info {info})")
    return int(count)


def schur_complement(d: FloatArray, e: FloatArray, b: FloatArray, mu: float) -> FloatArray:
    """``S(mu) = B (T - mu I)^{-1} B^T``, ``(m, m)``, symmetrised."""
    n = d.size
    if n <= 2:
        dense = np.diag(d - mu) + np.diag(e, 1) + np.diag(e, -1)
        try:
            y = np.linalg.solve(dense, b.T)
        except np.linalg.LinAlgError:
            return np.full((b.shape[0], b.shape[0]), np.nan)
    else:
        _, _, _, y, info = lapack.dgtsv(e, d - mu, e, b.T.copy())
        if info != 0:
            return np.full((b.shape[0], b.shape[0]), np.nan)
    s = b @ y
    return np.asarray(0.5 * (s + s.T))


def reduced_count(
    d: FloatArray, e: FloatArray, b: FloatArray, mu: float = 0.0, corner: FloatArray | None = None
) -> int:
    """Number of eigenvalues of the reduced Hessian ``Z^T T Z`` below ``mu``.

    Parameters
    ----------
    d, e : (n,), (n-1,)
        The tridiagonal ``T``.
    b : (m, n)
        Constraint rows, full row rank; ``Z`` spans their null space.
    mu : float
    corner : (m, m), optional
        A negative semi-definite corner ``C`` of the bordered matrix ``[[T, B^T], [B, C]]``
        (eliminated positive-definite unknowns, such as axial springs): the count is then
        the negative inertia of that matrix minus ``m``, ``nu_-(T) + nu_+(S - C) - m``.
    """
    m = b.shape[0]
    if m == 0:
        return count_below(d, e, mu)
    if m >= d.size:  # the rows (full rank) hold every coordinate: no reduced space, nothing below mu
        return 0
    scale = matrix_scale(d, e)
    for nudge in (0.0, 1e-13, -1e-13, 1e-11):
        shifted = mu + nudge * scale
        s = schur_complement(d, e, b, shifted)
        if corner is not None:
            s = s - corner
        if np.all(np.isfinite(s)):
            positive = int(np.sum(np.linalg.eigvalsh(s) > 0.0))
            return int(count_below(d, e, shifted) + positive - m)
    raise ConvergenceError(f"cannot count reduced eigenvalues below {mu:g}")


def reduced_eigenvalue(d: FloatArray, e: FloatArray, b: FloatArray, k: int = 1) -> float:
    """The ``k``-th smallest eigenvalue (1-based) of the reduced Hessian ``Z^T T Z``.

    Interlacing brackets it between eigenvalues ``k`` and ``k + m`` of ``T``; inside each
    pole-free sub-interval the relevant eigenvalue of ``S(mu)`` is monotone and its root
    is found by Brent's method.  O(n) per function value.

    Examples
    --------
    >>> d, e = np.array([2.0, 2.0, 2.0]), np.array([-1.0, -1.0])
    >>> b = np.ones((1, 3))  # the constraint sum(x) = 0
    >>> round(reduced_eigenvalue(d, e, b, 1), 12), round(reduced_eigenvalue(d, e, b, 2), 12)
    (2.0, 3.333333333333)
    """
    n = d.size
    m = b.shape[0]
    if not 1 <= k <= n - m:
        raise InputError("k", k, f"must be from 1 to {n - m}")
    if m == 0:
        return float(tridiagonal_eigenvalues(d, e, k, k)[0])
    poles = tridiagonal_eigenvalues(d, e, k, min(k + m, n))
    scale = matrix_scale(d, e)
    for j in range(len(poles) - 1):
        lo, hi = float(poles[j]), float(poles[j + 1])
        position = j  # 0-based ascending eigenvalue of S that crosses zero in (lo, hi)
        width = hi - lo
        if width <= 4e-15 * scale:
            continue
        delta = max(1e-9 * width, 4e-15 * scale)

        def crossing(mu: float, position: int = position) -> float:
            s = schur_complement(d, e, b, mu)
            return float(np.linalg.eigvalsh(s)[position])

        a, c = lo + delta, hi - delta
        fa = crossing(a)
        if fa >= 0.0:
            return lo
        fc = crossing(c)
        if fc <= 0.0:
            continue
        from scipy.optimize import brentq  # here: importing scipy.optimize costs 0.3 s a process

        root: float = brentq(crossing, a, c, xtol=4e-15 * scale, rtol=8.9e-16, maxiter=200)
        return root
    return float(poles[-1])


def project_null(b: FloatArray, x: FloatArray) -> FloatArray:
    """``x`` projected on the null space of the rows ``b``."""
    if b.shape[0] == 0:
        return x
    return np.asarray(x - b.T @ np.linalg.solve(b @ b.T, b @ x))


def reduced_eigenpair_near(
    d: FloatArray, e: FloatArray, b: FloatArray, vector: FloatArray
) -> tuple[float, FloatArray] | None:
    """The smallest reduced eigenpair when a close eigenvector is known (a path's previous point).

    Rayleigh-quotient iteration on the constrained problem ``T x = mu x + B^T nu``,
    ``B x = 0`` (each iteration one bordered solve), started from ``vector``.  The
    projected residual ``r`` bounds the distance of ``mu`` to an eigenvalue (symmetric
    Bauer-Fike), and the reduced count just below ``mu - |r|`` must be 0, so the result is
    the smallest eigenvalue, or None (then use :func:`reduced_eigenvalue`).
    """
    n, m = d.size, b.shape[0]
    if vector.shape != (n,) or not np.all(np.isfinite(vector)) or n <= 2:
        return None
    scale = matrix_scale(d, e)
    x = project_null(b, vector)
    norm = float(np.linalg.norm(x))
    if norm == 0.0:
        return None
    x /= norm
    mu = float(x @ tri_matvec(d, e, x))
    previous = np.inf
    for _ in range(10):
        r = project_null(b, tri_matvec(d, e, x)) - mu * x
        rn = float(np.linalg.norm(r))
        if rn <= 1e-13 * scale or (rn > 0.5 * previous and rn <= 1e-10 * scale):
            break
        previous = rn
        # shift a hair off mu: the bordered matrix is singular at an exact eigenvalue
        sigma = mu + 1e-12 * abs(mu) + 1e-14 * scale
        dl, dd, du, du2, ipiv, info = lapack.dgttrf(e, d - sigma, e)
        if info != 0:
            break  # mu is an eigenvalue of T to working precision
        rhs = np.column_stack([x, b.T]) if m else x[:, None]
        sol, _ = lapack.dgttrs(dl, dd, du, du2, ipiv, rhs)
        y = sol[:, 0]
        if m:
            schur = b @ sol[:, 1:]
            try:
                y = y - sol[:, 1:] @ np.linalg.solve(schur, b @ y)
            except np.linalg.LinAlgError:
                break
        norm = float(np.linalg.norm(y))
        if not np.isfinite(norm) or norm == 0.0:
            return None
        x = project_null(b, y / norm)
        x /= float(np.linalg.norm(x))
        mu = float(x @ tri_matvec(d, e, x))
    else:
        return None
    rn = float(np.linalg.norm(project_null(b, tri_matvec(d, e, x)) - mu * x))
    if rn > 1e-10 * scale:
        return None
    eps = 1e-9 * abs(mu) + 1e-12 * scale + 2.0 * rn
    if reduced_count(d, e, b, mu - eps) != 0:
        return None
    return mu, x


def inverse_iteration(
    d: FloatArray,
    e: FloatArray,
    b: FloatArray,
    corner: FloatArray,
    start: FloatArray,
    sigma: float,
    iterations: int,
) -> tuple[FloatArray, FloatArray]:
    """Inverse iteration on ``[[T - sigma I, B^T], [B, corner]]`` from ``start``.

    Each iteration is one :func:`bordered_solve` of ``[x; 0]``; with ``sigma`` next to the
    reduced eigenvalue sought (a hair off zero at a critical point, where the unshifted
    matrix is singular) the iterate turns to its eigenvector.

    Returns
    -------
    x : (n,)
        The last iterate, unit length (its sign as the iteration left it).
    psi : (m,)
        The border part of the same solve, scaled with ``x``.

    Raises
    ------
    ConvergenceError
        If a solve fails or an iterate vanishes or overflows.
    """
    m = b.shape[0]
    size = float(np.linalg.norm(start))
    if not np.isfinite(size) or size == 0.0:
        raise ConvergenceError("inverse iteration needs a finite non-zero start vector")
    x = np.asarray(start, dtype=np.float64) / size
    psi = np.zeros(m)
    for _ in range(iterations):
        y, z = bordered_solve(d - sigma, e, b.T, b, corner, x, np.zeros(m))
        size = float(np.linalg.norm(y))
        if not np.isfinite(size) or size == 0.0:
            raise ConvergenceError("inverse iteration: an iterate vanished or overflowed")
        x, psi = y / size, z / size
    return x, psi
