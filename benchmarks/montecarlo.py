"""Benchmarks of issue 10: batched critical forces, Monte Carlo serially and on a Dask LocalCluster.

Run ``python benchmarks/montecarlo.py`` (``--quick`` for smaller sizes).  Prints:

1. ten-link chains per second: a Python loop over ``buckling`` against ``batch_critical_forces``
   (roller and free tips), and the stacked ``numpy.linalg.eigvalsh`` alone as the floor;
2. the whole ``stiffchain montecarlo paper-four-link --samples 100000`` process, wall and CPU
   time (target: under 2 s);
3. 10^6 samples on a local Dask cluster of 2 worker processes against 1 (target speed-up 1.6x
   on 2 cores), the cluster started before the clock runs.

Wall times on a shared machine move with its load: the CPU times and the load average are
printed beside them.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time

import numpy as np

from stiffchain.critical import buckling
from stiffchain.critical.batch import batch_critical_forces
from stiffchain.model import Chain
from stiffchain.model.files import load_model
from stiffchain.studies import dask_executor, monte_carlo


def chains_per_second(batch: int, loop: int) -> None:
    rng = np.random.default_rng(0)
    lengths = rng.uniform(0.9, 1.1, (batch, 10))
    stiffness = rng.uniform(0.9, 1.1, (batch, 10))
    start = time.perf_counter()
    for row in range(loop):
        buckling(Chain(lengths[row], stiffness[row]), modes=1)
    looped = loop / (time.perf_counter() - start)
    print(f"  loop over buckling (roller)     {looped:12,.0f} chains/s  ({loop} chains)")
    for tip in ("roller", "free"):
        batch_critical_forces(lengths[:1000], stiffness[:1000], tip=tip)  # warm up
        wall, cpu = time.perf_counter(), time.process_time()
        forces, status = batch_critical_forces(lengths, stiffness, tip=tip)
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        flagged = int(np.count_nonzero(status))
        print(
            f"  batch_critical_forces ({tip:6})  {batch / wall:12,.0f} chains/s  (CPU {batch / cpu:,.0f}/s; "
            f"{batch} chains, {flagged} flagged) = {batch / wall / looped:.0f}x the loop"
        )
    stack = np.ascontiguousarray(np.broadcast_to(np.eye(10) + 0.1, (batch, 10, 10)))
    stack = stack + rng.uniform(0, 0.01, stack.shape)
    wall = time.perf_counter()
    np.linalg.eigvalsh(stack)
    print(
        f"  numpy eigvalsh of the stack     {batch / (time.perf_counter() - wall):12,.0f} matrices/s (floor)"
    )
    check = min(200, batch)
    errors = [
        abs(forces[r] / buckling(Chain(lengths[r], stiffness[r], tip="free"), modes=1).critical_force - 1)
        for r in range(check)
    ]
    print(f"  largest relative difference to buckling over {check} free chains: {max(errors):.1e}")


def whole_process(samples: int) -> None:
    argv = [
        sys.executable,
        "-m",
        "stiffchain",
        "montecarlo",
        "paper-four-link",
        "--stiffness-tolerance",
        "0.05",
        "--length-tolerance",
        "0.02",
        "--samples",
        str(samples),
        "--seed",
        "1",
        "--quiet",
        "--json",
    ]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    wall = time.perf_counter()
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - wall
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    print(f"  stiffchain montecarlo paper-four-link --samples {samples}: {wall:.2f} s wall, {cpu:.2f} s CPU")


def _cpu_seconds() -> float:
    """User + system CPU time of the calling process (run on each worker by ``client.run``)."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def cluster(samples: int) -> None:
    chain = load_model("paper-four-link").chain
    study = {"stiffness_tolerance": 0.05, "length_tolerance": 0.02, "samples": samples, "rng": 1}
    wall, cpu = time.perf_counter(), time.process_time()
    serial = monte_carlo(chain, **study)  # type: ignore[arg-type]
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    print(f"  serial, this process:    {wall:6.2f} s  (CPU {cpu:.2f} s)")
    times = {}
    for workers in (1, 2):
        with dask_executor(workers=workers) as client:
            client.wait_for_workers(workers)
            # warm up: every worker imports stiffchain before the clock runs
            monte_carlo(chain, executor=client, **{**study, "samples": 4 * 131_072})  # type: ignore[arg-type]
            before = sum(client.run(_cpu_seconds).values())
            wall = time.perf_counter()
            result = monte_carlo(chain, executor=client, **study)  # type: ignore[arg-type]
            times[workers] = time.perf_counter() - wall
            worker_cpu = sum(client.run(_cpu_seconds).values()) - before
        same = np.array_equal(result.samples, serial.samples)
        name = "processes" if workers > 1 else "process  "
        print(
            f"  {workers} Dask worker {name}: {times[workers]:6.2f} s  (worker CPU {worker_cpu:.2f} s; "
            f"samples equal serial: {same})"
        )
    print(f"  speed-up 2 workers / 1 worker: {times[1] / times[2]:.2f}x (target 1.6x)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller sizes")
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print("1. ten-link chains per second")
    chains_per_second(20_000 if args.quick else 100_000, 300 if args.quick else 2000)
    print("2. the whole process, serial")
    whole_process(100_000)
    print("3. Dask LocalCluster, 1 and 2 worker processes")
    cluster(200_000 if args.quick else 1_000_000)
    print(f"load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
