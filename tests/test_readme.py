"""The README's Python blocks run as written, in order, in one namespace, and the values
written in their comments (``expr  # 0.924...``) are what the expressions give; its command lines
run and exit 0 (the quick start's two are checked to be what ``.ci/run`` runs)."""

from __future__ import annotations

import ast
import io
import math
import re
import tokenize
from pathlib import Path
from typing import Any

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"

NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e-?\d+)?")
# a number printed with its digits cut (`0.924...`) inside a literal comment
CUT_NUMBER = re.compile(r"(-?\d+\.\d+)\.\.\.")
MIN_CHECKED = 5  # comments the README carries today with values to check
EVENTS = "quasi_buckling at 0.16, shape_change ..."  # a comment of the README


def _comments(source: str) -> dict[int, str]:
    """The comment text on each line of ``source``, by line number (1-based)."""
    found: dict[int, str] = {}
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            found[tok.start[0]] = tok.string.lstrip("#").strip()
    return found


def _close(value: Any, printed: str) -> bool:
    """Whether ``value`` agrees with the number ``printed`` to its last printed digit."""
    decimals = len(printed.split("e")[0].partition(".")[2])
    expected = float(printed)
    tol = 10.0 ** (-decimals) if decimals else 0.0
    if "e" in printed:
        tol = abs(expected) * 10.0 ** (-decimals)
    return bool(abs(float(value) - expected) <= tol)


def _cut_close(value: Any, printed: str) -> bool:
    """Whether ``value`` starts with the digits ``printed`` (a number written as ``x...``)."""
    decimals = len(printed.partition(".")[2])
    return bool(math.trunc(float(value) * 10**decimals) == round(float(printed) * 10**decimals))


def _match_literal(value: Any, expected: Any) -> bool:
    if isinstance(expected, str) and expected.startswith("~"):
        return _cut_close(value, expected[1:])
    if isinstance(expected, (list, tuple)):
        return (
            isinstance(value, (list, tuple))
            and len(value) == len(expected)
            and all(_match_literal(v, e) for v, e in zip(value, expected, strict=True))
        )
    return bool(value == expected)


def _check(value: Any, comment: str) -> bool | None:
    """Compare ``value`` with ``comment``; None when the comment states no value."""
    if comment.startswith(("[", "(")):
        literal = ast.literal_eval(CUT_NUMBER.sub(r"'~\1'", comment))
        return _match_literal(value, literal)
    items = [] if comment.startswith("...") else comment.split(", ")
    values = value if isinstance(value, (tuple, list)) else (value,)
    checked = 0
    for i, item in enumerate(items):
        if item.startswith("...") or i >= len(values):
            break
        number = NUMBER.match(item)
        at = re.match(r"(\w+) at (" + NUMBER.pattern + r")$", item)
        word = re.match(r"(\w+)(?: \.\.\.)?$", item)
        if number and (number.end() == len(item) or item[number.end()] == " "):
            if not _close(values[i], number.group()):
                return False
        elif at:
            kind, x = values[i]
            if kind != at.group(1) or not _close(x, at.group(2)):
                return False
        elif word and i > 0:
            if values[i][0] != word.group(1):
                return False
        else:
            break
        checked += 1
    return True if checked else None


def test_readme_python_blocks_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("matplotlib")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.chdir(tmp_path)
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)
    assert len(blocks) >= 3
    namespace: dict[str, object] = {}
    checked: list[str] = []
    for block in blocks:
        comments = _comments(block)
        lines = block.splitlines()
        for stmt in ast.parse(block).body:
            if not isinstance(stmt, ast.Expr):
                exec(compile(ast.Module([stmt], []), str(README), "exec"), namespace)
                continue
            value = eval(compile(ast.Expression(stmt.value), str(README), "eval"), namespace)
            end = stmt.end_lineno or stmt.lineno
            comment = comments.get(end)
            if comment is None and end < len(lines) and lines[end].lstrip().startswith("#"):
                comment = comments.get(end + 1)
            if comment is None:
                continue
            verdict = _check(value, comment)
            assert verdict is not False, f"README: {ast.unparse(stmt)} gives {value!r}, not {comment!r}"
            if verdict:
                checked.append(comment)
    assert len(checked) >= MIN_CHECKED, checked
    import matplotlib.pyplot as plt

    plt.close("all")


@pytest.mark.parametrize(
    ("value", "comment", "verdict"),
    [
        (0.924027591295903, "0.924027591295903", True),
        (0.9240275, "0.924027591295903", False),
        ((-1.02224, 0, 3.0), "-1.0222, 0 (stable), ...", True),
        ((-1.02224, 1, 3.0), "-1.0222, 0 (stable), ...", False),
        ([(0.9241, "U", True)], "[(0.924..., 'U', True)]", True),
        ([(0.9251, "U", True)], "[(0.924..., 'U', True)]", False),
        ([("quasi_buckling", 0.1601), ("shape_change", 0.4)], EVENTS, True),
        ([("fold", 0.1601)], EVENTS, False),
        (1.0, "a Branch of checked equilibria", None),
    ],
)
def test_readme_comment_check(value: Any, comment: str, verdict: bool | None) -> None:
    """The comment checker itself: it passes the right value and fails a wrong one."""
    assert _check(value, comment) is verdict


# the quick start's lines: .ci/run runs them itself, verbatim (they install, and take minutes)
QUICK_START = ('python -m pip install ".[dev]" && stiffchain reproduce', "python -m pytest")


@pytest.mark.slow  # the tour's explorer page (about 10 s) and a curve
def test_readme_commands_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every command line of the README runs and exits 0; the quick start's are those of .ci/run."""
    import shlex

    from stiffchain.cli import main

    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.chdir(tmp_path)
    blocks = re.findall(r"```sh\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)
    lines = [
        line.strip() for block in blocks for line in block.replace("\\\n", " ").splitlines() if line.strip()
    ]
    ci = (README.parent / ".ci" / "run").read_text(encoding="utf-8")
    assert [line for line in lines if line in QUICK_START] == list(QUICK_START)
    commands = [line for line in lines if line not in QUICK_START]
    assert len(commands) >= 3
    for line in QUICK_START:
        assert line in ci, f"the quick start's {line!r} is not what .ci/run runs"
    for line in commands:
        argv = shlex.split(line, comments=True)
        assert argv[0] == "stiffchain", line
        assert main(argv[1:]) == 0, line
    assert (tmp_path / "four-link-z.html").stat().st_size > 100_000  # the explorer page of the tour
