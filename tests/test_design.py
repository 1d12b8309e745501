"""Stiffness allocation (studies.design): closed forms, budgets, gradients, coalesced optima, robustness."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize
from numpy.testing import assert_allclose

from stiffchain.critical import buckling, critical_force
from stiffchain.errors import InputError
from stiffchain.model.chain import Chain
from stiffchain.results import Status
from stiffchain.studies.design import (
    budget_of,
    critical_force_gradient,
    optimize_stiffness,
    robust_stiffness,
)


def cantilever_optimum(lengths: np.ndarray, budget: float) -> tuple[np.ndarray, float]:
    """The p = 1 optimum of a free cantilever: every joint turns by the same angle in the mode.

    KKT with a simple eigen-force: dP/dk_i = q_i^2 / theta^T M theta is the same at every joint,
    so q_i = q and theta_j = j q; the linearised moment at joint i of the tip load P is
    P sum_{j >= i} L_j theta_j = k_i q, hence k_i = P sum_{j >= i} j L_j and the budget
    sum k = P sum_j j^2 L_j.
    """
    j = np.arange(1, lengths.size + 1)
    force = budget / float(np.sum(j**2 * lengths))
    k = force * np.cumsum((j * lengths)[::-1])[::-1]
    return k, force


@pytest.mark.parametrize("n", [2, 3, 5])
def test_free_cantilever_closed_form_puts_more_stiffness_at_the_base(n: int) -> None:
    rng = np.random.default_rng(n)
    lengths = rng.uniform(0.5, 2.0, n)
    chain = Chain(lengths, rng.uniform(0.5, 2.0, n), tip="free")
    budget = float(chain.joint_stiffness.sum())
    design = optimize_stiffness(chain, budget_exponent=1.0)
    k, force = cantilever_optimum(lengths, budget)
    assert design.status == Status.SUCCESS, design.message
    assert_allclose(design.joint_stiffness, k, rtol=1e-6)
    assert_allclose(design.critical_force, force, rtol=1e-9)
    assert_allclose(critical_force(design.chain), design.critical_force, rtol=1e-12)
    assert np.all(np.diff(design.joint_stiffness) < 0)  # stiffest at the base, decreasing to the tip
    uniform = critical_force(Chain(lengths, np.full(n, budget / n), tip="free"))
    assert_allclose(design.uniform_force, uniform, rtol=1e-12)
    assert_allclose(design.gain, force / uniform, rtol=1e-9)
    assert design.gain > 1.0
    assert design.coalesced == 1
    assert design.stationarity < 1e-5


def test_two_link_free_cantilever_in_closed_form() -> None:
    # det(K - P M) = 0 with k = (x, 1 - x), unit links: P = (2 - x - sqrt(5x^2 - 8x + 4)) / 2,
    # stationary at x = 0.6 with P = 0.2; equal springs give (3 - sqrt 5) / 4
    design = optimize_stiffness(Chain.uniform(2, stiffness=0.5, tip="free"))
    assert_allclose(design.joint_stiffness, [0.6, 0.4], rtol=1e-7)
    assert_allclose(design.critical_force, 0.2, rtol=1e-10)
    assert_allclose(design.uniform_force, (3 - np.sqrt(5)) / 4, rtol=1e-12)
    assert_allclose(design.gain, 0.8 / (3 - np.sqrt(5)), rtol=1e-9)


def test_two_link_roller_in_closed_form() -> None:
    # roller tip, one mode: P = (k1 L2^2 + k2 L^2) / (L1 L2 L), linear in k; with p = 1 the best
    # vertex of k1 + k2 = B is all of it at joint 2 (a pinned base): P = B L / (L1 L2)
    l1, l2, b = 1.0, 2.0, 3.0
    chain = Chain([l1, l2], [1.0, 2.0])
    design = optimize_stiffness(chain, budget=b)
    total = l1 + l2
    assert design.success, design.message
    assert_allclose(design.joint_stiffness, [0.0, b], atol=1e-9)
    assert_allclose(design.critical_force, b * total / (l1 * l2), rtol=1e-9)
    uniform = (b / 2) * (l2**2 + total**2) / (l1 * l2 * total)
    assert_allclose(design.uniform_force, uniform, rtol=1e-12)
    assert_allclose(design.gain, 2 * total**2 / (l2**2 + total**2), rtol=1e-9)


@pytest.mark.parametrize(("tip", "p"), [("free", 1.0), ("free", 0.5), ("roller", 0.5), ("roller", 1.0)])
def test_budget_is_met_and_the_gain_is_not_negative(tip: str, p: float) -> None:
    rng = np.random.default_rng(7)
    chain = Chain(rng.uniform(0.5, 1.5, 3), rng.uniform(1.0, 3.0, 3), tip=tip)  # type: ignore[arg-type]
    weights = rng.uniform(0.5, 2.0, 3)
    budget = 2.5
    design = optimize_stiffness(chain, budget_exponent=p, budget=budget, weights=weights)
    assert design.success, design.message
    assert abs(budget_of(design.joint_stiffness, p, weights) - budget) <= 1e-10 * budget
    assert design.budget == pytest.approx(budget, rel=1e-12)
    assert design.gain >= 1.0
    assert design.improvement <= 1e-8
    # the uniform design spends the same budget
    assert_allclose(budget_of(np.full(3, design.uniform_stiffness), p, weights), budget, rtol=1e-12)


@pytest.mark.parametrize("tip", ["roller", "free"])
def test_gradient_matches_finite_differences(tip: str) -> None:
    rng = np.random.default_rng(3)
    for _ in range(5):
        lengths, k = rng.uniform(0.5, 2.0, 5), rng.uniform(0.5, 2.0, 5)
        force, gradient = critical_force_gradient(Chain(lengths, k, tip=tip))  # type: ignore[arg-type]
        for i in range(5):
            h = 1e-6 * k[i]
            up, down = k.copy(), k.copy()
            up[i] += h
            down[i] -= h
            fd = (
                critical_force(Chain(lengths, up, tip=tip))  # type: ignore[arg-type]
                - critical_force(Chain(lengths, down, tip=tip))  # type: ignore[arg-type]
            ) / (2 * h)
            assert_allclose(gradient[i], fd, rtol=1e-6, atol=1e-9 * force)


def cutting_plane_bracket(chain: Chain, budget: float, iterations: int = 200) -> tuple[float, float]:
    """Kelley's method for p = 1: P(k) is the minimum of the Rayleigh quotients, each linear in k.

    Every mode met adds the cut ``t <= sum_i k_i q_i^2 / theta^T M theta``; the linear program
    over the cuts bounds the optimum from above and the force at its solution from below, exact
    where the lowest modes coalesce.
    """
    n = chain.n
    cuts: list[np.ndarray] = []
    k = np.full(n, budget / n)
    lower, upper = 0.0, np.inf
    for _ in range(iterations):
        result = buckling(Chain(chain.link_lengths, np.maximum(k, 1e-12), tip=chain.tip))
        lower = max(lower, result.critical_force)
        for mode in result.modes:
            theta = np.cumsum(mode.joint_angles)
            cuts.append(mode.joint_angles**2 / np.dot(chain.link_lengths, theta**2))
        a_ub = np.hstack([-np.array(cuts), np.ones((len(cuts), 1))])  # t - cut . k <= 0
        lp = scipy.optimize.linprog(
            np.append(np.zeros(n), -1.0),
            A_ub=a_ub,
            b_ub=np.zeros(len(cuts)),
            A_eq=np.append(np.ones(n), 0.0)[None, :],
            b_eq=[budget],
            bounds=[(0, None)] * n + [(None, None)],
        )
        k, upper = lp.x[:n], -lp.fun
        if upper - lower <= 1e-6 * upper:
            break
    return lower, upper


@pytest.mark.parametrize("n", [4, 6])
def test_coalesced_roller_optimum_against_a_cutting_plane_method(n: int) -> None:
    chain = Chain.uniform(n)
    design = optimize_stiffness(chain)
    assert design.success, design.message
    assert design.coalesced == 2  # the lowest two eigen-forces meet at the optimum
    assert "coalesce" in design.message
    assert np.isnan(design.stationarity)
    lower, upper = cutting_plane_bracket(chain, float(n))
    assert upper - lower <= 1e-6 * upper
    assert lower <= design.critical_force <= upper * (1 + 1e-12)
    # no random transfer of stiffness at the same budget does better
    rng = np.random.default_rng(1)
    for _ in range(20):
        trial = np.maximum(design.joint_stiffness + 1e-2 * rng.standard_normal(n), 0.0)
        trial *= n / trial.sum()
        assert critical_force(Chain(chain.link_lengths, trial)) <= design.critical_force * (1 + 1e-9)


def test_target_force_minimises_the_budget_with_the_same_shape() -> None:
    chain = Chain([1.0, 0.8, 1.2, 1.0], [2.0, 1.0, 1.0, 3.0], tip="free")
    best = optimize_stiffness(chain, budget_exponent=0.5)
    target = 0.37
    least = optimize_stiffness(chain, budget_exponent=0.5, target_force=target)
    assert least.success, least.message
    assert_allclose(least.critical_force, target, rtol=1e-12)
    assert_allclose(critical_force(least.chain), target, rtol=1e-9)
    assert_allclose(
        least.joint_stiffness / least.joint_stiffness.sum(),
        best.joint_stiffness / best.joint_stiffness.sum(),
        rtol=1e-6,
    )
    # budget(k) is homogeneous of degree p: B_min = B_0 (F / P_max(B_0))^p
    assert_allclose(least.budget, best.budget * (target / best.critical_force) ** 0.5, rtol=1e-9)
    uniform_k = target / critical_force(Chain(chain.link_lengths, np.ones(4), tip="free"))
    assert_allclose(least.uniform_budget, 4 * np.sqrt(uniform_k), rtol=1e-9)
    assert least.budget < least.uniform_budget


def test_scale_invariance() -> None:
    chain = Chain([1.0, 0.7, 1.3], [1.0, 2.0, 1.5], tip="free")
    design = optimize_stiffness(chain, budget_exponent=0.5)
    c_len, c_k = 0.01, 250.0
    scaled = optimize_stiffness(
        Chain(chain.link_lengths * c_len, chain.joint_stiffness * c_k, tip="free"), budget_exponent=0.5
    )
    assert_allclose(scaled.joint_stiffness, design.joint_stiffness * c_k, rtol=1e-6)
    assert_allclose(scaled.critical_force, design.critical_force * c_k / c_len, rtol=1e-8)
    assert_allclose(scaled.gain, design.gain, rtol=1e-8)


def test_robust_design_without_tolerance_is_the_deterministic_optimum() -> None:
    chain = Chain.uniform(3, tip="free")
    robust = robust_stiffness(chain, stiffness_tolerance=0.0, samples=20)
    design = optimize_stiffness(chain)
    assert_allclose(robust.quantile_force, design.critical_force, rtol=1e-7)
    assert_allclose(robust.nominal_force, design.critical_force, rtol=1e-7)


def test_robust_design_raises_the_low_quantile() -> None:
    chain = Chain.uniform(4)
    robust = robust_stiffness(chain, stiffness_tolerance=0.1, length_tolerance=0.02, samples=400, rng=5)
    assert robust.gain > 1.0
    assert robust.quantile_force >= robust.deterministic_quantile
    assert robust.quantile_force <= robust.nominal_force
    assert abs(budget_of(robust.joint_stiffness, 1.0) - 4.0) <= 1e-10 * 4.0
    # the reported quantile is the empirical one of the same common random numbers
    again = robust_stiffness(chain, stiffness_tolerance=0.1, length_tolerance=0.02, samples=400, rng=5)
    assert again.quantile_force == robust.quantile_force


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"budget_exponent": 0.0}, "budget_exponent"),
        ({"budget_exponent": float("nan")}, "budget_exponent"),
        ({"target_force": -1.0}, "target_force"),
        ({"budget": 0.0}, "budget"),
        ({"weights": [1.0, 1.0]}, "weights"),
        ({"weights": [1.0, -1.0, 1.0]}, "weights"),
        ({"min_stiffness": 5.0}, "min_stiffness"),
        ({"starts": 0}, "starts"),
    ],
)
def test_bad_input_is_named(kwargs: dict[str, object], argument: str) -> None:
    with pytest.raises(InputError) as err:
        optimize_stiffness(Chain.uniform(3), **kwargs)  # type: ignore[arg-type]
    assert err.value.argument == argument


def test_bent_chain_and_bad_tolerances_are_refused() -> None:
    with pytest.raises(InputError, match="straight"):
        optimize_stiffness(Chain.uniform(3, initial_angles=0.1))
    with pytest.raises(InputError) as err:
        robust_stiffness(Chain.uniform(3), stiffness_tolerance=-0.1)
    assert err.value.argument == "stiffness_tolerance"
    with pytest.raises(InputError) as err:
        robust_stiffness(Chain.uniform(3), stiffness_tolerance=0.1, probability=0.7)
    assert err.value.argument == "probability"


@pytest.mark.slow
def test_robust_design_holds_out_of_sample() -> None:
    # the held-tip optimum has two coalesced modes and loses most under tolerances: the robust
    # allocation's 5 % quantile is higher on fresh samples too, not only on the ones it was fitted to
    from stiffchain.critical.batch import batch_critical_forces

    chain = Chain.uniform(4)
    robust = robust_stiffness(chain, stiffness_tolerance=0.1, samples=1000, rng=1)
    design = optimize_stiffness(chain)
    rng = np.random.default_rng(99)
    factors = 1 + 0.1 * np.clip(rng.standard_normal((20_000, 4)), -5, 5)
    lengths = np.ones((20_000, 4))
    fresh = {}
    for name, k in (("robust", robust.joint_stiffness), ("optimum", design.joint_stiffness)):
        forces, status = batch_critical_forces(lengths, k * factors)
        assert not status.any()
        fresh[name] = float(np.quantile(forces, 0.05))
    assert fresh["robust"] > 1.02 * fresh["optimum"]
    uniform, _ = batch_critical_forces(lengths, factors)
    assert fresh["robust"] > float(np.quantile(uniform, 0.05))
