"""The lazy public names (PEP 562) of the packages that share :func:`stiffchain.lazy.lazy_names`."""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

import stiffchain
from stiffchain.lazy import lazy_names

LAZY_PACKAGES = ("stiffchain", "stiffchain.linalg", "stiffchain.mechanics", "stiffchain.studies")


@pytest.mark.parametrize("package", LAZY_PACKAGES)
def test_every_public_name_is_listed_found_and_kept(package: str) -> None:
    module = importlib.import_module(package)
    assert set(module.__all__) <= set(dir(module))
    with pytest.raises(AttributeError, match=rf"^module '{package}' has no attribute 'no_such_name'$"):
        module.no_such_name  # noqa: B018
    for name in module.__all__:
        value = getattr(module, name)
        assert vars(module)[name] is value  # kept: the next look-up does not import again


@pytest.mark.parametrize("package", LAZY_PACKAGES)
def test_no_package_writes_its_own_lazy_getattr(package: str) -> None:
    init = Path(importlib.import_module(package).__file__ or "")
    tree = ast.parse(init.read_text(encoding="utf-8"))
    defined = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert not defined & {"__getattr__", "__dir__"}


def test_a_name_is_imported_on_first_use_only() -> None:
    code = (
        "import sys, stiffchain.linalg as la; "
        "before = 'stiffchain.linalg.lanczos' in sys.modules; "
        "la.largest_eigenpairs; "
        "print(before, 'stiffchain.linalg.lanczos' in sys.modules, 'largest_eigenpairs' in vars(la))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "True", "True"]


def test_lazy_names_on_a_made_up_package() -> None:
    module = type(sys)("made_up")
    sys.modules["made_up"] = module
    try:
        getattr_, dir_ = lazy_names("made_up", {"dumps": "json"})
        assert getattr_("dumps") is __import__("json").dumps and vars(module)["dumps"] is getattr_("dumps")
        assert "dumps" in dir_() and "__name__" in dir_()
        with pytest.raises(AttributeError, match="module 'made_up' has no attribute 'loads'"):
            getattr_("loads")
    finally:
        del sys.modules["made_up"]
    assert stiffchain.lazy.lazy_names is lazy_names
