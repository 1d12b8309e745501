"""Analytic eigen-force sensitivities against central finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from stiffchain import Chain, buckling, force_sensitivities, tolerance_band
from stiffchain.errors import InputError
from stiffchain.model.chain import TipCondition

CASES: dict[str, tuple[TipCondition, float | str | None]] = {
    "roller elastic base": ("roller", None),
    "roller pinned base": ("roller", 0.0),
    "roller passive joint 4": ("roller", "inner"),
    "free tip": ("free", None),
}


def make_chain(tip: TipCondition, base: object, lengths: np.ndarray, k: np.ndarray) -> Chain:
    k = k.copy()
    if base == 0.0:
        k[0] = 0.0
    elif base == "inner":
        k[3] = 0.0
    return Chain(lengths, k, tip=tip)


@pytest.mark.parametrize("case", CASES)
def test_sensitivities_match_finite_differences(case: str) -> None:
    tip, base = CASES[case]
    rng = np.random.default_rng(7)
    lengths, k = rng.uniform(0.5, 1.5, 6), rng.uniform(0.5, 2.0, 6)
    chain = make_chain(tip, base, lengths, k)
    analytic = force_sensitivities(chain, modes=3)
    h = 1e-6
    for i in range(6):
        if chain.joint_stiffness[i] > 0:
            up, down = chain.joint_stiffness.copy(), chain.joint_stiffness.copy()
            up[i] += h
            down[i] -= h
            fd = (
                buckling(Chain(lengths, up, tip=tip), modes=3).forces
                - buckling(Chain(lengths, down, tip=tip), modes=3).forces
            ) / (2 * h)
            assert_allclose([s.d_stiffness[i] for s in analytic], fd, rtol=1e-6, atol=1e-8)
        up_l, down_l = lengths.copy(), lengths.copy()
        up_l[i] += h
        down_l[i] -= h
        fd_l = (
            buckling(make_chain(tip, base, up_l, k), modes=3).forces
            - buckling(make_chain(tip, base, down_l, k), modes=3).forces
        ) / (2 * h)
        assert_allclose([s.d_length[i] for s in analytic], fd_l, rtol=1e-6, atol=1e-8)
    assert not any(s.repeated for s in analytic)


def test_euler_homogeneity() -> None:
    """P(k, L) is homogeneous of degree 1 in k and -1 in L: sum k dP/dk = P, sum L dP/dL = -P."""
    chain = Chain([1.0, 0.8, 1.2, 0.9, 1.1], [2.0, 1.0, 0.5, 1.5, 1.0])
    for s in force_sensitivities(chain, modes=None):
        assert_allclose(chain.joint_stiffness @ s.d_stiffness, s.load, rtol=1e-12)
        assert_allclose(chain.link_lengths @ s.d_length, -s.load, rtol=1e-12)


def test_tolerance_band_contains_perturbed_chains() -> None:
    chain = Chain.uniform(5, stiffness=1.0)
    band = tolerance_band(chain, stiffness_tolerance=0.02, length_tolerance=0.01)
    rng = np.random.default_rng(3)
    for _ in range(30):
        k = chain.joint_stiffness * (1 + rng.uniform(-0.02, 0.02, 5))
        lengths = chain.link_lengths * (1 + rng.uniform(-0.01, 0.01, 5))
        force = buckling(Chain(lengths, k), modes=1).critical_force
        assert band.worst_low - 1e-3 <= force <= band.worst_high + 1e-3
    assert band.worst_low < band.nominal - band.std < band.nominal


@pytest.mark.parametrize("bad", [-0.1, 1.0, float("nan")])
def test_tolerance_band_rejects_bad_tolerance(bad: float) -> None:
    with pytest.raises(InputError, match="stiffness_tolerance"):
        tolerance_band(Chain.uniform(3), stiffness_tolerance=bad)


@pytest.mark.parametrize("name", ["stiffness_tolerance", "length_tolerance"])
@pytest.mark.parametrize("bad", ["a", None, [0.1, 0.2]])
def test_tolerance_band_names_a_tolerance_of_the_wrong_type(name: str, bad: object) -> None:
    with pytest.raises(InputError, match=name):
        tolerance_band(Chain.uniform(3), **{name: bad})  # type: ignore[arg-type]
