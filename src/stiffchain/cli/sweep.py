"""``stiffchain sweep SWEEP.toml``: a grid of chain parameters evaluated into a table."""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

from stiffchain.errors import InputError
from stiffchain.output import check_target, csv_text, json_text
from stiffchain.studies.sweep import load_sweep, sweep

from .montecarlo import executor_from_args, require_pyarrow, write_columns

__all__ = ["register", "run"]

FLAGS = {"workers": "--workers", "scheduler": "--scheduler"}


def register(sub: Any) -> None:
    """Add the ``sweep`` parser to the subcommand set ``sub``."""
    parser = sub.add_parser(
        "sweep",
        help="evaluate a grid of chain parameters into a table",
        description="Read SWEEP.toml (a base model, a [grid] of parameter = [values] and a list of "
        "quantities, see docs/guide/design.md), evaluate every combination and write one row per grid point: "
        "the parameters, the quantities and a status (1 where the model refuses the chain, e.g. a "
        "mechanism; its values are nan).  The table goes to --out (.csv or .parquet), or as CSV to "
        "standard output; --json prints the grid and the rows as one JSON object.",
    )
    parser.add_argument("sweep", metavar="SWEEP.toml", help="the sweep file")
    parser.add_argument("--out", metavar="FILE", help="write the table to FILE.csv or FILE.parquet")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N", help="start a local Dask cluster of N processes")
    where.add_argument("--scheduler", metavar="ADDRESS", help="run on an existing Dask scheduler")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Evaluate the sweep and write it; return the exit code (1 when a row was refused)."""
    try:
        return _run(args)
    except InputError as exc:
        flag = FLAGS.get(exc.argument)
        if flag is None:
            raise
        raise InputError(flag, exc.value, exc.why) from None


def _run(args: argparse.Namespace) -> int:
    spec = load_sweep(args.sweep)
    out = None
    if args.out is not None:
        out = check_target(args.out, "--out", inputs=[args.sweep])
        if out.suffix.lower() not in (".csv", ".parquet"):
            raise InputError("--out", args.out, "must end in .csv or .parquet")
        if out.suffix.lower() == ".parquet":
            require_pyarrow()
    if args.workers is not None and args.workers < 1:
        raise InputError("--workers", args.workers, "must be a whole number >= 1")
    with executor_from_args(args) as executor:
        table = sweep(spec.base, spec.grid, spec.quantities, executor=executor, progress=not args.quiet)
    rows = table.rows()
    if out is not None:
        columns: dict[str, Any] = {key: _column([row[key] for row in rows]) for key in rows[0]}
        write_columns(out, columns)
    if args.json:
        print(json_text({"sweep": spec.name, "source": spec.source, **table.to_dict()}))
    elif out is None:
        print(csv_text(rows), end="")
    else:
        print(f"{spec.name}: {len(rows)} rows of {', '.join(table.quantities)} written to {out}")
    if not table.success and not args.json:
        print(f"note: {table.message}", file=sys.stderr)
    return 0 if table.success else 1


def _column(values: list[Any]) -> Any:
    """A column for Parquet: numbers as floats (nan kept), anything else as strings ('' for nan)."""
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return np.asarray(values)
    if all(isinstance(v, (bool, float)) for v in values) and any(isinstance(v, bool) for v in values):
        return np.asarray([None if isinstance(v, float) else v for v in values], dtype=object)
    return np.asarray(["" if isinstance(v, float) and v != v else str(v) for v in values], dtype=object)
