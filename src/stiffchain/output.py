"""Files the tool writes: one atomic file writer and one CSV format for every output.

:func:`write_file` is the only way a file is written (``curve --csv``, ``plot``, every
file of a ``reproduce`` report): the bytes go to a temporary file in the target's
folder, which is then renamed over the target, so a reader sees the old file or the
new one, never a half-written one.  It writes only to regular files: a symbolic link,
FIFO, device or folder at the path is refused (replacing it would break the link or
the device instead of writing through it), and so is a path that names one of the
command's input files.

:func:`csv_text` is the one CSV format (:func:`cell` spells each value): floats as
``repr`` (they read back exactly, without negative zeros), ``inf``/``-inf`` and
``nan`` kept apart, booleans as ``true``/``false``, numpy scalars as plain numbers and
lists as space-separated values.  :func:`branch_rows` gives the columns of a traced
path, the same in the report and in ``curve --csv``.

:func:`json_text` is the one JSON spelling (``critical --json``, ``curve --json``):
:func:`json_safe` turns numpy scalars into plain numbers (numpy arrays into lists),
negative zeros into zeros and every float that is not finite into ``null`` (JSON has no
``inf`` or ``nan``); indented, a list of numbers is one line.  Both stay fast for a long
chain's millions of floats (one numpy step per float list, the C encoder for every flat
list) and read back exactly.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import stat
import tempfile
from collections.abc import Collection, Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np

from stiffchain.errors import InputError
from stiffchain.results import Branch

__all__ = [
    "POINT_FIELDS",
    "branch_rows",
    "cell",
    "check_target",
    "csv_text",
    "json_safe",
    "json_text",
    "umask",
    "write_csv",
    "write_file",
]

POINT_FIELDS = (
    "dx",
    "dy",
    "fx",
    "fy",
    "index",
    "stable",
    "k_xx",
    "k_xy",
    "k_yy",
    "min_eigenvalue",
    "shape",
    "sign_pattern",
    "residual",
)  # then q1 .. qn, the joint angles


def cell(value: object) -> str:
    """One CSV cell: the single spelling of every value the tool writes."""
    if type(value) is float and math.isfinite(value):  # most cells: tested first
        return repr(value + 0.0)  # "+ 0.0": no negative zeros
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        x = float(value)
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return repr(x + 0.0)  # "+ 0.0": no negative zeros
    if value is None:
        return ""
    if isinstance(value, (list, tuple, np.ndarray)):
        return " ".join(cell(v) for v in np.asarray(value).ravel().tolist())
    return str(value)


def csv_text(rows: Sequence[Mapping[str, object]]) -> str:
    """``rows`` as CSV; the header is the union of their keys, in order of appearance."""
    keys: dict[str, None] = {}  # an ordered set: a path's rows have a column per joint
    for row in rows:
        keys.update(dict.fromkeys(row))
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    header = list(keys)
    writer.writerow(header or ["empty"])
    for row in rows:
        if list(row) == header:  # every column, in order (the common case: no lookups)
            writer.writerow(map(cell, row.values()))
        else:
            writer.writerow([cell(row[k]) if k in row else "" for k in header])
    return buffer.getvalue()


def json_safe(value: object) -> object:
    """``value`` as plain JSON data: non-finite floats ``None``, no negative zeros, no numpy scalars.

    Tuples and numpy arrays become lists.  A list of floats (a path's joint angles, a
    chain's lengths) is converted in one numpy step: a long chain's output has millions.
    """
    if isinstance(value, dict):
        return {key: json_safe(v) for key, v in value.items()}
    if isinstance(value, (list, tuple)):
        kinds = set(map(type, value))
        if kinds == {float}:
            return _safe_floats(np.array(value, dtype=np.float64), value)
        if kinds and kinds <= _FLOATS:
            return _safe_floats(np.array(value, dtype=np.float64))
        if kinds <= _PLAIN:
            return list(value)
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        if value.ndim == 0:
            return json_safe(value.item())
        if value.ndim > 1:
            return [json_safe(row) for row in value]
        if value.dtype.kind == "f" and value.dtype.itemsize <= 8:
            return _safe_floats(value.astype(np.float64))
        if value.dtype.kind in "biu":
            return value.tolist()  # plain bools and ints
        return json_safe(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) + 0.0 if math.isfinite(value) else None
    return value


_FLOATS = frozenset({float, np.float64, np.float32, np.float16})  # exactly float64 values
_PLAIN = frozenset({int, str, type(None)})  # the JSON spelling of these needs no change
_NUMBERS = frozenset({int, float, type(None)})  # items of an array written on one line (not bool)


def _safe_floats(values: np.ndarray, plain: Sequence[float] = ()) -> list[float | None]:
    """A 1-D float64 array as a list: ``+ 0.0`` drops negative zeros, non-finite ``None``.

    ``plain``, when given, holds the same values as Python floats: copied when nothing
    needs a change (cheaper than ``tolist``).
    """
    finite = np.isfinite(values)
    if plain and finite.all() and not np.signbit(values[values == 0.0]).any():
        return list(plain)
    out: list[float | None] = (values + 0.0).tolist()
    for i in np.flatnonzero(~finite).tolist():
        out[i] = None
    return out


def json_text(value: object, *, indent: int | None = None) -> str:
    """``value`` (see :func:`json_safe`) as JSON: one line with no spaces, or indented by ``indent``.

    Indented, objects and lists hold an item per line as in ``json.dumps(json_safe(value),
    indent=indent, allow_nan=False)`` (separators ``","`` and ``": "``), except that a list
    of numbers alone (``null`` for the non-finite ones) is one line, ``[1.5, null, 2]``: a
    long chain's joint angles are a line each, not a line per angle.  Every such list,
    and every list or object that holds no list or object, is written by the C encoder in
    one call (``json.dumps`` with ``indent`` runs the pure-Python encoder, one call per value).

    >>> print(json_text({"q": [0.5, float("nan"), -0.0], "k": [[1, 2], [3, 4]], "ok": True}, indent=2))
    {
      "q": [0.5, null, 0.0],
      "k": [
        [1, 2],
        [3, 4]
      ],
      "ok": true
    }
    """
    safe = json_safe(value)
    if indent is None:
        return json.dumps(safe, separators=(",", ":"), allow_nan=False)
    out: list[str] = []
    _indented(safe, " " * indent, 0, out)
    return "".join(out)


def _indented(value: object, unit: str, level: int, out: list[str]) -> None:
    """Append the indented JSON of ``value`` (plain data, at depth ``level``) to ``out``."""
    if isinstance(value, dict) and value:
        items: Collection[object] = value.values()
        pairs: Iterable[tuple[object, object]] = value.items()
        opening, closing = "{", "}"
    elif isinstance(value, list) and value:
        items = value
        pairs = ((None, v) for v in value)
        opening, closing = "[", "]"
    else:  # a scalar, {} or []
        out.append(json.dumps(value, allow_nan=False))
        return
    kinds = set(map(type, items))
    if opening == "[" and kinds <= _NUMBERS:  # numbers (nulls for non-finite ones): one line
        out.append(json.dumps(value, separators=(", ", ": "), allow_nan=False))
        return
    inner = "\n" + unit * (level + 1)
    close = "\n" + unit * level + closing
    if dict not in kinds and list not in kinds:  # flat: the C encoder, an item per line
        flat = json.dumps(value, separators=("," + inner, ": "), allow_nan=False)
        out.append(opening + inner + flat[1:-1] + close)
        return
    out.append(opening)
    for i, (key, item) in enumerate(pairs):
        out.append(inner if i == 0 else "," + inner)
        if opening == "{":
            out.append(_key_text(key) + ": ")
        _indented(item, unit, level + 1, out)
    out.append(close)


def _key_text(key: object) -> str:
    """An object key as ``json.dumps`` spells it (str, int, float, bool or None keys)."""
    if not isinstance(key, str):
        if not (key is None or isinstance(key, (int, float))):
            raise TypeError(f"keys must be str, int, float, bool or None, not {type(key).__name__}")
        key = json.dumps(key, allow_nan=False)
    return json.encoder.encode_basestring_ascii(key)


def branch_rows(branches: Iterable[Branch]) -> list[dict[str, object]]:
    """One row per point: the branch label, :data:`POINT_FIELDS`, then the joint angles q1..qn.

    ``k_xx, k_xy, k_yy`` are the entries of the point's loaded ``stiffness_matrix``
    (``d(applied tip force)/d(tip position)``; ``inf`` where a straight chain cannot move its
    tip).  ``k_xx`` is the tangent stiffness ``d fx / d x`` at fixed ``y`` (the JSON key
    ``tangent_stiffness``), which stands in for it where no matrix was computed (``k_xy``
    and ``k_yy`` are then ``nan``).
    """
    rows = []
    names: list[str] = []  # q1 .. qn, made once: a long chain has a column per joint
    for b in branches:
        for p in b.points:
            k = p.stiffness_matrix
            if k is None:
                k = np.array([[p.tangent_stiffness, np.nan], [np.nan, np.nan]])
            data = dict(p.to_dict(), k_xx=float(k[0, 0]), k_xy=float(k[0, 1]), k_yy=float(k[1, 1]))
            row: dict[str, object] = {"branch": b.label, **{f: data[f] for f in POINT_FIELDS}}
            angles = np.asarray(p.joint_angles, dtype=np.float64).tolist()
            if len(names) != len(angles):
                names = [f"q{i}" for i in range(1, len(angles) + 1)]
            row.update(zip(names, angles, strict=True))
            rows.append(row)
    return rows


def check_target(path: str | Path, argument: str, *, inputs: Iterable[str | Path] = ()) -> Path:
    """``path`` if a file may be written there, else an :class:`InputError` naming ``argument``.

    The folder must exist; what is at ``path`` must be absent or a regular file (not a
    link, FIFO, device or folder) and not one of ``inputs``.
    """
    if str(path) == "":
        raise InputError(argument, "", "give a file name")
    target = Path(path)
    folder = target.parent
    try:
        info = os.lstat(target)
    except FileNotFoundError:
        info = None
    except OSError as exc:
        raise InputError(argument, str(target), f"cannot be used: {exc.strerror}") from None
    if info is not None:
        if stat.S_ISLNK(info.st_mode):
            raise InputError(argument, str(target), "is a symbolic link; give the file itself")
        if stat.S_ISDIR(info.st_mode):
            raise InputError(argument, str(target), "is a folder; give a file name")
        if not stat.S_ISREG(info.st_mode):
            raise InputError(argument, str(target), "is not a regular file (a FIFO, socket or device)")
        for source in inputs:
            with contextlib.suppress(OSError):
                if os.path.samefile(source, target):
                    raise InputError(argument, str(target), "is an input of this command; give another file")
    if not folder.is_dir():
        raise InputError(argument, str(target), f"folder {str(folder)!r} does not exist")
    return target


def write_file(
    path: str | Path, data: str | bytes, *, argument: str = "file", inputs: Iterable[str | Path] = ()
) -> Path:
    """Write ``data`` to ``path`` atomically (a temporary sibling renamed over it).

    The target is checked with :func:`check_target` before and again just before the
    rename.  The file gets the usual mode (``0o666`` less the umask).  On any error the
    temporary file is removed and the previous file at ``path`` is left as it was.
    """
    inputs = tuple(inputs)
    target = check_target(path, argument, inputs=inputs)
    raw = data.encode("utf-8") if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name[:200]}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(raw)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, 0o666 & ~umask())  # mkstemp makes the file private; give it the usual mode
        check_target(target, argument, inputs=inputs)  # nothing odd appeared there meanwhile
        os.replace(tmp, target)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError) and exc.filename is None:
            exc.filename = str(target)  # so that the one-line message names the file
        raise
    return target


def write_csv(
    path: str | Path,
    rows: Sequence[Mapping[str, object]],
    *,
    argument: str = "file",
    inputs: Iterable[str | Path] = (),
) -> Path:
    """Write ``rows`` (see :func:`csv_text`) to ``path`` with :func:`write_file`."""
    return write_file(path, csv_text(rows), argument=argument, inputs=inputs)


def umask() -> int:
    """The process's file-creation mask (read by setting it and putting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask
