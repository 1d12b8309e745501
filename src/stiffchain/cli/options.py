"""Command-line options shared by the subcommands that take a chain."""

from __future__ import annotations

import argparse
import math

from stiffchain.errors import InputError
from stiffchain.model.chain import TIP_CONDITIONS, Chain
from stiffchain.model.files import build_chain, load_model, one_value_reason
from stiffchain.model.limits import check_links, check_path_links
from stiffchain.model.reach import at_pinned_base, check_shortening

__all__ = ["add_chain_options", "chain_from_args", "check_dx_max"]

FLAG_NAMES = {
    "lengths": "--lengths",
    "links": "--links",
    "length": "--length",
    "stiffness": "--stiffness",
    "base_stiffness": "--base-stiffness",
    "initial_angles": "--initial-angles",
    "tip": "--tip",
}


def add_chain_options(parser: argparse.ArgumentParser, *, initial_angles: bool = False) -> None:
    """Add the model-file argument and the flags that describe a chain by hand."""
    parser.add_argument(
        "model",
        nargs="?",
        help="model file (.toml or .json) or the name of a bundled model, e.g. paper-four-link",
    )
    group = parser.add_argument_group("chain given by flags (instead of a model file)")
    group.add_argument(
        "--lengths",
        nargs="+",
        type=float,
        metavar="L",
        help="link lengths; one value stands for every link (needs --links)",
    )
    group.add_argument("--links", type=int, metavar="N", help="number of links of a uniform chain")
    group.add_argument("--length", type=float, metavar="L", help="length of every link (default 1)")
    group.add_argument(
        "--stiffness",
        nargs="+",
        type=float,
        metavar="K",
        help="joint stiffnesses, base joint first; one value stands for every joint",
    )
    group.add_argument(
        "--base-stiffness",
        type=float,
        metavar="K1",
        help="stiffness of the base joint, set apart (0 = pinned base)",
    )
    if initial_angles:
        group.add_argument(
            "--initial-angles",
            nargs="+",
            type=float,
            metavar="Q0",
            help="unloaded relative joint angles in radians; one value stands for "
            "every joint (default straight)",
        )
    group.add_argument(
        "--tip",
        choices=TIP_CONDITIONS,
        default=None,
        help="tip condition (default roller; overrides the model file)",
    )


def chain_from_args(args: argparse.Namespace, *, path: bool = False) -> tuple[str, Chain]:
    """The chain the user asked for and a name for it; errors name the flag.

    ``path``: the command follows a path, so the chain must lie within
    :data:`~stiffchain.model.limits.MAX_PATH_LINKS` (checked from the flags before anything is built).
    """
    flags = [
        f
        for f in ("lengths", "links", "length", "stiffness", "base_stiffness", "initial_angles")
        if getattr(args, f, None) is not None
    ]
    if args.model is not None:
        if flags:
            raise InputError(
                FLAG_NAMES[flags[0]], getattr(args, flags[0]), "give a model file or chain flags, not both"
            )
        model = load_model(args.model)
        chain = model.chain
        if path:
            check_path_links(f"{model.source}: links", chain.n)
        if args.tip is not None and args.tip != chain.tip:
            from dataclasses import replace

            chain = replace(chain, tip=args.tip)
        return model.name, chain
    if not flags:
        raise InputError("model", None, "give a model file, or --links/--lengths and --stiffness")
    lengths: list[float] | None = args.lengths
    links: int | None = args.links
    length: float | None = args.length
    if lengths is not None and len(lengths) == 1 and links is not None:
        length = lengths[0]
        lengths = None
    if lengths is None and links is None:
        raise InputError("--links", None, "give the number of links, or --lengths for each link")
    stiffness: list[float] | None = args.stiffness
    if stiffness is None:
        raise InputError(
            "--stiffness", None, "is required: give the joint stiffness (one value or one per joint)"
        )
    angles: list[float] | None = getattr(args, "initial_angles", None)
    check = check_path_links if path else check_links
    if links is not None:  # refused from the number alone, before any list is built
        check("--links", links)
        if links < 2 and (args.tip or "roller") == "roller":
            raise InputError("--links", links, "a chain with its tip on a roller needs at least two links")
    elif lengths is not None:
        check("--lengths", len(lengths))
    if lengths is None and len(stiffness) == 1 and (angles is None or len(angles) == 1):
        chain = _uniform(links, length, stiffness[0], args.base_stiffness, angles, args.tip or "roller")
    else:
        chain = build_chain(
            lengths=lengths,
            links=links,
            length=length,
            stiffness=stiffness[0] if len(stiffness) == 1 else stiffness,
            base_stiffness=args.base_stiffness,
            initial_angles=angles[0] if angles is not None and len(angles) == 1 else angles,
            tip=args.tip or "roller",
            names=FLAG_NAMES,
        )
    return f"chain of {chain.n} link{'s' if chain.n != 1 else ''}", chain


def _uniform(
    links: int | None,
    length: float | None,
    stiffness: float,
    base_stiffness: float | None,
    angles: list[float] | None,
    tip: str,
) -> Chain:
    """A uniform chain from flags in O(n) array operations (no Python list of n values)."""
    flags = {
        **FLAG_NAMES,
        "link_lengths": "--length",
        "joint_stiffness": "--stiffness",
        "length": "--length",
        "stiffness": "--stiffness",
    }
    try:
        return Chain.uniform(
            links,  # type: ignore[arg-type]
            length=1.0 if length is None else length,
            stiffness=stiffness,
            base_stiffness=base_stiffness,
            initial_angles=None if angles is None else angles[0],
            tip=tip,  # type: ignore[arg-type]
        )
    except InputError as exc:  # every value here is one number: shown as typed, without "entry 1 is"
        why = one_value_reason(exc.why)
        value = {"--length": length, "--stiffness": stiffness}.get(flags.get(exc.argument, ""), exc.value)
        raise InputError(flags.get(exc.argument, exc.argument), value, why) from None


def check_dx_max(chain: Chain, dx_max: float) -> float:
    """``--dx-max`` checked the same way by every command that follows a path: finite, nonzero and
    within the chain's reach (:func:`~stiffchain.model.reach.check_shortening`); the pinned base is allowed
    here, commands leave that one point out."""
    if not math.isfinite(dx_max) or dx_max == 0:
        raise InputError("--dx-max", dx_max, "must be finite and nonzero")
    if not at_pinned_base(chain, dx_max):
        check_shortening(chain, dx_max, "--dx-max")
    return float(dx_max)
