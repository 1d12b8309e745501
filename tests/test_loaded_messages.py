"""What a loaded state says about itself: snaps, critical points, the clamp's moment, its keys.

The reaction moment and the tip force are checked against the moment balance of every
sub-chain (joint ``i`` to the tip: ``k_i (q_i - q0_i) = (p - r_i) x f + m + M_r``), an
independent statics check; messages against the path's own events; at unit and SI scale.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from stiffchain.continuation.loaded import load_path, loaded_equilibrium
from stiffchain.mechanics.loading import LoadCase
from stiffchain.model.chain import Chain
from stiffchain.model.kinematics import unloaded_tip
from stiffchain.results import LoadedState

SCALES = (1.0, 1e-3)


def joint_balance(chain: Chain, state: LoadedState, moment: float) -> tuple[np.ndarray, np.ndarray]:
    """``(k (q - q0), (p - r_i) x f + m + M_r)`` for every joint, rigid links, no weight."""
    theta, lengths = state.theta, chain.link_lengths
    joints = np.vstack(
        [[0.0, 0.0], np.cumsum(lengths[:, None] * np.c_[np.cos(theta), np.sin(theta)], axis=0)]
    )
    arm = joints[-1] - joints[:-1]
    f = state.tip_force
    held = 0.0 if state.reaction_moment is None else state.reaction_moment
    return chain.joint_stiffness * (state.joint_angles - chain.initial_angles), (
        arm[:, 0] * f[1] - arm[:, 1] * f[0] + moment + held
    )


@pytest.mark.parametrize("scale", SCALES)
def test_reaction_moment_and_tip_force_meet_every_joints_moment_balance(scale: float) -> None:
    rng = np.random.default_rng(4)
    for _ in range(5):
        n = int(rng.integers(3, 7))
        lengths = scale * rng.uniform(0.6, 1.2, n)
        chain = Chain(lengths, rng.uniform(1.0, 3.0, n), rng.uniform(-0.1, 0.2, n), "free")
        reach = 0.85 * lengths.sum()
        point = (reach * np.cos(0.3), reach * np.sin(0.3))
        moment = rng.uniform(-0.3, 0.3)
        force = rng.uniform(-0.5, 0.5, 2) / scale
        case = LoadCase("clamped", point=point, tip_angle=0.4, force=force, moment=moment)
        state = loaded_equilibrium(chain, case)
        assert state.success, state.message
        assert state.reaction_moment is not None
        springs, statics = joint_balance(chain, state, moment)
        np.testing.assert_allclose(springs, statics, rtol=0, atol=1e-9 * np.abs(springs).max())
        assert state.to_dict()["reaction_moment"] == state.reaction_moment


def test_reaction_moment_only_for_a_clamped_tip_and_no_tip_mass_weight_in_tip_force() -> None:
    chain = Chain.uniform(4, stiffness=2.0, tip="free")
    case = LoadCase("free", gravity=(0.0, -1.0), link_mass=0.1, tip_mass=0.5)
    state = loaded_equilibrium(chain, case)
    assert state.success and state.reaction_moment is None and "reaction_moment" not in state.to_dict()
    assert np.all(state.tip_force == 0.0)  # the tip mass's weight loads the last link, not the tip force
    # with a dead tip force instead of the tip mass the same joints turn: the weight is elsewhere
    pinned = LoadCase("pinned", force=(0.0, -0.5), point=(3.5, 0.5))
    moved = loaded_equilibrium(chain, pinned)
    springs, statics = joint_balance(chain, moved, 0.0)
    np.testing.assert_allclose(springs, statics, atol=1e-10)


@pytest.mark.parametrize("scale", SCALES)
def test_a_snap_is_said_in_the_message_of_the_state_landed_on_and_at_the_end(scale: float) -> None:
    chain = Chain.uniform(4, length=scale, stiffness=1.0, initial_angles=[0.05, 0.1, 0.1, 0.05])
    case = LoadCase("roller", force=(-3.0 / scale, 0.0), point=unloaded_tip(chain))
    path = load_path(chain, case, load_max=1.0)
    jumps = [e for e in path.events if e.kind == "jump"]
    assert path.success and len(jumps) == 1 and jumps[0].target is not None
    lam = jumps[0].load_factor
    assert f"snapped to this state at lam = {lam:.10g}" in jumps[0].target.message
    state = loaded_equilibrium(chain, case)
    assert state.success and state.stable
    found = re.search(r"snapped at lam = ([0-9.e+-]+)", state.message)
    assert found is not None and abs(float(found.group(1)) / lam - 1) < 1e-9
    assert abs(lam * 3.0 / scale - path.critical_load_factor * 3.0 / scale) < 1e-9 / scale


@pytest.mark.parametrize("scale", SCALES)
def test_a_state_at_a_critical_point_says_so(scale: float) -> None:
    """The refined bifurcation of a straight roller chain: its tip stiffness is singular there."""
    chain = Chain.uniform(4, length=scale, stiffness=1.0)
    case = LoadCase("roller", force=(-1.0 / scale, 0.0), point=unloaded_tip(chain))
    path = load_path(chain, case, load_max=1.0, steps=20)
    event = path.events[0]
    assert event.kind == "bifurcation"
    assert "at the bifurcation (a critical point)" in event.point.message
    assert "singular" in event.point.message
    regular = [p for p in path.points if p.load_factor < 0.5 * event.load_factor]
    assert regular and all("critical" not in p.message for p in regular)


def cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    from stiffchain.cli import main

    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_clamped_json_has_reaction_moment_and_no_contradicting_chain_tip(
    capsys: pytest.CaptureFixture[str],
) -> None:
    argv = ("--links", "3", "--length", "0.3", "--stiffness", "500", "--tip", "clamped", "--at", "0.6", "0.3")
    code, out, err = cli(capsys, "equilibrium", *argv, "--force", "0", "-1", "--json")
    data = json.loads(out)
    assert code == 0 and err == "" and data["status"] == 0
    chain = Chain.uniform(3, length=0.3, stiffness=500.0)
    state = loaded_equilibrium(chain, LoadCase("clamped", point=(0.6, 0.3), force=(0.0, -1.0)))
    assert data["reaction_moment"] == state.reaction_moment
    assert "tip" not in data["chain"] and data["load_case"]["tip"] == "clamped"
    code, out, _ = cli(capsys, "equilibrium", *argv, "--force", "0", "-1")
    assert code == 0 and "reaction moment" in out and "a tip mass's weight is not in it" in out
    curve = ("curve", "--links", "3", "--stiffness", "1", "--tip", "free", "--control", "force")
    code, out, _ = cli(capsys, *curve, "--force", "0", "-0.1", "--steps", "4", "--json")
    data = json.loads(out)
    assert code == 0 and "tip" not in data["chain"] and data["load_case"]["tip"] == "free"


@pytest.mark.parametrize("at", [("0.6", "0.3"), ("0.6", "0")])
def test_cli_pinned_within_reach_is_an_equilibrium(
    capsys: pytest.CaptureFixture[str], at: tuple[str, str]
) -> None:
    argv = ("--links", "3", "--length", "0.3", "--stiffness", "500", "--tip", "pinned", "--at", *at)
    code, out, err = cli(capsys, "equilibrium", *argv, "--force", "0", "-1", "--json")
    data = json.loads(out)
    assert code == 0 and err == "" and data["status"] == 0 and data["stable"]
    point = np.array([float(v) for v in at])
    np.testing.assert_allclose(data["tip_position"], point, atol=1e-12)
    chain = Chain.uniform(3, length=0.3, stiffness=500.0)
    state = loaded_equilibrium(chain, LoadCase("pinned", point=point, force=(0.0, -1.0)))
    springs, statics = joint_balance(chain, state, 0.0)
    np.testing.assert_allclose(springs, statics, atol=1e-9 * np.abs(springs).max())


def test_cli_rigid_chain_pinned_at_full_reach_says_why(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ("--links", "3", "--length", "0.3", "--stiffness", "500", "--tip", "pinned")
    code, out, _ = cli(capsys, "equilibrium", *argv, "--force", "0", "-1", "--json")
    data = json.loads(out)
    assert code == 1 and data["status"] == 1
    assert "statically indeterminate" in data["message"] and "axial springs" in data["message"]
    assert "within reach" in data["message"]


def test_help_texts_mention_load_control(capsys: pytest.CaptureFixture[str]) -> None:
    from stiffchain.cli import main

    for argv, words in (
        (["--help"], ("tip shortening", "--control force")),
        (["curve", "--help"], ("roller line", "With --control force and loads", "critical_load_factor")),
    ):
        assert main(argv) == 0
        out = " ".join(capsys.readouterr().out.split())
        assert all(word in out for word in words), out
