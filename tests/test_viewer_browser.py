"""The viewer page in headless Chromium (Debian's /usr/bin/chromium via Playwright).

Needs ``pip install playwright`` (the ``viewer-test`` extra) and
``apt-get install -y chromium``; never ``playwright install``. Skips with the reason
when either is missing.
"""

import importlib.util
import io
import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest

from test_viewer_payload import make_result_dir
from slamnav.viz.viewer import write_viewer

CHROMIUM = os.environ.get("SLAMNAV_CHROMIUM", "/usr/bin/chromium")
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(importlib.util.find_spec("playwright") is None,
                       reason="playwright is not installed (pip install playwright; "
                              "the 'viewer-test' extra)"),
    pytest.mark.skipif(not Path(CHROMIUM).is_file(),
                       reason=f"no Chromium at {CHROMIUM} (apt-get install -y chromium)"),
]


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright
    profile = tempfile.mkdtemp(prefix="slamnav-chromium-")
    with sync_playwright() as pw:
        ctx = pw.chromium.launch_persistent_context(
            profile, executable_path=CHROMIUM, headless=True, args=ARGS,
            viewport={"width": 1280, "height": 800})
        try:
            yield ctx
        finally:
            ctx.close()
            shutil.rmtree(profile, ignore_errors=True)


@pytest.fixture(scope="module")
def full_page(tmp_path_factory):
    d = make_result_dir(tmp_path_factory.mktemp("viewer") / "run", n_poses=300)
    return write_viewer(d, d / "view.html")


def open_page(browser, html: Path):
    page = browser.new_page()
    problems = []
    page.on("console", lambda m: problems.append(f"console.{m.type}: {m.text}")
            if m.type in ("error", "warning") else None)
    page.on("pageerror", lambda e: problems.append(f"pageerror: {e}"))
    page.on("requestfailed", lambda r: problems.append(f"requestfailed: {r.url}"))
    page.goto(html.resolve().as_uri())
    page.wait_for_function("document.body.dataset.ready === '1'", timeout=15_000)
    return page, problems


def distinct_colours(png: bytes) -> int:
    from PIL import Image
    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(np.uint32)
    packed = (img[..., 0] << 16) | (img[..., 1] << 8) | img[..., 2]  # 1-D unique is fast
    return len(np.unique(packed))


def test_map_has_axes_a_legend_and_the_run_as_title(browser, tmp_path):
    d = make_result_dir(tmp_path / "folder-name", n_poses=120)
    (d / "summary.json").write_text(json.dumps({"scenario": "u-trap", "seed": 3,
                                                "state": "done", "returned_home": True}))
    page, problems = open_page(browser, write_viewer(d))
    try:
        st = page.evaluate("window.slamnavViewer.state()")
        ax = st["drawn"]["axes"]
        assert ax["step"] > 0 and ax["xTicks"] >= 3 and ax["yTicks"] >= 3
        legend = st["drawn"]["legend"]
        assert {"estimated robot, 2σ", "true robot", "map landmarks", "observations"} <= set(legend)
        assert "potential field U" not in legend  # hidden by default
        assert page.title() == "u-trap seed 3: mission (done) — slamnav viewer"
        assert page.inner_text("#title") == "u-trap seed 3: mission (done)"
        assert problems == []
    finally:
        page.close()


def test_page_loads_without_errors_and_is_not_blank(browser, full_page):
    page, problems = open_page(browser, full_page)
    try:
        page.wait_for_timeout(200)
        assert problems == []
        n = page.evaluate("window.slamnavViewer.nFrames")
        assert n == 300
        assert distinct_colours(page.screenshot()) > 200
        assert distinct_colours(page.locator("#map").screenshot()) > 50
        st = page.evaluate("window.slamnavViewer.state()")
        # dead zones and (no field: it starts hidden) nothing else among the grids
        assert st["drawn"]["grids"] == 1 and st["drawn"]["landmarks"] > 0
        assert st["drawn"]["paths"] == 3 and st["drawn"]["trueLandmarks"] == 30
        assert page.locator("canvas.plot").count() == 6
    finally:
        page.close()


def test_moving_the_slider_moves_the_robot(browser, full_page):
    page, problems = open_page(browser, full_page)
    try:
        a = page.evaluate("window.slamnavViewer.state()")
        page.evaluate("""() => { const s = document.getElementById('slider');
                          s.value = '150'; s.dispatchEvent(new Event('input')); }""")
        b = page.evaluate("window.slamnavViewer.state()")
        assert a["frame"] == 0 and b["frame"] == 150
        moved = np.hypot(b["robot"]["x"] - a["robot"]["x"], b["robot"]["y"] - a["robot"]["y"])
        assert moved > 5.0  # half a loop of radius 10 m
        assert np.hypot(b["robotScreen"]["x"] - a["robotScreen"]["x"],
                        b["robotScreen"]["y"] - a["robotScreen"]["y"]) > 20
        assert b["truthRobot"] is not None and b["drawn"]["rays"] > 0
        # keyboard: ArrowRight on the focused slider steps one frame
        page.focus("#slider")
        page.keyboard.press("ArrowRight")
        assert page.evaluate("window.slamnavViewer.state().frame") == 151
        # the map pixels change with the frame
        shot1 = page.locator("#map").screenshot()
        page.evaluate("window.slamnavViewer.setFrame(20)")
        assert page.locator("#map").screenshot() != shot1
        assert problems == []
    finally:
        page.close()


def test_layer_toggles_zoom_and_play(browser, full_page):
    page, problems = open_page(browser, full_page)
    try:
        page.evaluate("window.slamnavViewer.setFrame(100)")
        layers = page.evaluate("window.slamnavViewer.layers()")
        assert {"field", "value", "dead", "truth", "estimate", "landmarks", "ellipses",
                "rays", "trueLandmarks", "path_to_goal"} <= set(layers)
        st0 = page.evaluate("window.slamnavViewer.state()")
        before = st0["drawn"]
        assert before["rays"] > 0 and before["landmarks"] > 0
        # the potential field starts hidden (it covers the map); dead zones are shown
        assert st0["layers"]["field"] is False and before["grids"] == 1
        page.click("#layer-rays")
        page.click("#layer-landmarks")
        page.click("#layer-field")
        page.wait_for_timeout(100)
        after = page.evaluate("window.slamnavViewer.state()")
        assert after["layers"]["rays"] is False and after["drawn"]["rays"] == 0
        assert after["drawn"]["landmarks"] == 0 and after["drawn"]["grids"] == 2
        assert "map landmarks" not in after["drawn"]["legend"]
        assert "potential field U" in after["drawn"]["legend"]
        page.evaluate("window.slamnavViewer.setLayer('estimate', false)")
        assert page.evaluate("window.slamnavViewer.state().robot") is None
        page.evaluate("window.slamnavViewer.setLayer('estimate', true)")
        # wheel zoom on the map scales the view
        s0 = page.evaluate("window.slamnavViewer.state().view.s")
        box = page.locator("#map").bounding_box()
        page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        page.mouse.wheel(0, -400)
        page.wait_for_timeout(150)
        s1 = page.evaluate("window.slamnavViewer.state().view.s")
        assert s1 > 1.5 * s0
        # drag pans
        v0 = page.evaluate("window.slamnavViewer.state().view")
        page.mouse.down()
        page.mouse.move(box["x"] + box["width"] / 2 + 80, box["y"] + box["height"] / 2 + 30)
        page.mouse.up()
        page.wait_for_timeout(50)
        v1 = page.evaluate("window.slamnavViewer.state().view")
        assert abs(v1["ox"] - v0["ox"] - 80) < 2 and abs(v1["oy"] - v0["oy"] - 30) < 2
        # play advances the frame
        page.evaluate("window.slamnavViewer.setFrame(0)")
        page.select_option("#speed", "20")
        page.click("#play")
        page.wait_for_function("window.slamnavViewer.state().frame > 10", timeout=10_000)
        page.click("#play")
        assert page.evaluate("window.slamnavViewer.state().playing") is False
        assert problems == []
    finally:
        page.close()


def test_minimal_and_long_runs_render(browser, tmp_path):
    d = tmp_path / "min"
    d.mkdir()
    (d / "poses.csv").write_text("t,x,y,theta\n0,0,0,0\n1,1,0,0.5\n2,2,1,1.0\n")
    page, problems = open_page(browser, write_viewer(d))
    try:
        assert problems == []
        page.evaluate("window.slamnavViewer.setFrame(2)")
        st = page.evaluate("window.slamnavViewer.state()")
        assert st["robot"]["x"] == pytest.approx(2.0) and st["truthRobot"] is None
    finally:
        page.close()
    # position-only truth and a dead-reckoning track
    d = tmp_path / "gps"
    d.mkdir()
    (d / "poses.csv").write_text("t,x,y,theta\n0,0,0,0.5\n1,1,0,0.5\n2,2,0,0.5\n")
    (d / "truth.txt").write_text("# truth-heading none\nTRUTH 0 0 0.1 0\nTRUTH 2 2 0.1 0\n")
    (d / "dead_reckoning.csv").write_text("t,x,y,theta\n0,0,0,0\n2,2,-1,0\n")
    # a laser 1 m ahead of the axle: rays start there
    (d / "summary.json").write_text('{"settings": {"sensor_offset": [1.0, 0.0, 0.0]}}')
    (d / "log.txt").write_text("OBS 2 3.0 0.2\n")
    page, problems = open_page(browser, write_viewer(d))
    try:
        page.evaluate("window.slamnavViewer.setFrame(2)")
        st = page.evaluate("window.slamnavViewer.state()")
        assert st["truthRobot"]["th"] is None and st["drawn"]["tracks"] == 1
        assert st["drawn"]["rays"] == 1
        assert st["drawn"]["rayOrigin"]["x"] == pytest.approx(2 + np.cos(0.5), abs=1e-3)
        assert st["drawn"]["rayOrigin"]["y"] == pytest.approx(np.sin(0.5), abs=1e-3)
        assert "dead_reckoning" in page.evaluate("window.slamnavViewer.layers()")
        assert problems == []
    finally:
        page.close()
    d = make_result_dir(tmp_path / "long", n_poses=20_000, n_landmarks=200, snapshots=300,
                        log=False, paths=False)
    page, problems = open_page(browser, write_viewer(d))
    try:
        assert page.evaluate("window.slamnavViewer.nFrames") == 2000
        page.evaluate("window.slamnavViewer.setFrame(1999)")
        st = page.evaluate("window.slamnavViewer.state()")
        assert st["drawn"]["landmarks"] == 200 and st["drawn"]["estTraj"] == 2000
        assert problems == []
    finally:
        page.close()


def test_occupancy_grid_is_drawn_and_can_be_hidden(browser, tmp_path):
    from slamnav.io.occmap import pgm_bytes
    d = make_result_dir(tmp_path / "occ", n_poses=60, log=False, grids=False)
    img = np.full((40, 40), 254, np.uint8)     # free
    img[:, :8] = 205                           # unknown strip on the left
    img[18:21, 8:36] = 0                       # an occupied wall across the loop
    (d / "map.pgm").write_bytes(pgm_bytes(img))
    (d / "map.yaml").write_text("image: map.pgm\nresolution: 0.75\norigin: [-15.0, -15.0, 0.0]\n"
                                "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")

    def dark(png):  # the wall's grey (51 at alpha 0.75 over white = 102)
        from PIL import Image
        a = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
        return int((np.abs(a - 102).max(axis=2) <= 3).sum())

    page, problems = open_page(browser, write_viewer(d))
    try:
        st = page.evaluate("window.slamnavViewer.state()")
        assert st["layers"]["occupancy"] is True and st["drawn"]["grids"] == 1
        assert {"occupied cells", "unknown cells"} <= set(st["drawn"]["legend"])
        shown = dark(page.locator("#map").screenshot())
        page.evaluate("window.slamnavViewer.setLayer('occupancy', false)")
        st = page.evaluate("window.slamnavViewer.state()")
        assert st["drawn"]["grids"] == 0 and "occupied cells" not in st["drawn"]["legend"]
        hidden = dark(page.locator("#map").screenshot())
        assert shown > hidden + 500, (shown, hidden)
        assert problems == []
    finally:
        page.close()
