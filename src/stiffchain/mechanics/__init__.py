"""The mechanics core: the loading seam, the potential, one Newton, one stability test, stiffness, landing.

=======================  ===========================================================
module                   what it holds
=======================  ===========================================================
``loading``              :class:`LoadCase` (tip condition, dead loads) and
                         :class:`Potential` (energy, gradient, tridiagonal Hessian,
                         constraint rows and values, the one residual norm)
``newton``               :func:`newton` on a :class:`BorderedSystem` (e.g.
                         :class:`KKTSystem`), step control in :class:`NewtonOptions`
``stability``            :func:`classify`: index by Sylvester's law, smallest reduced
                         eigenvalue, one neutral threshold
``stiffness``            :func:`cartesian_stiffness`: the loaded Cartesian stiffness
                         ``(J H^-1 J^T)^-1`` (2x2 and 3x3, compliance, elastic and
                         geometric parts, principal directions); :func:`tip_stiffness`
                         one matrix of it, :func:`tangent_stiffness` its ``xx`` entry
``landing``              :func:`land`: the stable state a snap lands on
``equilibrium``          :func:`solve_case`, the engine behind the front door
                         :func:`stiffchain.solve_equilibrium` (in continuation)
``problem``              :class:`RollerProblem`, the roller chain's continuation problem
=======================  ===========================================================
"""

from __future__ import annotations

from stiffchain.mechanics.landing import Landing, LandingOptions, land, land_from
from stiffchain.mechanics.loading import LinearConstraints, LoadCase, Potential, TipSupport, load_case
from stiffchain.mechanics.newton import (
    BorderedMatrix,
    BorderedSystem,
    KKTSystem,
    NewtonOptions,
    NewtonResult,
    newton,
)
from stiffchain.mechanics.stability import Stability, StabilityReport, classify
from stiffchain.mechanics.stiffness import TipStiffness, cartesian_stiffness, tangent_stiffness, tip_stiffness

__all__ = [
    "BorderedMatrix",
    "BorderedSystem",
    "KKTSystem",
    "Landing",
    "LandingOptions",
    "LinearConstraints",
    "LoadCase",
    "NewtonOptions",
    "NewtonResult",
    "Potential",
    "Stability",
    "StabilityReport",
    "TipStiffness",
    "TipSupport",
    "cartesian_stiffness",
    "classify",
    "land",
    "land_from",
    "load_case",
    "newton",
    "tangent_stiffness",
    "tip_stiffness",
]
