"""Parameter sweeps (studies.sweep, ``stiffchain sweep``): closed forms, grid order, refused rows, files."""

from __future__ import annotations

import csv
import io
import json
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from stiffchain.cli import main
from stiffchain.critical import buckling, critical_force
from stiffchain.errors import InputError, ModelFileError
from stiffchain.model.chain import Chain
from stiffchain.results import Status
from stiffchain.studies.sweep import load_sweep, sweep


def number(value: object) -> float:
    assert isinstance(value, float)
    return value


def two_link_force(k1: float, k2: float, l1: float, l2: float) -> float:
    """Roller tip, two links: ``P = (k1 L2^2 + k2 L^2) / (L1 L2 L)``, ``L = L1 + L2``."""
    total = l1 + l2
    return (k1 * l2**2 + k2 * total**2) / (l1 * l2 * total)


def test_two_link_grid_against_the_closed_form_in_grid_order() -> None:
    base = Chain([1.0, 1.0], [1.0, 1.0])
    grid = {"stiffness": [0.5, 2.0], "base_stiffness": [0.0, 1.0, 3.0], "link_lengths[2]": [0.5, 1.0, 4.0]}
    table = sweep(base, grid, ["critical_force"])
    assert table.success, table.message
    assert table.shape == (2, 3, 3)
    rows = table.rows()
    assert len(rows) == 18
    i = 0
    for k in grid["stiffness"]:
        for k1 in grid["base_stiffness"]:
            for l2 in grid["link_lengths[2]"]:  # the last parameter varies fastest
                row = rows[i]
                assert (row["stiffness"], row["base_stiffness"], row["link_lengths[2]"]) == (k, k1, l2)
                assert_allclose(number(row["critical_force"]), two_link_force(k1, k, 1.0, l2), rtol=1e-12)
                assert row["status"] == 0
                i += 1


def test_xarray_dataset_has_one_dimension_per_parameter() -> None:
    pytest.importorskip("xarray")
    table = sweep(
        Chain.uniform(3), {"base_stiffness": [0.0, 1.0], "length": [0.5, 1.0, 2.0]}, ["force_2", "shape"]
    )
    data = table.to_xarray()
    assert data["force_2"].dims == ("base_stiffness", "length")
    value = float(data["force_2"].sel(base_stiffness=0.0, length=2.0))
    expected = buckling(Chain.uniform(3, length=2.0, base_stiffness=0.0)).modes[1].load
    assert_allclose(value, expected, rtol=1e-12)
    assert (
        data["shape"].sel(base_stiffness=1.0, length=1.0).item() == buckling(Chain.uniform(3)).modes[0].shape
    )
    assert int(data["status"].sum()) == 0


def test_links_tip_and_refused_rows() -> None:
    base = Chain.uniform(4, base_stiffness=0.0)
    table = sweep(base, {"links": [2, 3, 5], "tip": ["roller", "free"]}, ["critical_force", "stable"])
    assert table.status == Status.UNCERTAIN
    assert "3 of 6 rows refused" in table.message and "mechanism" in table.message
    for row in table.rows():
        if row["tip"] == "free":  # a free tip on a pinned base is a mechanism
            assert row["status"] == 1 and np.isnan(number(row["critical_force"]))
        else:
            n = row["links"]
            expected = critical_force(Chain.uniform(n, base_stiffness=0.0))  # type: ignore[arg-type]
            assert_allclose(number(row["critical_force"]), expected, rtol=1e-12)
            assert row["status"] == 0
    # three links with a pinned base buckle at k / L
    assert_allclose(number(table.rows()[2]["critical_force"]), 1.0, rtol=1e-12)


def tip_count(chain: Chain) -> float:
    return float(chain.n)


def test_executor_chunks_and_callable_quantities_give_the_same_table() -> None:
    base = Chain.uniform(3, tip="free")
    grid = {"stiffness": [1.0, 2.0, 3.0], "joint_stiffness[1]": [0.5, 1.0]}
    serial = sweep(base, grid, ["critical_force", "force_3", tip_count])
    with ThreadPoolExecutor(2) as pool:
        parallel = sweep(base, grid, ["critical_force", "force_3", tip_count], executor=pool, chunk=1)
    assert serial.rows() == parallel.rows()
    assert serial.quantities == ("critical_force", "force_3", "tip_count")
    assert all(row["tip_count"] == 3.0 for row in serial.rows())
    # P is homogeneous in k: (k = 2, k1 = 1) doubles every spring of (k = 1, k1 = 0.5)
    forces = serial.columns["critical_force"].reshape(serial.shape)
    assert_allclose(forces[1, 1] / forces[0, 0], 2.0, rtol=1e-12)


def test_optimal_gain_quantity() -> None:
    table = sweep(Chain.uniform(2, tip="free"), {"length": [1.0, 3.0]}, ["optimal_gain"])
    # two equal links, free tip: gain 0.8 / (3 - sqrt 5) at any scale (test_design)
    assert_allclose(table.columns["optimal_gain"], 0.8 / (3 - np.sqrt(5)), rtol=1e-8)


@pytest.mark.parametrize(
    ("grid", "quantities", "argument"),
    [
        ({"stifness": [1.0]}, ["critical_force"], "grid"),
        ({"stiffness": []}, ["critical_force"], "grid: stiffness"),
        ({"stiffness": [-1.0]}, ["critical_force"], "grid: stiffness"),
        ({"length": [0.0]}, ["critical_force"], "grid: length"),
        ({"links": [2.5]}, ["critical_force"], "grid: links"),
        ({"joint_stiffness[4]": [1.0]}, ["critical_force"], "grid: joint_stiffness[4]"),
        ({"tip": ["pinned"]}, ["critical_force"], "grid: tip"),
        ({"stiffness": [1.0]}, ["peak"], "quantities"),
        ({"stiffness": [1.0]}, ["force_0"], "quantities"),
        ({"stiffness": [1.0]}, [], "quantities"),
    ],
)
def test_bad_grids_are_named(grid: dict[str, list[object]], quantities: list[str], argument: str) -> None:
    with pytest.raises(InputError) as err:
        sweep(Chain.uniform(3), grid, quantities)
    assert err.value.argument == argument


SWEEP = """
model = "paper-four-link"
quantities = ["critical_force", "shape", "stable"]

[grid]
base_stiffness = [0.0, 1.0]
"link_lengths[4]" = {start = 0.5, stop = 2.0, num = 3, scale = "log"}
"""


def write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_load_sweep_ranges_and_model_tables(tmp_path: Path) -> None:
    spec = load_sweep(write(tmp_path, SWEEP))
    assert spec.grid["link_lengths[4]"] == pytest.approx((0.5, 1.0, 2.0), rel=1e-15)
    assert spec.base.n == 4 and spec.quantities == ("critical_force", "shape", "stable")
    (tmp_path / "m.toml").write_text("link_lengths = [1.0, 2.0]\njoint_stiffness = [1.0, 1.0]\n")
    relative = load_sweep(
        write(tmp_path, 'model = "m.toml"\n[grid]\nstiffness = {start = 1, stop = 2, num = 2}\n')
    )
    assert relative.base.link_lengths.tolist() == [1.0, 2.0] and relative.grid["stiffness"] == (1.0, 2.0)
    inline = load_sweep(
        write(
            tmp_path, '[model]\nlinks = 3\nstiffness = 2.0\ntip = "free"\n[grid]\nlength = [1.0]\n', "i.toml"
        )
    )
    assert inline.base.tip == "free" and inline.base.joint_stiffness.tolist() == [2.0] * 3


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ('model = "paper-four-link"\ncolour = 1\n[grid]\nlength = [1.0]\n', "colour"),
        ('model = "paper-four-link"\n', "grid"),
        ('model = "paper-four-link"\n[grid]\nlength = {start = 1, stop = 2}\n', "grid: length"),
        (
            'model = "paper-four-link"\n[grid]\nlength = {start = 0, stop = 2, num = 3, scale = "log"}\n',
            "length",
        ),
        ('model = "paper-four-link"\n[grid]\nlength = [-1.0]\n', "grid: length"),
        ('model = "nowhere"\n[grid]\nlength = [1.0]\n', "model"),
        ("[grid]\nlength = [1.0]\n", "model"),
        ('model = "paper-four-link"\nquantities = "critical_force"\n[grid]\nlength = [1.0]\n', "quantities"),
    ],
)
def test_bad_sweep_files_name_the_key(tmp_path: Path, text: str, key: str) -> None:
    with pytest.raises(ModelFileError) as err:
        load_sweep(write(tmp_path, text))
    assert key in err.value.argument


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_csv_json_and_parquet(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write(tmp_path, SWEEP)
    spec = load_sweep(path)
    expected = sweep(spec.base, spec.grid, spec.quantities).rows()
    code, out, err = run(capsys, "sweep", str(path), "--quiet")
    assert code == 0, err
    rows = list(csv.DictReader(io.StringIO(out)))
    assert len(rows) == 6
    for got, want in zip(rows, expected, strict=True):
        assert float(got["critical_force"]) == want["critical_force"]  # repr round-trips exactly
        assert got["shape"] == want["shape"] and got["stable"] == ("true" if want["stable"] else "false")
    code, out, _ = run(capsys, "sweep", str(path), "--json")
    data = json.loads(out)
    assert code == 0 and data["rows"] == expected and data["status"] == 0
    assert data["parameters"]["base_stiffness"] == [0.0, 1.0]
    code, out, _ = run(capsys, "sweep", str(path), "--out", str(tmp_path / "t.csv"))
    assert code == 0 and "6 rows" in out
    assert (tmp_path / "t.csv").read_text().splitlines()[0] == (
        "base_stiffness,link_lengths[4],critical_force,shape,stable,status"
    )
    pq = pytest.importorskip("pyarrow.parquet")
    code, _, _ = run(capsys, "sweep", str(path), "--out", str(tmp_path / "t.parquet"))
    table = pq.read_table(tmp_path / "t.parquet").to_pydict()
    assert code == 0 and table["critical_force"] == [r["critical_force"] for r in expected]
    assert table["shape"] == [r["shape"] for r in expected]


def test_cli_refused_rows_exit_1_and_bad_input_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    refused = write(
        tmp_path,
        '[model]\nlinks = 3\nstiffness = 1.0\n[grid]\n"joint_stiffness[1]" = [0.0, 1.0]\n'
        'tip = ["roller", "free"]\n',
        "r.toml",
    )
    code, out, err = run(capsys, "sweep", str(refused))
    assert code == 1 and "1 of 4 rows refused" in err and len(out.splitlines()) == 5
    for argv in (
        [str(tmp_path / "missing.toml")],
        [str(write(tmp_path, "[grid]\nlength = [1.0]\n", "b.toml"))],
        [str(write(tmp_path, SWEEP)), "--out", str(tmp_path / "t.xlsx")],
        [str(write(tmp_path, SWEEP)), "--workers", "0"],
    ):
        code, out, err = run(capsys, "sweep", *argv)
        assert code == 2 and out == "" and len(err.strip().splitlines()) == 1, (argv, err)


def test_readme_section_examples_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # the docs' page "Design, parameter sweeps and global sensitivity" (docs/guide/design.md)
    section = (Path(__file__).resolve().parents[1] / "docs" / "guide" / "design.md").read_text(
        encoding="utf-8"
    )
    toml_block = section.split("```toml\n", 1)[1].split("```", 1)[0]
    path = write(tmp_path, toml_block, "my-sweep.toml")
    code, out, err = run(capsys, "sweep", str(path), "--quiet")
    assert code == 0, err
    rows = list(csv.DictReader(io.StringIO(out)))
    assert len(rows) == 9 and all(r["status"] == "0" for r in rows)
    # (base_stiffness 1, link 4 of length 1) is the paper's chain: 0.924
    paper = next(r for r in rows if r["base_stiffness"] == "1.0" and r["link_lengths[4]"] == "1.0")
    assert_allclose(float(paper["critical_force"]), critical_force(Chain.uniform(4)), rtol=1e-12)
    sh_block = section.split("```sh\n", 1)[1].split("```", 1)[0]
    for line in sh_block.splitlines():
        argv = line.split("#")[0].split()[1:]
        if argv[0] == "sweep":
            continue
        code, out, err = run(capsys, *argv)
        assert code == 0, (line, err)
        if "gain 1.29866" in line:
            assert "gain 1.29866" in out
