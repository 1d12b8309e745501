"""Chain validation and model files: every bad input names its argument and value."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from stiffchain import Chain, InputError, ModelFileError, bundled_models, load_model, solve_equilibrium
from stiffchain.model.kinematics import tip_position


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
    assert_allclose(
        tip_position([1.0] * 4, load_model("paper-four-link-u").chain.initial_angles)[0], 3.8, atol=1e-4
    )


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_toml_and_json_model_files_agree(tmp_path: Path) -> None:
    toml = write(tmp_path, "a.toml", "links = 3\nlength = 0.5\nstiffness = 2.0\nbase_stiffness = 0\n")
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


# --- hostile model files: one ModelFileError naming the key, never a crash -------------------


@pytest.mark.parametrize(
    ("name", "text", "words"),
    [
        ("deep.json", "[" * 100_000 + "]" * 100_000, "nested too deeply"),
        ("deep2.json", '{"links": ' + "[" * 5000 + "]" * 5000 + "}", "nested too deeply"),
        ("deep.toml", "links = " + "[" * 5000 + "]" * 5000, "nested too deeply"),
        ("deep2.toml", "links = " + "{a=" * 3000 + "1" + "}" * 3000, "nested too deeply"),
        ("digits.json", '{"links": ' + "1" * 5000 + ', "stiffness": 1}', "4300 digits"),
        ("digits.toml", "links = " + "1" * 5000 + "\nstiffness = 1\n", "4300 digits"),
        ("big_k.json", '{"links": 4, "stiffness": ' + "1" * 400 + "}", "stiffness"),
        ("big_lengths.json", '{"link_lengths": [1, ' + "1" * 400 + '], "stiffness": 1}', "link_lengths"),
        (
            "big_q0.json",
            '{"links": 2, "stiffness": 1, "initial_angles": ' + "1" * 400 + "}",
            "initial_angles",
        ),
        (
            "big_base.json",
            '{"links": 4, "stiffness": 1, "base_stiffness": ' + "1" * 400 + "}",
            "base_stiffness",
        ),
        ("big_links.json", '{"links": 1' + "0" * 30 + ', "stiffness": 1}', "links"),
        ("big_links.toml", "links = 0x7fffffffffffffff\nstiffness = 1\n", "links"),
        ("twice.json", '{"links": 4, "links": 3, "stiffness": 1}', "links=3: is given twice"),
        (
            "twice_name.json",
            '{"links": 4, "stiffness": 1, "name": "a", "name": "b"}',
            "name='b': is given twice",
        ),
    ],
)
def test_hostile_model_files_are_one_clear_error(tmp_path: Path, name: str, text: str, words: str) -> None:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ModelFileError) as info:
        load_model(path)
    assert words in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    "bad",
    ["a\nb", "\x1b[31mRED\x1b[0m", "a\x00b", "a\ud800b", "a\rb", "\x7f", "../x", "a/b", "a\\b", "", "  "],
)
def test_names_from_files_are_plain_text(tmp_path: Path, bad: str) -> None:
    path = tmp_path / "m.json"
    path.write_text(json.dumps({"name": bad, "links": 3, "stiffness": 1}), encoding="utf-8")
    with pytest.raises(ModelFileError, match="name") as info:
        load_model(path)
    message = str(info.value)
    assert message.isprintable() and message.isascii()  # the bad characters are escaped, not printed


def test_descriptions_may_have_lines_but_no_control_characters(tmp_path: Path) -> None:
    path = tmp_path / "m.json"
    path.write_text(json.dumps({"description": "two\nlines\tand a tab", "links": 3, "stiffness": 1}))
    assert load_model(path).description == "two\nlines\tand a tab"
    path.write_text(json.dumps({"description": "\x1b[2J", "links": 3, "stiffness": 1}))
    with pytest.raises(ModelFileError, match="description"):
        load_model(path)


def test_keys_are_escaped_in_messages(tmp_path: Path) -> None:
    path = tmp_path / "m.json"
    path.write_text(json.dumps({"\x1b[31mRED\x1b[0m": 1, "links": 3, "stiffness": 1}))
    with pytest.raises(ModelFileError, match="unknown key") as info:
        load_model(path)
    assert "\x1b" not in str(info.value) and "\\x1b" in str(info.value)
    (tmp_path / "m.toml").write_text('"a\\nb" = 1\n', encoding="utf-8")
    with pytest.raises(ModelFileError, match="unknown key") as info:
        load_model(tmp_path / "m.toml")
    assert "\n" not in str(info.value)


def test_random_structures_never_crash_the_loader(tmp_path: Path) -> None:
    """300 files of random nested values under random keys: a ModelFile or a ModelFileError, nothing else."""
    rng = np.random.default_rng(7)
    leaves: list[object] = [
        0,
        1,
        -1,
        3,
        2**70,
        -(2**70),
        10**400,
        1.5,
        -0.0,
        1e308,
        float("nan"),
        True,
        None,
        "",
        "x",
        "\x00",
        "\ud800",
        "a\nb",
        [],
        {},
    ]
    keys = [
        "links",
        "length",
        "link_lengths",
        "stiffness",
        "joint_stiffness",
        "base_stiffness",
        "initial_angles",
        "tip",
        "name",
        "description",
    ]

    def value(depth: int) -> object:
        kind = rng.integers(0, 4 if depth < 4 else 1)
        if kind == 0:
            return leaves[rng.integers(len(leaves))]
        if kind == 1:
            return [value(depth + 1) for _ in range(rng.integers(0, 4))]
        if kind == 2:
            return {str(rng.integers(9)): value(depth + 1) for _ in range(rng.integers(0, 3))}
        return [float(x) for x in rng.normal(size=rng.integers(1, 5))]

    outcomes = {"ok": 0, "refused": 0}
    for i in range(300):
        data = {k: value(0) for k in rng.choice(keys, size=rng.integers(1, 6), replace=False)}
        path = tmp_path / f"m{i}.json"
        path.write_text(json.dumps(data), encoding="utf-8")  # nan, 10**400 and surrogates survive as JSON
        try:
            load_model(path)
            outcomes["ok"] += 1
        except ModelFileError as exc:
            assert str(exc).isprintable(), str(exc)
            outcomes["refused"] += 1
    assert outcomes["refused"] > 200  # most random files are bad, and every one said so cleanly


@pytest.mark.parametrize(
    "given",
    [
        "/no/such/dir/paper-four-link",
        "../paper-four-link",
        "paper-four-link/.",
        "./paper-four-link",
        "paper-four-link.toml",
        "paper-four-link.json",
    ],
)
def test_a_path_is_never_taken_for_a_bundled_name(
    given: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ModelFileError, match="no such file") as info:
        load_model(given)
    assert "name alone: paper-four-link" in str(info.value)
    assert load_model("paper-four-link").chain.n == 4  # the bare name still finds it


def test_odd_model_paths(tmp_path: Path) -> None:
    with pytest.raises(ModelFileError, match="is a folder"):
        load_model(tmp_path)
    fifo = tmp_path / "pipe.toml"
    import os

    os.mkfifo(fifo)
    with pytest.raises(ModelFileError, match="not a regular file"):
        load_model(fifo)  # refused without opening it (which would block)
    with pytest.raises(ModelFileError, match="not a regular file"):
        load_model("/dev/null")
    with pytest.raises(ModelFileError, match="too long"):
        load_model("a" * 5000)
    (tmp_path / "dangling.toml").symlink_to(tmp_path / "nowhere.toml")
    with pytest.raises(ModelFileError, match="no such file"):
        load_model(tmp_path / "dangling.toml")
    for bad in (None, 5, b"paper-four-link"):
        with pytest.raises(ModelFileError, match="model"):
            load_model(bad)
    bom = tmp_path / "bom.json"
    bom.write_bytes(b"\xef\xbb\xbf" + json.dumps({"links": 3, "stiffness": 1}).encode())
    assert load_model(bom).chain.n == 3


def test_a_wrong_size_says_what_one_entry_is() -> None:
    """Chain vectors are per joint; a tip point is not per anything (it said "one per link")."""
    with pytest.raises(InputError, match="must have 2 entries, one per joint, not 3"):
        Chain([1.0, 1.0], [1.0, 1.0, 1.0])
    with pytest.raises(InputError, match=r"tip=\(1, 2, 3\): must have 2 entries, not 3$"):
        solve_equilibrium(Chain.uniform(3), tip=(1, 2, 3))
    with pytest.raises(InputError, match="base_stiffness"):
        Chain.uniform(3, tip="free", base_stiffness=0.0)


@pytest.mark.parametrize(
    ("field", "bad"),
    [
        ("link_lengths", np.nan),
        ("link_lengths", np.inf),
        ("link_lengths", -np.inf),
        ("link_lengths", 0.0),
        ("link_lengths", -0.0),
        ("link_lengths", -1.0),
        ("link_lengths", 1e-60),
        ("link_lengths", 1e60),
        ("joint_stiffness", np.nan),
        ("joint_stiffness", -1e-300),
        ("joint_stiffness", 1e-51),
        ("joint_stiffness", 2e50),
        ("initial_angles", np.inf),
        ("initial_angles", np.nan),
    ],
)
def test_short_and_long_chains_are_checked_alike(field: str, bad: float) -> None:
    """A short chain's entries are checked in plain Python, a long one's by numpy: the same verdicts."""
    from stiffchain.model.chain import SHORT_VECTOR

    whys = []
    for n in (5, SHORT_VECTOR, SHORT_VECTOR + 1, 3 * SHORT_VECTOR):
        values = {"link_lengths": np.ones(n), "joint_stiffness": np.ones(n), "initial_angles": np.zeros(n)}
        values[field][3] = bad
        with pytest.raises(InputError) as info:
            Chain(**values)  # type: ignore[arg-type]
        assert info.value.argument == field
        whys.append(info.value.why)
    assert len(set(whys)) == 1 and "entry 4" in whys[0], whys


@pytest.mark.parametrize("n", [3, 100])
def test_values_derived_from_the_chain(n: int) -> None:
    """The cached values, whether known from the arguments or computed on first use."""
    lengths = np.linspace(1.0, 2.0, n)
    plain = Chain(lengths, np.ones(n))
    assert plain.is_straight and plain.axially_rigid
    assert plain.total_length == pytest.approx(1.5 * n, rel=1e-14)
    bent = Chain(lengths, np.ones(n), np.full(n, 0.1), axial_stiffness=np.full(n, 5.0))
    assert not bent.is_straight and not bent.axially_rigid
    assert Chain(lengths, np.ones(n), np.zeros(n), axial_stiffness=np.inf).is_straight
    scaled = bent.in_units(2.0, 4.0)
    assert scaled.total_length == pytest.approx(0.75 * n, rel=1e-14)
    assert not scaled.is_straight and not scaled.axially_rigid
    assert Chain(lengths, [0.0, *np.ones(n - 1)]).n == n  # one passive joint under a roller
