"""Benchmark of ``stiffchain critical --json`` at a million links, as a user runs it (a script, not a test).

Times the whole process (interpreter start, import, chain from flags, solve, JSON) and
how long a JSON reader takes to parse what it printed.

    python benchmarks/bench_critical_cli.py [--links 1000000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--links", type=int, default=1_000_000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    n = args.links
    cases = {
        "pinned-pinned, 1 mode": [
            "--length",
            repr(1 / n),
            "--stiffness",
            repr(float(n)),
            "--base-stiffness",
            "0",
            "--modes",
            "1",
        ],
        "uniform, 10 modes": ["--stiffness", "1"],
        "uniform, 1 mode, --per-joint": ["--stiffness", "1", "--modes", "1", "--per-joint"],
    }
    print(f"{'case':<32} {'process s':>10} {'output bytes':>13} {'parse s':>8}")
    for name, flags in cases.items():
        argv = [sys.executable, "-m", "stiffchain", "critical", "--links", str(n), *flags, "--json"]
        best, out = float("inf"), ""
        for _ in range(args.repeat):
            start = time.perf_counter()
            out = subprocess.run(argv, capture_output=True, text=True, check=False).stdout
            best = min(best, time.perf_counter() - start)
        start = time.perf_counter()
        json.loads(out)
        parse = time.perf_counter() - start
        print(f"{name:<32} {best:>10.3f} {len(out):>13,} {parse:>8.3f}", flush=True)


if __name__ == "__main__":
    main()
