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

import sys
import types
from typing import TYPE_CHECKING

from stiffchain.lazy import lazy_names

#: public name -> its module, imported on first use (PEP 562): importing one module of the
#: package does not import all the others (and their scipy)
_LAZY: dict[str, str] = {
    "BorderedMatrix": "stiffchain.mechanics.newton",
    "BorderedSystem": "stiffchain.mechanics.newton",
    "KKTSystem": "stiffchain.mechanics.newton",
    "Landing": "stiffchain.mechanics.landing",
    "LandingOptions": "stiffchain.mechanics.landing",
    "LinearConstraints": "stiffchain.mechanics.loading",
    "LoadCase": "stiffchain.mechanics.loading",
    "NewtonOptions": "stiffchain.mechanics.newton",
    "NewtonResult": "stiffchain.mechanics.newton",
    "Potential": "stiffchain.mechanics.loading",
    "Stability": "stiffchain.mechanics.stability",
    "StabilityReport": "stiffchain.mechanics.stability",
    "TipStiffness": "stiffchain.mechanics.stiffness",
    "TipSupport": "stiffchain.mechanics.loading",
    "cartesian_stiffness": "stiffchain.mechanics.stiffness",
    "classify": "stiffchain.mechanics.stability",
    "land": "stiffchain.mechanics.landing",
    "land_from": "stiffchain.mechanics.landing",
    "load_case": "stiffchain.mechanics.loading",
    "newton": "stiffchain.mechanics.newton",
    "tangent_stiffness": "stiffchain.mechanics.stiffness",
    "tip_stiffness": "stiffchain.mechanics.stiffness",
}

if TYPE_CHECKING:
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
    from stiffchain.mechanics.stiffness import (
        TipStiffness,
        cartesian_stiffness,
        tangent_stiffness,
        tip_stiffness,
    )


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


__getattr__, __dir__ = lazy_names(__name__, _LAZY)


class _Package(types.ModuleType):
    """This package's module class: a function keeps its name over the submodule it lives in.

    ``newton`` is both a submodule and its function; importing the submodule sets it on the
    package, which would hide the function that ``from stiffchain.mechanics import newton``
    has always given.
    """

    def __setattr__(self, name: str, value: object) -> None:
        if isinstance(value, types.ModuleType) and _LAZY.get(name) == value.__name__:
            value = getattr(value, name)
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
