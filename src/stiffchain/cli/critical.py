"""``stiffchain critical``: buckling forces and modes of a straight chain; with loads, the load factor."""

from __future__ import annotations

import argparse
import math
from typing import Any

from stiffchain.critical.loads import LoadFactorResult, critical_load_factor
from stiffchain.critical.modes import RESIDUAL_LIMIT, buckling, check_request, mode_count
from stiffchain.critical.sensitivity import force_sensitivities, tolerance_band
from stiffchain.errors import InputError
from stiffchain.model.limits import check_links
from stiffchain.output import json_text

from .options import add_chain_options, add_load_arguments, chain_from_args, load_case_from_args

__all__ = ["register", "run"]

JSON_ALL_MODES = 200  # --json lists every mode of chains with at most this many
JSON_PER_JOINT_LINKS = 1000  # --json carries per-joint arrays up to this many links (else --per-joint)
#: the library's argument names in critical_load_factor's errors, spelled as the flags
LOAD_ARGUMENTS = {
    "force": "--force",
    "moment": "--moment",
    "gravity": "--gravity",
    "point": "--at",
    "roller_angle": "--roller-angle",
    "tip_angle": "--tip-angle",
    "initial_angles": "--initial-angles",
    "joint_stiffness": "--stiffness",
    "modes": "--modes",
    "axial_stiffness": "--axial-stiffness",
}


def register(sub: Any) -> None:
    """Add the ``critical`` parser to the subcommand set ``sub``."""
    parser = sub.add_parser(
        "critical",
        help="critical (buckling) forces and modes of a straight chain",
        description="Linearised buckling of a straight chain: every eigen-force with its "
        "mode shape, energy factor and post-buckling stability.  With loads along the chain's axis "
        "(--force FX 0, --gravity GX 0 with masses) it also reports critical_load_factor, the factor "
        "on all the given loads at which the straight chain buckles (any tip condition, axial springs "
        "included).",
    )
    add_chain_options(parser)
    add_load_arguments(parser)
    parser.add_argument(
        "--modes",
        type=int,
        metavar="K",
        help="how many of the lowest modes (default: 10 in the table; all in --json "
        f"up to {JSON_ALL_MODES} modes, else 10)",
    )
    parser.add_argument(
        "--method",
        choices=("structured", "dense"),
        default="structured",
        help="structured: O(n) per mode (default); dense: the paper's Algorithm 1",
    )
    parser.add_argument("--sensitivity", action="store_true", help="also report dP/dk and dP/dL of each mode")
    parser.add_argument(
        "--tolerance",
        nargs=2,
        type=float,
        metavar=("DK", "DL"),
        help="relative tolerances of every joint stiffness and link length: "
        "report the first-order band of the critical force",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object (compact)")
    parser.add_argument(
        "--per-joint",
        action="store_true",
        help="--json: include the per-joint and per-link arrays (chain lists, joint angles, "
        f"sensitivities) for any size; by default only up to {JSON_PER_JOINT_LINKS} links",
    )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Solve and print; return the exit code (1 if a residual check failed)."""
    try:
        return _run(args)
    except InputError as exc:  # the library's keyword spelled as the command-line flag
        if exc.argument not in ("method", "modes"):
            raise
        why = exc.why.replace("use method='structured'", "use --method structured")
        if exc.argument == "method":  # shown as typed: --method dense
            raise InputError(f"--method {exc.value}", None, why) from None
        raise InputError(f"--{exc.argument}", exc.value, why) from None


def _run(args: argparse.Namespace) -> int:
    if args.per_joint and not args.json:
        raise InputError("--per-joint", None, "goes with --json (the table has no per-joint arrays)")
    links = _links_asked(args)
    if links is not None:  # refuse from the sizes alone, before the chain is built
        check_request(links, args.modes or min(links, 10), args.method)
    name, chain = chain_from_args(args)
    case = load_case_from_args(args, chain)
    loaded = _load_factor(args, chain, case) if case.has_loads else None
    if loaded is None and (case.tip in ("pinned", "clamped") or not chain.axially_rigid):
        why = (
            f"a {case.tip} tip" if case.tip in ("pinned", "clamped") else "axial springs (--axial-stiffness)"
        )
        raise InputError(
            "loads",
            None,
            f"the critical force of a chain with {why} depends on the loads: give --force FX 0 or "
            "--gravity GX 0 with masses, and read critical_load_factor",
        )
    if loaded is not None and (case.tip in ("pinned", "clamped") or not chain.axially_rigid):
        return _report_load_factor(args, name, loaded)
    modes = args.modes
    total = mode_count(chain)
    if modes is None:
        modes = min(total, 10) if not args.json or total > JSON_ALL_MODES else total
    elif not 1 <= modes <= total:
        raise InputError("--modes", modes, f"must be a whole number from 1 to {total} for this chain")
    result = buckling(chain, modes=modes, method=args.method)
    sens = force_sensitivities(chain, result=result) if args.sensitivity else ()
    band = None
    if args.tolerance is not None:
        if not all(math.isfinite(t) and 0.0 <= t < 1.0 for t in args.tolerance):
            raise InputError("--tolerance", args.tolerance, "both must be relative tolerances in [0, 1)")
        band = tolerance_band(
            chain,
            stiffness_tolerance=args.tolerance[0],
            length_tolerance=args.tolerance[1],
            method=args.method,
        )
    if args.json:
        per_joint = bool(args.per_joint or chain.n <= JSON_PER_JOINT_LINKS)
        data = {
            "model": name,
            **result.to_dict(per_joint=per_joint),
            "per_joint": per_joint,
            "status": result.status,
            "message": result.message,
        }
        if band is not None:
            data["tolerance_band"] = {
                "stiffness_tolerance": args.tolerance[0],
                "length_tolerance": args.tolerance[1],
                **band.to_dict(),
            }
        if loaded is not None:
            data.update(_load_factor_dict(loaded, per_joint))
            data["status"] = max(int(result.status), int(loaded.status))
            data["message"] = result.message if loaded.success else f"load factor: {loaded.message}"
        if sens:
            modes_out = data["modes"]
            assert isinstance(modes_out, list)
            for entry, s in zip(modes_out, sens, strict=True):
                entry["sensitivity"] = s.to_dict(per_joint=per_joint)
        # standard JSON only: a value that is not finite (an unresolved mode) is written null
        print(json_text(data))
    else:
        print(_table(name, result, sens))
        if loaded is not None:
            print(_load_factor_text(loaded))
        if band is not None:
            print(
                f"with k within {args.tolerance[0]:.3g} and L within {args.tolerance[1]:.3g} (relative): "
                f"critical force in [{band.worst_low:.6g}, {band.worst_high:.6g}] (linear worst case), "
                f"standard deviation {band.std:.3g} (independent errors)"
            )
    return 0 if result.status == 0 and (loaded is None or loaded.success) else 1


def _load_factor(args: argparse.Namespace, chain: Any, case: Any) -> LoadFactorResult:
    """``critical_load_factor`` of the given loads; its errors name the flag (``--force`` ...)."""
    try:
        return critical_load_factor(chain, case, modes=args.modes or 1)
    except InputError as exc:
        flag = LOAD_ARGUMENTS.get(exc.argument)
        if flag is None:
            raise
        why = exc.why.replace("(axial_stiffness)", "(--axial-stiffness)")
        why = why.replace("a roller tip", "--tip roller")
        raise InputError(flag, exc.value, why) from None


def _load_factor_dict(loaded: LoadFactorResult, per_joint: bool) -> dict[str, object]:
    """The JSON keys of the load factor: ``critical_load_factor`` and the details beside it."""
    details = loaded.to_dict(per_joint=per_joint)
    return {"critical_load_factor": details.pop("critical_load_factor"), "load_factor": details}


def _load_factor_text(loaded: LoadFactorResult) -> str:
    """The load-factor lines of the table."""
    factors = ", ".join(f"{f:.10g}" for f in loaded.load_factors)
    lines = [
        f"critical load factor: {loaded.critical_load_factor:.12g} (the factor on all the given loads; "
        f"tip {loaded.case.tip}, max residual {loaded.max_residual:.1e})",
    ]
    if len(loaded.modes) > 1:
        lines.append(f"load factors of the lowest {len(loaded.modes)} modes: {factors}")
    if not loaded.success:
        lines.append(f"warning: {loaded.message}")
    return "\n".join(lines)


def _report_load_factor(args: argparse.Namespace, name: str, loaded: LoadFactorResult) -> int:
    """Held tips and axial springs: the load factor alone (the buckling modes serve a roller or free tip)."""
    chain = loaded.chain
    if args.json:
        per_joint = bool(args.per_joint or chain.n <= JSON_PER_JOINT_LINKS)
        data: dict[str, object] = {
            "model": name,
            **_load_factor_dict(loaded, per_joint),
            "per_joint": per_joint,
        }
        data["status"], data["message"] = int(loaded.status), loaded.message
        print(json_text(data))
    else:
        axial = "rigid links" if chain.axially_rigid else "axial springs"
        print(
            f"{name}: {chain.n} link{'s' if chain.n != 1 else ''}, total length {chain.total_length:g}, "
            f"{axial}, tip {loaded.case.tip}; {loaded.solver}"
        )
        print(_load_factor_text(loaded))
    return 0 if loaded.success else 1


def _links_asked(args: argparse.Namespace) -> int | None:
    """The number of links the flags ask for (``None`` for a model file), known before building."""
    if args.model is not None:
        return None
    if args.links is not None:
        return check_links("--links", args.links)
    return len(args.lengths) if args.lengths else None


def _table(name: str, result: Any, sens: Any) -> str:
    chain = result.chain
    lines = [
        f"{name}: {chain.n} link{'s' if chain.n != 1 else ''}, total length {chain.total_length:g}, "
        f"tip {chain.tip}",
        f"method {result.method} ({result.solver}), {len(result.modes)} of {result.total_modes} modes, "
        f"max residual {result.max_residual:.1e}",
        "",
        f"{'mode':>4}  {'force P':>16}  {'energy factor':>16}  {'shape':<10} {'signs':<10} "
        f"{'stable':<6} {'index':>5}  {'dP/d(dx)':>10}",
    ]
    for i, m in enumerate(result.modes, 1):
        shape = m.shape if len(m.shape) <= 10 else f"{m.half_waves} waves"
        signs = m.sign_pattern if chain.n <= 10 else "..."
        lines.append(
            f"{i:>4}  {m.load:>16.10g}  {m.energy_factor:>16.10g}  {shape:<10} {signs:<10} "
            f"{'yes' if m.stable else 'no':<6} {m.index:>5}  {m.postbuckling_slope:>10.4g}"
            + ("" if m.residual <= RESIDUAL_LIMIT else "  unresolved")
        )
    lines.append("")
    lines.append(f"critical force: {result.critical_force:.12g} (compressive tip load)")
    if result.status:
        lines.append(f"warning: {result.message}")
    for i, s in enumerate(sens, 1):
        joint = int(abs(s.d_stiffness).argmax()) + 1
        link = int(abs(s.d_length).argmax()) + 1
        lines.append(
            f"mode {i}: dP/dk largest at joint {joint} ({s.d_stiffness[joint - 1]:.4g}), "
            f"dP/dL largest at link {link} ({s.d_length[link - 1]:.4g})"
            + ("  [repeated force]" if s.repeated else "")
        )
    return "\n".join(lines)
