"""Energy landscapes and their critical points (stiffchain.search.energy_map)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from stiffchain import Chain, InputError
from stiffchain.model.files import load_model
from stiffchain.model.kinematics import joint_distance, tip_position, unloaded_tip
from stiffchain.results import Equilibrium
from stiffchain.search import all_equilibria
from stiffchain.search.energy_map import energy_map, energy_map_3link, relaxed_slice


def _model(name: str) -> Chain:
    return load_model(name).chain


def _elbow(e: Equilibrium) -> int:
    return 1 if np.sin(e.joint_angles[-1]) > 0 else -1


def _match(chain: Chain, points: list[Equilibrium], reference: list[Equilibrium]) -> None:
    """Same configurations (to 1e-8) and the same indices, in any order."""
    assert len(points) == len(reference)
    for ref in reference:
        same = [p for p in points if joint_distance(chain, p.joint_angles, ref.joint_angles) < 1e-8]
        assert len(same) == 1
        assert same[0].index == ref.index


@pytest.mark.parametrize("name", ["paper-four-link-u", "paper-four-link-z"])
@pytest.mark.parametrize("elbow", [1, -1])
def test_four_link_map_critical_points_match_all_equilibria(name: str, elbow: int) -> None:
    chain = _model(name)
    emap = energy_map(chain, dx=0.4, grid=121, elbow=elbow)
    found = [e for e in all_equilibria(chain, dx=0.4).equilibria if _elbow(e) == elbow]
    _match(chain, [c.equilibrium for c in emap.critical_points], found)
    for c in emap.critical_points:
        assert c.kind == {0: "minimum", 1: "saddle", 2: "maximum"}[c.equilibrium.index]
        assert_allclose(c.coordinates, c.equilibrium.joint_angles[:2], atol=1e-12)
        assert_allclose(c.energy, chain.strain_energy(c.equilibrium.joint_angles), rtol=1e-12)
        assert c.equilibrium.residual < 1e-11


def test_paper_four_link_u_counts_at_dx_04() -> None:
    # Fig. 11 (q4 > 0): one minimum (the U shape), one maximum and one saddle
    emap = energy_map(_model("paper-four-link-u"), dx=0.4, grid=121)
    assert (emap.count("minimum"), emap.count("saddle"), emap.count("maximum")) == (1, 1, 1)
    assert emap.critical_points[0].equilibrium.shape == "U"


def test_paper_four_link_z_counts_at_dx_04() -> None:
    # Fig. 13 states one minimum and one maximum on q4 > 0.  The mechanics gives, on
    # q4 > 0, two minima and a saddle: the second minimum lies within one grid step of
    # the edge of reach (where the two elbow sheets meet), the maximum is on q4 < 0.
    chain = _model("paper-four-link-z")
    upper = energy_map(chain, dx=0.4, grid=121, elbow=1)
    lower = energy_map(chain, dx=0.4, grid=121, elbow=-1)
    assert (upper.count("minimum"), upper.count("saddle"), upper.count("maximum")) == (2, 1, 0)
    assert (lower.count("minimum"), lower.count("saddle"), lower.count("maximum")) == (0, 0, 1)
    e1, e2 = (c.energy for c in upper.critical_points[:2])
    assert_allclose([e1, e2], [0.32532, 0.33138], atol=1e-4)


def test_four_link_map_values_and_unreachable_nodes() -> None:
    chain = _model("paper-four-link-u")
    dx = 0.4
    emap = energy_map(chain, dx=dx, grid=41)
    x0, y0 = unloaded_tip(chain)
    target = np.array([x0 - dx, y0])
    lengths = chain.link_lengths
    for j in range(0, 41, 5):
        for i in range(0, 41, 5):
            q1, q2 = emap.x[i], emap.y[j]
            joint3 = lengths[0] * np.array([np.cos(q1), np.sin(q1)]) + lengths[1] * np.array(
                [np.cos(q1 + q2), np.sin(q1 + q2)]
            )
            reach = np.hypot(*(target - joint3))
            reachable = abs(lengths[2] - lengths[3]) <= reach <= lengths[2] + lengths[3]
            assert np.isfinite(emap.energy[j, i]) == reachable
    # a reachable node: rebuild the IK configuration independently and compare the energy
    j, i = np.argwhere(np.isfinite(emap.energy))[len(np.argwhere(np.isfinite(emap.energy))) // 2]
    q1, q2 = emap.x[i], emap.y[j]
    joint3 = np.array([np.cos(q1) + np.cos(q1 + q2), np.sin(q1) + np.sin(q1 + q2)])
    d = target - joint3
    q4 = np.arccos((d @ d - 2) / 2)
    t3 = np.arctan2(d[1], d[0]) - np.arctan2(np.sin(q4), 1 + np.cos(q4))
    q = np.array([q1, q2, t3 - q1 - q2, q4])
    q[2:] = chain.initial_angles[2:] + (q[2:] - chain.initial_angles[2:] + np.pi) % (2 * np.pi) - np.pi
    assert_allclose(tip_position(lengths, q), target, atol=1e-12)
    assert_allclose(emap.energy[j, i], chain.strain_energy(q), rtol=1e-12)


def test_three_link_dx_phi_map_rows_hold_every_equilibrium() -> None:
    # Fig. 9: both elbow branches together give, row by row, the equilibria at that dx
    chain = _model("paper-three-link-z")
    maps = [energy_map_3link(chain, (0.02, 0.5), grid=(5, 721), elbow=e) for e in (1, -1)]
    assert maps[0].energy.shape == (721, 5)
    for i, d in enumerate(maps[0].x):
        on_row = [c for m in maps for c in m.critical_points if c.coordinates[0] == maps[0].x[i]]
        found = all_equilibria(chain, dx=float(d)).equilibria
        _match(chain, [c.equilibrium for c in on_row], list(found))
        for c in on_row:
            assert c.kind == ("minimum" if c.equilibrium.stable else "maximum")


def test_dx_phi_map_is_the_front_door_option() -> None:
    chain = _model("paper-three-link-u")
    direct = energy_map_3link(chain, (0.1, 0.3), grid=(5, 91))
    via = energy_map(chain, dx=(0.1, 0.3), coordinates="dx-phi", grid=(5, 91))
    assert_allclose(via.energy, direct.energy, equal_nan=True)
    assert via.coordinates == "dx-phi" and np.isnan(via.dx)


@pytest.mark.parametrize("coords", [(0, 1), pytest.param((1, 3), marks=pytest.mark.slow)])
def test_relaxed_slice_critical_points_are_equilibria(coords: tuple[int, int]) -> None:
    chain = Chain.uniform(5, initial_angles=[0.3, -0.2, 0.25, -0.35, 0.1])
    dx = 0.3
    emap = relaxed_slice(chain, dx=dx, coords=coords, grid=41)
    found = all_equilibria(chain, dx=dx)
    assert emap.critical_points, emap.message
    for c in emap.critical_points:
        q = c.equilibrium.joint_angles
        same = [e for e in found.equilibria if joint_distance(chain, e.joint_angles, q) < 1e-8]
        assert len(same) == 1 and same[0].index == c.equilibrium.index
    # the global minimum is a minimum of the slice
    lowest = emap.critical_points[0]
    assert lowest.kind == "minimum"
    assert joint_distance(chain, lowest.equilibrium.joint_angles, found.global_minimum.joint_angles) < 1e-8
    # the relaxed energy never goes below the global minimum on the constraint set
    assert np.nanmin(emap.energy) >= float(found.energies[0]) - 1e-12
    assert np.isfinite(emap.energy).sum() > 20


@pytest.mark.slow  # about 3 s: in the slow run
def test_relaxed_slice_of_four_links_agrees_with_the_ik_map() -> None:
    # with four links nothing is left to relax: the slice is the q1-q2 map on its sheets
    chain = _model("paper-four-link-u")
    sliced = relaxed_slice(chain, dx=0.4, coords=(0, 1), grid=61)
    maps = [energy_map(chain, dx=0.4, grid=61, elbow=e) for e in (1, -1)]
    finite = np.isfinite(sliced.energy)
    assert finite.sum() > 100
    either = np.isclose(sliced.energy, maps[0].energy, rtol=1e-9) | np.isclose(
        sliced.energy, maps[1].energy, rtol=1e-9
    )
    assert either[finite].all()


@pytest.mark.parametrize(
    "call,argument",
    [
        (lambda: energy_map(_model("paper-three-link-u"), dx=0.4), "coordinates"),
        (lambda: energy_map(_model("paper-four-link-u"), dx=0.4, grid=3), "grid"),
        (lambda: energy_map(_model("paper-four-link-u"), dx=9.0), "dx"),
        (lambda: energy_map(_model("paper-four-link-u"), dx=float("nan")), "dx"),
        (lambda: energy_map(_model("paper-four-link-u"), dx=0.4, elbow=0), "elbow"),
        (lambda: energy_map(_model("paper-four-link-u"), dx=0.4, coordinates="polar"), "coordinates"),
        (lambda: energy_map_3link(_model("paper-three-link-u"), (0.5, 0.1)), "dx_range"),
        (lambda: energy_map_3link(_model("paper-three-link-u"), (0.1, 9.0)), "dx"),
        (lambda: relaxed_slice(_model("paper-four-link-u"), dx=0.4, coords=(1, 1)), "coords"),
        (lambda: relaxed_slice(_model("paper-three-link-u"), dx=0.4), "chain"),
    ],
)
def test_bad_input_names_the_argument(call: object, argument: str) -> None:
    with pytest.raises(InputError) as info:
        call()  # type: ignore[operator]
    assert info.value.argument == argument


def test_paper_fig16_straight_four_link_six_equilibria() -> None:
    # Fig. 16, dx = 0.5 L: two stable U shapes, two ZU saddles and two Z maxima, one of
    # each on each elbow sheet of the E(q1, q2) map
    chain = _model("paper-four-link")
    found = all_equilibria(chain, dx=0.5)
    assert [(e.shape, e.index) for e in found.equilibria] == [
        ("U", 0),
        ("U", 0),
        ("ZU", 1),
        ("ZU", 1),
        ("Z", 2),
        ("Z", 2),
    ]
    for elbow in (1, -1):
        emap = energy_map(chain, dx=0.5, grid=121, elbow=elbow)
        assert [c.kind for c in emap.critical_points] == ["minimum", "saddle", "maximum"]
    # the U energy against the small-deflection energy factor 0.9240 (E ~ mu dx, eq. 38)
    assert 0.9240 * 0.5 < found.energies[0] < 0.9240 * 0.5 * 1.05
