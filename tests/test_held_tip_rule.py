"""A held tip defaults to where the unloaded chain has it, in Python, model files and the CLI.

A bent chain pinned or clamped with no point or angle given starts in equilibrium (status 0
at load factor 0), keeps its tip there along the whole path, and the reported reactions
balance the applied loads at every joint (the torque balance written out here).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from stiffchain.cli import build_parser
from stiffchain.cli.options import chain_from_args, load_case_from_args
from stiffchain.continuation.loaded import load_path
from stiffchain.errors import InputError
from stiffchain.mechanics.loading import LoadCase
from stiffchain.model.chain import Chain
from stiffchain.model.kinematics import joint_positions, unloaded_tip

SCALES = {"unit": (1.0, 1.0), "SI": (500.0, 0.3)}  # (k in N m/rad, L in m)


def random_bent_chain(rng: np.random.Generator, stiffness: float, length: float) -> Chain:
    n = int(rng.integers(3, 7))
    return Chain(
        length * rng.uniform(0.5, 1.5, n) / n,
        stiffness * rng.uniform(0.5, 2.0, n),
        rng.uniform(-0.4, 0.4, n),
        "free",
    )


def torque_imbalance(chain: Chain, theta: np.ndarray, force: np.ndarray, moment: float) -> np.ndarray:
    """``k_i (q_i - q0_i) - (p - p_i) x F - M`` per joint, relative to ``k_i + |F| |p - p_i| + |M|``.

    ``F`` the total tip force (applied plus reaction), ``M`` the total tip moment.
    """
    q = np.diff(theta, prepend=0.0)
    joints = joint_positions(chain.link_lengths, q)
    arm = joints[-1] - joints[:-1]
    torque = arm[:, 0] * force[1] - arm[:, 1] * force[0]
    spring = chain.joint_stiffness * (q - chain.initial_angles)
    size = chain.joint_stiffness + float(np.hypot(*force)) * np.hypot(arm[:, 0], arm[:, 1]) + abs(moment)
    return np.asarray(np.abs(spring - torque - moment) / size)


@pytest.mark.parametrize("scale", sorted(SCALES))
@pytest.mark.parametrize("tip", ["pinned", "clamped"])
def test_held_tip_defaults_to_the_unloaded_tip_and_angle(tip: str, scale: str) -> None:
    stiffness, length = SCALES[scale]
    rng = np.random.default_rng(sum(map(ord, tip + scale)))
    for _ in range(4):
        chain = random_bent_chain(rng, stiffness, length)
        total = chain.total_length
        force = rng.uniform(-0.5, 0.5, 2) * stiffness / total
        moment = float(rng.uniform(-0.3, 0.3)) * stiffness
        case = LoadCase(tip, force=force, moment=moment)  # type: ignore[arg-type]
        rest, rest_angle = unloaded_tip(chain), float(np.sum(chain.initial_angles))
        assert np.array_equal(case.held_point(chain), rest)
        assert case.held_angle(chain) == rest_angle
        path = load_path(chain, case, load_max=1.0, steps=20)
        start = path.points[0]
        assert start.load_factor == 0.0 and int(start.status) == 0, start.message
        assert abs(path.points[-1].load_factor - 1.0) < 1e-12
        for point in path.points:
            np.testing.assert_allclose(point.tip, rest, rtol=0, atol=1e-12 * total)
            if tip == "clamped":
                assert abs(point.tip_angle - rest_angle) < 1e-12
                assert point.reaction_moment is not None
            applied = moment * point.load_factor
            held = applied + (point.reaction_moment or 0.0)
            assert np.max(torque_imbalance(chain, point.theta, point.tip_force, held)) < 1e-10


def test_the_rule_is_the_same_in_python_a_model_file_and_the_flags(tmp_path: Path) -> None:
    angles = "0.1 -0.3 0.25 0.2"
    flags = f"--links 4 --stiffness 2 --initial-angles {angles} --tip clamped --force 0 -0.1".split()
    model = tmp_path / "bent.toml"
    model.write_text(
        "links = 4\nstiffness = 2.0\ninitial_angles = [0.1, -0.3, 0.25, 0.2]\n"
        'tip = "clamped"\n[load]\nforce = [0.0, -0.1]\n'
    )
    python = LoadCase("clamped", force=(0.0, -0.1))
    for argv in (["equilibrium", *flags], ["equilibrium", str(model)]):
        args = build_parser().parse_args(argv)
        _name, chain = chain_from_args(args)
        case = load_case_from_args(args, chain)
        assert case.point is not None and case.tip_angle is not None  # written out
        np.testing.assert_array_equal(case.point, python.held_point(chain))
        assert case.tip_angle == python.held_angle(chain) == pytest.approx(0.25, abs=1e-15)


def test_a_given_point_keeps_the_unloaded_angle_and_a_given_angle_is_held() -> None:
    chain = Chain([1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [0.2, 0.1, -0.1], "free")
    point = unloaded_tip(chain) + np.array([-0.05, 0.02])
    path = load_path(chain, LoadCase("clamped", point=point, moment=0.05), load_max=1.0, steps=10)
    assert int(path.points[0].status) == 0 and path.success, path.message
    assert abs(path.points[-1].tip_angle - 0.2) < 1e-12
    np.testing.assert_allclose(path.points[-1].tip, point, rtol=0, atol=1e-12)
    tilted = LoadCase("clamped", moment=0.05, tip_angle=0.25)
    assert load_path(chain, tilted, load_max=1.0, steps=10).points[-1].tip_angle == pytest.approx(
        0.25, abs=1e-12
    )


HELD_EVERY_FREEDOM = [
    ("pinned", (0.0, 0.0)),
    ("pinned", (0.0, 1.0)),
    ("pinned", (1.0, 1.0)),
    ("clamped", (0.0, 0.0, 0.0)),
    ("clamped", (1.0, 0.0, 0.0)),
    ("clamped", (1.0, 1.0, 1.0)),
]


@pytest.mark.parametrize(("tip", "stiffness"), HELD_EVERY_FREEDOM)
def test_a_chain_held_in_every_freedom_stays_at_rest(tip: str, stiffness: tuple[float, ...]) -> None:
    """Two links pinned or three clamped, passive or not: no freedom left, any load keeps the rest shape."""
    rng = np.random.default_rng(len(stiffness) + int(sum(stiffness)))
    n = len(stiffness)
    for _ in range(3):
        chain = Chain(rng.uniform(0.5, 1.5, n), stiffness, rng.uniform(-0.5, 0.5, n), support=tip)
        case = LoadCase(tip, force=rng.uniform(-1.0, 1.0, 2), moment=float(rng.uniform(-1.0, 1.0)))  # type: ignore[arg-type]
        path = load_path(chain, case, load_max=1.0, steps=10)
        assert int(path.status) == 0, path.message
        assert abs(path.points[-1].load_factor - 1.0) < 1e-12
        rest, tip_point = np.cumsum(chain.initial_angles), unloaded_tip(chain)
        for point in path.points:  # (the corrector's tolerance; the angles that over the elbow's sine)
            np.testing.assert_allclose(point.tip, tip_point, rtol=0, atol=1e-11 * chain.total_length)
            np.testing.assert_allclose(point.theta, rest, rtol=0, atol=1e-9)


@pytest.mark.parametrize("lengths", ["1 1 1", "1 2 2", "1 1 1 1", "0.3 0.2 0.3 0.25 0.3"])
def test_a_tip_pinned_at_the_base_is_reached_when_no_link_is_half_the_chain(lengths: str) -> None:
    """The base is inside the reach then (a bent polygon, not the folded edge): held, in equilibrium."""
    argv = f"equilibrium --lengths {lengths} --stiffness 2 --tip pinned --at 0 0 --force 0.1 -0.2".split()
    args = build_parser().parse_args(argv)
    _name, chain = chain_from_args(args)
    case = load_case_from_args(args, chain)
    path = load_path(chain, case, load_max=1.0, steps=10)
    assert int(path.status) == 0, path.message
    for point in path.points:
        np.testing.assert_allclose(point.tip, [0.0, 0.0], rtol=0, atol=1e-12 * chain.total_length)
        assert np.max(torque_imbalance(chain, point.theta, point.tip_force, 0.0)) < 1e-10


@pytest.mark.parametrize("lengths", ["1 1", "1 1 2", "1 3 1", "0.5 0.2 0.3"])
def test_a_tip_pinned_at_the_folded_edge_is_refused(lengths: str) -> None:
    """With one link at least half the chain the base is at or outside the inner edge of the reach."""
    argv = f"equilibrium --lengths {lengths} --stiffness 2 --tip pinned --at 0 0 --force 0.1 -0.2".split()
    args = build_parser().parse_args(argv)
    _name, chain = chain_from_args(args)
    with pytest.raises(InputError) as info:
        load_case_from_args(args, chain)
    assert info.value.argument == "--at" and "longest link" in info.value.why


@pytest.mark.parametrize("angle", [0.5, -0.7, 3.0])
def test_an_unreachable_tip_angle_alone_is_named(angle: float) -> None:
    """The unloaded tip held at an angle the straight chain cannot take there: the refusal names the angle."""
    chain = Chain([1.0, 1.0, 1.0], [1.0, 1.0, 1.0], tip="free")
    with pytest.raises(InputError) as info:
        load_path(chain, LoadCase("clamped", force=(0.0, -0.1), tip_angle=angle), load_max=1.0, steps=10)
    assert info.value.argument == "case.tip_angle" and info.value.value == angle
