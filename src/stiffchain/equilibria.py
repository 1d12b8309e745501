"""Every equilibrium at a tip position and the paths observed through them.

This module gathers the public names of two modules, so ``from stiffchain.equilibria
import ...`` keeps working:

:mod:`stiffchain.equilibrium_search`
    :func:`all_equilibria` and :class:`EquilibriumSet`: every equilibrium with the tip
    held at a point (reduced coordinates or multistart), the small dense KKT Newton
    (:func:`equilibrium_near`), the stability index, :func:`strain_energy`;
:mod:`stiffchain.observed`
    the paths through them as the tip moves: :func:`global_path` (global minimum),
    :func:`followed_path` (the chain's history, with jumps, :func:`jump_target`),
    :func:`hysteresis` and :class:`Hysteresis`.
"""

from __future__ import annotations

from .equilibrium_search import EIG_TOL as EIG_TOL
from .equilibrium_search import NEWTON_TOL as NEWTON_TOL
from .equilibrium_search import SAME_TOL as SAME_TOL
from .equilibrium_search import EquilibriumSet, all_equilibria, equilibrium_near, strain_energy
from .equilibrium_search import FloatArray as FloatArray
from .equilibrium_search import Method as Method
from .observed import BRANCHING_DISTANCE as BRANCHING_DISTANCE
from .observed import JUMP_TOL as JUMP_TOL
from .observed import TIE_TOL as TIE_TOL
from .observed import Direction as Direction
from .observed import Hysteresis, followed_path, global_path, hysteresis, jump_target

__all__ = [
    "EquilibriumSet",
    "Hysteresis",
    "all_equilibria",
    "equilibrium_near",
    "followed_path",
    "global_path",
    "hysteresis",
    "jump_target",
    "strain_energy",
]
