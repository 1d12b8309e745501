"""Scale invariance of the equilibrium front doors, and reach tests that are relative.

Scaling every joint stiffness by ``c_k`` and every length by ``c_L`` must scale forces by
``c_k / c_L``, lengths by ``c_L`` and energies by ``c_k``, and leave joint angles,
statuses, stability indices, counts and event kinds unchanged, for ``c_k, c_L`` over
``1e-6 .. 1e6``.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.optimize import brentq

import stiffchain as sc
from stiffchain.model.chain import Chain
from stiffchain.model.kinematics import unloaded_tip
from stiffchain.model.reach import check_shortening
from stiffchain.search.energy_map import energy_map

FACTORS = (1e-6, 1e-3, 1.0, 1e3, 1e6)
PAIRS = [(ck, cl) for ck, cl in itertools.product(FACTORS, FACTORS) if (ck, cl) != (1.0, 1.0)]
SOME_PAIRS = [(1e-6, 1e6), (1e6, 1e-6), (1e6, 1e6), (1e-6, 1e-6), (1e3, 1.0), (1.0, 1e-3)]


def quick(pairs: list[tuple[float, float]], keep: int) -> list[object]:
    """The first ``keep`` pairs in the default run, the others in the slow run."""
    return [p if i < keep else pytest.param(*p, marks=pytest.mark.slow) for i, p in enumerate(pairs)]


CORNERS_FIRST = SOME_PAIRS + [p for p in PAIRS if p not in SOME_PAIRS]


def scaled(chain: Chain, ck: float, cl: float) -> Chain:
    return Chain(
        chain.link_lengths * cl,
        chain.joint_stiffness * ck,
        initial_angles=chain.initial_angles,
        tip=chain.tip,
    )


def same_equilibrium(a: sc.Equilibrium, b: sc.Equilibrium, ck: float, cl: float, rtol: float = 1e-8) -> None:
    # a zero force is known to rounding of the torques: k / L is its unit
    unit = float(np.max(a.chain.joint_stiffness)) / a.chain.total_length
    fscale = max(float(np.max(np.abs(a.force))), unit)
    assert np.allclose(b.force * cl / ck, a.force, rtol=rtol, atol=rtol * fscale)
    assert np.allclose(b.tip / cl, a.tip, rtol=rtol, atol=rtol * a.chain.total_length)
    assert np.allclose(b.joint_angles, a.joint_angles, rtol=0, atol=rtol)
    assert (b.status, b.index) == (a.status, a.index)


# --------------------------------------------------------------- tiny strokes (F6)


def test_tension_of_a_chain_with_a_tiny_stroke_is_served() -> None:
    """F6: the edge of the reach was 1e-9 of the total length, so a chain whose whole
    tension stroke is shorter (a short bent link) had every tension state refused."""
    for ck, cl in [(1.0, 1.0), *SOME_PAIRS]:
        lengths = np.array([1e-8, 1.0]) * cl
        chain = Chain(lengths, [ck, ck], initial_angles=[0.0, 0.5])
        x0, y0 = unloaded_tip(chain)
        # an exact tension state: the elbow opened to 0.25 with the tip on the roller line
        q2 = 0.25
        q1 = brentq(
            lambda a, ls=lengths, y=y0: ls[0] * np.sin(a) + ls[1] * np.sin(a + 0.25) - y,
            0.0,
            0.5,
            xtol=1e-300,
        )
        q = np.array([q1, q2])
        theta = np.cumsum(q)
        tip = np.array([np.dot(lengths, np.cos(theta)), np.dot(lengths, np.sin(theta))])
        jt = np.vstack([-lengths * np.sin(theta), lengths * np.cos(theta)])
        jq = np.cumsum(jt[:, ::-1], axis=1)[:, ::-1]
        exact = np.linalg.solve(jq.T, chain.joint_stiffness * (q - chain.initial_angles))
        dx = float(x0 - tip[0])
        assert dx < 0 and chain.total_length - np.hypot(*tip) < 1e-9 * chain.total_length  # the old edge
        check_shortening(chain, dx, "dx")  # raised "infinite force"
        eq = sc.solve_equilibrium(chain, tip=tip)
        # the tip is known to eps * L, a 1e-7 part of the stroke: the force to about that
        assert np.allclose(eq.force, exact, rtol=1e-5)
        assert np.isfinite(eq.force).all() and eq.index == 0


def test_full_stretch_is_still_refused() -> None:
    for ck, cl in [(1.0, 1.0), *SOME_PAIRS]:
        chain = Chain(np.array([1e-8, 1.0]) * cl, [ck, ck], initial_angles=[0.0, 0.5])
        x0, y0 = unloaded_tip(chain)
        x_full = float(np.sqrt(chain.total_length**2 - y0**2))
        with pytest.raises(sc.InputError, match="infinite force"):
            check_shortening(chain, float(x0 - x_full), "dx")


# --------------------------------------------------------------- front doors


def bent_chain(seed: int, n: int) -> Chain:
    rng = np.random.default_rng(seed)
    return Chain(rng.uniform(0.5, 2.0, n), rng.uniform(0.5, 5.0, n), initial_angles=rng.uniform(-0.6, 0.6, n))


@pytest.mark.parametrize("ck,cl", quick(CORNERS_FIRST, 6))
def test_solve_equilibrium_is_scale_invariant(ck: float, cl: float) -> None:
    for seed in range(3):
        chain = bent_chain(seed, 4)
        rng = np.random.default_rng(100 + seed)
        k_over_l = float(np.mean(chain.joint_stiffness) / chain.total_length)
        tip = np.array(unloaded_tip(chain)) * rng.uniform(0.6, 0.95)
        force = k_over_l * rng.uniform(-1, 1, 2)
        free = Chain(
            chain.link_lengths, chain.joint_stiffness, initial_angles=chain.initial_angles, tip="free"
        )
        big = scaled(chain, ck, cl)
        big_free = scaled(free, ck, cl)
        cases = [
            (sc.solve_equilibrium(chain, tip=tip), sc.solve_equilibrium(big, tip=tip * cl)),
            (sc.solve_equilibrium(free, force=force), sc.solve_equilibrium(big_free, force=force * ck / cl)),
            (
                sc.solve_equilibrium(chain, axial_force=-0.3 * k_over_l),
                sc.solve_equilibrium(big, axial_force=-0.3 * k_over_l * ck / cl),
            ),
        ]
        for a, b in cases:
            same_equilibrium(a, b, ck, cl)
            assert b.residual <= 1e-12
            assert np.isclose(b.tangent_stiffness * cl**2 / ck, a.tangent_stiffness, rtol=1e-7)
    # a cantilever past buckling, found by descent (status 1): the same buckled state
    cantilever = Chain.uniform(8, stiffness=1.0, base_stiffness=2.0, tip="free")
    pcr = sc.critical_force(cantilever)
    a = sc.solve_equilibrium(cantilever, force=(-1.5 * pcr, 0.0))
    b = sc.solve_equilibrium(scaled(cantilever, ck, cl), force=(-1.5 * pcr * ck / cl, 0.0))
    assert a.index == 0 and abs(a.tip[1]) > 1.0
    same_equilibrium(a, b, ck, cl, rtol=1e-6)


@pytest.mark.parametrize("ck,cl", quick(SOME_PAIRS, 1))
def test_all_equilibria_is_scale_invariant(ck: float, cl: float) -> None:
    chain = bent_chain(5, 3)
    big = scaled(chain, ck, cl)
    for dx, dy in [(0.3, 0.1), (1.2, -0.4)]:
        a = sc.all_equilibria(chain, dx=dx, dy=dy)
        b = sc.all_equilibria(big, dx=dx * cl, dy=dy * cl)
        assert len(a) == len(b) > 1
        assert np.allclose(b.energies / ck, a.energies, rtol=1e-8)
        for ea, eb in zip(a.equilibria, b.equilibria, strict=True):
            same_equilibrium(ea, eb, ck, cl)
    a = sc.all_equilibria(chain, dx=0.3, method="multistart", starts=20)
    b = sc.all_equilibria(big, dx=0.3 * cl, method="multistart", starts=20)
    assert len(a) == len(b) and np.allclose(b.energies / ck, a.energies, rtol=1e-8)


def same_branch(a: sc.Branch, b: sc.Branch, ck: float, cl: float) -> None:
    assert len(a.points) == len(b.points)
    for pa, pb in zip(a.points, b.points, strict=True):
        same_equilibrium(pa, pb, ck, cl, rtol=1e-7)
    assert [e.kind for e in a.events] == [e.kind for e in b.events]
    for ea, eb in zip(a.events, b.events, strict=True):
        assert abs(eb.dx / cl - ea.dx) <= 1e-5 * a.points[0].chain.total_length
        assert np.isclose(eb.fx * cl / ck, ea.fx, rtol=1e-4)


@pytest.mark.parametrize("ck,cl", quick(SOME_PAIRS, 0))  # each pair takes seconds: the slow run
def test_global_and_followed_paths_are_scale_invariant(ck: float, cl: float) -> None:
    from stiffchain.model.files import load_model

    for name, top in [("paper-three-link-z", 0.5), ("paper-three-link", 0.6)]:
        chain = load_model(name).chain
        big = scaled(chain, ck, cl)
        dxs = np.linspace(0.0, top, 6)
        a, b = sc.global_path(chain, dxs), sc.global_path(big, dxs * cl)
        assert a.events
        same_branch(a, b, ck, cl)
        a, b = sc.followed_path(chain, dxs), sc.followed_path(big, dxs * cl)
        same_branch(a, b, ck, cl)
    # a chain with a jump under displacement control, loaded and unloaded
    chain = load_model("paper-four-link-z").chain
    big = scaled(chain, ck, cl)
    loop_a = sc.hysteresis(chain, 1.2, points=7)
    loop_b = sc.hysteresis(big, 1.2 * cl, points=7)
    same_branch(loop_a.loading, loop_b.loading, ck, cl)
    same_branch(loop_a.unloading, loop_b.unloading, ck, cl)
    assert np.isclose(loop_b.jump_energy / ck, loop_a.jump_energy, rtol=1e-6, atol=1e-9)
    assert len(loop_a.intervals) == len(loop_b.intervals)


@pytest.mark.parametrize("ck,cl", quick(SOME_PAIRS, 3))
def test_energy_map_is_scale_invariant(ck: float, cl: float) -> None:
    chain = bent_chain(2, 4)
    big = scaled(chain, ck, cl)
    a = energy_map(chain, dx=0.4, dy=0.1, grid=61)
    b = energy_map(big, dx=0.4 * cl, dy=0.1 * cl, grid=61)
    assert np.allclose(
        b.energy / ck, a.energy, rtol=1e-9, atol=1e-12 * float(np.nanmax(a.energy)), equal_nan=True
    )
    assert [(p.kind, p.equilibrium.index) for p in a.critical_points] == [
        (p.kind, p.equilibrium.index) for p in b.critical_points
    ]
    for pa, pb in zip(a.critical_points, b.critical_points, strict=True):
        assert np.isclose(pb.energy / ck, pa.energy, rtol=1e-9)
        same_equilibrium(pa.equilibrium, pb.equilibrium, ck, cl, rtol=1e-7)
    chain = bent_chain(2, 3)
    big = scaled(chain, ck, cl)
    a = energy_map(chain, dx=(0.1, 0.8), coordinates="dx-phi", grid=(15, 61))
    b = energy_map(big, dx=(0.1 * cl, 0.8 * cl), coordinates="dx-phi", grid=(15, 61))
    assert [p.kind for p in a.critical_points] == [p.kind for p in b.critical_points]
    assert np.allclose(
        np.array([p.coordinates[0] for p in b.critical_points]) / cl,
        [p.coordinates[0] for p in a.critical_points],
        rtol=1e-9,
    )
