"""Command-line options shared by the subcommands that take a chain, and its loads.

Angles on the command line are radians, as everywhere in stiffchain (``--initial-angles``,
``--roller-angle``, ``--tip-angle``).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import replace
from typing import Any, cast

import numpy as np

from stiffchain.errors import InputError
from stiffchain.mechanics.loading import LoadCase
from stiffchain.model.chain import TIP_CONDITIONS, Chain, TipCondition
from stiffchain.model.files import (
    TIP_SUPPORTS,
    LoadSpec,
    ModelFile,
    build_chain,
    load_model,
    one_value_reason,
)
from stiffchain.model.kinematics import unloaded_tip
from stiffchain.model.limits import check_links, check_path_links
from stiffchain.model.reach import at_pinned_base, check_shortening

__all__ = [
    "LOAD_FLAGS",
    "add_chain_options",
    "add_load_arguments",
    "chain_from_args",
    "check_dx_max",
    "check_has_loads",
    "load_case_from_args",
    "load_flags_given",
    "refuse_loads",
    "solver_errors",
]

#: The flag of each load argument (``args`` attribute -> flag), for messages.
LOAD_FLAGS = {
    "force": "--force",
    "moment": "--moment",
    "gravity": "--gravity",
    "link_mass": "--link-mass",
    "joint_mass": "--joint-mass",
    "tip_mass": "--tip-mass",
    "roller_angle": "--roller-angle",
    "tip_point": "--at",
    "tip_angle": "--tip-angle",
}
#: Flags of load control (besides the loads) that displacement control has no use for.
FORCE_FLAGS = {"load_max": "--load-max", "steps": "--steps"}
#: Why displacement control refuses a load, a held tip or a load-control flag.
LOAD_CONTROL_ONLY = "goes with --control force (a load-controlled path)"
REACH_SLACK = 1e-9  # a held point this close (relative to the length) to the edge of the reach is at it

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
        args.model_file = model  # for load_case_from_args: the file's [load] table and tip
        _check_served(args, model)
        tip = _chain_tip(args.tip)
        if tip is not None and (tip != chain.tip or args.tip != chain.support):
            try:
                chain = replace(chain, tip=tip, support=args.tip)  # checked for the asked tip
            except InputError as exc:  # the file's chain under the asked tip: a mechanism, too short
                raise InputError("--tip", args.tip, f"{exc.why} ({model.source})") from None
        return model.name, _with_axial(args, chain)
    args.model_file = None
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
        if links < 2 and (args.tip or "roller") in ("roller", "pinned", "clamped"):
            held = "on a roller" if (args.tip or "roller") == "roller" else args.tip
            raise InputError("--links", links, f"a chain with its tip {held} needs at least two links")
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
    return f"chain of {chain.n} link{'s' if chain.n != 1 else ''}", _with_axial(args, chain)


def _chain_tip(tip: str | None) -> TipCondition | None:
    """The ``Chain.tip`` that stands for a tip condition: a pinned or clamped tip is held like a roller's."""
    return None if tip is None else cast(TipCondition, tip if tip in TIP_CONDITIONS else "roller")


def _takes_loads(args: argparse.Namespace) -> bool:
    return hasattr(args, "point_flag")


def _load_value(args: argparse.Namespace, attr: str) -> Any:
    """The value of a load flag by its :data:`LOAD_FLAGS` key (the held point is under its flag's name)."""
    if attr == "tip_point":
        attr = getattr(args, "point_flag", "--at").lstrip("-").replace("-", "_")
    return getattr(args, attr, None)


def load_flags_given(args: argparse.Namespace) -> dict[str, Any]:
    """Every load, axial-spring and tip-detail flag given on the command line: ``{flag: value}``."""
    flags = dict(
        LOAD_FLAGS, tip_point=getattr(args, "point_flag", "--at"), axial_stiffness="--axial-stiffness"
    )
    return {
        flag: _load_value(args, attr) for attr, flag in flags.items() if _load_value(args, attr) is not None
    }


def _check_served(args: argparse.Namespace, model: ModelFile) -> None:
    """Refuse a model file's loads or held tip in a command that takes no loads (they would be ignored)."""
    if _takes_loads(args):
        return
    spec = model.load
    if spec.tip in ("pinned", "clamped") and args.tip is None:
        raise InputError(
            f"{model.source}: tip",
            spec.tip,
            f"stiffchain {args.command} serves a tip on a roller or free (give --tip roller or --tip free)",
        )
    given = spec.load_table()
    if given:
        raise InputError(
            f"{model.source}: load",
            None,
            f"stiffchain {args.command} takes no loads (the [load] table gives {', '.join(given)}); "
            "use stiffchain equilibrium or curve --control force",
        )


def _with_axial(args: argparse.Namespace, chain: Chain) -> Chain:
    """``chain`` with the axial springs of ``--axial-stiffness`` (they override the model file's)."""
    axial: list[float] | None = getattr(args, "axial_stiffness", None)
    if axial is None:
        return chain
    values = _per_entry("--axial-stiffness", axial, chain.n, "link")
    if not np.all(values > 0):
        raise InputError("--axial-stiffness", _shown(axial), "must be positive (omit it for rigid links)")
    try:
        return replace(chain, axial_stiffness=values)
    except InputError as exc:
        raise InputError("--axial-stiffness", _shown(axial), one_value_reason(exc.why)) from None


def add_load_arguments(parser: argparse.ArgumentParser, *, point_flag: str = "--at") -> None:
    """Add the load flags and the tip conditions of :class:`~stiffchain.mechanics.loading.LoadCase`.

    Widens the ``--tip`` of :func:`add_chain_options` (call that first) to every tip condition.
    ``point_flag`` names the flag of the held point (``curve`` has its own ``--at``).  Every
    flag defaults to ``None``: not given, so the model file's ``[load]`` table decides.
    """
    tip = parser._option_string_actions.get("--tip")  # the chain option, widened to every tip condition
    if tip is None:
        raise RuntimeError("add_chain_options must come before add_load_arguments")
    tip.choices = TIP_SUPPORTS
    tip.help = (
        "tip condition: free, roller (on a line through the unloaded tip, --roller-angle), pinned "
        "(held at a point, --at), clamped (held at a point and angle, --tip-angle); overrides the "
        "model file (default its tip, else roller)"
    ).replace("--at", point_flag)
    group = parser.add_argument_group(
        "loads (dead, in the base frame, all scaled by one load factor; they override the model "
        "file's [load] table)"
    )
    group.add_argument(
        "--force", nargs=2, type=float, metavar=("FX", "FY"), help="tip force (compression: FX < 0)"
    )
    group.add_argument("--moment", type=float, metavar="M", help="tip moment, counter-clockwise")
    group.add_argument(
        "--gravity", nargs=2, type=float, metavar=("GX", "GY"), help="acceleration acting on the masses"
    )
    group.add_argument(
        "--link-mass",
        nargs="+",
        type=float,
        metavar="M",
        help="mass of each link, spread along it; one value stands for every link",
    )
    group.add_argument(
        "--joint-mass",
        nargs="+",
        type=float,
        metavar="M",
        help="point mass at each joint (joint 1 sits on the base); one value stands for every joint",
    )
    group.add_argument("--tip-mass", type=float, metavar="M", help="payload mass at the tip")
    group.add_argument(
        "--axial-stiffness",
        nargs="+",
        type=float,
        metavar="A",
        help="axial (prismatic) spring of each link, force per length; one value stands for every "
        "link (default rigid)",
    )
    held = parser.add_argument_group("tip condition details (angles in radians)")
    held.add_argument(
        "--roller-angle",
        type=float,
        metavar="RAD",
        help="--tip roller: direction of the roller line from the x axis, radians (default 0, the "
        "chain's axis)",
    )
    held.add_argument(
        point_flag,
        nargs=2,
        type=float,
        metavar=("X", "Y"),
        help="--tip pinned/clamped: the held point (default the unloaded tip)",
    )
    held.add_argument(
        "--tip-angle",
        type=float,
        metavar="RAD",
        help="--tip clamped: the held angle of the last link, radians (default its unloaded angle)",
    )
    parser.set_defaults(point_flag=point_flag)


def load_case_from_args(
    args: argparse.Namespace,
    chain: Chain,
    model: ModelFile | None = None,
    *,
    tips: Sequence[str] = TIP_SUPPORTS,
) -> LoadCase:
    """The load case of the flags over the model file's ``[load]`` table; errors name the flag or key.

    ``model`` defaults to the file :func:`chain_from_args` read (``None`` for a chain given by
    flags); ``tips`` are the tip conditions the command serves.  Refused: a tip condition not
    in ``tips``, a detail flag of another condition (``--at`` with ``--tip free``), masses
    without gravity and gravity without masses, negative masses, a mass list of the wrong
    length, a held point beyond the reach of the links.
    """
    if model is None:
        model = getattr(args, "model_file", None)
    spec = model.load if model is not None else LoadSpec()
    where = f"{model.source}: " if model is not None else ""
    point_flag = getattr(args, "point_flag", "--at")
    flags = dict(LOAD_FLAGS, tip_point=point_flag)

    def pick(attr: str, file_value: Any, file_key: str) -> tuple[Any, str]:
        given = _load_value(args, attr)
        if given is not None:
            return given, flags[attr]
        return file_value, f"{where}{file_key}"

    tip, tip_name = (args.tip, "--tip") if args.tip is not None else (spec.tip or chain.tip, f"{where}tip")
    if tip not in tips:
        command = getattr(args, "command", None) or "this command"
        raise InputError(
            tip_name, tip, f"stiffchain {command} serves the tip conditions {', '.join(tips)}, not {tip}"
        )
    if tip == "clamped" and chain.n < 3:
        raise InputError(tip_name, tip, f"a clamped tip needs at least three links (the chain has {chain.n})")
    uses = {"roller_angle": ("roller",), "tip_point": ("pinned", "clamped"), "tip_angle": ("clamped",)}
    for attr, conditions in uses.items():
        if _load_value(args, attr) is not None and tip not in conditions:
            raise InputError(
                flags[attr], _load_value(args, attr), f"goes with --tip {' or '.join(conditions)}, not {tip}"
            )
    force, _ = pick("force", spec.force, "load.force")
    moment, _ = pick("moment", spec.moment, "load.moment")
    gravity, gravity_name = pick("gravity", spec.gravity, "load.gravity")
    link_mass, link_name = pick("link_mass", spec.link_mass, "load.link_mass")
    joint_mass, joint_name = pick("joint_mass", spec.joint_mass, "load.joint_mass")
    tip_mass, tip_mass_name = pick("tip_mass", spec.tip_mass, "load.tip_mass")
    for name, value in (("--force", force), ("--gravity", gravity), ("--moment", moment)):
        if value is not None and not np.all(np.isfinite(value)):
            raise InputError(name, _shown(value), "must be finite")
    masses = {
        link_name: None if link_mass is None else _per_entry(link_name, link_mass, chain.n, "link"),
        joint_name: None if joint_mass is None else _per_entry(joint_name, joint_mass, chain.n, "joint"),
        tip_mass_name: None if tip_mass is None else _per_entry(tip_mass_name, [tip_mass], 1, ""),
    }
    shown = {link_name: link_mass, joint_name: joint_mass, tip_mass_name: tip_mass}
    for name, values in masses.items():
        if values is not None and np.any(values < 0):
            raise InputError(name, _shown(shown[name]), "masses must be zero or positive")
    massive = [name for name, values in masses.items() if values is not None and np.any(values > 0)]
    weighs = gravity is not None and bool(np.any(np.asarray(gravity) != 0))
    if massive and not weighs:
        name = massive[0]
        raise InputError(
            name, _shown(shown[name]), "masses without gravity carry no load: give --gravity GX GY"
        )
    if weighs and not massive:
        raise InputError(
            gravity_name,
            _shown(gravity),
            "gravity without masses carries no load: give --link-mass, --joint-mass or --tip-mass",
        )
    roller_angle, _ = pick("roller_angle", spec.roller_angle if spec.tip == tip else None, "tip.roller_angle")
    point, point_name = pick("tip_point", spec.point if spec.tip == tip else None, "tip.point")
    tip_angle, angle_name = pick("tip_angle", spec.tip_angle if spec.tip == tip else None, "tip.angle")
    if point is not None and not np.all(np.isfinite(point)):
        raise InputError(point_name, _shown(point), "must be finite")
    for name, value in (("--roller-angle", roller_angle), ("--tip-angle", tip_angle)):
        if value is not None and not math.isfinite(value):
            raise InputError(name, value, "must be finite")
    case = LoadCase(
        tip,  # type: ignore[arg-type]
        force=(0.0, 0.0) if force is None else tuple(force),
        point=None if point is None or tip == "free" else tuple(point),
        roller_angle=0.0 if roller_angle is None else float(roller_angle),
        moment=0.0 if moment is None else float(moment),
        gravity=(0.0, 0.0) if gravity is None else tuple(gravity),
        link_mass=_or_zero(masses[link_name]),
        joint_mass=_or_zero(masses[joint_name]),
        tip_mass=float(_or_zero(masses[tip_mass_name])[0]),
        tip_angle=None if tip_angle is None else float(tip_angle),
    ).held_at(chain)  # what is not given is held as at rest (LoadCase's one rule), written out
    if tip in ("pinned", "clamped") and point is not None:
        angle = case.held_angle(chain) if tip == "clamped" else None
        _check_reach(chain, case.held_point(chain), unloaded_tip(chain), point_name, angle)
    elif tip == "clamped" and tip_angle is not None:  # the unloaded tip held at a given angle
        _check_reach(
            chain, case.held_point(chain), unloaded_tip(chain), angle_name, case.held_angle(chain), tip_angle
        )
    return case


def check_has_loads(case: LoadCase) -> None:
    """Refuse a load case with nothing to scale (a load factor on no load changes nothing)."""
    if not case.has_loads:
        raise InputError(
            "loads",
            None,
            "none given: give --force, --moment or --gravity with masses (or a [load] table in the "
            "model file)",
        )


@contextmanager
def solver_errors(args: argparse.Namespace) -> Iterator[None]:
    """Re-raise a solver's :class:`InputError` about the load case under the flag the user typed."""
    try:
        yield
    except InputError as exc:
        names = {
            "case.point": getattr(args, "point_flag", "--at"),
            "case.tip_angle": "--tip-angle",
            "case": "loads",
            "load_max": "--load-max",
            "steps": "--steps",
        }
        if exc.argument not in names:
            raise
        raise InputError(names[exc.argument], exc.value, exc.why) from None


def _or_zero(values: np.ndarray | None) -> np.ndarray:
    return np.zeros(1) if values is None else values


def _per_entry(name: str, values: Any, n: int, per: str) -> np.ndarray:
    """``values`` as ``n`` finite floats; one value stands for every entry."""
    array = np.atleast_1d(np.asarray(values, dtype=float))
    if array.size == 1:
        array = np.full(n, float(array[0]))
    elif array.size != n:
        raise InputError(name, _shown(values), f"give one value or {n} (one per {per}), not {array.size}")
    if not np.all(np.isfinite(array)):
        raise InputError(name, _shown(values), "must be finite")
    return array


def _shown(value: Any) -> Any:
    """A value as the user wrote it: one number alone, a short list as a list."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (list, tuple)) and len(value) == 1:
        return value[0]
    return list(value) if isinstance(value, tuple) else value


def _check_reach(
    chain: Chain, point: np.ndarray, rest: np.ndarray, name: str, angle: float | None, shown: Any = None
) -> None:
    """Refuse a held point the rigid links cannot reach (with ``angle``: the last link held at it).

    The unloaded tip is always reachable; elsewhere a point at the edge of the reach (the
    chain fully stretched or folded) is refused too: the tip rows are dependent there.
    The refusal names ``name`` with the value ``shown`` (default the point).
    """
    tol = REACH_SLACK * chain.total_length
    lengths = chain.link_lengths
    target = point
    if angle is not None:  # the last link is fixed: its start must be within reach of the others
        target = point - lengths[-1] * np.array([math.cos(angle), math.sin(angle)])
        lengths = lengths[:-1]
        if (
            np.allclose(point, rest, rtol=0, atol=tol)
            and abs(angle - float(np.sum(chain.initial_angles))) <= 1e-12
        ):
            return
    elif np.allclose(point, rest, rtol=0, atol=tol):
        return
    far, longest = float(np.sum(lengths)), float(np.max(lengths))
    near = max(0.0, 2 * longest - far)
    r = float(np.hypot(*target))
    what = "the last link's start" if angle is not None else "the tip"
    value = _shown(point) if shown is None else shown
    if r > far - tol:
        raise InputError(
            name,
            value,
            f"puts {what} at distance {r:.6g} from the base, "
            + ("beyond" if r > far + tol else "at the edge of")
            + f" the reach {far:g} of the rigid links",
        )
    if r < near + tol and 2 * longest > far - tol:  # (else the inner edge r = 0 is no edge: reached bent)
        raise InputError(
            name,
            value,
            f"puts {what} at distance {r:.6g} from the base, within the "
            f"{near:g} that the longest link keeps it away from the base",
        )


def _uniform(
    links: int | None,
    length: float | None,
    stiffness: float,
    base_stiffness: float | None,
    angles: list[float] | None,
    tip: str,
) -> Chain:
    """A uniform chain from flags in O(n) array operations (no Python list of n values).

    ``tip`` is any of :data:`TIP_SUPPORTS`: a held tip's passive joints are counted against
    what it holds, as :func:`~stiffchain.model.files.build_chain` counts them for a file.
    """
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
            tip=_chain_tip(tip) or "roller",
            support=tip,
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


def refuse_loads(args: argparse.Namespace, command: str) -> None:
    """Displacement control (the default) takes no loads: refuse the flags and a loaded or held file.

    The one refusal of ``curve``, ``plot`` and ``explore`` without ``--control force``: a load,
    tip-detail or axial-spring flag, ``--load-max``/``--steps`` (any value given, 0 too), a
    held tip (``--tip pinned/clamped``, or a file's when ``--tip`` does not override it) and a
    file's ``[load]`` table, each an :class:`InputError` naming the flag or key and its value.
    Whether the command then needs a roller is its own check.
    """
    given = load_flags_given(args)
    given.update({f: getattr(args, a) for a, f in FORCE_FLAGS.items() if getattr(args, a, None) is not None})
    for flag, value in given.items():
        raise InputError(flag, value, LOAD_CONTROL_ONLY)
    if args.tip in ("pinned", "clamped"):
        raise InputError("--tip", args.tip, f"a held tip {LOAD_CONTROL_ONLY}")
    model = getattr(args, "model_file", None)
    if model is None:
        return
    if model.load.tip in ("pinned", "clamped") and args.tip is None:
        raise InputError(
            f"{model.source}: tip", model.load.tip, f"a held tip {LOAD_CONTROL_ONLY}; or give --tip roller"
        )
    table = model.load.load_table()
    if table:
        raise InputError(
            f"{model.source}: load",
            None,
            f"the [load] table ({', '.join(table)}) {LOAD_CONTROL_ONLY}; stiffchain {command} without it "
            "takes no loads",
        )
