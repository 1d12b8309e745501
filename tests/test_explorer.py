"""The explorer page (stiffchain.explorer, ``stiffchain explore``): frames, events, escaping, the CLI.

The geometry of every frame is checked against the chain itself (link lengths, the roller's
line, the tip shortening), not against the code that made it; the page is checked to carry
no markup from a model file.  The page in a real browser: tests/test_explorer_browser.py.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from stiffchain.cli import main
from stiffchain.continuation.loaded import loaded_equilibrium
from stiffchain.continuation.solve import solve_equilibrium
from stiffchain.critical.modes import critical_force
from stiffchain.explorer import DIV_ID, ExplorerData, ExplorerFrame, explore, explorer_figure, explorer_page
from stiffchain.mechanics.loading import LoadCase
from stiffchain.model.chain import Chain
from stiffchain.model.files import load_model
from stiffchain.model.kinematics import joint_positions
from stiffchain.paper.report import FigureReport, write_html

EVIL = "<script>alert(1)</script>"


@pytest.fixture(scope="module")
def four_link_z() -> Chain:
    return load_model("paper-four-link-z").chain


def _link_lengths(shape: np.ndarray) -> np.ndarray:
    lengths: np.ndarray = np.hypot(*np.diff(shape, axis=0).T)
    return lengths


def test_frames_are_the_chain_on_its_roller(four_link_z: Chain) -> None:
    data = explore(four_link_z, dx_max=0.6, points=7, map_frames=2)
    tip0 = joint_positions(four_link_z.link_lengths, four_link_z.initial_angles)[-1]
    assert len(data.frames) == 7
    for frame in data.frames:
        assert_allclose(_link_lengths(frame.shape), four_link_z.link_lengths, rtol=1e-12)
        assert_allclose(frame.shape[0], [0.0, 0.0], atol=1e-15)
        assert_allclose(frame.shape[-1], tip0 - [frame.control, 0.0], atol=1e-9)  # dx = x0 - x, y held
    # the force and the stiffness against an independent solve at the same shortening
    point = solve_equilibrium(four_link_z, tip=tip0 - [0.3, 0.0])
    middle = data.frames[3]
    assert_allclose(middle.control, 0.3, atol=1e-12)
    assert_allclose(middle.force, -point.fx, rtol=1e-8)
    assert_allclose(middle.stiffness, point.tangent_stiffness, rtol=1e-6)
    assert [e[0] for e in data.events] == ["quasi_buckling", "shape_change"]
    assert len(data.maps) == 2 and {f.map_slot for f in data.frames} == {0, 1}


def test_straight_chain_has_modes_and_its_bifurcation() -> None:
    chain = Chain.uniform(4, length=2.0, stiffness=3.0)  # units L = 2, k/L = 1.5
    data = explore(chain, dx_max=1.0, points=4, map_frames=1)
    assert data.modes is not None and len(data.modes.modes) == 3
    ((kind, where, force, _),) = data.events
    assert kind == "bifurcation" and where == 0.0
    assert_allclose(force * 1.5, critical_force(chain), rtol=1e-9)
    # no map of the fully stretched chain (one configuration): the first map is past dx = 0
    assert len(data.maps) == 1 and data.maps[0].dx > 0


def test_load_control_frames_follow_the_load_factor() -> None:
    chain = Chain.uniform(3, length=1.0, stiffness=1.0, tip="free")
    case = LoadCase(tip="free", force=(0.0, 0.2))  # a transverse tip force: no event, smooth bending
    data = explore(chain, case, load_max=1.0, steps=10)
    factors = [f.control for f in data.frames]
    assert factors[0] == 0.0 and factors[-1] == pytest.approx(1.0) and factors == sorted(factors)
    last = loaded_equilibrium(chain, case)
    assert_allclose(data.frames[-1].shape[-1], last.tip, atol=1e-9)
    assert data.maps == () and data.control == "force"


def test_figure_has_one_frame_per_point_and_a_slider(four_link_z: Chain) -> None:
    data = explore(four_link_z, dx_max=0.4, points=5, map_frames=2)
    fig = explorer_figure(data)
    names = [t.name for t in fig.data]
    chain_index = names.index("chain")
    assert len(fig.frames) == 5 and len(fig.layout.sliders[0].steps) == 5
    for frame, state in zip(fig.frames, data.frames, strict=True):
        assert chain_index in frame.traces
        moved = frame.data[list(frame.traces).index(chain_index)]
        assert_allclose(moved.x, state.shape[:, 0])
        assert_allclose(moved.y, state.shape[:, 1])


def test_every_model_string_is_escaped(tmp_path: Path) -> None:
    # a model file's name may not hold "/" (it names output files): the full tag rides in the description
    model = tmp_path / "evil.toml"
    model.write_text(
        f'name = "<b>bold<script>alert(3)"\ndescription = "{EVIL} <img src=x onerror=alert(2)> & more"\n'
        "link_lengths = [1.0, 1.0, 1.0]\njoint_stiffness = [1.0, 1.0, 1.0]\n"
        "initial_angles = [0.2, -0.4, 0.4]\n"
    )
    page = tmp_path / "page.html"
    assert main(["explore", str(model), "--points", "5", "--out", str(page)]) == 0
    text = page.read_text()
    assert EVIL not in text and "<img src=x" not in text and "<b>bold" not in text
    assert "&lt;b&gt;bold&lt;script&gt;alert(3)" in text  # shown as text, in the title and heading
    assert "&lt;script&gt;alert(1)&lt;/script&gt; &lt;img src=x onerror=alert(2)&gt; &amp; more" in text
    _only_plotly_scripts(text)
    # the API takes any name, "/" included
    chain = load_model("paper-three-link").chain
    direct = explorer_page(explore(chain, name=EVIL, dx_max=0.3, points=3))
    assert EVIL not in direct and "<h1>&lt;script&gt;alert(1)&lt;/script&gt;</h1>" in direct
    _only_plotly_scripts(direct)


def _only_plotly_scripts(text: str) -> None:
    """Plotly's three scripts (configuration, bundle, the figure's call); no model string opens one."""
    starts = [text[m.end() : m.end() + 40] for m in re.finditer(r"<script\b", text)]
    assert len(starts) == 3
    assert ">window.PlotlyConfig" in starts[0] and "plotly.js" in starts[1] and "PLOTLYENV" in starts[2]


def test_page_is_self_contained(four_link_z: Chain) -> None:
    text = explorer_page(explore(four_link_z, dx_max=0.2, points=3, map_frames=1))
    assert f'id="{DIV_ID}"' in text
    assert not re.search(r"<script[^>]*\bsrc=", text)  # no external script: works offline
    assert "Plotly.newPlot" in text or "Plotly.react" in text


def test_cli_load_control_and_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    page = tmp_path / "load.html"
    flags = ["--links", "3", "--length", "1", "--stiffness", "1", "--tip", "free"]
    code = main(
        ["explore", *flags, "--force", "0", "0.2", "--control", "force", "--steps", "8", "--out", str(page)]
    )
    assert code == 0 and page.is_file()
    assert capsys.readouterr().out.strip() == str(page)
    bad = tmp_path / "bad.html"
    assert main(["explore", *flags, "--out", str(bad)]) == 2  # a free tip under a shortening
    assert "--tip" in capsys.readouterr().err
    assert main(["explore", "paper-three-link", "--force", "-1", "0", "--out", str(bad)]) == 2
    assert "--force" in capsys.readouterr().err
    assert main(["explore", "paper-three-link", "--points", "2", "--out", str(bad)]) == 2
    assert not bad.exists()


def test_figure_json_round_trips(four_link_z: Chain) -> None:
    fig = explorer_figure(explore(four_link_z, dx_max=0.2, points=3, map_frames=1))
    parsed = json.loads(fig.to_json())
    assert len(parsed["frames"]) == 3


def test_report_escapes_every_string_and_links_explorers(tmp_path: Path) -> None:
    figure = FigureReport(
        key=EVIL, title=f"{EVIL}: a title", status="ok", notes=(EVIL,), comparisons=(), reason=""
    )
    page = tmp_path / "report.html"
    write_html(page, [figure], folder=tmp_path, preamble=[EVIL], links=[(EVIL, "explorer-a b.html")])
    text = page.read_text(encoding="utf-8")
    assert EVIL not in text and "<script" not in text
    assert text.count("&lt;script&gt;alert(1)&lt;/script&gt;") >= 5  # preamble, contents, heading, note, link
    assert "<a href='explorer-a%20b.html'>&lt;script&gt;" in text


def test_stable_and_unstable_pieces_are_drawn_apart() -> None:
    """Each piece of curve is drawn in the colour of the state it starts from; gaps break the others."""
    chain = Chain.uniform(3, length=1.0, stiffness=1.0)
    stable = [True, True, False, False, True, True]
    frames = tuple(
        ExplorerFrame(
            control=0.1 * i,
            shape=joint_positions(chain.link_lengths, [0.1 * i, 0.0, 0.0]),
            deflection=0.1 * i,
            force=float(i),
            stiffness=1.0,
            stable=s,
        )
        for i, s in enumerate(stable)
    )
    data = ExplorerData(chain, "x", "", "displacement", frames, (), None, (), "completed")
    fig = explorer_figure(data)
    curve = [t for t in fig.data if t.name in ("stable", "unstable")][:2]
    assert [t.name for t in curve] == ["stable", "unstable"]
    assert list(curve[0].y) == [0.0, 1.0, 2.0, None, 4.0, 5.0]
    assert list(curve[1].y) == [2.0, 3.0, 4.0, None]
    assert curve[1].line.dash == "dash" and curve[0].line.color != curve[1].line.color
    chain_color = [f.data[0].line.color for f in fig.frames]
    assert chain_color[2] == chain_color[3] != chain_color[0] == chain_color[4]
