"""solve_equilibrium over classes of inputs, against references that share none of its code.

* Newton's stopping test: random free-tip chains with joint stiffnesses over eight decades
  (soft joints in stiff chains) and a cantilever near its bifurcation; the tip must agree
  with a dense Newton in relative angles run to machine precision.
* Random reachable tip positions held at a point: an equilibrium is always found, and it is
  a stable one of the complete reduced-coordinate search (:func:`all_equilibria`).
* A cantilever (free tip) past buckling: the stable buckled state, never the straight one at
  status 0.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import ellipe, ellipk

import stiffchain as sc
from stiffchain.model.chain import Chain
from stiffchain.model.kinematics import unloaded_tip


def reference_free(chain: Chain, force: np.ndarray, q: np.ndarray, steps: int = 8) -> np.ndarray:
    """Dense Newton in relative angles on ``K (q - q0) = J(q)^T F``; returns the tip."""
    lengths, k, q0 = chain.link_lengths, chain.joint_stiffness, chain.initial_angles
    q = np.array(q, dtype=float)
    for _ in range(steps):
        theta = np.cumsum(q)
        jt = np.vstack([-lengths * np.sin(theta), lengths * np.cos(theta)])
        jq = np.cumsum(jt[:, ::-1], axis=1)[:, ::-1]
        r = k * (q - q0) - jq.T @ force
        w = lengths * (force[0] * np.cos(theta) + force[1] * np.sin(theta))
        tail = np.cumsum(w[::-1])[::-1]
        idx = np.arange(q.size)
        h = tail[np.maximum.outer(idx, idx)] + np.diag(k)
        q = q - np.linalg.solve(h, r)
    theta = np.cumsum(q)
    return np.array([np.dot(lengths, np.cos(theta)), np.dot(lengths, np.sin(theta))])


def test_soft_joints_in_stiff_chains_converge_to_rounding() -> None:
    """F4: the torque imbalance of a soft joint was measured against the stiffest joint."""
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(150):
        n = int(rng.integers(2, 7))
        lengths = 10.0 ** rng.uniform(-2, 2, n)
        k = 10.0 ** rng.uniform(-4, 4, n)
        chain = Chain(lengths, k, initial_angles=rng.uniform(-0.5, 0.5, n), tip="free")
        # a load of the order of the softest joint's k / L: large rotations there
        size = float(np.min(k) / lengths.sum()) * rng.uniform(0.05, 0.5)
        angle = rng.uniform(-np.pi, np.pi)
        force = size * np.array([np.cos(angle), np.sin(angle)])
        eq = sc.solve_equilibrium(chain, force=force)
        assert eq.residual <= 1e-12
        ref = reference_free(chain, force, eq.joint_angles)
        worst = max(worst, float(np.max(np.abs(eq.tip - ref))) / chain.total_length)
    assert worst < 1e-13, worst


def test_cantilever_near_its_bifurcation_converges_to_rounding() -> None:
    """F4 (a): a long cantilever just past buckling, from a mode-shaped guess."""
    n = 400
    a = 1.0 / n
    chain = Chain.uniform(n, length=a, stiffness=1 / a, base_stiffness=1 / a, tip="free")
    pcr = sc.critical_force(chain)
    mode = sc.buckling(chain, modes=1).modes[0].joint_angles
    guess = mode / np.cumsum(mode)[-1] * np.radians(20)
    force = np.array([-1.0154 * pcr, 0.0])
    eq = sc.solve_equilibrium(chain, force=force, initial_guess=guess)
    assert eq.status == 0 and eq.index == 0
    ref = reference_free(chain, force, eq.joint_angles, steps=4)
    assert float(np.max(np.abs(eq.tip - ref))) < 1e-13


def random_chain(rng: np.random.Generator) -> Chain:
    n = int(rng.integers(2, 6))
    return Chain(rng.uniform(1, 10, n), rng.uniform(1, 25, n), initial_angles=rng.uniform(-0.8, 0.8, n))


def random_reachable_tip(rng: np.random.Generator, chain: Chain) -> np.ndarray:
    total = chain.total_length
    inner = max(0.0, 2 * float(np.max(chain.link_lengths)) - total)
    r = rng.uniform(inner + 0.02 * (total - inner), total - 0.02 * (total - inner))
    a = rng.uniform(-np.pi, np.pi)
    return np.array([r * np.cos(a), r * np.sin(a)])


def dense_check(chain: Chain, eq: sc.Equilibrium) -> tuple[float, float]:
    """Relative torque imbalance and smallest reduced-Hessian eigenvalue / max k, densely."""
    lengths, k, q0 = chain.link_lengths, chain.joint_stiffness, chain.initial_angles
    q, force = eq.joint_angles, eq.force
    theta = np.cumsum(q)
    jt = np.vstack([-lengths * np.sin(theta), lengths * np.cos(theta)])
    jq = np.cumsum(jt[:, ::-1], axis=1)[:, ::-1]
    imbalance = k * (q - q0) - jq.T @ force
    scale = k + np.hypot(*force) * np.cumsum(lengths[::-1])[::-1]
    w = lengths * (force[0] * np.cos(theta) + force[1] * np.sin(theta))
    tail = np.cumsum(w[::-1])[::-1]
    idx = np.arange(q.size)
    h = tail[np.maximum.outer(idx, idx)] + np.diag(k)
    _, _, vt = np.linalg.svd(jq)
    z = vt[2:].T
    if z.shape[1] == 0:  # two links held at a point: no freedom left
        return float(np.max(np.abs(imbalance) / scale)), np.inf
    return float(np.max(np.abs(imbalance) / scale)), float(np.linalg.eigvalsh(z.T @ h @ z)[0] / np.max(k))


def check_held_tips(seed: int, count: int, compare_up_to: int) -> None:
    rng = np.random.default_rng(seed)
    listed = 0
    for _ in range(count):
        chain = random_chain(rng)
        tip = random_reachable_tip(rng, chain)
        eq = sc.solve_equilibrium(chain, tip=tip)
        assert eq.residual <= 1e-12 and eq.index == 0
        assert np.max(np.abs(eq.tip - tip)) < 1e-12 * chain.total_length
        imbalance, lowest = dense_check(chain, eq)
        assert imbalance < 1e-12 and lowest > 0, (chain, tip)
        if chain.n > compare_up_to or np.max(np.abs(eq.joint_angles - chain.initial_angles)) >= np.pi:
            continue  # a spring wound beyond half a turn: outside all_equilibria's domain
        x0, y0 = unloaded_tip(chain)
        found = sc.all_equilibria(chain, dx=float(x0 - tip[0]), dy=float(tip[1] - y0))
        if not found.equilibria:
            continue  # the reduced grid misses thin feasible sets near the edge of reach
        same = [e for e in found.stable if np.max(np.abs(e.joint_angles - eq.joint_angles)) < 1e-6]
        assert same, (chain, tip)
        assert np.allclose(same[0].force, eq.force, rtol=1e-9, atol=1e-9 * np.max(np.abs(eq.force)))
        listed += 1
    assert listed > count // 4


@pytest.mark.slow  # about 5 s: in the slow run
def test_random_held_tips_find_a_stable_equilibrium() -> None:
    """Issue 7.6: about one random reachable tip in ten raised ConvergenceError (the tip
    moved on a straight line through the hole around the base, or across a fold).  Each
    answer is checked densely (torques, reduced Hessian) and, inside the search domain of
    the complete search (springs within half a turn), found among its stable equilibria."""
    check_held_tips(3, 60, 3)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(11, 15))
def test_random_held_tips_campaign(seed: int) -> None:
    check_held_tips(seed, 50, 4)  # 200 tips in four parts, so the slow run's workers share them


@pytest.mark.slow  # about 2 s of CPU: in the slow run
def test_cantilever_past_buckling_is_buckled_not_straight() -> None:
    """F5/D4: a free tip above its buckling load came back straight (index 1), at status 0
    from a small guess; the advice pointed at tools that refuse free tips."""
    n = 30
    a = 1.0 / n
    chain = Chain.uniform(n, length=a, stiffness=1 / a, base_stiffness=2 / a, tip="free")
    pcr = sc.critical_force(chain)
    for ratio in (1.05, 1.5184, 3.0):
        eq = sc.solve_equilibrium(chain, force=(-ratio * pcr, 0.0))
        assert eq.index == 0 and abs(eq.tip[1]) > 0.1, (ratio, eq.tip, eq.message)
        ref = reference_free(chain, np.array([-ratio * pcr, 0.0]), eq.joint_angles)
        assert np.max(np.abs(eq.tip - ref)) < 1e-12
    # a long cantilever (the minimiser must cope with k ~ n): the elastica, alpha = 100 deg
    n = 1000
    a = 1.0 / n
    chain = Chain.uniform(n, length=a, stiffness=1 / a, base_stiffness=2 / a, tip="free")
    p = np.sin(np.radians(50.0))  # tip rotation 100 deg: P = K(p)^2 EI / l^2
    big_k, big_e = ellipk(p * p), ellipe(p * p)
    eq = sc.solve_equilibrium(chain, force=(-(big_k**2), 0.0))
    assert eq.index == 0
    assert abs(eq.tip[0] - (2 * big_e / big_k - 1)) < 2e-6 and abs(abs(eq.tip[1]) - 2 * p / big_k) < 2e-6
    # an imperfect cantilever loaded past buckling (D4) and a warm start that lands straight
    chain = Chain.uniform(50, length=0.02, stiffness=50, tip="free")
    eq = sc.solve_equilibrium(chain, force=(-3.0, -0.001))
    assert eq.index == 0 and eq.tip[1] < -0.1
    straight = sc.solve_equilibrium(chain, force=(-3.0, 0.0), initial_guess=np.full(50, 1e-4))
    assert straight.index == 1 and straight.status == 1


def test_guess_on_an_unstable_dead_load_state_is_flagged() -> None:
    chain = Chain.uniform(3, stiffness=1.0, tip="free")
    eq = sc.solve_equilibrium(chain, force=(-5.0, 0.0), initial_guess=[0.0, 0.0, 0.0])
    assert eq.index >= 1 and eq.status == 1 and "unstable" in eq.message


@pytest.mark.slow  # about 4 s: in the slow run
def test_passive_joints_at_tiny_loads_converge() -> None:
    """Per-joint residuals: a passive joint is measured against |F| R alone, so its torque
    must carry only its own rounding, also when the load is tiny."""
    rng = np.random.default_rng(5)
    for _ in range(40):
        n = int(rng.integers(3, 7))
        k = rng.uniform(1, 25, n)
        k[rng.integers(0, n)] = 0.0  # one passive joint (two make a mechanism)
        chain = Chain(rng.uniform(1, 10, n), k, initial_angles=rng.uniform(-0.8, 0.8, n))
        x0, y0 = unloaded_tip(chain)
        for step in (1e-9, 1e-5, 1e-2):
            tip = np.array([x0, y0]) * (1 - step)
            eq = sc.solve_equilibrium(chain, tip=tip)
            assert eq.residual <= 1e-12 and eq.index == 0
            assert dense_check(chain, eq)[0] < 1e-12
