"""Regenerate every figure and table of the paper: images, CSV data and one HTML report.

:func:`reproduce` runs one step per figure or table (:data:`STEPS`), each drawing its
PNG, writing the numbers behind it as CSV and comparing what it computed with what the
paper prints (:data:`stiffchain.paper.report.PAPER`).  The steps live in
:mod:`stiffchain.paper.figures` (Fig. 2-16) and :mod:`stiffchain.paper.tables`
(Tables 1-3) and write through a :class:`~stiffchain.paper.recorder.Recorder`.  A step that
raises is reported as ``failed`` with the error, and nothing it drew is kept; an
operating-system error (a full disk, a read-only folder) ends the run instead.

The user's files come first.  Everything is built in a hidden sibling folder
(``.NAME.partial-*``) and only a complete report, every step ``ok`` (or
``partial=True``), is put in place, by one atomic exchange of the two folders, so at
every moment ``out`` holds the old report or the new one.  Only a folder that carries
:data:`MARKER` (our own report) or an empty one is ever replaced: a symbolic link,
the working folder, or any folder with other files is refused, also when it appears
while the run computes.  A lock file beside ``out`` refuses a second run on the same
folder, and folders that a killed run left behind are removed by the next one.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import fcntl
import glob
import os
import shutil
import stat
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from stiffchain import __version__
from stiffchain.errors import InputError, StiffchainError
from stiffchain.explorer import explore, explorer_page
from stiffchain.model.files import load_model
from stiffchain.output import umask, write_csv, write_file
from stiffchain.paper.figures import (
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
from stiffchain.paper.recorder import Recorder
from stiffchain.paper.report import Comparison, FigureReport, write_html
from stiffchain.paper.tables import step_table1, step_table2, step_table3
from stiffchain.results import Outcome, Status

__all__ = ["MARKER", "STEPS", "Recorder", "ReproduceResult", "Step", "reproduce"]

MARKER = ".stiffchain-report"  # a file that marks a folder as written by reproduce
BUILDING = ".stiffchain-building"  # marks a build folder (removed when the report is finished)
REPORT_NAME = "report.html"


@dataclass(frozen=True, eq=False)
class ReproduceResult(Outcome):
    """What :func:`reproduce` wrote: the folder, one :class:`FigureReport` per step, the run time.

    ``status`` is ``SUCCESS`` when every step ran and the report was put in place,
    ``UNCERTAIN`` otherwise (``message`` names the failed steps; derived, not passed).
    """

    out: Path
    figures: tuple[FigureReport, ...]
    seconds: float
    written: bool = True  # False: a step failed and the report was not put in place
    status: Status = field(init=False)
    message: str = field(init=False)

    def __post_init__(self) -> None:
        failed = [f.key for f in self.figures if f.status == "failed"]
        if failed:
            status, message = Status.UNCERTAIN, f"failed: {', '.join(failed)}"
        elif not self.written:
            status, message = Status.UNCERTAIN, "the report was not put in place"
        else:
            status, message = Status.SUCCESS, f"{len(self.figures)} steps written"
        object.__setattr__(self, "status", status)
        object.__setattr__(self, "message", message)

    def __repr__(self) -> str:
        """One line: where, how many steps, the status."""
        return (
            f"ReproduceResult(out={str(self.out)!r}, {len(self.figures)} steps, "
            f"{self.seconds:.1f} s, status={int(self.status)}, message={self.message[:80]!r})"
        )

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


# --- the runner


def _run_step(step: Step, folder: Path, cache: dict[str, Any]) -> FigureReport:
    rec = Recorder(folder, step.key, cache)
    before = set(os.listdir(folder))
    figures_before = _pyplot_figures()
    start = time.perf_counter()
    status, reason = "ok", ""
    try:
        step.run(rec)
    except (OSError, MemoryError):  # the machine, not the step: end the run, keep the old report
        raise
    except Exception as exc:  # a bug or a solver failure: reported, never hidden
        status, reason = "failed", f"{type(exc).__name__}: {exc}"
    finally:
        _close_figures(figures_before)
    if status == "failed":  # never show a file from a step that did not finish, registered or not
        for name in set(os.listdir(folder)) - before:
            (folder / name).unlink(missing_ok=True)
        rec.images.clear()
        rec.data.clear()
    return FigureReport(
        key=step.key,
        title=step.title,
        status=status,
        images=tuple(rec.images),
        data=tuple(rec.data),
        comparisons=tuple(rec.comparisons),
        notes=tuple(rec.notes),
        reason=reason,
        seconds=time.perf_counter() - start,
    )


def _pyplot_figures() -> set[int]:
    """Numbers of the figures open in pyplot now (none if pyplot was never imported)."""
    if "matplotlib.pyplot" not in sys.modules:
        return set()
    return set(sys.modules["matplotlib.pyplot"].get_fignums())


def _close_figures(keep: set[int]) -> None:
    """Close the figures a step opened with pyplot, and only those: the caller's stay open
    (the steps here draw on unregistered figures, so usually there are none)."""
    if "matplotlib.pyplot" in sys.modules:
        pyplot = sys.modules["matplotlib.pyplot"]
        for number in set(pyplot.get_fignums()) - keep:
            pyplot.close(number)


def reproduce(
    out: str | Path = "stiffchain-report",
    *,
    progress: Callable[[str], None] | None = None,
    steps: Sequence[Step] | None = None,
    partial: bool = False,
) -> ReproduceResult:
    """Regenerate the paper's figures and tables into ``out``: PNG, CSV and ``report.html``.

    Parameters
    ----------
    out
        Folder to write: absent, empty, or a previous report (which is replaced only
        when the new one is complete).  Anything else is refused with an
        :class:`~stiffchain.errors.InputError`, and so is a second run on the same folder.
    progress
        Called with one line of text as each step starts and ends.
    steps
        The steps to run (default :data:`STEPS`: every figure and table).
    partial
        Put the report in place even when a step failed (default: keep the previous
        one and return with ``written=False``).

    Returns
    -------
    ReproduceResult
        The folder, one :class:`~stiffchain.paper.report.FigureReport` per step, the run time
        and whether the report was written.
    """
    target = Path(out).absolute()
    _check_out(target)
    chosen = tuple(STEPS if steps is None else steps)
    say = progress or (lambda _line: None)
    start = time.perf_counter()
    with _locked(target):
        _clean_leftovers(target)
        _check_out(target)
        build = Path(tempfile.mkdtemp(prefix=f".{target.name[:200]}.partial-", dir=target.parent))
        try:
            os.chmod(build, 0o777 & ~umask())  # mkdtemp makes the folder private; give it the usual mode
            write_file(build / BUILDING, f"stiffchain {__version__}\n")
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
            written = partial or all(f.status == "ok" for f in figures)
            if written:
                _write_summary(build, figures)
                links = _write_explorers(build, say) if chosen == tuple(STEPS) else []  # the full report
                write_html(
                    build / REPORT_NAME, figures, folder=build, preamble=_preamble(seconds), links=links
                )
                write_file(build / MARKER, f"stiffchain {__version__}\n")
                (build / BUILDING).unlink()
                _put_in_place(build, target)
        finally:
            if build.exists():  # the unfinished build, or the previous report the swap moved here
                _remove_ours(build)
    return ReproduceResult(
        out=target, figures=tuple(figures), seconds=time.perf_counter() - start, written=written
    )


EXPLORED_MODELS = ("paper-four-link", "paper-four-link-z")  # the paper's main chains, one explorer page each


def _write_explorers(folder: Path, say: Callable[[str], None]) -> list[tuple[str, str]]:
    """An explorer page (:mod:`stiffchain.explorer`) for each :data:`EXPLORED_MODELS`: the report's links."""
    links = []
    for name in EXPLORED_MODELS:
        model = load_model(name)
        try:
            data = explore(
                model.chain, name=model.name, description=model.description, points=31, map_frames=5
            )
        except StiffchainError as exc:  # the report goes on without this page, and says so
            say(f"explorer {name}: not written: {exc}")
            continue
        page = f"explorer-{name}.html"
        write_file(folder / page, explorer_page(data))
        links.append((f"{name}: {model.description}", page))
    return links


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
    write_csv(
        folder / "figures.csv",
        [
            {
                "figure": f.key,
                "title": f.title,
                "status": f.status,
                "reason": f.reason,
                "seconds": round(f.seconds, 3),
                "images": " ".join(f.images),
                "data": " ".join(f.data),
            }
            for f in figures
        ],
    )


# --- the folder: what may be replaced, the lock, the atomic exchange -----------------------


def _check_out(out: Path) -> None:
    """Refuse an ``out`` that is not absent, an empty folder or one of our reports."""
    kind = _kind(out)
    if kind == "link":
        raise InputError("--out", str(out), "is a symbolic link; give the folder itself")
    here = Path.cwd().resolve()
    if out.resolve() == here or out.resolve() in here.parents:
        raise InputError("--out", str(out), "is the current folder or holds it; give a new folder name")
    if kind == "other":
        raise InputError("--out", str(out), "exists and is not a folder")
    if kind == "foreign":
        raise InputError("--out", str(out), "exists and is not a stiffchain report; choose another folder")
    if not out.parent.is_dir():  # as for every other output: the folder is made, its parent is not
        raise InputError("--out", str(out), f"folder {str(out.parent)!r} does not exist")


def _kind(path: Path) -> str:
    """What is at ``path``: absent, link, other (not a folder), empty, ours (a report) or foreign."""
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return "absent"
    if stat.S_ISLNK(mode):
        return "link"
    if not stat.S_ISDIR(mode):
        return "other"
    if (path / MARKER).is_file() or (path / BUILDING).is_file():
        return "ours"
    with os.scandir(path) as entries:
        return "foreign" if any(entries) else "empty"


def _remove_ours(path: Path) -> None:
    """Remove a folder of ours (marked), or an empty one; anything else is left alone."""
    kind = _kind(path)
    if kind == "ours":
        shutil.rmtree(path)
    elif kind == "empty":
        with contextlib.suppress(OSError):
            path.rmdir()


@contextlib.contextmanager
def _locked(target: Path) -> Iterator[None]:
    """Hold ``.NAME.lock`` beside ``target``; a second run on the same folder is refused."""
    lock = target.parent / f".{target.name[:200]}.lock"
    while True:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o666 & ~umask())
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise InputError(
                "--out",
                str(target),
                "another stiffchain reproduce is writing this folder; wait for it to finish",
            ) from None
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(lock))
        except FileNotFoundError:  # the run before us removed it after we opened it
            same = False
        if same:
            break
        os.close(fd)
    try:
        yield
    finally:
        with contextlib.suppress(OSError):
            lock.unlink()  # while still locked, so no other run can hold the unlinked file
        os.close(fd)


def _clean_leftovers(target: Path) -> None:
    """Remove what a killed run on ``target`` left beside it (called under the lock)."""
    for prefix in (f".{target.name[:200]}.partial-", f".{target.name[:200]}.old-"):
        for entry in target.parent.glob(glob.escape(prefix) + "*"):
            if prefix.endswith(".old-") and _kind(target) == "absent" and (entry / MARKER).is_file():
                os.rename(entry, target)  # killed between the two renames of the fallback swap
            else:
                _remove_ours(entry)


def _put_in_place(build: Path, target: Path) -> None:
    """Move the finished ``build`` to ``target`` in one step; what was there ends up at ``build``.

    With ``renameat2`` (Linux) the two folders are exchanged atomically; what came out
    is checked once more (it must be a report of ours or empty) and swapped back
    otherwise, so a folder the user made meanwhile is never touched.  Without it, the
    old report is renamed aside first (a kill in between is repaired by the next run).
    """
    try:
        _renameat2(build, target, _RENAME_NOREPLACE)
        return
    except FileExistsError:
        pass
    except OSError as exc:
        if exc.errno not in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
            raise
        _put_in_place_by_renames(build, target)
        return
    _renameat2(build, target, _RENAME_EXCHANGE)
    if _kind(build) not in ("ours", "empty"):
        _renameat2(build, target, _RENAME_EXCHANGE)
        _refuse_changed(target)


def _put_in_place_by_renames(build: Path, target: Path) -> None:
    if _kind(target) == "absent":
        try:
            os.rename(build, target)  # fails if a non-empty folder appeared meanwhile
        except OSError as exc:
            if exc.errno in (errno.ENOTEMPTY, errno.EEXIST, errno.ENOTDIR):
                _refuse_changed(target)
            raise
        return
    old = Path(tempfile.mkdtemp(prefix=f".{target.name[:200]}.old-", dir=target.parent))
    old.rmdir()
    os.rename(target, old)
    if _kind(old) not in ("ours", "empty"):
        os.rename(old, target)
        _refuse_changed(target)
    os.rename(build, target)
    os.rename(old, build)  # removed with the build folder


def _refuse_changed(target: Path) -> None:
    raise InputError(
        "--out",
        str(target),
        "something other than a stiffchain report appeared there "
        "while the report was computed; it was left as it is and no report was written",
    )


_RENAME_NOREPLACE = 1
_RENAME_EXCHANGE = 2


def _renameat2(src: Path, dst: Path, flags: int) -> None:
    """``renameat2(2)``: rename with ``RENAME_NOREPLACE`` or ``RENAME_EXCHANGE``."""
    function = getattr(ctypes.CDLL(None, use_errno=True), "renameat2", None)
    if function is None:
        raise OSError(errno.ENOSYS, os.strerror(errno.ENOSYS))
    at_fdcwd = -100
    if function(at_fdcwd, os.fsencode(src), at_fdcwd, os.fsencode(dst), flags) != 0:
        code = ctypes.get_errno()
        raise OSError(code, os.strerror(code), str(src), None, str(dst))
