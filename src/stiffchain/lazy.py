"""Public names imported on first use (PEP 562): one module ``__getattr__`` and ``__dir__``.

A package whose ``__init__`` maps each public name to the module that defines it gets both
from :func:`lazy_names`; importing one module of the package then does not import all the
others (and their scipy or matplotlib).  The lowest layer: it imports nothing of stiffchain.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping

__all__ = ["lazy_names"]


def lazy_names(
    package: str, names: Mapping[str, str]
) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """The module ``__getattr__`` and ``__dir__`` of ``package`` for its lazy public ``names``.

    Parameters
    ----------
    package
        The package's ``__name__``.
    names
        Public name -> the module that defines it.

    Returns
    -------
    getattr, dir
        ``getattr(name)`` imports the name's module, keeps the name in the package (the next
        look-up does not come back here) and returns it; an unknown name is an
        ``AttributeError`` as for any module.  ``dir()`` lists every public name, imported
        or not yet, with the package's own.
    """

    def lazy_getattr(name: str) -> object:
        source = names.get(name)
        if source is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(source), name)
        vars(sys.modules[package])[name] = value  # past any __setattr__ of the package's class
        return value

    def lazy_dir() -> list[str]:
        return sorted({*vars(sys.modules[package]), *names})

    return lazy_getattr, lazy_dir
