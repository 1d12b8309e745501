"""The mechanics core: potential derivatives, one Newton, one classification, stiffness, landing."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from numpy.typing import NDArray

from stiffchain import Chain, InputError, solve_equilibrium
from stiffchain.linalg.bordered import matrix_scale
from stiffchain.mechanics import (
    KKTSystem,
    LinearConstraints,
    LoadCase,
    NewtonOptions,
    Potential,
    classify,
    land,
    load_case,
    newton,
    tangent_stiffness,
    tip_stiffness,
)
from stiffchain.mechanics.stability import NEUTRAL, stability
from stiffchain.model.kinematics import absolute_angles, relative_angles, unloaded_tip
from stiffchain.results import Status

FloatArray = NDArray[np.float64]
H = 1e-6  # finite-difference step (rad)


def _chain(rng: np.random.Generator, n: int) -> Chain:
    return Chain(0.5 + rng.random(n), 0.5 + rng.random(n), 0.3 * rng.normal(size=n))


def _cases(rng: np.random.Generator) -> list[LoadCase]:
    f = rng.normal(size=2)
    p = rng.normal(size=2)
    return [
        LoadCase("free", force=f),
        LoadCase("roller", force=f, point=p),
        LoadCase("roller", force=f, point=p, roller_angle=0.7),
        LoadCase("pinned", force=f, point=p),
    ]


def _lagrangian(pot: Potential, theta: FloatArray, nu: FloatArray) -> float:
    return pot.energy(theta) + float(nu @ pot.constraints(theta))


@pytest.mark.parametrize("seed", range(4))
def test_gradient_hessian_and_rows_match_finite_differences(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 3 + 2 * seed
    chain = _chain(rng, n)
    extra = LinearConstraints.fixed_joints(n, [1], [0.2])
    for case in _cases(rng):
        for pot in (Potential(chain, case), Potential(chain, case, extra)):
            theta = rng.normal(size=n)
            nu = rng.normal(size=pot.m)
            grad = pot.gradient(theta, nu)
            d, e = pot.hessian(theta, nu)
            hess = np.diag(d) + np.diag(e, 1) + np.diag(e, -1)
            rows = pot.constraint_rows(theta)
            for j in range(n):
                step = np.zeros(n)
                step[j] = H
                fd = (_lagrangian(pot, theta + step, nu) - _lagrangian(pot, theta - step, nu)) / (2 * H)
                assert_allclose(grad[j], fd, rtol=1e-6, atol=1e-7)
                fd_g = (pot.gradient(theta + step, nu) - pot.gradient(theta - step, nu)) / (2 * H)
                assert_allclose(hess[:, j], fd_g, rtol=1e-6, atol=1e-7)
                fd_c = (pot.constraints(theta + step) - pot.constraints(theta - step)) / (2 * H)
                assert_allclose(rows[:, j], fd_c, rtol=1e-6, atol=1e-8)


def test_roller_along_the_axis_holds_y_exactly() -> None:
    chain = Chain.uniform(4)
    case = load_case(chain, "roller", force=(-2.0, 0.0))
    pot = Potential(chain, case)
    theta = np.array([0.1, -0.2, 0.05, 0.3])
    assert_allclose(pot.constraints(theta), [pot.tip(theta)[1] - unloaded_tip(chain)[1]], rtol=0, atol=0)
    assert pot.tip_force(np.array([0.5])).tolist() == [-2.0, -0.5]


def test_load_case_validates() -> None:
    with pytest.raises(InputError, match="tip"):
        LoadCase("welded")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="force"):
        LoadCase("free", force=(1.0, 2.0, 3.0))
    with pytest.raises(InputError, match="finite"):
        LoadCase("pinned", point=(np.nan, 0.0))


def test_newton_agrees_with_solve_equilibrium_bit_for_bit() -> None:
    chain = Chain.uniform(6, stiffness=1.0, base_stiffness=2.0)
    eq = solve_equilibrium(chain, tip=(5.0, 0.4), initial_guess=[0.2, 0.1, -0.1, -0.2, -0.1, 0.05])
    pot = Potential(chain, LoadCase("pinned", point=(5.0, 0.4)))
    theta0 = absolute_angles([0.2, 0.1, -0.1, -0.2, -0.1, 0.05])
    out = newton(KKTSystem(pot), theta0, np.zeros(2))
    assert out.converged and out.status == Status.SUCCESS and out.success
    assert np.array_equal(relative_angles(out.theta), eq.joint_angles)
    assert out.residual == eq.residual
    assert out.residual <= NewtonOptions().tol


def test_newton_with_fixed_joint_rows() -> None:
    """An energy slice: the tip held and q_2 fixed; the multiplier is the joint's torque imbalance."""
    chain = Chain.uniform(4, stiffness=1.0, base_stiffness=1.0)
    extra = LinearConstraints.fixed_joints(4, [2], [0.3])
    pot = Potential(chain, LoadCase("pinned", point=(3.5, 0.2)), extra)
    out = newton(KKTSystem(pot), absolute_angles([0.1, 0.1, 0.3, -0.1]), np.zeros(3))
    assert out.converged
    assert_allclose(relative_angles(out.theta)[2], 0.3, atol=1e-13)
    assert_allclose(pot.tip(out.theta), [3.5, 0.2], atol=1e-12)
    assert np.abs(pot.gradient(out.theta, out.z)).max() < 1e-10


def test_newton_reports_failure() -> None:
    chain = Chain.uniform(5)
    pot = Potential(chain, LoadCase("pinned", point=(3.0, 2.0)))
    out = newton(KKTSystem(pot), np.full(5, 0.1), np.zeros(2), NewtonOptions(max_iter=1))
    assert not out.converged and out.status == Status.UNCERTAIN and not out.success
    assert out.iterations == 1 and "no convergence" in out.message


def test_newton_reports_a_singular_matrix() -> None:
    """A straight chain held off its axis: the tip cannot move along it, the KKT matrix is singular."""
    chain = Chain.uniform(5)
    pot = Potential(chain, LoadCase("pinned", point=(3.0, 2.0)))
    out = newton(KKTSystem(pot), np.zeros(5), np.zeros(2))
    assert not out.converged and "singular" in out.message


def test_newton_options_validate() -> None:
    with pytest.raises(InputError, match="tol"):
        NewtonOptions(tol=0.0)
    with pytest.raises(InputError, match="max_iter"):
        NewtonOptions(max_iter=0)
    with pytest.raises(InputError, match="max_angle_step"):
        NewtonOptions(max_angle_step=-1.0)


@pytest.mark.parametrize("c", [1e-6, 1e-3, 1.0, 7.3, 1e4, 1e8])
def test_neutral_threshold_is_invariant_to_units(c: float) -> None:
    """k -> c k (loads with it) and L -> c L (forces by 1/c): the classification does not move.

    The three-link chain with a pinned base at exactly its critical force ``k/L`` is neutral
    (index 0, an eigenvalue at rounding level), a hair above it unstable, a hair below stable.
    """
    for k_factor, l_factor in ((c, 1.0), (1.0, c), (c, c)):
        length, k = 1.0 * l_factor, 1.0 * k_factor
        chain = Chain.uniform(3, length=length, stiffness=k, base_stiffness=0.0)
        pcr = k / length
        point = unloaded_tip(chain)
        for factor, index in ((1.0, 0), (1.0 + 1e-6, 1), (1.0 - 1e-6, 0)):
            pot = Potential(chain, LoadCase("roller", force=(-factor * pcr, 0.0), point=point))
            cls = classify(pot, np.zeros(3), np.zeros(1))
            assert cls.index == index, (k_factor, l_factor, factor)
            d, e = pot.hessian(np.zeros(3), np.zeros(1))
            assert cls.threshold == NEUTRAL * matrix_scale(d, e)
            assert_allclose(
                cls.min_eigenvalue / k, (1.0 - factor) * (1.0 if factor != 1.0 else 0.0) / 1.0, atol=1e-9
            )


def test_classify_agrees_with_the_legacy_stability() -> None:
    rng = np.random.default_rng(7)
    for _ in range(20):
        chain = _chain(rng, 6)
        theta = 0.5 * rng.normal(size=6)
        nu = rng.normal(size=2)
        pot = Potential(chain, LoadCase("pinned", point=(1.0, 1.0)))
        cls = classify(pot, theta, nu)
        rep = stability(chain, theta, pot.tip_force(nu), "position", stiffness=False)
        assert cls.index == rep.index
        assert cls.min_eigenvalue == rep.min_eigenvalue


def test_tip_stiffness_unloaded_is_the_classical_formula() -> None:
    """No load: K = (J K^-1 J^T)^-1 in relative angles (VJM)."""
    chain = Chain([1.0, 0.7, 1.3], [2.0, 1.0, 3.0], [0.3, 0.4, -0.2], "free")
    theta = absolute_angles(chain.initial_angles)
    out = tip_stiffness(Potential(chain, LoadCase("free")), theta, np.zeros(0))
    from stiffchain.model.kinematics import tip_jacobian

    jac = tip_jacobian(chain.link_lengths, chain.initial_angles)
    expected = np.linalg.inv(jac @ np.diag(1.0 / chain.joint_stiffness) @ jac.T)
    assert_allclose(out.matrix, expected, rtol=1e-12)
    assert out.compliance is not None
    assert_allclose(out.compliance @ out.matrix, np.eye(2), atol=1e-12)


def test_tip_stiffness_matches_finite_differences_of_the_solver() -> None:
    """Loaded: move the held tip by h and watch the reaction change (dF/dp)."""
    chain = Chain.uniform(5, stiffness=1.0, base_stiffness=1.5)
    tip = np.array([4.2, 0.8])
    guess = [0.3, 0.1, -0.1, -0.2, -0.1]
    eq = solve_equilibrium(chain, tip=tip, initial_guess=guess)
    theta = absolute_angles(eq.joint_angles)
    out = tip_stiffness(Potential(chain, LoadCase("pinned", point=tip)), theta, -eq.force)
    h = 1e-6
    for j in range(2):
        step = np.zeros(2)
        step[j] = h
        plus = solve_equilibrium(chain, tip=tip + step, initial_guess=eq.joint_angles).force
        minus = solve_equilibrium(chain, tip=tip - step, initial_guess=eq.joint_angles).force
        assert_allclose(out.matrix[:, j], (plus - minus) / (2 * h), rtol=1e-6, atol=1e-7)
    assert tangent_stiffness(chain, theta, eq.force) == pytest.approx(out.matrix[0, 0], rel=1e-12)
    assert eq.tangent_stiffness == pytest.approx(tangent_stiffness(chain, theta, eq.force), rel=1e-12)


def test_tip_stiffness_of_a_straight_chain_is_infinite_along_it() -> None:
    chain = Chain.uniform(4)
    out = tip_stiffness(Potential(chain, LoadCase("pinned", point=(4.0, 0.0))), np.zeros(4), np.zeros(2))
    assert np.isinf(out.matrix[0, 0]) and out.compliance is None
    assert tangent_stiffness(chain, np.zeros(4), np.zeros(2)) == np.inf


def test_land_finds_the_buckled_state_of_a_dead_load() -> None:
    """Three links, pinned base, dead P = 1.2 k/L on a roller: the U branch F = k phi / (L sin phi)."""
    chain = Chain.uniform(3, stiffness=1.0, base_stiffness=0.0)
    pot = Potential(chain, LoadCase("roller", force=(-1.2, 0.0), point=(3.0, 0.0)))
    out = land(pot, np.zeros(3), np.zeros(1), np.array([1.0, 0.0, -1.0]))
    assert out is not None and out.stability.index == 0 and out.solution.converged
    phi = abs(out.theta[0])
    assert_allclose(1.0 * phi / np.sin(phi), 1.2, rtol=1e-10)
    # both signs land on mirror images of equal energy; the straight state is higher
    assert out.energy < pot.energy(np.zeros(3))


def test_land_returns_none_without_a_stable_state() -> None:
    chain = Chain.uniform(3, stiffness=1.0, base_stiffness=0.0)
    pot = Potential(chain, LoadCase("roller", force=(-1.2, 0.0), point=(3.0, 0.0)))
    assert land(pot, np.zeros(3), np.zeros(1), np.zeros(3)) is None


def test_corrector_system_solves_the_roller_chain_at_a_force() -> None:
    """The tracer's corrector posed for the core Newton: the roller chain with lam = fx fixed by a row."""
    from stiffchain.mechanics.problem import CorrectorSystem, RollerProblem

    chain = Chain.uniform(4, stiffness=1.0, base_stiffness=1.0, initial_angles=[0.1, -0.05, 0.02, 0.0])
    problem = RollerProblem(chain, float(unloaded_tip(chain)[1]))
    system = CorrectorSystem(
        problem, lambda u, lam: lam + 0.5, lambda u, lam: (np.zeros(u.size), 1.0), extra_scale=1.0
    )
    theta0 = absolute_angles(chain.initial_angles)
    out = newton(system, theta0, np.array([0.0, 0.0]), NewtonOptions(line_search=False))
    assert out.converged
    assert out.z[1] == pytest.approx(-0.5, abs=1e-14)
    eq = solve_equilibrium(chain, axial_force=-0.5, initial_guess=chain.initial_angles)
    assert_allclose(relative_angles(out.theta), eq.joint_angles, atol=1e-12)
    assert_allclose(-out.z[0], eq.fy, atol=1e-12)


def test_newton_accepts_an_exact_start_where_its_matrix_is_singular() -> None:
    """A straight chain held at its full reach: residual 0, the KKT matrix singular there."""
    chain = Chain.uniform(4)
    pot = Potential(chain, LoadCase("pinned", point=(4.0, 0.0)))
    out = newton(KKTSystem(pot), np.zeros(4), np.zeros(2))
    assert out.converged and out.success and out.iterations == 0
    assert out.residual <= NewtonOptions().tol and "singular" in out.message


def test_newton_counts_every_correction() -> None:
    """The last (settled) correction is counted: one step fewer does not converge."""
    chain = Chain.uniform(3)
    pot = Potential(chain, LoadCase("pinned", point=(2.9, 0.3)))
    start = np.array([0.1, 0.0, 0.0])
    out = newton(KKTSystem(pot), start, np.zeros(2))
    assert out.converged and out.iterations >= 2
    again = newton(KKTSystem(pot), start, np.zeros(2), NewtonOptions(max_iter=out.iterations))
    assert again.converged and np.array_equal(again.theta, out.theta)
    short = newton(KKTSystem(pot), start, np.zeros(2), NewtonOptions(max_iter=out.iterations - 1))
    assert not short.converged and short.iterations == out.iterations - 1


def test_one_vanishing_tip_row_rule() -> None:
    # R2 F3: the stability test, the tip stiffness and the roller stiffness drop the same rows
    import ast
    from pathlib import Path

    from stiffchain.mechanics.loading import NEGLIGIBLE_ROW, active_rows, live_rows
    from stiffchain.mechanics.stiffness import tangent_stiffness, tip_stiffness

    chain = Chain.uniform(3, stiffness=1.0, base_stiffness=0.0)
    pot = Potential(chain, LoadCase("pinned", point=(3.0, 0.0)))
    straight = np.zeros(3)
    rows = pot.constraint_rows(straight)
    assert live_rows(rows, 1.0) == [1]  # x does not move to first order, y does
    assert active_rows(rows, 1.0).shape == (1, 3)
    assert np.isinf(tip_stiffness(pot, straight, np.zeros(2)).matrix[0, 0])
    assert np.isinf(tangent_stiffness(chain, straight, np.zeros(2)))
    # a row just above the threshold counts; held-joint rows past tip_rows always do
    tiny = np.array([[2.0 * NEGLIGIBLE_ROW, 0.0], [0.0, 0.0]])
    assert live_rows(tiny, 1.0) == [0] and live_rows(tiny, 1.0, tip_rows=1) == [0, 1]
    # the threshold is defined once in the package
    src = Path(__file__).resolve().parents[1] / "src" / "stiffchain"
    defined = [
        path.name
        for path in src.rglob("*.py")
        for node in ast.walk(ast.parse(path.read_text()))
        if isinstance(node, ast.Assign)
        and any(isinstance(t, ast.Name) and t.id == "NEGLIGIBLE_ROW" for t in node.targets)
    ]
    assert defined == ["loading.py"]


def test_every_equilibrium_reports_the_core_residual_norm(monkeypatch: pytest.MonkeyPatch) -> None:
    # R3 F2: path points, the paper's closed forms and the engine all report Potential.residual_norm
    from stiffchain.continuation import curve
    from stiffchain.mechanics.loading import residual_at
    from stiffchain.model.files import load_model
    from stiffchain.paper.report import two_link_branch

    seen: list[float] = []
    norm = Potential.residual_norm

    def spy(self: Potential, theta: NDArray[np.float64], nu: NDArray[np.float64]) -> float:
        seen.append(norm(self, theta, nu))
        return seen[-1]

    monkeypatch.setattr(Potential, "residual_norm", spy)
    chain = load_model("paper-four-link-z").chain
    points = list(curve(chain, dx_max=0.4, points=5).points)
    points += list(two_link_branch(0.3, [0.1, 0.5, 1.0]).points)
    points.append(solve_equilibrium(chain, axial_force=-0.3))
    assert sum(p.residual > 0 for p in points) >= 5
    for p in points:
        assert p.residual in seen
        # the same state (up to the rounding of q -> theta) gets the same size of residual
        assert residual_at(p.chain, absolute_angles(p.joint_angles), p.force) < 1e-15
    # off equilibrium, residual_at is the norm with the tip held where it is
    off = np.array([0.1, -0.2, 0.3, 0.0])
    held = Potential(chain, LoadCase("pinned", point=Potential(chain, LoadCase("free")).tip(off)))
    assert residual_at(chain, off, (-0.5, 0.0)) == norm(held, off, np.array([0.5, 0.0])) > 1e-3


def test_every_snap_lands_through_the_one_landing_entry(monkeypatch: pytest.MonkeyPatch) -> None:
    # R3 F5: the followed curve's snaps, the search paths' jumps and the engine's buckling
    # all find the critical direction and pick the landing in mechanics.landing.land_from
    from stiffchain.continuation import curve
    from stiffchain.mechanics import landing
    from stiffchain.search.paths import jump_target

    calls: list[int] = []
    direction = landing.critical_direction

    def spy(potential: Potential, theta: NDArray[np.float64], nu: NDArray[np.float64]) -> object:
        calls.append(potential.n)
        return direction(potential, theta, nu)

    monkeypatch.setattr(landing, "critical_direction", spy)
    snapping = Chain(np.ones(3), np.array([3.794, 0.258, 0.301]), np.array([0.637, -0.504, -0.161]))
    jumps = [e for e in curve(snapping, dx_max=2.9, points=13).events if e.kind == "jump"]
    assert jumps and all(e.target is not None and e.target.stable for e in jumps)
    assert len(calls) >= len(jumps)
    calls.clear()
    fold = jumps[0].point
    assert fold is not None
    assert jump_target(snapping, fold, fold.dx + 0.03, 0.0, "reduced").stable and calls
    calls.clear()
    cantilever = Chain.uniform(3, tip="free")
    buckled = solve_equilibrium(cantilever, force=(-0.5, 0.0))
    assert buckled.stable and calls
