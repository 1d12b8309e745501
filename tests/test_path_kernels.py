"""The tracer's compiled path (numba kernels) against its numpy path: the same paths, the same numbers.

The numpy path is the reference; the compiled one (:mod:`stiffchain.continuation.fast`)
must give the same points, indices, eigenvalues, stiffness matrices and events to rounding.
Each kernel is also checked against the numpy function it replaces.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from numpy.testing import assert_allclose
from numpy.typing import NDArray

from stiffchain.continuation import buckled_branches, curve, kernels, trace_path
from stiffchain.continuation.tracer import make_tracer
from stiffchain.linalg.bordered import count_below
from stiffchain.mechanics.loading import lagrangian_hessian
from stiffchain.model.chain import Chain
from stiffchain.model.files import load_model
from stiffchain.results import Branch

numba = pytest.importorskip("numba")


@pytest.fixture
def compiled(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """Every chain of two links or more takes the compiled path."""
    monkeypatch.setenv(kernels.KERNEL_ENV, "numba")
    yield


def _numpy_path(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(kernels.KERNEL_ENV, "numpy")


def _same(a: Branch, b: Branch, tol: float = 1e-9) -> None:
    assert a.status == b.status and a.message == b.message
    assert len(a.points) == len(b.points)
    # (Newton counts may differ: Brent's minimisation at a quasi-buckling sees rounding-level
    # differences of the eigenvalue and takes another number of evaluations)
    for p, q in zip(a.points, b.points, strict=True):
        assert_allclose(q.joint_angles, p.joint_angles, atol=tol)
        assert_allclose(q.force, p.force, atol=tol * max(1.0, float(np.abs(p.force).max())))
        assert q.index == p.index
        assert q.shape == p.shape
        scale = max(1.0, abs(p.min_eigenvalue))
        assert abs(q.min_eigenvalue - p.min_eigenvalue) <= tol * scale
        assert q.residual <= 1e-13
        assert p.stiffness_matrix is not None and q.stiffness_matrix is not None
        finite = np.isfinite(p.stiffness_matrix)
        assert np.array_equal(finite, np.isfinite(q.stiffness_matrix))
        size = float(np.abs(p.stiffness_matrix[finite]).max(initial=1.0))
        assert_allclose(q.stiffness_matrix[finite], p.stiffness_matrix[finite], atol=tol * size)
    assert [e.kind for e in a.events] == [e.kind for e in b.events]
    for e, f in zip(a.events, b.events, strict=True):
        assert abs(e.fx - f.fx) <= tol * max(1.0, abs(e.fx)) and abs(e.dx - f.dx) <= tol


def _both(monkeypatch: pytest.MonkeyPatch, run: object) -> tuple[Branch, Branch]:
    assert callable(run)
    _numpy_path(monkeypatch)
    reference = run()
    monkeypatch.setenv(kernels.KERNEL_ENV, "numba")
    fast = run()
    return reference, fast


def test_the_tracer_takes_the_compiled_path_only_when_asked(monkeypatch: pytest.MonkeyPatch) -> None:
    chain = Chain.uniform(30, length=1.0 / 30, stiffness=30.0, base_stiffness=0.0)
    _numpy_path(monkeypatch)
    assert make_tracer(chain, "dx").fast is None
    monkeypatch.setenv(kernels.KERNEL_ENV, "numba")
    assert make_tracer(chain, "dx").fast is not None
    monkeypatch.delenv(kernels.KERNEL_ENV)
    assert make_tracer(chain, "dx").fast is None  # below MIN_LINKS: numba's start-up does not pay
    monkeypatch.setattr(kernels, "load", lambda: None)  # numba missing
    monkeypatch.setenv(kernels.KERNEL_ENV, "numba")
    assert make_tracer(chain, "dx").fast is None


def test_post_buckling_path_of_a_pinned_chain(monkeypatch: pytest.MonkeyPatch) -> None:
    """The elastica benchmark's path (bifurcation, stable buckled branch, targets)."""
    chain = Chain.uniform(80, length=1.0 / 80, stiffness=80.0, base_stiffness=0.0)
    targets = np.linspace(0.0, 0.5, 21)[1:]

    def run() -> Branch:
        return buckled_branches(chain, modes=1, dx_max=0.5, steps=20, targets=targets, signs=(1,))[0]

    reference, fast = _both(monkeypatch, run)
    _same(reference, fast)
    assert fast.points[-1].dx == pytest.approx(0.5, abs=1e-12)
    # the settling corrections skipped at rounding are counted: the step control sees the same
    assert fast.newton_iterations == reference.newton_iterations


def test_force_control_through_bifurcations(monkeypatch: pytest.MonkeyPatch) -> None:
    """The straight three-link chain under force control: index changes at -1 and -3 (refined)."""
    chain = load_model("paper-three-link").chain

    def run() -> Branch:
        return trace_path(chain, control="force", force_max=-3.5, steps=20)

    reference, fast = _both(monkeypatch, run)
    _same(reference, fast)
    assert [round(e.fx, 9) for e in fast.events if e.kind == "bifurcation"] == [-1.0, -3.0]


def test_imperfect_chains_with_folds_and_shape_changes(monkeypatch: pytest.MonkeyPatch) -> None:
    """Bent chains (folds, stability changes, shape changes, quasi-buckling) traced both ways."""
    rng = np.random.default_rng(7)
    for n in (4, 9, 40):
        q0 = 0.02 * rng.standard_normal(n)
        q0[0] = 0.0
        chain = Chain(rng.uniform(0.5, 1.5, n), np.append(0.0, rng.uniform(0.5, 2.0, n - 1)), q0, "roller")
        dx_max = 0.4 * chain.total_length

        def run(chain: Chain = chain, dx_max: float = dx_max) -> Branch:
            return trace_path(chain, control="dx", dx_max=dx_max, steps=30)

        reference, fast = _both(monkeypatch, run)
        _same(reference, fast)


def test_followed_curve_of_the_paper_chain(monkeypatch: pytest.MonkeyPatch) -> None:
    chain = load_model("paper-four-link").chain

    def run() -> Branch:
        return curve(chain, dx_max=1.5, points=16)

    reference, fast = _both(monkeypatch, run)
    _same(reference, fast)


def test_scale_invariance_of_the_compiled_path(compiled: None) -> None:
    """k -> c k, L -> c L: the same angles and index, forces times c^0 (k/L scales by 1)."""
    base = Chain.uniform(50, length=0.02, stiffness=50.0, base_stiffness=0.0)
    c = 7.0
    scaled = Chain.uniform(50, length=0.02 * c, stiffness=50.0 * c, base_stiffness=0.0)
    a = buckled_branches(base, modes=1, dx_max=0.3, steps=10, signs=(1,))[0]
    b = buckled_branches(scaled, modes=1, dx_max=0.3 * c, steps=10, signs=(1,))[0]
    assert len(a.points) == len(b.points)
    for p, q in zip(a.points, b.points, strict=True):
        assert_allclose(q.joint_angles, p.joint_angles, atol=1e-9)
        assert_allclose(q.force, p.force, atol=1e-8 * max(1.0, float(np.abs(p.force).max())))
        assert q.index == p.index


# ---------------------------------------------------------------- kernels one by one


def _random_chain(rng: np.random.Generator, n: int) -> Chain:
    q0 = 0.1 * rng.standard_normal(n)
    return Chain(rng.uniform(0.3, 2.0, n), rng.uniform(0.0, 3.0, n), q0, "roller")


def test_roller_state_is_the_residual_and_both_norms(compiled: None) -> None:
    rng = np.random.default_rng(3)
    for n in (2, 5, 300):
        chain = _random_chain(rng, n)
        tr = make_tracer(chain, "dx")
        assert tr.fast is not None
        theta = 0.3 * rng.standard_normal(n)
        nu, lam = float(rng.standard_normal()), float(rng.standard_normal())
        u = np.append(theta, nu)
        p = tr.fast.evaluate(theta, nu, lam)
        r = tr.problem.residual(u, lam)
        assert_allclose(p.r, r[:-1], rtol=0, atol=1e-12 * float(np.abs(r).max()))
        assert_allclose(p.y_gap, r[-1], atol=1e-13)
        assert_allclose(
            max(p.roller_norm, abs(p.y_gap) / chain.total_length),
            tr.problem.residual_norm(u, lam),
            rtol=1e-10,
        )
        potential, nus = tr.potential(u, lam)
        core = max(p.core_norm, abs(p.y_gap) / chain.total_length)
        assert_allclose(core, potential.residual_norm(theta, nus), rtol=1e-9)
        assert_allclose([p.tip_x, p.tip_y], potential.tip(theta), rtol=0, atol=1e-14 * chain.total_length)
        assert_allclose(p.s, np.sin(theta), atol=1e-16)
        assert_allclose(p.c, np.cos(theta), atol=1e-16)


def test_factorisation_inertia_and_solves(compiled: None) -> None:
    """L D L^T of the roller Hessian: its inertia is the Sturm count, its solves those of T."""
    loaded = kernels.load()
    assert loaded is not None
    rng = np.random.default_rng(11)
    for n in (3, 17, 200):
        chain = _random_chain(rng, n)
        theta = 0.4 * rng.standard_normal(n)
        force = np.array([-3.0 * rng.uniform(), rng.standard_normal()])
        d, e = lagrangian_hessian(chain, theta, force)
        dense = np.diag(d) + np.diag(e, 1) + np.diag(e, -1)
        for shift in (0.0, float(np.median(d)) + 0.1234, -1.0):
            inv, mult = np.empty(n), np.empty(n - 1)
            b = rng.standard_normal((n, 3))
            x = np.empty_like(b)
            negative, growth, ok = loaded["ldl_factor_solve"](
                d, np.ascontiguousarray(e), shift, inv, mult, None, b.T.copy(), x
            )
            assert ok and np.isfinite(growth)
            assert negative == count_below(d, e, shift)
            assert_allclose((dense - shift * np.eye(n)) @ x, b, atol=1e-8 * growth * float(np.abs(x).max()))
        # the fused Hessian + factor + solve gives the same
        s, c = np.sin(theta), np.cos(theta)
        dd, inv, mult = np.empty(n), np.empty(n), np.empty(n - 1)
        lengths = chain.link_lengths
        f = rng.standard_normal(n)
        want = np.linalg.solve(dense, np.column_stack([lengths * c, lengths * s, f]))
        jy, jx, border, y = np.empty(n), np.empty(n), np.empty((n, 2)), np.empty(n)
        jx_neg, sizes, products = np.empty(n), np.empty(5), np.empty((2, 2))
        for rhs, solved in ((f, y), (None, None)):
            negative, growth, ok, size, _scale = loaded["roller_factor"](
                *(s, c, lengths, chain.joint_stiffness, force[0], force[1], rhs),
                *(dd, inv, mult, jy, jx, jx_neg, border, solved, sizes, products),
            )
            assert ok
            assert np.array_equal(jx_neg, -jx)
            columns = np.column_stack([lengths * c, lengths * s])
            gram = columns.T @ columns
            expected = [*np.abs(columns).max(axis=0), gram[0, 0], gram[1, 1], gram[0, 1]]
            assert_allclose(sizes, expected, rtol=1e-13)
            cross = columns.T @ want[:, :2]
            assert_allclose(products, cross, rtol=1e-7, atol=1e-9 * float(np.abs(cross).max()))
            assert_allclose(dd, d, rtol=1e-14, atol=1e-14)
            assert_allclose(jy, lengths * c, rtol=1e-15)
            assert_allclose(jx, lengths * s, rtol=1e-15)
            assert negative == count_below(d, e, 0.0)
            assert_allclose(border, want[:, :2], rtol=1e-7, atol=1e-9 * float(np.abs(want).max()))
            assert size == pytest.approx(float(np.abs(d).max() + 2 * np.abs(e).max()))
        assert_allclose(y, want[:, 2], rtol=1e-7, atol=1e-9 * float(np.abs(want).max()))
        # the vector column and the row columns are the same solve, to the bit
        shift = float(np.median(d)) + 0.1234
        b = rng.standard_normal((n, 3))
        rows_only = np.empty((n, 3))
        two = loaded["ldl_factor_solve"](
            d, np.ascontiguousarray(e), shift, inv, mult, None, b.T.copy(), rows_only
        )
        out = np.empty((n, 3))
        one = loaded["ldl_factor_solve"](
            d, np.ascontiguousarray(e), shift, inv, mult, b[:, 0].copy(), b[:, 1:].T.copy(), out
        )
        assert one == two and np.array_equal(out, rows_only)
    # a zero pivot is refused (the caller takes LAPACK's pivoted path)
    inv, mult = np.empty(2), np.empty(1)
    _, growth, ok = loaded["ldl_factor_solve"](
        np.array([0.0, 1.0]), np.array([1.0]), 0.0, inv, mult, None, np.ones((1, 2)), np.empty((2, 1))
    )
    assert not ok and growth == np.inf


def test_unsafe_factors_fall_back_to_the_numpy_solves(monkeypatch: pytest.MonkeyPatch) -> None:
    """With every factorisation judged unsafe the compiled path hands each solve to LAPACK's
    pivoted one (as near a singular Hessian) and still traces the same path."""
    from stiffchain.continuation import fast

    chain = load_model("paper-three-link").chain

    def run() -> Branch:
        return trace_path(chain, control="force", force_max=-3.5, steps=12)

    reference, _ = _both(monkeypatch, run)
    monkeypatch.setattr(fast, "GROWTH_LIMIT", 0.0)
    _same(reference, run())


def test_sincos_within_one_unit_of_libm(compiled: None) -> None:
    """The vectorised sin/cos: within 1 ulp of numpy's on every range the angles of a path take,
    exact at 0 and at multiples of pi/2, and libm's values beyond its range (or for nan)."""
    loaded = kernels.load()
    assert loaded is not None
    rng = np.random.default_rng(5)
    for scale in (1e-8, 1.0, np.pi, 50.0, 1e4):
        x = scale * (2.0 * rng.random(20_000) - 1.0)
        s, c = np.empty(x.size), np.empty(x.size)
        assert loaded["sincos"](x, s, c)
        assert np.all(np.abs(s - np.sin(x)) <= np.spacing(np.abs(np.sin(x))) + 1e-300)
        assert np.all(np.abs(c - np.cos(x)) <= np.spacing(np.abs(np.cos(x))))
    special = np.array([0.0, -0.0, np.pi / 2, -np.pi, 3 * np.pi / 2, 1e-300])
    s, c = np.empty(special.size), np.empty(special.size)
    loaded["sincos"](special, s, c)
    assert_allclose(s, np.sin(special), rtol=0, atol=1e-16)
    assert_allclose(c, np.cos(special), rtol=0, atol=1e-16)
    assert not loaded["sincos"](np.array([0.5, 2e5]), np.empty(2), np.empty(2))
    assert not loaded["sincos"](np.array([np.nan]), np.empty(1), np.empty(1))
    # the state kernel falls back to libm there: nan stays nan, a huge angle is right
    chain = Chain.uniform(3)
    tr = make_tracer(chain, "dx")
    assert tr.fast is not None
    p = tr.fast.evaluate(np.array([0.1, 3e5, 0.2]), 0.0, 0.0)
    assert_allclose(p.s, np.sin([0.1, 3e5, 0.2]), rtol=0, atol=1e-15)


def test_lateral_runs_are_the_shape_labels_runs(compiled: None) -> None:
    """The shape kernel gives numpy's half-wave runs: random shapes, zigzags, a straight chain."""
    from stiffchain.model.shapes import half_wave_runs

    loaded = kernels.load()
    assert loaded is not None
    rng = np.random.default_rng(5)
    n = 400
    lengths = rng.uniform(0.5, 1.5, n)
    cases = [
        0.3 * np.sin(np.linspace(0.0, 2.0 * np.pi * rng.uniform(0.5, 4.0), n)) + 1e-3 * rng.standard_normal(n)
        for _ in range(20)
    ]
    cases += [0.01 * np.where(np.arange(n) % 2 == 0, 1.0, -1.0), np.zeros(n), np.full(n, 0.2)]
    for theta in cases:
        jy, jx = lengths * np.cos(theta), lengths * np.sin(theta)
        xs, ys = np.cumsum(jy), np.cumsum(jx)
        chord = np.array([xs[-1], ys[-1]]) / np.hypot(xs[-1], ys[-1])
        want = half_wave_runs(ys[:-1] * chord[0] - xs[:-1] * chord[1])
        runs = np.empty(n, dtype=np.int64)
        count = loaded["lateral_runs"](jy, jx, 1e-9, np.empty(n - 1), runs)
        assert runs[:count].tolist() == want


def test_eigenvector_extrapolation_only_along_one_chain(compiled: None) -> None:
    """The eigenvector guess is extrapolated from the inverse-stepped vectors of its chain (the
    secant through two, the parabola through three) only when the guess is the vector the last
    stability test returned; else the guess itself."""
    from stiffchain.continuation.fast import Seed

    chain = Chain.uniform(30, length=1.0 / 30, stiffness=30.0, base_stiffness=0.0)
    fast = make_tracer(chain, "dx").fast
    assert fast is not None
    grid = np.linspace(0.0, 1.0, 30)

    def along(c: float) -> NDArray[np.float64]:  # a vector quadratic in the control
        return np.asarray(1.0 + c * grid + (c * c) * np.cos(3.0 * grid))

    first, second, third, accepted = along(0.1), along(0.2), along(0.35), along(0.4)
    fast.seeds = [Seed(0.2, second), Seed(0.35, third)]
    fast.newest = third
    assert_allclose(fast.extrapolated(third, 0.5), third + 1.0 * (third - second), rtol=1e-15)
    fast.seeds = [Seed(0.1, first), *fast.seeds]
    assert_allclose(fast.extrapolated(third, 0.5), along(0.5), rtol=1e-13)  # exact for a parabola
    fast.newest = accepted  # the last vector accepted as it started: not extrapolated from
    assert_allclose(fast.extrapolated(accepted, 0.5), along(0.5), rtol=1e-13)
    other = accepted.copy()
    assert fast.extrapolated(other, 0.5) is other  # not the last test's vector
    assert fast.extrapolated(accepted, 0.35) is accepted  # no step ahead
    assert fast.extrapolated(accepted, 0.35 + 9.0 * 0.15) is accepted  # too far ahead
    fast.seeds = [Seed(0.1, first), Seed(0.3, along(0.3)), Seed(0.35, third)]  # spans 0.2 then 0.05
    assert_allclose(fast.extrapolated(accepted, 0.45), along(0.45), rtol=1e-13)
    fast.seeds = fast.seeds[-1:]
    assert fast.extrapolated(accepted, 0.45) is accepted  # one seed: nothing to extrapolate


def test_rayleigh_forms_the_extrapolated_start(compiled: None) -> None:
    """The Rayleigh-quotient kernel's start ``last + a (last - before) + q (before - older)``,
    projected and normalised, and its quotient, against numpy."""
    loaded = kernels.load()
    assert loaded is not None
    rng = np.random.default_rng(11)
    n = 50
    d, e = rng.uniform(2.0, 3.0, n), rng.uniform(-1.0, -0.5, n - 1)
    b = rng.standard_normal((1, n))
    gram_inv = np.linalg.inv(b @ b.T)
    last, before, older = rng.standard_normal((3, n))
    for behind, a, old, q in ((None, 0.0, None, 0.0), (before, 0.7, None, 0.0), (before, 1.3, older, -0.4)):
        want = last.copy()
        if behind is not None:
            want = want + a * (last - behind) + (0.0 if old is None else q * (behind - old))
        want = want - b.T @ (gram_inv @ (b @ want))
        want /= np.linalg.norm(want)
        x, tx = np.empty(n), np.empty(n)
        mu, rn = loaded["rayleigh"](d, e, b, gram_inv, last, behind, a, old, q, x, tx)
        dense = np.diag(d) + np.diag(e, 1) + np.diag(e, -1)
        assert_allclose(x, want, rtol=1e-12, atol=1e-14)
        assert mu == pytest.approx(float(want @ dense @ want), rel=1e-12)
        residual = dense @ want - mu * want
        assert rn == pytest.approx(
            float(np.linalg.norm(residual - b.T @ (gram_inv @ (b @ residual)))), rel=1e-9
        )


def test_metric_products_and_the_control_rate(compiled: None) -> None:
    """The tracer's weighted dot product and ``dc/ds`` by the kernels equal the numpy sums."""
    rng = np.random.default_rng(5)
    chain = Chain.uniform(1003, length=1e-3, stiffness=1e3, base_stiffness=0.0)
    tr = make_tracer(chain, "dx")
    assert tr.fast is not None
    a, b = rng.standard_normal(1005), rng.standard_normal(1005)
    assert tr.dot(a, b) == pytest.approx(float(np.dot(tr.weights * a, b)), rel=1e-12)
    u = np.append(rng.uniform(-0.3, 0.3, 1003), 0.2)
    t = rng.standard_normal(1005)
    point = tr.fast.point(u, 1.5)
    tr.fast.factored(point)
    gu, gl = tr.gradient(u, 1.5)
    want = float(np.dot(gu, t[:-1]) + gl * t[-1])
    assert tr.rate(u, 1.5, t) == pytest.approx(want, rel=1e-12)
    assert tr.rate(u.copy(), 1.5, t) == pytest.approx(want, rel=1e-12)  # not cached: the numpy sum
    # the same sum as the control's finite difference along t
    h = 1e-6
    ahead = tr.value(u + h * t[:-1], 1.5 + h * t[-1])
    behind = tr.value(u - h * t[:-1], 1.5 - h * t[-1])
    assert tr.rate(u, 1.5, t) == pytest.approx((ahead - behind) / (2 * h), rel=1e-7)


def test_metric_distance(compiled: None) -> None:
    """The tracer's distance of two points by the kernel equals the numpy norm of their difference."""
    rng = np.random.default_rng(6)
    chain = Chain.uniform(1002, length=1e-3, stiffness=1e3, base_stiffness=0.0)
    tr = make_tracer(chain, "dx")
    assert tr.fast is not None
    ua, ub = rng.standard_normal(1003), rng.standard_normal(1003)
    want = float(np.sqrt(np.sum(tr.weights * np.append(ua - ub, 0.7) ** 2)))
    assert tr.distance(ua, 1.2, ub, 0.5) == pytest.approx(want, rel=1e-12)
    assert tr.distance(ua, 1.2, ua, 1.2) == 0.0


def test_tangent_kernel_is_the_numpy_tangent(compiled: None) -> None:
    """The tangent of the one-kernel solve equals the numpy path's bordered solve (unit, oriented)."""
    chain = Chain.uniform(400, length=1.0 / 400, stiffness=400.0, base_stiffness=0.0)
    branch = buckled_branches(chain, modes=1, dx_max=0.2, steps=4, signs=(1,))[0]
    point = branch.points[-1]
    tr = make_tracer(chain, "dx")
    assert tr.fast is not None
    theta = np.cumsum(point.joint_angles)
    u, lam = np.append(theta, -point.fy), point.fx
    previous = np.ones(u.size + 1) / np.sqrt(np.sum(tr.weights))
    fast = tr.tangent(u, lam, previous)
    reference = tr.fresh()
    reference.fast = None
    want = reference.tangent(u, lam, previous)
    assert_allclose(fast, want, rtol=0, atol=1e-9 * float(np.abs(want).max()))
    assert tr.dot(fast, fast) == pytest.approx(1.0, rel=1e-14)
    assert tr.dot(fast, previous) > 0
    assert_allclose(tr.tangent(u, lam, -previous), -fast, rtol=0, atol=1e-15)  # oriented along it
