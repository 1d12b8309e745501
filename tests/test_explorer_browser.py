"""The explorer page in a real browser: headless Chromium driven by Selenium (Debian's packages).

The page is opened from a file (no server), must load with no console error, and a click on
the slider's rail must move the drawn chain to the expected geometry: read back from the
figure's ``data`` in the page, every link keeps its length and the tip sits on the roller's
line at the slider's shortening.  A screenshot is saved (``build/explorer-screenshot.png``).
In the slow run (``pytest -m slow``, which ``.ci/run`` runs). Skips, saying why, where
Chromium, its driver or Selenium is missing (``.ci/run`` installs them).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose

from stiffchain.continuation.solve import solve_equilibrium
from stiffchain.explorer import DIV_ID, explore, explorer_page
from stiffchain.model.files import load_model
from stiffchain.model.kinematics import joint_positions

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DRIVER = shutil.which("chromedriver")
SCREENSHOT = Path(__file__).resolve().parent.parent / "build" / "explorer-screenshot.png"
EVIL = "<script>alert(1)</script>"

try:
    from selenium import webdriver
    from selenium.common.exceptions import NoAlertPresentException
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    SELENIUM = True
except ImportError:  # pragma: no cover - the dev extra installs it
    SELENIUM = False

pytestmark = [
    pytest.mark.slow,  # a browser start and a 5 MB page: about 10-25 s
    pytest.mark.skipif(not SELENIUM, reason="selenium is not installed (pip install '.[dev]')"),
    pytest.mark.skipif(
        CHROMIUM is None or DRIVER is None,
        reason="no headless Chromium: install Debian's chromium and chromium-driver (.ci/run does, as root)",
    ),
]


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    profile = tempfile.mkdtemp(prefix="stiffchain-chromium-")
    options = webdriver.ChromeOptions()
    for flag in (
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--no-first-run",
        "--disable-sync",
        f"--user-data-dir={profile}",
        "--window-size=1300,1700",
    ):
        options.add_argument(flag)
    assert CHROMIUM is not None and DRIVER is not None
    options.binary_location = CHROMIUM
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(DRIVER), options=options)
    driver.set_page_load_timeout(60)
    try:
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


def _trace(driver: Any, name: str) -> dict[str, list[float]]:
    """The named trace of the figure as the page holds it now (``x`` and ``y``)."""
    found: dict[str, list[float]] | None = driver.execute_script(
        "const t = document.getElementById(arguments[0]).data.find(d => d.name === arguments[1]);"
        "return t ? {x: Array.from(t.x), y: Array.from(t.y)} : null;",
        DIV_ID,
        name,
    )
    assert found is not None, f"no trace {name!r} in the page"
    return found


def _errors(driver: Any) -> list[str]:
    return [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]


def test_slider_moves_the_chain(browser: Any, tmp_path: Path) -> None:
    model = load_model("paper-four-link-z")
    chain = model.chain
    data = explore(chain, name=EVIL, description=model.description, dx_max=0.8, points=9, map_frames=2)
    page = tmp_path / "explorer.html"
    page.write_text(explorer_page(data))
    browser.get(page.as_uri())
    browser.find_element(By.CSS_SELECTOR, f"#{DIV_ID} .main-svg")  # plotted
    assert _errors(browser) == []
    # the model's name is text, and nothing it carries ran
    assert browser.find_element(By.TAG_NAME, "h1").text == EVIL
    with pytest.raises(NoAlertPresentException):
        browser.switch_to.alert.text  # noqa: B018 - reading it raises when no alert is open

    tip0 = joint_positions(chain.link_lengths, chain.initial_angles)[-1]
    before = _trace(browser, "chain")
    map_before = _trace(browser, "critical points")
    assert_allclose(before["x"][-1], tip0[0], rtol=1e-12)  # slider at dx = 0: the unloaded chain

    rail = browser.find_element(By.CSS_SELECTOR, f"#{DIV_ID} .slider-rail-rect")
    width = rail.size["width"]
    ActionChains(browser).move_to_element_with_offset(rail, width // 2 - 2, 0).click().perform()
    browser.implicitly_wait(0)
    active = browser.execute_script(f"return document.getElementById('{DIV_ID}').layout.sliders[0].active")
    assert active == len(data.frames) - 1
    after = _trace(browser, "chain")
    shape = np.column_stack([after["x"], after["y"]])
    dx = data.frames[-1].control
    assert dx == pytest.approx(0.8)
    assert_allclose(np.hypot(*np.diff(shape, axis=0).T), chain.link_lengths, rtol=1e-9)  # rigid links
    assert_allclose(shape[-1], tip0 - [dx, 0.0], atol=1e-9)  # the tip on its roller, pushed by dx
    assert not np.allclose(shape, np.column_stack([before["x"], before["y"]]))
    # the marker on the force-deflection curve went along, to the force at that shortening
    marker = _trace(browser, "marker on curve")
    point = solve_equilibrium(chain, tip=tip0 - [dx, 0.0])
    assert_allclose([marker["x"][0], marker["y"][0]], [dx, -point.fx], rtol=1e-8)
    # the energy map moved to the last slot: its critical points are those of the map at that shortening
    last = data.maps[data.frames[-1].map_slot or 0]
    assert last.dx == pytest.approx(dx) and data.frames[0].map_slot != data.frames[-1].map_slot
    shown = _trace(browser, "critical points")
    assert_allclose(shown["x"], [c.coordinates[0] for c in last.critical_points])
    assert shown != map_before
    assert _errors(browser) == []
    SCREENSHOT.parent.mkdir(exist_ok=True)
    assert browser.save_screenshot(os.fspath(SCREENSHOT))
    assert SCREENSHOT.stat().st_size > 10_000
