"""BLAS threads around the O(n) kernels: one thread where one is faster, the caller's setting kept.

The critical-force solve of a long chain is a string of passes over the links and small
dense products; OpenBLAS's threads only add start-up and, on a busy machine, oversubscription
(measured: 1.4 to 8 times slower with two threads on a loaded 2-core machine).
:func:`blas_threads` limits the BLAS pools for the duration of a block with threadpoolctl and
restores them on exit, so a user's own limit (or none) is what they find afterwards.  Without
threadpoolctl it does nothing.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

__all__ = ["MIN_SIZE", "blas_threads"]

#: below this many entries a block is left alone: OpenBLAS runs small products on one thread
#: anyway, and inspecting the loaded libraries costs about half a millisecond
MIN_SIZE = 20_000


@contextlib.contextmanager
def blas_threads(limit: int, size: int | None = None) -> Iterator[None]:
    """Run the block with at most ``limit`` BLAS threads; restore the previous pools after it.

    ``size`` (the length of the vectors the block works on) below :data:`MIN_SIZE` leaves the
    pools as they are.
    """
    if size is not None and size < MIN_SIZE:
        yield
        return
    controller = _controller()
    if controller is None:  # pragma: no cover - threadpoolctl is a dependency; stay usable without it
        yield
        return
    with controller.limit(limits=limit, user_api="blas"):
        yield


_controllers: list[Any] = []


def _controller() -> Any:
    """One ``ThreadpoolController`` per process: finding the loaded BLAS libraries takes about
    2 ms, setting a limit on the ones found 20 us.  Libraries loaded after the first call (scipy's
    own OpenBLAS, imported later) are not limited; the solves here use numpy's."""
    if not _controllers:
        try:
            from threadpoolctl import ThreadpoolController
        except ImportError:  # pragma: no cover
            return None
        _controllers.append(ThreadpoolController())
    return _controllers[0]
