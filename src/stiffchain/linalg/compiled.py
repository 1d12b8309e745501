"""Compiled O(n) kernels of the critical-force solve (numba, optional): one loop per pass.

At a million links the flexibility product, the Lanczos recurrence and the description of a
mode are a few sums over the links each; as numpy expressions every sum becomes several
passes and temporaries (``np.cumsum`` alone runs at about 4 ns an entry).  These loops do
each pass once:

* ``flexibility_product`` is :meth:`~stiffchain.linalg.flexibility.FlexibilityOperator.matvec`
  for one vector, and also returns ``z . (H z)``;
* ``lanczos_iteration`` is one step of the Lanczos recurrence on that operator: the product,
  ``alpha``, the next vector, its norm and its constraint product, in three passes over the
  links; ``lanczos_start`` writes the first vector and ``ritz_check`` normalises the Ritz
  vector and computes its residual in three passes;
* ``operator_arrays`` rescales a chain's arrays and builds the operator's in two passes;
* ``mode_sums`` normalises a mode and gives the sums :func:`stiffchain.critical.modes.buckling`
  reports for it, with the lateral deflection; ``half_wave_runs`` reads its shape from that.

numba is imported on first use (:func:`load`), with an on-disk cache so that a later process
loads the machine code instead of compiling it.  Without numba, for chains too short to repay
numba's start-up (:data:`MIN_LINKS`, :data:`WARM_MIN_LINKS`), or with
``STIFFCHAIN_KERNELS=numpy`` in the environment, :func:`load` returns None and the callers keep
their numpy path, which stays the tested reference.  numba is optional (the ``fast`` extra).
"""

from __future__ import annotations

import os
from typing import Any

__all__ = ["KERNELS", "KERNEL_ENV", "MIN_LINKS", "WARM_MIN_LINKS", "enabled", "load", "warm_up"]

KERNEL_ENV = "STIFFCHAIN_KERNELS"  # "numpy" turns the compiled kernels off, "numba" always on
#: a process that has not loaded the kernels yet uses them from this many links on: importing
#: numba and starting its compiler costs about 0.7 s of CPU once (the cache spares the
#: compilation itself), and ``stiffchain critical --modes 1`` saves about 0.35 s of CPU per
#: million links, so below this the whole process is faster on the numpy path (measured: CPU
#: 0.69 / 1.40 s numpy / numba at 1e6 links, 1.70 / 2.32 s at 3e6, 3.16 / 2.74 s at 6e6)
MIN_LINKS = 5_000_000
#: once loaded (by a long chain, :func:`warm_up` or ``STIFFCHAIN_KERNELS=numba``) the kernels
#: serve chains from this many links on; below it the numpy path is as fast
WARM_MIN_LINKS = 20_000

#: the kernels of :mod:`stiffchain.linalg.numba_kernels` that callers use
KERNELS = (
    "flexibility_product",
    "lanczos_iteration",
    "lanczos_start",
    "ritz_check",
    "operator_arrays",
    "passive_joint",
    "mode_sums",
    "half_wave_runs",
    "suffix_sums",
)

_compiled: dict[str, Any] = {}
_tried = False


def enabled() -> bool:
    """True unless the environment asks for the numpy path (``STIFFCHAIN_KERNELS=numpy``)."""
    return _setting() != "numpy"


_parsed: tuple[str, str] = ("", "")  # the last value of the variable read and its meaning


def _setting() -> str:
    """The variable's value, normalised; parsed again only when it changes (tests set it)."""
    global _parsed
    raw = os.environ.get(KERNEL_ENV, "")
    if raw != _parsed[0]:
        _parsed = (raw, raw.strip().lower())
    return _parsed[1]


def load(size: int | None = None) -> dict[str, Any] | None:
    """The compiled kernels by name for vectors of ``size`` entries, or None for the numpy path.

    None when numba is missing or turned off, and for sizes where the kernels do not pay:
    below :data:`WARM_MIN_LINKS` always, below :data:`MIN_LINKS` until they are loaded (unless
    ``STIFFCHAIN_KERNELS=numba``).  ``size=None`` loads them regardless.
    """
    global _tried
    if size is not None and size < WARM_MIN_LINKS:  # whatever the setting: no look at the environment
        return None
    setting = _setting()
    if setting == "numpy":
        return None
    if size is not None and not _compiled and size < (WARM_MIN_LINKS if setting == "numba" else MIN_LINKS):
        return None
    if _compiled:
        return _compiled
    if _tried:
        return None
    _tried = True
    try:
        from stiffchain.linalg import numba_kernels
    except ImportError:  # numba is not installed
        return None
    _compiled.update({name: getattr(numba_kernels, name) for name in KERNELS})
    return _compiled


def warm_up() -> bool:
    """Load the kernels now (a process about to solve many long chains); False without numba.

    The first call of each kernel in a process loads its machine code from numba's cache (or
    compiles it, the first time ever); this runs them once on a tiny chain so later solves
    do not pay that.
    """
    kernels = load()
    if kernels is None:
        return False
    import numpy as np

    z, out, empty = np.ones(4), np.empty(4), np.empty(0)
    kernels["flexibility_product"](z, z, z, empty, -1, empty, out)
    for roller, k in ((False, z), (True, z), (True, np.array([0.0, 1.0, 1.0, 1.0]))):
        passive = int(kernels["passive_joint"](k)) if roller else -1
        dim = 3 if passive >= 0 else 4
        lengths, scale, weights, normal, guess = (
            np.empty(4),
            np.empty(dim),
            np.empty(dim),
            np.empty(4),
            np.empty(dim),
        )
        weights, normal = weights[: dim if passive >= 0 else 0], normal[: 4 if roller and passive < 0 else 0]
        kernels["operator_arrays"](z, k, 2.0, 2.0, roller, passive, lengths, scale, weights, normal, guess)
        row, w = np.full(dim, 0.7), np.empty(dim)
        norm, carry = kernels["lanczos_start"](row, guess, scale, normal, passive, weights)
        kernels["lanczos_iteration"](
            row, norm, carry, row, norm, 0.0, lengths, scale, normal, passive, weights, w, out[:dim]
        )
        kernels["ritz_check"](row, carry, 1.0, lengths, scale, normal, passive, weights, w)
    kernels["mode_sums"](z.copy(), z, z, 1.0, True, z, np.empty(4))
    kernels["half_wave_runs"](z, 1e-9)
    kernels["suffix_sums"](z)
    return True
