"""Closed-form critical loads of Hencky chains, convergence to Euler, method agreement."""

from __future__ import annotations

from typing import Literal

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from stiffchain import Chain, buckling, critical_force
from stiffchain.model.chain import TipCondition


def pinned_pinned(n: int, ei: float = 1.0, length: float = 1.0) -> Chain:
    """n equal links of a = l/n, interior springs k = EI/a, pinned base, roller tip."""
    a = length / n
    return Chain.uniform(n, length=a, stiffness=ei / a, base_stiffness=0.0)


def cantilever(n: int, ei: float = 1.0, length: float = 1.0) -> Chain:
    """Clamped base as a spring ``EI/a`` like every other joint; free tip under a dead load."""
    a = length / n
    return Chain.uniform(n, length=a, stiffness=ei / a, tip="free")


def clamped_free(n: int, ei: float = 1.0, length: float = 1.0) -> Chain:
    """Cantilever column with the clamp as a spring ``2 EI / a`` (the half link at the wall).

    With ``EI / a`` at the clamp, as in :func:`cantilever`, the chain converges to Euler's
    load only to first order; the half-link clamp restores second order.
    """
    a = length / n
    return Chain.uniform(n, length=a, stiffness=ei / a, base_stiffness=2 * ei / a, tip="free")


def pinned_pinned_closed_form(n: int, m: int, ei: float = 1.0, length: float = 1.0) -> float:
    a = length / n
    return float(4 * (ei / a) / a * np.sin(m * np.pi / (2 * n)) ** 2)


@pytest.mark.parametrize("method", ["structured", "dense"])
@pytest.mark.parametrize("n", [2, 3, 7, 40, 250])
def test_pinned_pinned_all_modes_closed_form(method: Literal["structured", "dense"], n: int) -> None:
    result = buckling(pinned_pinned(n), method=method)
    expected = [pinned_pinned_closed_form(n, m) for m in range(1, n)]
    # the highest modes are the smallest flexibility eigenvalues: 1e-11, not 1e-15
    assert_allclose(result.forces, expected, rtol=1e-11)
    assert_allclose(result.forces[:3], expected[:3], rtol=1e-13)
    if n > 3:
        assert [m.half_waves for m in result.modes] == list(range(1, n))
    assert result.status == 0


@pytest.mark.parametrize("n", [1_000, 20_000, 300_000])
def test_pinned_pinned_large_n_relative_accuracy(n: int) -> None:
    result = buckling(pinned_pinned(n), modes=3)
    expected = [pinned_pinned_closed_form(n, m) for m in (1, 2, 3)]
    assert_allclose(result.forces, expected, rtol=1e-12)
    assert result.max_residual < 1e-10
    assert [m.shape for m in result.modes] == ["U", "UU", "UUU"]


def test_cantilever_closed_form() -> None:
    """Equal links and springs, free tip: P_m = (4k/a) sin^2((2m-1) pi / (2(2n+1)))."""
    for n in (1, 2, 5, 30, 300):
        a = 1.0 / n
        result = buckling(cantilever(n), modes=min(n, 3))
        m = np.arange(1, len(result.modes) + 1)
        expected = 4 / a**2 * np.sin((2 * m - 1) * np.pi / (2 * (2 * n + 1))) ** 2
        assert_allclose(result.forces, expected, rtol=1e-12)


@pytest.mark.parametrize(
    ("make", "euler"),
    [(pinned_pinned, np.pi**2), (clamped_free, np.pi**2 / 4)],
)
def test_second_order_convergence_to_euler(make: object, euler: float) -> None:
    sizes = np.array([8, 16, 32, 64, 128, 256])
    errors = np.array([abs(critical_force(make(int(n))) - euler) / euler for n in sizes])  # type: ignore[operator]
    slope = np.polyfit(np.log(sizes), np.log(errors), 1)[0]
    assert_allclose(slope, -2.0, atol=0.05)
    assert np.all(np.diff(errors) < 0)


def test_uniform_cantilever_converges_only_first_order() -> None:
    sizes = np.array([16, 32, 64, 128])
    errors = [abs(critical_force(cantilever(int(n))) - np.pi**2 / 4) for n in sizes]
    assert_allclose(np.polyfit(np.log(sizes), np.log(errors), 1)[0], -1.0, atol=0.05)


def test_stiffness_and_length_scaling() -> None:
    """P is a moment over a length: it scales like k / L."""
    base = Chain([1.0, 0.7, 1.3, 0.9], [0.5, 1.0, 2.0, 1.5])
    scaled = Chain(base.link_lengths * 3.0, base.joint_stiffness * 5.0)
    assert_allclose(buckling(scaled).forces, buckling(base).forces * 5.0 / 3.0, rtol=1e-13)


def test_reversed_chain_same_forces() -> None:
    """A pinned-pinned chain read from the other end buckles at the same forces."""
    lengths = np.array([1.0, 0.6, 1.4, 0.8, 1.1])
    k = np.array([0.0, 2.0, 1.0, 3.0, 1.5])
    reversed_k = np.concatenate([[0.0], k[1:][::-1]])
    forward = buckling(Chain(lengths, k)).forces
    backward = buckling(Chain(lengths[::-1], reversed_k)).forces
    assert_allclose(forward, backward, rtol=1e-12)


# The dense comparison is O(n^3): in the default run it stops at DENSE_CAP links, where every
# structure of the border (pinned base, passive joint, free tip) is already drawn; the slow run
# goes on to the 1000 links the dense method allows.
DENSE_CAP = 150
MAX_LINKS = 1000
TIPS: tuple[TipCondition, ...] = ("roller", "free")


@st.composite
def random_chains(draw: st.DrawFn, max_links: int = MAX_LINKS) -> Chain:
    n = draw(st.integers(min_value=2, max_value=max_links))
    seed = draw(st.integers(min_value=0, max_value=2**32 - 1))
    tip = draw(st.sampled_from(TIPS))
    base = draw(st.sampled_from(["elastic", "pinned"])) if tip == "roller" else "elastic"
    rng = np.random.default_rng(seed)
    lengths = rng.uniform(0.2, 2.0, n)
    k = rng.uniform(0.2, 5.0, n)
    if base == "pinned":
        k[0] = 0.0
    elif tip == "roller" and n > 2 and draw(st.booleans()):
        k[int(rng.integers(1, n))] = 0.0  # one passive joint inside the chain
    return Chain(lengths, k, tip=tip)


def agrees_with_dense(chain: Chain) -> None:
    """The structured modes are the dense ones: forces, vectors of simple eigenvalues, energy."""
    modes = min(3, chain.n - 1 if chain.tip == "roller" else chain.n)
    structured = buckling(chain, modes=modes)
    dense = buckling(chain, modes=modes, method="dense")
    assert_allclose(structured.forces, dense.forces, rtol=1e-10)
    for s, d in zip(structured.modes, dense.modes, strict=True):
        gap = np.abs(np.delete(dense.forces, list(dense.forces).index(d.load)) - d.load)
        if gap.size == 0 or gap.min() > 1e-6 * d.load:  # simple eigenvalue: same vector
            assert_allclose(abs(s.joint_angles @ d.joint_angles), 1.0, atol=1e-7)
        assert_allclose(s.energy_factor, s.load, rtol=1e-10)


@settings(max_examples=25, deadline=None)
@given(random_chains(max_links=DENSE_CAP))
def test_structured_agrees_with_dense(chain: Chain) -> None:
    agrees_with_dense(chain)


@pytest.mark.slow
@settings(max_examples=25, deadline=None)
@given(random_chains())
def test_structured_agrees_with_dense_up_to_the_dense_limit(chain: Chain) -> None:
    agrees_with_dense(chain)


@settings(max_examples=20, deadline=None)
@given(random_chains())
def test_mode_satisfies_equilibrium_and_constraint(chain: Chain) -> None:
    """K q = P C^T M C q + f_y C^T L, and sum L theta = 0 under a roller."""
    mode = buckling(chain, modes=1).modes[0]
    q = mode.joint_angles
    theta = np.cumsum(q)
    lhs = chain.joint_stiffness * q
    rhs_theta = mode.load * chain.link_lengths * theta + mode.tip_reaction * chain.link_lengths
    rhs = np.cumsum(rhs_theta[::-1])[::-1]
    scale = np.abs(lhs).max()
    assert_allclose(lhs, rhs, atol=1e-9 * scale)
    if chain.tip == "roller":
        assert abs(chain.link_lengths @ theta) < 1e-10 * np.abs(chain.link_lengths * theta).sum()
    else:
        assert mode.tip_reaction == 0.0


def test_huge_force_range_keeps_every_dense_mode_and_flags_structured() -> None:
    """Forces spanning 12 orders of magnitude: the dense method keeps all modes (chosen by
    count, not by a threshold on lambda); the structured one reports the accuracy it lost
    on the high modes instead of claiming convergence."""
    chain = Chain([1.0, 1e-6, 1e-6, 1.0], [1e-3, 1e3, 1e3, 1e-3])
    dense = buckling(chain, method="dense")
    assert len(dense.modes) == dense.total_modes == 3
    structured = buckling(chain)
    assert_allclose(structured.forces[0], dense.forces[0], rtol=1e-10)
    assert structured.status == 1 and "modes 2, 3 of 3 not resolved" in structured.message
    assert "dense" not in structured.message  # no advice to use a method that is no better here
    assert structured.modes[0].residual < 1e-12 < structured.modes[2].residual
