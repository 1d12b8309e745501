"""``stiffchain curve --control force``: the path of a chain as its loads grow by one load factor.

The loads of the flags (over the model file's ``[load]`` table) are multiplied by ``lam``,
which grows from 0 to ``--load-max`` (:func:`~stiffchain.continuation.loaded.load_path`):
folds (``fold``, then the ``jump`` to where the chain lands) and bifurcations (``bifurcation``
and the stable side taken, or a ``jump`` when none is stable) are events, and the first
``lam`` at which stability is lost is ``critical_load_factor``.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from stiffchain.continuation.loaded import load_path
from stiffchain.errors import InputError
from stiffchain.mechanics.loading import LoadCase
from stiffchain.model.chain import Chain
from stiffchain.model.limits import MAX_POINTS
from stiffchain.output import json_text, write_csv
from stiffchain.results import LoadedState, LoadPath

from .equilibrium import case_dict, chain_dict, describe_case
from .options import check_has_loads, load_case_from_args, solver_errors

__all__ = [
    "DEFAULT_LOAD_STEPS",
    "path_rows",
    "register_force_arguments",
    "run_force",
]

DEFAULT_LOAD_STEPS = 100  # nominal steps from 0 to --load-max
#: Flags of displacement control that a load-controlled path has no use for.
DISPLACEMENT_ONLY = {"dx_max": "--dx-max", "at": "--at", "points": "--points"}


def run_force(args: argparse.Namespace, name: str, chain: Chain, inputs: list[str]) -> int:
    """Follow the load-controlled path, print it, write the CSV if asked; return the exit code."""
    for attr, flag in DISPLACEMENT_ONLY.items():
        if getattr(args, attr, None) is not None:
            raise InputError(flag, getattr(args, attr), "goes with --control displacement (the default)")
    if args.path != "followed":
        raise InputError("--path", args.path, "--control force follows the history: give --path followed")
    case, load_max, steps = force_control(args, chain)
    with solver_errors(args):
        path = load_path(chain, case, load_max=load_max, steps=steps, branches=bool(args.branches))
    if args.csv is not None and path.status == 0:
        write_csv(args.csv, path_rows(path), argument="--csv", inputs=inputs)
    if args.json:
        data = {
            "model": name,
            "chain": chain_dict(chain),
            "control": "force",
            "load_case": case_dict(case),
            "load_max": load_max,
            **_path_dict(path),
        }
        print(json_text(data, indent=2))
    else:
        print(_table(name, chain, case, path, load_max))
    return 0 if path.status == 0 else 1


def _path_dict(path: LoadPath) -> dict[str, object]:
    """The path's JSON keys; ``critical_load_factor`` (``null`` when not reached) at the top."""
    data = dict(path.to_dict())
    lam = path.critical_load_factor
    ordered = {
        "status": int(path.status),
        "message": path.message,
        "critical_load_factor": lam if math.isfinite(lam) else None,
        "critical_kind": path.critical_kind,
        "critical_mode": None if path.critical_mode is None else [float(v) for v in path.critical_mode],
    }
    return {**ordered, **{k: v for k, v in data.items() if k not in ordered}}


def _row(label: str, p: LoadedState) -> dict[str, object]:
    k = p.stiffness.matrix if p.stiffness is not None else None
    row: dict[str, object] = {
        "branch": label,
        "load_factor": p.load_factor,
        "x": float(p.tip[0]),
        "y": float(p.tip[1]),
        "tip_angle": p.tip_angle,
        "fx": float(p.tip_force[0]),
        "fy": float(p.tip_force[1]),
        "index": p.index,
        "stable": p.stable,
        "k_xx": None if k is None else float(k[0, 0]),
        "k_xy": None if k is None else float(k[0, 1]),
        "k_yy": None if k is None else float(k[1, 1]),
        "min_eigenvalue": p.min_eigenvalue,
        "residual": p.residual,
    }
    row.update((f"q{i}", float(q)) for i, q in enumerate(p.joint_angles, 1))
    return row


def path_rows(path: LoadPath) -> list[dict[str, object]]:
    """One CSV row per state: the followed path, then each side branch (``side 1``, ...)."""
    rows = [_row("path", p) for p in path.points]
    for i, branch in enumerate(path.branches, 1):
        rows += [_row(f"side {i}", p) for p in branch]
    return rows


def _cell(value: float, digits: int = 8) -> str:
    if math.isnan(value):
        return "nan"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return f"{value + 0.0:.{digits}g}"


def _table(name: str, chain: Chain, case: LoadCase, path: LoadPath, load_max: float) -> str:
    lines = [
        f"{name}: {chain.n} links, total length {chain.total_length:g}; loads scaled by lam from 0 "
        f"to {load_max:g}",
        describe_case(case),
        "",
        f"{'lam':>12} {'x':>12} {'y':>12} {'tip angle':>11} {'fx':>11} {'fy':>11} {'index':>5} "
        f"{'stable':<6} {'k_xx':>10} {'k_yy':>10} {'weakest k':>10}",
    ]
    for p in path.points:
        k = p.stiffness
        kxx, kyy, weak = (
            (float(k.matrix[0, 0]), float(k.matrix[1, 1]), float(k.principal_stiffness[0]))
            if k is not None
            else (math.nan, math.nan, math.nan)
        )
        lines.append(
            f"{_cell(p.load_factor, 10):>12} {_cell(float(p.tip[0])):>12} {_cell(float(p.tip[1])):>12} "
            f"{_cell(p.tip_angle, 6):>11} {_cell(float(p.tip_force[0]), 6):>11} "
            f"{_cell(float(p.tip_force[1]), 6):>11} {p.index:>5} {'yes' if p.stable else 'no':<6} "
            f"{_cell(kxx, 5):>10} {_cell(kyy, 5):>10} {_cell(weak, 5):>10}"
        )
    lines.append("")
    if path.events:
        lines.append("events:")
        for e in path.events:
            lines.append(f"  {e.kind:<12} lam = {_cell(e.load_factor, 10):<14} {e.detail}")
    else:
        lines.append("events: none")
    for i, branch in enumerate(path.branches, 1):
        if branch:
            first, last = branch[0], branch[-1]
            lines.append(
                f"side {i}: {len(branch)} states from lam = {_cell(first.load_factor, 8)} to "
                f"{_cell(last.load_factor, 8)}, ending {'stable' if last.stable else 'unstable'} "
                f"(all in --json and --csv)"
            )
    lam = path.critical_load_factor
    if math.isfinite(lam):
        lines.append(
            f"critical load factor: {lam:.10g} ({path.critical_kind}): stability is first lost there"
        )
    else:
        lines.append(f"critical load factor: not reached up to lam = {load_max:g}")
    if path.status:
        lines.append(f"warning: {path.message}")
    return "\n".join(lines)


def force_control(args: argparse.Namespace, chain: Chain) -> tuple[LoadCase, float, int]:
    """The load case, ``--load-max`` and ``--steps`` of a load-controlled command, checked."""
    case = load_case_from_args(args, chain)
    check_has_loads(case)
    load_max = 1.0 if args.load_max is None else float(args.load_max)
    if not math.isfinite(load_max) or load_max <= 0:
        raise InputError("--load-max", args.load_max, "must be a positive, finite load factor")
    steps = DEFAULT_LOAD_STEPS if args.steps is None else args.steps
    if isinstance(steps, bool) or not 1 <= steps <= MAX_POINTS:
        raise InputError("--steps", steps, f"must be a whole number from 1 to {MAX_POINTS:,}")
    return case, load_max, steps


def register_force_arguments(parser: Any) -> None:
    """Add ``--control``, ``--load-max`` and ``--steps`` to the ``curve`` parser."""
    parser.add_argument(
        "--control",
        choices=("displacement", "force"),
        default="displacement",
        help="displacement: push the tip along its roller (default); force: scale the loads of "
        "--force/--moment/--gravity (or the model's [load] table) by a load factor from 0 to --load-max",
    )
    parser.add_argument(
        "--load-max",
        type=float,
        metavar="LAMBDA",
        help="--control force: the largest load factor (default 1, the loads as given)",
    )
    parser.add_argument(
        "--steps",
        type=int,
        metavar="N",
        help=f"--control force: nominal steps to --load-max (default {DEFAULT_LOAD_STEPS})",
    )
