"""Running a study in chunks: serially, on any ``concurrent.futures``-style executor, or on Dask.

Every sweep of :mod:`stiffchain.studies` cuts its work into a fixed list of chunks
(:func:`chunk_layout`) and hands them to :func:`run_chunks`.  The executor is any object with
the ``submit`` method of :class:`concurrent.futures.Executor` (a ``ProcessPoolExecutor``, a
``distributed.Client`` or its ``get_executor()``); only ``submit`` and the futures' ``result``
are used, so results come back in chunk order whatever finishes first.  Without an executor
the chunks run one after the other in this process.

Inside a worker each chunk runs with one BLAS thread (``threadpoolctl`` when installed): the
parallelism is over chunks, and a multi-threaded BLAS in every worker would oversubscribe the
cores.  :func:`dask_executor` starts a local Dask cluster of worker processes, or joins an
existing scheduler, as a context manager.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Iterator, Sequence
from typing import Any, Protocol, TypeVar

from stiffchain.errors import InputError

__all__ = ["SCHEDULER_TIMEOUT", "Executor", "chunk_layout", "dask_executor", "run_chunks"]

T = TypeVar("T")
R = TypeVar("R")
SCHEDULER_TIMEOUT = 3.0  # seconds to wait for a scheduler before calling it unreachable


class Executor(Protocol):
    """What a study needs of an executor: ``submit(function, *args)`` returning a future."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Any:
        """Schedule ``fn(*args, **kwargs)``; the returned object has ``result()``."""
        ...


def chunk_layout(total: int, per_chunk: int) -> list[slice]:
    """Cut ``range(total)`` into consecutive slices of ``per_chunk`` items (the last may be shorter).

    The layout depends on the two numbers only, never on the executor, so that a study that
    draws its random numbers per chunk gives the same results on any number of workers.

    >>> chunk_layout(10, 4)
    [slice(0, 4, None), slice(4, 8, None), slice(8, 10, None)]
    """
    for name, value, low in (("total", total, 0), ("per_chunk", per_chunk, 1)):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise InputError(name, value, f"must be a whole number >= {low}")
    return [slice(start, min(start + per_chunk, total)) for start in range(0, total, per_chunk)]


class _SingleThreaded:
    """``function`` run with one BLAS thread (picklable, so it travels to worker processes)."""

    def __init__(self, function: Callable[[Any], Any]) -> None:
        self.function = function

    def __call__(self, chunk: Any) -> Any:
        try:
            from threadpoolctl import threadpool_limits
        except ImportError:  # pragma: no cover - the [dask] extra installs it
            return self.function(chunk)
        with threadpool_limits(limits=1, user_api="blas"):
            return self.function(chunk)


def run_chunks(
    function: Callable[[T], R],
    chunks: Sequence[T],
    executor: Executor | None = None,
    progress: bool = False,
) -> list[R]:
    """``[function(chunk) for chunk in chunks]``, on ``executor`` when one is given.

    Parameters
    ----------
    function
        Called once per chunk; with an executor it must be picklable (a module-level function
        or a callable object).
    chunks
        The work, in order; the results come back in the same order.
    executor
        Anything with ``submit`` (see :class:`Executor`); ``None`` runs serially here.
    progress
        Show a progress bar on stderr (only when stderr is a terminal and ``tqdm`` is installed).
    """
    if executor is not None and not callable(getattr(executor, "submit", None)):
        raise InputError("executor", executor, "must have a submit method (a concurrent.futures.Executor)")
    bar = _progress_bar(len(chunks)) if progress else None
    results: list[R] = []
    try:
        if executor is None:
            for chunk in chunks:
                results.append(function(chunk))
                if bar is not None:
                    bar.update(1)
        else:
            wrapped = _SingleThreaded(function)
            futures = [executor.submit(wrapped, chunk) for chunk in chunks]
            for future in futures:
                results.append(future.result())
                if bar is not None:
                    bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return results


def _progress_bar(total: int) -> Any:
    """A tqdm bar on stderr, or None when stderr is not a terminal or tqdm is missing."""
    if not (hasattr(sys.stderr, "isatty") and sys.stderr.isatty()):
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - optional
        return None
    return tqdm(total=total, file=sys.stderr, unit="chunk", leave=False)


@contextlib.contextmanager
def dask_executor(workers: int | None = None, scheduler: str | None = None) -> Iterator[Any]:
    """A Dask ``Client`` on a new local cluster of ``workers`` processes, or on ``scheduler``.

    The client has ``submit`` and ``map`` (``concurrent.futures`` style), so it serves as the
    ``executor=`` of every study.  A local cluster runs one thread per worker process; it and
    the client are closed when the ``with`` block ends.  An address where no scheduler answers
    within :data:`SCHEDULER_TIMEOUT` seconds raises :class:`~stiffchain.errors.InputError`.

    Examples
    --------
    >>> with dask_executor(workers=2) as executor:  # doctest: +SKIP
    ...     result = monte_carlo(chain, stiffness_tolerance=0.05, samples=10**6, executor=executor)
    """
    if (workers is None) == (scheduler is None):
        raise InputError("workers", workers, "give either workers (a local cluster) or scheduler, not both")
    try:
        import distributed
    except ImportError as exc:
        raise InputError(
            "workers" if scheduler is None else "scheduler",
            workers if scheduler is None else scheduler,
            "needs Dask: pip install 'stiffchain[dask]'",
        ) from exc
    if scheduler is None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise InputError("workers", workers, "must be a whole number >= 1")
        with (
            distributed.LocalCluster(  # type: ignore[no-untyped-call]
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=50,  # logging.CRITICAL: no worker chatter on the user's stderr
            ) as cluster,
            distributed.Client(cluster) as client,  # type: ignore[no-untyped-call]
        ):
            yield client
        return
    if not isinstance(scheduler, str) or not scheduler.strip():
        raise InputError("scheduler", scheduler, "must be an address such as tcp://10.0.0.5:8786")
    try:
        client = distributed.Client(scheduler, timeout=SCHEDULER_TIMEOUT)  # type: ignore[no-untyped-call]
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError(
            "scheduler", scheduler, f"no Dask scheduler answered there within {SCHEDULER_TIMEOUT:g} s"
        ) from exc
    with client:
        yield client
