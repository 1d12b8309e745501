"""Benchmark: the post-buckling path of a pinned-pinned Hencky chain to 50 % end shortening.

A chain of ``n`` equal links (total length 1, ``k = n``, so ``EI = k a = 1``), pinned
base and tip on a roller, is followed from its first bifurcation along the stable
buckled branch to ``dx = 0.5`` in 100 steps (each step lands exactly on the next
``dx = 0.005 i``), with the stability index, smallest reduced eigenvalue and tangent
stiffness at every point and events detected.  Prints the time, the number of Newton
iterations, the largest scaled KKT residual over the points, and the error of the end
force against Euler's elastica (elliptic integrals).

Times are the best of five runs for n <= 4000 (the first run of a process pays for
imports and caches), one run above.  For scale: a comparable OpenSeesPy model
(corotational beams, displacement control) was reported to take about 2.75 s at
n = 400 on this machine, with force errors near 3e-4.

The BLAS thread pool is limited to one thread (unless the environment says otherwise):
the work is O(n) vector operations, for which a second thread costs more than it gives
on this 2-core machine.

Run: ``python benchmarks/bench_path.py [n ...]``.
"""

from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from scipy.optimize import brentq  # noqa: E402
from scipy.special import ellipe, ellipk  # noqa: E402

from stiffchain.continuation import buckled_branches  # noqa: E402
from stiffchain.model.chain import Chain  # noqa: E402

SIZES = (4, 40, 400, 4000, 100_000)
SHORTENING = 0.5
STEPS = 100


def elastica_force(shortening: float) -> float:
    """Euler's elastica, pinned-pinned, ``EI = l = 1``: ``P`` at relative end shortening."""
    m = brentq(lambda m: 2.0 * (1.0 - ellipe(m) / ellipk(m)) - shortening, 1e-15, 1.0 - 1e-15)
    return float(4.0 * ellipk(m) ** 2)


OPENSEES_SECONDS_400 = 2.75
OPENSEES_ERROR_400 = 3e-4


def run(n: int, repeats: int = 1) -> tuple[float, int, int, float, float, str]:
    chain = Chain.uniform(n, length=1.0 / n, stiffness=float(n), base_stiffness=0.0)
    targets = np.linspace(0.0, SHORTENING, STEPS + 1)[1:]
    elapsed = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        branch = buckled_branches(
            chain, modes=1, dx_max=SHORTENING, steps=STEPS, targets=targets, signs=(1,)
        )[0]
        elapsed = min(elapsed, time.perf_counter() - start)
    end = branch.points[-1]
    error = abs(-end.fx - elastica_force(SHORTENING)) / elastica_force(SHORTENING)
    return elapsed, branch.steps, branch.newton_iterations, branch.max_residual, error, branch.message


def main(argv: list[str]) -> int:
    sizes = tuple(int(float(a)) for a in argv) or SIZES
    print(f"post-buckling path to dx = {SHORTENING} L in {STEPS} steps (pinned-pinned, EI = 1, L = 1)")
    print(
        f"{'n':>8} {'time (s)':>10} {'steps':>6} {'Newton':>7} {'max residual':>13} "
        f"{'|P/P_elastica - 1|':>19}  status"
    )
    for n in sizes:
        elapsed, steps, newton, residual, error, message = run(n, 5 if n <= 4000 else 1)
        print(f"{n:>8} {elapsed:>10.4f} {steps:>6} {newton:>7} {residual:>13.2e} {error:>19.3e}  {message}")
        if n == 400:
            print(
                f"{'':>8} vs OpenSeesPy at n = 400: {OPENSEES_SECONDS_400 / elapsed:.0f} times faster; "
                f"force error {error:.1e} against the elastica vs {OPENSEES_ERROR_400:.0e}"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
