"""Model files: a chain, its tip condition and its loads in TOML or JSON.

A file gives the links either one by one or as a uniform chain::

    name = "four-link"           # optional
    description = "..."          # optional
    tip = "roller"               # "roller" (default), "free", "pinned" or "clamped"
    link_lengths = [1, 1, 1, 1]  # or: links = 4 and length = 1.0
    joint_stiffness = [1, 1, 1, 1]  # or one number for every joint: stiffness = 1.0
    base_stiffness = 0.0         # optional: sets joint 1 apart
    initial_angles = [0, 0, 0, 0]   # optional, radians; default straight
    axial_stiffness = 1e4        # optional: axial (prismatic) spring per link; default rigid

    [load]                       # optional: dead loads in the base frame (all scaled by one factor)
    force = [-1.0, 0.0]          # tip force (fx, fy)
    moment = 0.0                 # tip moment, counter-clockwise
    gravity = [0.0, -9.81]       # acceleration (gx, gy), acting on the masses below
    link_mass = 0.1              # per link (a list, or one number for every link), spread along it
    joint_mass = 0.0             # per joint (joint 1, at the base, carries nothing)
    tip_mass = 0.0               # a payload at the tip

``tip`` may instead be a table giving where and how the tip is held::

    [tip]
    condition = "clamped"        # free | roller | pinned | clamped
    point = [3.9, 0.1]           # pinned, clamped: the held point (default the unloaded tip)
    angle = 0.0                  # clamped: the held tip angle, radians (default the unloaded one)
    roller_angle = 0.0           # roller: direction of its line, radians (default 0, the x axis)

A single number given for ``link_lengths``, ``joint_stiffness``, ``initial_angles``,
``axial_stiffness``, ``link_mass`` or ``joint_mass`` stands for every link or joint.  Unknown
and repeated keys are errors, so a misspelt or doubled key never passes silently.  The loads
are read and checked one by one here; how they combine (masses need gravity) is checked where
a command builds its load case.  Whatever a file holds
(deep nesting, huge integers, control characters in strings), the loader answers
with one :class:`~stiffchain.errors.ModelFileError` naming the key, never a crash,
and the name and description are plain printable text.
"""

from __future__ import annotations

import json
import math
import os
import stat
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, cast

import numpy as np

from stiffchain.errors import InputError, ModelFileError
from stiffchain.model.chain import TIP_CONDITIONS, Chain, TipCondition, as_vector
from stiffchain.model.limits import MAX_LINKS, MAX_MODEL_FILE_BYTES, check_count

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = [
    "LOAD_KEYS",
    "TIP_KEYS",
    "TIP_SUPPORTS",
    "LoadSpec",
    "ModelFile",
    "build_chain",
    "bundled_models",
    "chain_from_mapping",
    "load_model",
]

KEYS = (
    "name",
    "description",
    "tip",
    "link_lengths",
    "links",
    "length",
    "joint_stiffness",
    "stiffness",
    "base_stiffness",
    "initial_angles",
    "axial_stiffness",
    "load",
)
#: Keys of the ``[load]`` table.
LOAD_KEYS = ("force", "moment", "gravity", "link_mass", "joint_mass", "tip_mass")
#: Keys of the ``[tip]`` table.
TIP_KEYS = ("condition", "point", "angle", "roller_angle")
#: Every tip condition a file may name; ``Chain.tip`` holds only roller or free (see :class:`ModelFile`).
TIP_SUPPORTS = ("free", "roller", "pinned", "clamped")


@dataclass(frozen=True, eq=False)
class LoadSpec:
    """The tip condition and the ``[load]`` table of a model file: each entry checked, none combined.

    ``None`` means "not given" (a command's flags or its defaults decide).  Angles are radians.
    """

    tip: str | None = None
    point: tuple[float, float] | None = None
    tip_angle: float | None = None
    roller_angle: float | None = None
    force: tuple[float, float] | None = None
    moment: float | None = None
    gravity: tuple[float, float] | None = None
    link_mass: np.ndarray | None = None
    joint_mass: np.ndarray | None = None
    tip_mass: float | None = None

    def tip_table(self) -> str | dict[str, object] | None:
        """The file's ``tip`` entry: a string, a ``[tip]`` table when more than the condition is set."""
        extra = {
            "point": None if self.point is None else list(self.point),
            "angle": self.tip_angle,
            "roller_angle": self.roller_angle,
        }
        extra = {key: value for key, value in extra.items() if value is not None}
        if not extra:
            return self.tip
        return {"condition": self.tip or "roller", **extra}

    def load_table(self) -> dict[str, object]:
        """The ``[load]`` table of the given entries (empty when the file gave none)."""
        out: dict[str, object] = {
            "force": None if self.force is None else list(self.force),
            "moment": self.moment,
            "gravity": None if self.gravity is None else list(self.gravity),
            "link_mass": None if self.link_mass is None else self.link_mass.tolist(),
            "joint_mass": None if self.joint_mass is None else self.joint_mass.tolist(),
            "tip_mass": self.tip_mass,
        }
        return {key: value for key, value in out.items() if value is not None}


@dataclass(frozen=True)
class ModelFile:
    """A chain read from a model file, with the file's name, description and loads.

    ``chain.tip`` is the file's tip condition when it is ``roller`` or ``free``; a file that
    pins or clamps the tip (``load.tip``) gets a chain with ``tip="roller"`` and ``support``
    the held tip: at least two links, and at most two (pinned) or three (clamped) passive
    joints, the degrees of freedom that tip holds.  Commands that cannot hold a tip that way
    refuse the file by name.
    """

    name: str
    description: str
    chain: Chain
    source: str
    load: LoadSpec = field(default_factory=LoadSpec)

    def to_dict(self) -> dict[str, object]:
        """The mapping :func:`chain_from_mapping` reads back into the same model (the file's keys)."""
        chain = self.chain.to_dict()
        tip = self.load.tip_table()
        out: dict[str, object] = {
            "name": self.name,
            "description": self.description,
            "tip": chain["tip"] if tip is None else tip,
            "link_lengths": chain["link_lengths"],
            "joint_stiffness": chain["joint_stiffness"],
            "initial_angles": chain["initial_angles"],
        }
        if "axial_stiffness" in chain:
            out["axial_stiffness"] = chain["axial_stiffness"]
        load = self.load.load_table()
        if load:
            out["load"] = load
        return out


def build_chain(
    *,
    lengths: Any = None,
    links: Any = None,
    length: Any = None,
    stiffness: Any = None,
    base_stiffness: Any = None,
    initial_angles: Any = None,
    tip: Any = "roller",
    axial_stiffness: Any = None,
    names: Mapping[str, str] | None = None,
) -> Chain:
    """A chain from per-link lists or uniform values; errors name the caller's spelling.

    ``names`` maps the argument names used here to what the user typed (file keys or
    command-line flags), so that one validation serves both.  ``tip`` may be any of
    :data:`TIP_SUPPORTS`: a pinned or clamped tip gives a chain with ``tip="roller"`` whose
    ``support`` is that tip (see :class:`ModelFile`).
    """
    label = dict(names or {}).get

    def named(arg: str) -> str:
        return label(arg, arg) or arg

    if lengths is not None and (links is not None or length is not None):
        other = "links" if links is not None else "length"
        bare = named(other).rsplit(": ", 1)[-1]  # the key or flag alone, without the file name
        raise InputError(named("lengths"), lengths, f"give either it or {bare}, not both")
    uniform = lengths is None
    if lengths is None:
        if links is None:
            bare = named("lengths").rsplit(": ", 1)[-1]
            raise InputError(
                named("links"), None, f"is missing: give the number of links, or the list {bare}"
            )
        if isinstance(links, bool) or not isinstance(links, (int, np.integer)) or links < 1:
            raise InputError(named("links"), links, "must be a positive whole number")
        if length is not None and not _is_number(length):
            raise InputError(named("length"), length, "must be a number")
        size = check_count(named("links"), links, MAX_LINKS, "see stiffchain.model.limits.MAX_LINKS")
        if length is not None:  # a single value is checked as the user wrote it, not as n copies
            _vector(named("length"), length, 1, positive=True)
        lengths = np.full(size, 1.0 if length is None else _float(named("length"), length))
    lengths_v = _vector(named("lengths"), lengths, None, positive=True)
    n = lengths_v.size
    if tip in ("roller", "pinned", "clamped") and n < 2:
        held = "on a roller" if tip == "roller" else tip
        why = f"a chain with its tip {held} needs at least two links"
        raise (
            InputError(named("links"), links, why) if uniform else InputError(named("lengths"), lengths, why)
        )
    if stiffness is None:
        raise InputError(
            named("stiffness"), None, "is missing: give the joint stiffness (one number or one per joint)"
        )
    k = _vector(named("stiffness"), stiffness, n, nonnegative=True).copy()
    if base_stiffness is not None:
        finite = _is_number(base_stiffness) and math.isfinite(_float(named("base_stiffness"), base_stiffness))
        if not finite or base_stiffness < 0:
            raise InputError(
                named("base_stiffness"), base_stiffness, "must be a finite number, zero or positive"
            )
        k[0] = float(base_stiffness)
    q0 = None if initial_angles is None else _vector(named("initial_angles"), initial_angles, n)
    if not isinstance(tip, str) or tip not in TIP_SUPPORTS:
        raise InputError(named("tip"), tip, f"must be one of {', '.join(TIP_SUPPORTS)}")
    axial = None
    if axial_stiffness is not None:
        axial = _vector(named("axial_stiffness"), axial_stiffness, n, positive=True)
    try:
        return Chain(
            lengths_v,
            k,
            q0,
            cast(TipCondition, tip if tip in TIP_CONDITIONS else "roller"),
            axial_stiffness=axial,
            support=tip,  # a held tip's passive joints are counted against what it holds
        )
    except InputError as exc:
        key = {
            "link_lengths": "length" if uniform else "lengths",
            "joint_stiffness": "stiffness",
            "axial_stiffness": "axial_stiffness",
        }.get(exc.argument, exc.argument)
        if key == "stiffness" and base_stiffness is not None and k[0] == 0 and k[1:].all():
            key = "base_stiffness"  # only the base joint is passive, and base_stiffness made it so
        given = {
            "length": length,
            "stiffness": stiffness,
            "base_stiffness": base_stiffness,
            "axial_stiffness": axial_stiffness,
        }.get(key)  # one number: shown as written
        value = given if _is_number(given) else exc.value
        why = one_value_reason(exc.why) if _is_number(given) else exc.why
        raise InputError(named(key), value, why) from None


def chain_from_mapping(data: Mapping[str, Any], where: str = "model") -> ModelFile:
    """Validate the keys of a parsed model file and build its chain."""
    if not isinstance(data, Mapping):
        raise ModelFileError(where, type(data).__name__, "a model file must hold a table of keys")
    unknown = sorted(set(data) - set(KEYS))
    if unknown:
        raise ModelFileError(
            f"{where}: {_show_key(unknown[0])}",
            data[unknown[0]],
            f"unknown key; known keys are {', '.join(KEYS)}",
        )
    names = {
        "lengths": "link_lengths",
        "links": "links",
        "length": "length",
        "stiffness": "joint_stiffness" if "joint_stiffness" in data else "stiffness",
        "base_stiffness": "base_stiffness",
        "initial_angles": "initial_angles",
        "tip": "tip",
        "axial_stiffness": "axial_stiffness",
    }
    if "joint_stiffness" in data and "stiffness" in data:
        raise ModelFileError(
            f"{where}: stiffness", data["stiffness"], "give either joint_stiffness or stiffness, not both"
        )
    names = {key: f"{where}: {value}" for key, value in names.items()}
    for text_key in ("name", "description"):
        if text_key in data and not isinstance(data[text_key], str):
            raise ModelFileError(f"{where}: {text_key}", data[text_key], "must be a string")
        if text_key in data:
            _check_text(f"{where}: {text_key}", data[text_key], name_field=text_key == "name")
    try:
        tip_spec = _tip_spec(data.get("tip"), where)
        chain = build_chain(
            lengths=data.get("link_lengths"),
            links=data.get("links"),
            length=data.get("length"),
            stiffness=data.get("joint_stiffness", data.get("stiffness")),
            base_stiffness=data.get("base_stiffness"),
            initial_angles=data.get("initial_angles"),
            tip=tip_spec.get("tip") or "roller",
            axial_stiffness=data.get("axial_stiffness"),
            names=names,
        )
        load = _load_spec(data.get("load"), where, chain.n, tip_spec)
    except ModelFileError:
        raise
    except InputError as exc:
        raise ModelFileError(exc.argument, exc.value, exc.why) from None
    return ModelFile(
        name=str(data.get("name", Path(where).stem)),
        description=str(data.get("description", "")),
        chain=chain,
        source=where,
        load=load,
    )


def _tip_spec(value: Any, where: str) -> dict[str, Any]:
    """The ``tip`` entry, a condition name or a ``[tip]`` table, as LoadSpec fields (checked)."""
    if value is None:
        return {}
    if isinstance(value, str):
        if value not in TIP_SUPPORTS:
            raise ModelFileError(f"{where}: tip", value, f"must be one of {', '.join(TIP_SUPPORTS)}")
        return {"tip": value}
    if not isinstance(value, Mapping):
        raise ModelFileError(
            f"{where}: tip", value, f"must be one of {', '.join(TIP_SUPPORTS)}, or a [tip] table"
        )
    unknown = sorted(set(value) - set(TIP_KEYS), key=str)
    if unknown:
        raise ModelFileError(
            f"{where}: tip.{_show_key(unknown[0])}",
            value[unknown[0]],
            f"unknown key; known keys of [tip] are {', '.join(TIP_KEYS)}",
        )
    condition = value.get("condition")
    if not isinstance(condition, str) or condition not in TIP_SUPPORTS:
        why = "is missing: give" if condition is None else "must be"
        raise ModelFileError(f"{where}: tip.condition", condition, f"{why} one of {', '.join(TIP_SUPPORTS)}")
    uses = {"point": ("pinned", "clamped"), "angle": ("clamped",), "roller_angle": ("roller",)}
    for key, conditions in uses.items():
        if key in value and condition not in conditions:
            raise ModelFileError(
                f"{where}: tip.{key}", value[key], f"goes with condition {' or '.join(conditions)}"
            )
    out: dict[str, Any] = {"tip": condition}
    if "point" in value:
        out["point"] = _pair(f"{where}: tip.point", value["point"])
    if "angle" in value:
        out["tip_angle"] = _number(f"{where}: tip.angle", value["angle"])
    if "roller_angle" in value:
        out["roller_angle"] = _number(f"{where}: tip.roller_angle", value["roller_angle"])
    return out


def _load_spec(value: Any, where: str, n: int, tip: Mapping[str, Any]) -> LoadSpec:
    """The ``[load]`` table as a :class:`LoadSpec` (each entry checked, ``n`` links)."""
    if value is None:
        return LoadSpec(**tip)
    if not isinstance(value, Mapping):
        raise ModelFileError(f"{where}: load", value, "must be a table ([load] with force, moment, ...)")
    unknown = sorted(set(value) - set(LOAD_KEYS), key=str)
    if unknown:
        raise ModelFileError(
            f"{where}: load.{_show_key(unknown[0])}",
            value[unknown[0]],
            f"unknown key; known keys of [load] are {', '.join(LOAD_KEYS)}",
        )
    name = f"{where}: load."
    out: dict[str, Any] = dict(tip)
    for key in ("force", "gravity"):
        if key in value:
            out[key] = _pair(name + key, value[key])
    if "moment" in value:
        out["moment"] = _number(name + "moment", value["moment"])
    for key in ("link_mass", "joint_mass"):
        if key in value:
            out[key] = _vector(name + key, value[key], n, nonnegative=True, per=key.split("_")[0])
    if "tip_mass" in value:
        mass = _number(name + "tip_mass", value["tip_mass"])
        if mass < 0:
            raise ModelFileError(name + "tip_mass", value["tip_mass"], "must be zero or positive")
        out["tip_mass"] = mass
    return LoadSpec(**out)


def _pair(name: str, value: Any) -> tuple[float, float]:
    """Two finite numbers ``[x, y]`` (one number is refused: it would stand for both)."""
    if _is_number(value):
        raise InputError(name, value, "must be a pair [x, y]")
    pair = _vector(name, value, 2, per="")
    return float(pair[0]), float(pair[1])


def _number(name: str, value: Any) -> float:
    """One finite number, named ``name`` when it is not."""
    if not _is_number(value):
        raise InputError(name, value, "must be a number")
    number = _float(name, value)
    if not math.isfinite(number):
        raise InputError(name, value, "must be finite")
    return number


def load_model(path: str | Path | Any) -> ModelFile:
    """Read a TOML (``.toml``) or JSON (``.json``) model file; a bare name finds a bundled model.

    A bare name has no folder and no suffix (``paper-four-link``); anything else is a
    path, and a missing path is an error even when its last part is a bundled name.

    >>> load_model("paper-four-link").chain.n
    4
    """
    if isinstance(path, bytes) or not isinstance(path, (str, os.PathLike)):
        raise ModelFileError("model", path, "must be a file path or the name of a bundled model")
    raw = os.fspath(path)
    bare = (
        raw not in ("", ".", "..")
        and not any(sep and sep in raw for sep in ("/", os.sep, os.altsep))
        and Path(raw).suffix == ""
    )
    where = str(path)
    try:
        info = os.stat(raw)
    except (FileNotFoundError, NotADirectoryError):
        info = None
    except OSError as exc:
        raise ModelFileError("model", where, f"cannot be read: {exc.strerror}") from None
    if info is None:
        if bare and raw in bundled_models():
            with resources.as_file(resources.files("stiffchain") / "models" / f"{raw}.toml") as found:
                return load_model(found)
        name = Path(raw).name
        if bare:
            why = "no such file, nor a bundled model of that name (see the README for the bundled models)"
        elif Path(name).stem in bundled_models():
            why = (
                f"no such file (a name with a folder or a suffix is read as a path; the bundled model "
                f"is given by its name alone: {Path(name).stem})"
            )
        else:
            why = "no such file"
        raise ModelFileError("model", where, why)
    if stat.S_ISDIR(info.st_mode):
        raise ModelFileError("model", where, "is a folder, not a model file")
    if not stat.S_ISREG(info.st_mode):
        raise ModelFileError("model", where, "is not a regular file (a FIFO, socket or device)")
    suffix = Path(raw).suffix.lower()
    if suffix not in (".json", ".toml"):
        raise ModelFileError("model", where, "the file name must end in .toml or .json")
    if info.st_size > MAX_MODEL_FILE_BYTES:  # refused by its size, before a byte is read
        raise ModelFileError(
            "model",
            where,
            f"is {info.st_size / 2**20:.0f} MB; model files of at most "
            f"{MAX_MODEL_FILE_BYTES // 2**20} MB are read (write a long chain as links = N)",
        )
    try:
        text = Path(raw).read_bytes().decode("utf-8-sig")  # a byte-order mark is allowed
    except (OSError, UnicodeDecodeError) as exc:
        reason = (exc.strerror or str(exc)) if isinstance(exc, OSError) else str(exc)
        raise ModelFileError("model", where, f"cannot be read: {reason}") from None
    try:
        data = json.loads(text, object_pairs_hook=_unique_keys) if suffix == ".json" else tomllib.loads(text)
    except _RepeatedKey as exc:
        raise ModelFileError(
            f"{where}: {_show_key(exc.key)}", exc.value, "is given twice; give each key once"
        ) from None
    except RecursionError:
        raise ModelFileError("model", where, "is nested too deeply to be a model file") from None
    except (ValueError, MemoryError) as exc:  # syntax errors, integers beyond 4300 digits
        raise ModelFileError("model", where, f"is not valid {suffix[1:].upper()}: {exc}") from None
    name = Path(raw).stem
    return chain_from_mapping(data, where=name if Path(raw).parent.name == "models" else where)


class _RepeatedKey(Exception):
    def __init__(self, key: str, value: Any) -> None:
        super().__init__(key)
        self.key = key
        self.value = value


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """A JSON object as a dict, refusing a key given twice (as TOML does)."""
    data: dict[str, Any] = {}
    for key, value in pairs:
        if key in data:
            raise _RepeatedKey(key, value)
        data[key] = value
    return data


def _show_key(key: object) -> str:
    """A key as written in a message: plain when it is a plain word, else quoted and escaped."""
    plain = isinstance(key, str) and key.replace("-", "_").isidentifier() and key.isascii()
    return str(key) if plain else repr(key)


def _check_text(name: str, value: str, *, name_field: bool = False) -> None:
    """Refuse control characters (ANSI escapes, NUL), lone surrogates and, in a name, path separators."""
    allowed = "" if name_field else "\n\t"
    bad = next(
        (c for c in value if (not c.isprintable() and c not in allowed) or 0xD800 <= ord(c) <= 0xDFFF), None
    )
    if bad is not None:
        raise ModelFileError(
            name, value, f"holds {bad!r} (a control character or a lone surrogate); use plain text"
        )
    if name_field and (not value.strip() or "/" in value or "\\" in value):
        raise ModelFileError(name, value, "must be a non-empty name without / or \\ (it names output files)")


def one_value_reason(why: str) -> str:
    """The vector check's reason said of one number (drops "entry 1 is -1; it")."""
    if why.startswith("entry 1 is not finite"):
        return "must be finite"
    if not why.startswith("entry 1 is ") or "; " not in why:
        return why
    rest = why.split("; ", 1)[1]
    return rest[3:] if rest.startswith("it ") else rest


def _float(name: str, value: Any) -> float:
    """``value`` as a float; an integer too large for one is an :class:`InputError` naming ``name``."""
    try:
        return float(value)
    except OverflowError:
        raise InputError(
            name,
            f"an integer of {len(str(abs(int(value))))} digits",
            "is too large for a floating-point number",
        ) from None


def bundled_models() -> list[str]:
    """Names of the model files that ship with the package (the paper's examples)."""
    folder = resources.files("stiffchain") / "models"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


def _vector(
    name: str,
    value: Any,
    n: int | None,
    *,
    positive: bool = False,
    nonnegative: bool = False,
    per: str = "link",
) -> np.ndarray:
    """A vector of ``n`` entries (``None``: any length); one number stands for every entry."""
    if _is_number(value):  # one number: checked and named as the user wrote it, then repeated
        number = _float(name, value)
        if not math.isfinite(number):
            raise InputError(name, value, "must be finite (a number beyond about 1.8e308 reads as inf)")
        if (positive and number <= 0) or (nonnegative and number < 0):
            raise InputError(name, value, "must be positive" if positive else "must be zero or positive")
        value = np.full(n or 1, number)
    if isinstance(value, np.ndarray) and value.dtype.kind == "f":
        return as_vector(name, value, n, positive=positive, nonnegative=nonnegative, per=per)
    if not isinstance(value, (list, tuple, np.ndarray)) or any(not _is_number(v) for v in value):
        raise InputError(name, value, "must be a number or a list of numbers")
    value = [_float(name, v) for v in value]  # an integer too large for a float names its key
    return as_vector(name, value, n, positive=positive, nonnegative=nonnegative, per=per)
