"""load_path / loaded_equilibrium inputs: the load range, and the degrees of freedom of sprung chains.

``load_max`` times the largest load must stay within ``MAGNITUDE_RANGE`` (1e300 overflowed in the
metric); a clamped two-link chain with axial springs has four degrees of freedom for three held
coordinates, checked against an independent one-dimensional minimisation of its energy.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from stiffchain.continuation.loaded import load_path, loaded_equilibrium
from stiffchain.errors import InputError
from stiffchain.mechanics.loading import LoadCase
from stiffchain.model.chain import Chain
from stiffchain.model.limits import MAGNITUDE_RANGE


@pytest.mark.parametrize("scale", [1.0, 1e-3])
@pytest.mark.parametrize("load_max", [1e300, 1e60, 1e-80])
def test_load_max_beyond_the_range_is_refused_by_name(scale: float, load_max: float) -> None:
    chain = Chain.uniform(4, length=scale, stiffness=1.0, tip="free")
    case = LoadCase("free", force=(-1.0 / scale, 0.0))
    with pytest.raises(InputError) as info:
        load_path(chain, case, load_max=load_max)
    assert info.value.argument == "load_max"


def test_load_max_within_the_range_runs() -> None:
    force = 1e-3 * MAGNITUDE_RANGE[1]
    chain = Chain.uniform(3, stiffness=force, tip="free")  # the load factor's end bends it by about 1
    path = load_path(chain, LoadCase("free", force=(0.0, -0.5)), load_max=force, steps=4)
    assert path.success and path.points[-1].load_factor == pytest.approx(force)


@pytest.mark.parametrize("flags", [("--load-max", "1e300"), ("--load-max", "1e51")])
def test_cli_load_max_beyond_the_range_is_one_line_exit_2(
    capsys: pytest.CaptureFixture[str], flags: tuple[str, ...]
) -> None:
    from stiffchain.cli import main

    argv = ["curve", "--links", "4", "--stiffness", "1", "--tip", "free", "--control", "force"]
    code = main([*argv, "--force", "-1", "0", *flags])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and "--load-max" in err


def clamped_two_link_reference(
    chain: Chain, point: tuple[float, float], tip_angle: float
) -> tuple[float, np.ndarray]:
    """Independently: with ``theta_2`` clamped, the extensions follow from the held point for each
    ``theta_1``; minimise the spring energy over ``theta_1`` alone.  Returns ``(theta_1, s)``."""
    lengths, k, a = chain.link_lengths, chain.joint_stiffness, chain.axial_stiffness
    q0 = chain.initial_angles

    def extensions(t1: float) -> np.ndarray:
        e = np.array([[np.cos(t1), np.cos(tip_angle)], [np.sin(t1), np.sin(tip_angle)]])
        return np.linalg.solve(e, np.asarray(point)) - lengths

    def energy(t1: float) -> float:
        s = extensions(t1)
        q = np.array([t1, tip_angle - t1]) - q0
        return float(0.5 * k @ q**2 + 0.5 * a @ s**2)

    t1 = float(minimize_scalar(energy, bounds=(-0.5, 0.8), method="bounded", options={"xatol": 1e-13}).x)
    return t1, extensions(t1)


@pytest.mark.parametrize("scale", [1.0, 1e-2])
def test_clamped_two_link_chain_with_axial_springs_has_four_degrees_of_freedom(scale: float) -> None:
    chain = Chain([scale, scale], [1.0, 1.0], [0.2, 0.1], "free", axial_stiffness=50.0 / scale**2)
    point, angle = (1.9 * scale, 0.3 * scale), 0.3
    # the moment works on the clamped angle only: it changes the reaction, not the shape
    state = loaded_equilibrium(chain, LoadCase("clamped", point=point, tip_angle=angle, moment=0.1))
    assert state.success, state.message
    t1, s = clamped_two_link_reference(chain, point, angle)
    assert abs(state.theta[0] - t1) < 1e-6 and abs(state.theta[1] - angle) < 1e-12
    np.testing.assert_allclose(state.extensions, s, rtol=1e-5, atol=1e-9 * scale)
    np.testing.assert_allclose(state.tip, point, atol=1e-12 * scale)


def test_clamped_rigid_two_link_and_sprung_one_link_are_still_refused() -> None:
    case = LoadCase("clamped", point=(1.9, 0.3), tip_angle=0.3, moment=0.1)
    for chain in (
        Chain([1, 1], [1, 1], [0.2, 0.1], "free"),
        Chain([1], [1], [0.2], "free", axial_stiffness=50.0),
    ):
        with pytest.raises(InputError) as info:
            loaded_equilibrium(chain, case)
        assert info.value.argument == "case.tip" and "degrees of freedom" in info.value.why
