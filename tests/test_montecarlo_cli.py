"""``stiffchain montecarlo``: the JSON keys of issue 10, the sample table, bad input."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from stiffchain.cli import main
from stiffchain.model.files import load_model
from stiffchain.studies import draw_chains, monte_carlo

FLAGS = ["--stiffness-tolerance", "0.05", "--length-tolerance", "0.02", "--samples", "5000", "--seed", "3"]


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_json_keys_and_values_equal_the_api(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(
        capsys, "montecarlo", "paper-four-link", *FLAGS, "--load", "0.85", "--reliability", "0.99", "--json"
    )
    assert code == 0
    data = json.loads(out)
    for key in (
        "samples",
        "nominal",
        "mean",
        "std",
        "quantiles",
        "failure_probability",
        "allowable_load",
        "safety_factor",
        "first_order",
        "elapsed",
    ):
        assert key in data, key
    assert list(data["quantiles"]) == ["0.001", "0.01", "0.05", "0.5", "0.95", "0.99"]
    chain = load_model("paper-four-link").chain
    api = monte_carlo(
        chain,
        stiffness_tolerance=0.05,
        length_tolerance=0.02,
        samples=5000,
        rng=3,
        load=0.85,
        reliability=0.99,
    )
    assert data["samples"] == 5000 and data["seed"] == 3
    assert data["mean"] == api.mean and data["std"] == api.std
    assert data["quantiles"]["0.05"]["value"] == api.quantiles[0.05].value
    assert data["failure_probability"] == api.failure_probability
    assert data["safety_factor"] == pytest.approx(api.nominal / api.quantiles[0.01].value, rel=1e-12)
    assert data["first_order"]["std"] == pytest.approx(api.first_order_std)


def test_table_output(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "montecarlo", "paper-four-link", *FLAGS, "--reliability", "0.99", "--quiet")
    assert code == 0
    assert "quantile 0.001" in out and "safety factor" in out and "first order" in out


def test_csv_and_parquet_tables_hold_the_samples_and_their_parameters(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    target = tmp_path / "samples.csv"
    assert run(capsys, "montecarlo", "paper-four-link", *FLAGS, "--out", str(target))[0] == 0
    with target.open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 5000
    assert list(rows[0]) == ["sample", "critical_force", "L1", "L2", "L3", "L4", "k1", "k2", "k3", "k4"]
    chain = load_model("paper-four-link").chain
    lengths, stiffness, _ = draw_chains(
        chain, stiffness_tolerance=0.05, length_tolerance=0.02, samples=5000, rng=3
    )
    api = monte_carlo(chain, stiffness_tolerance=0.05, length_tolerance=0.02, samples=5000, rng=3)
    assert np.allclose([float(r["critical_force"]) for r in rows], api.samples, rtol=1e-12)
    assert np.allclose([float(r["L3"]) for r in rows], lengths[:, 2], rtol=1e-12)
    assert np.allclose([float(r["k1"]) for r in rows], stiffness[:, 0], rtol=1e-12)
    pq = pytest.importorskip("pyarrow.parquet")
    parquet = tmp_path / "samples.parquet"
    assert run(capsys, "montecarlo", "paper-four-link", *FLAGS, "--out", str(parquet))[0] == 0
    table = pq.read_table(parquet)
    assert np.array_equal(table.column("critical_force").to_numpy(), api.samples)


def test_force_bands_of_a_bent_chain(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(
        capsys,
        "montecarlo",
        "paper-two-link-bent",
        "--stiffness-tolerance",
        "0.05",
        "--samples",
        "40",
        "--seed",
        "1",
        "--shortenings",
        "0.05",
        "0.1",
        "--json",
    )
    assert code == 0
    data = json.loads(out)
    assert data["shortenings"] == [0.05, 0.1]
    assert len(data["quantiles"]["0.5"]) == 2 and data["status"] == 0
    low, mid, high = (np.array(data["quantiles"][p]) for p in ("0.05", "0.5", "0.95"))
    assert (low <= mid).all() and (mid <= high).all()


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--stiffness-tolerance", "-0.05"], "--stiffness-tolerance=-0.05: must be a finite number >= 0"),
        (["--samples", "0"], "--samples=0"),
        (["--length-tolerance", "0.3"], "--length-tolerance=0.3"),
        (["--length-tolerance", "1", "--distribution", "uniform"], "non-positive"),
        (["--scheduler", "tcp://127.0.0.1:9"], "no Dask scheduler answered"),
        (["--out", "table.txt"], ".csv or .parquet"),
        (["--angle-tolerance", "0.01"], "--shortenings"),
        (["--reliability", "1.5"], "--reliability"),
        (["--workers", "0"], "--workers"),
        (["--seed", "-1"], "--seed"),
    ],
)
def test_bad_input_one_line_exit_2(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, argv: list[str], words: str
) -> None:
    argv = [a if a != "table.txt" else str(tmp_path / a) for a in argv]
    code, out, err = run(capsys, "montecarlo", "paper-four-link", "--samples", "100", *argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and words in err, err


def test_a_bent_chain_without_shortenings_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "montecarlo", "paper-two-link-bent", "--samples", "100")
    assert code == 2 and "--shortenings" in err and err.count("\n") == 1


@pytest.mark.slow
def test_workers_start_a_local_cluster_with_the_serial_answer(capsys: pytest.CaptureFixture[str]) -> None:
    serial = json.loads(run(capsys, "montecarlo", "paper-four-link", *FLAGS, "--json")[1])
    code, out, _ = run(capsys, "montecarlo", "paper-four-link", *FLAGS, "--workers", "2", "--json")
    assert code == 0
    parallel = json.loads(out)
    assert parallel["quantiles"] == serial["quantiles"] and parallel["mean"] == serial["mean"]


def test_chain_by_flags_with_initial_angles_and_a_free_tip_without_bands(
    capsys: pytest.CaptureFixture[str],
) -> None:
    chain = ["--links", "3", "--stiffness", "1", "--samples", "30", "--seed", "1"]
    code, out, _ = run(
        capsys, "montecarlo", *chain, "--initial-angles", "0.05", "--shortenings", "0.1", "--json"
    )
    assert code == 0 and json.loads(out)["samples"] == 30
    code, _, err = run(capsys, "montecarlo", *chain, "--tip", "free", "--shortenings", "0.1")
    assert code == 2 and err.startswith("stiffchain montecarlo: error: --tip='free'") and err.count("\n") == 1
