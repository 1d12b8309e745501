"""``stiffchain equilibrium``: the state a chain reaches when its loads are applied from rest.

The loads of the flags (over the model file's ``[load]`` table) are scaled by a load factor
that grows from 0 to 1 (:func:`~stiffchain.continuation.loaded.loaded_equilibrium`): where
the chain loses stability on the way it goes on along the stable branch, or snaps to the
state it lands on, so the answer is the loaded chain's history, not any equilibrium.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

from stiffchain.continuation.loaded import loaded_equilibrium
from stiffchain.errors import InputError
from stiffchain.mechanics.loading import LoadCase
from stiffchain.model.chain import Chain
from stiffchain.model.limits import MAX_POINTS
from stiffchain.output import json_text
from stiffchain.results import LoadedState

from .options import (
    add_chain_options,
    add_load_arguments,
    chain_from_args,
    check_has_loads,
    load_case_from_args,
    solver_errors,
)

__all__ = ["case_dict", "chain_dict", "describe_case", "register", "run"]

DEFAULT_STEPS = 50  # nominal load steps from 0 to the full load
SHOWN_ANGLES = 12  # the table lists the joint angles of chains up to this many links


def register(sub: Any) -> None:
    """Add the ``equilibrium`` parser to the subcommand set ``sub``."""
    parser = sub.add_parser(
        "equilibrium",
        help="the stable state reached by loading the chain from rest, with its loaded stiffness",
        description="Load the unloaded chain by tip force, moment and gravity (scaled together from 0 "
        "to 1) with its tip free, on a roller, pinned or clamped, and report the stable state it "
        "reaches: tip position and angle, joint angles, stability, and the loaded tip stiffness "
        "(stiffness_matrix = d(applied tip force)/d(tip position), the tip free to rotate; "
        "stiffness_matrix_3 over (x, y, tip angle)) with its compliance and principal directions. "
        "tip_force is the applied tip force plus the reaction of the tip condition (a tip mass's "
        "weight is not in it); a clamped tip also reports reaction_moment.  The JSON's load_case.tip "
        "is the tip condition used (the chain's own tip setting is left out).  "
        "Angles are radians; forces are applied to the tip in the base frame.",
    )
    add_chain_options(parser, initial_angles=True)
    add_load_arguments(parser)
    parser.add_argument(
        "--steps",
        type=int,
        default=DEFAULT_STEPS,
        metavar="N",
        help=f"nominal load steps from rest to the full load (default {DEFAULT_STEPS}); steps "
        "shorten where the path turns",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Solve and print; return 0 for a state whose every check passed, else 1."""
    name, chain = chain_from_args(args, path=True)
    case = load_case_from_args(args, chain)
    check_has_loads(case)
    if isinstance(args.steps, bool) or not 1 <= args.steps <= MAX_POINTS:
        raise InputError("--steps", args.steps, f"must be a whole number from 1 to {MAX_POINTS:,}")
    with solver_errors(args):
        state = loaded_equilibrium(chain, case, steps=args.steps)
    if args.json:
        data = {"model": name, "chain": chain_dict(chain), "load_case": case_dict(case), **state.to_dict()}
        print(json_text(data, indent=2))
    else:
        print(_text(name, chain, case, state))
    return 0 if state.status == 0 else 1


def chain_dict(chain: Chain) -> dict[str, object]:
    """The chain as JSON data without its ``tip``: the load commands use the load case's tip
    condition (``load_case.tip``), and a second, different ``tip`` beside it would contradict it."""
    return {key: value for key, value in chain.to_dict().items() if key != "tip"}


def case_dict(case: LoadCase) -> dict[str, object]:
    """The load case as JSON data: the tip condition with what it holds, and every load."""
    out: dict[str, object] = {"tip": case.tip}
    point = None if case.point is None else case.point.tolist()  # None: the unloaded tip
    if case.tip == "roller":
        out.update(point=point, roller_angle=case.roller_angle)
    elif case.tip in ("pinned", "clamped"):
        out["point"] = point
        if case.tip == "clamped":
            out["tip_angle"] = case.tip_angle
    out.update(
        force=case.force.tolist(),
        moment=case.moment,
        gravity=case.gravity.tolist(),
        link_mass=case.link_mass.tolist(),
        joint_mass=case.joint_mass.tolist(),
        tip_mass=case.tip_mass,
    )
    return out


def describe_case(case: LoadCase) -> str:
    """One line: how the tip is held and the loads that are not zero."""
    at = "the unloaded tip" if case.point is None else f"({_g(case.point[0])}, {_g(case.point[1])})"
    tip = {
        "free": "tip free",
        "roller": f"tip on a roller through {at} at {_g(case.roller_angle)} rad",
        "pinned": f"tip pinned at {at}",
        "clamped": f"tip clamped at {at}, angle "
        + ("the unloaded one" if case.tip_angle is None else f"{_g(case.tip_angle)} rad"),
    }[case.tip]
    loads = []
    if case.force.any():
        loads.append(f"force ({_g(case.force[0])}, {_g(case.force[1])})")
    if case.moment:
        loads.append(f"moment {_g(case.moment)}")
    if case.gravity.any():
        masses = []
        if case.link_mass.any():
            masses.append("links " + _masses(case.link_mass))
        if case.joint_mass.any():
            masses.append("joints " + _masses(case.joint_mass))
        if case.tip_mass:
            masses.append(f"tip {_g(case.tip_mass)}")
        loads.append(f"gravity ({_g(case.gravity[0])}, {_g(case.gravity[1])}) on masses: {', '.join(masses)}")
    return f"{tip}; loads: {'; '.join(loads) if loads else 'none'}"


def _masses(values: np.ndarray) -> str:
    if values.size == 1 or np.all(values == values[0]):
        return f"{_g(values[0])} each"
    return f"{values.size} values, {_g(values.min())} to {_g(values.max())}"


def _g(value: float, digits: int = 6) -> str:
    """A number for the table: ``inf`` as such, no negative zero."""
    value = float(value)
    if not math.isfinite(value):
        return "inf" if value > 0 else ("-inf" if value < 0 else "nan")
    return f"{value + 0.0:.{digits}g}"


def _matrix_lines(label: str, matrix: np.ndarray | None, why_missing: str) -> list[str]:
    if matrix is None:
        return [f"{label}: none ({why_missing})"]
    rows = ["  [" + "  ".join(f"{_g(v, 8):>14}" for v in row) + " ]" for row in np.asarray(matrix)]
    return [f"{label}:", *rows]


def _text(name: str, chain: Chain, case: LoadCase, state: LoadedState) -> str:
    """The readable form: the state, its stability and its loaded stiffness."""
    size = "" if name.startswith("chain of") else f"{chain.n} link{'s' if chain.n != 1 else ''}, "
    lines = [
        f"{name}: {size}total length {_g(chain.total_length)}",
        describe_case(case),
        "",
        f"load factor      {_g(state.load_factor)}",
        f"tip position     x = {_g(state.tip[0], 10)}, y = {_g(state.tip[1], 10)}",
        f"tip angle        {_g(state.tip_angle, 10)} rad",
        f"tip force        ({_g(state.tip_force[0], 8)}, {_g(state.tip_force[1], 8)}) "
        "(applied tip force and reaction; a tip mass's weight is not in it)",
        *(
            []
            if state.reaction_moment is None
            else [f"reaction moment  {_g(state.reaction_moment, 8)} (of the clamp, counter-clockwise)"]
        ),
        f"stable           {'yes' if state.stable else 'no'} (stability index {state.index}, smallest "
        f"eigenvalue {_g(state.min_eigenvalue, 4)})",
        f"residual         {state.residual:.1e}",
    ]
    if chain.n <= SHOWN_ANGLES:
        lines.append("joint angles     " + " ".join(_g(q, 6) for q in state.joint_angles) + " (rad)")
    else:
        q = state.joint_angles
        lines.append(f"joint angles     {chain.n} values, {_g(q.min())} to {_g(q.max())} rad (all in --json)")
    if not chain.axially_rigid:
        lines.append(f"extensions       largest {_g(float(np.max(np.abs(state.extensions))))}")
    lines.append("")
    k = state.stiffness
    if k is None:
        lines.append("stiffness: not computed")
    else:
        lines += _matrix_lines(
            "stiffness matrix d(tip force)/d(tip position), tip free to rotate", k.matrix, "not computed"
        )
        lines += _matrix_lines("compliance matrix", k.compliance, "the stiffness is singular here")
        weak, strong = k.principal_stiffness
        d = k.principal_directions
        lines.append(
            f"principal stiffness {_g(weak)} along ({_g(d[0, 0], 4)}, {_g(d[1, 0], 4)}) (weakest), "
            f"{_g(strong)} along ({_g(d[0, 1], 4)}, {_g(d[1, 1], 4)})"
        )
        lines += _matrix_lines("stiffness matrix over (x, y, tip angle)", k.matrix_3, "not computed")
    lines.append("")
    lines.append(f"{'status 0: ' if state.status == 0 else 'warning: '}{state.message}")
    return "\n".join(lines)
