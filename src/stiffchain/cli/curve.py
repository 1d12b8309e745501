"""``stiffchain curve``: the force-deflection curve of a chain whose tip slides on its roller.

Sign convention: ``fx``, ``fy`` are the force applied to the tip in the base frame
(compression has ``fx < 0``); ``dx = x0 - x`` is the shortening and ``dy = y - y0``,
``(x0, y0)`` the unloaded tip.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from stiffchain.continuation.branching import bifurcation_branches, buckled_branches
from stiffchain.continuation.followed_curve import curve, default_dx_max
from stiffchain.errors import InputError
from stiffchain.model.chain import Chain
from stiffchain.model.limits import MAX_POINTS, check_points
from stiffchain.model.reach import at_pinned_base, check_shortening
from stiffchain.output import branch_rows, check_target, json_text, write_csv
from stiffchain.results import Branch
from stiffchain.search.paths import GLOBAL_MAX_LINKS, global_path

from .load_curve import register_force_arguments, run_force
from .options import add_chain_options, add_load_arguments, chain_from_args, check_dx_max, refuse_loads

__all__ = ["register", "run"]

DEFAULT_POINTS = 21  # --points when not given: the grid from 0 to --dx-max


def register(sub: Any) -> None:
    """Add the ``curve`` parser to the subcommand set ``sub``."""
    parser = sub.add_parser(
        "curve",
        help="force-deflection curve under tip shortening (tip on its roller), or with "
        "--control force the load path under the given loads, with events",
        description="Follow the equilibria of a chain whose tip is pushed along its roller line: "
        "force, stability index, tangent stiffness and shape at each shortening dx = x0 - x, and the "
        "events on the way (bifurcation, fold, stability_change, shape_change, quasi_buckling, jump). "
        "With --control force and loads (--force, --moment, --gravity with masses; any --tip) it "
        "follows the load factor from 0 to --load-max instead: every point carries load_factor and "
        "stiffness_matrix, the events are bifurcation, fold and jump, and critical_load_factor is "
        "reported. Forces are applied to the tip in the base frame: compression has fx < 0.",
    )
    add_chain_options(parser, initial_angles=True)
    add_load_arguments(parser, point_flag="--point")  # --at is the shortenings' flag here
    register_force_arguments(parser)
    parser.add_argument(
        "--dx-max",
        type=float,
        metavar="D",
        help="largest shortening (negative = tension; default 0.5 of the total length)",
    )
    parser.add_argument(
        "--points",
        type=int,
        default=None,
        metavar="N",
        help=f"number of evenly spaced points from 0 to --dx-max (default {DEFAULT_POINTS}; "
        "not with --at or --branches)",
    )
    parser.add_argument(
        "--at",
        type=float,
        nargs="+",
        metavar="D",
        help="solve exactly at these shortenings instead of a range",
    )
    parser.add_argument(
        "--path",
        choices=("followed", "global"),
        default="followed",
        help="followed: continuation from the unloaded chain (history; where it loses "
        "stability with no stable branch to go on, the chain snaps: a jump event); "
        "global: the global energy minimum at every dx (the paper's choice): complete "
        "search for n <= 5, seeded multistart (may be incomplete) for "
        f"n <= {GLOBAL_MAX_LINKS}, refused beyond",
    )
    parser.add_argument(
        "--branches",
        action="store_true",
        help="list every branch from every bifurcation with its mode, sign and stability",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument(
        "--csv",
        metavar="FILE",
        help="also write the points to FILE (CSV), atomically and only when the command "
        "succeeds; FILE must be a regular file (not a link, FIFO or device) other than "
        "the model file",
    )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Compute, print, and write the CSV if asked; return the exit code."""
    name, chain = chain_from_args(args, path=True)
    inputs = [args.model] if args.model is not None and Path(args.model).is_file() else []
    if args.csv == "-":
        raise InputError(
            "--csv",
            "-",
            "give a file name (standard output already gets the table, or the points with --json)",
        )
    if args.csv is not None:
        check_target(args.csv, "--csv", inputs=inputs)  # refuse a bad target before computing
    if args.control == "force":
        return run_force(args, name, chain, inputs)
    refuse_loads(args, "curve")
    if chain.tip != "roller":
        raise InputError("--tip", chain.tip, "curve pushes the tip along its roller: use --tip roller")
    if args.at is not None and args.dx_max is not None:
        raise InputError("--at", args.at, "give --at or --dx-max/--points, not both")
    if args.points is not None:  # from the number alone, before any grid is built
        check_points("--points", args.points)
        if args.at is not None:
            raise InputError("--points", args.points, "spreads --dx-max; it does not combine with --at")
        if args.branches:
            raise InputError(
                "--points", args.points, "--branches reports where the tracer stepped: give --dx-max only"
            )
    points = DEFAULT_POINTS if args.points is None else args.points
    if args.at is not None and len(args.at) > MAX_POINTS:
        raise InputError("--at", f"{len(args.at)} values", f"at most {MAX_POINTS:,} shortenings are served")
    if args.at is not None:
        values = np.asarray(args.at, dtype=float)
    else:
        dx_max = default_dx_max(chain) if args.dx_max is None else float(args.dx_max)
        check_dx_max(chain, dx_max)
        values = np.linspace(0.0, dx_max, points) if points > 1 else np.array([dx_max])
    flag = "--at" if args.at is not None else "--dx-max"
    if not np.all(np.isfinite(values)):
        raise InputError(flag, values.tolist(), "must be finite")

    skipped: list[float] = []
    if args.at is None:  # a grid point that lands on the pinned base is left out (not unique there)
        skipped = [float(v) for v in values if at_pinned_base(chain, float(v))]
        values = np.array([v for v in values if float(v) not in skipped])
        if not values.size:
            raise InputError("--dx-max", args.dx_max, "every point puts the tip on the pinned base")
    for value in values:
        check_shortening(chain, float(value), flag)
    if args.path == "global" and chain.n > GLOBAL_MAX_LINKS:
        raise InputError(
            "--path",
            "global",
            f"the global-minimum search handles at most {GLOBAL_MAX_LINKS} "
            f"links (the chain has {chain.n}); use --path followed",
        )
    if args.branches:
        if args.path == "global":
            raise InputError(
                "--path",
                "global",
                "--branches lists the branches of the traced path; it does not combine with --path global",
            )
        return _run_branches(args, name, chain, values, inputs)
    branch = _followed(chain, values) if args.path == "followed" else _global(chain, values)
    if args.csv is not None and branch.status == 0:  # written only when the command succeeds
        write_csv(
            args.csv, _as_requested(branch_rows([branch]), values, chain), argument="--csv", inputs=inputs
        )
    if args.json:
        found = _branch_json(branch)
        found["points"] = _as_requested(found["points"], values, chain)  # type: ignore[arg-type]
        data = {"model": name, "chain": chain.to_dict(), "path": args.path, **found, "skipped": skipped}
        print(json_text(data, indent=2))
    else:
        print(_table(name, chain, branch, args.path))
        for v in skipped:
            print(
                f"note: dx = {v:g} left out: it puts the tip on the pinned base, where the closed "
                "chain turns freely (no unique equilibrium)"
            )
    return 0 if branch.status == 0 else 1


def _followed(chain: Chain, values: np.ndarray) -> Branch:
    return curve(chain, values)


def _global(chain: Chain, values: np.ndarray) -> Branch:
    if chain.n <= 5:
        result: Branch = global_path(chain, values)
        return result
    # status UNCERTAIN (global_path says so): the command exits 1 and writes no CSV, as for
    # every result that is not SUCCESS; the JSON document carries status 1 and this note
    found: Branch = global_path(chain, values, method="multistart")
    return replace(
        found,
        message=f"{found.message}; n = {chain.n} > 5: seeded multistart search, the "
        "global minimum may be missed (incomplete)",
    )


def _run_branches(
    args: argparse.Namespace, name: str, chain: Chain, values: np.ndarray, inputs: list[str]
) -> int:
    dx_max = float(np.max(values))
    if dx_max <= 0:
        raise InputError("--dx-max", dx_max, "branches are traced towards positive shortening")
    if chain.is_straight:
        branches = buckled_branches(chain, dx_max=dx_max, steps=max(50, 2 * values.size))
    else:
        branches = bifurcation_branches(chain, dx_max=dx_max, steps=max(50, 2 * values.size))
    if args.json:
        data = {
            "model": name,
            "chain": chain.to_dict(),
            "branches": [
                dict(_branch_json(b), label=b.label, mode=b.mode, sign=b.sign, start=_start(b))
                for b in branches
            ],
        }
        print(json_text(data, indent=2))
    else:
        lines = [
            f"{name}: {chain.n} links, {len(branches)} branches traced to dx = {dx_max:g}",
            "",
            f"{'branch':<10} {'mode':>4} {'sign':>4} {'start dx':>10} {'start fx':>12} "
            f"{'stable':<8} {'index':>5} {'end dx':>10} {'end fx':>12}  status",
        ]
        for b in branches:
            first, last = b.points[0], b.points[-1]
            after = b.points[1] if len(b.points) > 1 else first
            lines.append(
                f"{b.label:<10} {b.mode if b.mode is not None else '-':>4} {b.sign:>+4d} {first.dx:>10.5g} "
                f"{first.fx:>12.8g} {'yes' if after.stable else 'no':<8} {after.index:>5} {last.dx:>10.5g} "
                f"{last.fx:>12.8g}  {b.message}"
            )
        print("\n".join(lines))
    ok = all(b.status == 0 for b in branches)
    if args.csv is not None and ok:
        write_csv(args.csv, branch_rows(branches), argument="--csv", inputs=inputs)
    return 0 if ok else 1


def _as_requested(rows: list[dict[str, object]], values: np.ndarray, chain: Chain) -> list[dict[str, object]]:
    """``rows`` with each ``dx`` that differs from a requested shortening only by rounding set to it.

    A point solved at ``dx = v`` holds the tip at ``x0 - v``; ``x0 - x`` computed back from the
    tip differs from ``v`` in the last bits (``--at 0.2`` gave 0.20000000000000107).
    """
    tol = 64 * np.finfo(float).eps * max(chain.total_length, float(np.max(np.abs(values))))
    out = []
    for row in rows:
        dx = float(row["dx"])  # type: ignore[arg-type]
        near = float(values[np.argmin(np.abs(values - dx))])
        out.append(dict(row, dx=near) if abs(near - dx) <= tol else row)
    return out


def _start(b: Branch) -> dict[str, object]:
    first = b.points[0]
    after = b.points[1] if len(b.points) > 1 else first
    return {"dx": first.dx, "fx": first.fx, "stable": after.stable, "index": after.index}


def _branch_json(branch: Branch) -> dict[str, object]:
    return {
        "status": branch.status,
        "message": branch.message,
        "points": [p.to_dict() for p in branch.points],
        "events": [dict(e.to_dict(), dy=e.point.dy if e.point is not None else None) for e in branch.events],
    }


def _table(name: str, chain: Chain, branch: Branch, path: str) -> str:
    lines = [
        f"{name}: {chain.n} links, total length {chain.total_length:g}, tip on its roller; path {path}",
        "forces applied to the tip (compression: fx < 0); dx = x0 - x shortening",
        "",
        f"{'dx':>10} {'fx':>13} {'fy':>11} {'index':>5} {'stable':<6} {'k_xx':>11} {'shape':<8} {'signs':<8}",
    ]
    for p in branch.points:
        kt = "inf" if math.isinf(p.tangent_stiffness) else f"{p.tangent_stiffness:.5g}"
        signs = p.sign_pattern if chain.n <= 8 else "..."
        # "+ 0.0" turns a negative zero into 0 so the table never prints "-0"
        lines.append(
            f"{p.dx + 0.0:>10.5g} {p.fx + 0.0:>13.8g} {p.fy + 0.0:>11.4g} {p.index:>5} "
            f"{'yes' if p.stable else 'no':<6} {kt:>11} {p.shape:<8} {signs:<8}"
        )
    lines.append("")
    if branch.events:
        lines.append("events:")
        for e in branch.events:
            lines.append(f"  {e.kind:<17} dx = {e.dx:<12.6g} fx = {e.fx:<14.8g} {e.detail}")
    else:
        lines.append("events: none")
    if branch.status:
        lines.append(f"warning: {branch.message}")
    elif branch.message not in ("", "completed"):
        lines.append(f"note: {branch.message}")
    return "\n".join(lines)
