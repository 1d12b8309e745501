"""Structured linear algebra: bordered tridiagonal solves and inertia, flexibility operators, Lanczos."""

from __future__ import annotations

from typing import TYPE_CHECKING

from stiffchain.lazy import lazy_names

#: public name -> its module, imported on first use (PEP 562): importing one module of the
#: package does not import all the others (and their scipy)
_LAZY: dict[str, str] = {
    "FlexibilityOperator": "stiffchain.linalg.flexibility",
    "LanczosResult": "stiffchain.linalg.lanczos",
    "bordered_solve": "stiffchain.linalg.bordered",
    "count_below": "stiffchain.linalg.bordered",
    "flexibility_operator": "stiffchain.linalg.flexibility",
    "largest_eigenpairs": "stiffchain.linalg.lanczos",
    "reduced_count": "stiffchain.linalg.bordered",
    "reduced_eigenpair_near": "stiffchain.linalg.bordered",
    "reduced_eigenvalue": "stiffchain.linalg.bordered",
    "suffix_sums": "stiffchain.linalg.flexibility",
    "tridiagonal_eigenvalues": "stiffchain.linalg.bordered",
}

if TYPE_CHECKING:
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


__getattr__, __dir__ = lazy_names(__name__, _LAZY)
