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
from stiffchain.model import Chain
from stiffchain.path import unloaded_tip
from stiffchain.reach import check_shortening

FACTORS = (1e-6, 1e-3, 1.0, 1e3, 1e6)
PAIRS = [(ck, cl) for ck, cl in itertools.product(FACTORS, FACTORS) if (ck, cl) != (1.0, 1.0)]
SOME_PAIRS = [(1e-6, 1e6), (1e6, 1e-6), (1e6, 1e6), (1e-6, 1e-6), (1e3, 1.0), (1.0, 1e-3)]


def scaled(chain: Chain, ck: float, cl: float) -> Chain:
    return Chain(chain.link_lengths * cl, chain.joint_stiffness * ck, initial_angles=chain.initial_angles,
                 tip=chain.tip)


def same_equilibrium(a: sc.Equilibrium, b: sc.Equilibrium, ck: float, cl: float, rtol: float = 1e-8) -> None:
    fscale = max(float(np.max(np.abs(a.force))), 1e-300)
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
        q1 = brentq(lambda a, ls=lengths, y=y0: ls[0] * np.sin(a) + ls[1] * np.sin(a + 0.25) - y, 0.0, 0.5,
                    xtol=1e-300)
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
        x_full = float(np.sqrt(chain.total_length ** 2 - y0 ** 2))
        with pytest.raises(sc.InputError, match="infinite force"):
            check_shortening(chain, float(x0 - x_full), "dx")
