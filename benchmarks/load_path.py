"""Benchmark: the load-controlled path of a straight cantilever to twice its buckling load.

A free cantilever of ``n`` equal links (total length 1, ``k = n`` so ``EI = k a = 1``, clamp
spring ``2k``) under a dead axial tip force ``P_cr`` (its critical force) is loaded by
:func:`stiffchain.continuation.loaded.load_path` from ``lam = 0`` to ``lam = 2`` in 100
nominal steps: the straight path, the bifurcation at ``lam = 1`` (located and switched to
the stable buckled branch with no guess), then the buckled branch to ``lam = 2``; every
point classified and carrying its loaded tip stiffness.  Prints the time, the time per
accepted step, the Newton iterations, the error of the located bifurcation against
``critical_force``, and the tip at ``2 P_cr`` against the elastica's (elliptic integrals:
``P / P_cr = (2 K(p) / pi)^2``, ``y / L = 2 p / K``, ``x / L = 2 E / K - 1``), which the
chain (``2k`` clamp) approaches at ``O(1/n^2)``.  Target: under 2 s for ``n = 10^4``.

The BLAS thread pool is limited to one thread (unless the environment says otherwise):
the work is O(n) vector operations, for which a second thread costs more than it gives on
this 2-core machine.  Times are the best of three runs for ``n <= 1000``, one run above.

Run: ``python benchmarks/load_path.py [n ...]`` (default 1000 and 10000).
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

from stiffchain.continuation.loaded import load_path  # noqa: E402
from stiffchain.critical.modes import critical_force  # noqa: E402
from stiffchain.mechanics.loading import LoadCase  # noqa: E402
from stiffchain.model.chain import Chain  # noqa: E402

STEPS = 100
LOAD_MAX = 2.0


def elastica_tip(load_ratio: float) -> tuple[float, float]:
    """Tip ``(x, y) / L`` of the inextensible cantilever elastica at ``P / P_cr = load_ratio``."""
    m = brentq(lambda m: (2.0 * ellipk(m) / np.pi) ** 2 - load_ratio, 1e-12, 1.0 - 1e-12)
    k, e = ellipk(m), ellipe(m)
    return float(2.0 * e / k - 1.0), float(2.0 * np.sqrt(m) / k)


def run(n: int) -> None:
    chain = Chain.uniform(n, length=1.0 / n, stiffness=float(n), base_stiffness=2.0 * n, tip="free")
    p_cr = critical_force(chain)
    case = LoadCase("free", force=(-p_cr, 0.0))
    start = time.perf_counter()
    path = load_path(chain, case, load_max=LOAD_MAX, steps=STEPS)
    best = time.perf_counter() - start
    for _ in range(2 if n <= 1000 else 0):
        start = time.perf_counter()
        load_path(chain, case, load_max=LOAD_MAX, steps=STEPS)
        best = min(best, time.perf_counter() - start)
    end = path.points[-1]
    kinds = ", ".join(e.kind for e in path.events) or "none"
    print(
        f"n={n:6d}  time {best:7.3f} s  ({1e3 * best / max(path.steps, 1):6.2f} ms per step, "
        f"{path.steps} steps, {path.newton_iterations} Newton iterations)  status {int(path.status)}"
    )
    print(
        f"          events: {kinds}; bifurcation at lam = {path.critical_load_factor:.12f} "
        f"(error {path.critical_load_factor - 1.0:+.2e} against critical_force)"
    )
    x, y = elastica_tip(LOAD_MAX)
    error = float(np.hypot(end.tip[0] - x, end.tip[1] - y))
    every = all(p.stiffness is not None for p in path.points)
    print(
        f"          end: lam = {end.load_factor:g}, stable {end.stable}, tip = ({end.tip[0]:.7f}, "
        f"{end.tip[1]:.7f}), elastica ({x:.7f}, {y:.7f}), error {error:.1e}"
    )
    print(f"          residual {end.residual:.1e}, stiffness at every point: {every}")


def main(argv: list[str]) -> None:
    sizes = [int(a) for a in argv] or [1000, 10000]
    for n in sizes:
        run(n)


if __name__ == "__main__":
    main(sys.argv[1:])
