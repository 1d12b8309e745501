"""stiffchain: nonlinear stiffness and buckling of compliant serial chains.

A chain of rigid links joined by elastic revolute joints (the Hencky bar-chain),
loaded at its tip.  Start from :class:`Chain`; :func:`buckling` gives the critical
forces of a straight chain, :func:`curve` its force-deflection path, and
:func:`all_equilibria` every equilibrium of a short chain at one tip position.
Plots and the paper's report live in :mod:`stiffchain.plotting` and
:mod:`stiffchain.reproduce` (they need matplotlib, imported only there).
"""

from __future__ import annotations

from .buckling import BucklingMode, BucklingResult, buckling, critical_force
from .continuation import buckled_branches, curve, trace_path
from .energy_map import CriticalPoint, EnergyMap, energy_map, relaxed_slice
from .equilibria import EquilibriumSet, Hysteresis, all_equilibria, followed_path, global_path, hysteresis
from .equilibrium import solve_equilibrium
from .errors import ConvergenceError, InputError, ModelFileError, StiffchainError
from .io import ModelFile, bundled_models, load_model
from .model import Chain
from .path import Branch, Equilibrium, Event
from .sensitivity import ModeSensitivity, force_sensitivities, tolerance_band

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
