"""What one step of ``stiffchain reproduce`` writes: images, CSV data, comparisons and notes.

:class:`Recorder` is handed to each step of :data:`stiffchain.reproduce.STEPS`; it
saves the step's figures and tables into the build folder and collects its
comparisons with the paper and its notes.  :func:`write_csv` and :func:`branch_rows`
are the one CSV format of the report (floats written with ``repr``, so they read back
exactly).  :func:`new_figure` makes the figure a step draws on.

It is a module of its own, below both the runner (:mod:`stiffchain.reproduce`, which
holds the registry of steps) and the step modules (:mod:`stiffchain.paper_figures`,
:mod:`stiffchain.paper_tables`), so that the runner imports the steps without an
import cycle.
"""

from __future__ import annotations

import csv
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .path import Branch
from .report import Comparison

__all__ = ["DPI", "Recorder", "branch_rows", "new_figure", "write_csv"]

DPI = 110  # resolution of the report's PNG images


class Recorder:
    """What one step writes: files (into the build folder), comparisons and notes.

    ``cache`` is shared by every step of one run, so a path that two figures draw is
    computed once.
    """

    def __init__(self, folder: Path, key: str, cache: dict[str, Any]) -> None:
        self.folder = folder
        self.key = key
        self.cache = cache
        self.images: list[str] = []
        self.data: list[str] = []
        self.comparisons: list[Comparison] = []
        self.notes: list[str] = []

    def figure(self, fig: Any, suffix: str = "") -> str:
        """Save a matplotlib figure as ``<key><suffix>.png``."""
        name = f"{self.key}{suffix}.png"
        fig.savefig(self.folder / name, dpi=DPI)
        self.images.append(name)
        return name

    def csv(self, suffix: str, rows: Sequence[dict[str, object]]) -> str:
        """Write ``rows`` (dicts with the same keys) as ``<key><suffix>.csv``."""
        name = f"{self.key}{suffix}.csv"
        write_csv(self.folder / name, rows)
        self.data.append(name)
        return name

    def branches_csv(self, suffix: str, branches: Iterable[Branch]) -> str:
        """Write every point of ``branches`` as ``<key><suffix>.csv``."""
        return self.csv(suffix, [row for b in branches for row in branch_rows(b)])

    def compare(self, comparison: Comparison) -> None:
        self.comparisons.append(comparison)

    def note(self, text: str) -> None:
        self.notes.append(text)


def write_csv(path: Path, rows: Sequence[dict[str, object]]) -> None:
    """Write ``rows`` to ``path``; the header is the union of their keys, in order of appearance."""
    keys: list[str] = []
    for row in rows:
        keys.extend(k for k in row if k not in keys)
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=keys or ["empty"])
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _cell(v) for k, v in row.items()})


def _cell(value: object) -> object:
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple, np.ndarray)):
        return " ".join(repr(float(v)) for v in value)
    return value


def branch_rows(branch: Branch) -> list[dict[str, object]]:
    """One CSV row per point of ``branch``: label, tip, force, stability, shape, residual, angles."""
    rows = []
    for p in branch.points:
        row: dict[str, object] = {"branch": branch.label, "dx": p.dx, "dy": p.dy, "fx": p.fx, "fy": p.fy,
                                  "index": p.index, "stable": p.stable, "shape": p.shape,
                                  "tangent_stiffness": p.tangent_stiffness, "residual": p.residual}
        for i, q in enumerate(p.joint_angles, 1):
            row[f"q{i}"] = float(q)
        rows.append(row)
    return rows


def new_figure(rows: int = 1, cols: int = 1, size: tuple[float, float] | None = None) -> tuple[Any, Any]:
    """A new figure (not registered with pyplot) and its ``(rows, cols)`` array of axes."""
    # Imported here, not at the top: the command line imports every subcommand (so this module)
    # to build its parser; matplotlib (~0.3 s) is loaded only when a figure is drawn.
    from matplotlib.figure import Figure

    fig = Figure(figsize=size or (6.2 * cols, 4.4 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    return fig, axes
