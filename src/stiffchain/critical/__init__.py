"""Critical forces, critical load factors and buckling modes of straight chains, sensitivities.

Many chains with the same number of links at once: :mod:`stiffchain.critical.batch`.
"""

from __future__ import annotations

from stiffchain.critical.batch import (
    BatchBuckling,
    BatchEquilibria,
    batch_buckling,
    batch_critical_forces,
    batch_equilibria,
)
from stiffchain.critical.loads import LoadFactorMode, LoadFactorResult, critical_load_factor
from stiffchain.critical.modes import BucklingMode, BucklingResult, buckling, critical_force
from stiffchain.critical.sensitivity import (
    ModeSensitivity,
    ToleranceBand,
    force_sensitivities,
    tolerance_band,
)

__all__ = [
    "BatchBuckling",
    "BatchEquilibria",
    "BucklingMode",
    "BucklingResult",
    "LoadFactorMode",
    "LoadFactorResult",
    "ModeSensitivity",
    "ToleranceBand",
    "batch_buckling",
    "batch_critical_forces",
    "batch_equilibria",
    "buckling",
    "critical_force",
    "critical_load_factor",
    "force_sensitivities",
    "tolerance_band",
]
