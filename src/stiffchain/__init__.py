"""stiffchain: nonlinear stiffness and buckling of compliant serial chains.

A chain of rigid links joined by elastic revolute joints (the Hencky bar-chain),
loaded at its tip.  Start from :class:`Chain`; :func:`buckling` gives the critical
forces of a straight chain, :func:`curve` its force-deflection path, and
:func:`all_equilibria` every equilibrium of a short chain at one tip position.
Plots and the paper's report live in :mod:`stiffchain.plotting` and
:mod:`stiffchain.paper.runner` (they need matplotlib, imported only there).
"""

from __future__ import annotations

from stiffchain.continuation import buckled_branches, curve, trace_path
from stiffchain.critical.modes import BucklingMode, BucklingResult, buckling, critical_force
from stiffchain.critical.sensitivity import ModeSensitivity, force_sensitivities, tolerance_band
from stiffchain.errors import ConvergenceError, InputError, ModelFileError, StiffchainError
from stiffchain.mechanics.equilibrium import solve_equilibrium
from stiffchain.model.chain import Chain
from stiffchain.model.files import ModelFile, bundled_models, load_model
from stiffchain.results import Branch, Equilibrium, Event
from stiffchain.search import (
    EquilibriumSet,
    Hysteresis,
    all_equilibria,
    followed_path,
    global_path,
    hysteresis,
)
from stiffchain.search.energy_map import CriticalPoint, EnergyMap, energy_map, relaxed_slice

__version__ = "0.1.0"

__all__ = [
    "Branch",
    "BucklingMode",
    "BucklingResult",
    "Chain",
    "ConvergenceError",
    "CriticalPoint",
    "EnergyMap",
    "Equilibrium",
    "EquilibriumSet",
    "Event",
    "Hysteresis",
    "InputError",
    "ModeSensitivity",
    "ModelFile",
    "ModelFileError",
    "StiffchainError",
    "__version__",
    "all_equilibria",
    "buckled_branches",
    "buckling",
    "bundled_models",
    "critical_force",
    "curve",
    "energy_map",
    "followed_path",
    "force_sensitivities",
    "global_path",
    "hysteresis",
    "load_model",
    "relaxed_slice",
    "solve_equilibrium",
    "tolerance_band",
    "trace_path",
]
