"""Which tip positions a chain can be held at: the reach of rigid links and the pinned base.

Shared by the path follower, the equilibrium search and the ``curve`` command, so that
all of them refuse the same positions with the same words.
"""

from __future__ import annotations

import numpy as np

from stiffchain.errors import InputError
from stiffchain.model.chain import Chain
from stiffchain.model.kinematics import unloaded_tip

__all__ = ["at_pinned_base", "check_shortening", "pinned_base_shortening"]


def pinned_base_shortening(chain: Chain) -> float | None:
    """The shortening that puts the tip on a pinned base (``x0``), or None.

    With a pinned base (``k_1 = 0``) and the roller line through the base (``y0 = 0``),
    the tip at the base closes the chain into a loop that turns freely about the base:
    the equilibria at that ``dx`` form a continuum (a rigid rotation), not a point.
    """
    x0, y0 = unloaded_tip(chain)
    if chain.joint_stiffness[0] == 0.0 and abs(float(y0)) <= 1e-12 * chain.total_length:
        return float(x0)
    return None


def check_shortening(chain: Chain, dx: float, name: str) -> None:
    """Raise :class:`InputError` naming ``name`` unless the tip can be held at shortening ``dx``.

    Refused: beyond the reach of the rigid links, lengthening a straight chain, the edge
    of the reach (fully stretched: an infinite force; only for tips further from the base
    than at rest, so ``dx = 0`` always passes) and the tip on a pinned base.
    """
    x0, y0 = unloaded_tip(chain)
    x = x0 - dx
    reach = float(np.hypot(x, y0))
    if reach > chain.total_length * (1 + 1e-12):
        raise InputError(
            name,
            dx,
            f"puts the tip at x={x:.6g}, beyond the reach {chain.total_length:g} "
            "of the chain (links are rigid)",
        )
    if chain.is_straight and dx < 0:
        raise InputError(name, dx, "a straight chain of rigid links cannot lengthen")
    # only a state stretched beyond the unloaded one can sit at the edge: the unloaded tip
    # of a nearly straight chain is at full stretch in floating point, and still valid
    if chain.total_length - reach <= _edge(chain) and reach > float(np.hypot(x0, y0)):
        raise InputError(
            name,
            dx,
            f"puts the tip at x={x:.6g}, the edge of the reach "
            f"{chain.total_length:g}: the chain would be fully stretched, which takes an "
            "infinite force",
        )
    x_base = pinned_base_shortening(chain)
    if x_base is not None and abs(dx - x_base) <= 1e-9 * chain.total_length:
        raise InputError(
            name,
            dx,
            "puts the tip on the pinned base (x = 0): the closed chain turns freely "
            "about the base there, so the equilibrium is not unique",
        )


def _edge(chain: Chain) -> float:
    """How close to full stretch counts as the edge of the reach (a length).

    A bent chain: ``1e-9`` of its own slack at rest (``L - |p0|``), so that a chain whose
    whole tension stroke is tiny (a short bent link) keeps its finite tension states, but
    no closer than rounding of the total length.  A straight chain: ``1e-9 L``.
    """
    x0, y0 = unloaded_tip(chain)
    total = chain.total_length
    slack = total - float(np.hypot(x0, y0))
    if chain.is_straight or slack <= 0.0:
        return 1e-9 * total
    return max(1e-9 * slack, 64.0 * float(np.finfo(float).eps) * total)


def at_pinned_base(chain: Chain, dx: float) -> bool:
    """Whether shortening ``dx`` puts the tip on a pinned base (to 1e-6 of the length)."""
    x_base = pinned_base_shortening(chain)
    return x_base is not None and abs(dx - x_base) <= 1e-6 * chain.total_length
