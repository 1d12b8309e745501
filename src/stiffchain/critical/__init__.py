"""Critical forces, critical load factors and buckling modes of straight chains, sensitivities."""

from __future__ import annotations

from stiffchain.critical.loads import LoadFactorMode, LoadFactorResult, critical_load_factor
from stiffchain.critical.modes import BucklingMode, BucklingResult, buckling, critical_force
from stiffchain.critical.sensitivity import (
    ModeSensitivity,
    ToleranceBand,
    force_sensitivities,
    tolerance_band,
)

__all__ = [
    "BucklingMode",
    "BucklingResult",
    "LoadFactorMode",
    "LoadFactorResult",
    "ModeSensitivity",
    "ToleranceBand",
    "buckling",
    "critical_force",
    "critical_load_factor",
    "force_sensitivities",
    "tolerance_band",
]
