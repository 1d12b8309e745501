"""`stiffchain critical`: table, JSON schema, flags, and bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from numpy.testing import assert_allclose

from stiffchain import buckling, load_model
from stiffchain.cli import main


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_table_for_bundled_model(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "critical", "paper-four-link")
    assert code == 0 and err == ""
    assert "0.9240275913" in out and "ZU" in out and "3.520314681" in out


def test_json_schema_matches_api(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "critical", "paper-four-link", "--json", "--sensitivity")
    data = json.loads(out)
    expected = buckling(load_model("paper-four-link").chain)
    assert code == 0
    assert data["critical_force"] == expected.critical_force > 0
    assert [m["shape"] for m in data["modes"]] == ["U", "ZU", "Z"]
    assert [m["stable"] for m in data["modes"]] == [True, False, False]
    forces = [m["force"] for m in data["modes"]]
    assert forces == sorted(forces)
    for entry, mode in zip(data["modes"], expected.modes, strict=True):
        assert set(entry) >= {"force", "energy_factor", "shape", "joint_angles", "stable", "sensitivity"}
        assert_allclose(entry["joint_angles"], mode.joint_angles, rtol=1e-15)
        assert_allclose(entry["energy_factor"], mode.energy_factor, rtol=1e-15)
    assert data["status"] == 0


@pytest.mark.parametrize("method", ["dense", "structured"])
def test_uniform_flags_pinned_base(capsys: pytest.CaptureFixture[str], method: str) -> None:
    code, out, _ = run(
        capsys,
        "critical",
        "--links",
        "3",
        "--length",
        "2",
        "--stiffness",
        "4",
        "--base-stiffness",
        "0",
        "--method",
        method,
        "--json",
    )
    data = json.loads(out)
    assert code == 0
    assert_allclose([m["force"] for m in data["modes"]], [2.0, 6.0], rtol=1e-13)  # k/L, 3k/L


def test_per_link_flags_and_free_tip(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(
        capsys,
        "critical",
        "--lengths",
        "1",
        "1",
        "--stiffness",
        "1",
        "1",
        "--tip",
        "free",
        "--modes",
        "1",
        "--json",
    )
    data = json.loads(out)
    assert code == 0 and len(data["modes"]) == 1
    assert_allclose(data["critical_force"], (3 - 5**0.5) / 2, rtol=1e-13)  # 2-link cantilever


def test_model_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "c.toml"
    path.write_text("links = 2\nstiffness = [0, 1]\n", encoding="utf-8")
    code, out, _ = run(capsys, "critical", str(path), "--json")
    assert code == 0 and json.loads(out)["critical_force"] == pytest.approx(2.0, rel=1e-13)


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["critical", "--links", "3", "--stiffness", "-1"], "--stiffness"),
        (["critical", "--links", "3", "--stiffness", "1", "--length", "0"], "--length"),
        (["critical", "--links", "0", "--stiffness", "1"], "--links"),
        (["critical", "--lengths", "1", "1", "--stiffness", "1", "1", "1"], "--stiffness"),
        (["critical", "--links", "3", "--stiffness", "1", "--modes", "9"], "--modes=9"),
        (["critical", "--links", "3", "--stiffness", "0"], "mechanism"),
        (["critical", "--links", "3"], "--stiffness"),
        (["critical"], "model"),
        (["critical", "no-such-model"], "no such file"),
        (["critical", "paper-four-link", "--links", "3"], "--links"),
        (["critical", "paper-four-link-u"], "straight"),
        (["critical", "--links", "three", "--stiffness", "1"], "--links"),
        (["critical", "--links", "3", "--stiffness", "nan"], "--stiffness"),
        (["critical", "--links", "3", "--stiffness", "1", "--method", "qr"], "--method"),
        (["nonsense"], "invalid choice"),
        (["critical", "paper-four-link", "--tolerance", "0.05", "1.5"], "--tolerance"),
        (["critical", "paper-four-link", "--tolerance", "0.05"], "--tolerance"),
        # the passive base of a cantilever is what --base-stiffness 0 did, not --stiffness
        (
            ["critical", "--links", "3", "--stiffness", "1", "--tip", "free", "--base-stiffness", "0"],
            "--base-stiffness=0",
        ),
        (
            ["critical", "--lengths", "1", "1", "--stiffness", "1", "--tip", "free", "--base-stiffness", "0"],
            "--base-stiffness=0",
        ),
        (["critical", "--lengths", "1", "1", "--stiffness", "0", "1", "--tip", "free"], "--stiffness"),
    ],
)
def test_bad_input_one_line_exit_2(capsys: pytest.CaptureFixture[str], argv: list[str], words: str) -> None:
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert out == ""
    assert err.count("\n") == 1 and words in err
    assert "Traceback" not in err


def test_console_entry_point_runs() -> None:
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "stiffchain",
            "critical",
            "--links",
            "3",
            "--stiffness",
            "1",
            "--base-stiffness",
            "0",
            "--json",
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["critical_force"] == pytest.approx(1.0, rel=1e-13)


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["critical", "--links", "100000", "--stiffness", "1", "--modes", "60000"], "GB of memory"),
        (["critical", "--links", "30000", "--stiffness", "1", "--method", "dense"], "--method dense:"),
    ],
)
def test_requests_too_large_are_refused_before_allocating(
    capsys: pytest.CaptureFixture[str], argv: list[str], words: str
) -> None:
    code, _, err = run(capsys, *argv)
    assert code == 2 and words in err


def test_json_lists_all_modes_of_small_chains_only(capsys: pytest.CaptureFixture[str]) -> None:
    _, out, _ = run(capsys, "critical", "--links", "50", "--stiffness", "1", "--json")
    assert len(json.loads(out)["modes"]) == 49
    _, out, _ = run(capsys, "critical", "--links", "1000", "--stiffness", "1", "--json")
    assert len(json.loads(out)["modes"]) == 10


def test_tolerance_band_in_json_equals_the_api(capsys: pytest.CaptureFixture[str]) -> None:
    from stiffchain import tolerance_band

    code, out, _ = run(capsys, "critical", "paper-four-link", "--tolerance", "0.05", "0.01", "--json")
    band = json.loads(out)["tolerance_band"]
    expected = tolerance_band(
        load_model("paper-four-link").chain, stiffness_tolerance=0.05, length_tolerance=0.01
    )
    assert code == 0
    assert band["worst_low"] == expected.worst_low < expected.nominal < band["worst_high"]
    assert band["std"] == expected.std
