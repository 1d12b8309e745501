"""Chain validation and model files: every bad input names its argument and value."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from stiffchain import Chain, InputError, ModelFileError, bundled_models, load_model
from stiffchain.kinematics import tip_position


@pytest.mark.parametrize(
    ("kwargs", "argument", "words"),
    [
        ({"link_lengths": [1, 0, 1], "joint_stiffness": [1, 1, 1]}, "link_lengths", "positive"),
        ({"link_lengths": [1, -2], "joint_stiffness": [1, 1]}, "link_lengths", "positive"),
        ({"link_lengths": [1, np.inf], "joint_stiffness": [1, 1]}, "link_lengths", "finite"),
        ({"link_lengths": [1, 1], "joint_stiffness": [1, np.nan]}, "joint_stiffness", "finite"),
        ({"link_lengths": [1, 1], "joint_stiffness": [1, -1]}, "joint_stiffness", "zero or positive"),
        ({"link_lengths": [1, 1, 1], "joint_stiffness": [1, 1]}, "joint_stiffness", "3"),
        ({"link_lengths": [1, 1], "joint_stiffness": [1, 1], "initial_angles": [0]}, "initial_angles", "2"),
        ({"link_lengths": [], "joint_stiffness": []}, "link_lengths", "at least one"),
        ({"link_lengths": [1.0], "joint_stiffness": [1.0]}, "link_lengths", "two links"),
        ({"link_lengths": [1, 1, 1], "joint_stiffness": [0, 1, 0]}, "joint_stiffness", "mechanism"),
        ({"link_lengths": [1, 1], "joint_stiffness": [0, 1], "tip": "free"}, "joint_stiffness", "mechanism"),
        ({"link_lengths": [1, 1], "joint_stiffness": [1, 1], "tip": "clamped"}, "tip", "roller"),
        ({"link_lengths": [[1, 1]], "joint_stiffness": [1, 1]}, "link_lengths", "one-dimensional"),
        ({"link_lengths": ["a", 1], "joint_stiffness": [1, 1]}, "link_lengths", "numbers"),
    ],
)
def test_bad_chains_raise_named_errors(kwargs: dict[str, object], argument: str, words: str) -> None:
    with pytest.raises(InputError, match=words) as info:
        Chain(**kwargs)  # type: ignore[arg-type]
    assert info.value.argument == argument
    assert str(info.value).startswith(argument + "=")


def test_chain_is_frozen_and_read_only() -> None:
    chain = Chain.uniform(3)
    with pytest.raises(ValueError, match="read-only"):
        chain.link_lengths[0] = 2.0
    with pytest.raises(AttributeError):
        chain.tip = "free"  # type: ignore[misc]


def test_bundled_models_are_the_papers_examples() -> None:
    names = bundled_models()
    assert {"paper-two-link", "paper-three-link", "paper-four-link", "paper-four-link-z"} <= set(names)
    for name in names:
        model = load_model(name)
        _x, y = tip_position(model.chain.link_lengths, model.chain.initial_angles)
        assert abs(y) < 2e-4  # every example starts with its tip on the axis (Table 1: 4 digits)
    assert_allclose(tip_position([1.0] * 4, load_model("paper-four-link-u").chain.initial_angles)[0],
                    3.8, atol=1e-4)


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_toml_and_json_model_files_agree(tmp_path: Path) -> None:
    toml = write(tmp_path, "a.toml", 'links = 3\nlength = 0.5\nstiffness = 2.0\nbase_stiffness = 0\n')
    data = {"link_lengths": [0.5, 0.5, 0.5], "joint_stiffness": [0, 2, 2], "name": "b"}
    js = write(tmp_path, "b.json", json.dumps(data))
    a, b = load_model(toml), load_model(js)
    assert_allclose(a.chain.joint_stiffness, b.chain.joint_stiffness)
    assert_allclose(a.chain.link_lengths, b.chain.link_lengths)
    assert a.name == "a" and b.name == "b"


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("links = 3\nstiffnes = 1\n", "stiffnes"),
        ("links = 3\nstiffness = -1\n", "stiffness"),
        ("links = 0\nstiffness = 1\n", "links"),
        ("links = 2.5\nstiffness = 1\n", "links"),
        ("link_lengths = [1, 1]\nlinks = 2\nstiffness = 1\n", "link_lengths"),
        ("link_lengths = [1, 1]\njoint_stiffness = [1, 1, 1]\n", "joint_stiffness"),
        ("links = 3\nstiffness = 1\ninitial_angles = [0, 0]\n", "initial_angles"),
        ("links = 3\nstiffness = 1\ntip = 'fixed'\n", "tip"),
        ("links = 3\nstiffness = 'stiff'\n", "stiffness"),
        ("links = 3\n", "stiffness"),
        ("links = 3\nstiffness = 1\nname = 5\n", "name"),
        ("links = 3\nstiffness = [0, 1, 0]\n", "stiffness"),
    ],
)
def test_bad_model_files_name_the_key(tmp_path: Path, text: str, key: str) -> None:
    path = write(tmp_path, "bad.toml", text)
    with pytest.raises(ModelFileError) as info:
        load_model(path)
    assert key in info.value.argument


def test_unreadable_model_files(tmp_path: Path) -> None:
    with pytest.raises(ModelFileError, match="no such file"):
        load_model(tmp_path / "missing.toml")
    with pytest.raises(ModelFileError, match="TOML"):
        load_model(write(tmp_path, "broken.toml", "links = [1,\n"))
    with pytest.raises(ModelFileError, match="JSON"):
        load_model(write(tmp_path, "broken.json", "{"))
    with pytest.raises(ModelFileError, match=r"\.toml or \.json"):
        load_model(write(tmp_path, "chain.yaml", "links: 3"))
    with pytest.raises(ModelFileError, match="table"):
        load_model(write(tmp_path, "list.json", "[1, 2]"))


def test_both_lengths_and_links_message_names_the_keys(tmp_path: Path) -> None:
    path = write(tmp_path, "both.toml", "link_lengths = [1, 1]\nlinks = 2\nstiffness = 1\n")
    with pytest.raises(ModelFileError, match=r"link_lengths=\[1, 1\]: give either it or links, not both$"):
        load_model(path)
