"""The shared load flags (``cli.options.add_load_arguments``): the load case they build, over a model
file's ``[load]`` table, and every bad input refused in one line naming the flag."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest
from numpy.testing import assert_allclose, assert_array_equal

from stiffchain.cli import OneLineParser, main
from stiffchain.cli.options import add_chain_options, add_load_arguments, chain_from_args, load_case_from_args
from stiffchain.errors import InputError
from stiffchain.mechanics.loading import LoadCase
from stiffchain.model.kinematics import unloaded_tip

LOADED = """\
links = 3
stiffness = 1.0
initial_angles = [0.1, -0.2, 0.1]

[load]
force = [-0.5, 0.2]
gravity = [0.0, -1.0]
link_mass = 0.1
tip_mass = 0.3
"""


def parse(argv: list[str], *, command: str = "equilibrium") -> argparse.Namespace:
    parser = OneLineParser(prog="test")
    add_chain_options(parser, initial_angles=True)
    add_load_arguments(parser)
    args = parser.parse_args(argv)
    args.command = command
    return args


def case_of(argv: list[str], **kwargs: object) -> LoadCase:
    args = parse(argv)
    _name, chain = chain_from_args(args)
    return load_case_from_args(args, chain, **kwargs)  # type: ignore[arg-type]


def test_flags_build_the_load_case() -> None:
    case = case_of(
        "--links 3 --stiffness 1 --force -1 0.5 --moment 0.2 --gravity 0 -9.81 --link-mass 0.1 0.2 0.3 "
        "--joint-mass 0.5 --tip-mass 2 --tip free".split()
    )
    assert case.tip == "free"
    assert_array_equal(case.force, [-1.0, 0.5])
    assert (case.moment, case.tip_mass) == (0.2, 2.0)
    assert_array_equal(case.gravity, [0.0, -9.81])
    assert_array_equal(case.link_mass, [0.1, 0.2, 0.3])
    assert_array_equal(case.joint_mass, [0.5, 0.5, 0.5])  # one value stands for every joint


def test_defaults_roller_on_the_unloaded_tip_and_clamp_at_its_angle() -> None:
    argv = "--links 3 --stiffness 1 --initial-angles 0.1 -0.3 0.1".split()
    args = parse(argv)
    _name, chain = chain_from_args(args)
    roller = load_case_from_args(args, chain)
    assert roller.tip == "roller" and roller.roller_angle == 0.0 and not roller.has_loads
    assert_allclose(roller.point, unloaded_tip(chain), rtol=0, atol=0)
    clamped = case_of([*argv, "--tip", "clamped"])
    assert_allclose(clamped.point, unloaded_tip(chain), rtol=0, atol=0)
    assert clamped.tip_angle == pytest.approx(-0.1, abs=1e-15)  # the unloaded last link's angle
    held = case_of([*argv, "--tip", "clamped", "--at", "2.5", "0.4", "--tip-angle", "0.2"])
    assert_array_equal(held.point, [2.5, 0.4])
    assert held.tip_angle == 0.2
    assert case_of([*argv, "--roller-angle", "0.5"]).roller_angle == 0.5  # radians


def test_axial_stiffness_flag_sets_the_chains_axial_springs() -> None:
    args = parse("--links 3 --stiffness 1 --axial-stiffness 100 200 300".split())
    _name, chain = chain_from_args(args)
    assert_array_equal(chain.axial_stiffness, [100.0, 200.0, 300.0])
    args = parse("--links 3 --stiffness 1 --axial-stiffness 7".split())
    assert_array_equal(chain_from_args(args)[1].axial_stiffness, [7.0] * 3)


def test_flags_override_the_model_files_load_table(tmp_path: Path) -> None:
    path = tmp_path / "loaded.toml"
    path.write_text(LOADED, encoding="utf-8")
    from_file = case_of([str(path)])
    assert_array_equal(from_file.force, [-0.5, 0.2])
    assert_array_equal(from_file.gravity, [0.0, -1.0])
    assert from_file.tip_mass == 0.3
    assert_array_equal(from_file.link_mass, [0.1, 0.1, 0.1])
    over = case_of([str(path), "--force", "-2", "0", "--tip-mass", "0", "--tip", "free"])
    assert_array_equal(over.force, [-2.0, 0.0])
    assert over.tip_mass == 0.0 and over.tip == "free"
    assert_array_equal(over.gravity, [0.0, -1.0])  # kept from the file
    args = parse([str(path), "--axial-stiffness", "40"])
    assert_array_equal(chain_from_args(args)[1].axial_stiffness, [40.0] * 3)


def test_a_held_tip_in_the_file_is_kept_unless_the_flag_changes_it(tmp_path: Path) -> None:
    path = tmp_path / "held.toml"
    path.write_text(
        "links = 3\nstiffness = 1\n[tip]\ncondition = 'clamped'\npoint = [2.8, 0.3]\nangle = 0.3\n"
    )
    case = case_of([str(path)])
    assert case.tip == "clamped" and case.tip_angle == 0.3
    assert_array_equal(case.point, [2.8, 0.3])
    pinned = case_of([str(path), "--tip", "pinned"])  # the clamp's point is the file's clamp, not a pin
    assert pinned.tip == "pinned"
    assert_array_equal(pinned.point, [3.0, 0.0])


@pytest.mark.parametrize(
    ("argv", "flag", "words"),
    [
        ("--base-stiffness 0 --tip free --moment 1", "--base-stiffness", "mechanism"),
        ("--tip pinned --at 5 0", "--at", "beyond the reach 3"),
        ("--tip pinned --at 0 3", "--at", "edge of the reach"),
        ("--tip clamped --at 2.9 0.0 --tip-angle 1.5", "--at", "last link's start"),
        ("--link-mass 1", "--link-mass", "without gravity"),
        ("--tip-mass 1 --gravity 0 0", "--tip-mass", "without gravity"),
        ("--gravity 0 -1", "--gravity", "without masses"),
        ("--gravity 0 -1 --link-mass 1 2", "--link-mass", "give one value or 3"),
        ("--gravity 0 -1 --joint-mass 1 2 3 4", "--joint-mass", "give one value or 3"),
        ("--gravity 0 -1 --link-mass 1 -2 1", "--link-mass", "zero or positive"),
        ("--gravity 0 -1 --tip-mass -1", "--tip-mass", "zero or positive"),
        ("--force nan 0", "--force", "finite"),
        ("--moment inf", "--moment", "finite"),
        ("--axial-stiffness 0", "--axial-stiffness", "positive"),
        ("--axial-stiffness 1 2", "--axial-stiffness", "give one value or 3"),
        ("--tip free --roller-angle 0.3", "--roller-angle", "goes with --tip roller"),
        ("--roller-angle nan", "--roller-angle", "finite"),
        ("--at 1 1", "--at", "goes with --tip pinned or clamped"),
        ("--tip pinned --tip-angle 0.1", "--tip-angle", "goes with --tip clamped"),
    ],
)
def test_bad_load_flags_name_the_flag(argv: str, flag: str, words: str) -> None:
    with pytest.raises(InputError) as info:
        case_of(["--links", "3", "--stiffness", "1", *argv.split()])
    assert info.value.argument == flag
    assert words in info.value.why


def test_clamped_needs_three_links_and_a_command_may_serve_fewer_tips() -> None:
    with pytest.raises(InputError, match="clamped tip needs at least three links"):
        case_of("--links 2 --stiffness 1 --tip clamped".split())
    with pytest.raises(
        InputError, match="serves the tip conditions free, roller, pinned, not clamped"
    ) as info:
        case_of("--links 3 --stiffness 1 --tip clamped".split(), tips=("free", "roller", "pinned"))
    assert info.value.argument == "--tip"


def test_a_file_with_a_passive_base_refuses_a_free_tip_by_the_flag(tmp_path: Path) -> None:
    path = tmp_path / "pinned-base.toml"
    path.write_text("links = 3\nstiffness = 1\nbase_stiffness = 0\n", encoding="utf-8")
    with pytest.raises(InputError, match="mechanism") as info:
        case_of([str(path), "--tip", "free", "--moment", "1"])
    assert info.value.argument == "--tip"


def test_masses_in_the_file_without_gravity_name_the_key(tmp_path: Path) -> None:
    path = tmp_path / "m.toml"
    path.write_text("links = 3\nstiffness = 1\n[load]\nlink_mass = 0.5\n", encoding="utf-8")
    with pytest.raises(InputError, match="without gravity") as info:
        case_of([str(path)])
    assert info.value.argument == f"{path}: load.link_mass"
    assert case_of([str(path), "--gravity", "0", "-1"]).link_mass.tolist() == [0.5, 0.5, 0.5]


def test_commands_without_loads_refuse_a_loaded_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "loaded.toml"
    path.write_text(LOADED, encoding="utf-8")
    out = tmp_path / "plots"
    assert main(["plot", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "load" in err and "takes no loads" in err
    assert not out.exists()
    held = tmp_path / "held.toml"
    held.write_text("links = 3\nstiffness = 1\ntip = 'pinned'\n", encoding="utf-8")
    assert main(["plot", str(held), "--out", str(out)]) == 2
    assert "tip" in capsys.readouterr().err and not out.exists()


def test_load_flags_keep_the_documented_names() -> None:
    parser = OneLineParser(prog="test")
    add_chain_options(parser)
    add_load_arguments(parser)
    flags = set(parser._option_string_actions)
    expected = "--force --moment --gravity --link-mass --joint-mass --tip-mass --axial-stiffness --tip"
    assert set(expected.split()) | {"--roller-angle", "--at", "--tip-angle"} <= flags
    tip = parser._option_string_actions["--tip"]
    assert tip.choices is not None and set(tip.choices) == {"free", "roller", "pinned", "clamped"}
