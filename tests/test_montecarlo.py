"""Monte Carlo tolerance analysis (studies.montecarlo) against exact distributions and first order."""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
import scipy.integrate
import scipy.stats

from stiffchain.continuation import curve
from stiffchain.critical import critical_force
from stiffchain.errors import InputError
from stiffchain.model import Chain
from stiffchain.studies import curve_bands, draw_chains, monte_carlo
from stiffchain.studies.montecarlo import NORMAL_TRUNCATION, QUANTILES

ONE_LINK = Chain([2.0], [3.0], tip="free")  # P_cr = k / L = 1.5


def test_samples_are_k_over_l_of_the_drawn_chains() -> None:
    result = monte_carlo(ONE_LINK, stiffness_tolerance=0.05, length_tolerance=0.03, samples=5000, rng=4)
    lengths, stiffness, _ = draw_chains(
        ONE_LINK, stiffness_tolerance=0.05, length_tolerance=0.03, samples=5000, rng=4
    )
    assert np.allclose(result.samples, stiffness[:, 0] / lengths[:, 0], rtol=1e-14)
    assert result.nominal == pytest.approx(1.5, rel=1e-14)


def test_one_link_normal_stiffness_quantiles_failure_and_allowable_load_are_exact() -> None:
    # P = 1.5 (1 + s e), e standard normal: every statistic in closed form
    s, samples = 0.05, 200_000
    result = monte_carlo(
        ONE_LINK, stiffness_tolerance=s, samples=samples, rng=12, load=1.35, reliability=0.999
    )
    assert result.success
    assert abs(result.mean - 1.5) <= 4 * result.mean_error
    assert result.std == pytest.approx(1.5 * s, rel=4 / math.sqrt(2 * samples) * 2)
    for p, q in result.quantiles.items():
        exact = 1.5 * (1 + s * scipy.stats.norm.ppf(p))
        width = q.high - q.low
        assert q.low - 0.5 * width <= exact <= q.high + 0.5 * width, p
        assert q.low <= q.value <= q.high
    p_fail = scipy.stats.norm.cdf((1.35 / 1.5 - 1) / s)  # 0.0228
    assert result.failure_probability is not None and result.failure_error is not None
    assert abs(result.failure_probability - p_fail) <= 4 * result.failure_error
    assert result.failure_interval is not None
    assert result.failure_interval[0] <= p_fail <= result.failure_interval[1]
    allowable = 1.5 * (1 + s * scipy.stats.norm.ppf(0.001))
    assert result.allowable_load == pytest.approx(allowable, rel=3e-3)
    assert result.safety_factor == pytest.approx(1.5 / allowable, rel=3e-3)


def test_an_uncertain_working_load_meets_each_sample() -> None:
    # k (1 + s_k e1) < F (1 + s_F e2) with independent normals: Phi((F - k) / sqrt(k^2 s_k^2 + F^2 s_F^2))
    s_k, s_f, load = 0.05, 0.08, 1.3
    result = monte_carlo(
        ONE_LINK, stiffness_tolerance=s_k, samples=200_000, rng=21, load=load, load_tolerance=s_f
    )
    exact = scipy.stats.norm.cdf((load - 1.5) / math.hypot(1.5 * s_k, load * s_f))  # 0.061
    assert result.failure_probability is not None and result.failure_error is not None
    assert abs(result.failure_probability - exact) <= 4 * result.failure_error
    fixed = monte_carlo(ONE_LINK, stiffness_tolerance=s_k, samples=200_000, rng=21, load=load)
    assert np.array_equal(fixed.samples, result.samples)  # the loads are drawn after the chains
    assert fixed.failure_probability is not None and fixed.failure_probability < 0.5 * exact
    assert result.to_dict()["load_tolerance"] == s_f
    with pytest.raises(InputError, match="working load"):
        monte_carlo(ONE_LINK, stiffness_tolerance=s_k, samples=10, load_tolerance=0.1)


def test_one_link_uniform_length_tolerance_mean_is_the_exact_integral() -> None:
    # P = 1.5 / (1 + t u), u uniform on [-1, 1]: E = 1.5 atanh(t) / t, quantiles 1.5 / (1 + t (1 - 2p))
    t = 0.1
    result = monte_carlo(ONE_LINK, length_tolerance=t, distribution="uniform", samples=100_000, rng=3)
    assert abs(result.mean - 1.5 * math.atanh(t) / t) <= 4 * result.mean_error
    for p, q in result.quantiles.items():
        exact = 1.5 / (1 + t * (1 - 2 * p))
        assert q.value == pytest.approx(exact, rel=2e-3), p
    assert result.samples.min() >= 1.5 / (1 + t) and result.samples.max() <= 1.5 / (1 - t)


def test_normal_length_tolerance_mean_is_the_exact_expectation() -> None:
    # E[1 / (1 + s e)] for e standard normal cut at 5 sd, by quadrature
    s = 0.08

    def density(e: float) -> float:
        return float(scipy.stats.norm.pdf(e)) / (1 + s * e)

    inside = scipy.integrate.quad(density, -NORMAL_TRUNCATION, NORMAL_TRUNCATION)[0]
    tails = scipy.stats.norm.sf(NORMAL_TRUNCATION) * (1 / (1 + s * 5) + 1 / (1 - s * 5))
    result = monte_carlo(ONE_LINK, length_tolerance=s, samples=200_000, rng=8)
    assert abs(result.mean - 1.5 * (inside + tails)) <= 4 * result.mean_error
    assert result.mean > 1.5 * (1 + 0.9 * s**2)  # the second-order shift first order misses


def test_full_correlation_scales_the_whole_chain() -> None:
    # rho = 1: every k gets the same factor, so P = P0 (1 + s e) and the first-order std is s P0
    chain = Chain.uniform(4)
    p0 = critical_force(chain)
    result = monte_carlo(chain, stiffness_tolerance=0.04, correlation=1.0, samples=20_000, rng=2)
    _, stiffness, _ = draw_chains(chain, stiffness_tolerance=0.04, correlation=1.0, samples=20_000, rng=2)
    factors = stiffness / chain.joint_stiffness
    assert np.allclose(factors, factors[:, :1], rtol=1e-14)
    assert np.allclose(result.samples, p0 * factors[:, 0], rtol=1e-12)
    assert result.first_order_std == pytest.approx(0.04 * p0, rel=1e-12)


def test_small_tolerances_agree_with_first_order_and_large_ones_are_told_apart() -> None:
    chain = Chain.uniform(4)
    small = monte_carlo(chain, stiffness_tolerance=0.01, length_tolerance=0.01, samples=50_000, rng=5)
    assert small.std == pytest.approx(small.first_order_std, rel=0.02)
    assert "agrees" in small.first_order_note
    assert small.first_order is not None and small.first_order.std == pytest.approx(small.first_order_std)
    uniform = monte_carlo(
        chain, stiffness_tolerance=0.02, length_tolerance=0.01, distribution="uniform", samples=50_000, rng=5
    )
    band = uniform.first_order
    assert band is not None
    # a linear worst case bounds the samples up to second order; the std is the band's over sqrt(3)
    assert uniform.samples.min() >= band.worst_low * (1 - 1e-3)
    assert uniform.samples.max() <= band.worst_high * (1 + 1e-3)
    assert uniform.std == pytest.approx(uniform.first_order_std, rel=0.03)
    assert "0.001 quantile first order" in small.first_order_note
    large = monte_carlo(ONE_LINK, length_tolerance=0.19, samples=50_000, rng=5)
    assert "does not agree" in large.first_order_note
    # P = 1.5 / (1 + s e): the low tail is far above the first-order (normal) one
    exact = 1.5 / (1 + 0.19 * scipy.stats.norm.ppf(0.999))
    assert large.quantiles[0.001].value == pytest.approx(exact, rel=0.02)
    assert exact > 1.5 * (1 + 0.19 * scipy.stats.norm.ppf(0.001)) * 1.3


def test_results_do_not_depend_on_chunking_or_executor_and_take_a_generator() -> None:
    chain = Chain.uniform(5, base_stiffness=0.0)
    common = {"stiffness_tolerance": 0.05, "length_tolerance": 0.02, "samples": 9000, "rng": 77}
    serial = monte_carlo(chain, **common)  # type: ignore[arg-type]
    chunked = monte_carlo(chain, chunk=1000, **common)  # type: ignore[arg-type]
    with ThreadPoolExecutor(2) as pool:
        pooled = monte_carlo(chain, executor=pool, chunk=4096, **common)  # type: ignore[arg-type]
    assert np.array_equal(serial.samples, chunked.samples)
    assert np.array_equal(serial.samples, pooled.samples)
    assert serial.quantiles[0.01].value == pooled.quantiles[0.01].value
    first = monte_carlo(chain, stiffness_tolerance=0.05, samples=3000, rng=np.random.default_rng(9))
    again = monte_carlo(chain, stiffness_tolerance=0.05, samples=3000, rng=np.random.default_rng(9))
    other = monte_carlo(chain, stiffness_tolerance=0.05, samples=3000, rng=np.random.default_rng(10))
    assert np.array_equal(first.samples, again.samples)
    assert not np.array_equal(first.samples, other.samples)


def test_scale_invariance() -> None:
    chain = Chain([1.0, 0.8, 1.2], [2.0, 1.0, 1.5])
    base = monte_carlo(chain, stiffness_tolerance=0.05, length_tolerance=0.05, samples=3000, rng=1)
    scaled = monte_carlo(
        chain.in_units(1 / 0.3, 1 / 40.0),
        stiffness_tolerance=0.05,
        length_tolerance=0.05,
        samples=3000,
        rng=1,
    )
    assert np.allclose(scaled.samples, base.samples * 40.0 / 0.3, rtol=1e-12)
    assert scaled.quantiles[0.05].value == pytest.approx(base.quantiles[0.05].value * 40.0 / 0.3, rel=1e-12)


def test_callable_quantity_equals_the_batched_force() -> None:
    chain = Chain.uniform(3)
    batched = monte_carlo(chain, stiffness_tolerance=0.05, length_tolerance=0.05, samples=300, rng=6)
    looped = monte_carlo(
        chain, stiffness_tolerance=0.05, length_tolerance=0.05, samples=300, rng=6, quantity=critical_force
    )
    assert np.allclose(looped.samples, batched.samples, rtol=1e-12)
    assert looped.first_order is None


def test_to_dict_has_the_keys_of_the_issue() -> None:
    result = monte_carlo(ONE_LINK, stiffness_tolerance=0.05, samples=2000, rng=1, load=1.4, reliability=0.99)
    data = result.to_dict()
    for key in ("samples", "nominal", "mean", "std", "quantiles", "failure_probability", "allowable_load"):
        assert key in data
    quantiles = data["quantiles"]
    assert isinstance(quantiles, dict) and set(quantiles) == {f"{p:g}" for p in QUANTILES}
    assert {"safety_factor", "first_order", "elapsed"} <= set(data)


def test_reliability_beyond_the_sample_is_uncertain() -> None:
    result = monte_carlo(ONE_LINK, stiffness_tolerance=0.05, samples=100, rng=1, reliability=0.999)
    assert not result.success and "10000 samples" in result.message


@pytest.mark.parametrize(
    ("keywords", "argument"),
    [
        ({"stiffness_tolerance": -0.1}, "stiffness_tolerance"),
        ({"length_tolerance": math.nan}, "length_tolerance"),
        ({"length_tolerance": 0.2}, "length_tolerance"),  # normal: 5 sd reach zero
        ({"length_tolerance": 1.0, "distribution": "uniform"}, "length_tolerance"),
        ({"samples": 0}, "samples"),
        ({"correlation": 1.5}, "correlation"),
        ({"angle_tolerance": 0.01}, "angle_tolerance"),
        ({"reliability": 1.0}, "reliability"),
        ({"load": -1.0}, "load"),
        ({"rng": -3}, "rng"),
        ({"distribution": "lognormal"}, "distribution"),
    ],
)
def test_bad_input_is_named(keywords: dict[str, object], argument: str) -> None:
    with pytest.raises(InputError) as caught:
        monte_carlo(Chain.uniform(3), samples=keywords.pop("samples", 100), **keywords)  # type: ignore[arg-type]
    assert caught.value.argument == argument


BENT = Chain([1.0, 1.0, 1.0], [1.0, 1.5, 1.0], initial_angles=[0.05, -0.03, 0.02])


def test_curve_bands_without_tolerance_are_the_nominal_curve() -> None:
    exact = curve_bands(BENT, [0.1, 0.4], samples=20, rng=1)  # every sample is the nominal chain
    assert exact.success
    assert np.allclose(exact.forces, exact.nominal, rtol=1e-10)
    assert exact.to_rows()[1]["q0.5"] == pytest.approx(exact.nominal[1], rel=1e-10)


@pytest.mark.slow
def test_curve_bands_of_a_bent_chain() -> None:
    # angle errors as large as the imperfection: some samples bend to the other side, and are
    # followed there (each sample against the traced history of that chain)
    chain, dx = BENT, [0.1, 0.4]
    bands = curve_bands(
        chain, dx, stiffness_tolerance=0.05, length_tolerance=0.02, angle_tolerance=0.02, samples=150, rng=2
    )
    assert bands.success
    assert (bands.quantiles[0.05] < bands.nominal).all() and (bands.nominal < bands.quantiles[0.95]).all()
    lengths, stiffness, angles = draw_chains(
        chain, stiffness_tolerance=0.05, length_tolerance=0.02, angle_tolerance=0.02, samples=150, rng=2
    )
    for row in (0, 7, 99):  # each sample against the traced curve of that chain
        traced = curve(Chain(lengths[row], stiffness[row], angles[row]), dx_values=dx)
        assert np.allclose(bands.forces[row], [-p.force[0] for p in traced.points], rtol=1e-8)
