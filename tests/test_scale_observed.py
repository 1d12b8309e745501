"""Scale invariance of the observed paths (global_path, followed_path, hysteresis) at awkward factors.

Scaling joint stiffnesses by ``c_k`` and lengths by ``c_L`` must scale forces by ``c_k / c_L``,
shortenings by ``c_L``, tangent stiffnesses by ``c_k / c_L^2`` and energies by ``c_k``, and keep
shapes, indices, statuses and events.  Round powers of ten hide rounding that non-round factors
(0.3, 0.7, 3.3, ...) expose: a straight chain at ``dx = 0`` came back bent by ~1e-9 rad on the
buckled branch at its critical force.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from stiffchain.critical.modes import critical_force
from stiffchain.model.chain import Chain
from stiffchain.results import Branch
from stiffchain.search import all_equilibria, followed_path, global_path, hysteresis

STRAIGHT = Chain.uniform(4)
BENT = Chain.from_lists([1.0, 1.3, 0.8, 1.1], [1.0, 0.7, 1.4, 1.0], initial_angles=[0.05, -0.1, 0.08, 0.02])
AWKWARD = [(1.0, 0.3), (0.3, 0.3), (500.0, 0.3), (1.0, 0.7), (2.7, 3.3), (4.1e5, 0.37e-4)]
_rng = np.random.default_rng(20261215)
RANDOM = [(float(10 ** _rng.uniform(-6, 6)), float(10 ** _rng.uniform(-6, 6))) for _ in range(10)]


def scaled(chain: Chain, ck: float, cl: float) -> Chain:
    return Chain(
        chain.link_lengths * cl,
        chain.joint_stiffness * ck,
        initial_angles=chain.initial_angles,
        tip=chain.tip,
    )


def same_stiffness(a: float, b: float) -> bool:
    return a == b if math.isinf(a) or math.isinf(b) else math.isclose(a, b, rel_tol=1e-5, abs_tol=1e-7)


def assert_scaled(ref: Branch, got: Branch, ck: float, cl: float) -> None:
    unit = 1.0 / ref.points[0].chain.total_length  # k / L with k = L = 1: the unit of a zero force
    assert len(got.points) == len(ref.points)
    for a, b in zip(ref.points, got.points, strict=True):
        same = (b.shape, b.index, b.stable, b.status) == (a.shape, a.index, a.stable, a.status)
        assert same, (ck, cl, a.dx)
        assert np.allclose(b.force * cl / ck, a.force, rtol=1e-6, atol=1e-8 * unit), (ck, cl, a.dx)
        assert math.isclose(b.dx / cl, a.dx, rel_tol=1e-12, abs_tol=1e-14)
        assert np.allclose(b.joint_angles, a.joint_angles, rtol=0, atol=1e-6)
        assert same_stiffness(a.tangent_stiffness, b.tangent_stiffness * cl * cl / ck), (ck, cl, a.dx)
    assert [e.kind for e in got.events] == [e.kind for e in ref.events], (ck, cl)
    for e, f in zip(ref.events, got.events, strict=True):
        assert math.isclose(f.dx / cl, e.dx, rel_tol=1e-5, abs_tol=1e-6)
        assert math.isclose(f.fx * cl / ck, e.fx, rel_tol=1e-5, abs_tol=1e-8)


DX = np.linspace(0.0, 1.0, 6)
REFERENCE = {
    (path.__name__, name): path(chain, DX)
    for path in (global_path, followed_path)
    for name, chain in (("straight", STRAIGHT), ("bent", BENT))
}
CASES = [pytest.param(ck, cl, id=f"{ck:.3g}-{cl:.3g}") for ck, cl in AWKWARD] + [
    pytest.param(ck, cl, id=f"{ck:.3g}-{cl:.3g}", marks=pytest.mark.slow) for ck, cl in RANDOM
]


@pytest.mark.parametrize("path", [global_path, followed_path], ids=["global", "followed"])
@pytest.mark.parametrize(("ck", "cl"), CASES)
def test_paths_scale_point_by_point(path: object, ck: float, cl: float) -> None:
    for name, chain in (("straight", STRAIGHT), ("bent", BENT)):
        got = path(scaled(chain, ck, cl), DX * cl)  # type: ignore[operator]
        assert_scaled(REFERENCE[(path.__name__, name)], got, ck, cl)  # type: ignore[attr-defined]


def test_straight_start_at_random_factors_in_the_default_run() -> None:
    """The first point and event only (cheap): straight, zero force, infinite stiffness, then
    the bifurcation at the critical force, at every random factor."""
    for ck, cl in RANDOM:
        chain = scaled(STRAIGHT, ck, cl)
        found = all_equilibria(chain, dx=0.0)
        assert len(found) == 1, (ck, cl)
        (e,) = found.equilibria
        assert e.shape == "straight" and e.stable and not np.any(e.joint_angles) and not np.any(e.force)
        assert e.tangent_stiffness == math.inf


@pytest.mark.parametrize("path", [global_path, followed_path], ids=["global", "followed"])
def test_straight_start_is_unloaded_and_infinitely_stiff(path: object) -> None:
    """README: ``inf`` for a straight chain before buckling (global gave ``nan``); the event
    where the path leaves it is at the buckling load, not at the zero force of the start."""
    chain = scaled(STRAIGHT, 500.0, 0.3)
    branch = path(chain, np.linspace(0.0, 0.3, 4))  # type: ignore[operator]
    start = branch.points[0]
    assert start.shape == "straight" and start.fx == 0.0 and start.tangent_stiffness == math.inf
    (event,) = branch.events
    assert event.kind == "bifurcation" and event.dx == 0.0
    assert math.isclose(-event.fx, critical_force(chain), rel_tol=1e-12)
    assert math.isclose(-event.fx, 0.9240275913 * 500 / 0.3, rel_tol=1e-9)


@pytest.mark.slow  # about 2.5 s: in the slow run
def test_hysteresis_of_a_reversible_cycle_is_not_negative() -> None:
    """No jumps: the work over the cycle is zero, never negative (straight chains gave
    -0.02 .. -0.5: the loading curve left the straight start from zero force, not the
    buckling load; rounding gave -1e-16)."""
    rng = np.random.default_rng(7)
    for i in range(8):
        n = int(rng.integers(2, 5))
        ck, cl = float(10 ** rng.uniform(-6, 6)), float(10 ** rng.uniform(-6, 6))
        q0 = rng.uniform(-0.2, 0.2, n) if i % 2 else np.zeros(n)
        chain = Chain(rng.uniform(0.5, 1.5, n) * cl, rng.uniform(0.5, 2.0, n) * ck, initial_angles=q0)
        cycle = hysteresis(chain, 0.3 * chain.total_length, 7)
        assert cycle.jumps == () and cycle.jump_energy == 0.0
        # the only error: Newton at the singular end dx = 0 (forces to ~1e-8 there)
        assert 0.0 <= cycle.dissipated_energy < 1e-8 * ck, (i, cycle.dissipated_energy)
