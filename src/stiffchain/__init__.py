"""stiffchain: nonlinear stiffness and buckling of compliant serial chains.

A chain of rigid links joined by elastic revolute joints (the Hencky bar-chain), loaded at
its tip.  Start from :class:`Chain` (or :func:`load_model` for a model file); then:

=================================  ====================================================  ===========
job                                function                                              returns
=================================  ====================================================  ===========
critical forces and mode shapes    :func:`buckling` (:func:`critical_force`: the first)  BucklingResult
their derivatives                  :func:`force_sensitivities`                           ModeSensitivity
the force's tolerance band         :func:`tolerance_band`                                ToleranceBand
one equilibrium under a load       :func:`solve_equilibrium`                             Equilibrium
any loads: the state reached       :func:`loaded_equilibrium` (a :class:`LoadCase`)      LoadedState
  - the load-controlled path       :func:`load_path` (folds, jumps, branch switching)    LoadPath
  - the critical load factor       :func:`critical_load_factor` (straight, axial loads)  LoadFactorResult
  - loaded tip stiffness           :func:`cartesian_stiffness`                           CartesianStiffness
a force-deflection path            :func:`solve_path` (``path=`` picks the method)       Branch
  - the chain's history, any n     :func:`curve` (``path="followed"``)                   Branch
  - the global minimum, short      :func:`global_path` (``path="global"``)               Branch
  - history by search, short       :func:`followed_path` (``path="history"``)            Branch
  - one branch, stable or not      :func:`trace_path` (``path="traced"``)                Branch
  - every post-buckling branch     :func:`buckled_branches` (``path="branches"``)        Branch, ...
loading and unloading, jumps       :func:`hysteresis`                                    Hysteresis
every equilibrium at one tip       :func:`all_equilibria`                                EquilibriumSet
strain energy over two coords      :func:`energy_map`, :func:`relaxed_slice`             EnergyMap
plots; the paper's report          :mod:`stiffchain.plotting`; ``stiffchain reproduce``
=================================  ====================================================  ===========

Every result has ``status`` (:class:`Status`: 0 = every check passed), ``success`` and
``message``, and prints as one line.  Plots and the paper's report need matplotlib, imported
only in :mod:`stiffchain.plotting` and :mod:`stiffchain.paper`.  The module paths of
earlier releases (``stiffchain.io``, ``stiffchain.equilibria``, ...) still import, with a
:class:`DeprecationWarning` (:mod:`stiffchain.legacy`).
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

from stiffchain import legacy
from stiffchain.lazy import lazy_names

__version__ = "0.1.0"

#: public name -> the module that defines it; imported on first use (module ``__getattr__``), so
#: that ``import stiffchain`` and a command that needs a few of them load only those modules
_LAZY: dict[str, str] = {
    "critical_load_factor": "stiffchain.critical.loads",
    "LoadFactorResult": "stiffchain.critical.loads",
    "loaded_equilibrium": "stiffchain.continuation.loaded",
    "load_path": "stiffchain.continuation.loaded",
    "LoadPathOptions": "stiffchain.continuation.loaded",
    "cartesian_stiffness": "stiffchain.mechanics.stiffness",
    "LoadCase": "stiffchain.mechanics.loading",
    "LoadPath": "stiffchain.results",
    "LoadEvent": "stiffchain.results",
    "LoadedState": "stiffchain.results",
    "CartesianStiffness": "stiffchain.results",
    "PATH_METHODS": "stiffchain.solve",
    "Branch": "stiffchain.results",
    "BucklingMode": "stiffchain.critical.modes",
    "BucklingResult": "stiffchain.critical.modes",
    "Chain": "stiffchain.model.chain",
    "ConvergenceError": "stiffchain.errors",
    "CriticalPoint": "stiffchain.search.energy_map",
    "EnergyMap": "stiffchain.search.energy_map",
    "Equilibrium": "stiffchain.results",
    "EquilibriumSet": "stiffchain.search",
    "Event": "stiffchain.results",
    "Hysteresis": "stiffchain.search",
    "InputError": "stiffchain.errors",
    "ModeSensitivity": "stiffchain.critical.sensitivity",
    "ModelFile": "stiffchain.model.files",
    "ModelFileError": "stiffchain.errors",
    "Outcome": "stiffchain.results",
    "Status": "stiffchain.results",
    "StiffchainError": "stiffchain.errors",
    "ToleranceBand": "stiffchain.critical.sensitivity",
    "all_equilibria": "stiffchain.search",
    "buckled_branches": "stiffchain.continuation",
    "buckling": "stiffchain.critical.modes",
    "bundled_models": "stiffchain.model.files",
    "critical_force": "stiffchain.critical.modes",
    "curve": "stiffchain.continuation",
    "energy_map": "stiffchain.search.energy_map",
    "followed_path": "stiffchain.search",
    "force_sensitivities": "stiffchain.critical.sensitivity",
    "global_path": "stiffchain.search",
    "hysteresis": "stiffchain.search",
    "load_model": "stiffchain.model.files",
    "relaxed_slice": "stiffchain.search.energy_map",
    "solve_equilibrium": "stiffchain.continuation.solve",
    "solve_path": "stiffchain.solve",
    "tolerance_band": "stiffchain.critical.sensitivity",
    "trace_path": "stiffchain.continuation",
}

__all__ = [
    "PATH_METHODS",
    "Branch",
    "BucklingMode",
    "BucklingResult",
    "CartesianStiffness",
    "Chain",
    "ConvergenceError",
    "CriticalPoint",
    "EnergyMap",
    "Equilibrium",
    "EquilibriumSet",
    "Event",
    "Hysteresis",
    "InputError",
    "LoadCase",
    "LoadEvent",
    "LoadFactorResult",
    "LoadPath",
    "LoadPathOptions",
    "LoadedState",
    "ModeSensitivity",
    "ModelFile",
    "ModelFileError",
    "Outcome",
    "Status",
    "StiffchainError",
    "ToleranceBand",
    "__version__",
    "all_equilibria",
    "buckled_branches",
    "buckling",
    "bundled_models",
    "cartesian_stiffness",
    "critical_force",
    "critical_load_factor",
    "curve",
    "energy_map",
    "followed_path",
    "force_sensitivities",
    "global_path",
    "hysteresis",
    "load_model",
    "load_path",
    "loaded_equilibrium",
    "relaxed_slice",
    "solve_equilibrium",
    "solve_path",
    "tolerance_band",
    "trace_path",
]

if TYPE_CHECKING:  # the names as type checkers and editors see them
    from stiffchain.continuation import buckled_branches, curve, trace_path
    from stiffchain.continuation.loaded import LoadPathOptions, load_path, loaded_equilibrium
    from stiffchain.continuation.solve import solve_equilibrium
    from stiffchain.critical.loads import LoadFactorResult, critical_load_factor
    from stiffchain.critical.modes import BucklingMode, BucklingResult, buckling, critical_force
    from stiffchain.critical.sensitivity import (
        ModeSensitivity,
        ToleranceBand,
        force_sensitivities,
        tolerance_band,
    )
    from stiffchain.errors import ConvergenceError, InputError, ModelFileError, StiffchainError
    from stiffchain.mechanics.loading import LoadCase
    from stiffchain.mechanics.stiffness import cartesian_stiffness
    from stiffchain.model.chain import Chain
    from stiffchain.model.files import ModelFile, bundled_models, load_model
    from stiffchain.results import (
        Branch,
        CartesianStiffness,
        Equilibrium,
        Event,
        LoadedState,
        LoadEvent,
        LoadPath,
        Outcome,
        Status,
    )
    from stiffchain.search import (
        EquilibriumSet,
        Hysteresis,
        all_equilibria,
        followed_path,
        global_path,
        hysteresis,
    )
    from stiffchain.search.energy_map import CriticalPoint, EnergyMap, energy_map, relaxed_slice
    from stiffchain.solve import PATH_METHODS, solve_path


__getattr__, __dir__ = lazy_names(__name__, _LAZY)


class _LazyPackage(legacy.Package):
    """:class:`stiffchain.legacy.Package` that also keeps a public name not yet imported.

    Importing the old module ``stiffchain.buckling`` (or ``energy_map``) sets an alias on the
    package; the function of that name must still win, imported or not.
    """

    def __setattr__(self, name: str, value: object) -> None:
        if isinstance(value, legacy.AliasModule) and name in _LAZY and name not in self.__dict__:
            __getattr__(name)  # the function arrives first, and the alias is then refused
        super().__setattr__(name, value)


legacy.install(sys.modules[__name__])
sys.modules[__name__].__class__ = _LazyPackage
