"""Structured linear algebra: flexibility operators, Lanczos, and (soon) bordered tridiagonal solves."""

from __future__ import annotations

from stiffchain.linalg.flexibility import FlexibilityOperator, flexibility_operator, suffix_sums
from stiffchain.linalg.lanczos import LanczosResult, largest_eigenpairs

__all__ = [
    "FlexibilityOperator",
    "LanczosResult",
    "flexibility_operator",
    "largest_eigenpairs",
    "suffix_sums",
]
