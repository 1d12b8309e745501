"""Model files with loads, tip conditions and axial springs: read, refused by name, written back."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from stiffchain import Chain, InputError, ModelFileError, load_model
from stiffchain.model.chain import HELD_FREEDOMS, mechanism_reason
from stiffchain.model.files import LOAD_KEYS, TIP_KEYS, LoadSpec, chain_from_mapping
from stiffchain.model.kinematics import tip_jacobian

FULL = """\
name = "loaded"
links = 3
length = 0.5
stiffness = 2.0
axial_stiffness = [100.0, 200.0, 300.0]

[tip]
condition = "clamped"
point = [1.4, 0.1]
angle = 0.25

[load]
force = [-1.0, 0.5]
moment = 0.3
gravity = [0.0, -9.81]
link_mass = 0.2
joint_mass = [0.0, 0.1, 0.1]
tip_mass = 1.5
"""


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_every_load_key_and_tip_key_is_read(tmp_path: Path) -> None:
    model = load_model(write(tmp_path, "loaded.toml", FULL))
    spec = model.load
    assert (spec.tip, spec.point, spec.tip_angle, spec.roller_angle) == ("clamped", (1.4, 0.1), 0.25, None)
    assert (spec.force, spec.moment, spec.gravity, spec.tip_mass) == ((-1.0, 0.5), 0.3, (0.0, -9.81), 1.5)
    assert spec.link_mass is not None and spec.joint_mass is not None
    assert_array_equal(spec.link_mass, [0.2, 0.2, 0.2])  # one number stands for every link
    assert_array_equal(spec.joint_mass, [0.0, 0.1, 0.1])
    assert_array_equal(model.chain.axial_stiffness, [100.0, 200.0, 300.0])
    assert model.chain.tip == "roller"  # a clamped tip is checked as a held tip (see ModelFile)
    assert set(spec.load_table()) == set(LOAD_KEYS)


def test_a_file_without_loads_has_an_empty_spec_and_rigid_links(tmp_path: Path) -> None:
    model = load_model(write(tmp_path, "plain.toml", "links = 3\nstiffness = 1\ntip = 'free'\n"))
    assert model.load.load_table() == {} and model.load.tip == "free"
    assert model.chain.axially_rigid and model.chain.tip == "free"
    assert load_model("paper-four-link").load.load_table() == {}  # bundled models carry no loads


def test_one_axial_stiffness_stands_for_every_link(tmp_path: Path) -> None:
    model = load_model(write(tmp_path, "a.toml", "links = 4\nstiffness = 1\naxial_stiffness = 50\n"))
    assert_array_equal(model.chain.axial_stiffness, [50.0] * 4)


@pytest.mark.parametrize("suffix", ["toml", "json"])
def test_round_trip_through_to_dict(tmp_path: Path, suffix: str) -> None:
    """ModelFile.to_dict writes the file's keys: read back, the same chain, tip and loads."""
    model = load_model(write(tmp_path, "loaded.toml", FULL))
    data = model.to_dict()
    if suffix == "json":
        again = load_model(write(tmp_path, "again.json", json.dumps(data)))
    else:
        again = chain_from_mapping(data, where="again")
    assert again.to_dict() == data
    assert again.name == "loaded"
    for field in ("link_lengths", "joint_stiffness", "initial_angles", "axial_stiffness"):
        assert_array_equal(getattr(again.chain, field), getattr(model.chain, field))
    assert again.load.tip_table() == {"condition": "clamped", "point": [1.4, 0.1], "angle": 0.25}


def test_round_trip_of_a_roller_angle_and_of_a_tip_string() -> None:
    base = {"links": 3, "stiffness": 1.0}
    roller = chain_from_mapping({**base, "tip": {"condition": "roller", "roller_angle": 0.5}})
    assert roller.load.roller_angle == 0.5
    assert chain_from_mapping(roller.to_dict()).load.roller_angle == 0.5
    pinned = chain_from_mapping({**base, "tip": "pinned"})
    assert pinned.to_dict()["tip"] == "pinned" and pinned.load.point is None
    assert "load" not in pinned.to_dict()


@pytest.mark.parametrize(
    ("extra", "key", "words"),
    [
        ({"load": {"forse": [1, 0]}}, "load.forse", "unknown key; known keys of [load] are force"),
        ({"load": 3}, "load", "must be a table"),
        ({"load": {"force": 1.0}}, "load.force", "pair"),
        ({"load": {"gravity": [0, -1, 0]}}, "load.gravity", "2 entries"),
        ({"load": {"moment": "large"}}, "load.moment", "number"),
        ({"load": {"moment": float("inf")}}, "load.moment", "finite"),
        ({"load": {"link_mass": [1, 2]}}, "load.link_mass", "3 entries, one per link"),
        ({"load": {"joint_mass": [1, 2, 3, 4]}}, "load.joint_mass", "3 entries, one per joint"),
        ({"load": {"link_mass": -0.1}}, "load.link_mass", "zero or positive"),
        ({"load": {"joint_mass": [0, -1, 0]}}, "load.joint_mass", "zero or positive"),
        ({"load": {"tip_mass": -2}}, "load.tip_mass", "zero or positive"),
        ({"load": {"tip_mass": [1, 2]}}, "load.tip_mass", "number"),
        ({"tip": "fixed"}, "tip", "free, roller, pinned, clamped"),
        ({"tip": 4}, "tip", "[tip] table"),
        ({"tip": {"condition": "pinned", "pointt": [1, 0]}}, "tip.pointt", "unknown key"),
        ({"tip": {"point": [1, 0]}}, "tip.condition", "is missing"),
        ({"tip": {"condition": "glued"}}, "tip.condition", "must be one of"),
        ({"tip": {"condition": "pinned", "angle": 0.1}}, "tip.angle", "goes with condition clamped"),
        ({"tip": {"condition": "free", "point": [1, 0]}}, "tip.point", "pinned or clamped"),
        ({"tip": {"condition": "pinned", "roller_angle": 1}}, "tip.roller_angle", "roller"),
        ({"tip": {"condition": "pinned", "point": 2.0}}, "tip.point", "pair"),
        ({"tip": {"condition": "roller", "roller_angle": float("nan")}}, "tip.roller_angle", "finite"),
        ({"axial_stiffness": 0}, "axial_stiffness", "positive"),
        ({"axial_stiffness": [1, -1, 1]}, "axial_stiffness", "positive"),
        ({"axial_stiffness": [1, 1]}, "axial_stiffness", "3 entries"),
        ({"axial_stiffness": "stiff"}, "axial_stiffness", "number"),
    ],
)
def test_bad_loads_and_tips_name_the_key(
    tmp_path: Path, extra: dict[str, object], key: str, words: str
) -> None:
    path = write(tmp_path, "bad.json", json.dumps({"links": 3, "stiffness": 1, **extra}))
    with pytest.raises(ModelFileError) as info:
        load_model(path)
    assert info.value.argument == f"{path}: {key}"
    assert words in info.value.why
    assert "\n" not in str(info.value)


def test_a_held_tip_needs_two_links_and_says_so(tmp_path: Path) -> None:
    path = write(tmp_path, "one.toml", "link_lengths = [1.0]\nstiffness = 1\ntip = 'pinned'\n")
    with pytest.raises(ModelFileError, match="tip pinned needs at least two links"):
        load_model(path)


@pytest.mark.parametrize(
    ("tip", "stiffness", "accepted"),
    [
        ("pinned", [1.0, 0.0, 1.0, 0.0], True),  # two passive joints: the pin holds two freedoms
        ("pinned", [0.0, 0.0, 1.0, 0.0], False),
        ("clamped", [0.0, 0.0, 1.0, 0.0], True),  # three: the clamp holds three
        ("clamped", [0.0, 0.0, 0.0, 0.0], False),
        ("roller", [1.0, 0.0, 1.0, 0.0], False),
    ],
)
def test_a_held_tip_accepts_as_many_passive_joints_as_it_holds_freedoms(
    tmp_path: Path, tip: str, stiffness: list[float], accepted: bool
) -> None:
    text = f"link_lengths = [1.0, 1.0, 1.0, 1.0]\njoint_stiffness = {stiffness}\ntip = '{tip}'\n"
    path = write(tmp_path, "held.toml", text)
    if accepted:
        model = load_model(path)
        assert (model.chain.tip, model.chain.support, model.load.tip) == ("roller", tip, tip)
        with pytest.raises(InputError, match="on a roller the chain is a mechanism"):
            Chain(model.chain.link_lengths, model.chain.joint_stiffness)  # not as a roller
    else:
        with pytest.raises(ModelFileError, match=f"tip {'on a roller' if tip == 'roller' else tip}") as info:
            load_model(path)
        assert info.value.argument == f"{path}: joint_stiffness" and "mechanism" in info.value.why


@pytest.mark.parametrize("seed", range(20))
def test_the_passive_joint_count_is_the_rank_of_the_held_rows(seed: int) -> None:
    # independent: a bent chain is a mechanism when the held tip's rows (in relative angles)
    # restricted to its passive joints leave them a motion no spring resists
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 7))
    lengths, q = rng.uniform(0.5, 1.5, n), rng.uniform(-0.8, 0.8, n)
    stiffness = np.where(rng.random(n) < 0.5, 0.0, 1.0)
    rows = {"free": np.zeros((0, n)), "roller": tip_jacobian(lengths, q)[1:]}
    rows["pinned"] = tip_jacobian(lengths, q)
    rows["clamped"] = np.vstack([rows["pinned"], np.ones(n)])
    passive = np.flatnonzero(stiffness == 0)
    for support, held in HELD_FREEDOMS.items():
        assert rows[support].shape[0] == held
        restricted = rows[support][:, passive]
        mechanism = passive.size > 0 and np.linalg.matrix_rank(restricted) < passive.size
        assert (mechanism_reason(stiffness, support) is not None) == mechanism


@pytest.mark.parametrize("support", ["clampd", "Pinned", "", True, 2, ["pinned"], 2.0])
@pytest.mark.parametrize("tip", ["roller", "free"])
def test_a_support_that_names_no_tip_is_refused(support: Any, tip: Any) -> None:
    """A misspelt support is not silently the tip itself (which counts the passive joints differently)."""
    with pytest.raises(InputError) as info:
        Chain([1.0, 1.0, 1.0], [0.0, 0.0, 1.0], tip=tip, support=support)
    assert info.value.argument == "support"
    with pytest.raises(InputError) as info:
        Chain.uniform(3, tip=tip, support=support)
    assert info.value.argument == "support"
    for named in (None, *HELD_FREEDOMS):
        assert Chain.uniform(3, tip=tip, support=named).support == (
            named if tip == "roller" and named in ("pinned", "clamped") else tip
        )


def test_toml_refuses_a_tip_string_and_a_tip_table_together(tmp_path: Path) -> None:
    path = write(
        tmp_path, "twice.toml", "links = 3\nstiffness = 1\ntip = 'free'\n[tip]\ncondition = 'pinned'\n"
    )
    with pytest.raises(ModelFileError, match="not valid TOML"):
        load_model(path)


def test_random_load_tables_never_crash_the_loader(tmp_path: Path) -> None:
    """Random values under every [load] and [tip] key: a ModelFile or one ModelFileError."""
    rng = np.random.default_rng(3)
    leaves: list[object] = [
        0,
        1,
        -1,
        2.5,
        -0.0,
        1e308,
        float("nan"),
        True,
        None,
        "x",
        [],
        {},
        [1, 2],
        [1.0, 2, 3],
    ]
    refused = 0
    for i in range(200):
        table = {
            str(k): leaves[rng.integers(len(leaves))] for k in rng.choice(list(LOAD_KEYS), 2, replace=False)
        }
        tip = {
            str(k): leaves[rng.integers(len(leaves))] for k in rng.choice(list(TIP_KEYS), 2, replace=False)
        }
        data = {"links": 3, "stiffness": 1, "load": table, "tip": tip}
        path = tmp_path / f"m{i}.json"
        path.write_text(json.dumps(data), encoding="utf-8")
        try:
            model = load_model(path)
        except ModelFileError as exc:
            assert str(exc).isprintable()
            refused += 1
        else:
            assert isinstance(model.load, LoadSpec)
    assert refused > 150


def test_the_readmes_model_file_examples_parse() -> None:
    """The TOML blocks of the docs' "Model files" page are valid model files (the [tip] one with a chain)."""
    import re
    import sys

    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib

    section = (Path(__file__).resolve().parents[1] / "docs" / "guide" / "model-files.md").read_text(
        encoding="utf-8"
    )
    blocks = re.findall(r"```toml\n(.*?)```", section, re.S)[:2]
    assert len(blocks) == 2
    loaded = chain_from_mapping(tomllib.loads(blocks[0]))
    assert set(loaded.load.load_table()) == set(LOAD_KEYS)
    assert_array_equal(loaded.chain.axial_stiffness, [1e4] * 3)
    held = chain_from_mapping(tomllib.loads("links = 4\nstiffness = 1\n" + blocks[1]))
    assert held.load.tip == "clamped" and held.load.point == (3.5, 0.5) and held.load.tip_angle == 0.1


def test_a_held_file_asked_as_a_roller_is_checked_as_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from stiffchain.cli import main

    text = "link_lengths = [1.0, 1.0, 1.0, 1.0]\njoint_stiffness = [1.0, 0.0, 1.0, 0.0]\ntip = 'pinned'\n"
    path = write(tmp_path, "held.toml", text)
    assert main(["critical", str(path), "--tip", "roller"]) == 2
    err = capsys.readouterr().err
    assert "--tip='roller'" in err and "on a roller the chain is a mechanism" in err
