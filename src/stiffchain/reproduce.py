"""Regenerate every figure and table of the paper: images, CSV data and one HTML report.

:func:`reproduce` runs one step per figure or table (:data:`STEPS`), each drawing its
PNG, writing the numbers behind it as CSV and comparing what it computed with what the
paper prints (:data:`stiffchain.report.PAPER`).  The steps live in
:mod:`stiffchain.paper_figures` (Fig. 2-16) and :mod:`stiffchain.paper_tables`
(Tables 1-3) and write through a :class:`~stiffchain.recorder.Recorder`.  A step that
raises is reported as ``failed`` with the error, and nothing it drew is kept.

The output is atomic: everything is built in a hidden sibling folder of ``out`` and
renamed into place at the end, so an interrupted run leaves no half report, and a
previous report is replaced only by a complete one.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import __version__
from .errors import InputError
from .paper_figures import (
    step_fig2,
    step_fig3,
    step_fig5,
    step_fig6,
    step_fig7,
    step_fig8,
    step_fig9,
    step_fig11,
    step_fig12,
    step_fig13,
    step_fig14,
    step_fig15,
    step_fig16,
)
from .paper_tables import step_table1, step_table2, step_table3
from .recorder import Recorder, write_csv
from .report import Comparison, FigureReport, write_html

__all__ = ["MARKER", "STEPS", "Recorder", "ReproduceResult", "Step", "reproduce"]

MARKER = ".stiffchain-report"  # a file that marks a folder as written by reproduce
REPORT_NAME = "report.html"


@dataclass(frozen=True)
class ReproduceResult:
    """What :func:`reproduce` wrote: the folder, one :class:`FigureReport` per step, the run time."""

    out: Path
    figures: tuple[FigureReport, ...]
    seconds: float

    @property
    def report(self) -> Path:
        """The HTML report."""
        return self.out / REPORT_NAME

    @property
    def comparisons(self) -> tuple[Comparison, ...]:
        """Every comparison with the paper, in report order."""
        return tuple(c for f in self.figures for c in f.comparisons)

    @property
    def failed(self) -> tuple[FigureReport, ...]:
        """Steps that raised an unexpected error."""
        return tuple(f for f in self.figures if f.status == "failed")


StepFunction = Callable[[Recorder], None]


@dataclass(frozen=True)
class Step:
    """One figure or table: a key (file prefix), a title and the function that makes it."""

    key: str
    title: str
    run: StepFunction = field(repr=False)


STEPS: tuple[Step, ...] = (
    Step("fig02", "Fig. 2: two-link chain, straight (alpha = 0)", step_fig2),
    Step("fig03", "Fig. 3: two-link chain, bent (alpha = pi/6)", step_fig3),
    Step("fig05", "Fig. 5: three-link chain, straight and quasi-straight", step_fig5),
    Step("fig06", "Fig. 6: three-link shapes after buckling (U and Z)", step_fig6),
    Step("fig07", "Fig. 7: three-link chain, initial U configuration", step_fig7),
    Step("fig08", "Fig. 8: three-link chain, initial Z configuration", step_fig8),
    Step("fig09", "Fig. 9: energy curves E(φ) of the initial Z configuration", step_fig9),
    Step("fig11", "Fig. 11: energy map of the four-link U shape (δx = 0.4L)", step_fig11),
    Step("fig12", "Fig. 12: four-link U shape, force-deflection", step_fig12),
    Step("fig13", "Fig. 13: energy map of the four-link Z shape (δx = 0.4L)", step_fig13),
    Step("fig14", "Fig. 14: four-link Z shape, force-deflection and quasi-buckling", step_fig14),
    Step("fig15", "Fig. 15: four-link shapes after buckling (U, ZU, Z)", step_fig15),
    Step("fig16", "Fig. 16: energy map of the straight four-link chain (δx = 0.5L)", step_fig16),
    Step("table1", "Table 1: four-link initial shapes, tip at (3.8L, 0)", step_table1),
    Step("table2", "Table 2: eigenvalues and eigenvectors of B^-1 A", step_table2),
    Step("table3", "Table 3: four-link buckled shapes, forces and energy factors", step_table3),
)


# --- the runner -----------------------------------------------------------------------


def _run_step(step: Step, folder: Path, cache: dict[str, Any]) -> FigureReport:
    rec = Recorder(folder, step.key, cache)
    start = time.perf_counter()
    status, reason = "ok", ""
    try:
        step.run(rec)
    except Exception as exc:  # a bug or a solver failure: reported, never hidden
        status, reason = "failed", f"{type(exc).__name__}: {exc}"
    finally:
        _close_figures()
    if status == "failed":
        for name in rec.images + rec.data:  # never show a figure from a step that did not finish
            (folder / name).unlink(missing_ok=True)
        rec.images.clear()
        rec.data.clear()
    return FigureReport(
        key=step.key, title=step.title, status=status, images=tuple(rec.images), data=tuple(rec.data),
        comparisons=tuple(rec.comparisons), notes=tuple(rec.notes), reason=reason,
        seconds=time.perf_counter() - start,
    )


def _close_figures() -> None:
    """Close any figure a step opened with pyplot (the steps here draw on unregistered figures)."""
    if "matplotlib.pyplot" in sys.modules:
        sys.modules["matplotlib.pyplot"].close("all")


def _check_out(out: Path) -> None:
    if out.exists():
        if not out.is_dir():
            raise InputError("out", str(out), "exists and is not a folder")
        if any(out.iterdir()) and not (out / MARKER).exists():
            raise InputError("out", str(out), "exists and is not a stiffchain report; choose another folder")


def reproduce(
    out: str | Path = "stiffchain-report",
    *,
    progress: Callable[[str], None] | None = None,
    steps: Sequence[Step] | None = None,
) -> ReproduceResult:
    """Regenerate the paper's figures and tables into ``out``: PNG, CSV and ``report.html``.

    Parameters
    ----------
    out
        Folder to write; a previous report there is replaced only when the new one is
        complete.  A non-empty folder that is not a report is refused.
    progress
        Called with one line of text as each step starts and ends.
    steps
        The steps to run (default :data:`STEPS`: every figure and table).

    Returns
    -------
    ReproduceResult
        The folder, one :class:`~stiffchain.report.FigureReport` per step, the run time.
    """
    target = Path(out).absolute()
    _check_out(target)
    chosen = tuple(STEPS if steps is None else steps)
    say = progress or (lambda _line: None)
    target.parent.mkdir(parents=True, exist_ok=True)
    build = Path(tempfile.mkdtemp(prefix=f".{target.name}.partial-", dir=target.parent))
    mask = os.umask(0o022)
    os.umask(mask)
    os.chmod(build, 0o777 & ~mask)  # mkdtemp makes the folder private; give it the usual mode
    start = time.perf_counter()
    try:
        cache: dict[str, Any] = {}
        figures = []
        width = len(str(len(chosen)))
        for i, step in enumerate(chosen, 1):
            say(f"[{i:>{width}}/{len(chosen)}] {step.title} ...")
            figure = _run_step(step, build, cache)
            tail = f": {figure.reason}" if figure.reason else ""
            say(f"[{i:>{width}}/{len(chosen)}] {figure.status} in {figure.seconds:.1f} s{tail}")
            figures.append(figure)
        seconds = time.perf_counter() - start
        _write_summary(build, figures)
        write_html(build / REPORT_NAME, figures, folder=build, preamble=_preamble(seconds))
        (build / MARKER).write_text(f"stiffchain {__version__}\n", encoding="utf-8")
        _swap_into_place(build, target)
    except BaseException:
        shutil.rmtree(build, ignore_errors=True)
        raise
    return ReproduceResult(out=target, figures=tuple(figures), seconds=time.perf_counter() - start)


def _preamble(seconds: float) -> list[str]:
    return [
        f"Generated by stiffchain {__version__} in {seconds:.1f} s. Forces are in units of k/L and lengths "
        "in units of L (equal links L, joint stiffness k). The axial force is drawn as the compression "
        "-f_x (the paper's F > 0); f_x, f_y are the force applied to the tip in the base frame; δx is "
        "the tip shortening x0 - x.",
        "Solid lines are stable equilibria, dashed lines unstable ones. 'agrees' means equal to the "
        "digits the paper prints; every difference has a note.",
    ]


def _write_summary(folder: Path, figures: Sequence[FigureReport]) -> None:
    rows = [{"figure": f.key, **c.to_row()} for f in figures for c in f.comparisons]
    write_csv(folder / "comparisons.csv", rows)
    write_csv(folder / "figures.csv", [{"figure": f.key, "title": f.title, "status": f.status,
                                         "reason": f.reason, "seconds": round(f.seconds, 3),
                                         "images": " ".join(f.images),
                                         "data": " ".join(f.data)} for f in figures])


def _swap_into_place(build: Path, target: Path) -> None:
    """Rename ``build`` to ``target``; an old ``target`` is moved aside first and removed after."""
    old: Path | None = None
    if target.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
        old.rmdir()
        os.replace(target, old)
    try:
        os.replace(build, target)
    except BaseException:
        if old is not None:
            os.replace(old, target)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
