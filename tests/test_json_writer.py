"""The one JSON and CSV writer (:mod:`stiffchain.output`) against the plain recursive one it replaced.

The fast writer converts float lists and arrays in one numpy step and lets the C encoder
write every flat list or object.  On random data and on the output of every command its
one-line text must equal, character for character, that of the recursive walk plus
``json.dumps``; indented, it must read back to the same values and have the layout of
:func:`reference_layout` (``json.dumps``'s, with a list of numbers on one line).
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import stiffchain.cli.critical
import stiffchain.cli.curve
import stiffchain.cli.equilibrium
import stiffchain.cli.load_curve
import stiffchain.cli.montecarlo
import stiffchain.cli.optimize
import stiffchain.cli.sweep
from stiffchain import Chain, curve
from stiffchain.cli import main
from stiffchain.output import branch_rows, cell, csv_text, json_safe, json_text

# --- the reference: the writer before the fast paths ---------------------------------------


def reference_safe(value: object) -> object:
    """The recursive walk, one value at a time (numpy arrays as their ``tolist``)."""
    if isinstance(value, np.ndarray):
        return reference_safe(value.tolist())
    if isinstance(value, dict):
        return {key: reference_safe(v) for key, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [reference_safe(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) + 0.0 if math.isfinite(value) else None
    return value


def reference_text(value: object, *, indent: int | None = None) -> str:
    separators = (",", ":") if indent is None else (",", ": ")
    return json.dumps(reference_safe(value), indent=indent, separators=separators, allow_nan=False)


def reference_layout(value: object, indent: int) -> str:
    """The indented layout value by value: an item per line, a list of numbers on one line."""

    def text(item: object, level: int) -> str:
        inner, close = "\n" + " " * indent * (level + 1), "\n" + " " * indent * level
        if isinstance(item, list) and item and all(type(v) in (int, float, type(None)) for v in item):
            return "[" + ", ".join(json.dumps(v, allow_nan=False) for v in item) + "]"
        if isinstance(item, list) and item:
            return "[" + ",".join(inner + text(v, level + 1) for v in item) + close + "]"
        if isinstance(item, dict) and item:
            pairs = (json.dumps({k: 0})[1:-4] + ": " + text(v, level + 1) for k, v in item.items())
            return "{" + ",".join(inner + p for p in pairs) + close + "}"
        return json.dumps(item, allow_nan=False)

    return text(reference_safe(value), 0)


def same_json(new: str, value: object, indent: int | None) -> None:
    """``new`` is ``value``'s JSON: the old writer's text on one line; indented, its values and layout."""
    old = reference_text(value, indent=indent)
    if indent is None:
        assert new == old
    else:
        assert json.loads(new) == json.loads(old) and new == reference_layout(value, indent)


def reference_cell(value: object) -> str:
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        x = float(value)
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return repr(x + 0.0)
    if value is None:
        return ""
    if isinstance(value, (list, tuple, np.ndarray)):
        return " ".join(reference_cell(v) for v in np.asarray(value).ravel().tolist())
    return str(value)


def reference_csv(rows: list[dict[str, object]]) -> str:
    keys: list[str] = []
    for row in rows:
        keys.extend(k for k in row if k not in keys)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(keys or ["empty"])
    for row in rows:
        writer.writerow([reference_cell(row[k]) if k in row else "" for k in keys])
    return buffer.getvalue()


# --- random data ---------------------------------------------------------------------------

SPECIAL = [0.0, -0.0, math.inf, -math.inf, math.nan, 1e-300, -5e-324, 1.7976931348623157e308, 0.1]
floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from(SPECIAL))
numpy_scalars = st.one_of(
    floats.map(np.float64),
    st.floats(width=32).map(np.float32),
    st.integers(-(2**62), 2**62).map(np.int64),
    st.booleans().map(np.bool_),
)
scalars = st.one_of(st.none(), st.booleans(), st.integers(), floats, st.text(max_size=5), numpy_scalars)
float_lists = st.lists(floats, max_size=12)  # the fast path: plain float lists
arrays = st.one_of(
    float_lists.map(lambda v: np.array(v, dtype=np.float64)),
    float_lists.map(lambda v: np.array(v, dtype=np.float64).reshape(-1, 1)),
    st.lists(st.floats(width=32), max_size=6).map(lambda v: np.array(v, dtype=np.float32)),
    st.lists(st.integers(-1000, 1000), max_size=6).map(np.array),
    st.lists(st.booleans(), max_size=6).map(np.array),
    floats.map(np.array),  # 0-d
)
leaves = st.one_of(scalars, float_lists, float_lists.map(tuple), arrays)
data = st.recursive(
    leaves,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.lists(inner, max_size=3).map(tuple),
        st.dictionaries(st.text(max_size=4), inner, max_size=4),
    ),
    max_leaves=25,
)


def _no_negative_zero_or_numpy(value: object) -> bool:
    if isinstance(value, dict):
        return all(_no_negative_zero_or_numpy(v) for v in value.values())
    if isinstance(value, list):
        return all(_no_negative_zero_or_numpy(v) for v in value)
    if isinstance(value, float):
        negative_zero = value == 0.0 and math.copysign(1.0, value) < 0
        return type(value) is float and math.isfinite(value) and not negative_zero
    return value is None or type(value) in (bool, int, str)


@settings(max_examples=300, deadline=None)
@given(data, st.sampled_from([None, 0, 2, 4]))
def test_the_text_equals_the_recursive_writers(value: object, indent: int | None) -> None:
    text = json_text(value, indent=indent)
    same_json(text, value, indent)

    def no_constant(token: str) -> None:
        raise AssertionError(f"{token} written")

    loaded = json.loads(text, parse_constant=no_constant)  # no NaN / Infinity tokens
    assert _no_negative_zero_or_numpy(json_safe(value)) and _no_negative_zero_or_numpy(loaded)


def test_long_float_lists_keep_every_value_exactly() -> None:
    values = np.random.default_rng(7).normal(size=20_000) * 10.0 ** np.arange(-150, 150, 0.015)
    values[[3, 50, 999]] = [np.nan, -np.inf, -0.0]
    doc = {"q": values.tolist(), "a": values, "k": [[1.0, np.float64(-0.0)], [np.nan, 2.5]]}
    for indent in (None, 2):
        text = json_text(doc, indent=indent)
        same_json(text, doc, indent)
        loaded = json.loads(text)
        want = [None if not math.isfinite(v) else v for v in values.tolist()]
        assert loaded["q"] == want and loaded["a"] == want and loaded["k"] == [[1.0, 0.0], [None, 2.5]]
        assert _no_negative_zero_or_numpy(loaded) and loaded["q"][999] == 0.0


def test_mixed_lists_keep_ints_and_bools_apart_from_floats() -> None:
    value = [1, 2.0, True, np.int64(3), np.float32(0.5), None, "x", -0.0]
    assert json_text(value) == '[1,2.0,true,3,0.5,null,"x",0.0]'
    same_json(
        json_text({1: [1.5], None: {"b": []}, 2.5: {}}, indent=1), {1: [1.5], None: {"b": []}, 2.5: {}}, 1
    )


def test_indented_lists_of_numbers_are_one_line_and_objects_stay_indented() -> None:
    value = {
        "q": np.array([0.5, np.nan, -0.0, np.inf]),
        "n": [1, 2.5, None],
        "k": [[1.0, 2.0], [3.0, 4.0]],
        "flags": [True, False],
        "names": ["a"],
        "empty": [],
        "points": [{"x": 1.0, "q": [0.25, -1e-300]}],
    }
    assert json_text(value, indent=2) == (
        "{\n"
        '  "q": [0.5, null, 0.0, null],\n'
        '  "n": [1, 2.5, null],\n'
        '  "k": [\n'
        "    [1.0, 2.0],\n"
        "    [3.0, 4.0]\n"
        "  ],\n"
        '  "flags": [\n'
        "    true,\n"
        "    false\n"
        "  ],\n"
        '  "names": [\n'
        '    "a"\n'
        "  ],\n"
        '  "empty": [],\n'
        '  "points": [\n'
        "    {\n"
        '      "x": 1.0,\n'
        '      "q": [0.25, -1e-300]\n'
        "    }\n"
        "  ]\n"
        "}"
    )


def test_what_json_refuses_is_refused() -> None:
    with pytest.raises(TypeError):
        json_text({"a": [{"b": object()}]}, indent=2)
    with pytest.raises(TypeError):
        json_text({(1, 2): [{"b": 1}]}, indent=2)
    with pytest.raises(TypeError):
        json_text([1j], indent=2)


@settings(max_examples=150, deadline=None)
@given(
    st.lists(st.dictionaries(st.sampled_from(["a", "b", "q1", "q2", "c"]), leaves, max_size=5), max_size=5)
)
def test_csv_equals_the_recursive_writers(rows: list[dict[str, object]]) -> None:
    assert csv_text(rows) == reference_csv(rows)


def test_csv_cells_of_special_floats() -> None:
    for value in (-0.0, math.nan, -math.inf, math.inf, 1e-310, np.float64(-0.0), 3, True, None, [0.5, -0.0]):
        assert cell(value) == reference_cell(value)


# --- every command's output ----------------------------------------------------------------

SWEEP = """
model = "paper-four-link"
quantities = ["critical_force", "shape", "stable"]

[grid]
base_stiffness = [0.0, 1.0]
"link_lengths[4]" = {start = 0.5, stop = 2.0, num = 3, scale = "log"}
"""
WRITERS = [
    stiffchain.cli.critical,
    stiffchain.cli.curve,
    stiffchain.cli.equilibrium,
    stiffchain.cli.load_curve,
    stiffchain.cli.montecarlo,
    stiffchain.cli.optimize,
    stiffchain.cli.sweep,
]
COMMANDS = [
    line.split()
    for line in (
        "critical paper-four-link --sensitivity",
        "critical --links 300 --stiffness 1 --per-joint",
        "critical --links 5 --stiffness 8 --tip free --force -0.5 0 --gravity -2 0 --link-mass 0.1",
        "curve paper-three-link --at 0 0.2 0.6",
        "curve --links 40 --length 0.025 --stiffness 40 --dx-max 0.3 --points 4",
        "curve paper-four-link --branches --dx-max 0.3",
        "curve --links 3 --stiffness 1 --tip free --control force --force 0 -0.1",
        "equilibrium --links 3 --length 0.3 --stiffness 500 --tip clamped --at 0.6 0.3 --force 0 -1",
        "equilibrium --links 30 --stiffness 3 --force -0.5 0.01",
        "montecarlo paper-four-link --stiffness-tolerance 0.05 --length-tolerance 0.02 --samples 99 --seed 3",
        "optimize paper-four-link --budget-exponent 1",
    )
]


def _documents(argv: list[str], monkeypatch: pytest.MonkeyPatch) -> list[tuple[object, int | None]]:
    """What the command hands the writer (its timings differ from run to run)."""
    seen: list[tuple[object, int | None]] = []

    def spy(value: object, *, indent: int | None = None) -> str:
        seen.append((value, indent))
        return json_text(value, indent=indent)

    for module in WRITERS:
        monkeypatch.setattr(module, "json_text", spy)
    assert main([*argv, "--json"]) in (0, 1)
    assert seen
    return seen


@pytest.mark.parametrize("argv", COMMANDS, ids=lambda a: " ".join(a[:3]))
def test_every_command_writes_the_same_json(
    argv: list[str], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    for value, indent in _documents(argv, monkeypatch):
        same_json(json_text(value, indent=indent), value, indent)
    assert capsys.readouterr().out


def test_sweep_writes_the_same_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    spec = tmp_path / "s.toml"
    spec.write_text(SWEEP, encoding="utf-8")
    for value, indent in _documents(["sweep", str(spec)], monkeypatch):
        same_json(json_text(value, indent=indent), value, indent)
    assert json.loads(capsys.readouterr().out)["rows"]


def test_a_traced_paths_csv_equals_the_recursive_writers() -> None:
    chain = Chain.uniform(30, length=1 / 30, stiffness=30.0)
    branch = curve(chain, np.linspace(0.0, 0.2, 4))
    rows = branch_rows([branch])
    assert len(rows) >= 4 and list(rows[0])[-1] == "q30"
    for row, point in zip(rows, branch.points, strict=True):
        angles = [row[f"q{i}"] for i in range(1, 31)]
        assert angles == point.joint_angles.tolist() and {type(q) for q in angles} == {float}
    assert csv_text(rows) == reference_csv(rows)
