"""Critical-force speed side by side: stiffchain, the plain dense reference and the floor (a script).

For each chain size ``n`` (a pinned-pinned roller chain of equal links, the Chain built inside
the timing), one table row gives

* ``stiffchain``: ``critical_force(Chain(L, k))``, numpy path, and with the compiled kernels
  warm (numba, when installed; a column of dashes otherwise); ``solve``: the compiled
  ``critical_force(chain)`` of a chain built before the timing (the solve alone);
* ``dense``: the plain dense reference, eigenvalues of ``B^-1 A`` from the same arrays
  (``A``, ``B`` built, ``np.linalg.solve``, ``np.linalg.eigvals``), up to ``--dense-max`` links;
* ``ptsv``: one LAPACK tridiagonal solve (``dptsv``, one right-hand side) of size ``n``, the
  floor any O(n) method sits on;

and the ratios.  ``buckling`` (every mode described) is timed for the small chains.  Times
are the best of ``--repeat`` interleaved runs, with BLAS held to one thread (``--threads``
to leave it alone).  Then whole ``stiffchain critical`` processes.

    python benchmarks/speed_table.py [--repeat 7] [--max-links 1000000] [--dense-max 2000]
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import resource
import subprocess
import sys
import time
from collections.abc import Callable

import numpy as np
import scipy.linalg.lapack
from threadpoolctl import threadpool_limits

from stiffchain import Chain, buckling, critical_force
from stiffchain.linalg import compiled

SIZES = (10, 30, 100, 300, 1000, 2000, 10_000, 100_000, 1_000_000)
CLOCKS = {"wall": time.perf_counter, "cpu": time.process_time}
clock = time.perf_counter


def best_time(function: Callable[[], object], repeat: int, budget: float = 2.0) -> float:
    """Best time of one call: runs grouped so that each group lasts about a millisecond or more."""
    start = clock()
    function()
    once = clock() - start
    number = max(1, int(1e-2 / max(once, 1e-7)))  # groups of about 10 ms (the CPU clock's tick)
    best = math.inf
    for _ in range(repeat):
        start = clock()
        for _ in range(number):
            function()
        best = min(best, (clock() - start) / number)
        if clock() - start > budget:
            break
    return best


def dense_reference(lengths: np.ndarray, k: np.ndarray) -> float:
    """The paper's Algorithm 1 as plainly as it can be written: eigenvalues of B^-1 A, P = -1/lambda."""
    n = lengths.size
    s0 = np.cumsum(lengths[::-1])[::-1]
    index = np.arange(n)
    a = np.zeros((n + 1, n + 1))
    a[:n, :n] = -s0[np.maximum.outer(index, index)]
    b = np.zeros((n + 1, n + 1))
    b[:n, :n] = np.diag(k)
    b[:n, n] = s0
    b[n, :n] = s0
    lam = np.linalg.eigvals(np.linalg.solve(b, a)).real
    return float(-1.0 / lam[lam < 0].min())


def ptsv(d: np.ndarray, e: np.ndarray, rhs: np.ndarray) -> object:
    return scipy.linalg.lapack.dptsv(d, e, rhs)


def pinned_chain(n: int) -> tuple[np.ndarray, np.ndarray]:
    k = np.full(n, float(n))
    k[0] = 0.0
    return np.full(n, 1.0 / n), k


def row(n: int, args: argparse.Namespace, has_kernels: bool) -> dict[str, float]:
    lengths, k = pinned_chain(n)
    out: dict[str, float] = {}

    def stiffchain() -> float:
        return critical_force(Chain(lengths, k))

    with _environment(compiled.KERNEL_ENV, "numpy"):
        out["stiffchain"] = best_time(stiffchain, args.repeat)
        force = stiffchain()
    out["error"] = abs(force - math.pi**2 * (1 + 0 * n)) / math.pi**2  # against Euler's column
    if has_kernels and n >= compiled.WARM_MIN_LINKS:
        out["compiled"] = best_time(stiffchain, args.repeat)
        built = Chain(lengths, k)
        out["solve"] = best_time(lambda: critical_force(built), args.repeat)
    if n <= args.dense_max:
        out["dense"] = best_time(lambda: dense_reference(lengths, k), args.repeat)
        out["dense_diff"] = abs(dense_reference(lengths, k) - force) / force
    if n <= 200:
        chain = Chain(lengths, k)
        out["buckling"] = best_time(lambda: buckling(Chain(lengths, k)), args.repeat)
        out["modes"] = chain.n - 1
    d, e, rhs = np.full(n, 2.0), np.full(n - 1, -1.0), np.ones(n)
    out["ptsv"] = best_time(lambda: ptsv(d, e, rhs), args.repeat)
    return out


@contextlib.contextmanager
def _environment(name: str, value: str):  # type: ignore[no-untyped-def]
    old = os.environ.get(name)
    os.environ[name] = value
    try:
        yield
    finally:
        if old is None:
            del os.environ[name]
        else:
            os.environ[name] = old


def milliseconds(seconds: float | None) -> str:
    return "-" if seconds is None else f"{seconds * 1e3:.3f}"


def ratio(a: float | None, b: float | None) -> str:
    return "-" if a is None or b is None else f"{a / b:.2f}"


def process_time(argv: list[str], repeat: int, env: dict[str, str] | None = None) -> float:
    """Best wall time (or, with ``--clock cpu``, user + system CPU time) of a whole process."""
    best = math.inf
    for _ in range(repeat):
        start, used = time.perf_counter(), _children_cpu()
        subprocess.run(argv, capture_output=True, check=True, env={**os.environ, **(env or {})})
        wall, cpu = time.perf_counter() - start, _children_cpu() - used
        best = min(best, cpu if clock is time.process_time else wall)
    return best


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--max-links", type=int, default=1_000_000)
    parser.add_argument("--dense-max", type=int, default=2000)
    parser.add_argument("--threads", action="store_true", help="leave the BLAS threads as they are")
    parser.add_argument("--no-processes", action="store_true", help="skip the whole-process timings")
    parser.add_argument(
        "--clock",
        choices=tuple(CLOCKS),
        default="wall",
        help="wall time, or CPU time of this process (steadier on a shared machine)",
    )
    parser.add_argument("--min-links", type=int, default=0)
    args = parser.parse_args()
    global clock
    clock = CLOCKS[args.clock]
    has_kernels = compiled.warm_up()
    limit = contextlib.nullcontext() if args.threads else threadpool_limits(1, user_api="blas")
    print(
        f"critical force of a pinned-pinned roller chain, Chain built inside the timing; best of "
        f"{args.repeat}, {args.clock} time; BLAS threads: {'as set' if args.threads else 1}; "
        f"compiled kernels: {'numba, warm' if has_kernels else 'not installed'}"
    )
    head = (
        f"{'n':>9} {'stiffchain ms':>13} {'compiled ms':>11} {'dense ms':>9} {'ptsv ms':>8} "
        f"{'/dense':>7} {'/ptsv':>7} {'compiled/ptsv':>13} {'solve ms':>8} {'solve/ptsv':>10} "
        f"{'buckling ms':>11} {'buckl/dense':>11} "
        f"{'|P-dense|/P':>11} {'|P-pi^2|/pi^2':>13}"
    )
    print(head)
    with limit:
        for n in (s for s in SIZES if args.min_links <= s <= args.max_links):
            r = row(n, args, has_kernels)
            print(
                f"{n:>9} {milliseconds(r['stiffchain']):>13} {milliseconds(r.get('compiled')):>11} "
                f"{milliseconds(r.get('dense')):>9} {milliseconds(r['ptsv']):>8} "
                f"{ratio(r['stiffchain'], r.get('dense')):>7} {ratio(r['stiffchain'], r['ptsv']):>7} "
                f"{ratio(r.get('compiled'), r['ptsv']):>13} {milliseconds(r.get('solve')):>8} "
                f"{ratio(r.get('solve'), r['ptsv']):>10} {milliseconds(r.get('buckling')):>11} "
                f"{ratio(r.get('buckling'), r.get('dense')):>11} "
                f"{r.get('dense_diff', math.nan):>11.1e} {r['error']:>13.1e}",
                flush=True,
            )
    if args.no_processes:
        return
    print(f"\nwhole processes (interpreter, import, chain, solve, output), best of 3, {args.clock} time:")
    command = [sys.executable, "-m", "stiffchain", "critical"]
    print(f"  stiffchain critical paper-four-link: {process_time([*command, 'paper-four-link'], 3):.3f} s")
    n = args.max_links
    flags = ["--links", str(n), "--length", repr(1 / n), "--stiffness", repr(float(n))]
    flags += ["--base-stiffness", "0", "--modes", "1", "--json"]
    for setting in ("numpy", "numba") if has_kernels else ("numpy",):
        seconds = process_time([*command, *flags], 3, {compiled.KERNEL_ENV: setting})
        print(f"  stiffchain critical --links {n} --modes 1 --json, {setting} kernels: {seconds:.3f} s")


if __name__ == "__main__":
    main()
