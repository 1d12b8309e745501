"""Path following does not depend on units: every stiffness times c_k, every length times c_L.

Then forces scale by c_k/c_L, lengths (dx, the tip) by c_L, the tangent stiffness by
c_k/c_L^2; angles, statuses and the kinds of the events stay the same.  Checked for
``curve``, ``trace_path`` (both controls) and ``buckled_branches`` with c_k and c_L from
1e-6 to 1e6.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache

import numpy as np
import pytest
from numpy.testing import assert_allclose

from stiffchain import Chain
from stiffchain.continuation import buckled_branches, curve, trace_path
from stiffchain.results import Branch

SCALES = [(1e-6, 1e-6), (1e-6, 1e6), (1e6, 1e-6), (1e6, 1e6), (1e3, 1e-3)]
BENT = Chain([1.0, 0.6, 1.4, 0.9], [1.0, 2.5, 0.7, 1.8], initial_angles=[0.3, -0.5, 0.2, 0.4])
STRAIGHT = Chain.uniform(4, length=1.0, stiffness=1.0)  # an elastic base: its modes hold a tip reaction
TAPERED = Chain([0.30, 0.28, 0.25, 0.22, 0.18, 0.15], [500.0, 400.0, 300.0, 200.0, 120.0, 80.0])


def _scaled(chain: Chain, c_k: float, c_l: float) -> Chain:
    return Chain(
        (chain.link_lengths * c_l).tolist(),
        (chain.joint_stiffness * c_k).tolist(),
        initial_angles=chain.initial_angles.tolist(),
        tip=chain.tip,
    )


def _same(a: Branch, b: Branch, c_k: float, c_l: float) -> None:
    assert b.status == a.status, (a.message, b.message)
    assert [e.kind for e in b.events] == [e.kind for e in a.events]
    assert len(b.points) == len(a.points)
    f_unit = float(np.max([np.abs(p.force).max() for p in a.points] + [1.0]))
    for p, q in zip(a.points, b.points, strict=True):
        assert_allclose(q.joint_angles, p.joint_angles, rtol=0, atol=1e-8)
        assert_allclose(q.force / (c_k / c_l), p.force, rtol=0, atol=1e-8 * f_unit)
        assert_allclose(q.tip / c_l, p.tip, rtol=0, atol=1e-10 * 4)
        assert_allclose(q.dx / c_l, p.dx, rtol=0, atol=1e-10 * 4)
        assert q.index == p.index
        if np.isfinite(p.tangent_stiffness):
            assert_allclose(q.tangent_stiffness / (c_k / c_l**2), p.tangent_stiffness, rtol=1e-6, atol=1e-8)
    for e, g in zip(a.events, b.events, strict=True):
        assert_allclose(g.dx / c_l, e.dx, rtol=0, atol=1e-8)


FRONT_DOORS: dict[str, Callable[[Chain, float, float], Branch]] = {
    "curve bent": lambda c, ck, cl: curve(c, np.array([0.05, 0.2, 0.6, -0.05]) * cl),
    "trace_path dx": lambda c, ck, cl: trace_path(c, dx_max=0.8 * cl, steps=20, targets=[0.1 * cl]),
    "trace_path force": lambda c, ck, cl: trace_path(c, control="force", force_max=-1.5 * ck / cl, steps=20),
}


@cache
def _unscaled(door: str) -> Branch:
    return FRONT_DOORS[door](BENT, 1.0, 1.0)


@cache
def _unscaled_straight() -> tuple[Branch, ...]:
    return buckled_branches(STRAIGHT, modes=2, dx_max=0.5, steps=30)


@pytest.mark.parametrize("c_k,c_l", SCALES)
@pytest.mark.parametrize("door", list(FRONT_DOORS))
def test_bent_chain_paths_scale(door: str, c_k: float, c_l: float) -> None:
    base = _unscaled(door)
    scaled = FRONT_DOORS[door](_scaled(BENT, c_k, c_l), c_k, c_l)
    _same(base, scaled, c_k, c_l)


@pytest.mark.parametrize("c_k,c_l", SCALES)
def test_straight_chain_with_elastic_base_leaves_the_straight_path(c_k: float, c_l: float) -> None:
    """At any scale (the leave test compared link angles against a direction holding the tip
    reaction, a force: beyond k/L of about 60 no branch left the straight path)."""
    base = _unscaled_straight()
    scaled = buckled_branches(_scaled(STRAIGHT, c_k, c_l), modes=2, dx_max=0.5 * c_l, steps=30)
    for a, b in zip(base, scaled, strict=True):
        assert a.status == 0 and len(a.points) > 5, a.message
        _same(a, b, c_k, c_l)
    followed = curve(_scaled(STRAIGHT, c_k, c_l), dx_max=0.5 * c_l, points=5)
    assert followed.status == 0 and len(followed.points) == 6, followed.message


def test_tapered_arm_in_si_units_buckles_and_follows() -> None:
    """new-user-trial D2: k ~ 500 N m/rad, L ~ 0.3 m gave no post-buckling curve at all."""
    branch = curve(TAPERED, dx_max=0.6, points=6)
    assert branch.status == 0, branch.message
    assert len(branch.points) == 7
    forces = [-p.fx for p in branch.points[1:]]
    assert forces[0] == pytest.approx(365.0637549, rel=1e-9)  # the critical force, then rising
    assert all(np.diff(forces) > 0)
    assert all(p.stable for p in branch.points[1:])
