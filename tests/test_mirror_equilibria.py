"""A straight chain held on its axis is mirror-symmetric: its equilibria come in pairs.

``q -> -q`` (with ``fy -> -fy``) maps every equilibrium to one of the same energy and
index, so a set reported as complete must hold both members of every pair.
"""

from __future__ import annotations

import numpy as np
import pytest

import stiffchain as sc


def _has_mirror(found: sc.EquilibriumSet, e: sc.Equilibrium) -> bool:
    return any(np.abs(other.joint_angles + e.joint_angles).max() < 1e-6 for other in found.equilibria)


def _check_closed(found: sc.EquilibriumSet) -> None:
    for e in found.equilibria:
        straight = np.abs(e.joint_angles[1:]).max() < 1e-9
        assert straight or _has_mirror(found, e), (e, found.message)


def test_the_reported_straight_four_link_chain_gets_its_missing_mirror_image() -> None:
    # found by independent verification: 7 equilibria with complete=True, one of a pair missing
    lengths = [1.0524213559718285, 3.3624524147509134, 4.790699328060597, 1.95329113036592]
    stiffness = [16.19583870487739, 10.130182477276776, 18.407054513829735, 16.692784265641464]
    found = sc.all_equilibria(sc.Chain(lengths, stiffness), dx=4.415014604476377)
    assert found.complete
    assert len(found.equilibria) == 8
    _check_closed(found)
    for e in found.equilibria:  # each mirror pair has one energy and one index
        twin = next(o for o in found.equilibria if np.abs(o.joint_angles + e.joint_angles).max() < 1e-6)
        assert twin.index == e.index
        np.testing.assert_allclose(twin.fx, e.fx, rtol=1e-9)
        np.testing.assert_allclose(twin.fy, -e.fy, rtol=1e-9, atol=1e-9 * abs(e.fx))


@pytest.mark.parametrize("case", range(6))
def test_random_straight_chains_give_mirror_closed_sets(case: int) -> None:
    rng = np.random.default_rng(900 + case)
    n = int(rng.integers(3, 5))
    lengths = rng.uniform(0.3, 3.0, n) * 10.0 ** rng.uniform(-3, 3)
    stiffness = rng.uniform(1.0, 25.0, n) * 10.0 ** rng.uniform(-3, 3)
    if case % 3 == 0:
        stiffness[0] = 0.0  # pinned base
    chain = sc.Chain(lengths, stiffness)
    dx = float(rng.uniform(0.05, 0.8)) * chain.total_length
    found = sc.all_equilibria(chain, dx=dx)
    _check_closed(found)
