"""``stiffchain plot``: a chain's force-deflection curve, shapes, modes and energy map, as images.

Everything is computed and drawn first, then written to a temporary folder next to
``--out`` and moved into place, so bad input or a failed solve leaves nothing behind.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..model import Chain
from .options import add_chain_options, chain_from_args

__all__ = ["register", "run"]

FORMATS = ("png", "svg", "pdf")


def register(sub: Any) -> None:
    """Add the ``plot`` parser to the subcommand set ``sub``."""
    parser = sub.add_parser(
        "plot",
        help="draw a chain's force-deflection curve, shapes, buckling modes and energy map",
        description="Draw, for a model file or a chain given by flags: the force-deflection curve "
        "(stable solid, unstable dashed, events marked), the shape evolution along it, the buckling "
        "modes (straight chains) and the energy map (three- and four-link chains).",
    )
    add_chain_options(parser, initial_angles=True)
    parser.add_argument("--out", required=True, metavar="DIR", help="folder for the images (created)")
    parser.add_argument("--dx-max", type=float, metavar="D",
                        help="largest tip shortening of the curve (default 0.3 of the chain length)")
    parser.add_argument("--points", type=int, default=41, metavar="N",
                        help="shortenings on the curve when it is built from equilibria (default 41)")
    parser.add_argument("--map-dx", type=float, metavar="D",
                        help="tip shortening of the energy map (default half of --dx-max)")
    parser.add_argument("--format", choices=FORMATS, default="png", help="image format (default png)")
    parser.add_argument("--dpi", type=int, default=120, help="resolution of raster images (default 120)")
    parser.set_defaults(handler=run)


def _check(args: argparse.Namespace, chain: Chain) -> tuple[float, float]:
    dx_max = args.dx_max if args.dx_max is not None else 0.3 * chain.total_length
    if not math.isfinite(dx_max) or dx_max == 0 or abs(dx_max) >= chain.total_length:
        raise InputError("--dx-max", args.dx_max,
                         f"must be finite, nonzero and less than the chain length {chain.total_length:g}")
    map_dx = args.map_dx if args.map_dx is not None else 0.5 * dx_max
    if not math.isfinite(map_dx) or abs(map_dx) > chain.total_length:
        raise InputError("--map-dx", args.map_dx, "must be finite and within the chain length")
    if args.points < 3 or args.points > 2000:
        raise InputError("--points", args.points, "must be a whole number from 3 to 2000")
    if args.dpi < 20 or args.dpi > 1200:
        raise InputError("--dpi", args.dpi, "must be from 20 to 1200")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError("--out", args.out, "exists and is not a folder")
    return float(dx_max), float(map_dx)


def _figure() -> tuple[Any, Any]:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.6), layout="constrained")
    return fig, fig.add_subplot()


def _paths(chain: Chain, dx_max: float, points: int) -> tuple[list[Any], str]:
    """The branches to draw and how they were obtained; empty when no solver can give them."""
    from ..reproduce import NotAvailable, merge_mirror_pairs, solver_function

    try:
        if chain.is_straight and chain.tip == "roller":
            buckled = solver_function("continuation", "buckled_branches")
            return merge_mirror_pairs(buckled(chain, dx_max=dx_max)), "continuation"
        return [solver_function("continuation", "trace_path")(chain, dx_max=dx_max)], "continuation"
    except NotAvailable as first:
        if chain.tip == "roller" and chain.n <= 5:
            try:
                path = solver_function("equilibria", "global_path")
            except NotAvailable:
                raise first from None
            start = dx_max / points if chain.is_straight else 0.0  # the straight chain is singular at 0
            return [path(chain, np.linspace(start, dx_max, points))], "global minimum"
        raise


def run(args: argparse.Namespace) -> int:
    """Compute and draw everything, then write the images; print their paths."""
    from ..plotting import plot_energy_map, plot_force_deflection, plot_mode_shapes, plot_shapes, thin
    from ..reproduce import NotAvailable, solver_function

    name, chain = chain_from_args(args)
    dx_max, map_dx = _check(args, chain)
    stem = Path(name).stem.replace(" ", "-")
    figures: dict[str, Any] = {}
    skipped: list[str] = []
    try:
        if chain.tip != "roller":
            raise NotAvailable("path following needs the tip on a roller (--tip roller)")
        branches, how = _paths(chain, dx_max, args.points)
        fig, ax = _figure()
        plot_force_deflection(branches, ax=ax)
        ax.set_title(f"{name}: force-deflection ({how})", fontsize=10)
        figures["force-deflection"] = fig
        fig, ax = _figure()
        plot_force_deflection(branches, ax=ax, component="fy")
        ax.set_title(f"{name}: lateral force ({how})", fontsize=10)
        figures["lateral-force"] = fig
        main = next((b for b in branches if b.points and b.points[-1].stable), branches[0])
        fig, ax = _figure()
        plot_shapes(thin(main.points, 10), ax=ax)
        ax.set_title(f"{name}: shapes along '{main.label}'", fontsize=10)
        figures["shapes"] = fig
    except NotAvailable as exc:
        skipped.append(f"force-deflection and shapes: {exc}")
    if chain.is_straight:
        from ..buckling import buckling

        fig, ax = _figure()
        plot_mode_shapes(buckling(chain, modes=min(chain.n - (chain.tip == "roller"), 6)), ax=ax)
        figures["modes"] = fig
    else:
        skipped.append("buckling modes: the chain is not straight")
    if chain.n in (3, 4) and chain.tip == "roller":
        try:
            make = solver_function("energy_map", "energy_map")
            if chain.n == 3:  # E(dx, phi): one energy curve per shortening (the paper's Fig. 9)
                emap = make(chain, dx=tuple(sorted((0.0, dx_max))), coordinates="dx-phi")
                title = f"{name}: energy over shortening and base angle"
            else:
                emap = make(chain, dx=map_dx)
                title = f"{name}: energy map at dx = {map_dx:g}"
            fig, ax = _figure()
            plot_energy_map(emap, ax=ax)
            ax.set_title(title, fontsize=10)
            figures["energy-map"] = fig
        except NotAvailable as exc:
            skipped.append(f"energy map: {exc}")
    else:
        skipped.append("energy map: only for three- and four-link chains on a roller")
    written = _write(Path(args.out), stem, figures, args.format, args.dpi)
    for path in written:
        print(path)
    for line in skipped:
        print(f"stiffchain plot: skipped {line}", file=sys.stderr)
    return 0


def _write(out: Path, stem: str, figures: dict[str, Any], fmt: str, dpi: int) -> list[Path]:
    out = out.absolute()
    out.parent.mkdir(parents=True, exist_ok=True)
    build = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    try:
        names = []
        for kind, fig in figures.items():
            name = f"{stem}-{kind}.{fmt}"
            fig.savefig(build / name, dpi=dpi)
            names.append(name)
        out.mkdir(exist_ok=True)
        for name in names:
            os.replace(build / name, out / name)
    finally:
        shutil.rmtree(build, ignore_errors=True)
    return [out / name for name in names]
