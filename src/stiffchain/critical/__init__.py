"""Critical forces and buckling modes of straight chains (structured and dense), sensitivities."""

from __future__ import annotations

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
    "ModeSensitivity",
    "ToleranceBand",
    "buckling",
    "critical_force",
    "force_sensitivities",
    "tolerance_band",
]
