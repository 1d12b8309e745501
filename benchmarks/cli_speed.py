"""Whole-process CPU time of long-chain ``stiffchain`` commands, as a user runs them (a script, not a test).

Each command runs in a fresh interpreter (start, imports, solve, output to ``/dev/null`` or
a CSV file) and is charged the children's CPU time (user + system, ``getrusage``), which
a busy machine disturbs less than the wall clock.  BLAS runs one thread unless
``--blas-threads`` says otherwise: OpenBLAS's idle threads spin, and on a shared machine
that alone made the CPU time of one ``curve`` run vary from 13 to 29 s (4.4 s on one
thread).  ``--src`` runs another checkout's code, e.g. the baseline of a change:

    python benchmarks/cli_speed.py [--src /work/main/src] [--only curve] [--repeat 1]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def _pinned(n: int) -> list[str]:
    """A pinned-pinned column of ``n`` links, unit length and unit bending stiffness overall."""
    return [
        "--links",
        str(n),
        "--length",
        repr(1 / n),
        "--stiffness",
        repr(float(n)),
        "--base-stiffness",
        "0",
    ]


def cases(csv_file: str) -> dict[str, list[str]]:
    """Name -> command line (after ``stiffchain``)."""
    curve = ["curve", *_pinned(10_000), "--dx-max", "0.5", "--points", "101"]
    critical = ["critical", "--links", "1000000", "--stiffness", "1", "--modes", "1", "--json"]
    return {
        "critical n=10 (start-up)": ["critical", "--links", "10", "--stiffness", "1", "--json"],
        "critical n=1e6 --modes 1": critical,
        "critical n=1e6 --per-joint": [*critical, "--per-joint"],
        "critical n=1e5 (200 modes)": ["critical", *_pinned(100_000), "--json"],
        "equilibrium n=1e4": ["equilibrium", *_pinned(10_000), "--force", "-0.5", "0.01", "--json"],
        "curve n=1e4 --json": [*curve, "--json"],
        "curve n=1e4 --csv": [*curve, "--csv", csv_file],
    }


def cpu_seconds(argv: list[str], env: dict[str, str]) -> tuple[float, int]:
    """The CPU time of running ``argv`` to completion, and its exit code."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    code = subprocess.run(
        argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, check=False
    ).returncode
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), code


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--src", default=str(ROOT / "src"), help="the stiffchain source folder to run")
    parser.add_argument("--repeat", type=int, default=1, help="runs per command; the least CPU time is shown")
    parser.add_argument(
        "--only", nargs="*", default=(), help="run the cases whose name contains one of these"
    )
    parser.add_argument(
        "--blas-threads", default="1", help="BLAS threads per run ('' for the library default)"
    )
    args = parser.parse_args()
    env = dict(os.environ, PYTHONPATH=args.src, MPLBACKEND="Agg")
    if args.blas_threads:
        env.update(dict.fromkeys(BLAS_THREADS, args.blas_threads))
    with tempfile.TemporaryDirectory() as folder:
        table = cases(str(Path(folder) / "curve.csv"))
        print(f"source: {args.src}, BLAS threads: {args.blas_threads or 'default'}")
        print(f"{'command':<28} {'CPU s':>8}  exit")
        for name, words in table.items():
            if args.only and not any(part in name for part in args.only):
                continue
            runs = [
                cpu_seconds([sys.executable, "-m", "stiffchain", *words], env) for _ in range(args.repeat)
            ]
            print(f"{name:<28} {min(t for t, _ in runs):>8.2f}  {runs[-1][1]}", flush=True)


if __name__ == "__main__":
    main()
