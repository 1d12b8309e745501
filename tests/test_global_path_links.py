"""global_path from a straight chain's singular start, for every size the CLI accepts (M7)."""

from __future__ import annotations

import numpy as np
import pytest

import stiffchain as sc
from stiffchain.search.paths import GLOBAL_MAX_LINKS


def check_straight_start(n: int, points: int) -> None:
    chain = sc.Chain.uniform(n, stiffness=1.0)
    dxs = np.linspace(0.0, 0.5 * chain.total_length, points)  # as the CLI by default
    path = sc.global_path(chain, dxs, method="multistart")
    assert [e.kind for e in path.events] == ["bifurcation"]  # no jump between mirror images
    assert [p.index for p in path.points] == [0] * points
    assert [p.shape for p in path.points[1:]] == ["U"] * (points - 1)
    # the global minimum is no higher than any stable state the search lists there
    for p in path.points[1:]:
        found = sc.all_equilibria(chain, dx=p.dx, method="multistart", starts=10, seed=1)
        assert chain.strain_energy(p.joint_angles) <= min(found.energies) * (1 + 1e-9)


@pytest.mark.slow  # about 4.5 s: in the slow run
def test_straight_start_leaves_on_the_minimum_without_a_false_jump() -> None:
    check_straight_start(6, 3)


@pytest.mark.slow
@pytest.mark.parametrize("n", range(17, GLOBAL_MAX_LINKS + 1))
def test_straight_start_up_to_the_cli_limit(n: int) -> None:
    """17 to 20 links raised 'no stable equilibrium to jump to at dx=5.07e-07'."""
    check_straight_start(n, 3)
