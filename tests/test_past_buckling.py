"""A roller chain loaded past its critical force lands on a stable buckled state, every size.

Review finding: with a pinned base the fallback critical direction (the lowest eigenvector
of the unreduced Hessian, a rigid rotation) vanished on the roller's constraint set, so two-link
chains came back straight and unstable.  The exact branches of the two- and three-link chains
(``P L / k = phi / sin(phi)``, shortening ``2 L (1 - cos(phi))``) check the state reached.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import brentq

import stiffchain as sc


@pytest.mark.parametrize("base", [0.0, 1.0])
@pytest.mark.parametrize("n", [2, 3, 4, 6, 8])
@pytest.mark.parametrize("ratio", [1.05, 1.2, 1.5])
def test_past_the_critical_force_the_state_is_stable_and_bent(base: float, n: int, ratio: float) -> None:
    chain = sc.Chain.uniform(n, base_stiffness=base)
    e = sc.solve_equilibrium(chain, axial_force=-ratio * sc.critical_force(chain))
    assert e.index == 0 and e.residual < 1e-10, (e.index, e.residual, e.message)
    assert e.dx > 1e-3, e.dx  # bent, not the straight (unstable) state


@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("scale", [(1.0, 1.0), (500.0, 0.3)])
def test_pinned_chains_land_on_their_exact_branch(n: int, scale: tuple[float, float]) -> None:
    k, length = scale
    chain = sc.Chain.uniform(n, length=length, stiffness=k, base_stiffness=0.0)
    ratio = 1.2
    e = sc.solve_equilibrium(chain, axial_force=-ratio * sc.critical_force(chain))
    phi = brentq(lambda p: p / np.sin(p) - ratio, 1e-6, 3.0)
    assert e.index == 0
    assert_allclose(e.dx, 2.0 * length * (1.0 - np.cos(phi)), rtol=1e-10)


def test_curve_refuses_dx_max_beside_dx_values() -> None:
    with pytest.raises(sc.InputError, match="dx_max"):
        sc.curve(sc.Chain.uniform(3), [0.1, 0.2], dx_max=1.0)
