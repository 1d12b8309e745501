"""Model files: a chain and its tip condition in TOML or JSON.

A file gives the links either one by one or as a uniform chain::

    name = "four-link"           # optional
    description = "..."          # optional
    tip = "roller"               # "roller" (default) or "free"
    link_lengths = [1, 1, 1, 1]  # or: links = 4 and length = 1.0
    joint_stiffness = [1, 1, 1, 1]  # or one number for every joint: stiffness = 1.0
    base_stiffness = 0.0         # optional: sets joint 1 apart
    initial_angles = [0, 0, 0, 0]   # optional, radians; default straight

A single number given for ``link_lengths``, ``joint_stiffness`` or
``initial_angles`` stands for every link or joint.  Unknown and repeated keys are
errors, so a misspelt or doubled key never passes silently.  Whatever a file holds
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
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from stiffchain.errors import InputError, ModelFileError
from stiffchain.model.chain import TIP_CONDITIONS, Chain, as_vector
from stiffchain.model.limits import MAX_LINKS, MAX_MODEL_FILE_BYTES, check_count

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = ["ModelFile", "build_chain", "bundled_models", "chain_from_mapping", "load_model"]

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
)


@dataclass(frozen=True)
class ModelFile:
    """A chain read from a model file, with the file's name and description."""

    name: str
    description: str
    chain: Chain
    source: str


def build_chain(
    *,
    lengths: Any = None,
    links: Any = None,
    length: Any = None,
    stiffness: Any = None,
    base_stiffness: Any = None,
    initial_angles: Any = None,
    tip: Any = "roller",
    names: Mapping[str, str] | None = None,
) -> Chain:
    """A chain from per-link lists or uniform values; errors name the caller's spelling.

    ``names`` maps the argument names used here to what the user typed (file keys or
    command-line flags), so that one validation serves both.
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
    if tip == "roller" and n < 2:
        raise (
            InputError(named("links"), links, "a chain with its tip on a roller needs at least two links")
            if uniform
            else InputError(
                named("lengths"), lengths, "a chain with its tip on a roller needs at least two links"
            )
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
    if tip not in TIP_CONDITIONS:
        raise InputError(named("tip"), tip, f"must be one of {', '.join(TIP_CONDITIONS)}")
    try:
        return Chain(lengths_v, k, q0, tip)
    except InputError as exc:
        key = {"link_lengths": "length" if uniform else "lengths", "joint_stiffness": "stiffness"}.get(
            exc.argument, exc.argument
        )
        if key == "stiffness" and base_stiffness is not None and k[0] == 0 and k[1:].all():
            key = "base_stiffness"  # only the base joint is passive, and base_stiffness made it so
        given = {"length": length, "stiffness": stiffness, "base_stiffness": base_stiffness}.get(
            key
        )  # one number: shown as written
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
        chain = build_chain(
            lengths=data.get("link_lengths"),
            links=data.get("links"),
            length=data.get("length"),
            stiffness=data.get("joint_stiffness", data.get("stiffness")),
            base_stiffness=data.get("base_stiffness"),
            initial_angles=data.get("initial_angles"),
            tip=data.get("tip", "roller"),
            names=names,
        )
    except ModelFileError:
        raise
    except InputError as exc:
        raise ModelFileError(exc.argument, exc.value, exc.why) from None
    return ModelFile(
        name=str(data.get("name", Path(where).stem)),
        description=str(data.get("description", "")),
        chain=chain,
        source=where,
    )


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
    name: str, value: Any, n: int | None, *, positive: bool = False, nonnegative: bool = False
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
        return as_vector(name, value, n, positive=positive, nonnegative=nonnegative, per="link")
    if not isinstance(value, (list, tuple, np.ndarray)) or any(not _is_number(v) for v in value):
        raise InputError(name, value, "must be a number or a list of numbers")
    value = [_float(name, v) for v in value]  # an integer too large for a float names its key
    return as_vector(name, value, n, positive=positive, nonnegative=nonnegative, per="link")
