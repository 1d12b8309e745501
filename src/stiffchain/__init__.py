"""stiffchain: nonlinear stiffness and buckling of compliant serial chains.

A chain of rigid links joined by elastic revolute joints (the Hencky bar-chain),
loaded at its tip.  Start from :class:`Chain` and :func:`buckling`.
"""

from __future__ import annotations

from .buckling import BucklingMode, BucklingResult, buckling, critical_force
from .errors import ConvergenceError, InputError, ModelFileError, StiffchainError
from .io import ModelFile, bundled_models, load_model
from .model import Chain
from .sensitivity import ModeSensitivity, force_sensitivities, tolerance_band

__version__ = "0.1.0"

__all__ = [
    "BucklingMode",
    "BucklingResult",
    "Chain",
    "ConvergenceError",
    "InputError",
    "ModeSensitivity",
    "ModelFile",
    "ModelFileError",
    "StiffchainError",
    "__version__",
    "buckling",
    "bundled_models",
    "critical_force",
    "force_sensitivities",
    "load_model",
    "tolerance_band",
]
