"""Parameter sweeps: a grid of chain parameters evaluated into a table.

:func:`sweep` takes a base chain, a grid (parameter name -> values; every combination is one
row, the last parameter varying fastest) and the quantities to compute; the result
:class:`SweepTable` gives plain rows for CSV or Parquet (:meth:`SweepTable.rows`) and an
``xarray.Dataset`` with one dimension per parameter (:meth:`SweepTable.to_xarray`).

Parameters (:data:`PARAMETERS`): ``links`` (a uniform chain of that many links, from the base's
first link length, its second joint's stiffness and its base joint's), ``length`` (every link),
``stiffness`` (every joint), ``base_stiffness`` (joint 1), ``initial_angles`` (every joint,
radians), one entry ``link_lengths[j]``, ``joint_stiffness[i]``, ``initial_angles[i]``
(numbered from 1, joint 1 at the base), and ``tip`` (``"roller"`` or ``"free"``).  They are
applied in that order, so ``joint_stiffness[1]`` overrides ``stiffness`` for joint 1.

Quantities (:data:`QUANTITIES`): ``critical_force``, ``force_K`` (the K-th eigen-force),
``shape`` (the label of the first mode), ``postbuckling_slope`` and ``stable`` (of the first
mode), ``optimal_gain`` and ``optimal_gain_sections`` (the gain of the best stiffness
allocation over the uniform one, budget ``sum k`` and ``sum sqrt k``:
:func:`~stiffchain.studies.design.optimize_stiffness`); from Python also any
``function(chain) -> float``.  A row the model refuses (a mechanism, a bent chain's buckling)
gets ``nan`` and row status 1, and the table says how many.

:func:`load_sweep` reads the same from a TOML file (``stiffchain sweep SWEEP.toml``)::

    model = "paper-four-link"          # a bundled model, a model file (relative to this file)
    quantities = ["critical_force", "force_2", "shape"]

    [grid]
    base_stiffness = [0.0, 0.5, 1.0]
    stiffness = {start = 0.5, stop = 2.0, num = 4}             # linspace
    "link_lengths[2]" = {start = 0.5, stop = 2.0, num = 3, scale = "log"}

or a ``[model]`` table with the keys of a model file instead of ``model = ...``.
"""

from __future__ import annotations

import itertools
import math
import os
import re
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stiffchain.critical.modes import buckling, mode_count
from stiffchain.errors import InputError, ModelFileError
from stiffchain.model.chain import TIP_CONDITIONS, Chain
from stiffchain.model.files import chain_from_mapping, load_model
from stiffchain.results import Outcome, Status
from stiffchain.studies.design import optimize_stiffness
from stiffchain.studies.executors import Executor, chunk_layout, run_chunks

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["PARAMETERS", "QUANTITIES", "SweepSpec", "SweepTable", "load_sweep", "sweep"]

FloatArray = NDArray[np.float64]
PARAMETERS = ("links", "length", "stiffness", "base_stiffness", "initial_angles", "tip")
INDEXED = ("link_lengths", "joint_stiffness", "initial_angles")
QUANTITIES = (
    "critical_force",
    "force_K",
    "shape",
    "postbuckling_slope",
    "stable",
    "optimal_gain",
    "optimal_gain_sections",
)
MAX_ROWS = 1_000_000  # a grid beyond this many rows is refused (a typo in a range, not a study)
ROWS_PER_CHUNK = 100  # buckling rows: about 0.1 s of work per chunk
_INDEXED = re.compile(r"^(link_lengths|joint_stiffness|initial_angles)\[(\d+)\]$")
_FORCE = re.compile(r"^force_(\d+)$")

Quantity = str | Callable[[Chain], Any]


@dataclass(frozen=True, eq=False)
class SweepTable(Outcome):
    """The quantities at every point of a parameter grid.

    Attributes
    ----------
    parameters : tuple of str
        The grid's parameters, slowest varying first.
    axes : tuple of tuple
        The values of each parameter.
    quantities : tuple of str
        The names of the quantities.
    columns : dict of str to (rows,) arrays
        One column per parameter and per quantity (strings and booleans as object/bool arrays).
    row_status : (rows,) of int
        0 where every quantity was computed, 1 where the model refused the row (values ``nan``).
    elapsed : float
        Seconds spent.
    status, message
        ``UNCERTAIN`` when any row is 1 (``message`` names the first and why).
    """

    parameters: tuple[str, ...]
    axes: tuple[tuple[Any, ...], ...]
    quantities: tuple[str, ...]
    columns: dict[str, NDArray[Any]]
    row_status: NDArray[np.int8]
    elapsed: float
    status: Status
    message: str

    @property
    def shape(self) -> tuple[int, ...]:
        """The grid's shape, one length per parameter."""
        return tuple(len(a) for a in self.axes)

    def __repr__(self) -> str:
        """One line: the grid, the quantities, the status."""
        grid = " x ".join(f"{p}[{len(a)}]" for p, a in zip(self.parameters, self.axes, strict=True))
        return (
            f"SweepTable({grid}, quantities={list(self.quantities)}, rows={self.row_status.size}, "
            f"status={int(self.status)})"
        )

    def rows(self) -> list[dict[str, object]]:
        """One dict per grid point: the parameters, the quantities, ``status``."""
        names = [*self.parameters, *self.quantities]
        out = []
        for i in range(self.row_status.size):
            row: dict[str, object] = {name: _plain(self.columns[name][i]) for name in names}
            row["status"] = int(self.row_status[i])
            out.append(row)
        return out

    def to_xarray(self) -> Any:
        """An ``xarray.Dataset``: one dimension per parameter, one variable per quantity and ``status``."""
        try:
            import xarray
        except ImportError as exc:
            raise InputError("to_xarray", None, "needs xarray: pip install 'stiffchain[xarray]'") from exc
        coords = {p: list(a) for p, a in zip(self.parameters, self.axes, strict=True)}
        data = {q: (self.parameters, self.columns[q].reshape(self.shape)) for q in self.quantities}
        data["status"] = (self.parameters, self.row_status.reshape(self.shape))
        return xarray.Dataset(
            data, coords=coords, attrs={"status": int(self.status), "message": self.message}
        )

    def to_dict(self) -> dict[str, object]:
        """Plain data for JSON output: the grid and the rows."""
        return {
            "parameters": {p: list(map(_plain, a)) for p, a in zip(self.parameters, self.axes, strict=True)},
            "quantities": list(self.quantities),
            "rows": self.rows(),
            "elapsed": self.elapsed,
            "status": int(self.status),
            "message": self.message,
        }


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    return value


# --- the grid ------------------------------------------------------------------------


def _parameter_key(name: str) -> tuple[int, int]:
    """Order of application: the plain parameters, then indexed entries, then the tip."""
    if name == "tip":
        return (len(PARAMETERS) + 1, 0)
    match = _INDEXED.match(name)
    if match:
        return (len(PARAMETERS), INDEXED.index(match.group(1)))
    return (PARAMETERS.index(name), 0)


def _check_values(name: str, values: Sequence[Any], n_max: int | None) -> tuple[Any, ...]:
    if isinstance(values, (str, bytes)) or not isinstance(values, Sequence) or len(values) == 0:
        raise InputError(f"grid: {name}", values, "must be a non-empty list of values")
    if name == "tip":
        for v in values:
            if v not in TIP_CONDITIONS:
                raise InputError(f"grid: {name}", v, f"must be one of {', '.join(TIP_CONDITIONS)}")
        return tuple(values)
    checked: list[Any] = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise InputError(f"grid: {name}", v, "must be a number")
        number = float(v)
        if not math.isfinite(number):
            raise InputError(f"grid: {name}", v, "must be finite")
        if name == "links":
            if number != int(number) or number < 1:
                raise InputError(f"grid: {name}", v, "must be a whole number >= 1")
            checked.append(int(number))
            continue
        if name in ("length",) or name.startswith("link_lengths["):
            if number <= 0:
                raise InputError(f"grid: {name}", v, "a length must be positive")
        elif (name in ("stiffness", "base_stiffness") or name.startswith("joint_stiffness[")) and number < 0:
            raise InputError(f"grid: {name}", v, "a stiffness must be zero or positive")
        checked.append(number)
    match = _INDEXED.match(name)
    if match and n_max is not None and not 1 <= int(match.group(2)) <= n_max:
        raise InputError(
            f"grid: {name}", int(match.group(2)), f"must number a joint or link from 1 to {n_max}"
        )
    return tuple(checked)


def _check_grid(base: Chain, grid: Mapping[str, Sequence[Any]]) -> dict[str, tuple[Any, ...]]:
    if not isinstance(grid, Mapping) or not grid:
        raise InputError("grid", grid, "must map at least one parameter name to its values")
    n_max = None if "links" in grid else base.n
    out: dict[str, tuple[Any, ...]] = {}
    for name, values in grid.items():
        if not isinstance(name, str) or not (name in PARAMETERS or _INDEXED.match(name)):
            raise InputError(
                "grid",
                name,
                f"unknown parameter; known: {', '.join(PARAMETERS)}, and link_lengths[j], "
                "joint_stiffness[i], initial_angles[i] (numbered from 1)",
            )
        out[name] = _check_values(name, values, n_max)
    if "links" in out:
        for name in out:
            match = _INDEXED.match(name)
            if match and int(match.group(2)) > min(out["links"]):
                raise InputError(
                    f"grid: {name}",
                    int(match.group(2)),
                    f"is beyond the shortest chain of the grid ({min(out['links'])})",
                )
    rows = math.prod(len(v) for v in out.values())
    if rows > MAX_ROWS:
        raise InputError("grid", f"{rows} rows", f"at most {MAX_ROWS} rows are evaluated; coarsen the grid")
    return out


def _apply(base: Chain, setting: Mapping[str, Any]) -> Chain:
    """The base chain with one grid point's parameters (raises InputError for a refused chain)."""
    lengths = np.array(base.link_lengths, dtype=float)
    k = np.array(base.joint_stiffness, dtype=float)
    angles = np.array(base.initial_angles, dtype=float)
    tip = base.tip
    for name in sorted(setting, key=_parameter_key):
        value = setting[name]
        if name == "links":
            inner = k[1] if k.size > 1 else k[0]
            lengths = np.full(value, lengths[0])
            k = np.full(value, inner)
            k[0] = base.joint_stiffness[0]
            angles = np.full(value, angles[0])
        elif name == "length":
            lengths[:] = value
        elif name == "stiffness":
            k[:] = value
        elif name == "base_stiffness":
            k[0] = value
        elif name == "initial_angles":
            angles[:] = value
        elif name == "tip":
            tip = value
        else:
            match = _INDEXED.match(name)
            assert match is not None
            target = {"link_lengths": lengths, "joint_stiffness": k, "initial_angles": angles}[match.group(1)]
            target[int(match.group(2)) - 1] = value
    return Chain(
        lengths, k, angles, tip, axial_stiffness=None if base.axially_rigid else base.axial_stiffness
    )


# --- the quantities -------------------------------------------------------------------------


def _quantity_names(quantities: Sequence[Quantity]) -> tuple[str, ...]:
    if isinstance(quantities, str) or not isinstance(quantities, Sequence) or not quantities:
        raise InputError("quantities", quantities, "must be a non-empty list of quantity names")
    names = []
    for q in quantities:
        if callable(q):
            names.append(getattr(q, "__name__", "quantity"))
        elif isinstance(q, str) and ((q in QUANTITIES and q != "force_K") or _FORCE.match(q)):
            if _FORCE.match(q) and int(_FORCE.match(q).group(1)) < 1:  # type: ignore[union-attr]
                raise InputError("quantities", q, "force_K counts modes from 1")
            names.append(q)
        else:
            raise InputError("quantities", q, f"unknown quantity; known: {', '.join(QUANTITIES)}")
    if len(set(names)) != len(names):
        raise InputError("quantities", names, "name each quantity once")
    return tuple(names)


def _evaluate(chain: Chain, quantities: Sequence[Quantity]) -> list[Any]:
    """The quantities of one chain (raises InputError where the model refuses it)."""
    needed = [int(m.group(1)) for q in quantities if isinstance(q, str) and (m := _FORCE.match(q))]
    modal = any(
        isinstance(q, str) and q in ("critical_force", "shape", "postbuckling_slope", "stable")
        for q in quantities
    )
    result = None
    if needed or modal:
        total = mode_count(chain)
        result = buckling(chain, modes=min(max([1, *needed]), total))
    out: list[Any] = []
    for q in quantities:
        if callable(q):
            out.append(q(chain))
        elif q == "critical_force":
            assert result is not None
            out.append(result.critical_force)
        elif (m := _FORCE.match(q)) is not None:
            assert result is not None
            index = int(m.group(1)) - 1
            out.append(float(result.modes[index].load) if index < len(result.modes) else math.nan)
        elif q in ("shape", "postbuckling_slope", "stable"):
            assert result is not None
            out.append(getattr(result.modes[0], q))
        elif q == "optimal_gain":
            out.append(optimize_stiffness(chain, budget_exponent=1.0).gain)
        else:  # optimal_gain_sections
            out.append(optimize_stiffness(chain, budget_exponent=0.5).gain)
    return out


@dataclass(frozen=True)
class _Rows:
    """Evaluates a slice of the grid's rows (picklable, for worker processes)."""

    base: Chain
    names: tuple[str, ...]
    points: tuple[tuple[Any, ...], ...]
    quantities: tuple[Quantity, ...]

    def __call__(self, rows: slice) -> list[tuple[list[Any] | None, str]]:
        out: list[tuple[list[Any] | None, str]] = []
        for point in self.points[rows]:
            setting = dict(zip(self.names, point, strict=True))
            try:
                out.append((_evaluate(_apply(self.base, setting), self.quantities), ""))
            except InputError as exc:
                out.append((None, str(exc)))
        return out


def sweep(
    base: Chain,
    grid: Mapping[str, Sequence[Any]],
    quantities: Sequence[Quantity] = ("critical_force",),
    *,
    executor: Executor | None = None,
    chunk: int | None = None,
    progress: bool = False,
) -> SweepTable:
    """Every combination of the ``grid`` applied to ``base``, with its ``quantities``.

    Parameters
    ----------
    base
        The chain the parameters modify.
    grid
        Parameter name -> values (see the module docstring for the names).
    quantities
        Names from :data:`QUANTITIES` (``force_K`` as ``force_2``, ...) or functions of a chain.
    executor
        Runs chunks of rows (see :mod:`stiffchain.studies.executors`); serial without one.
    chunk
        Rows per chunk; default 100 (1 with an ``optimal_gain`` quantity).
    progress
        Progress bar on stderr (a terminal only).

    Examples
    --------
    The paper's four-link chain as its base spring is taken away: the critical force falls
    from 0.924 to 2 - sqrt(2), the mode keeps its U shape:

    >>> table = sweep(Chain.uniform(4), {"base_stiffness": [1.0, 0.0]}, ["critical_force", "shape"])
    >>> [(row["base_stiffness"], round(row["critical_force"], 4), row["shape"]) for row in table.rows()]
    [(1.0, 0.924, 'U'), (0.0, 0.5858, 'U')]
    """
    started = time.perf_counter()
    if not isinstance(base, Chain):
        raise InputError("base", base, "must be a stiffchain.Chain")
    checked = _check_grid(base, grid)
    names = _quantity_names(quantities)
    parameters = tuple(checked)
    axes = tuple(checked[p] for p in parameters)
    points = tuple(itertools.product(*axes))
    if chunk is None:
        heavy = any(isinstance(q, str) and q.startswith("optimal_gain") for q in quantities)
        per_chunk = 1 if heavy else ROWS_PER_CHUNK
    elif isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
        raise InputError("chunk", chunk, "must be a whole number >= 1")
    else:
        per_chunk = chunk
    evaluate = _Rows(base, parameters, points, tuple(quantities))
    results = [
        r
        for part in run_chunks(evaluate, chunk_layout(len(points), per_chunk), executor, progress)
        for r in part
    ]
    columns: dict[str, NDArray[Any]] = {}
    for j, p in enumerate(parameters):
        columns[p] = np.array([point[j] for point in points], dtype=object if p == "tip" else None)
    row_status = np.array([0 if values is not None else 1 for values, _ in results], dtype=np.int8)
    for j, q in enumerate(names):
        column = [values[j] if values is not None else math.nan for values, _ in results]
        kinds = {type(v) for v in column if not (isinstance(v, float) and math.isnan(v))}
        if kinds <= {bool, np.bool_} and kinds:
            columns[q] = np.array(column, dtype=object)
        elif kinds and all(issubclass(t, (int, float, np.integer, np.floating)) for t in kinds):
            columns[q] = np.array(column, dtype=float)
        else:
            columns[q] = np.array(column, dtype=object)
    failed = np.flatnonzero(row_status)
    if failed.size:
        first = int(failed[0])
        where = ", ".join(f"{p}={points[first][j]}" for j, p in enumerate(parameters))
        message = f"{failed.size} of {len(points)} rows refused (first: {where}: {results[first][1]})"
        status = Status.UNCERTAIN
    else:
        message, status = f"{len(points)} rows evaluated", Status.SUCCESS
    return SweepTable(
        parameters=parameters,
        axes=axes,
        quantities=names,
        columns=columns,
        row_status=row_status,
        elapsed=time.perf_counter() - started,
        status=status,
        message=message,
    )


# --- the TOML file ----------------------------------------------------------------------------


@dataclass(frozen=True)
class SweepSpec:
    """A sweep read from a file: the base chain, the grid and the quantities."""

    name: str
    base: Chain
    grid: dict[str, tuple[Any, ...]]
    quantities: tuple[str, ...]
    source: str


def _axis(name: str, value: Any, where: str) -> list[Any]:
    """A list as written, or ``{start, stop, num[, scale = "linear" | "log"]}``."""
    if isinstance(value, list):
        return value
    if isinstance(value, Mapping):
        unknown = set(value) - {"start", "stop", "num", "scale"}
        if unknown or not {"start", "stop", "num"} <= set(value):
            raise ModelFileError(
                f"{where}: grid: {name}",
                dict(value),
                "a range is {start = A, stop = B, num = N[, scale = 'log']}",
            )
        start, stop, num, scale = value["start"], value["stop"], value["num"], value.get("scale", "linear")
        if isinstance(num, bool) or not isinstance(num, int) or not 1 <= num <= MAX_ROWS:
            raise ModelFileError(f"{where}: grid: {name}: num", num, "must be a whole number >= 1")
        for key, number in (("start", start), ("stop", stop)):
            if isinstance(number, bool) or not isinstance(number, (int, float)) or not math.isfinite(number):
                raise ModelFileError(f"{where}: grid: {name}: {key}", number, "must be a finite number")
        if scale == "linear":
            return [float(v) for v in np.linspace(start, stop, num)]
        if scale == "log":
            if not (start > 0 and stop > 0):
                raise ModelFileError(f"{where}: grid: {name}", dict(value), "a log range needs positive ends")
            return [float(v) for v in np.geomspace(start, stop, num)]
        raise ModelFileError(f"{where}: grid: {name}: scale", scale, "must be 'linear' or 'log'")
    raise ModelFileError(f"{where}: grid: {name}", value, "must be a list of values or a range table")


def load_sweep(path: str | os.PathLike[str]) -> SweepSpec:
    """Read a sweep file (TOML, see the module docstring); errors name the file and the key."""
    where = os.fspath(path)
    file = Path(where)
    if file.suffix.lower() != ".toml":
        raise ModelFileError("sweep", where, "a sweep file is TOML and its name ends in .toml")
    try:
        text = file.read_bytes().decode("utf-8-sig")
    except FileNotFoundError:
        raise ModelFileError("sweep", where, "no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        reason = (exc.strerror or str(exc)) if isinstance(exc, OSError) else str(exc)
        raise ModelFileError("sweep", where, f"cannot be read: {reason}") from None
    try:
        data = tomllib.loads(text)
    except ValueError as exc:
        raise ModelFileError("sweep", where, f"is not valid TOML: {exc}") from None
    unknown = sorted(set(data) - {"model", "quantities", "grid", "name", "description"})
    if unknown:
        raise ModelFileError(
            f"{where}: {unknown[0]}",
            data[unknown[0]],
            "unknown key; known: model, quantities, grid, name, description",
        )
    model = data.get("model")
    if isinstance(model, str):
        bare = "/" not in model and Path(model).suffix == ""
        found = load_model(model if bare else file.parent / model)
    elif isinstance(model, Mapping):
        found = chain_from_mapping(model, where=f"{where}: model")
    else:
        raise ModelFileError(
            f"{where}: model", model, "give a bundled model's name, a model file or a [model] table"
        )
    if found.load.load_table() or found.load.tip in ("pinned", "clamped"):
        raise ModelFileError(
            f"{where}: model", model, "a sweep takes a roller or free chain without loads (no [load] table)"
        )
    grid_data = data.get("grid")
    if not isinstance(grid_data, Mapping) or not grid_data:
        raise ModelFileError(f"{where}: grid", grid_data, "give a [grid] table of parameter = [values]")
    grid = {name: tuple(_axis(name, value, where)) for name, value in grid_data.items()}
    quantities = data.get("quantities", ["critical_force"])
    if not isinstance(quantities, list) or not all(isinstance(q, str) for q in quantities):
        raise ModelFileError(f"{where}: quantities", quantities, "must be a list of quantity names")
    try:
        checked = _check_grid(found.chain, grid)
        names = _quantity_names(quantities)
    except InputError as exc:
        raise ModelFileError(f"{where}: {exc.argument}", exc.value, exc.why) from None
    name = data.get("name", file.stem)
    return SweepSpec(str(name), found.chain, checked, names, where)
