"""The module paths of stiffchain before its layer folders, kept working for one release.

``import stiffchain.io`` or ``from stiffchain.equilibria import all_equilibria`` still work
and raise a :class:`DeprecationWarning` naming the new home.  One mechanism does it: a
meta-path finder (:class:`AliasFinder`, installed by :func:`install` when the package is
imported) that answers only for the old names in :data:`OLD_MODULES` and gives an alias
module whose attributes are looked up, on first use, in the new modules listed for it
(then in the package's own names).
Real modules are always found first (the finder sits at the end of ``sys.meta_path``).

Two old module names, ``stiffchain.buckling`` and ``stiffchain.energy_map``, are also
functions of the package.  Importing a submodule normally sets it as an attribute of its
parent, which would replace the function by the alias; :class:`Package` (the class of the
``stiffchain`` module object) keeps a function that is already there, as the old package
did, so ``stiffchain.buckling(chain)`` works after ``import stiffchain.buckling``.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import types
import warnings
from collections.abc import Sequence

__all__ = [
    "MOVED_CONSTANTS",
    "OLD_MODULES",
    "AliasFinder",
    "AliasModule",
    "Package",
    "install",
    "moved_constant",
]

PACKAGE = "stiffchain"

#: Old module (under ``stiffchain.``) -> the modules that now hold its public names, searched in order.
OLD_MODULES: dict[str, tuple[str, ...]] = {
    "arclength": ("stiffchain.continuation.arclength", "stiffchain.continuation"),
    "branching": ("stiffchain.continuation.branching", "stiffchain.continuation"),
    "buckling": ("stiffchain.critical.modes", "stiffchain.critical"),
    "energy_map": ("stiffchain.search.energy_map",),
    "equilibria": ("stiffchain.search", "stiffchain.search.equilibria", "stiffchain.search.paths"),
    "equilibrium": ("stiffchain.mechanics.equilibrium", "stiffchain.mechanics"),
    "equilibrium_search": ("stiffchain.search.equilibria", "stiffchain.search"),
    "events": ("stiffchain.continuation.events", "stiffchain.continuation"),
    "flexibility": ("stiffchain.linalg.flexibility", "stiffchain.linalg"),
    "followed": ("stiffchain.continuation.followed_curve", "stiffchain.continuation"),
    "io": ("stiffchain.model.files",),
    "kinematics": ("stiffchain.model.kinematics",),
    "lanczos": ("stiffchain.linalg.lanczos", "stiffchain.linalg"),
    "limits": ("stiffchain.model.limits",),
    "observed": ("stiffchain.search.paths", "stiffchain.search"),
    "paper_branches": ("stiffchain.paper.branches",),
    "paper_figures": ("stiffchain.paper.figures",),
    "paper_tables": ("stiffchain.paper.tables",),
    "path": ("stiffchain.results", "stiffchain.model.kinematics"),
    "reach": ("stiffchain.model.reach",),
    "recorder": ("stiffchain.paper.recorder",),
    "report": ("stiffchain.paper.report",),
    "reproduce": ("stiffchain.paper.runner",),
    "roller_problem": ("stiffchain.mechanics.problem", "stiffchain.mechanics"),
    "sensitivity": ("stiffchain.critical.sensitivity", "stiffchain.critical"),
    "shapes": ("stiffchain.model.shapes",),
    "stability": (
        "stiffchain.mechanics.stability",
        "stiffchain.mechanics",
        "stiffchain.mechanics.loading",
        "stiffchain.mechanics.stiffness",
        "stiffchain.linalg.bordered",
    ),
    "tracer": ("stiffchain.continuation.tracer",),
}

#: Module constants of old modules that became option fields: old module -> constant ->
#: (module, options class, field).  They read as the field's default, with a warning naming it.
MOVED_CONSTANTS: dict[str, dict[str, tuple[str, str, str]]] = {
    "tracer": {
        "CORRECTOR_TOL": ("stiffchain.continuation.tracer", "TraceOptions", "corrector_tol"),
        "MAX_CORRECTOR": ("stiffchain.continuation.tracer", "TraceOptions", "max_corrector"),
        # the core Newton's settled step; the tracer now takes one guarded correction instead
        "SETTLED": ("stiffchain.mechanics.newton", "NewtonOptions", "settled_step"),
    },
}


def moved_constant(old: str, name: str) -> object:
    """The default of the option field that the constant ``name`` of old module ``old`` became.

    Raises
    ------
    AttributeError
        When ``name`` is no such constant.
    """
    target = MOVED_CONSTANTS.get(old, {}).get(name)
    if target is None:
        raise AttributeError(name)
    module, options, field = target
    warnings.warn(
        f"{PACKAGE}.{old}.{name} is deprecated and will be removed in the next release: "
        f"use {module}.{options}().{field} (pass {options}(...) to change it)",
        DeprecationWarning,
        stacklevel=3,  # past this function and the module's __getattr__
    )
    return getattr(getattr(importlib.import_module(module), options)(), field)


class AliasModule(types.ModuleType):
    """An old module path: each attribute is looked up in the new modules ``targets``."""

    def __init__(self, name: str, targets: Sequence[str]) -> None:
        super().__init__(name, f"Deprecated alias of {', '.join(targets)}.")
        self.__targets__ = tuple(targets)

    def _modules(self) -> list[types.ModuleType]:
        # the package's front door last: a name that moved on again is still found there
        return [importlib.import_module(t) for t in (*self.__targets__, PACKAGE)]

    def _names(self) -> list[str]:
        names: list[str] = []
        for module in self._modules()[:-1]:  # the old module's own names, not the package's
            names += [n for n in getattr(module, "__all__", ()) if n not in names]
        return names

    def __getattr__(self, name: str) -> object:
        if name == "__all__":
            return self._names()
        if name.startswith("__"):
            raise AttributeError(name)
        for module in self._modules():
            if hasattr(module, name):
                return getattr(module, name)
        old = self.__name__.rpartition(".")[2]
        if name in MOVED_CONSTANTS.get(old, {}):
            return moved_constant(old, name)
        raise AttributeError(
            f"{self.__name__} (deprecated) has no {name!r}: it is not in {', '.join(self.__targets__)}"
        )

    def __dir__(self) -> list[str]:
        return sorted(set(super().__dir__()) | set(self._names()))


class _AliasLoader(importlib.abc.Loader):
    def __init__(self, targets: tuple[str, ...]) -> None:
        self.targets = targets

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType:
        return AliasModule(spec.name, self.targets)

    def exec_module(self, module: types.ModuleType) -> None:
        warnings.warn(
            f"the module {module.__name__} is deprecated and will be removed in the next release: "
            f"import from {self.targets[0]}",
            DeprecationWarning,
            stacklevel=2,  # past this frame; warnings skips the import machinery's own frames
        )


class AliasFinder(importlib.abc.MetaPathFinder):
    """Finds the old module paths of :data:`OLD_MODULES` (and nothing else)."""

    def find_spec(
        self,
        fullname: str,
        path: Sequence[str] | None,
        target: types.ModuleType | None = None,
    ) -> importlib.machinery.ModuleSpec | None:
        prefix, _, old = fullname.partition(".")
        if prefix != PACKAGE or old not in OLD_MODULES:
            return None
        return importlib.machinery.ModuleSpec(fullname, _AliasLoader(OLD_MODULES[old]))


class Package(types.ModuleType):
    """The class of the ``stiffchain`` module: an alias never replaces a function of the package."""

    def __setattr__(self, name: str, value: object) -> None:
        current = self.__dict__.get(name)
        if (
            isinstance(value, AliasModule)
            and current is not None
            and not isinstance(current, types.ModuleType)
        ):
            return  # keep stiffchain.buckling / stiffchain.energy_map the functions they were
        super().__setattr__(name, value)


def install(package: types.ModuleType) -> None:
    """Put the finder at the end of ``sys.meta_path`` (once) and make ``package`` a :class:`Package`."""
    if not any(isinstance(f, AliasFinder) for f in sys.meta_path):
        sys.meta_path.append(AliasFinder())
    package.__class__ = Package
