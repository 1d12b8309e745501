"""Benchmark: a 100-step roller path of a long chain on the numpy path and on the compiled one.

The path of :mod:`benchmarks.bench_path` (a pinned-pinned chain of ``n`` equal links,
``EI = 1``, total length 1, followed from its first bifurcation along the stable buckled
branch to ``dx = 0.5`` in 100 steps that land on ``dx = 0.005 i``), traced twice in this one
process: with ``STIFFCHAIN_KERNELS=numpy`` (the numpy path, the reference) and with the
compiled kernels (:mod:`stiffchain.continuation.fast`; numba's import and cache loading are
timed apart, once).  Prints, per ``n``: the wall and CPU time of the path (the trace from
the bifurcation, what ``advance`` does) and of the whole ``buckled_branches`` call, the
steps and Newton iterations, the largest reported residual, the end force against Euler's
elastica, and the largest difference between the two paths (joint angles, force, smallest
eigenvalue).  Then the whole ``stiffchain curve`` process for one ``n`` (imports, numba's
cache, the curve and its JSON), both ways.

CPU time is printed beside wall time because a shared machine's wall time says as much
about the neighbours as about the code.  One BLAS thread (unless the environment says
otherwise).

Run: ``python benchmarks/path_speed.py [n ...]`` (default 10^4 and 10^5; ``--no-cli`` skips
the process timing).
"""

from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402
from scipy.optimize import brentq  # noqa: E402
from scipy.special import ellipe, ellipk  # noqa: E402

import stiffchain.continuation.branching as branching  # noqa: E402
from stiffchain.continuation import buckled_branches, kernels  # noqa: E402
from stiffchain.model.chain import Chain  # noqa: E402
from stiffchain.results import Branch  # noqa: E402

SIZES = (10_000, 100_000)
SHORTENING = 0.5
STEPS = 100
CLI_LINKS = 10_000  # the most stiffchain curve serves


def elastica_force(shortening: float) -> float:
    """Euler's elastica, pinned-pinned, ``EI = l = 1``: ``P`` at relative end shortening."""
    m = brentq(lambda m: 2.0 * (1.0 - ellipe(m) / ellipk(m)) - shortening, 1e-15, 1.0 - 1e-15)
    return float(4.0 * ellipk(m) ** 2)


class _Timed:
    """Wraps ``branching.advance`` (the path from the switched start) to time it."""

    def __init__(self, inner: Callable[..., Any]) -> None:
        self.inner = inner
        self.wall = 0.0
        self.cpu = 0.0

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        w, c = time.perf_counter(), time.process_time()
        try:
            return self.inner(*args, **kwargs)
        finally:
            self.wall += time.perf_counter() - w
            self.cpu += time.process_time() - c


def run(n: int, mode: str) -> tuple[Branch, float, float, float, float]:
    """The path on ``mode`` ("numpy" or "numba"): branch, path wall/CPU, call wall/CPU."""
    os.environ[kernels.KERNEL_ENV] = mode
    chain = Chain.uniform(n, length=1.0 / n, stiffness=float(n), base_stiffness=0.0)
    targets = np.linspace(0.0, SHORTENING, STEPS + 1)[1:]
    timed = _Timed(getattr(branching, "advance"))  # noqa: B009 (a name branching imports)
    setattr(branching, "advance", timed)  # noqa: B010
    try:
        w, c = time.perf_counter(), time.process_time()
        branch = buckled_branches(
            chain, modes=1, dx_max=SHORTENING, steps=STEPS, targets=targets, signs=(1,)
        )[0]
        wall, cpu = time.perf_counter() - w, time.process_time() - c
    finally:
        setattr(branching, "advance", timed.inner)  # noqa: B010
    return branch, timed.wall, timed.cpu, wall, cpu


def difference(a: Branch, b: Branch) -> tuple[float, float, float]:
    """Largest differences of joint angles, force (relative) and smallest eigenvalue (relative)."""
    if len(a.points) != len(b.points):
        return np.inf, np.inf, np.inf
    angles = max(
        float(np.max(np.abs(p.joint_angles - q.joint_angles)))
        for p, q in zip(a.points, b.points, strict=True)
    )
    force = max(abs(p.fx - q.fx) / max(1.0, abs(p.fx)) for p, q in zip(a.points, b.points, strict=True))
    mu = max(
        abs(p.min_eigenvalue - q.min_eigenvalue) / max(1e-300, abs(p.min_eigenvalue))
        for p, q in zip(a.points, b.points, strict=True)
    )
    return angles, force, mu


def cli_process(mode: str, n: int) -> tuple[float, float]:
    """Wall and CPU time of one whole ``stiffchain curve`` process (children's CPU) on ``mode``."""
    env = dict(os.environ, **{kernels.KERNEL_ENV: mode})
    if mode == "numba":
        env.pop(kernels.KERNEL_ENV)  # the default: the compiled path from kernels.MIN_LINKS links
    entry = "import sys; from stiffchain.cli import main; sys.exit(main())"
    chain = [
        "--links",
        str(n),
        "--length",
        str(1.0 / n),
        "--stiffness",
        str(float(n)),
        "--base-stiffness",
        "0",
    ]
    command = [
        sys.executable,
        "-c",
        entry,
        "curve",
        *chain,
        "--dx-max",
        str(SHORTENING),
        "--points",
        "101",
        "--json",
    ]
    before = os.times()
    w = time.perf_counter()
    subprocess.run(command, env=env, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - w
    after = os.times()
    return wall, (after.children_user - before.children_user) + (
        after.children_system - before.children_system
    )


def main(argv: list[str]) -> int:
    cli = "--no-cli" not in argv
    sizes = tuple(int(float(a)) for a in argv if not a.startswith("--")) or SIZES
    w, c = time.perf_counter(), time.process_time()
    compiled = kernels.load()
    load_wall, load_cpu = time.perf_counter() - w, time.process_time() - c
    if compiled is None:
        print("numba is not installed (pip install 'stiffchain[fast]'): only the numpy path can run")
        return 1
    print(f"numba import and kernel cache: {load_wall:.2f} s wall, {load_cpu:.2f} s CPU (once per process)")
    print(f"post-buckling path to dx = {SHORTENING} L in {STEPS} steps (pinned-pinned, EI = 1, L = 1)")
    print(
        f"{'n':>8} {'path':>6} {'path wall':>10} {'path CPU':>9} {'call wall':>10} {'call CPU':>9} "
        f"{'steps':>6} {'Newton':>7} {'residual':>9} {'|P/P_el-1|':>11}"
    )
    end_force = elastica_force(SHORTENING)
    for n in sizes:
        out = {}
        for mode in ("numpy", "numba"):
            branch, pw, pc, cw, cc = run(n, mode)
            out[mode] = (branch, pc)
            error = abs(-branch.points[-1].fx - end_force) / end_force
            print(
                f"{n:>8} {mode:>6} {pw:>10.3f} {pc:>9.3f} {cw:>10.3f} {cc:>9.3f} {branch.steps:>6} "
                f"{branch.newton_iterations:>7} {branch.max_residual:>9.1e} {error:>11.2e}  {branch.message}"
            )
        da, df, dm = difference(out["numpy"][0], out["numba"][0])
        print(
            f"{'':>8} compiled/numpy: path CPU {out['numba'][1] / out['numpy'][1]:.3f} "
            f"({out['numpy'][1] / out['numba'][1]:.1f} times faster); the two paths differ by "
            f"{da:.1e} rad, {df:.1e} (force), {dm:.1e} (smallest eigenvalue, relative)"
        )
    if cli:
        print(f"whole process: stiffchain curve --links {CLI_LINKS} ... --points 101 --json")
        for mode in ("numpy", "numba"):
            wall, cpu = cli_process(mode, CLI_LINKS)
            print(f"{'':>8} {mode:>6}: {wall:.2f} s wall, {cpu:.2f} s CPU")
    os.environ.pop(kernels.KERNEL_ENV, None)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
