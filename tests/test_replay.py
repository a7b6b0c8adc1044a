"""The replays in a browser: each kind of HTML the program writes (one throw, a learning
session) opened in headless Chromium, a screenshot after the page has loaded; no JavaScript
error, nothing fetched from outside the file, and the screenshot shows the scene: the plate's
grey and the red target line at the right, the path's colours across the middle, the overlay
with the reading and the error at the top left.

Skips only where no Chromium exists (Debian: ``apt-get install chromium``; ``.ci/run``
installs it). With REPLAY_SCREENSHOT_DIR set (e.g. ``docs``), the screenshots are also saved
there as replay_throw.png and replay_session.png: the README's pictures are made this way.
"""

from __future__ import annotations

import os
import pathlib
import shutil
import tempfile

import numpy as np
import pytest

from diagrams.throw import main

CHROMIUM = next((p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome"))
                 if p), None)
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="no Chromium on this machine "
                                "(apt-get install chromium)")
FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
WIDTH, HEIGHT = 1200, 800
MAX_SESSION_MB = 10.0


def screenshot(html: pathlib.Path, png: pathlib.Path):
    """Opens html headless; returns (pixels H×W×3, JS errors, outside requests, overlay text)."""
    from PIL import Image
    from playwright.sync_api import sync_playwright

    errors, outside = [], []
    with tempfile.TemporaryDirectory() as profile, sync_playwright() as p:
        browser = p.chromium.launch_persistent_context(
            profile, executable_path=CHROMIUM, headless=True, args=FLAGS,
            viewport={"width": WIDTH, "height": HEIGHT})
        try:
            page = browser.new_page()
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("request", lambda r: outside.append(r.url)
                    if not r.url.startswith(("file:", "data:", "blob:")) else None)
            page.goto(html.as_uri(), wait_until="load")
            page.wait_for_selector("canvas", timeout=20_000)
            page.wait_for_timeout(2500)  # the scene's commands, and the throw's animation
            page.screenshot(path=str(png))
            overlay = page.inner_text("#throw-overlay")
        finally:
            browser.close()
    pixels = np.asarray(Image.open(png).convert("RGB")).astype(int)
    return pixels, errors, outside, overlay


def fraction(pixels, mask_fn, x0, x1, y0=0.0, y1=1.0) -> float:
    """The share of the region (fractions of width and height) whose pixels satisfy mask_fn."""
    h, w, _ = pixels.shape
    region = pixels[int(y0 * h):int(y1 * h), int(x0 * w):int(x1 * w)]
    r, g, b = region[..., 0], region[..., 1], region[..., 2]
    return float(np.mean(mask_fn(r, g, b)))


def plate_grey(r, g, b):
    return (np.abs(r - g) < 12) & (b >= r) & (b - r < 30) & (r > 110) & (r < 215)


def target_red(r, g, b):
    return (r > 150) & (g < 70) & (b < 70)


def not_white(r, g, b):
    return (r < 235) | (g < 235) | (b < 235)


def keep(png: pathlib.Path, name: str) -> None:
    folder = os.environ.get("REPLAY_SCREENSHOT_DIR")
    if folder:
        pathlib.Path(folder).mkdir(parents=True, exist_ok=True)
        shutil.copyfile(png, pathlib.Path(folder) / name)


def check_page(pixels, errors, outside):
    assert not errors, f"JavaScript errors: {errors}"
    assert not outside, f"the page fetched from outside the file: {outside[:3]}"
    assert fraction(pixels, not_white, 0, 1) > 0.05, "a blank frame"
    # The plate fills the right of the frame, its target line is drawn on it.
    assert fraction(pixels, plate_grey, 0.8, 1.0, 0.1, 1.0) > 0.3, "no plate at the right"
    assert fraction(pixels, target_red, 0.7, 1.0, 0.4, 1.0) > 0.0005, "no target line"
    # The left of the sky (above the overlay, which sits at the bottom left) is background.
    assert fraction(pixels, plate_grey, 0.0, 0.1, 0.1, 0.5) < 0.01


def test_a_throws_replay_shows_the_plate_the_path_and_the_reading(tmp_path, capsys):
    html, png = tmp_path / "throw.html", tmp_path / "throw.png"
    assert main(["--html", str(html), "--json"]) == 0
    size_mb = html.stat().st_size / 1e6
    assert size_mb < 5, size_mb
    pixels, errors, outside, overlay = screenshot(html, png)
    keep(png, "replay_throw.png")
    check_page(pixels, errors, outside)

    def orange(r, g, b):
        return (r > 190) & (g > 70) & (g < 160) & (b < 70)
    # The path's orange arcs across the middle of the frame, and ends at the plate.
    assert fraction(pixels, orange, 0.3, 0.7, 0.0, 0.5) > 0.002, "no path over the middle"
    assert fraction(pixels, orange, 0.7, 0.9, 0.3, 0.8) > 0.0005, "no path near the plate"
    assert "reading" in overlay and "error" in overlay and "cm" in overlay, overlay


def test_a_sessions_replay_shows_every_throw_in_one_scene(tmp_path, capsys):
    html, png = tmp_path / "session.html", tmp_path / "session.png"
    # A tolerance no throw meets: the whole budget of 12 throws is spent.
    assert main(["--learn", "fixed", "--throws", "12", "--tolerance-cm", "0.01",
                 "--html", str(html), "--json"]) == 0
    size_mb = html.stat().st_size / 1e6
    assert size_mb < MAX_SESSION_MB, f"{size_mb:.1f} MB for 12 throws"
    pixels, errors, outside, overlay = screenshot(html, png)
    keep(png, "replay_session.png")
    check_page(pixels, errors, outside)

    def coloured(r, g, b):  # viridis: anything well saturated (not grey, white or black)
        return (np.maximum(np.maximum(r, g), b) - np.minimum(np.minimum(r, g), b)) > 60

    def last_yellow(r, g, b):
        return (r > 200) & (g > 190) & (b < 130) & (r - b > 90)
    assert fraction(pixels, coloured, 0.55, 0.8, 0.2, 0.7) > 0.005, "no paths over the middle"
    assert fraction(pixels, last_yellow, 0.1, 0.9) > 0.0005, "no last (yellow) throw"
    rows = [line for line in overlay.splitlines() if line.strip()[:2].strip().isdigit()]
    assert len(rows) == 12, overlay
    assert "fixed-model learning" in overlay and "tolerance" in overlay
