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
``initial_angles`` stands for every link or joint.  Unknown keys are errors, so a
misspelt key never passes silently.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError, ModelFileError
from .limits import MAX_MODEL_FILE_BYTES
from .model import TIP_CONDITIONS, Chain, as_vector

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = ["ModelFile", "build_chain", "bundled_models", "chain_from_mapping", "load_model"]

KEYS = (
    "name", "description", "tip", "link_lengths", "links", "length",
    "joint_stiffness", "stiffness", "base_stiffness", "initial_angles",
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
    if lengths is None:
        if links is None:
            raise InputError(named("links"), None,
                             f"give the number of links, or the list {named('lengths')}")
        if isinstance(links, bool) or not isinstance(links, (int, np.integer)) or links < 1:
            raise InputError(named("links"), links, "must be a positive whole number")
        if length is not None and not _is_number(length):
            raise InputError(named("length"), length, "must be a number")
        lengths = [1.0 if length is None else length] * int(links)
    lengths_v = _vector(named("lengths"), lengths, None, positive=True)
    n = lengths_v.size
    if stiffness is None:
        raise InputError(named("stiffness"), None, "give the joint stiffness (one number or one per joint)")
    k = _vector(named("stiffness"), stiffness, n, nonnegative=True).copy()
    if base_stiffness is not None:
        if not _is_number(base_stiffness) or not np.isfinite(base_stiffness) or base_stiffness < 0:
            raise InputError(named("base_stiffness"), base_stiffness,
                             "must be a finite number, zero or positive")
        k[0] = float(base_stiffness)
    q0 = None if initial_angles is None else _vector(named("initial_angles"), initial_angles, n)
    if tip not in TIP_CONDITIONS:
        raise InputError(named("tip"), tip, f"must be one of {', '.join(TIP_CONDITIONS)}")
    try:
        return Chain(lengths_v, k, q0, tip)  # type: ignore[arg-type]
    except InputError as exc:
        spelled = {"link_lengths": "lengths", "joint_stiffness": "stiffness"}
        raise InputError(named(spelled.get(exc.argument, exc.argument)), exc.value, exc.why) from None


def chain_from_mapping(data: Mapping[str, Any], where: str = "model") -> ModelFile:
    """Validate the keys of a parsed model file and build its chain."""
    if not isinstance(data, Mapping):
        raise ModelFileError(where, type(data).__name__, "a model file must hold a table of keys")
    unknown = sorted(set(data) - set(KEYS))
    if unknown:
        raise ModelFileError(f"{where}: {unknown[0]}", data[unknown[0]],
                             f"unknown key; known keys are {', '.join(KEYS)}")
    names = {
        "lengths": "link_lengths", "links": "links", "length": "length",
        "stiffness": "joint_stiffness" if "joint_stiffness" in data else "stiffness",
        "base_stiffness": "base_stiffness", "initial_angles": "initial_angles", "tip": "tip",
    }
    if "joint_stiffness" in data and "stiffness" in data:
        raise ModelFileError(f"{where}: stiffness", data["stiffness"],
                             "give either joint_stiffness or stiffness, not both")
    names = {key: f"{where}: {value}" for key, value in names.items()}
    for text_key in ("name", "description"):
        if text_key in data and not isinstance(data[text_key], str):
            raise ModelFileError(f"{where}: {text_key}", data[text_key], "must be a string")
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


def load_model(path: str | Path) -> ModelFile:
    """Read a TOML (``.toml``) or JSON (``.json``) model file; a bare name finds a bundled model.

    >>> load_model("paper-four-link").chain.n
    4
    """
    path = Path(path)
    if not path.exists() and path.suffix == "" and path.name in bundled_models():
        with resources.as_file(resources.files("stiffchain") / "models" / f"{path.name}.toml") as found:
            return load_model(found)
    where = str(path)
    if not path.is_file():
        raise ModelFileError("model", where, "no such file (nor a bundled model of that name)")
    size = path.stat().st_size
    if size > MAX_MODEL_FILE_BYTES:  # refused by its size, before a byte is read
        raise ModelFileError("model", where, f"is {size / 2**20:.0f} MB; model files of at most "
                             f"{MAX_MODEL_FILE_BYTES // 2**20} MB are read (write a long chain as links = N)")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelFileError("model", where, f"cannot be read: {exc}") from None
    suffix = path.suffix.lower()
    try:
        if suffix == ".json":
            data = json.loads(text)
        elif suffix == ".toml":
            data = tomllib.loads(text)
        else:
            raise ModelFileError("model", where, "the file name must end in .toml or .json")
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ModelFileError("model", where, f"is not valid {suffix[1:].upper()}: {exc}") from None
    name = path.stem
    return chain_from_mapping(data, where=name if path.parent.name == "models" else where)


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
    if _is_number(value):
        value = [value] * (n or 1)
    if not isinstance(value, (list, tuple, np.ndarray)) or any(not _is_number(v) for v in value):
        raise InputError(name, value, "must be a number or a list of numbers")
    return as_vector(name, value, n, positive=positive, nonnegative=nonnegative)
