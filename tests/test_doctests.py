"""Every docstring example of the installed package runs as written.

The doctests are collected from the imported ``stiffchain`` package rather than from
``src/``, so the suite passes the same way after an editable or a regular install.
"""

from __future__ import annotations

import doctest
import importlib
import pkgutil
from types import ModuleType

import pytest

import stiffchain


def _modules() -> list[str]:
    found = [stiffchain.__name__]
    found += [m.name for m in pkgutil.walk_packages(stiffchain.__path__, prefix="stiffchain.")]
    # __main__ runs the command line when imported
    return sorted(name for name in found if not name.endswith("__main__"))


def _has_examples(name: str) -> bool:
    module = importlib.import_module(name)
    finder = doctest.DocTestFinder()
    return any(test.examples for test in finder.find(module, name))


MODULES = [name for name in _modules() if _has_examples(name)]


def test_doctests_found() -> None:
    assert len(MODULES) >= 10


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MPLBACKEND", "Agg")
    module: ModuleType = importlib.import_module(name)
    result = doctest.testmod(
        module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE, report=False, verbose=False
    )
    assert result.attempted > 0
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples in {name} failed"
