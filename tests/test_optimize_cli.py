"""``stiffchain optimize``: the design study's JSON and table, and bad input as one line with exit 2."""

from __future__ import annotations

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from stiffchain.cli import main
from stiffchain.critical import critical_force
from stiffchain.model.chain import Chain
from stiffchain.studies.design import optimize_stiffness


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_json_is_the_library_result(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "optimize", "paper-four-link", "--budget-exponent", "1", "--json")
    assert code == 0, err
    data = json.loads(out)
    design = optimize_stiffness(Chain.uniform(4), budget_exponent=1.0)
    assert data["model"] == "paper-four-link"
    assert_allclose(data["joint_stiffness"], design.joint_stiffness, rtol=1e-12, atol=1e-15)
    assert_allclose(data["critical_force"], design.critical_force, rtol=1e-12)
    assert_allclose(data["uniform_force"], critical_force(Chain.uniform(4)), rtol=1e-12)
    assert data["gain"] >= 1.0 and data["coalesced"] == 2 and data["status"] == 0
    assert_allclose(sum(data["joint_stiffness"]), 4.0, rtol=1e-10)
    assert {"budget", "uniform_budget", "forces", "improvement", "message"} <= set(data)


def test_target_force_least_budget(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(
        capsys,
        "optimize",
        *("--links", "3", "--stiffness", "1", "--tip", "free"),
        *("--budget-exponent", "0.5", "--target-force", "2.5", "--json"),
    )
    data = json.loads(out)
    assert code == 0
    assert_allclose(data["critical_force"], 2.5, rtol=1e-12)
    k = np.array(data["joint_stiffness"])
    assert_allclose(critical_force(Chain([1.0] * 3, k, tip="free")), 2.5, rtol=1e-9)
    assert_allclose(np.sum(np.sqrt(k)), data["budget"], rtol=1e-10)
    assert data["budget"] < data["uniform_budget"]
    assert k[0] > k[1] > k[2]  # a free cantilever: stiffest at the base


def test_table_and_robust(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(
        capsys,
        "optimize",
        *("--links", "3", "--stiffness", "1", "--tip", "free", "--budget-exponent", "1"),
        *("--robust", "0.05", "--stiffness-tolerance", "0.1", "--samples", "200"),
    )
    assert code == 0, err
    assert "gain" in out and "robust (quantile 0.05, 200 samples)" in out
    # three equal links, free tip, p = 1: P = 3 / (1 + 4 + 9) (test_design's closed form)
    assert f"critical force   {3 / 14:.6g}" in out


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["--budget-exponent", "0"], "--budget-exponent"),
        (["--budget-exponent", "nan"], "--budget-exponent"),
        (["--budget-exponent", "1", "--target-force", "-2"], "--target-force"),
        (["--budget-exponent", "1", "--budget", "0"], "--budget"),
        (["--budget-exponent", "1", "--weights", "1", "2"], "--weights"),
        (["--budget-exponent", "1", "--starts", "0"], "--starts"),
        (["--budget-exponent", "1", "--stiffness-tolerance", "0.1"], "--stiffness-tolerance"),
        (["--budget-exponent", "1", "--robust", "0.9", "--stiffness-tolerance", "0.1"], "--robust"),
        (
            ["--budget-exponent", "1", "--robust", "0.05", "--stiffness-tolerance", "0.5"],
            "--stiffness-tolerance",
        ),
        ([], "--budget-exponent"),
    ],
)
def test_bad_input_is_one_line_exit_2(capsys: pytest.CaptureFixture[str], argv: list[str], flag: str) -> None:
    code, out, err = run(capsys, "optimize", "paper-four-link", *argv)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and flag in err, err


def test_bent_chain_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "optimize", "paper-two-link-bent", "--budget-exponent", "1")
    assert code == 2 and "bent" in err and len(err.strip().splitlines()) == 1
