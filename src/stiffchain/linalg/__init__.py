"""Structured linear algebra: bordered tridiagonal solves and inertia, flexibility operators, Lanczos."""

from __future__ import annotations

from stiffchain.linalg.bordered import (
    bordered_solve,
    count_below,
    reduced_count,
    reduced_eigenpair_near,
    reduced_eigenvalue,
    tridiagonal_eigenvalues,
)
from stiffchain.linalg.flexibility import FlexibilityOperator, flexibility_operator, suffix_sums
from stiffchain.linalg.lanczos import LanczosResult, largest_eigenpairs

__all__ = [
    "FlexibilityOperator",
    "LanczosResult",
    "bordered_solve",
    "count_below",
    "flexibility_operator",
    "largest_eigenpairs",
    "reduced_count",
    "reduced_eigenpair_near",
    "reduced_eigenvalue",
    "suffix_sums",
    "tridiagonal_eigenvalues",
]
