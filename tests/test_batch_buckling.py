"""Batched buckling and batched held-tip equilibria (critical.batch) against the one-chain solvers."""

from __future__ import annotations

import numpy as np
import pytest

from stiffchain.continuation import curve
from stiffchain.critical import buckling
from stiffchain.critical.batch import batch_buckling, batch_critical_forces, batch_equilibria
from stiffchain.errors import InputError
from stiffchain.model import Chain


def random_rows(
    rng: np.random.Generator, rows: int, n: int, spread: float = 10.0
) -> tuple[np.ndarray, np.ndarray]:
    lengths = np.exp(rng.uniform(0, np.log(spread), (rows, n)))
    stiffness = np.exp(rng.uniform(0, np.log(spread), (rows, n)))
    return lengths, stiffness


@pytest.mark.parametrize("tip", ["roller", "free"])
@pytest.mark.parametrize("n", [2, 3, 6, 10])
def test_every_mode_equals_buckling_on_random_chains(tip: str, n: int) -> None:
    rng = np.random.default_rng(n + (0 if tip == "roller" else 100))
    lengths, stiffness = random_rows(rng, 40, n)
    if tip == "roller":
        stiffness[:8, rng.integers(0, n)] = 0.0  # one passive joint in some rows
    modes = n - 1 if tip == "roller" else n
    result = batch_buckling(lengths, stiffness, tip=tip, modes=modes, vectors=True)
    assert result.forces.shape == (40, modes)
    for row in range(40):
        one = buckling(Chain(lengths[row], stiffness[row], tip=tip))  # type: ignore[arg-type]
        assert np.allclose(result.forces[row], one.forces, rtol=1e-12, atol=0.0)
        if result.row_status[row] == 0:
            shapes = np.array([m.joint_angles for m in one.modes])
            assert np.allclose(result.joint_angles[row], shapes, atol=1e-8)  # type: ignore[index]


def test_critical_force_of_wide_spreads_is_accurate() -> None:
    # k and L spanning 1e6 and 1e3: the largest flexibility eigenvalue keeps its relative accuracy
    rng = np.random.default_rng(7)
    lengths, stiffness = random_rows(rng, 30, 8, spread=1e3)
    stiffness = stiffness**2
    forces, status = batch_critical_forces(lengths, stiffness)
    assert (status == 0).all()
    for row in range(30):
        expected = buckling(Chain(lengths[row], stiffness[row])).critical_force
        assert forces[row] == pytest.approx(expected, rel=1e-12)


def test_nearly_passive_joints_under_a_roller_keep_their_accuracy() -> None:
    # one joint 1e4..1e16 times softer than the rest: the projected form would lose those digits,
    # such rows are solved again with that joint eliminated, and tend to the passive-joint form
    rng = np.random.default_rng(4)
    lengths, stiffness = random_rows(rng, 60, 6)
    soft = rng.integers(0, 6, 60)
    softness = 10.0 ** -rng.uniform(4, 16, 60)
    stiffness[np.arange(60), soft] *= softness
    result = batch_buckling(lengths, stiffness, modes=3, vectors=True)
    assert result.success
    for row in range(60):
        one = buckling(Chain(lengths[row], stiffness[row]), modes=3)
        assert np.allclose(result.forces[row], one.forces, rtol=1e-12, atol=0.0)
        shapes = np.array([m.joint_angles for m in one.modes])
        assert np.allclose(result.joint_angles[row], shapes, atol=1e-8)  # type: ignore[index]
    passive = stiffness.copy()
    passive[np.arange(60), soft] = 0.0
    limit = batch_critical_forces(lengths, passive)[0]
    very = softness < 1e-9
    assert very.sum() > 20
    assert np.allclose(result.forces[very, 0], limit[very], rtol=1e-6)


def test_closed_forms_and_scale_invariance() -> None:
    # one free link: k / L; three roller links with a pinned base: k / L (the paper's mode 1,-1,-1)
    forces, _ = batch_critical_forces([[2.0], [0.5]], [[3.0], [7.0]], tip="free")
    assert forces.tolist() == pytest.approx([1.5, 14.0], rel=1e-14)
    forces, _ = batch_critical_forces([[2.0] * 3], [[0.0, 5.0, 5.0]])
    assert forces[0] == pytest.approx(2.5, rel=1e-13)
    rng = np.random.default_rng(3)
    lengths, stiffness = random_rows(rng, 20, 5)
    base = batch_critical_forces(lengths, stiffness)[0]
    scaled = batch_critical_forces(3.0 * lengths, 7.0 * stiffness)[0]
    assert np.allclose(scaled, base * 7.0 / 3.0, rtol=1e-13)


def test_mechanism_rows_are_flagged_and_leave_the_others_alone() -> None:
    lengths = np.ones((3, 4))
    stiffness = np.array([[1.0, 0.0, 0.0, 1.0], [1.0, 1.0, 1.0, 1.0], [0.0, 1.0, 1.0, 1.0]])
    result = batch_buckling(lengths, stiffness)
    assert result.row_status.tolist() == [1, 0, 0]
    assert np.isnan(result.forces[0]).all()
    assert result.forces[1, 0] == pytest.approx(buckling(Chain.uniform(4)).critical_force, rel=1e-13)
    assert not result.success and "1 of 3 rows" in result.message
    free = batch_buckling(lengths[1:], stiffness[1:], tip="free")
    assert free.row_status.tolist() == [0, 1]  # a passive base joint under a free tip


@pytest.mark.parametrize(
    ("lengths", "stiffness", "words"),
    [
        ([[1.0, -1.0]], [[1.0, 1.0]], "positive"),
        ([[1.0, np.nan]], [[1.0, 1.0]], "not finite"),
        ([[1.0, 1.0]], [[1.0, -1.0]], "zero or positive"),
        ([[1.0, 1.0]], [[1.0, 1.0, 1.0]], "shape"),
    ],
)
def test_bad_batches_are_refused(
    lengths: list[list[float]], stiffness: list[list[float]], words: str
) -> None:
    with pytest.raises(InputError, match=words):
        batch_buckling(lengths, stiffness)
    with pytest.raises(InputError, match="modes"):
        batch_buckling([[1.0, 1.0]], [[1.0, 1.0]], modes=2)
    with pytest.raises(InputError, match="tip"):
        batch_buckling([[1.0, 1.0]], [[1.0, 1.0]], tip="pinned")


def test_held_tip_equilibria_equal_the_traced_curve() -> None:
    # random bent roller chains at a shortening: force, angles, stability and the loaded tip
    # stiffness matrix against the path tracer's points (an independent O(n) solver)
    rng = np.random.default_rng(11)
    rows, n = 3, 5
    lengths = rng.uniform(0.5, 1.5, (rows, n))
    stiffness = rng.uniform(0.5, 2.0, (rows, n))
    rest = rng.uniform(-0.2, 0.2, (rows, n))
    dx = 0.25
    points = [curve(Chain(lengths[r], stiffness[r], rest[r]), dx_values=[dx]).points[0] for r in range(rows)]
    theta0 = np.cumsum(rest, axis=1)
    target = np.stack(
        [np.sum(lengths * np.cos(theta0), axis=1) - dx, np.sum(lengths * np.sin(theta0), axis=1)], axis=1
    )
    start = np.array([p.joint_angles for p in points]) + 0.03
    solved = batch_equilibria(lengths, stiffness, rest, target, start)
    assert solved.success
    for r, point in enumerate(points):
        assert np.allclose(solved.joint_angles[r], point.joint_angles, atol=1e-10)
        assert np.allclose(solved.tip_force[r], point.force, rtol=1e-9, atol=1e-11)
        assert solved.index[r] == point.index
        assert point.stiffness_matrix is not None
        assert np.allclose(solved.stiffness[r], point.stiffness_matrix, rtol=1e-7, atol=1e-9)


def test_held_tip_stiffness_is_the_derivative_of_the_force() -> None:
    rng = np.random.default_rng(5)
    lengths, stiffness = rng.uniform(0.5, 1.5, (4, 4)), rng.uniform(0.5, 2.0, (4, 4))
    rest = rng.uniform(-0.3, 0.3, (4, 4))
    start = rest  # from the unloaded state to the nearby equilibrium at a small shortening
    theta0 = np.cumsum(rest, axis=1)
    tip = np.stack([np.sum(lengths * np.cos(theta0), 1) - 0.05, np.sum(lengths * np.sin(theta0), 1)], 1)
    base = batch_equilibria(lengths, stiffness, rest, tip, start, steps=4)
    assert base.success and (base.index == 0).all()
    h = 1e-6
    for axis in range(2):
        step = np.zeros(2)
        step[axis] = h
        plus = batch_equilibria(lengths, stiffness, rest, tip + step, base.joint_angles)
        minus = batch_equilibria(lengths, stiffness, rest, tip - step, base.joint_angles)
        derivative = (plus.tip_force - minus.tip_force) / (2 * h)
        assert np.allclose(base.stiffness[:, :, axis], derivative, rtol=1e-6, atol=1e-7)


def test_unreachable_tip_rows_are_flagged() -> None:
    solved = batch_equilibria(
        np.ones((2, 3)),
        np.ones((2, 3)),
        np.zeros((2, 3)),
        [[2.5, 0.0], [3.5, 0.0]],
        [
            [0.3, -0.3, -0.3],
            [0.3, -0.3, -0.3],
        ],
    )
    assert solved.row_status.tolist() == [0, 1]
    assert solved.index[1] == -1 and not solved.success
