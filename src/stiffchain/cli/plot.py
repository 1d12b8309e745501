"""``stiffchain plot``: a chain's force-deflection curve, shapes, modes and energy map, as images.

Everything is computed and drawn first, then written to a temporary folder next to
``--out`` and moved into place, so bad input or a failed solve leaves nothing behind.
"""

from __future__ import annotations

import argparse
import io
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from stiffchain.continuation import buckled_branches, curve
from stiffchain.continuation.followed_curve import default_dx_max
from stiffchain.continuation.loaded import load_path
from stiffchain.critical.modes import buckling, mode_count
from stiffchain.errors import ConvergenceError, InputError
from stiffchain.model.chain import Chain
from stiffchain.model.kinematics import joint_positions
from stiffchain.output import check_target, write_file
from stiffchain.paper.branches import merge_mirror_pairs
from stiffchain.paper.recorder import new_figure
from stiffchain.plotting import (
    plot_compliance_ellipses,
    plot_energy_map,
    plot_force_deflection,
    plot_mode_shapes,
    plot_shapes,
    thin,
    units_caption,
)
from stiffchain.results import Branch
from stiffchain.search.energy_map import energy_map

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

FORMATS = ("png", "svg", "pdf")


def register(sub: Any) -> None:
    """Add the ``plot`` parser to the subcommand set ``sub``."""
    parser = sub.add_parser(
        "plot",
        help="draw a chain's force-deflection curve, shapes, buckling modes and energy map",
        description="Draw, for a model file or a chain given by flags: the force-deflection curve "
        "(stable solid, unstable dashed, events marked), the shape evolution along it, the buckling "
        "modes (straight chains) and the energy map (three- and four-link chains); with --control "
        "force and loads, the tip's compliance ellipses along the load-controlled path.",
    )
    add_chain_options(parser, initial_angles=True)
    add_load_arguments(parser)
    register_force_arguments(parser)
    parser.add_argument("--out", required=True, metavar="DIR", help="folder for the images (created)")
    parser.add_argument(
        "--dx-max",
        type=float,
        metavar="D",
        help="largest tip shortening of the curve (default half the chain length, as for curve)",
    )
    parser.add_argument(
        "--points",
        type=int,
        default=41,
        metavar="N",
        help="points solved exactly along the followed path of a bent chain (default 41); "
        "events and the straight chain's branches are traced by continuation",
    )
    parser.add_argument(
        "--map-dx",
        type=float,
        metavar="D",
        help="tip shortening of the energy map (default half of --dx-max)",
    )
    parser.add_argument("--format", choices=FORMATS, default="png", help="image format (default png)")
    parser.add_argument("--dpi", type=int, default=120, help="resolution of raster images (default 120)")
    parser.set_defaults(handler=run)


def _check(args: argparse.Namespace, chain: Chain) -> tuple[float, float]:
    dx_max = check_dx_max(chain, args.dx_max if args.dx_max is not None else default_dx_max(chain))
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
    if args.out and not out.absolute().parent.is_dir():  # the folder is made, its parent is not
        raise InputError("--out", args.out, f"folder {str(out.absolute().parent)!r} does not exist")
    return float(dx_max), float(map_dx)


def _figure() -> tuple[Any, Any]:
    fig, axes = new_figure(size=(6.4, 4.6))
    return fig, axes[0, 0]


ELLIPSES = 12  # compliance ellipses drawn along a path (evenly thinned)
FRAME = 3.0  # the force axis ends at 3x the largest critical force (the report's Fig. 7: 8 k/L at 2.3x)
PLOTTED_MODES = 3  # buckled branches drawn for a straight chain (both signs of each)


def _paths(chain: Chain, dx_max: float, points: int) -> list[Branch]:
    """The branches to draw: the lowest buckled branches of a straight chain, else its followed path."""
    if chain.is_straight:
        modes = min(PLOTTED_MODES, mode_count(chain))
        return merge_mirror_pairs(buckled_branches(chain, modes=modes, dx_max=dx_max))
    return [curve(chain, dx_max=dx_max, points=points)]


def run(args: argparse.Namespace) -> int:
    """Compute and draw everything, then write the images; print their paths."""
    name, chain = chain_from_args(args, path=True)
    if args.control == "force":
        return _run_force(args, name, chain)
    refuse_loads(args, "plot")
    dx_max, map_dx = _check(args, chain)
    stem = Path(name).stem.replace(" ", "-")
    figures: dict[str, Any] = {}
    scale_notes: dict[Any, float] = {}  # figure -> the scale of its compliance ellipses
    skipped: list[str] = []
    if chain.tip == "roller":
        branches = _paths(chain, dx_max, args.points)
        if not any(len(b.points) > 1 for b in branches):  # nothing to draw: say why, never an empty figure
            raise ConvergenceError(
                "no force-deflection curve to draw: " + "; ".join(dict.fromkeys(b.message for b in branches))
            )
        fig, ax = _figure()
        plot_force_deflection(branches, ax=ax, frame=FRAME)
        ax.set_title(f"{name}: force-deflection (continuation)", fontsize=10)
        figures["force-deflection"] = fig
        fy = max((abs(p.fy) for b in branches for p in b.points), default=0.0)
        fx = max((abs(p.fx) for b in branches for p in b.points), default=0.0)
        if fy <= 1e-9 * fx:  # a pinned base and the roller line through it: fy = 0 by moments
            why = " (moments about the pinned base)" if chain.joint_stiffness[0] == 0 else ""
            skipped.append(f"lateral force: it is zero along the whole path{why}")
        else:
            fig, ax = _figure()
            plot_force_deflection(branches, ax=ax, component="fy", frame=FRAME)
            ax.set_title(f"{name}: lateral force (continuation)", fontsize=10)
            figures["lateral-force"] = fig
        main = next((b for b in branches if b.points and b.points[-1].stable), branches[0])
        fig, ax = _figure()
        plot_shapes(thin(main.points, 10), ax=ax)
        ax.set_title(f"{name}: shapes along '{main.label}'", fontsize=10)
        figures["shapes"] = fig
        held = [p for p in thin(main.points, ELLIPSES) if getattr(p, "stiffness_matrix", None) is not None]
        if held:  # the path's points carry their loaded stiffness
            fig, ax = _figure()
            plot_compliance_ellipses(
                [joint_positions(chain.link_lengths, p.joint_angles)[-1] for p in held],
                [_compliance(np.asarray(p.stiffness_matrix)) for p in held],
                [p.stable for p in held],
                chain=chain,
                shapes=[joint_positions(chain.link_lengths, p.joint_angles) for p in held],
                path=[joint_positions(chain.link_lengths, p.joint_angles)[-1] for p in main.points],
                ax=ax,
            )
            ax.set_title(f"{name}: tip compliance ellipses along '{main.label}'", fontsize=10)
            figures["compliance"] = fig
            scale_notes[fig] = ax.compliance_scale
    else:
        skipped.append("force-deflection and shapes: path following needs the tip on a roller (--tip roller)")
    if chain.is_straight:
        fig, ax = _figure()
        plot_mode_shapes(buckling(chain, modes=min(chain.n - (chain.tip == "roller"), 6)), ax=ax)
        figures["modes"] = fig
    else:
        skipped.append("buckling modes: the chain is not straight")
    if chain.n in (3, 4) and chain.tip == "roller":
        if chain.n == 3:  # E(dx, phi): one energy curve per shortening (the paper's Fig. 9)
            emap = energy_map(chain, dx=tuple(sorted((0.0, dx_max))), coordinates="dx-phi")
            title = f"{name}: energy over shortening and base angle"
        else:
            emap = energy_map(chain, dx=map_dx)
            title = f"{name}: energy map at dx = {map_dx:g}"
        fig, ax = _figure()
        plot_energy_map(emap, ax=ax)
        ax.set_title(title, fontsize=10)
        figures["energy-map"] = fig
    else:
        skipped.append("energy map: only for three- and four-link chains on a roller")
    for fig in figures.values():  # every image says what its units are, and all use the same ones
        note = f"\n{_ellipse_note(scale_notes[fig])}" if fig in scale_notes else ""
        fig.supxlabel(units_caption(chain) + note, fontsize=8, color="0.3")
    if args.out == "":
        raise InputError("--out", "", "give a folder name ('.' for the current folder)")
    written = _write(Path(args.out), stem, figures, args.format, args.dpi)
    for path in written:
        print(path)
    for line in skipped:
        print(f"stiffchain plot: skipped {line}", file=sys.stderr)
    return 0


def _ellipse_note(scale: float) -> str:
    return f"ellipses: tip displacements d with d^T K d = 1, drawn {scale:.3g} x their size"


def _compliance(stiffness: np.ndarray) -> np.ndarray | None:
    """The 2x2 compliance of a stiffness matrix: zero along a rigid (infinite) direction, None if singular."""
    finite = np.isfinite(np.diag(stiffness))
    out = np.zeros((2, 2))
    if finite.any():
        block = stiffness[np.ix_(finite, finite)]
        if not np.all(np.isfinite(block)) or abs(np.linalg.det(block)) <= 1e-12 * np.max(np.abs(block)) ** 2:
            return None
        out[np.ix_(finite, finite)] = np.linalg.inv(block)
    return out


def _run_force(args: argparse.Namespace, name: str, chain: Chain) -> int:
    """``--control force``: the compliance ellipses along the load-controlled path."""
    for attr, flag in (("dx_max", "--dx-max"), ("map_dx", "--map-dx")):
        if getattr(args, attr, None) is not None:
            raise InputError(flag, getattr(args, attr), "goes with --control displacement (the default)")
    if args.dpi < 20 or args.dpi > 1200:
        raise InputError("--dpi", args.dpi, "must be from 20 to 1200")
    out = Path(args.out)
    if args.out == "":
        raise InputError("--out", "", "give a folder name ('.' for the current folder)")
    if out.exists() and not out.is_dir():
        raise InputError("--out", args.out, "exists and is not a folder")
    if not out.absolute().parent.is_dir():
        raise InputError("--out", args.out, f"folder {str(out.absolute().parent)!r} does not exist")
    case, load_max, steps = force_control(args, chain)
    with solver_errors(args):
        path = load_path(chain, case, load_max=load_max, steps=steps)
    if path.status != 0:
        raise ConvergenceError(f"the load-controlled path is uncertain, nothing drawn: {path.message}")
    shown = [p for p in thin(path.points, ELLIPSES) if p.stiffness is not None]
    if not shown:
        raise ConvergenceError("no point of the load-controlled path carries its stiffness: nothing to draw")
    fig, ax = _figure()
    plot_compliance_ellipses(
        [p.tip for p in shown],
        [p.stiffness.compliance if p.stiffness is not None else None for p in shown],
        [p.stable for p in shown],
        chain=chain,
        shapes=[joint_positions(chain.link_lengths + p.extensions, p.joint_angles) for p in shown],
        path=[p.tip for p in path.points],
        ax=ax,
    )
    ax.set_title(f"{name}: tip compliance ellipses, load factor 0 to {load_max:g}", fontsize=10)
    fig.supxlabel(
        f"{units_caption(chain)}\n{_ellipse_note(ax.compliance_scale)}",
        fontsize=8,
        color="0.3",
    )
    stem = Path(name).stem.replace(" ", "-")
    for path_out in _write(out, stem, {"compliance": fig}, args.format, args.dpi):
        print(path_out)
    print("stiffchain plot: --control force draws the compliance ellipses only", file=sys.stderr)
    return 0


def _write(out: Path, stem: str, figures: dict[str, Any], fmt: str, dpi: int) -> list[Path]:
    """Render every figure first, then write each file atomically (:func:`~stiffchain.output.write_file`)."""
    rendered = {}
    for kind, fig in figures.items():
        image = io.BytesIO()
        fig.savefig(image, format=fmt, dpi=dpi)
        rendered[f"{stem}-{kind}.{fmt}"] = image.getvalue()
    out = out.absolute()
    out.mkdir(exist_ok=True)
    for name in rendered:  # every target checked before the first is written
        check_target(out / name, "--out")
    return [write_file(out / name, data, argument="--out") for name, data in rendered.items()]
