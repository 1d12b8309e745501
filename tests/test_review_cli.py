"""Defects from the new-user review: the plot's force axis, the path-following link limit,
error messages that name what the user wrote, and the output folders."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from stiffchain.cli import main
from stiffchain.cli.plot import FRAME, _paths
from stiffchain.continuation.followed_curve import default_dx_max
from stiffchain.critical.modes import buckling
from stiffchain.model.chain import Chain
from stiffchain.model.limits import MAX_PATH_LINKS
from stiffchain.paper.recorder import new_figure
from stiffchain.plotting import chain_units, plot_force_deflection


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def refused(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    """The one-line error of a refused command (exit 2, nothing on stdout, no traceback)."""
    code, out, err = run(capsys, *argv)
    assert code == 2, (code, out, err)
    assert out == "" and err.count("\n") == 1 and "Traceback" not in err, err
    return err


# --- 1. the force axis of `plot` --------------------------------------------------------------


@pytest.mark.parametrize(
    ("k", "length"),
    [
        (1.0, 1.0),
        pytest.param(1e-6, 1e6, marks=pytest.mark.slow),
        pytest.param(500.0, 0.3, marks=pytest.mark.slow),
        pytest.param(1e6, 1e-6, marks=pytest.mark.slow),
    ],
)
def test_plot_force_axis_ends_near_the_critical_forces(k: float, length: float) -> None:
    """The Z branch locks up near dx = 2L (thousands of k/L); the frame still shows every branch."""
    chain = Chain.uniform(4, length=length, stiffness=k)
    branches = _paths(chain, default_dx_max(chain), 41)
    _, axes = new_figure()
    ax = plot_force_deflection(branches, ax=axes[0, 0], frame=FRAME)
    units = chain_units(chain)
    forces = buckling(chain, modes=3).forces / units.force
    data = max(float(np.max(-b.array("fx"))) for b in branches) / units.force
    assert data > 100 * forces[-1]  # the reproducer: a branch far above the others
    low, high = ax.get_ylim()
    assert FRAME * forces[-1] < high <= 1.1 * FRAME * forces[-1]
    assert low <= 0.95 * forces[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any(t.startswith("Z± leaves the frame") for t in labels), labels
    assert not any(t.startswith(("U±", "ZU±")) and "leaves" in t for t in labels)


@pytest.mark.slow  # about 2-3 s of CPU: in the slow run
def test_plot_force_axis_holds_data_that_fit() -> None:
    """A short curve stays whole: no clipping and no note when the data lie inside the frame."""
    rng = np.random.default_rng(7)
    for _ in range(3):
        chain = Chain.from_lists(rng.uniform(0.5, 2.0, 4), rng.uniform(0.5, 2.0, 4))
        branches = _paths(chain, 0.2 * chain.total_length, 21)
        _, axes = new_figure()
        ax = plot_force_deflection(branches, ax=axes[0, 0], frame=FRAME)
        units = chain_units(chain)
        data = max(float(np.max(-b.array("fx"))) for b in branches) / units.force
        assert ax.get_ylim()[1] >= data
        assert not any("leaves" in t.get_text() for t in ax.get_legend().get_texts())


# --- 2. the link limit of path following ------------------------------------------------------


@pytest.mark.parametrize("command", ["curve", "plot"])
@pytest.mark.parametrize("links", [MAX_PATH_LINKS + 1, 100_000, 10_000_000])
def test_path_following_refuses_long_chains_at_once(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, command: str, links: int
) -> None:
    start = time.perf_counter()
    extra = ["--out", str(tmp_path / "p")] if command == "plot" else []
    err = refused(capsys, command, "--links", str(links), "--stiffness", "1", *extra)
    assert time.perf_counter() - start < 2.0
    assert f"--links={links}" in err and f"{MAX_PATH_LINKS:,}" in err and "critical" in err
    assert not (tmp_path / "p").exists()


def test_path_limit_covers_lengths_and_model_files(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    many = ["1"] * (MAX_PATH_LINKS + 1)
    assert "--lengths" in refused(capsys, "curve", "--lengths", *many, "--stiffness", "1")
    model = tmp_path / "long.toml"
    model.write_text(f"links = {MAX_PATH_LINKS + 1}\nstiffness = 1.0\n")
    assert "long.toml: links=" in refused(capsys, "curve", str(model))


def test_critical_keeps_its_limit(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(
        capsys, "critical", "--links", str(4 * MAX_PATH_LINKS), "--stiffness", "1", "--modes", "1"
    )
    assert code == 0 and "critical force" in out


# --- 3. error messages name what the user wrote --------------------------------------------


def test_one_link_names_links(capsys: pytest.CaptureFixture[str]) -> None:
    err = refused(capsys, "critical", "--links", "1", "--stiffness", "1")
    assert "--links=1:" in err and "two links" in err


@pytest.mark.parametrize(
    ("text", "shown"),
    [
        ("length = -1.0", "length=-1.0: must be positive"),
        ("length = 1e400", "length=inf: must be finite"),
        ("length = nan", "length=nan: must be finite"),
        ("stiffness = -2.0", "stiffness=-2.0: must be zero"),
        ("length = 1e60", "length=1e+60: non-zero values"),
    ],
)
def test_model_file_scalars_are_named_as_written(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, text: str, shown: str
) -> None:
    model = tmp_path / "m.toml"
    keys = {"links": "links = 3", "length": "", "stiffness": "stiffness = 1.0"}
    keys[text.split(" ")[0]] = text
    model.write_text("\n".join(v for v in keys.values() if v) + "\n")
    err = refused(capsys, "critical", str(model))
    assert f"m.toml: {shown}" in err
    assert "array(" not in err and "link_lengths" not in err


@pytest.mark.parametrize("scale", [1e-6, 1.0, 1e6])
def test_flag_scalars_are_named_as_written(capsys: pytest.CaptureFixture[str], scale: float) -> None:
    err = refused(capsys, "critical", "--links", "3", "--length", str(-scale), "--stiffness", "1")
    assert f"--length={-scale!r}: must be positive" in err
    err = refused(capsys, "curve", "--links", "3", "--stiffness", str(-scale))
    assert f"--stiffness={-scale!r}: must be zero or positive" in err


def test_empty_model_file(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    model = tmp_path / "empty.toml"
    model.write_text("")
    err = refused(capsys, "critical", str(model))
    assert "empty.toml: links: is missing: give the number of links, or the list link_lengths" in err
    assert "None" not in err


def test_dense_limit_in_cli_words(capsys: pytest.CaptureFixture[str]) -> None:
    err = refused(capsys, "critical", "--links", "1001", "--stiffness", "1", "--method", "dense")
    assert "--method dense:" in err and "use --method structured" in err and "method=" not in err


def test_missing_stiffness_is_required(capsys: pytest.CaptureFixture[str]) -> None:
    for command in ("critical", "curve"):
        err = refused(capsys, command, "--links", "4")
        assert "--stiffness: is required" in err and "None" not in err


# --- 4. output folders and --dx-max ------------------------------------------------------------


def test_reproduce_refuses_a_missing_parent(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = tmp_path / "missing" / "r"
    err = refused(capsys, "reproduce", "--only", "table3", "--out", str(out), "--quiet")
    assert "--out=" in err and "does not exist" in err
    assert not (tmp_path / "missing").exists()


def test_plot_refuses_a_missing_parent(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    refused(capsys, "plot", "paper-four-link", "--out", str(tmp_path / "missing" / "p"))
    assert not (tmp_path / "missing").exists()


@pytest.mark.parametrize(
    ("dx_max", "ok"), [("9", False), ("-1", False), ("0", False), ("nan", False), ("inf", False), ("5", True)]
)
def test_curve_and_plot_check_dx_max_alike(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, dx_max: str, ok: bool
) -> None:
    """One check: curve and plot accept and refuse the same --dx-max, with the same message."""
    if ok:
        code, _, err = run(capsys, "curve", "paper-four-link", "--dx-max", dx_max, "--points", "3")
        assert code == 0, err
        from stiffchain.cli.options import check_dx_max
        from stiffchain.model.files import load_model

        assert check_dx_max(load_model("paper-four-link").chain, float(dx_max)) == float(dx_max)
        return
    a = refused(capsys, "curve", "paper-four-link", "--dx-max", dx_max, "--points", "3")
    b = refused(capsys, "plot", "paper-four-link", "--dx-max", dx_max, "--out", str(tmp_path / "p"))
    assert a.split(": ", 1)[1] == b.split(": ", 1)[1] and "--dx-max=" in a


# --- 6. small things -----------------------------------------------------------------------


def test_one_link_is_singular(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "critical", "--links", "1", "--stiffness", "1", "--tip", "free")
    assert code == 0 and "1 links" not in out and "chain of 1 link: 1 link," in out


def test_csv_dash_is_refused(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    err = refused(capsys, "curve", "paper-four-link", "--csv", "-", "--points", "3")
    assert "--csv='-'" in err
    assert not (tmp_path / "-").exists()


def test_per_joint_needs_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert "--per-joint: goes with --json" in refused(capsys, "critical", "paper-four-link", "--per-joint")
    code, _, _ = run(capsys, "critical", "paper-four-link", "--per-joint", "--json")
    assert code == 0


def test_curve_table_header_says_what_it_reports(capsys: pytest.CaptureFixture[str]) -> None:
    """The column is k_xx = d fx/dx = d(-fx)/d(dx): positive on the rising U branch (fx falls as dx grows)."""
    code, out, _ = run(capsys, "curve", "paper-four-link", "--at", "1.0", "1.01")
    assert code == 0 and "k_xx" in out and "dfx/dx" not in out and "d(-fx)/ddx" not in out
    rows = [line.split() for line in out.splitlines() if line.strip().startswith(("1 ", "1.01 "))]
    fx = [float(r[1]) for r in rows]
    kt = float(rows[0][5])
    assert kt > 0 and abs((-(fx[1] - fx[0]) / 0.01) - kt) < 1e-3


@pytest.mark.slow  # about 4 s: in the slow run
def test_plot_frame_keeps_curves_that_do_not_lock_up() -> None:
    """Without a force at an event (lateral force, a bent chain) a smooth curve is never clipped."""
    chain = Chain.uniform(4, length=1.0, stiffness=1.0)
    branches = _paths(chain, default_dx_max(chain), 41)
    _, axes = new_figure()
    ax = plot_force_deflection(branches, ax=axes[0, 0], component="fy", frame=FRAME)
    low, high = ax.get_ylim()
    fy = np.concatenate([b.array("fy") for b in branches])
    assert low <= fy.min() and high >= fy.max()
    bent = Chain.uniform(4, length=1.0, stiffness=1.0, initial_angles=0.2)  # hardening, no events
    branch = _paths(bent, 1.0, 21)[0]
    _, axes = new_figure()
    ax = plot_force_deflection(branch, ax=axes[0, 0], frame=FRAME)
    assert ax.get_ylim()[1] >= float(np.max(-branch.array("fx")))
