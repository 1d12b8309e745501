"""What one step of ``stiffchain reproduce`` writes: images, CSV data, comparisons and notes.

:class:`Recorder` is handed to each step of :data:`stiffchain.paper.runner.STEPS`; it
saves the step's figures and tables into the build folder and collects its
comparisons with the paper and its notes.  Every file goes through
:func:`stiffchain.output.write_file` in the one CSV format of :mod:`stiffchain.output`,
the same as ``curve --csv``.  :func:`new_figure` makes the figure a step draws on.

It is a module of its own, below both the runner (:mod:`stiffchain.paper.runner`, which
holds the registry of steps) and the step modules (:mod:`stiffchain.paper.figures`,
:mod:`stiffchain.paper.tables`), so that the runner imports the steps without an
import cycle.
"""

from __future__ import annotations

import io
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from stiffchain.output import branch_rows, write_csv, write_file
from stiffchain.paper.report import Comparison
from stiffchain.results import Branch

__all__ = ["DPI", "Recorder", "new_figure"]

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
        image = io.BytesIO()
        fig.savefig(image, format="png", dpi=DPI)
        write_file(self.folder / name, image.getvalue())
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
        return self.csv(suffix, branch_rows(branches))

    def compare(self, comparison: Comparison) -> None:
        self.comparisons.append(comparison)

    def note(self, text: str) -> None:
        self.notes.append(text)


def new_figure(rows: int = 1, cols: int = 1, size: tuple[float, float] | None = None) -> tuple[Any, Any]:
    """A new figure (not registered with pyplot) and its ``(rows, cols)`` array of axes."""
    # Imported here, not at the top: the command line imports every subcommand (so this module)
    # to build its parser; matplotlib (~0.3 s) is loaded only when a figure is drawn.
    from matplotlib.figure import Figure

    fig = Figure(figsize=size or (6.2 * cols, 4.4 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    return fig, axes
