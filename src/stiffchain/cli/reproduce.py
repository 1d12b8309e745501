"""``stiffchain reproduce``: every figure and table of the paper, with an HTML report."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from stiffchain.paper.report import comparison_summary
from stiffchain.paper.runner import STEPS, reproduce

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Add the ``reproduce`` parser to the subcommand set ``sub``."""
    parser = sub.add_parser(
        "reproduce",
        help="regenerate the paper's figures and tables (PNG, CSV and an HTML report)",
        description="Regenerate every figure and table of the paper as PNG images and CSV data, "
        "plus one self-contained HTML report that sets the computed numbers beside the printed "
        "ones. The folder is written atomically: it appears only when complete, and a previous "
        "report there is replaced only when every step succeeded.",
    )
    parser.add_argument(
        "--out",
        default="stiffchain-report",
        metavar="DIR",
        help="output folder (default ./stiffchain-report): new, empty or a previous "
        "report, which is replaced when the new one is complete; other folders, symbolic "
        "links and the current folder are refused",
    )
    parser.add_argument(
        "--only",
        nargs="+",
        metavar="KEY",
        choices=[s.key for s in STEPS],
        help="run only these steps (" + ", ".join(s.key for s in STEPS) + ")",
    )
    parser.add_argument(
        "--partial",
        action="store_true",
        help="write the report even when a step failed (by default the previous report "
        "is kept and nothing is written)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Run every step; exit 0, or 1 when a step failed (the report is then written only with --partial)."""
    steps = [s for s in STEPS if args.only is None or s.key in args.only]

    def say(line: str) -> None:
        if not args.quiet:
            print(line, file=sys.stderr, flush=True)

    result = reproduce(args.out, progress=say, steps=steps, partial=args.partial)
    counts: dict[str, int] = {}
    for f in result.figures:
        counts[f.status] = counts.get(f.status, 0) + 1
    if not result.written:
        failed = ", ".join(f.key for f in result.failed)
        print(
            f"stiffchain reproduce: error: {len(result.failed)} step(s) failed ({failed}); no report was "
            f"written and {result.out} is unchanged (--partial writes the report anyway)",
            file=sys.stderr,
        )
        return 1
    print(f"{result.report}")
    say(
        f"{len(result.figures)} figures and tables in {result.seconds:.1f} s ("
        + ", ".join(f"{n} {s}" for s, n in counts.items())
        + f"); {comparison_summary(result.comparisons)}"
    )
    return 1 if result.failed else 0
