"""Search: every equilibrium at a tip position and the paths observed through them.

===============================  ==========================================================
:func:`all_equilibria`           every equilibrium with the tip held at a point (reduced
                                 coordinates or multistart), an :class:`EquilibriumSet`
:func:`equilibrium_near`         the equilibrium Newton reaches from a given shape
:func:`global_path`              the global energy minimum along the shortening (with jumps)
:func:`followed_path`            the chain's history along the shortening, with its jumps
:func:`hysteresis`               a loading/unloading cycle, a :class:`Hysteresis`
:func:`jump_target`              the stable state a chain lands on past a fold
:func:`energy_map` ...           energy landscapes and their critical points
                                 (:mod:`stiffchain.search.energy_map`)
===============================  ==========================================================

Every solve goes through the mechanics core; :mod:`stiffchain.search.reference` holds the
dense relative-angle Newton and stability that the tests compare the core with.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable

from numpy.typing import ArrayLike

from stiffchain.model.chain import Chain
from stiffchain.search.equilibria import EquilibriumSet, all_equilibria, equilibrium_near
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
]


def __getattr__(name: str) -> Callable[[Chain, ArrayLike], float]:
    """``strain_energy`` moved to :meth:`stiffchain.Chain.strain_energy` (deprecated here)."""
    if name == "strain_energy":
        warnings.warn(
            "stiffchain.search.strain_energy(chain, q) is deprecated; use chain.strain_energy(q)",
            DeprecationWarning,
            stacklevel=2,
        )
        return _strain_energy
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _strain_energy(chain: Chain, q: ArrayLike) -> float:
    return chain.strain_energy(q)
