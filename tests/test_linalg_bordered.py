"""Bordered tridiagonal kernels: solve residuals (singular blocks too), inertia, reduced eigenvalues."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from numpy.typing import NDArray
from scipy.linalg import null_space

from stiffchain.errors import ConvergenceError
from stiffchain.linalg.bordered import (
    bordered_solve,
    count_below,
    factor_tridiagonal,
    inverse_iteration,
    reduced_count,
    reduced_eigenpair_near,
    reduced_eigenvalue,
    tri_matvec,
    tridiagonal_eigenvalues,
)

FloatArray = NDArray[np.float64]


def _dense(d: FloatArray, e: FloatArray) -> FloatArray:
    return np.asarray(np.diag(d) + np.diag(e, 1) + np.diag(e, -1), dtype=float)


def _relative_residual(
    d: FloatArray,
    e: FloatArray,
    c: FloatArray,
    r: FloatArray,
    corner: FloatArray,
    f: FloatArray,
    g: FloatArray,
) -> float:
    x, z = bordered_solve(d, e, c, r, corner, f, g)
    full = np.block([[_dense(d, e), c], [r, corner]])
    sol = np.concatenate([x, z])
    rhs = np.concatenate([f, g])
    return float(
        np.max(np.abs(full @ sol - rhs)) / (np.max(np.abs(full)) * np.max(np.abs(sol)) + np.max(np.abs(rhs)))
    )


@pytest.mark.parametrize(("n", "m"), [(n, m) for n in (1, 2, 3, 7, 50) for m in (0, 1, 2, 3) if m <= n])
def test_bordered_solve_residual_random(n: int, m: int) -> None:
    rng = np.random.default_rng(10 * n + m)
    d = 4.0 + rng.random(n)
    e = rng.normal(size=n - 1)
    b = rng.normal(size=(m, n))
    res = _relative_residual(d, e, b.T, b, np.zeros((m, m)), rng.normal(size=n), rng.normal(size=m))
    assert res < 1e-13


@pytest.mark.parametrize("n", [3, 6, 40])
def test_bordered_solve_singular_block(n: int) -> None:
    """A passive joint at no load: T = D^T K D with k_1 = 0 is singular; the border makes it regular."""
    k = np.ones(n)
    k[0] = 0.0
    d = k.copy()
    d[:-1] += k[1:]
    e = -k[1:]
    assert factor_tridiagonal(d, e) is None or abs(np.linalg.det(_dense(d, e))) < 1e-10
    lengths = np.ones(n)
    b = np.vstack([lengths * 1.0])  # the y row of a straight chain: sum(theta) held
    rng = np.random.default_rng(n)
    res = _relative_residual(d, e, b.T, b, np.zeros((1, 1)), rng.normal(size=n), np.array([0.3]))
    assert res < 1e-12


def test_bordered_solve_multiple_right_hand_sides() -> None:
    rng = np.random.default_rng(3)
    n, m, s = 9, 2, 3
    d, e = 3.0 + rng.random(n), rng.normal(size=n - 1)
    b = rng.normal(size=(m, n))
    f, g = rng.normal(size=(n, s)), rng.normal(size=(m, s))
    x, z = bordered_solve(d, e, b.T, b, np.zeros((m, m)), f, g)
    for j in range(s):
        xj, zj = bordered_solve(d, e, b.T, b, np.zeros((m, m)), f[:, j], g[:, j])
        assert_allclose(x[:, j], xj, rtol=1e-12, atol=1e-13)
        assert_allclose(z[:, j], zj, rtol=1e-12, atol=1e-13)


def test_bordered_solve_refuses_a_singular_matrix() -> None:
    """Both T and its border singular (a zero border row): no solution, a ConvergenceError."""
    d, e = np.array([1.0, 2.0, 1.0]), np.array([-1.0, -1.0])
    b = np.zeros((1, 3))
    with pytest.raises(ConvergenceError, match="singular"):
        bordered_solve(d, e, b.T, b, np.zeros((1, 1)), np.ones(3), np.ones(1))


@pytest.mark.parametrize(("n", "scale"), [(n, scale) for n in (2, 3) for scale in (1e-6, 1.0, 1e6)])
def test_a_zero_block_held_by_a_square_border(n: int, scale: float) -> None:
    """Every joint passive, no load (T = 0) and as many held freedoms as links (a pinned 2-link or
    clamped 3-link chain): the KKT matrix is regular, there is no reduced space, nothing below mu."""
    rng = np.random.default_rng(n)
    d, e = np.zeros(n), np.zeros(n - 1)
    for _ in range(5):
        b = scale * rng.normal(size=(n, n))
        f, g = rng.normal(size=n), rng.normal(size=n)
        x, z = bordered_solve(d, e, b.T, b, np.zeros((n, n)), f, g)
        exact = np.linalg.solve(
            np.block([[np.zeros((n, n)), b.T], [b, np.zeros((n, n))]]), np.concatenate([f, g])
        )
        assert_allclose(np.concatenate([x, z]), exact, rtol=1e-9, atol=1e-12 * np.max(np.abs(exact)))
        for mu in (-1.0, 0.0, 2.0):
            assert reduced_count(d, e, b, mu) == 0
            assert reduced_count(rng.normal(size=n), rng.normal(size=n - 1), b, mu) == 0


def test_tri_matvec_matches_dense() -> None:
    rng = np.random.default_rng(4)
    d, e = rng.normal(size=6), rng.normal(size=5)
    x = rng.normal(size=(6, 2))
    assert_allclose(tri_matvec(d, e, x), _dense(d, e) @ x, rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize("seed", range(5))
def test_counts_and_reduced_eigenvalues_match_dense(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n, m = 12, 1 + seed % 3
    d, e = rng.normal(size=n), rng.normal(size=n - 1)
    b = rng.normal(size=(m, n))
    full = np.linalg.eigvalsh(_dense(d, e))
    z = null_space(b)
    reduced = np.linalg.eigvalsh(z.T @ _dense(d, e) @ z)
    for mu in (-1.0, 0.0, 0.7):
        assert count_below(d, e, mu) == int(np.sum(full < mu))
        assert reduced_count(d, e, b, mu) == int(np.sum(reduced < mu))
    assert_allclose(tridiagonal_eigenvalues(d, e, 1, 3), full[:3], rtol=1e-12, atol=1e-12)
    for k in (1, 2):
        assert_allclose(reduced_eigenvalue(d, e, b, k), reduced[k - 1], rtol=1e-10, atol=1e-12)
    near = reduced_eigenpair_near(d, e, b, z @ np.linalg.eigh(z.T @ _dense(d, e) @ z)[1][:, 0])
    assert near is not None
    assert_allclose(near[0], reduced[0], rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("seed", range(6))
def test_inverse_iteration_finds_the_reduced_null_vector(seed: int) -> None:
    # a reduced matrix Z^T T Z made singular by shifting T by its smallest reduced eigenvalue:
    # the iteration next to 0 gives the dense null vector, and the border part closes T x + B^T psi = 0
    rng = np.random.default_rng(seed)
    n, m = 7, int(rng.integers(0, 3))
    scale = 10.0 ** rng.uniform(-4, 4)
    d, e = scale * rng.uniform(1.0, 3.0, n), scale * rng.uniform(-1.0, 1.0, n - 1)
    b = rng.normal(size=(m, n))
    z = null_space(b) if m else np.eye(n)
    w, v = np.linalg.eigh(z.T @ _dense(d, e) @ z)
    d = d - w[0]
    x, psi = inverse_iteration(d, e, b, np.zeros((m, m)), np.ones(n), -1e-9 * scale, 3)
    expected = z @ v[:, 0]
    assert_allclose(abs(float(x @ expected)), 1.0, atol=1e-12)
    assert_allclose(tri_matvec(d, e, x) + b.T @ psi, 0.0, atol=1e-7 * scale)
    with pytest.raises(ConvergenceError):
        inverse_iteration(d, e, b, np.zeros((m, m)), np.zeros(n), 0.0, 3)
