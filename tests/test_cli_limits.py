"""Sizes and magnitudes at the command line: refused at once, in one line, never a traceback."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from stiffchain.cli import main
from stiffchain.model.limits import (
    DENSE_MAX_LINKS,
    MAX_LINKS,
    MAX_MODEL_FILE_BYTES,
    MAX_PATH_LINKS,
    MAX_POINTS,
)


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def command(name: str, tmp_path: Path) -> list[str]:
    return {
        "critical": ["critical"],
        "curve": ["curve", "--points", "3"],
        "plot": ["plot", "--out", str(tmp_path / "figures")],
    }[name]


MAGNITUDES = [
    (["--length", "1e-300"], "--length"),
    (["--length", "1e-320"], "--length"),
    (["--length", "5e-324"], "--length"),
    (["--length", "1e300"], "--length"),
    (["--length", "1e308"], "--length"),
    (["--stiffness", "1e308"], "--stiffness"),
    (["--stiffness", "1e-300"], "--stiffness"),
    (["--stiffness", "5e-324", "--base-stiffness", "0"], "--stiffness"),
    (["--base-stiffness", "1e308"], "--base-stiffness"),
    (["--base-stiffness", "1e-300"], "--base-stiffness"),
]


@pytest.mark.parametrize("name", ["critical", "curve", "plot"])
@pytest.mark.parametrize(("flags", "flag"), MAGNITUDES)
def test_magnitudes_outside_the_range_are_one_line_errors(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, name: str, flags: list[str], flag: str
) -> None:
    argv = [*command(name, tmp_path), "--links", "4", "--stiffness", "1", *flags]
    if "--stiffness" in flags:
        argv = [*command(name, tmp_path), "--links", "4", *flags]
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and f"{flag}=" in err and "1e-50 to 1e+50" in err
    assert not (tmp_path / "figures").exists()


def test_per_link_magnitudes_name_the_flag(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "critical", "--lengths", "1", "1e300", "--stiffness", "1", "1")
    assert code == 2 and "--lengths=" in err and "entry 2" in err


@pytest.mark.parametrize(
    ("length", "stiffness"), [("1e-50", "1e50"), ("1e50", "1e-50"), ("1e50", "1e50"), ("1e-50", "1e-50")]
)
def test_the_ends_of_the_range_give_finite_forces_and_standard_json(
    capsys: pytest.CaptureFixture[str], length: str, stiffness: str
) -> None:
    code, out, _ = run(
        capsys, "critical", "--links", "4", "--length", length, "--stiffness", stiffness, "--json"
    )
    data = json.loads(out, parse_constant=lambda c: pytest.fail(f"non-standard JSON constant {c}"))
    assert code == 0 and data["status"] == 0
    expected = 0.9240275913 * float(stiffness) / float(length)  # the paper's four-link chain, scaled
    assert math.isclose(data["critical_force"], expected, rel_tol=1e-9)
    assert all(math.isfinite(m["force"]) for m in data["modes"])


@pytest.mark.parametrize("links", ["1000000000000", "1000000000", "100000000", str(MAX_LINKS + 1)])
def test_chains_too_long_are_refused_from_the_number(capsys: pytest.CaptureFixture[str], links: str) -> None:
    for name, limit in (("critical", MAX_LINKS), ("curve", MAX_PATH_LINKS)):
        code, _, err = run(capsys, name, "--links", links, "--stiffness", "1")
        assert code == 2 and f"--links={links}" in err and f"at most {limit:,}" in err


def test_dense_method_is_limited_in_links(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(
        capsys, "critical", "--links", str(DENSE_MAX_LINKS + 1), "--stiffness", "1", "--method", "dense"
    )
    assert code == 2 and "O(n^3)" in err and "--method dense:" in err and "use --method structured" in err


def test_memory_is_checked_before_the_chain_is_built(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "critical", "--links", str(MAX_LINKS), "--stiffness", "1", "--modes", "100")
    assert code == 2 and "GB of memory" in err


@pytest.mark.parametrize(
    "points", ["100000000", "1000000000000", "999999999999999999999999999999", str(MAX_POINTS + 1)]
)
def test_curve_points_are_limited(capsys: pytest.CaptureFixture[str], points: str) -> None:
    code, _, err = run(capsys, "curve", "--links", "4", "--stiffness", "1", "--points", points)
    assert code == 2 and f"--points={points}" in err and "at most 100,000" in err
    assert "Traceback" not in err


@pytest.mark.parametrize("suffix", [".json", ".toml"])
def test_huge_model_file_is_refused_by_its_size(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, suffix: str
) -> None:
    path = tmp_path / f"huge{suffix}"
    with path.open("wb") as f:  # sparse: no disk space, nothing to read
        f.truncate(MAX_MODEL_FILE_BYTES + 1)
    code, _, err = run(capsys, "critical", str(path))
    assert code == 2 and "MB" in err and err.count("\n") == 1


def test_long_chain_json_is_compact_without_per_joint_arrays(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "critical", "--links", "20000", "--stiffness", "1", "--modes", "2", "--json")
    data = json.loads(out)
    assert code == 0 and out.count("\n") == 1 and len(out) < 5000
    assert data["per_joint"] is False and data["chain"] == {
        "links": 20000,
        "tip": "roller",
        "total_length": 20000.0,
    }
    assert "joint_angles" not in data["modes"][0]
    code, out, _ = run(
        capsys,
        "critical",
        "--links",
        "20000",
        "--stiffness",
        "1",
        "--modes",
        "2",
        "--json",
        "--per-joint",
        "--sensitivity",
    )
    data = json.loads(out)
    assert data["per_joint"] is True and len(data["modes"][1]["joint_angles"]) == 20000
    assert len(data["modes"][0]["sensitivity"]["d_length"]) == 20000
    assert len(data["chain"]["link_lengths"]) == 20000


def test_long_chain_sensitivity_json_keeps_the_largest_entries(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(
        capsys, "critical", "--links", "2000", "--stiffness", "1", "--modes", "1", "--json", "--sensitivity"
    )
    entry = json.loads(out)["modes"][0]["sensitivity"]
    assert code == 0 and set(entry) == {"force", "largest_d_stiffness", "largest_d_length", "repeated"}
    assert 1 <= entry["largest_d_stiffness"]["joint"] <= 2000


def test_uniform_chain_from_flags_equals_the_api(capsys: pytest.CaptureFixture[str]) -> None:
    from stiffchain import Chain, buckling

    code, out, _ = run(
        capsys,
        "critical",
        "--links",
        "5",
        "--length",
        "0.5",
        "--stiffness",
        "2",
        "--base-stiffness",
        "0",
        "--tip",
        "roller",
        "--json",
    )
    expected = buckling(Chain.uniform(5, length=0.5, stiffness=2.0, base_stiffness=0.0))
    assert code == 0 and json.loads(out)["critical_force"] == expected.critical_force


@pytest.mark.parametrize(("length", "stiffness"), [("1e-50", "1e50"), ("1e50", "1e-50")])
def test_curve_serves_the_ends_of_the_range(
    capsys: pytest.CaptureFixture[str], length: str, stiffness: str
) -> None:
    code, out, err = run(
        capsys,
        "curve",
        "--links",
        "4",
        "--length",
        length,
        "--stiffness",
        stiffness,
        "--points",
        "3",
        "--json",
    )
    data = json.loads(out, parse_constant=lambda c: pytest.fail(f"non-standard JSON constant {c}"))
    assert code == 0 and err == "" and data["status"] == 0
    expected = 0.9240275913 * float(stiffness) / float(length)  # buckling of the paper's four-link chain
    assert math.isclose(-data["events"][0]["fx"], expected, rel_tol=1e-8)
