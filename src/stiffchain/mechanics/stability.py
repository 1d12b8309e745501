"""Stability of an equilibrium in O(n): index, smallest reduced eigenvalue, tangent stiffness.

Everything here works in absolute link angles ``theta = cumsum(q)``, where the structure
is plain (design notes, "Where the structure is"):

* the Hessian of the total potential ``V = E - F . p`` is tridiagonal,

  .. math:: H = D^T K D + \\operatorname{diag}\\big(L_j (f_x \\cos\\theta_j + f_y \\sin\\theta_j)\\big),

  ``D`` the difference matrix (``q = D theta``), ``K = diag(k)``;
* the constraints of a loading have the gradient rows ``B``: both rows of
  ``dp/dtheta = [-L sin(theta); L cos(theta)]`` when the tip is held at a point, the
  ``y`` row only for the roller, none for a free tip.

The **index** of an equilibrium is the number of negative eigenvalues of the reduced
Hessian ``Z^T H Z`` (``Z`` an orthonormal basis of the null space of ``B``).  It comes
from Sylvester's law of inertia on the bordered matrix
``[[H - mu I, B^T], [B, 0]]``: with the Schur complement ``S(mu) = B (H - mu I)^{-1} B^T``,

.. math:: N(\\mu) = \\nu_-(H - \\mu I) + \\nu_+(S(\\mu)) - m

reduced eigenvalues lie below ``mu`` (``m`` = number of constraint rows).  The count
``nu_-`` of the tridiagonal ``H - mu I`` is the Sturm count of LAPACK ``dstebz``; ``S``
is ``m x m`` from one tridiagonal solve.  No eigen-decomposition of an ``n x n`` matrix.

The **smallest reduced eigenvalue** (and the k-th, for refining events) is found by
*interlacing plus a secular equation*: the k-th reduced eigenvalue lies between the k-th
and the (k+m)-th eigenvalue of the tridiagonal ``H`` (computed by ``dstebz``
bisection); between two consecutive eigenvalues of ``H`` the eigenvalues of ``S(mu)``
increase monotonically (``dS/dmu = B (H - mu I)^{-2} B^T``), and the reduced eigenvalue
is the root of the one that crosses zero there, found by :func:`scipy.optimize.brentq`.
The eigenvalue refers to the Euclidean metric of ``theta`` (radians of link rotation);
its sign, and so the index, does not depend on that choice.

The **tangent stiffness** ``d f_x / d x`` at fixed ``y`` is the sensitivity of the
reaction of the tip-held-at-a-point problem: solve
``[[H, J^T], [J, 0]] [dtheta; dnu] = [0; e_x]`` (``nu = -F``), then ``d f_x/dx = -dnu_x``.

The bordered systems are solved by block elimination on the tridiagonal part (LAPACK
``dgttrf``/``dgttrs``, O(n)) plus a small Schur complement, with iterative refinement on
the full residual.  When the tridiagonal part is singular or nearly so (a passive joint
at zero load, a bifurcation point) it is shifted by a tiny multiple of its scale and the
refinement restores the exact solution of the unshifted bordered system.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import lapack
from scipy.optimize import brentq

from stiffchain.errors import ConvergenceError, InputError
from stiffchain.model.chain import Chain
from stiffchain.model.kinematics import tip_jacobian_theta

__all__ = [
    "StabilityReport",
    "bordered_solve",
    "constraint_rows",
    "lagrangian_hessian",
    "reduced_count",
    "reduced_eigenpair_near",
    "reduced_eigenvalue",
    "stability",
    "tangent_stiffness",
    "tridiagonal_eigenvalues",
]

FloatArray = NDArray[np.float64]
LoadingName = Literal["position", "roller", "free"]
REFINE_TOL = 1e-14  # relative residual at which refinement of a bordered solve stops
SHIFT = 1e-7  # relative shift of a singular tridiagonal block
NEUTRAL = 1e-11  # reduced eigenvalues above -NEUTRAL * |H| are neutral (rounding), not unstable


# --- the tridiagonal Hessian and the constraint rows ----------------------------------


def lagrangian_hessian(chain: Chain, theta: FloatArray, force: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Diagonal ``(n,)`` and off-diagonal ``(n-1,)`` of the Hessian of ``V`` in ``theta``.

    ``V = E - F . p``, so the load adds ``L_j (f_x cos theta_j + f_y sin theta_j)`` to
    the diagonal of ``D^T K D``; a compressive ``f_x < 0`` lowers it.

    Examples
    --------
    >>> chain = Chain.uniform(3, stiffness=2.0)
    >>> d, e = lagrangian_hessian(chain, np.zeros(3), np.array([-1.0, 0.0]))
    >>> d.tolist(), e.tolist()
    ([3.0, 3.0, 1.0], [-2.0, -2.0])
    """
    k = chain.joint_stiffness
    lengths = chain.link_lengths
    diag = k + lengths * (force[0] * np.cos(theta) + force[1] * np.sin(theta))
    diag[:-1] += k[1:]
    return diag, -k[1:]


def constraint_rows(chain: Chain, theta: FloatArray, loading: LoadingName) -> FloatArray:
    """Gradient rows ``(m, n)`` of the constraints of ``loading`` with respect to ``theta``."""
    jac = tip_jacobian_theta(chain.link_lengths, theta)
    if loading == "position":
        return jac
    if loading == "roller":
        return jac[1:]
    return np.zeros((0, theta.size))


def _tri_matvec(d: FloatArray, e: FloatArray, x: FloatArray) -> FloatArray:
    """``T x`` for the symmetric tridiagonal ``T`` and ``x`` of shape ``(n,)`` or ``(n, r)``."""
    y: FloatArray = (d * x.T).T
    if e.size:
        y[:-1] += (e * x[1:].T).T
        y[1:] += (e * x[:-1].T).T
    return y


# --- bordered solves ------------------------------------------------------------------


@dataclass(frozen=True)
class _Factor:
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


def _factor(d: FloatArray, e: FloatArray, shift: float = 0.0) -> _Factor | None:
    dd = d + shift
    if dd.size <= 2:
        dense = np.diag(dd) + np.diag(e, 1) + np.diag(e, -1)
        if abs(np.linalg.det(dense)) <= 1e-300 * max(1.0, float(np.max(np.abs(dense)))):
            return None
        empty = np.zeros(0)
        inverse = np.asarray(np.linalg.inv(dense), dtype=np.float64).ravel()
        return _Factor(d, e, (empty, inverse, empty, empty, np.ones(dd.size, dtype=np.int32)), shift)
    dl, dd, du, du2, ipiv, info = lapack.dgttrf(e, dd, e)
    if info != 0 or not np.all(np.isfinite(dd)):
        return None
    return _Factor(d, e, (dl, dd, du, du2, ipiv), shift)


def _scale(d: FloatArray, e: FloatArray) -> float:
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
    scale = _scale(d, e)
    for shift in (0.0, SHIFT * scale, -SHIFT * scale * 3.0):
        fac = _factor(d, e, shift)
        if fac is None:
            continue
        solved = _solve_with(
            fac, c, r, corner, f, g, m, refine=8 if shift == 0.0 else 60, check=check or shift != 0.0
        )
        if solved is not None:
            return solved
    raise ConvergenceError(f"the bordered (KKT) matrix of size {d.size + m} is singular to working precision")


def _solve_with(
    fac: _Factor,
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
    tnorm = _scale(fac.d, fac.e)
    cnorm = _amax(c)
    previous = np.inf
    for _ in range(refine + 1):
        rf = f2 - _tri_matvec(fac.d, fac.e, x) - c @ z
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
            return None if err > 1e-10 else (x.reshape(f.shape), z.reshape(g.shape))
        previous = err
        dx, dz = apply(rf, rg)
        x, z = x + dx, z + dz
    else:
        if err > 1e-10:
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


def _count_below(d: FloatArray, e: FloatArray, mu: float) -> int:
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


def _schur(d: FloatArray, e: FloatArray, b: FloatArray, mu: float) -> FloatArray:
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


def reduced_count(d: FloatArray, e: FloatArray, b: FloatArray, mu: float = 0.0) -> int:
    """Number of eigenvalues of the reduced Hessian ``Z^T T Z`` below ``mu``.

    Parameters
    ----------
    d, e : (n,), (n-1,)
        The tridiagonal ``T``.
    b : (m, n)
        Constraint rows, full row rank; ``Z`` spans their null space.
    mu : float
    """
    m = b.shape[0]
    if m == 0:
        return _count_below(d, e, mu)
    scale = _scale(d, e)
    for nudge in (0.0, 1e-13, -1e-13, 1e-11):
        shifted = mu + nudge * scale
        s = _schur(d, e, b, shifted)
        if np.all(np.isfinite(s)):
            positive = int(np.sum(np.linalg.eigvalsh(s) > 0.0))
            return int(_count_below(d, e, shifted) + positive - m)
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
    scale = _scale(d, e)
    for j in range(len(poles) - 1):
        lo, hi = float(poles[j]), float(poles[j + 1])
        position = j  # 0-based ascending eigenvalue of S that crosses zero in (lo, hi)
        width = hi - lo
        if width <= 4e-15 * scale:
            continue
        delta = max(1e-9 * width, 4e-15 * scale)

        def crossing(mu: float, position: int = position) -> float:
            s = _schur(d, e, b, mu)
            return float(np.linalg.eigvalsh(s)[position])

        a, c = lo + delta, hi - delta
        fa = crossing(a)
        if fa >= 0.0:
            return lo
        fc = crossing(c)
        if fc <= 0.0:
            continue
        root: float = brentq(crossing, a, c, xtol=4e-15 * scale, rtol=8.9e-16, maxiter=200)
        return root
    return float(poles[-1])


def _project(b: FloatArray, x: FloatArray) -> FloatArray:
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
    scale = _scale(d, e)
    x = _project(b, vector)
    norm = float(np.linalg.norm(x))
    if norm == 0.0:
        return None
    x /= norm
    mu = float(x @ _tri_matvec(d, e, x))
    previous = np.inf
    for _ in range(10):
        r = _project(b, _tri_matvec(d, e, x)) - mu * x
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
        x = _project(b, y / norm)
        x /= float(np.linalg.norm(x))
        mu = float(x @ _tri_matvec(d, e, x))
    else:
        return None
    rn = float(np.linalg.norm(_project(b, _tri_matvec(d, e, x)) - mu * x))
    if rn > 1e-10 * scale:
        return None
    eps = 1e-9 * abs(mu) + 1e-12 * scale + 2.0 * rn
    if reduced_count(d, e, b, mu - eps) != 0:
        return None
    return mu, x


# --- the report ---------------------------------------------------------------------


@dataclass(frozen=True)
class StabilityReport:
    """Stability of one equilibrium.

    Attributes
    ----------
    index : int
        Negative eigenvalues of the reduced Hessian (0 = stable); eigenvalues within
        ``NEUTRAL * |H|`` of zero (a bifurcation point itself) are neutral, not counted.
    min_eigenvalue : float
        Smallest reduced-Hessian eigenvalue (metric of ``theta``).
    tangent_stiffness : float
        ``d f_x / d x`` at fixed ``y``; ``inf`` for a straight chain, which cannot
        shorten to first order.
    eigenvector : (n,) or None
        Unit eigenvector (in ``theta``) of ``min_eigenvalue`` when the Rayleigh-quotient
        path found it (a warm start for the next point of a path).
    """

    index: int
    min_eigenvalue: float
    tangent_stiffness: float
    eigenvector: FloatArray | None = None


def tangent_stiffness(chain: Chain, theta: FloatArray, force: FloatArray) -> float:
    """``d f_x / d x`` at fixed ``y`` of the equilibrium ``(theta, force)``.

    Positive when the chain resists shortening; ``inf`` when ``dx/dtheta = 0`` (a
    straight chain has no first-order shortening).
    """
    d, e = lagrangian_hessian(chain, theta, force)
    jac = constraint_rows(chain, theta, "position")
    if float(np.max(np.abs(jac[0]))) <= 1e-13 * float(np.max(chain.link_lengths)):
        return float("inf")
    rhs = np.array([1.0, 0.0])
    try:
        _, dnu = bordered_solve(d, e, jac.T, jac, np.zeros((2, 2)), np.zeros(theta.size), rhs)
    except ConvergenceError:
        return float("nan")
    return float(-dnu[0])


def stability(
    chain: Chain,
    theta: FloatArray,
    force: FloatArray,
    loading: LoadingName,
    *,
    eigenvalue: bool = True,
    guess: FloatArray | None = None,
    stiffness: bool = True,
) -> StabilityReport:
    """Index, smallest reduced eigenvalue and tangent stiffness of an equilibrium.

    Parameters
    ----------
    chain
    theta : (n,)
        Absolute link angles of the equilibrium.
    force : (2,)
        Tip force ``(fx, fy)`` (applied or reaction).
    loading : {"position", "roller", "free"}
        Decides the constraint set on which the energy is tested.
    eigenvalue
        Compute the smallest reduced eigenvalue (``nan`` otherwise).
    stiffness
        Compute the tangent stiffness (``nan`` otherwise; a path follower has it from
        its tangent).
    guess : (n,), optional
        A nearby eigenvector (from the previous point of a path): Rayleigh-quotient
        iteration from it is cheaper; the full bracketing is the fallback.

    Examples
    --------
    The three-link chain with a pinned base buckles at ``P = k/L``:

    >>> chain = Chain.uniform(3, stiffness=1.0, base_stiffness=0.0)
    >>> stability(chain, np.zeros(3), np.array([-0.9, 0.0]), "roller").index
    0
    >>> stability(chain, np.zeros(3), np.array([-1.1, 0.0]), "roller").index
    1
    """
    d, e = lagrangian_hessian(chain, theta, force)
    b = constraint_rows(chain, theta, loading)
    if loading == "position" and float(np.max(np.abs(b[0]))) <= 1e-13 * float(np.max(chain.link_lengths)):
        b = b[1:]  # straight: x is stationary, only y constrains to first order
    mu, vector = float("nan"), None
    verified = False  # True when no reduced eigenvalue lies below mu (minus a margin)
    if eigenvalue and chain.n > b.shape[0]:
        near = reduced_eigenpair_near(d, e, b, guess) if guess is not None else None
        if near is None:
            mu = reduced_eigenvalue(d, e, b, 1)
            if chain.n > 2:
                near = reduced_eigenpair_near(d, e, b, _inverse_start(d, e, b, mu))
        if near is not None:
            mu, vector = near
            verified = True
    scale = _scale(d, e)
    neutral = NEUTRAL * scale  # eigenvalues above -neutral count as zero, not unstable
    margin = 2e-9 * abs(mu) + 2e-10 * scale
    # a verified smallest eigenvalue above the margin proves the index is 0 (no count needed)
    index = 0 if verified and mu - margin > -neutral else reduced_count(d, e, b, -neutral)
    kt = tangent_stiffness(chain, theta, force) if stiffness else float("nan")
    return StabilityReport(index=index, min_eigenvalue=mu, tangent_stiffness=kt, eigenvector=vector)


def _inverse_start(d: FloatArray, e: FloatArray, b: FloatArray, mu: float) -> FloatArray:
    """One step of inverse iteration at a shift just below ``mu``: a start vector for it."""
    shift = mu - 1e-6 * (abs(mu) + _scale(d, e) * 1e-6)
    x = np.ones(d.size) + np.linspace(0.0, 1.0, d.size)
    try:
        m = b.shape[0]
        y, _ = bordered_solve(d - shift, e, b.T, b, np.zeros((m, m)), x, np.zeros(m))
    except ConvergenceError:
        return x
    return y
