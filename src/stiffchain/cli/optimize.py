"""``stiffchain optimize``: the stiffness allocation with the largest critical force for a budget."""

from __future__ import annotations

import argparse
from typing import Any

from stiffchain.errors import InputError
from stiffchain.output import json_text
from stiffchain.studies.design import StiffnessDesign, optimize_stiffness, robust_stiffness

from .options import add_chain_options, chain_from_args

__all__ = ["register", "run"]

#: the library's argument names spelled as the command's flags
FLAGS = {
    "budget_exponent": "--budget-exponent",
    "budget": "--budget",
    "target_force": "--target-force",
    "weights": "--weights",
    "min_stiffness": "--min-stiffness",
    "starts": "--starts",
    "probability": "--robust",
    "stiffness_tolerance": "--stiffness-tolerance",
    "length_tolerance": "--length-tolerance",
    "distribution": "--distribution",
    "samples": "--samples",
    "initial_angles": "--initial-angles",
}


def register(sub: Any) -> None:
    """Add the ``optimize`` parser to the subcommand set ``sub``."""
    parser = sub.add_parser(
        "optimize",
        help="stiffness allocation: the largest critical force for a budget",
        description="Distribute the joint stiffnesses of a straight chain (its lengths and tip kept) "
        "to maximise its critical force for the budget sum c_i k_i^P (P = 1: total stiffness; "
        "P = 0.5: similar cross-sections; default budget: the chain's own), or with --target-force "
        "to carry that force with the least budget.  Reports the optimum, its gain over the uniform "
        "design of the same budget, the lowest eigen-forces and whether they coalesce.  With "
        "--robust Q: also the allocation maximising the Q-quantile of the critical force under "
        "--stiffness-tolerance/--length-tolerance (fixed samples, --seed).",
    )
    add_chain_options(parser)
    parser.add_argument(
        "--budget-exponent",
        type=float,
        metavar="P",
        help="exponent of the budget sum c k^P (1: total stiffness, 0.5: similar cross-sections); required",
    )
    parser.add_argument("--budget", type=float, metavar="B", help="the budget (default: the chain's own)")
    parser.add_argument(
        "--target-force", type=float, metavar="F", help="minimise the budget that carries this critical force"
    )
    parser.add_argument(
        "--weights", nargs="+", type=float, metavar="C", help="budget weights c, one per joint"
    )
    parser.add_argument(
        "--min-stiffness", type=float, default=0.0, metavar="K", help="smallest stiffness allowed (default 0)"
    )
    parser.add_argument(
        "--starts", type=int, metavar="N", help="starting designs (default 1 for P >= 1, 4 below)"
    )
    robust = parser.add_argument_group("robust design (a low quantile under tolerances)")
    robust.add_argument("--robust", type=float, metavar="Q", help="maximise the Q-quantile, e.g. 0.05")
    robust.add_argument("--stiffness-tolerance", type=float, default=0.0, metavar="S")
    robust.add_argument("--length-tolerance", type=float, default=0.0, metavar="S")
    robust.add_argument("--distribution", choices=("normal", "uniform"), default="normal")
    robust.add_argument("--samples", type=int, default=2000, metavar="N")
    robust.add_argument("--seed", type=int, default=0, metavar="S")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Optimise and print; return the exit code (1 unless every check passed)."""
    try:
        return _run(args)
    except InputError as exc:
        flag = FLAGS.get(exc.argument)
        if flag is None:
            raise
        raise InputError(flag, exc.value, exc.why) from None


def _run(args: argparse.Namespace) -> int:
    if args.budget_exponent is None:  # checked here, not by argparse, so that flags parse on their own
        raise InputError(
            "--budget-exponent", None, "is required: 1 (total stiffness) or 0.5 (similar sections)"
        )
    name, chain = chain_from_args(args)
    if not chain.is_straight:
        raise InputError("model", name, "the chain is bent: the design is for a straight chain's buckling")
    if args.robust is None and (args.stiffness_tolerance or args.length_tolerance):
        raise InputError("--stiffness-tolerance", args.stiffness_tolerance, "goes with --robust Q")
    if args.robust is not None and args.target_force is not None:
        raise InputError(
            "--robust", args.robust, "maximises a quantile for a budget: not with --target-force"
        )
    if args.robust is not None and args.seed < 0:
        raise InputError("--seed", args.seed, "must be a whole number >= 0")
    design = optimize_stiffness(
        chain,
        budget_exponent=args.budget_exponent,
        budget=args.budget,
        target_force=args.target_force,
        weights=args.weights,
        min_stiffness=args.min_stiffness,
        starts=args.starts,
    )
    robust = None
    if args.robust is not None:
        robust = robust_stiffness(
            chain,
            stiffness_tolerance=args.stiffness_tolerance,
            length_tolerance=args.length_tolerance,
            probability=args.robust,
            budget_exponent=args.budget_exponent,
            budget=args.budget,
            weights=args.weights,
            distribution=args.distribution,
            samples=args.samples,
            rng=args.seed,
        )
    ok = design.success and (robust is None or robust.success)
    if args.json:
        data: dict[str, object] = {"model": name, **design.to_dict()}
        if robust is not None:
            data["robust"] = robust.to_dict()
            data["status"] = max(int(design.status), int(robust.status))
        print(json_text(data))
        return 0 if ok else 1
    print(_table(name, design))
    if robust is not None:
        print(
            f"robust (quantile {robust.probability:g}, {robust.samples} samples): "
            + " ".join(f"{k:.6g}" for k in robust.joint_stiffness)
        )
        print(
            f"  quantile {robust.quantile_force:.6g} (uniform {robust.uniform_quantile:.6g}, deterministic "
            f"optimum {robust.deterministic_quantile:.6g}), nominal {robust.nominal_force:.6g}, "
            f"gain {robust.gain:.6g}"
        )
        if not robust.success:
            print(f"  status {int(robust.status)}: {robust.message}")
    return 0 if ok else 1


def _table(name: str, design: StiffnessDesign) -> str:
    p = design.budget_exponent
    what = (
        f"least budget for critical force {design.target_force:g}"
        if design.target_force is not None
        else f"largest critical force for budget {design.budget:.6g}"
    )
    lines = [f"{name}: stiffness allocation, {what} (sum c k^{p:g})", "  joint   stiffness     uniform"]
    for i, k in enumerate(design.joint_stiffness, 1):
        lines.append(f"  {i:>5}   {k:<12.6g}  {design.uniform_stiffness:.6g}")
    lines += [
        f"  critical force   {design.critical_force:.6g}  (uniform {design.uniform_force:.6g}, "
        f"gain {design.gain:.6g})",
        f"  budget           {design.budget:.6g}  (a uniform design needs {design.uniform_budget:.6g})",
        "  lowest forces    "
        + " ".join(f"{f:.6g}" for f in design.forces)
        + (f"  ({design.coalesced} coalesce)" if design.coalesced > 1 else ""),
        f"  status {int(design.status)}: {design.message}",
    ]
    return "\n".join(lines)
