"""Equilibrium solver and stability kernels: closed forms, dense references, finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.linalg import null_space
from scipy.optimize import root

from stiffchain import Chain, ConvergenceError, InputError, load_model
from stiffchain.continuation.solve import solve_equilibrium
from stiffchain.linalg.bordered import (
    bordered_solve,
    reduced_count,
    reduced_eigenpair_near,
    reduced_eigenvalue,
)
from stiffchain.mechanics.equilibrium import energy, equilibrium_residual
from stiffchain.mechanics.loading import constraint_rows, lagrangian_hessian
from stiffchain.mechanics.stability import stability
from stiffchain.mechanics.stiffness import tangent_stiffness
from stiffchain.model.kinematics import absolute_angles, tip_position


def _dense(d: np.ndarray, e: np.ndarray) -> np.ndarray:
    return np.diag(d) + np.diag(e, 1) + np.diag(e, -1)


def _random_chain(rng: np.random.Generator, n: int, *, pinned: bool = False, tip: str = "roller") -> Chain:
    k = rng.uniform(0.5, 2.0, n)
    if pinned:
        k[0] = 0.0
    return Chain.from_lists(rng.uniform(0.5, 1.5, n), k, rng.normal(0.0, 0.3, n), tip=tip)  # type: ignore[arg-type]


# ---------------------------------------------------------------- closed forms


@pytest.mark.parametrize("model,alpha", [("paper-two-link", 0.0), ("paper-two-link-bent", np.pi / 6)])
@pytest.mark.parametrize("q", [0.05, 0.3, 0.8, 1.4])
def test_two_link_eq1_position(model: str, alpha: float, q: float) -> None:
    """Eq. 1: F = 2kq / (L sin(alpha + q)), Delta = 2L (cos alpha - cos(alpha + q)).

    Our middle joint angle is -2 (alpha + q) and its spring energy k/2 (2q)^2 = 2 k q^2,
    the paper's; the spring's k is the model's k = 1, L = 1.
    """
    chain = load_model(model).chain
    delta = 2.0 * (np.cos(alpha) - np.cos(alpha + q))
    x0 = 2.0 * np.cos(alpha)
    eq = solve_equilibrium(chain, tip=(x0 - delta, 0.0), initial_guess=[alpha + q, -2 * (alpha + q)])
    assert eq.status == 0 and eq.residual < 1e-12
    assert_allclose(eq.dx, delta, rtol=1e-12, atol=1e-14)
    assert_allclose(-eq.fx, 2.0 * q / np.sin(alpha + q), rtol=1e-11)
    assert_allclose(eq.fy, 0.0, atol=1e-12)
    assert_allclose(eq.joint_angles, [alpha + q, -2 * (alpha + q)], atol=1e-12)
    assert eq.index == 0


@pytest.mark.parametrize("q", [0.2, 0.6, 1.2])
def test_two_link_bent_roller_from_unloaded(q: float) -> None:
    """Given the force of eq. 1, the roller solve from the unloaded chain finds the angle."""
    alpha = np.pi / 6
    chain = load_model("paper-two-link-bent").chain
    eq = solve_equilibrium(chain, axial_force=-2.0 * q / np.sin(alpha + q))
    assert eq.status == 0 and eq.loading == "roller"
    assert_allclose(eq.joint_angles[0], alpha + q, rtol=1e-10)
    assert_allclose(eq.dx, 2.0 * (np.cos(alpha) - np.cos(alpha + q)), rtol=1e-10)


@pytest.mark.parametrize("phi", [0.1, 0.5, 1.0])
def test_three_link_exact_u_branch(phi: float) -> None:
    """Pinned base, k = (0, k, k): q = (phi, -phi, -phi), F = k phi / (L sin phi)."""
    chain = load_model("paper-three-link").chain
    eq = solve_equilibrium(chain, tip=(3.0 - 2.0 * (1.0 - np.cos(phi)), 0.0))
    assert_allclose(np.abs(eq.joint_angles), [phi, phi, phi], rtol=1e-11)
    assert_allclose(-eq.fx, phi / np.sin(phi), rtol=1e-11)
    assert eq.index == 0 and eq.shape == "U"


def test_free_tip_against_dense_root() -> None:
    """A cantilever (elastic base, free tip) under an oblique force: scipy's dense root agrees."""
    chain = Chain.uniform(5, stiffness=2.0, tip="free", initial_angles=[0.1, -0.05, 0.02, 0.0, 0.1])
    force = np.array([-0.1, 0.05])  # below the cantilever buckling load (about 0.2)
    eq = solve_equilibrium(chain, force=force)
    start = absolute_angles(chain.initial_angles)
    sol = root(lambda th: equilibrium_residual(chain, th, force), start, tol=1e-13)
    assert np.max(np.abs(sol.fun)) < 1e-12
    assert_allclose(absolute_angles(eq.joint_angles), sol.x, atol=1e-10)
    assert eq.residual < 1e-12 and eq.loading == "free"


def test_energy_derivative_is_minus_force() -> None:
    """dE/d(dx) = -fx at fixed y, by central differences."""
    chain = load_model("paper-four-link-u").chain
    x0 = tip_position(chain.link_lengths, chain.initial_angles)
    h = 1e-5
    guess = None
    energies = []
    for dx in (0.4 - h, 0.4, 0.4 + h):
        eq = solve_equilibrium(chain, tip=(x0[0] - dx, x0[1]), initial_guess=guess)
        guess = eq.joint_angles
        energies.append((energy(chain, eq.joint_angles), eq.fx))
    slope = (energies[2][0] - energies[0][0]) / (2 * h)
    assert_allclose(slope, -energies[1][1], rtol=1e-7)


# ---------------------------------------------------------------- derivatives


@pytest.mark.parametrize("seed", range(4))
def test_kkt_jacobian_finite_differences(seed: int) -> None:
    """[[H, B^T], [B, 0]] is the Jacobian of (grad V, p - tip) in (theta, nu = -F)."""
    rng = np.random.default_rng(seed)
    chain = _random_chain(rng, 6)
    theta = rng.normal(0.0, 0.5, 6)
    nu = rng.normal(0.0, 1.0, 2)

    def kkt(x: np.ndarray) -> np.ndarray:
        th, f = x[:6], -x[6:]
        tip = tip_position(chain.link_lengths, np.diff(th, prepend=0.0))
        return np.concatenate([equilibrium_residual(chain, th, f), tip])

    d, e = lagrangian_hessian(chain, theta, -nu)
    b = constraint_rows(chain, theta, "position")
    jac = np.block([[_dense(d, e), b.T], [b, np.zeros((2, 2))]])
    x = np.concatenate([theta, nu])
    h = 1e-6
    fd = np.column_stack([(kkt(x + h * ei) - kkt(x - h * ei)) / (2 * h) for ei in np.eye(8)])
    assert_allclose(jac, fd, atol=1e-8)


@pytest.mark.parametrize(
    "model,dx",
    [
        ("paper-four-link-u", 0.4),
        ("paper-four-link-z", 0.1),
        ("paper-three-link-u", 0.5),
        ("paper-two-link-bent", 0.3),
    ],
)
def test_tangent_stiffness_finite_differences(model: str, dx: float) -> None:
    chain = load_model(model).chain
    x0, y0 = tip_position(chain.link_lengths, chain.initial_angles)
    center = solve_equilibrium(chain, tip=(x0 - dx, y0))
    h = 1e-6
    plus = solve_equilibrium(chain, tip=(x0 - dx + h, y0), initial_guess=center.joint_angles)
    minus = solve_equilibrium(chain, tip=(x0 - dx - h, y0), initial_guess=center.joint_angles)
    assert_allclose(center.tangent_stiffness, (plus.fx - minus.fx) / (2 * h), rtol=1e-6)


def test_tangent_stiffness_of_straight_chain_is_infinite() -> None:
    chain = Chain.uniform(3)
    assert tangent_stiffness(chain, np.zeros(3), np.array([-0.5, 0.0])) == np.inf


# ---------------------------------------------------------------- stability vs dense


@pytest.mark.parametrize("loading", ["position", "roller", "free"])
@pytest.mark.parametrize("seed", range(6))
def test_index_and_min_eigenvalue_against_dense(loading: str, seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(3, 9))
    chain = _random_chain(rng, n, tip="free" if loading == "free" else "roller")
    theta = rng.normal(0.0, 0.6, n)
    force = rng.normal(0.0, 1.5, 2)
    d, e = lagrangian_hessian(chain, theta, force)
    b = constraint_rows(chain, theta, loading)  # type: ignore[arg-type]
    z = null_space(b) if b.shape[0] else np.eye(n)
    reduced = np.linalg.eigvalsh(z.T @ _dense(d, e) @ z)
    rep = stability(chain, theta, force, loading)  # type: ignore[arg-type]
    assert rep.index == int(np.sum(reduced < 0))
    assert_allclose(rep.min_eigenvalue, reduced[0], rtol=1e-10, atol=1e-12)
    for k in range(1, reduced.size + 1):
        assert_allclose(reduced_eigenvalue(d, e, b, k), reduced[k - 1], rtol=1e-10, atol=1e-12)
    # the warm-started Rayleigh quotient path from a perturbed eigenvector agrees
    vector = z @ np.linalg.eigh(z.T @ _dense(d, e) @ z)[1][:, 0]
    near = reduced_eigenpair_near(d, e, b, vector + 0.05 * rng.normal(size=n))
    if near is not None:
        assert_allclose(near[0], reduced[0], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("seed", range(10))
def test_reduced_count_is_sylvester_inertia(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 12))
    d, e = rng.normal(size=n) * 2.0, rng.normal(size=n - 1)
    b = rng.normal(size=(2, n))
    z = null_space(b)
    values = np.linalg.eigvalsh(z.T @ _dense(d, e) @ z)
    for mu in rng.normal(size=5):
        assert reduced_count(d, e, b, float(mu)) == int(np.sum(values < mu))


@pytest.mark.parametrize("seed", range(5))
def test_bordered_solve_against_dense(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n, m = 7, 2
    d, e = rng.normal(size=n), rng.normal(size=n - 1)
    c, r, corner = rng.normal(size=(n, m)), rng.normal(size=(m, n)), rng.normal(size=(m, m))
    f, g = rng.normal(size=n), rng.normal(size=m)
    x, z = bordered_solve(d, e, c, r, corner, f, g)
    full = np.block([[_dense(d, e), c], [r, corner]])
    expected = np.linalg.solve(full, np.concatenate([f, g]))
    assert_allclose(np.concatenate([x, z]), expected, rtol=1e-10, atol=1e-12)


def test_pinned_base_singular_block() -> None:
    """Pinned base at zero load: D^T K D is singular (rigid rotation); the bordered system is not."""
    chain = Chain.uniform(5, stiffness=1.0, base_stiffness=0.0)
    theta = np.zeros(5)
    d, e = lagrangian_hessian(chain, theta, np.zeros(2))
    assert abs(np.linalg.det(_dense(d, e))) < 1e-12
    b = constraint_rows(chain, theta, "roller")
    rhs = np.arange(1.0, 6.0)
    x, z = bordered_solve(d, e, b.T, b, np.zeros((1, 1)), rhs, np.zeros(1))
    full = np.block([[_dense(d, e), b.T], [b, np.zeros((1, 1))]])
    assert_allclose(np.concatenate([x, z]), np.linalg.solve(full, np.concatenate([rhs, [0.0]])), atol=1e-10)
    eq = solve_equilibrium(chain, axial_force=-0.3)
    assert eq.index == 0 and eq.residual < 1e-12
    assert_allclose(eq.joint_angles, 0.0, atol=1e-14)


@pytest.mark.parametrize("force,index", [(-0.99, 0), (-1.01, 1), (-2.99, 1), (-3.01, 2)])
def test_three_link_straight_index_under_dead_load(force: float, index: int) -> None:
    """Eigen-forces 1 and 3 k/L of the pinned three-link chain (eq. 16 and 20): the index of
    the straight state (asked for by its guess; without one, past 1 k/L the solver returns
    the buckled state the chain lands in)."""
    chain = load_model("paper-three-link").chain
    eq = solve_equilibrium(chain, axial_force=force, initial_guess=np.zeros(3))
    assert eq.index == index


# ---------------------------------------------------------------- bad input and failures


@pytest.mark.parametrize(
    "kwargs,argument",
    [
        ({"tip": (3.5, 0.0)}, "tip"),
        ({"tip": (np.nan, 0.0)}, "tip"),
        ({"tip": (1.0,)}, "tip"),
        ({"axial_force": np.inf}, "axial_force"),
        ({"force": (0.1, 0.2)}, "loading"),  # free tip needs an elastic base: joint 1 is passive
        ({"tip": (2.0, 0.0), "axial_force": -1.0}, "loading"),
        ({}, "loading"),
        ({"tip": (2.0, 0.0), "loading": "roller"}, "axial_force"),
        ({"tip": (2.0, 0.0), "initial_guess": [0.1, 0.2]}, "initial_guess"),
        ({"tip": (2.0, 0.0), "initial_guess": [0.1, np.nan, 0.0]}, "initial_guess"),
        ({"tip": (2.0, 0.0), "max_iter": 0}, "max_iter"),
        ({"tip": (2.0, 0.0), "loading": "sideways"}, "loading"),
    ],
)
def test_bad_input_names_the_argument(kwargs: dict[str, object], argument: str) -> None:
    chain = load_model("paper-three-link").chain
    with pytest.raises(InputError) as info:
        solve_equilibrium(chain, **kwargs)  # type: ignore[arg-type]
    assert info.value.argument == argument


def test_no_convergence_raises_with_the_point() -> None:
    chain = load_model("paper-four-link-z").chain
    with pytest.raises(ConvergenceError, match=r"tip=.*residual"):
        solve_equilibrium(chain, tip=(2.0, 0.5), initial_guess=[2.0, -2.5, 2.5, -2.0], max_iter=1)


def test_far_convergence_is_flagged() -> None:
    """Two-link chain beyond buckling (P = 3 > 2 k/L): a guess past the buckled angle is pulled
    back over 1 rad by damped steps, and the result says it may be on another branch."""
    chain = load_model("paper-two-link").chain
    near = solve_equilibrium(chain, axial_force=-3.0, initial_guess=[1.0, -2.0])
    far = solve_equilibrium(chain, axial_force=-3.0, initial_guess=[2.5, -5.0])
    assert_allclose(far.joint_angles, near.joint_angles, atol=1e-10)  # the buckled angle 1.4958
    assert_allclose(-far.fx, 2 * far.joint_angles[0] / np.sin(far.joint_angles[0]), rtol=1e-12)
    assert near.status == 0
    assert far.status == 1 and "another branch" in far.message


def test_tip_too_close_to_the_base_is_bad_input() -> None:
    """A 3 + 1 chain cannot bring its tip closer than 2 to the base."""
    with pytest.raises(InputError, match="closer than the chain can fold") as info:
        solve_equilibrium(Chain([3.0, 1.0], [1.0, 1.0]), tip=(1.0, 0.0))
    assert info.value.argument == "tip"


def test_without_a_guess_the_stable_loaded_state_is_found() -> None:
    """Loading the four-link Z chain to dx = 0.4 in one step lands on an unstable state
    (fx = -1.629, index 1); finer load steps reach the stable one the followed path has."""
    from stiffchain.continuation import curve
    from stiffchain.model.kinematics import unloaded_tip

    chain = load_model("paper-four-link-z").chain
    x0, y0 = unloaded_tip(chain)
    eq = solve_equilibrium(chain, tip=(x0 - 0.4, y0))
    assert eq.index == 0 and eq.status == 0
    assert_allclose(eq.fx, curve(chain, [0.4]).points[-1].fx, rtol=1e-10)


def test_roller_load_on_a_free_tip_chain_is_refused_by_name() -> None:
    # R1 F11: a free-tip chain was solved as a roller chain (status 0)
    free = Chain.uniform(3, tip="free")
    with pytest.raises(InputError, match="tip is free") as info:
        solve_equilibrium(free, axial_force=-0.5)
    assert info.value.argument == "axial_force"
    # a dead load on the free tip (tension: it stays straight) and the roller on a roller chain are solved
    pulled = solve_equilibrium(free, force=(0.5, 0.0))
    assert pulled.status == 0 and pulled.loading == "free" and abs(pulled.dy) < 1e-12
    roller = Chain.uniform(3, tip="roller")
    eq = solve_equilibrium(roller, axial_force=-0.5)
    assert eq.status == 0 and abs(eq.fx + 0.5) < 1e-12
