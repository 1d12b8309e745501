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

from stiffchain import legacy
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

__version__ = "0.1.0"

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

legacy.install(sys.modules[__name__])
