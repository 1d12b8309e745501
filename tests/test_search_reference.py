"""The O(n) core against the dense reference implementation (stiffchain.search.reference).

The search solves with the core (absolute angles, bordered solves, Sylvester's law); the
reference poses the same problem in relative angles with dense matrices and a dense
eigen-decomposition.  On random chains held at random reachable tip points both must give
every equilibrium the same residual norm, index, smallest reduced eigenvalue and tangent
stiffness, and the reference Newton must settle on the configuration the core found.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from stiffchain import Chain
from stiffchain.mechanics import LoadCase, Potential
from stiffchain.model.kinematics import absolute_angles, joint_distance, tip_position
from stiffchain.results import Equilibrium
from stiffchain.search import all_equilibria, reference

CHAINS = 24


def _random_case(seed: int) -> tuple[Chain, float, float]:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 7))
    lengths = rng.uniform(0.5, 1.5, n)
    stiffness = 10.0 ** rng.uniform(-1, 1, n)
    if rng.random() < 0.3:
        stiffness[0] = 0.0  # a pinned base
    chain = Chain(lengths, stiffness, initial_angles=rng.uniform(-0.3, 0.3, n))
    x0, y0 = tip_position(chain.link_lengths, chain.initial_angles)
    reach = float(np.hypot(x0, y0))
    shrink = rng.uniform(0.05, 0.6) * reach
    angle = float(np.arctan2(y0, x0))
    target = (reach - shrink) * np.array([np.cos(angle), np.sin(angle)])
    return chain, float(x0 - target[0]), float(target[1] - y0)


def _equilibria(seed: int) -> list[Equilibrium]:
    chain, dx, dy = _random_case(seed)
    if chain.n <= 4:
        found = all_equilibria(chain, dx=dx, dy=dy, method="reduced")
    else:
        found = all_equilibria(chain, dx=dx, dy=dy, method="multistart", starts=40)
    assert found.equilibria, f"seed {seed}: no equilibrium"
    return list(found.equilibria)


@pytest.mark.parametrize("seed", range(CHAINS))
def test_core_and_reference_agree_on_random_chains(seed: int) -> None:
    for eq in _equilibria(seed):
        chain = eq.chain
        q = np.asarray(eq.joint_angles, dtype=float)
        force = np.asarray(eq.force, dtype=float)
        _, res = reference.residual(chain, q, force, eq.tip)
        assert res <= reference.NEWTON_TOL and eq.residual <= reference.NEWTON_TOL
        assert_allclose(res, eq.residual, atol=1e-14)
        index, mu, _ = reference.stability(chain, q, force)
        assert index == eq.index, (seed, q.tolist())
        h = reference.hessian_theta(chain, q, force)
        assert_allclose(mu, eq.min_eigenvalue, rtol=1e-7, atol=1e-9 * float(np.max(np.abs(h))))
        _, dforce = reference.sensitivity(chain, q, force, np.array([1.0, 0.0]))
        assert_allclose(
            dforce[0], eq.tangent_stiffness, rtol=1e-7, atol=1e-9 * float(np.max(chain.joint_stiffness))
        )


@pytest.mark.parametrize("seed", range(0, CHAINS, 3))
def test_reference_newton_settles_where_the_core_did(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    for eq in _equilibria(seed):
        q = np.asarray(eq.joint_angles, dtype=float)
        start = q + rng.normal(0.0, 1e-3, q.size)
        solve = reference.newton(eq.chain, eq.tip, start)
        assert solve.converged
        assert joint_distance(eq.chain, solve.q, q) < 1e-8
        assert_allclose(solve.force, eq.force, rtol=1e-7, atol=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_dense_hessian_in_theta_is_the_core_tridiagonal_one(seed: int) -> None:
    chain = _random_case(seed)[0]
    rng = np.random.default_rng(seed)
    q = chain.initial_angles + rng.normal(0.0, 0.5, chain.n)
    force = rng.normal(0.0, 1.0, 2)
    potential = Potential(chain, LoadCase("pinned", point=(0.0, 0.0)))
    d, e = potential.hessian(absolute_angles(q), -force)
    dense = np.diag(d) + np.diag(e, 1) + np.diag(e, -1)
    assert_allclose(
        reference.hessian_theta(chain, q, force), dense, atol=1e-12 * float(np.max(np.abs(dense)))
    )
