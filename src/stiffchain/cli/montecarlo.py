"""``stiffchain montecarlo``: the distribution of the critical force over a chain's tolerances."""

from __future__ import annotations

import argparse
import contextlib
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from stiffchain.errors import InputError
from stiffchain.output import check_target, json_text, write_csv, write_file
from stiffchain.studies.executors import Executor, dask_executor
from stiffchain.studies.montecarlo import QUANTILES, curve_bands, draw_chains, monte_carlo

from .options import add_chain_options, chain_from_args

__all__ = ["executor_from_args", "register", "require_pyarrow", "run", "write_columns"]

#: the library's argument names spelled as the command's flags
FLAGS = {
    "stiffness_tolerance": "--stiffness-tolerance",
    "length_tolerance": "--length-tolerance",
    "angle_tolerance": "--angle-tolerance",
    "distribution": "--distribution",
    "samples": "--samples",
    "rng": "--seed",
    "load": "--load",
    "load_tolerance": "--load-tolerance",
    "reliability": "--reliability",
    "workers": "--workers",
    "scheduler": "--scheduler",
    "shortenings": "--shortenings",
    "tip": "--tip",
}


def register(sub: Any) -> None:
    """Add the ``montecarlo`` parser to the subcommand set ``sub``."""
    parser = sub.add_parser(
        "montecarlo",
        help="Monte Carlo tolerance analysis of the critical force",
        description="Draw the joint stiffnesses and link lengths of a straight chain within tolerances "
        "and report the distribution of its critical force: mean, standard deviation, quantiles with "
        "confidence intervals, the probability of buckling below a working load (--load), the allowable "
        "load at a reliability and its safety factor (--reliability), and the first-order band beside "
        "it.  With --shortenings (a bent chain, or --angle-tolerance): quantile bands of the axial "
        "force at those shortenings instead.  Results depend on --seed only, not on --workers.",
    )
    add_chain_options(parser, initial_angles=True)
    parser.add_argument(
        "--stiffness-tolerance",
        type=float,
        default=0.0,
        metavar="S",
        help="relative tolerance of every joint stiffness (a standard deviation for normal, "
        "a half-width for uniform; default 0)",
    )
    parser.add_argument(
        "--length-tolerance",
        type=float,
        default=0.0,
        metavar="S",
        help="relative tolerance of every link length",
    )
    parser.add_argument(
        "--angle-tolerance",
        type=float,
        default=0.0,
        metavar="A",
        help="tolerance of every initial joint angle, radians (needs --shortenings)",
    )
    parser.add_argument("--distribution", choices=("normal", "uniform"), default="normal")
    parser.add_argument("--samples", type=int, default=10_000, metavar="N", help="number of samples")
    parser.add_argument("--seed", type=int, default=None, metavar="S", help="random seed (default: fresh)")
    parser.add_argument("--load", type=float, metavar="F", help="working load: report P(critical force < F)")
    parser.add_argument(
        "--load-tolerance",
        type=float,
        default=0.0,
        metavar="S",
        help="relative tolerance of the working load (each sample meets its own load)",
    )
    parser.add_argument(
        "--reliability",
        type=float,
        metavar="R",
        help="report the allowable load at reliability R (e.g. 0.999)",
    )
    parser.add_argument(
        "--shortenings",
        nargs="+",
        type=float,
        metavar="DX",
        help="quantile bands of the axial force at these shortenings (roller chain, bent or straight)",
    )
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N", help="start a local Dask cluster of N processes")
    where.add_argument("--scheduler", metavar="ADDRESS", help="run on an existing Dask scheduler")
    parser.add_argument("--out", metavar="FILE", help="write the samples to FILE.csv or FILE.parquet")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Run the study and print it; return the exit code (1 if it is not SUCCESS)."""
    try:
        return _run(args)
    except InputError as exc:
        flag = FLAGS.get(exc.argument)
        if flag is None:
            raise
        raise InputError(flag, exc.value, exc.why) from None


@contextlib.contextmanager
def executor_from_args(args: argparse.Namespace) -> Iterator[Executor | None]:
    """The executor of ``--workers N`` (a local Dask cluster) or ``--scheduler ADDRESS``; None without."""
    if args.workers is None and args.scheduler is None:
        yield None
        return
    with dask_executor(workers=args.workers, scheduler=args.scheduler) as client:
        yield client


def _run(args: argparse.Namespace) -> int:
    name, chain = chain_from_args(args)
    out = None
    if args.out is not None:
        out = check_target(args.out, "--out")
        if out.suffix.lower() not in (".csv", ".parquet"):
            raise InputError("--out", args.out, "must end in .csv or .parquet")
        if out.suffix.lower() == ".parquet":
            require_pyarrow()
    seed = args.seed if args.seed is not None else int(np.random.SeedSequence().entropy % 2**63)  # type: ignore[operator]
    if args.seed is not None and args.seed < 0:
        raise InputError("--seed", args.seed, "must be a whole number >= 0")
    if args.workers is not None and args.workers < 1:
        raise InputError("--workers", args.workers, "must be a whole number >= 1")
    tolerances = {
        "stiffness_tolerance": args.stiffness_tolerance,
        "length_tolerance": args.length_tolerance,
        "angle_tolerance": args.angle_tolerance,
        "distribution": args.distribution,
        "samples": args.samples,
        "rng": seed,
    }
    if args.shortenings is not None:
        if args.load is not None or args.reliability is not None:
            raise InputError("--shortenings", args.shortenings, "goes without --load and --reliability")
        with executor_from_args(args) as executor:
            bands = curve_bands(
                chain, args.shortenings, executor=executor, progress=not args.quiet, **tolerances
            )
        if out is not None:
            rows = [
                {
                    "sample": i,
                    **{f"dx={dx:g}": float(v) for dx, v in zip(bands.shortenings, row, strict=True)},
                }
                for i, row in enumerate(bands.forces)
            ]
            _write_table(out, rows)
        data = {
            "model": name,
            "seed": seed,
            "samples": int(bands.forces.shape[0]),
            "shortenings": bands.shortenings.tolist(),
            "nominal": bands.nominal.tolist(),
            "quantiles": {f"{p:g}": [_num(v) for v in band] for p, band in bands.quantiles.items()},
            "status": int(bands.status),
            "message": bands.message,
        }
        if args.json:
            print(json_text(data))
        else:
            print(f"{name}: axial force at fixed shortenings over {data['samples']} samples (seed {seed})")
            print(f"{'dx':>10} {'nominal':>12} " + " ".join(f"{'q' + format(p, 'g'):>10}" for p in QUANTILES))
            for row in bands.to_rows():
                print(
                    f"{row['dx']:>10.4g} {row['nominal']:>12.6g} "
                    + " ".join(f"{row[f'q{p:g}']:>10.6g}" for p in QUANTILES)
                )
            if not bands.success:
                print(f"note: {bands.message}")
        return 0 if bands.success else 1
    if args.angle_tolerance:
        raise InputError(
            "--angle-tolerance",
            args.angle_tolerance,
            "a chain with angle errors has no critical force: add --shortenings",
        )
    if not chain.is_straight:
        raise InputError(
            "model", name, "the chain is bent: it has no critical force; give --shortenings for force bands"
        )
    with executor_from_args(args) as executor:
        result = monte_carlo(
            chain,
            load=args.load,
            load_tolerance=args.load_tolerance,
            reliability=args.reliability,
            executor=executor,
            progress=not args.quiet,
            **tolerances,
        )
    if out is not None:
        lengths, stiffness, _ = draw_chains(
            chain,
            stiffness_tolerance=args.stiffness_tolerance,
            length_tolerance=args.length_tolerance,
            distribution=args.distribution,
            samples=args.samples,
            rng=seed,
        )
        columns: dict[str, Any] = {"sample": np.arange(result.samples.size), "critical_force": result.samples}
        for j in range(chain.n):
            columns[f"L{j + 1}"] = lengths[:, j]
        for j in range(chain.n):
            columns[f"k{j + 1}"] = stiffness[:, j]
        write_columns(out, columns)
    data = {"model": name, "seed": seed, "distribution": args.distribution, **result.to_dict()}
    if args.json:
        print(json_text(data))
    else:
        print(_table(name, seed, result))
    return 0 if result.success else 1


def _num(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def _table(name: str, seed: int, result: Any) -> str:
    lines = [
        f"{name}: critical force over {result.samples.size} samples (seed {seed})",
        f"  nominal            {result.nominal:.6g}",
        f"  mean               {result.mean:.6g}  (standard error {result.mean_error:.2g})",
        f"  std                {result.std:.6g}",
    ]
    for p, q in result.quantiles.items():
        lines.append(f"  quantile {p:<8g}  {q.value:.6g}  [{q.low:.6g}, {q.high:.6g}]")
    if result.failure_probability is not None:
        lines.append(
            f"  P(Pcr < {result.load:g})    {result.failure_probability:.4g}  (standard error "
            f"{result.failure_error:.2g})"
        )
    if result.allowable_load is not None:
        lines.append(
            f"  allowable load     {result.allowable_load:.6g} at reliability {result.reliability:g}"
        )
        lines.append(f"  safety factor      {result.safety_factor:.4g}")
    if result.first_order is not None:
        band = result.first_order
        lines.append(
            f"  first order        [{band.worst_low:.6g}, {band.worst_high:.6g}], "
            f"std {result.first_order_std:.6g}"
        )
        lines.append(f"  note: {result.first_order_note}")
    if not result.success:
        lines.append(f"  status {int(result.status)}: {result.message}")
    lines.append(f"  elapsed            {result.elapsed:.3g} s")
    return "\n".join(lines)


def require_pyarrow() -> Any:
    """The ``pyarrow`` module, or an InputError on ``--out`` saying how to install it."""
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        raise InputError(
            "--out", None, "a .parquet file needs pyarrow: pip install 'stiffchain[parquet]'"
        ) from None
    return pyarrow


def write_columns(out: Path, columns: dict[str, Any]) -> None:
    """Write equal-length columns to ``out`` as CSV or Parquet (by its suffix), atomically."""
    if out.suffix.lower() == ".parquet":
        pa = require_pyarrow()
        import io

        buffer = io.BytesIO()
        pa.parquet.write_table(pa.table({k: np.asarray(v) for k, v in columns.items()}), buffer)
        write_file(out, buffer.getvalue(), argument="--out")
        return
    names = list(columns)
    rows = [
        dict(zip(names, values, strict=True)) for values in zip(*(columns[n] for n in names), strict=True)
    ]
    write_csv(out, rows, argument="--out")


def _write_table(out: Path, rows: list[dict[str, Any]]) -> None:
    columns = {key: [row[key] for row in rows] for key in rows[0]} if rows else {}
    write_columns(out, columns)
