"""Every code block of the documentation (docs/**/*.md) runs, so the docs cannot drift from the code.

- ``python`` blocks are doctests (``>>>`` with the output shown), run in order in one namespace
  per page, with ``ELLIPSIS`` and ``NORMALIZE_WHITESPACE``;
- ``sh`` blocks are ``stiffchain`` command lines, run in a temporary folder through
  :func:`stiffchain.cli.main`, and must exit 0 (in the slow run; the quick start's install, test and
  ``reproduce`` lines are the ones ``.ci/run`` runs itself: checked to be there verbatim);
- ``toml`` blocks are model files, loaded with :func:`~stiffchain.model.files.load_model`, or
  sweep files (with a ``[grid]``), which the page's commands run as ``my-sweep.toml``;
- ``text`` blocks show output or a formula and are not run; no other kind is allowed.

The gallery (examples/) is executed by the Sphinx build and by tests/test_examples.py.
"""

from __future__ import annotations

import doctest
import re
import shlex
from pathlib import Path

import pytest

from stiffchain.cli import main
from stiffchain.model.files import load_model

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted(p for p in DOCS.rglob("*.md") if "_build" not in p.parts and "auto_examples" not in p.parts)
FENCE = re.compile(r"^```(\S*)[^\n]*\n(.*?)^```\s*$", re.MULTILINE | re.DOTALL)
KINDS = {"python", "sh", "toml", "text", "{toctree}", "{eval-rst}"}
# command lines the CI script runs itself, verbatim (and not here: they install or take minutes)
CI_LINES = ('python -m pip install ".[dev]" && stiffchain reproduce', "python -m pytest")


def _blocks(page: Path) -> list[tuple[str, str]]:
    return [(m.group(1), m.group(2)) for m in FENCE.finditer(page.read_text(encoding="utf-8"))]


def _ids(page: Path) -> str:
    return str(page.relative_to(DOCS))


def test_docs_have_pages_and_code() -> None:
    assert len(PAGES) >= 12
    kinds = {kind for page in PAGES for kind, _ in _blocks(page)}
    assert {"python", "sh", "toml"} <= kinds
    for page in PAGES:
        for kind, _ in _blocks(page):
            assert kind in KINDS, f"{page.name}: a ```{kind} block is not run"


@pytest.mark.parametrize("page", [p for p in PAGES if any(k == "python" for k, _ in _blocks(p))], ids=_ids)
def test_python_blocks(page: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.chdir(tmp_path)
    source = "\n".join(code for kind, code in _blocks(page) if kind == "python")
    test = doctest.DocTestParser().get_doctest(source, {}, page.name, str(page), 0)
    assert test.examples, f"{page.name}: python blocks must be doctests (>>>)"
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    runner.run(test, clear_globs=True)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {page.name} failed"


def _commands(code: str) -> list[str]:
    joined = code.replace("\\\n", " ")
    return [
        line.split(" #")[0].strip()
        for line in joined.splitlines()
        if line.strip() and not line.startswith("#")
    ]


@pytest.mark.slow  # about 30 s for all pages: plots, an explorer page, a report step
@pytest.mark.parametrize("page", [p for p in PAGES if any(k == "sh" for k, _ in _blocks(p))], ids=_ids)
def test_command_blocks(page: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.chdir(tmp_path)
    (tmp_path / "plots").mkdir()
    for kind, code in _blocks(page):
        if kind == "toml" and "[grid]" in code:  # a sweep file the page's commands name
            (tmp_path / "my-sweep.toml").write_text(code)
    for kind, code in _blocks(page):
        if kind != "sh":
            continue
        for line in _commands(code):
            if line in CI_LINES:
                assert line in (ROOT / ".ci" / "run").read_text(), f"{line!r} is not in .ci/run"
                continue
            words = shlex.split(line)
            assert words[0] == "stiffchain", f"{page.name}: {line!r} is not a stiffchain command"
            assert main(words[1:]) == 0, f"{page.name}: {line!r} failed"


@pytest.mark.parametrize("page", [p for p in PAGES if any(k == "toml" for k, _ in _blocks(p))], ids=_ids)
def test_model_file_blocks(page: Path, tmp_path: Path) -> None:
    for i, (kind, code) in enumerate(_blocks(page)):
        if kind == "toml" and "[grid]" not in code:  # sweep files: run by the page's commands
            path = tmp_path / f"model-{i}.toml"
            path.write_text(code if "link_lengths" in code or "links" in code else _BASE + code)
            assert load_model(path).chain.n >= 1


_BASE = (
    "link_lengths = [1.0, 1.0, 1.0, 1.0]\njoint_stiffness = 1.0\ninitial_angles = [0.1, -0.2, 0.2, -0.1]\n"
)
