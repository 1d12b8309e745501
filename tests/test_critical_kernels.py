"""The critical-force kernels: compiled (numba) and numpy paths give the same modes, checks included.

The numpy path is the reference; the compiled kernels (:mod:`stiffchain.linalg.compiled`) must
agree with it on random chains of every tip condition, and both with the dense symmetric
eigensolve of the same operator.  Also: the small-chain dense path, the lean import, and
the BLAS thread limit that leaves the caller's setting as it was.
"""

from __future__ import annotations

import itertools
import subprocess
import sys
from collections.abc import Iterator

import numpy as np
import pytest

from stiffchain import Chain, buckling, critical_force
from stiffchain.critical.modes import _eigenpairs, _eigenvalues, paper_matrices
from stiffchain.linalg import compiled
from stiffchain.linalg.flexibility import flexibility_operator, operator_of
from stiffchain.linalg.lanczos import largest_eigenpairs
from stiffchain.linalg.threads import blas_threads, one_blas_thread
from stiffchain.model.chain import TipCondition
from stiffchain.model.shapes import label_of_runs


@pytest.fixture
def numpy_path(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(compiled.KERNEL_ENV, "numpy")


@pytest.fixture
def compiled_path(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    pytest.importorskip("numba")
    monkeypatch.setenv(compiled.KERNEL_ENV, "numba")
    monkeypatch.setattr(compiled, "WARM_MIN_LINKS", 0)
    assert compiled.load(10) is not None
    yield


def random_chain(rng: np.random.Generator, n: int, tip: TipCondition, passive: int | None) -> Chain:
    k = rng.uniform(0.2, 5.0, n)
    if passive is not None:
        k[passive] = 0.0
    return Chain(rng.uniform(0.3, 3.0, n), k, tip=tip)


CASES: list[tuple[TipCondition, int | None]] = [
    ("free", None),
    ("roller", None),
    ("roller", 0),
    ("roller", 7),
]


@pytest.mark.parametrize(("tip", "passive"), CASES)
def test_compiled_product_is_the_operator(
    compiled_path: None, tip: TipCondition, passive: int | None
) -> None:
    rng = np.random.default_rng(3)
    for n in (2, 9, 500):
        op = flexibility_operator(random_chain(rng, n, tip, passive if passive is None or passive < n else 0))
        kernels = compiled.load(n)
        assert kernels is not None
        product = op.fused_product(kernels)
        z = rng.standard_normal(op.dim)
        out = np.empty(op.dim)
        reference = op.matvec(z)
        alpha = product(z, out)
        assert np.max(np.abs(out - reference)) <= 1e-13 * np.max(np.abs(reference))
        assert alpha == pytest.approx(float(z @ reference), rel=1e-12)
        with pytest.raises(ValueError, match="entries expected"):
            product(z[:-1], out)  # the loops do not check bounds: the wrapper does


def describe(chain: Chain) -> tuple[float, float, float, float, str, int, int]:
    mode = buckling(chain, modes=1).modes[0]
    assert mode.status == 0
    return (
        mode.load,
        mode.tip_reaction,
        mode.energy_factor,
        mode.postbuckling_slope,
        mode.shape,
        mode.half_waves,
        mode.index,
    )


@pytest.mark.parametrize(("tip", "passive"), CASES)
def test_compiled_and_numpy_paths_agree(
    monkeypatch: pytest.MonkeyPatch, tip: TipCondition, passive: int | None
) -> None:
    """Forces to 1e-12, reactions, energy factors and slopes to 1e-8, shapes and indices exactly."""
    pytest.importorskip("numba")
    rng = np.random.default_rng(11)
    for n in (300, 2000):
        chain = random_chain(rng, n, tip, passive)
        monkeypatch.setenv(compiled.KERNEL_ENV, "numpy")
        reference = describe(chain)
        numpy_result = buckling(chain, modes=1)
        monkeypatch.setenv(compiled.KERNEL_ENV, "numba")
        monkeypatch.setattr(compiled, "WARM_MIN_LINKS", 0)
        fast = describe(chain)
        fast_result = buckling(chain, modes=1)
        assert "compiled" in fast_result.solver and "compiled" not in numpy_result.solver
        assert fast[0] == pytest.approx(reference[0], rel=1e-12)
        for a, b in zip(fast[1:4], reference[1:4], strict=True):
            assert a == pytest.approx(b, rel=1e-8, abs=1e-12 * abs(reference[0]))
        assert fast[4:] == reference[4:]
        assert fast_result.max_residual <= 1e-12
        # the same mode shape, sign convention included
        shapes = fast_result.modes[0].joint_angles, numpy_result.modes[0].joint_angles
        assert np.max(np.abs(shapes[0] - shapes[1])) <= 1e-9


@pytest.mark.parametrize(("tip", "passive"), CASES)
def test_compiled_operator_arrays_are_the_numpy_ones(
    compiled_path: None, monkeypatch: pytest.MonkeyPatch, tip: TipCondition, passive: int | None
) -> None:
    """The one-kernel rescaling and build: the numpy path's arrays, the smooth start guess too."""
    rng = np.random.default_rng(21)
    for n in (2, 9, 500):
        chain = random_chain(rng, n, tip, passive if passive is None or passive < n else n - 1)
        for units in ((1.0, 1.0), (0.37, 4.1)):
            fast = operator_of(chain.link_lengths, chain.joint_stiffness, chain.tip, *units)
            monkeypatch.setenv(compiled.KERNEL_ENV, "numpy")
            reference = operator_of(chain.link_lengths, chain.joint_stiffness, chain.tip, *units)
            monkeypatch.setenv(compiled.KERNEL_ENV, "numba")
            assert fast.passive == reference.passive and reference.guess is None
            for a, b in (
                (fast.link_lengths, reference.link_lengths),
                (fast.inv_sqrt_k, reference.inv_sqrt_k),
                (fast.weights, reference.weights),
                (fast.normal, reference.normal),
                (fast.start_guess(), reference.start_guess()),
            ):
                assert (a is None) == (b is None)
                if a is not None and b is not None:
                    np.testing.assert_allclose(a, b, rtol=1e-14, atol=0.0)
            # the units' own effect: lengths / L_unit and k / k_unit give H (k_unit / L_unit)
            plain = operator_of(chain.link_lengths, chain.joint_stiffness, chain.tip)
            z = rng.standard_normal(plain.dim)
            expected = plain.matvec(z) * (units[1] / units[0])
            np.testing.assert_allclose(
                fast.matvec(z), expected, rtol=0.0, atol=1e-13 * np.abs(expected).max()
            )


@pytest.mark.parametrize(("tip", "passive"), CASES)
def test_fused_lanczos_steps_carry_the_constraint_and_check_the_ritz_vector(
    compiled_path: None, tip: TipCondition, passive: int | None
) -> None:
    """Start, step and Ritz check against the operator in numpy: carries ``d . v``, residual recomputed."""
    rng = np.random.default_rng(9)
    chain = random_chain(rng, 400, tip, passive)
    op = flexibility_operator(chain)
    kernels = compiled.load(chain.n)
    assert kernels is not None
    fused = op.fused_steps(kernels)
    if op.normal is not None:
        d = op.normal
    elif op.weights is not None:
        d = op.weights * op.inv_sqrt_k
    else:
        d = np.zeros(op.dim)
    row = rng.random(op.dim)
    guess = op.start_guess()
    expected = (row - 0.5) / np.linalg.norm(row - 0.5) + guess / np.linalg.norm(guess)
    size, carry = fused.start(row)
    np.testing.assert_allclose(row, expected, rtol=0.0, atol=1e-15 * np.abs(expected).max())
    assert size == pytest.approx(np.linalg.norm(expected), rel=1e-14)
    assert carry == pytest.approx(float(d @ row), rel=1e-12, abs=1e-15 * size)
    # one step from a projected (valid) vector and an arbitrary previous one
    v, prev = rng.standard_normal(op.dim), rng.standard_normal(op.dim)
    v_norm, prev_norm, beta = 2.0 * np.linalg.norm(v), 0.5 * np.linalg.norm(prev), 0.3
    w, out = np.empty(op.dim), np.empty(op.dim)
    alpha, beta_next, carry_next = fused.iteration(v, v_norm, float(d @ v), prev, prev_norm, beta, w, out)
    hv = op.matvec(v / v_norm)
    reference = hv - (v / v_norm) @ hv * (v / v_norm) - beta * prev / prev_norm
    assert alpha == pytest.approx(float((v / v_norm) @ hv), rel=1e-12)
    np.testing.assert_allclose(out, reference, rtol=0.0, atol=1e-12 * np.abs(reference).max())
    assert beta_next == pytest.approx(float(np.linalg.norm(reference)), rel=1e-12)
    assert carry_next == pytest.approx(float(d @ out), rel=1e-10, abs=1e-13 * beta_next)
    # the Ritz check: x = coefficients @ rows, normalised, and its residual recomputed
    rows = rng.standard_normal((3, op.dim))
    coefficients = rng.standard_normal(3)
    value = 0.8
    x = np.empty(op.dim)
    residual = fused.ritz(rows, coefficients, rows @ d, value, x, w)
    plain = coefficients @ rows
    np.testing.assert_allclose(x, plain / np.linalg.norm(plain), rtol=1e-12, atol=1e-15)
    exact = np.linalg.norm(op.matvec(x) - value * x) / value
    assert residual == pytest.approx(float(exact), rel=1e-10)
    with pytest.raises(ValueError, match="entries expected"):
        fused.ritz(rows[:, :-1], coefficients, rows @ d, value, x, w)


def test_workspace_is_reused_and_never_shared(compiled_path: None) -> None:
    """A kept workspace gives the same answer again, and the pair returned does not live in it."""
    from stiffchain.linalg import lanczos

    chain = random_chain(np.random.default_rng(2), 3000, "roller", None)
    lanczos.release_workspace()
    first = buckling(chain, modes=1).modes[0]
    kept = list(lanczos._spare)
    assert len(kept) == 1 and kept[0].shape[1] == chain.n
    again = buckling(chain, modes=1).modes[0]
    assert lanczos._spare[0] is kept[0]  # taken and given back
    assert again.load == first.load and np.array_equal(again.joint_angles, first.joint_angles)
    assert not np.shares_memory(again.joint_angles, kept[0])
    lanczos.release_workspace()
    assert lanczos._spare == []


def test_the_start_guess_only_shortens_the_run(numpy_path: None) -> None:
    """The random start alone and with the smooth guess: the same pair, the guess never slower."""
    rng = np.random.default_rng(6)
    for tip, passive in CASES:
        op = flexibility_operator(random_chain(rng, 3000, tip, passive))
        plain = largest_eigenpairs(op.matvec, op.dim, 1)
        guessed = largest_eigenpairs(op.matvec, op.dim, 1, guess=op.start_guess())
        assert guessed.values[0] == pytest.approx(plain.values[0], rel=1e-13)
        assert guessed.matvecs <= plain.matvecs and guessed.residuals[0] <= 1e-13
        assert abs(float(guessed.vectors[:, 0] @ plain.vectors[:, 0])) == pytest.approx(1.0, abs=1e-12)


def test_local_reorthogonalisation_finds_the_largest_pair() -> None:
    """One pair without full reorthogonalisation: the top of a spectrum with a close second."""
    rng = np.random.default_rng(5)
    values = np.concatenate([[1.0, 1.0 - 1e-6], rng.uniform(0.0, 0.9, 3000)])
    found = largest_eigenpairs(lambda x: values * x, values.size, 1, max_basis=300)
    assert found.values[0] == pytest.approx(1.0, rel=1e-12) and found.residuals[0] <= 1e-12


@pytest.mark.parametrize("tip", ["free", "roller"])
def test_dense_small_chain_path_matches_the_paper_reference(numpy_path: None, tip: TipCondition) -> None:
    """Small chains go through the dense flexibility matrix: every force against B^-1 A's."""
    rng = np.random.default_rng(8)
    for n in (2, 3, 10, 40):
        chain = random_chain(rng, n, tip, None)
        a, b = paper_matrices(chain)
        lam = np.linalg.eigvals(np.linalg.solve(b, a)).real
        lam = np.sort(lam[lam < -1e-12 * np.max(np.abs(lam))])
        reference = np.sort(-1.0 / lam)
        result = buckling(chain)
        assert result.status == 0
        np.testing.assert_allclose(result.forces, reference, rtol=1e-9)
        assert critical_force(chain) == pytest.approx(reference[0], rel=1e-12)


def test_dense_flexibility_matrix_equals_the_operator() -> None:
    rng = np.random.default_rng(4)
    for tip, passive in CASES:
        assert tip in ("free", "roller")
        for n in (2, 5, 12):
            op = flexibility_operator(
                random_chain(rng, n, tip, passive if passive is None or passive < n else 0)
            )
            by_products = op.matvec(np.eye(op.dim))
            np.testing.assert_allclose(
                op.dense(), 0.5 * (by_products + by_products.T), rtol=1e-14, atol=1e-15
            )


def test_direct_lapack_calls_give_the_wrappers_numbers() -> None:
    """The eigen-solves of the small-chain path call LAPACK's gufunc directly: bit for bit
    ``np.linalg``'s results, and the wrapper's outcome (an error or nan) for a matrix that is not finite."""
    rng = np.random.default_rng(12)
    for n in (1, 2, 9, 30):
        a = rng.standard_normal((n, n)) * 10.0 ** rng.uniform(-5, 5)
        h = a + a.T
        assert np.array_equal(_eigenvalues(h), np.linalg.eigvalsh(h))
        values, vectors = _eigenpairs(h)
        reference = np.linalg.eigh(h)
        assert np.array_equal(values, reference.eigenvalues)
        assert np.array_equal(vectors, reference.eigenvectors)
    with pytest.raises(np.linalg.LinAlgError):
        _eigenvalues(np.full((3, 3), np.nan))
    with pytest.raises(np.linalg.LinAlgError):
        _eigenpairs(np.full((3, 3), np.nan))
    infinite = np.eye(3)
    infinite[0, 1] = infinite[1, 0] = np.inf
    assert np.isnan(_eigenvalues(infinite)).all() == np.isnan(np.linalg.eigvalsh(infinite)).all()


def test_kernel_setting_follows_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    """The parsed setting is cached but read again whenever the variable changes."""
    monkeypatch.setenv(compiled.KERNEL_ENV, "numpy")
    assert not compiled.enabled()
    monkeypatch.setenv(compiled.KERNEL_ENV, " NumPy ")
    assert not compiled.enabled()
    monkeypatch.setenv(compiled.KERNEL_ENV, "numba")
    assert compiled.enabled()
    monkeypatch.delenv(compiled.KERNEL_ENV)
    assert compiled.enabled()
    monkeypatch.setenv(compiled.KERNEL_ENV, "numpy")
    assert compiled.load() is None
    for setting in ("numpy", "numba", ""):  # short chains keep the numpy path whatever the setting
        monkeypatch.setenv(compiled.KERNEL_ENV, setting)
        assert compiled.load(compiled.WARM_MIN_LINKS - 1) is None


def test_shape_label_counts_arcs_and_zigzags() -> None:
    """``label_of_runs`` against the rule written out: one ``U`` per run of two or more nodes,
    one ``Z`` in front for any single-node runs among several."""
    for size in range(6):
        for runs in itertools.product((1, 2, 3), repeat=size):
            arcs = sum(1 for r in runs if r >= 2)
            zigzag = "Z" if 1 in runs and len(runs) > 1 else ""
            expected = "straight" if not runs else (zigzag + "U" * arcs or "U")
            assert label_of_runs(list(runs)) == expected


def test_import_stays_lean() -> None:
    """``import stiffchain`` and the critical command's modules load no scipy.optimize or matplotlib."""
    code = (
        "import sys, stiffchain, stiffchain.cli.critical, stiffchain.linalg.bordered; "
        "from stiffchain import Chain, critical_force; critical_force(Chain.uniform(4)); "
        "heavy = ('scipy.optimize', 'matplotlib', 'scipy.sparse', 'numba'); "
        "print(sorted(m for m in heavy if m in sys.modules))"
    )
    out = subprocess.run(
        [sys.executable, "-X", "importtime", "-c", code], capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "[]", out.stdout
    imported = {line.rsplit("|", 1)[-1].strip() for line in out.stderr.splitlines() if "|" in line}
    assert "scipy.optimize" not in imported and "matplotlib" not in imported
    assert "stiffchain.continuation.tracer" not in imported


def test_lazy_names_are_all_there() -> None:
    import stiffchain

    assert set(stiffchain.__all__) <= set(dir(stiffchain))
    for name in stiffchain.__all__:
        assert getattr(stiffchain, name) is not None
    with pytest.raises(AttributeError, match="no_such_name"):
        stiffchain.no_such_name  # noqa: B018


def test_blas_limit_restores_the_callers_setting() -> None:
    threadpoolctl = pytest.importorskip("threadpoolctl")

    def blas() -> list[tuple[str, int]]:
        return sorted(
            (p["filepath"], p["num_threads"])
            for p in threadpoolctl.threadpool_info()
            if p["user_api"] == "blas"
        )

    before = blas()
    with blas_threads(1):
        inside = blas()
        assert all(threads == 1 for _, threads in inside)
    assert blas() == before
    with threadpoolctl.threadpool_limits(2, user_api="blas"):  # a user's own limit is kept too
        mine = blas()
        with blas_threads(1):
            pass
        assert blas() == mine
    assert blas() == before


def test_path_solvers_run_on_one_blas_thread_for_long_chains() -> None:
    """``one_blas_thread``: one thread inside a call on a long chain, the caller's pools
    untouched for a short one and restored after; every path solver wears it."""
    threadpoolctl = pytest.importorskip("threadpoolctl")
    from stiffchain import continuation
    from stiffchain.continuation import loaded

    def threads() -> list[int]:
        return [p["num_threads"] for p in threadpoolctl.threadpool_info() if p["user_api"] == "blas"]

    @one_blas_thread
    def seen(chain: object) -> list[int]:
        return threads()

    class Sized:
        def __init__(self, n: int) -> None:
            self.n = n

    with threadpoolctl.threadpool_limits(2, user_api="blas"):
        mine = threads()
        assert seen(Sized(100_000)) == [1] * len(mine)
        assert seen(Sized(10)) == mine  # a short chain's vectors are below OpenBLAS's threading size
        assert threads() == mine
    solvers = [continuation.curve, continuation.buckled_branches, continuation.bifurcation_branches]
    solvers += [continuation.solve_equilibrium, loaded.load_path, loaded.loaded_equilibrium]
    assert all(hasattr(solver, "__wrapped__") for solver in solvers)


def test_runs_of_all_columns_follow_the_shapes_rule() -> None:
    """The runs of all modes at once = model.shapes.half_wave_runs of each column, zeros and tiny entries."""
    from stiffchain.critical.modes import _half_wave_runs_of_columns
    from stiffchain.model.shapes import half_wave_runs

    rng = np.random.default_rng(0)
    for _ in range(1000):
        n, modes = int(rng.integers(1, 12)), int(rng.integers(1, 6))
        y = rng.standard_normal((n, modes)) * 10 ** rng.uniform(-5, 5, modes)
        for column in y.T:
            if rng.random() < 0.3:
                column[rng.integers(n)] = 0.0
            if rng.random() < 0.3:
                column[rng.integers(n)] = 1e-9 * np.abs(column).max() * rng.choice([0.5, 1.0, 2.0])
            if rng.random() < 0.05:
                column[:] = 0.0
        assert _half_wave_runs_of_columns(y) == [half_wave_runs(column) for column in y.T], y
