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
import functools
import sys
from collections.abc import Callable, Iterator
from typing import Any, ParamSpec, TypeVar

__all__ = ["MIN_SIZE", "blas_threads", "one_blas_thread"]

#: below this many entries a block is left alone: OpenBLAS runs its vector routines (dot, axpy)
#: on one thread up to 10,000 entries anyway, and setting a limit costs about 20 us (2 ms the
#: first time, to find the libraries); a path's vectors have n + 2 entries
MIN_SIZE = 8192

_P = ParamSpec("_P")
_R = TypeVar("_R")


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


def one_blas_thread(function: Callable[_P, _R]) -> Callable[_P, _R]:
    """Decorator: run ``function(chain, ...)`` under ``blas_threads(1, chain.n)``.

    For the path solvers, whose every step is a string of O(n) passes and dot products of
    vectors of about ``n`` entries: with OpenBLAS's threads on a busy 2-core machine a
    10,000-link ``curve`` took 13 to 29 s of CPU against 4.4 s on one thread (measured).
    """

    @functools.wraps(function)
    def wrapper(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        size = getattr(args[0], "n", None) if args else None
        with blas_threads(1, size if isinstance(size, int) else None):
            return function(*args, **kwargs)

    return wrapper


_controllers: list[tuple[int, Any]] = []  # (modules loaded when it was made, the controller)


def _controller() -> Any:
    """A ``ThreadpoolController`` of the BLAS libraries loaded now: finding them takes about
    2 ms, setting a limit on the ones found 20 us, so it is made again only after more modules
    were imported (scipy brings its own OpenBLAS, which a controller made before that import
    would not limit; the path solvers use both numpy's and scipy's LAPACK)."""
    loaded = len(sys.modules)
    if not _controllers or _controllers[0][0] != loaded:
        try:
            from threadpoolctl import ThreadpoolController
        except ImportError:  # pragma: no cover
            return None
        _controllers[:] = [(len(sys.modules), ThreadpoolController())]
    return _controllers[0][1]
