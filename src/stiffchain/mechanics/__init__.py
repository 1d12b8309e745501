"""The mechanics core: energy, gradient, Hessian and constraints of a loaded chain, Newton, stability."""

from __future__ import annotations

from stiffchain.mechanics.equilibrium import solve_equilibrium
from stiffchain.mechanics.stability import StabilityReport, tangent_stiffness

__all__ = ["StabilityReport", "solve_equilibrium", "tangent_stiffness"]
