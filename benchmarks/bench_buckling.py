"""Benchmark of the linearised buckling solvers (a script that prints figures, not a test).

For the uniform pinned-pinned chain of n equal links (total length 1, EI = 1, so the
exact critical force is (4 k / a) sin^2(pi / 2n), tending to pi^2) it prints the time of
the critical force by the structured method for n = 10 ... 10^6 and its relative error,
and for n <= 1000 (its limit) the time of the paper's dense Algorithm 1 and the ratio of the two.

    python benchmarks/bench_buckling.py [--max-dense 1000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from stiffchain import Chain, buckling
from stiffchain.model.limits import DENSE_MAX_LINKS


def chain(n: int) -> Chain:
    a = 1.0 / n
    return Chain.uniform(n, length=a, stiffness=1.0 / a, base_stiffness=0.0)


def exact(n: int) -> float:
    a = 1.0 / n
    return float(4 / a**2 * np.sin(np.pi / (2 * n)) ** 2)


def best_time(n: int, method: str, repeat: int) -> tuple[float, float]:
    c = chain(n)
    times, force = [], 0.0
    for _ in range(repeat):
        start = time.perf_counter()
        force = buckling(c, modes=1, method=method).critical_force  # type: ignore[arg-type]
        times.append(time.perf_counter() - start)
    return min(times), force


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--max-dense", type=int, default=DENSE_MAX_LINKS)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print(f"{'n':>8} {'structured s':>13} {'rel. error':>11} {'dense s':>10} {'dense/structured':>17}")
    for n in (10, 100, 1000, 2000, 10_000, 100_000, 1_000_000):
        t_s, force = best_time(n, "structured", args.repeat)
        error = abs(force - exact(n)) / exact(n)
        line = f"{n:>8} {t_s:>13.4g} {error:>11.2e}"
        if n <= min(args.max_dense, DENSE_MAX_LINKS):
            t_d, force_d = best_time(n, "dense", 1 if n > 500 else args.repeat)
            line += f" {t_d:>10.4g} {t_d / t_s:>17.0f}"
            assert abs(force_d - exact(n)) / exact(n) < 1e-8
        print(line, flush=True)


if __name__ == "__main__":
    main()
