"""What the tool writes, under faults: reproduce never loses data, curve --csv writes only regular
files and only on success, and the command line fails in one line (exit 1, 2 or 130)."""

from __future__ import annotations

import argparse
import errno
import math
import os
import sys
import threading
import warnings
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import stiffchain.cli.curve as curve_cli
import stiffchain.output as output_module
import stiffchain.paper.recorder as recorder_module
import stiffchain.paper.runner as reproduce_module
from stiffchain import InputError
from stiffchain.cli import build_parser, main
from stiffchain.output import branch_rows, cell, check_target, csv_text
from stiffchain.paper.recorder import Recorder
from stiffchain.paper.runner import BUILDING, MARKER, STEPS, Step, reproduce
from stiffchain.results import Status

# --- reproduce: fast steps -----------------------------------------------------------------


def _quick(rec: Recorder) -> None:
    rec.csv("", [{"x": 1.0, "ok": True}])


QUICK = Step("quick", "A quick step", _quick)


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def _siblings(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.parent.iterdir())


@pytest.fixture(params=["exchange", "renames"])
def swap(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Run each test with the atomic exchange (Linux) and with the two-rename fallback."""
    if request.param == "renames":

        def no_renameat2(src: Path, dst: Path, flags: int) -> None:
            raise OSError(errno.ENOSYS, "not here")

        monkeypatch.setattr(reproduce_module, "_renameat2", no_renameat2)
    return str(request.param)


def test_a_folder_that_appears_during_the_run_is_never_touched(tmp_path: Path, swap: str) -> None:
    out = tmp_path / "X"

    def user_makes_x(rec: Recorder) -> None:  # the user creates X while the report is computed
        out.mkdir()
        (out / "my-thesis.tex").write_text("precious")

    with pytest.raises(InputError, match="appeared there"):
        reproduce(out, steps=[QUICK, Step("user", "user", user_makes_x)])
    assert _snapshot(out) == {"my-thesis.tex": b"precious"}
    assert _siblings(out) == ["X"]  # and no build folder or lock file is left


def test_an_empty_folder_or_a_report_is_replaced_only_by_a_complete_report(tmp_path: Path, swap: str) -> None:
    out = tmp_path / "X"
    out.mkdir()
    reproduce(out, steps=[QUICK])  # an empty folder may be used
    assert (out / MARKER).is_file() and (out / "quick.csv").is_file()
    before = _snapshot(out)

    def broken(rec: Recorder) -> None:
        raise RuntimeError("solver exploded")

    result = reproduce(out, steps=[QUICK, Step("bad", "Broken", broken)])
    assert not result.written and _snapshot(out) == before  # the old report stays
    result = reproduce(out, steps=[QUICK, Step("bad", "Broken", broken)], partial=True)
    assert result.written and "solver exploded" in (out / "report.html").read_text(encoding="utf-8")
    assert _siblings(out) == ["X"]


def test_disk_full_keeps_the_previous_report(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, swap: str, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "X"
    assert main(["reproduce", "--out", str(out), "--only", "table2", "--quiet"]) == 0
    before = _snapshot(out)
    real = output_module.write_file
    calls = {"n": 0}

    def full_disk(path: Any, data: Any, **kwargs: Any) -> Path:
        calls["n"] += 1
        if calls["n"] > 2:  # a few files fit, then the disk is full (half a file written)
            Path(path).write_bytes(
                bytes(data[: len(data) // 2], "utf-8") if isinstance(data, str) else data[: len(data) // 2]
            )
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        return real(path, data, **kwargs)

    monkeypatch.setattr(recorder_module, "write_file", full_disk)
    monkeypatch.setattr(output_module, "write_file", full_disk)
    capsys.readouterr()
    assert main(["reproduce", "--out", str(out), "--only", "fig02", "table1", "table3", "--quiet"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "No space left on device" in err and "Traceback" not in err
    assert _snapshot(out) == before
    assert _siblings(out) == ["X"]


def test_stale_leftovers_of_killed_runs_are_cleaned(tmp_path: Path, swap: str) -> None:
    out = tmp_path / "X"
    stale = tmp_path / ".X.partial-abc12345"
    stale.mkdir()
    (stale / BUILDING).write_text("stiffchain")
    (stale / "fig02.png").write_bytes(b"half")
    foreign = tmp_path / ".X.partial-mine"  # same pattern, not ours: left alone
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    (tmp_path / ".X.lock").write_text("")  # a lock file of a killed run (the lock itself died with it)
    reproduce(out, steps=[QUICK])
    assert _siblings(out) == [".X.partial-mine", "X"]
    assert (foreign / "notes.txt").read_text() == "mine"


def test_a_kill_between_the_fallback_renames_is_repaired(tmp_path: Path) -> None:
    out = tmp_path / "X"
    reproduce(out, steps=[QUICK])
    before = _snapshot(out)
    os.rename(out, tmp_path / ".X.old-zz9")  # where the fallback swap moves the old report first

    def broken(rec: Recorder) -> None:
        raise RuntimeError("no")

    assert not reproduce(out, steps=[Step("bad", "Broken", broken)]).written
    assert _snapshot(out) == before and _siblings(out) == ["X"]


def test_a_second_run_on_the_same_folder_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "X"
    started, release = threading.Event(), threading.Event()

    def slow(rec: Recorder) -> None:
        started.set()
        release.wait(30)
        _quick(rec)

    results: list[object] = []
    steps = [Step("slow", "Slow", slow)]
    first = threading.Thread(target=lambda: results.append(reproduce(out, steps=steps)))
    first.start()
    try:
        assert started.wait(30)
        with pytest.raises(InputError, match="another stiffchain reproduce"):
            reproduce(out, steps=[QUICK])
        assert main(["reproduce", "--out", str(out), "--only", "table2", "--quiet"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "another stiffchain reproduce" in err
    finally:
        release.set()
        first.join(60)
    assert results and (out / "slow.csv").is_file() and _siblings(out) == ["X"]
    reproduce(out, steps=[QUICK])  # and the lock is free again


def test_symlinks_the_working_folder_and_foreign_folders_are_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    report = tmp_path / "real"
    reproduce(report, steps=[QUICK])
    before = _snapshot(report)
    link = tmp_path / "link"
    link.symlink_to(report)
    work = tmp_path / "work"
    work.mkdir()
    (work / "mine.txt").write_text("mine")
    afile = tmp_path / "afile"
    afile.write_text("a file")
    monkeypatch.chdir(work)
    for out, words in [
        (str(link), "symbolic link"),
        (".", "current folder"),
        ("..", "current folder"),
        (str(work), "current folder"),
        (str(afile), "not a folder"),
        (str(tmp_path / "dangling"), "symbolic link"),
    ]:
        if out.endswith("dangling"):
            Path(out).symlink_to(tmp_path / "nowhere")
        assert main(["reproduce", "--out", out, "--only", "table2", "--quiet"]) == 2, out
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and words in err, (out, err)
    assert os.getcwd() == str(work) and (work / "mine.txt").read_text() == "mine"
    assert link.is_symlink() and _snapshot(report) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "dangling", "link", "real", "work"]


@pytest.mark.parametrize("out", ["afile/X", "x" * 300, "/proc/no/X"])
def test_operating_system_errors_at_out_are_one_line(
    out: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("a file")
    code = main(["reproduce", "--out", out, "--only", "table2", "--quiet"])
    err = capsys.readouterr().err
    assert code in (1, 2) and err.count("\n") == 1 and "error" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_folder_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    locked = tmp_path / "ro"
    locked.mkdir(mode=0o555)
    assert main(["reproduce", "--out", str(locked / "X"), "--only", "table2", "--quiet"]) == 1
    assert "Permission denied" in capsys.readouterr().err
    assert main(["curve", "paper-three-link", "--at", "0.1", "--csv", str(locked / "c.csv")]) == 1


def test_reproduce_cli_without_partial_keeps_the_old_report(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "X"
    assert main(["reproduce", "--out", str(out), "--only", "table2", "--quiet"]) == 0
    before = _snapshot(out)

    def broken(rec: Recorder) -> None:
        raise RuntimeError("solver exploded")

    monkeypatch.setattr(reproduce_module, "STEPS", (*STEPS, Step("table2", "Broken", broken)))
    monkeypatch.setattr("stiffchain.cli.reproduce.STEPS", (Step("table2", "Broken", broken),))
    capsys.readouterr()
    assert main(["reproduce", "--out", str(out), "--only", "table2", "--quiet"]) == 1
    captured = capsys.readouterr()
    assert captured.out == "" and "no report was written" in captured.err and "--partial" in captured.err
    assert _snapshot(out) == before
    assert main(["reproduce", "--out", str(out), "--only", "table2", "--quiet", "--partial"]) == 1
    assert "solver exploded" in (out / "report.html").read_text(encoding="utf-8")


# --- curve --csv ----------------------------------------------------------------------------


def _curve(*extra: str) -> list[str]:
    return ["curve", "paper-three-link", "--at", "0.1", "0.3", *extra]


def test_csv_is_not_written_when_the_command_fails(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    real = curve_cli._followed
    monkeypatch.setattr(
        curve_cli,
        "_followed",
        lambda chain, values: replace(real(chain, values), status=Status.UNCERTAIN, message="did not finish"),
    )
    target = tmp_path / "c.csv"
    assert main(_curve("--csv", str(target))) == 1
    assert not target.exists()
    target.write_text("old\n")
    assert main(_curve("--csv", str(target))) == 1
    assert target.read_text() == "old\n" and sorted(p.name for p in tmp_path.iterdir()) == ["c.csv"]


def test_csv_goes_only_to_regular_files_and_never_over_an_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    real = tmp_path / "real.csv"
    real.write_text("keep\n")
    link = tmp_path / "link.csv"
    link.symlink_to(real)
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    model = tmp_path / "m.toml"
    model.write_text("links = 3\nstiffness = 1\n")
    hard = tmp_path / "hard.toml"
    os.link(model, hard)
    for target, words, argv in [
        (link, "symbolic link", _curve()),
        (fifo, "not a regular file", _curve()),
        (model, "input", ["curve", str(model), "--at", "0.1"]),
        (hard, "input", ["curve", str(model), "--at", "0.1"]),
        ("", "file name", _curve()),
    ]:
        assert main([*argv, "--csv", str(target)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and words in err, (target, err)
    assert real.read_text() == "keep\n" and link.is_symlink() and fifo.exists() and not fifo.is_file()
    assert model.read_text() == "links = 3\nstiffness = 1\n"
    with pytest.raises(InputError, match="not a regular file"):
        check_target("/dev/null", "--csv")  # a device is refused before anything is written


def test_csv_write_failure_keeps_the_old_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    target = tmp_path / "c.csv"
    target.write_text("old\n")
    for code in (errno.ENOSPC, errno.EFBIG):

        def fail(fd: int, code: int = code) -> None:
            raise OSError(code, os.strerror(code))

        monkeypatch.setattr("stiffchain.output.os.fsync", fail)
        assert main(_curve("--csv", str(target))) == 1
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"c.csv: {os.strerror(code)}" in err
        assert target.read_text() == "old\n" and sorted(p.name for p in tmp_path.iterdir()) == ["c.csv"]


# --- one CSV format -------------------------------------------------------------------------


def test_one_spelling_for_every_value() -> None:
    assert [
        cell(v)
        for v in (
            True,
            np.bool_(False),
            np.float64(0.1),
            np.int64(3),
            -0.0,
            math.inf,
            -math.inf,
            math.nan,
            np.float32(0.5),
            None,
            [1.0, np.float64(2.5)],
            "U",
        )
    ] == ["true", "false", "0.1", "3", "0.0", "inf", "-inf", "nan", "0.5", "", "1.0 2.5", "U"]
    rng = np.random.default_rng(3)
    for x in rng.normal(size=200) * 10.0 ** rng.integers(-300, 300, size=200):
        assert float(cell(np.float64(x))) == x  # every float reads back exactly
    text = csv_text([{"a": 1.0}, {"b": True}])
    assert text == "a,b\n1.0,\n,true\n"


def test_report_and_curve_csv_share_the_columns(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "c.csv"
    assert main(["curve", "paper-four-link-z", "--dx-max", "0.4", "--points", "5", "--csv", str(target)]) == 0
    header = target.read_text(encoding="utf-8").splitlines()[0].split(",")
    assert header == [
        "branch",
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
        "q1",
        "q2",
        "q3",
        "q4",
    ]
    from stiffchain import curve, load_model

    branch = curve(load_model("paper-four-link-z").chain, np.linspace(0, 0.4, 5))
    body = target.read_text(encoding="utf-8")
    assert "np." not in body and "True" not in body and "False" not in body
    rec = Recorder(tmp_path, "fig", {})  # the report writes the same format for the same branch
    rec.branches_csv("", [branch])
    report = (tmp_path / "fig.csv").read_text(encoding="utf-8")
    assert report == csv_text(branch_rows([branch]))
    for ours, theirs in zip(report.splitlines(), body.splitlines(), strict=True):
        a, b = ours.split(","), theirs.split(",")  # the CLI only snaps dx to the value asked for
        assert a[:1] + a[2:] == b[:1] + b[2:] and (a[1] == b[1] or abs(float(a[1]) - float(b[1])) < 1e-12)


def test_report_tables_are_plain_numbers(tmp_path: Path) -> None:
    reproduce(tmp_path / "r", steps=[s for s in STEPS if s.key in ("table1", "table3")])
    for name in ("table1.csv", "table3.csv", "comparisons.csv", "figures.csv"):
        text = (tmp_path / "r" / name).read_text(encoding="utf-8")
        assert "np." not in text and "True" not in text and "False" not in text, name
    for name in ("table1.csv", "table3.csv"):
        header = (tmp_path / "r" / name).read_text(encoding="utf-8").splitlines()[0].split(",")
        assert "shape" in header and "sign_pattern" in header, name


# --- the command line -----------------------------------------------------------------------

NUMBERS = ["-7.7e-05", "-1e3", "-1E+3", "-.5e-2", "-3.", "-0", "-2.5", "-inf", "1e-3"]


def _float_flags() -> list[tuple[str, str, int]]:
    """Every float-valued flag of every command: (command, flag, how many values to give it)."""
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    found = []
    for command, child in sub.choices.items():
        for action in child._actions:
            if action.type is float and action.option_strings:
                many = 2 if action.nargs in ("+", "*") else 1
                count = action.nargs if isinstance(action.nargs, int) else many
                found.append((command, action.option_strings[0], count))
    return found


def test_every_float_flag_is_found() -> None:
    flags = {(c, f) for c, f, _ in _float_flags()}
    assert {
        ("curve", "--initial-angles"),
        ("curve", "--at"),
        ("curve", "--dx-max"),
        ("critical", "--stiffness"),
        ("plot", "--length"),
    } <= flags


@pytest.mark.parametrize(("command", "flag", "count"), _float_flags())
def test_every_float_flag_takes_any_float(command: str, flag: str, count: int) -> None:
    parser = build_parser()
    required = ["--out", "x"] if command in ("plot", "explore") else []
    for text in NUMBERS:
        values = [text, "-2e-3", "-1e-1"][:count]
        args = parser.parse_args([command, *required, flag, *values])
        got = getattr(args, flag.lstrip("-").replace("-", "_"))
        assert list(got if count > 1 else [got]) == [float(v) for v in values], (flag, text)


def test_negative_scientific_values_reach_the_solver(capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        main(
            [
                "curve",
                "--links",
                "3",
                "--stiffness",
                "1",
                "--initial-angles",
                "-7.7e-05",
                "--at",
                "1e-2",
                "--json",
            ]
        )
        == 0
    )
    assert main(["critical", "--links", "3", "--stiffness", "1", "--base-stiffness", "-1e3"]) == 2
    err = capsys.readouterr().err
    assert "--base-stiffness" in err and "unrecognized" not in err


def _fake_handler(monkeypatch: pytest.MonkeyPatch, action: Any) -> None:
    monkeypatch.setattr(curve_cli, "run", action)


@pytest.mark.parametrize(
    ("error", "code", "words"),
    [
        (OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), "out.csv"), 1, "out.csv: No space left on device"),
        (OSError(errno.EFBIG, os.strerror(errno.EFBIG)), 1, "File too large"),
        (PermissionError(errno.EACCES, os.strerror(errno.EACCES), "/ro/x"), 1, "/ro/x: Permission denied"),
        (OSError(errno.ENAMETOOLONG, os.strerror(errno.ENAMETOOLONG), "x" * 300), 1, "File name too long"),
        (MemoryError(), 1, "out of memory"),
        (KeyboardInterrupt(), 130, "interrupted"),
        (InputError("--x", "a\x1b[2Jb\nc", "bad"), 2, "--x="),
    ],
)
def test_failures_are_one_line(
    error: BaseException,
    code: int,
    words: str,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    def handler(args: argparse.Namespace) -> int:
        raise error

    _fake_handler(monkeypatch, handler)
    assert main(["curve", "paper-three-link"]) == code
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err and "\x1b" not in err


def test_runtime_warnings_never_reach_stderr(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def noisy(args: argparse.Namespace) -> int:
        with np.errstate(all="warn"):  # what the solvers would do at the edge of the float range
            np.float64(1e308) * 10
        np.divide(1.0, np.zeros(1))
        warnings.warn("overflow", RuntimeWarning, stacklevel=1)
        return 0

    _fake_handler(monkeypatch, noisy)

    def to_stderr(
        message: Any, category: Any, filename: str, lineno: int, file: Any = None, line: Any = None
    ) -> None:
        sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))

    with warnings.catch_warnings():  # as outside pytest: warnings printed on stderr
        warnings.simplefilter("always")
        warnings.showwarning = to_stderr
        assert main(["curve", "paper-three-link"]) == 0
    assert capsys.readouterr().err == ""


def test_bare_command_prints_usage_and_every_command(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) == 0
    captured = capsys.readouterr()
    assert captured.out.startswith("usage: stiffchain") and captured.err == ""
    for command in ("critical", "curve", "plot", "reproduce"):
        assert f"\n    {command}" in captured.out


def test_plot_writes_through_the_one_writer(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["plot", "paper-two-link", "--dx-max", "0.5", "--points", "3"]
    assert main([*argv, "--out", ""]) == 2
    out = tmp_path / "plots"
    out.mkdir()
    victim = tmp_path / "victim.png"
    victim.write_bytes(b"keep")
    (out / "paper-two-link-force-deflection.png").symlink_to(victim)
    capsys.readouterr()
    assert main([*argv, "--out", str(out)]) == 2
    assert "symbolic link" in capsys.readouterr().err and victim.read_bytes() == b"keep"
    (out / "paper-two-link-force-deflection.png").unlink()
    assert main([*argv, "--out", str(out)]) == 0
    assert all(p.is_file() and not p.name.startswith(".") for p in out.iterdir())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plots", "victim.png"]


def test_reproduce_closes_only_the_figures_it_made(tmp_path: Path) -> None:
    import matplotlib.pyplot as plt

    mine = plt.figure()
    kept = set(plt.get_fignums())  # the caller's (and any an earlier test in this worker left open)

    def pyplot_step(rec: Recorder) -> None:
        plt.figure()  # a step that (wrongly) used pyplot: its figure is closed
        _quick(rec)

    try:
        reproduce(tmp_path / "r", steps=[Step("p", "pyplot", pyplot_step)])
        assert set(plt.get_fignums()) == kept and mine.number in kept
    finally:
        plt.close(mine)


def test_a_full_standard_output_is_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import io

    class Full(io.StringIO):
        def flush(self) -> None:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(sys, "stdout", Full())
    assert main(["curve", "paper-three-link", "--at", "0.1"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "No space left on device" in err


def test_one_json_spelling_for_every_command() -> None:
    data = {"a": -0.0, "b": np.float64(np.inf), "c": [np.int64(3), np.bool_(True), float("nan")], "d": "x"}
    assert output_module.json_text(data) == '{"a":0.0,"b":null,"c":[3,true,null],"d":"x"}'
    assert output_module.json_text({"a": -0.0}, indent=2) == '{\n  "a": 0.0\n}'
