"""Scale invariance of the buckling front doors, over random chains and 12 decades of scale.

Scaling every stiffness by ``c_k`` and every length by ``c_L`` scales forces (and tip
reactions, energy factors) by ``c_k / c_L``, ``dP/dk`` by ``1 / c_L``, ``dP/dL`` and the
post-buckling slope ``dP/d(dx)`` by ``c_k / c_L^2``, and leaves mode shapes, statuses and
stability unchanged.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import pytest
from numpy.testing import assert_allclose

from stiffchain import Chain, buckling, critical_force
from stiffchain.critical.sensitivity import force_sensitivities, tolerance_band
from stiffchain.model.chain import TipCondition

RTOL = 1e-10


def random_chain(rng: np.random.Generator, n: int | None = None) -> Chain:
    """Link-length ratios up to 10, stiffness ratios up to 25, sometimes a pinned base."""
    n = int(rng.integers(2, 9)) if n is None else n
    tip: TipCondition = "free" if rng.random() < 0.3 else "roller"
    k = rng.uniform(0.04, 1.0, n)
    if tip == "roller" and rng.random() < 0.3:
        k[0] = 0.0
    return Chain(rng.uniform(0.1, 1.0, n), k, tip=tip)


def scaled(chain: Chain, ck: float, cl: float) -> Chain:
    return Chain(chain.link_lengths * cl, chain.joint_stiffness * ck, tip=chain.tip)


def scales(rng: np.random.Generator, count: int) -> list[tuple[float, float]]:
    return [(10.0 ** rng.uniform(-6, 6), 10.0 ** rng.uniform(-6, 6)) for _ in range(count)]


@pytest.mark.parametrize("method", ["structured", "dense"])
def test_buckling_scales_with_k_over_l(method: str) -> None:
    rng = np.random.default_rng(21)
    for _ in range(60):
        chain = random_chain(rng)
        base = buckling(chain, method=method)  # type: ignore[arg-type]
        for ck, cl in scales(rng, 3):
            other = buckling(scaled(chain, ck, cl), method=method)  # type: ignore[arg-type]
            f = ck / cl
            assert other.status == base.status
            assert_allclose(other.forces, base.forces * f, rtol=RTOL)
            for a, b in zip(base.modes, other.modes, strict=True):
                assert (b.shape, b.half_waves, b.index, b.sign_pattern) == (
                    a.shape,
                    a.half_waves,
                    a.index,
                    a.sign_pattern,
                )
                assert_allclose(b.joint_angles, a.joint_angles, atol=1e-9)
                assert_allclose(b.energy_factor, a.energy_factor * f, rtol=RTOL)
                assert_allclose(b.tip_reaction, a.tip_reaction * f, rtol=1e-8, atol=1e-9 * a.load * f)
                assert_allclose(
                    b.postbuckling_slope,
                    a.postbuckling_slope * f / cl,
                    rtol=1e-8,
                    atol=1e-9 * abs(a.load) * f / cl,
                )


def test_sensitivities_and_tolerance_band_scale() -> None:
    rng = np.random.default_rng(22)
    for _ in range(60):
        chain = random_chain(rng)
        (base,) = force_sensitivities(chain)
        band = tolerance_band(chain, stiffness_tolerance=0.03, length_tolerance=0.01)
        for ck, cl in scales(rng, 3):
            other_chain = scaled(chain, ck, cl)
            (other,) = force_sensitivities(other_chain)
            f = ck / cl
            assert other.repeated == base.repeated
            assert_allclose(other.load, base.load * f, rtol=RTOL)
            assert_allclose(
                other.d_stiffness,
                base.d_stiffness / cl,
                rtol=1e-8,
                atol=1e-10 * np.abs(base.d_stiffness).max() / cl,
            )
            assert_allclose(
                other.d_length,
                base.d_length * f / cl,
                rtol=1e-8,
                atol=1e-10 * np.abs(base.d_length).max() * f / cl,
            )
            moved = tolerance_band(other_chain, stiffness_tolerance=0.03, length_tolerance=0.01)
            assert_allclose(
                [moved.nominal, moved.worst_low, moved.worst_high, moved.std],
                np.array([band.nominal, band.worst_low, band.worst_high, band.std]) * f,
                rtol=1e-9,
            )
            assert_allclose(critical_force(other_chain), critical_force(chain) * f, rtol=RTOL)


def test_long_chains_scale_through_the_lanczos_path() -> None:
    rng = np.random.default_rng(23)
    chain = random_chain(rng, n=600)
    base = buckling(chain, modes=3)
    assert base.solver.startswith("lanczos")
    for ck, cl in scales(rng, 4):
        other = buckling(scaled(chain, ck, cl), modes=3)
        assert other.status == base.status == 0
        assert_allclose(other.forces, base.forces * ck / cl, rtol=1e-11)
        assert [m.shape for m in other.modes] == [m.shape for m in base.modes]


@pytest.mark.parametrize(("ck", "cl"), [(1e45, 1e-45), (1e-45, 1e45), (1e45, 1e45), (1e-45, 1e-45)])
def test_the_whole_accepted_magnitude_range_is_served(ck: float, cl: float) -> None:
    """Lengths and stiffnesses anywhere in 1e-50..1e50: finite forces, same status, no warning."""
    chain = Chain.uniform(6, base_stiffness=0.3)
    base = buckling(chain)
    methods: tuple[Literal["structured", "dense"], ...] = ("structured", "dense")
    for method in methods:
        other = buckling(scaled(chain, ck, cl), method=method)
        assert other.status == 0 and np.all(np.isfinite(other.forces))
        assert_allclose(other.forces, base.forces * ck / cl, rtol=1e-12)


@pytest.mark.parametrize(
    ("lengths", "stiffness", "argument"),
    [
        ([1e-300, 1.0], [1.0, 1.0], "link_lengths"),
        ([1e300, 1.0], [1.0, 1.0], "link_lengths"),
        ([1.0, 1.0], [1e308, 1.0], "joint_stiffness"),
        ([1.0, 1.0], [5e-324, 1.0], "joint_stiffness"),
    ],
)
def test_magnitudes_beyond_the_range_are_refused(
    lengths: list[float], stiffness: list[float], argument: str
) -> None:
    from stiffchain.errors import InputError

    with pytest.raises(InputError, match=f"^{argument}=.*within 1e-50 to 1e\\+50"):
        Chain(lengths, stiffness)


def test_uniform_takes_one_initial_angle_for_every_joint() -> None:
    chain = Chain.uniform(50, initial_angles=0.01)
    assert chain.initial_angles.shape == (50,) and np.all(chain.initial_angles == 0.01)
    assert Chain.uniform(3, initial_angles=[0.1, 0.2, 0.3]).initial_angles.tolist() == [0.1, 0.2, 0.3]
