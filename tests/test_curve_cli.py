"""The ``stiffchain curve`` command: JSON, CSV, branches, and one-line errors."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose

from stiffchain.cli import main

POINT_KEYS = {"dx", "dy", "fx", "fy", "joint_angles", "index", "stable", "tangent_stiffness", "shape"}


def _json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict[str, Any]:
    """The command's JSON document (its values are whatever JSON holds, hence Any)."""
    assert main(["curve", *argv, "--json"]) == 0
    data: dict[str, Any] = json.loads(capsys.readouterr().out)
    return data


def test_json_points_and_events_of_the_three_link_chain(capsys: pytest.CaptureFixture[str]) -> None:
    phi = 0.5
    data = _json(capsys, "paper-three-link", "--at", "0", str(2 * (1 - np.cos(phi))))
    points = data["points"]
    assert isinstance(points, list) and len(points) == 3  # unloaded, bifurcation, and the buckled point
    assert all(POINT_KEYS <= set(p) for p in points)
    assert [p["fx"] for p in points[:2]] == [0.0, pytest.approx(-1.0, rel=1e-12)]
    assert_allclose(points[2]["fx"], -phi / np.sin(phi), rtol=1e-10)
    assert points[2]["stable"] is True and points[2]["shape"] == "U"
    assert points[0]["tangent_stiffness"] is None  # infinite for the straight chain: null in JSON
    events = data["events"]
    assert isinstance(events, list)
    assert events[0]["kind"] == "bifurcation" and {"kind", "dx", "fx"} <= set(events[0])
    assert_allclose(events[0]["fx"], -1.0, rtol=1e-12)


def test_range_of_the_four_link_z_chain_has_its_events(capsys: pytest.CaptureFixture[str]) -> None:
    data = _json(capsys, "paper-four-link-z", "--dx-max", "1", "--points", "11")
    points = data["points"]
    assert isinstance(points, list)
    assert_allclose([p["dx"] for p in points], np.linspace(0, 1, 11), atol=1e-12)
    kinds = [e["kind"] for e in data["events"]]
    assert kinds == ["quasi_buckling", "shape_change"]


def test_table_output(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["curve", "paper-four-link-u", "--dx-max", "0.4", "--points", "3"]) == 0
    out = capsys.readouterr().out
    assert "events: none" in out and "k_xx" in out and len(out.splitlines()) == 9


def test_tension_on_a_bent_chain(capsys: pytest.CaptureFixture[str]) -> None:
    data = _json(capsys, "paper-two-link-bent", "--at", "-0.2", "0.2")
    fx = [p["fx"] for p in data["points"]]
    assert fx[0] > 0 > fx[1]


def test_flags_instead_of_a_model_file(capsys: pytest.CaptureFixture[str]) -> None:
    data = _json(
        capsys,
        "--links",
        "3",
        "--stiffness",
        "1",
        "--base-stiffness",
        "0",
        "--initial-angles",
        "0.1",
        "-0.2",
        "0.1",
        "--at",
        "0.1",
    )
    point = data["points"][0]
    assert_allclose(point["dx"], 0.1, atol=1e-12)
    assert point["fx"] < 0


def test_branches_of_the_four_link_chain(capsys: pytest.CaptureFixture[str]) -> None:
    data = _json(capsys, "paper-four-link", "--branches", "--dx-max", "0.3")
    branches = data["branches"]
    assert isinstance(branches, list)
    assert [b["label"] for b in branches] == ["U+", "U-", "ZU+", "ZU-", "Z+", "Z-"]
    assert [b["mode"] for b in branches] == [1, 1, 2, 2, 3, 3]
    assert [b["sign"] for b in branches] == [1, -1] * 3
    assert [b["start"]["stable"] for b in branches] == [True, True, False, False, False, False]
    paper = np.repeat([-0.9240, -2.3057, -3.5203], 2)  # Table 3
    assert_allclose([b["start"]["fx"] for b in branches], paper, atol=6e-5)
    assert main(["curve", "paper-four-link", "--branches", "--dx-max", "0.3"]) == 0
    assert "ZU+" in capsys.readouterr().out


def test_csv_is_written_whole(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "curve.csv"
    assert main(["curve", "paper-four-link-u", "--dx-max", "0.5", "--points", "6", "--csv", str(target)]) == 0
    capsys.readouterr()
    lines = target.read_text().splitlines()
    assert lines[0].split(",")[:5] == ["branch", "dx", "dy", "fx", "fy"] and lines[0].endswith("q4")
    assert len(lines) == 7
    assert_allclose([float(line.split(",")[1]) for line in lines[1:]], np.linspace(0, 0.5, 6), atol=1e-12)
    assert [p.name for p in tmp_path.iterdir()] == ["curve.csv"]  # no temporary file left


def test_csv_untouched_on_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "curve.csv"
    target.write_text("old\n")
    assert main(["curve", "paper-four-link-u", "--at", "9", "--csv", str(target)]) == 2
    capsys.readouterr()
    assert target.read_text() == "old\n"
    missing = tmp_path / "none.csv"
    assert main(["curve", "paper-four-link-u", "--at", "nan", "--csv", str(missing)]) == 2
    assert not missing.exists()


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["paper-three-link", "--at", "7"], "--at"),
        (["paper-three-link", "--at", "-0.1"], "beyond the reach"),
        (["paper-three-link", "--at", "nan"], "--at"),
        (["paper-three-link", "--dx-max", "inf"], "--dx-max"),
        (["paper-three-link", "--points", "0"], "--points"),
        (["paper-three-link", "--at", "0.1", "--dx-max", "0.2"], "--at"),
        (["paper-four-link", "--tip", "free"], "--tip"),
        (["no-such-model"], "no-such-model"),
        (["paper-three-link", "--at", "abc"], "invalid float"),
        (
            ["--links", "3", "--stiffness", "1", "--initial-angles", "0.1", "0.2", "--at", "0.1"],
            "--initial-angles",
        ),
        (["paper-three-link", "--csv", "/no/such/folder/x.csv", "--at", "0.1"], "--csv"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(
    argv: list[str], needle: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["curve", *argv]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and needle in err


@pytest.mark.skipif(
    importlib.util.find_spec("stiffchain.search") is None,
    reason="the global-minimum path module is not in this build",
)
def test_global_path_agrees_where_there_is_no_jump(capsys: pytest.CaptureFixture[str]) -> None:
    followed = _json(capsys, "paper-four-link-u", "--at", "0.2", "0.4")
    found = _json(capsys, "paper-four-link-u", "--at", "0.2", "0.4", "--path", "global")
    assert found["path"] == "global"
    assert_allclose(
        [p["fx"] for p in found["points"]],
        [p["fx"] for p in followed["points"]],
        rtol=1e-8,
    )


# --- hardening (issue 3) ---------------------------------------------------------------------


@pytest.mark.parametrize(
    "at, why",
    [
        ("-0.3", "beyond the reach"),  # past full extension
        ("-0.2679491924311228", "fully stretched"),  # exactly full extension: infinite force
        ("-0.5", "beyond the reach"),
    ],
)
def test_tension_past_or_at_full_extension_is_one_clear_line(
    capsys: pytest.CaptureFixture[str], at: str, why: str
) -> None:
    assert main(["curve", "paper-two-link-bent", "--at", at]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--at" in err and at in err and why in err


def test_at_the_pinned_base_is_refused_and_a_grid_point_there_is_left_out(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["curve", "paper-three-link", "--at", "3"]) == 2
    assert "pinned base" in capsys.readouterr().err
    data = _json(capsys, "paper-three-link", "--dx-max", "3.9", "--points", "14")
    assert data["status"] == 0 and data["skipped"] == [3.0]
    points = data["points"]
    assert isinstance(points, list) and all(p["stable"] for p in points)
    kinds = [e["kind"] for e in data["events"]]
    assert "jump" in kinds


def test_followed_json_records_the_fold_and_the_jump(capsys: pytest.CaptureFixture[str]) -> None:
    data = _json(
        capsys,
        "--lengths",
        "1",
        "1",
        "1",
        "--stiffness",
        "3.794",
        "0.258",
        "0.301",
        "--initial-angles",
        "0.637",
        "-0.504",
        "-0.161",
        "--dx-max",
        "2.5",
        "--points",
        "6",
    )
    kinds = [e["kind"] for e in data["events"]]
    assert "fold" in kinds and "jump" in kinds
    points = data["points"]
    assert isinstance(points, list) and len(points) == 6 and all(p["stable"] for p in points)


def test_global_path_for_larger_chains(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["curve", "--links", "30", "--stiffness", "1", "--path", "global"]) == 2
    err = capsys.readouterr().err
    assert "--path" in err and "at most 20" in err
    # a multistart search may miss the global minimum: status 1 (UNCERTAIN), exit code 1 and no
    # CSV, as for every result of curve that is not SUCCESS; the JSON document still says what it found
    argv = ["--links", "6", "--stiffness", "1", "--base-stiffness", "0", "--path", "global", "--at", "0.5"]
    assert main(["curve", *argv, "--json"]) == 1
    data: dict[str, Any] = json.loads(capsys.readouterr().out)
    assert data["status"] == 1
    assert "incomplete" in str(data["message"])
    csv = tmp_path / "global.csv"
    assert main(["curve", *argv, "--csv", str(csv)]) == 1
    assert not csv.exists()
    capsys.readouterr()
    points = data["points"]
    assert isinstance(points, list) and points[0]["stable"]


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["curve", "paper-four-link", "--dx-max", "0"], "--dx-max=0.0"),
        (["curve", "paper-four-link", "--branches", "--path", "global"], "--path='global'"),
        # --points spreads --dx-max: it was silently ignored with --at and with --branches
        (["curve", "paper-four-link-z", "--at", "0.1", "--points", "5"], "--points=5"),
        (["curve", "paper-four-link", "--branches", "--points", "7", "--dx-max", "0.3"], "--points=7"),
    ],
)
def test_meaningless_combinations_are_refused(
    capsys: pytest.CaptureFixture[str], argv: list[str], words: str
) -> None:
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1 and words in captured.err


def test_csv_to_a_folder_is_refused_and_files_get_the_usual_mode(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import os

    assert main(["curve", "paper-three-link", "--at", "0.5", "--csv", str(tmp_path)]) == 2
    assert "is a folder" in capsys.readouterr().err
    target = tmp_path / "c.csv"
    mask = os.umask(0o022)
    try:
        assert main(["curve", "paper-three-link", "--at", "0.5", "--csv", str(target)]) == 0
    finally:
        os.umask(mask)
    assert target.stat().st_mode & 0o777 == 0o644
    header = target.read_text(encoding="utf-8").splitlines()[0].split(",")
    assert "sign_pattern" in header


def test_json_has_no_negative_zeros(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["curve", "paper-three-link", "--at", "0", "0.3", "--json"]) == 0
    text = capsys.readouterr().out
    assert "-0.0," not in text and "-0.0\n" not in text and json.loads(text)["points"]


def test_one_initial_angle_stands_for_every_joint(capsys: pytest.CaptureFixture[str]) -> None:
    one = _json(capsys, "--links", "5", "--stiffness", "1", "--initial-angles", "0.05", "--at", "0.2")
    five = _json(capsys, "--links", "5", "--stiffness", "1", "--initial-angles", *["0.05"] * 5, "--at", "0.2")
    assert one["points"] == five["points"]
