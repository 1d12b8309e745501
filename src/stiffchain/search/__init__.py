"""Every equilibrium at a tip position and the paths observed through them.

This module gathers the public names of two modules, so ``from stiffchain.search
import ...`` keeps working:

:mod:`stiffchain.search.equilibria`
    :func:`all_equilibria` and :class:`EquilibriumSet`: every equilibrium with the tip
    held at a point (reduced coordinates or multistart), the small dense KKT Newton
    (:func:`equilibrium_near`), the stability index, :func:`strain_energy`;
:mod:`stiffchain.search.paths`
    the paths through them as the tip moves: :func:`global_path` (global minimum),
    :func:`followed_path` (the chain's history, with jumps, :func:`jump_target`),
    :func:`hysteresis` and :class:`Hysteresis`.
"""

from __future__ import annotations

from stiffchain.search.equilibria import EIG_TOL as EIG_TOL
from stiffchain.search.equilibria import NEWTON_TOL as NEWTON_TOL
from stiffchain.search.equilibria import SAME_TOL as SAME_TOL
from stiffchain.search.equilibria import EquilibriumSet, all_equilibria, equilibrium_near, strain_energy
from stiffchain.search.equilibria import FloatArray as FloatArray
from stiffchain.search.equilibria import Method as Method
from stiffchain.search.paths import BRANCHING_DISTANCE as BRANCHING_DISTANCE
from stiffchain.search.paths import JUMP_TOL as JUMP_TOL
from stiffchain.search.paths import TIE_TOL as TIE_TOL
from stiffchain.search.paths import Direction as Direction
from stiffchain.search.paths import Hysteresis, followed_path, global_path, hysteresis, jump_target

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
