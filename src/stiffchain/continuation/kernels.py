"""Compiled O(n) kernels of the roller-chain path (numba, optional): fused loops, no numpy temporaries.

A path step of a long chain is a handful of passes over the links (the trigonometry, the
residual with its tail sums, the Hessian, a tridiagonal factorisation, a few solves);
done as numpy expressions each pass becomes several temporaries and calls, which cost more
than the arithmetic.  These loops do each pass once.

* :func:`roller_state` evaluates ``sin``/``cos`` of the link angles, the equilibrium
  residual of the roller problem, its scaled norm
  (:meth:`~stiffchain.mechanics.problem.RollerProblem.residual_norm`, the same formula,
  the same order of the tail sums), the core's reported norm
  (:meth:`~stiffchain.mechanics.loading.Potential.residual_norm` of a rigid chain under a
  total tip force) and the tip (compensated sums).
* :func:`roller_factor` builds the Hessian and its ``L D L^T`` factorisation without
  pivoting, with the solves of the tip columns and the residual in the same passes; the
  pivots give the inertia (Sylvester: the same numbers as a Sturm count) and the element
  growth says whether a solve with it is backward stable (else the caller uses the pivoted
  LAPACK path).  :func:`ldl_factor_solve` does the same for a shifted Hessian (the stability
  test), :func:`inverse_step` and :func:`rayleigh` the stability test's iteration,
  :func:`lateral_runs` the shape label, :func:`corrector_update` and
  :func:`bordered_residual` the corrector's and the tangent's vector work.

The loops live in :mod:`stiffchain.continuation.roller_kernels`, imported (with numba) when first
used (:func:`load`), and cached on disk; without numba (or with
``STIFFCHAIN_KERNELS=numpy`` in the environment) :func:`load` returns None and the tracer
keeps its numpy path, which stays the tested reference; ``STIFFCHAIN_KERNELS=numba`` sends
every chain of two links or more through the compiled path (to run the tests through it).
"""

from __future__ import annotations

import os
from typing import Any

__all__ = ["KERNEL_ENV", "MIN_LINKS", "enabled", "load", "min_links"]

KERNEL_ENV = "STIFFCHAIN_KERNELS"  # "numpy" turns the compiled kernels off
#: shorter chains keep the numpy path: importing numba (~0.3-0.8 s) costs more than it saves there
MIN_LINKS = 10_000

_compiled: dict[str, Any] = {}
_tried = False


def enabled() -> bool:
    """True unless the environment asks for the numpy path (``STIFFCHAIN_KERNELS=numpy``)."""
    return os.environ.get(KERNEL_ENV, "").strip().lower() != "numpy"


def min_links() -> int:
    """The shortest chain that takes the compiled path: :data:`MIN_LINKS`, or 2 with
    ``STIFFCHAIN_KERNELS=numba`` (every chain: to run a test suite through it)."""
    return 2 if os.environ.get(KERNEL_ENV, "").strip().lower() == "numba" else MIN_LINKS


def load() -> dict[str, Any] | None:
    """The compiled kernels by name, or None (numba missing or turned off)."""
    global _tried
    if not enabled():
        return None
    if _compiled:
        return _compiled
    if _tried:
        return None
    _tried = True
    try:
        import numba  # noqa: F401
    except ImportError:
        return None
    _compiled.update(_build())
    return _compiled


def _build() -> dict[str, Any]:
    from stiffchain.continuation.roller_kernels import KERNELS

    return dict(KERNELS)
