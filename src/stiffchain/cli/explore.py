"""``stiffchain explore``: one self-contained interactive HTML page for a chain (:mod:`stiffchain.explorer`).

A slider moves along the path (the tip shortening of a roller chain, or the load factor
with ``--control force``) and with it the drawn chain, a marker on the force-deflection and
stiffness curves and, for three- and four-link chains, the energy map.  The page is
computed first and written atomically, so bad input or a failed solve leaves nothing.
"""

from __future__ import annotations

import argparse
from typing import Any

from stiffchain.continuation.followed_curve import default_dx_max
from stiffchain.errors import InputError
from stiffchain.explorer import explore, explorer_page
from stiffchain.output import check_target, write_file

from .load_curve import force_control, register_force_arguments
from .options import (
    add_chain_options,
    add_load_arguments,
    chain_from_args,
    check_dx_max,
    refuse_loads,
    solver_errors,
)

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Add the ``explore`` parser to the subcommand set ``sub``."""
    parser = sub.add_parser(
        "explore",
        help="write an interactive HTML page: a slider along the path moves the chain and the curves",
        description="Write one self-contained HTML page (Plotly inlined: works offline from a file) for "
        "a model file or a chain given by flags: a slider over the path (the tip shortening, or the "
        "load factor with --control force) moves the drawn chain and a marker along the force-deflection "
        "and stiffness curves; stable states blue, unstable red, events marked; the buckling modes of a "
        "straight chain; the energy map of a three- or four-link chain at the slider's position.",
    )
    add_chain_options(parser, initial_angles=True)
    add_load_arguments(parser)
    register_force_arguments(parser)
    parser.add_argument("--out", required=True, metavar="PAGE.html", help="the page to write")
    parser.add_argument(
        "--dx-max",
        type=float,
        metavar="D",
        help="largest tip shortening (default half the chain length, as for curve)",
    )
    parser.add_argument(
        "--points",
        type=int,
        default=41,
        metavar="N",
        help="slider positions along the shortening (default 41)",
    )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Compute the page, write it, print its path."""
    target = check_target(args.out, "--out")
    name, chain = chain_from_args(args, path=True)
    model = getattr(args, "model_file", None)
    description = model.description if model is not None else ""
    if args.control == "force":
        if args.dx_max is not None:
            raise InputError("--dx-max", args.dx_max, "goes with --control displacement (the default)")
        case, load_max, steps = force_control(args, chain)
        with solver_errors(args):
            data = explore(chain, case, name=name, description=description, load_max=load_max, steps=steps)
    else:
        refuse_loads(args, "explore")
        if chain.tip != "roller":
            raise InputError(
                "--tip", chain.tip, "the shortening path needs a roller tip (or --control force)"
            )
        dx_max = check_dx_max(chain, args.dx_max if args.dx_max is not None else default_dx_max(chain))
        if not 3 <= args.points <= 2000:
            raise InputError("--points", args.points, "must be a whole number from 3 to 2000")
        with solver_errors(args):
            data = explore(chain, name=name, description=description, dx_max=dx_max, points=args.points)
    print(write_file(target, explorer_page(data), argument="--out"))
    return 0
