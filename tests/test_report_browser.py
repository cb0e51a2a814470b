"""report.html in a real browser: headless Chromium (driven by playwright) draws the 3D view offline.

The browser is the system's Chromium (Debian's ``chromium`` package; another one through
``O3DCAGE_CHROMIUM``), never one playwright downloads. The test skips when playwright or the
browser is missing, naming which.
"""
from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from o3dcage.testing.browser import CHROMIUM_ARGS, PAGE_TIMEOUT_MS, chromium_path

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def browser():
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed (pip install playwright)")
    executable = chromium_path()
    if executable is None:
        pytest.skip("no Chromium installed (Debian: apt-get install chromium; or set O3DCAGE_CHROMIUM)")
    with sync_api.sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=executable, args=list(CHROMIUM_ARGS))
        yield chromium
        chromium.close()


@pytest.fixture(scope="module")
def tpose_report(tmp_path_factory) -> Path:
    """report.html of the built-in T-pose character with bend sliders, written by the CLI (one run for
    every test here)."""
    out = tmp_path_factory.mktemp("tpose")
    run = subprocess.run([sys.executable, "-m", "o3dcage.apps.cli", f"output.dir={out}", "output.bend=true",
                          "skeleton_metrics=false"], cwd=out, capture_output=True, text=True, timeout=1800)
    assert run.returncode == 0, run.stderr
    return out / "report.html"


def rgb_pixels(png: bytes) -> np.ndarray:
    """(h, w, 3) float RGB in [0, 1] of a PNG screenshot."""
    from matplotlib.image import imread

    return imread(io.BytesIO(png), format="png")[..., :3]


def cage_orange(image: np.ndarray) -> int:
    """Pixels of the cage's orange edges (red well above blue)."""
    return int(np.count_nonzero((image[..., 0] - image[..., 2] > 0.35) & (image[..., 0] > 0.6)))


def open_report(browser, path: Path):
    """A page showing ``path`` with its 3D view drawn, and the console errors and outside requests it made."""
    page = browser.new_page(viewport={"width": 1280, "height": 1000})
    page.set_default_timeout(PAGE_TIMEOUT_MS)
    errors: list[str] = []
    outside: list[str] = []
    page.on("console", lambda message: errors.append(message.text) if message.type == "error" else None)
    page.on("pageerror", lambda error: errors.append(str(error)))

    def only_files(route) -> None:
        if route.request.url.startswith(("file:", "data:", "blob:")):
            route.continue_()
        else:
            outside.append(route.request.url)
            route.abort()

    page.route("**/*", only_files)
    page.goto(path.resolve().as_uri(), wait_until="load")
    page.wait_for_selector("#view3d .gl-container canvas", state="attached")
    page.wait_for_selector("#view3d .legend .traces")
    page.wait_for_timeout(1500)  # the WebGL scene draws on the next animation frames
    return page, errors, outside


def test_report_of_the_builtin_character_draws_its_3d_view(browser, tpose_report, tmp_path):
    page, errors, outside = open_report(browser, tpose_report)
    try:
        assert errors == [] and outside == []
        plot = page.locator("#view3d")
        box = plot.bounding_box()
        assert box["width"] > 600 and box["height"] > 500
        canvas = page.locator("#view3d .gl-container canvas").first
        assert canvas.bounding_box()["width"] > 600
        shot = rgb_pixels(plot.screenshot(path=str(tmp_path / "view3d.png")))
        figure = shot[:, shot.shape[1] // 4:]  # right of the legend: only the WebGL scene
        assert figure.std() > 0.05 and len(np.unique(figure.reshape(-1, 3), axis=0)) > 100  # not blank
        assert np.count_nonzero(figure.min(axis=-1) < 0.9) > 0.03 * figure.shape[0] * figure.shape[1]
        drawn_orange = cage_orange(figure)
        assert drawn_orange > 500  # the cage edges are drawn

        page.locator("#view3d .legend .traces", has_text="cage edges").click()
        page.wait_for_timeout(1500)
        hidden = rgb_pixels(plot.screenshot())[:, shot.shape[1] // 4:]
        assert np.abs(hidden - figure).max() > 0.2  # the picture changed
        assert cage_orange(hidden) < 0.5 * drawn_orange  # the edges went (the faint shell stays)
        assert errors == [] and outside == []
    finally:
        page.close()


def slider_state(page) -> list[int]:
    """The step each bend slider shows (plotly's own record of it)."""
    return page.evaluate("() => document.getElementById('view3d')._fullLayout.sliders.map(s => s.active)")


def click_slider(page, index: int, fraction: float) -> None:
    """A click on bend slider ``index``'s rail at ``fraction`` of its length (0: -60°, 1: +60°)."""
    rail = page.locator("#view3d .slider-group .slider-rail-rect").nth(index)
    rail.scroll_into_view_if_needed()
    box = rail.bounding_box()
    page.mouse.click(box["x"] + fraction * box["width"], box["y"] + box["height"] / 2)
    page.wait_for_timeout(2000)  # the frame is drawn on the next animation frames


def scene_pixels(plot) -> np.ndarray:
    """The 3D scene of a screenshot of the plot: below its title, above the sliders, right of the legend."""
    from o3dcage.report.view3d import VIEW3D_HEIGHT

    shot = rgb_pixels(plot.screenshot())
    return shot[40:VIEW3D_HEIGHT - 10, shot.shape[1] // 4:]


def changed_share(a: np.ndarray, b: np.ndarray) -> float:
    """The share of pixels whose colour differs clearly between two pictures of the same size."""
    return float((np.abs(a - b).max(axis=-1) > 0.2).mean())


def test_a_bend_slider_bends_the_picture(browser, tpose_report):
    page, errors, outside = open_report(browser, tpose_report)
    try:
        assert "Each slider bends one joint" in page.locator("#bend-note").inner_text()
        count = page.locator("#view3d .slider-group").count()
        assert 2 <= count <= 12 and slider_state(page) == [6] * count  # every joint at 0°
        plot = page.locator("#view3d")
        rest = scene_pixels(plot)
        click_slider(page, 0, 0.98)
        assert slider_state(page) == [12] + [6] * (count - 1)  # +60°
        assert "+60°" in (page.locator("#view3d .slider-group").first.text_content() or "")
        bent = scene_pixels(plot)
        assert changed_share(bent, rest) > 0.005  # the limb moved: a visible share of the picture changed
        click_slider(page, 1, 0.02)
        assert slider_state(page) == [6, 0] + [6] * (count - 2)  # -60°, and the first joint back at rest
        assert changed_share(scene_pixels(plot), bent) > 0.005
        click_slider(page, 1, 0.5)
        assert slider_state(page) == [6] * count
        assert changed_share(scene_pixels(plot), rest) < 0.002  # the rest pose again
        assert errors == [] and outside == []
    finally:
        page.close()
