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

import dataclasses
import json

import numpy as np
import pytest

from diagrams.learn import TOLERANCE
from diagrams.replay_page import ROOT
from diagrams.throw.program import main
from diagrams.throw.replay import closeup, frame_scene
from diagrams.throw.results import ThrowResult
from diagrams.throw.scenario import load_scenario
from tests.helpers import MAX_SESSION_MB, browser, fraction, keep, not_white, screenshot


def plate_grey(r, g, b):
    return (np.abs(r - g) < 12) & (b >= r) & (b - r < 30) & (r > 110) & (r < 215)


def target_red(r, g, b):
    return (r > 150) & (g < 70) & (b < 70)


def band_green(r, g, b):  # the band's translucent green, over the plate or over white
    return (g > r + 25) & (g > b + 15)


def closeup_box(pixels):
    """The close-up's place on the page (top left, 8 px in), as fractions (x0, x1, y0, y1)."""
    from diagrams.throw.replay import CLOSEUP_H, CLOSEUP_W
    h, w, _ = pixels.shape
    return 8 / w, (8 + CLOSEUP_W) / w, 8 / h, (8 + CLOSEUP_H) / h


def closeup_marks(page: str) -> dict:
    """The close-up's SVG marks in a page: its attributes, the band, the target, the hits and
    the readings (each a dict of its attributes), read with the standard library's parser."""
    from html.parser import HTMLParser

    found = dict(svg=None, band=None, target=None, hits=[], readings=[])

    class Marks(HTMLParser):
        def handle_starttag(self, tag, attrs):
            a = dict(attrs)
            if a.get("id") == "closeup":
                found["svg"] = a
            elif a.get("id") == "closeup-band":
                found["band"] = a
            elif a.get("id") == "closeup-target":
                found["target"] = a
            elif a.get("class") == "closeup-hit":
                found["hits"].append(a)
            elif a.get("class") == "closeup-reading":
                found["readings"].append(a)

        handle_startendtag = handle_starttag
    Marks().feed(page[page.find("<svg id='closeup'"):])
    return found


def scene_commands(page: str) -> dict:
    """The Meshcat commands a static page replays, by (type, path): each command the last one
    sent (Meshcat's StaticHtml embeds them as base64 msgpack data URLs)."""
    import base64
    import re

    import msgpack
    out = {}
    for b64 in re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", page):
        cmd = msgpack.unpackb(base64.b64decode(b64))
        if isinstance(cmd, dict) and "path" in cmd:
            out[(cmd["type"], cmd["path"])] = cmd
    return out


def box_on_page(commands: dict, name: str):
    """A box's (size x, y, z) and its centre, as the page draws /replay/NAME."""
    geometry = commands[("set_object", f"{ROOT}/{name}")]["object"]["geometries"][0]
    assert geometry["type"] == "BoxGeometry", geometry
    matrix = commands[("set_transform", f"{ROOT}/{name}")]["matrix"]
    return (geometry["width"], geometry["height"], geometry["depth"]), tuple(matrix[12:15])


def check_page(pixels, errors, outside):
    assert not errors, f"JavaScript errors: {errors}"
    assert not outside, f"the page fetched from outside the file: {outside[:3]}"
    assert fraction(pixels, not_white, 0, 1) > 0.05, "a blank frame"
    # The plate fills the right of the frame, its target line is drawn on it.
    assert fraction(pixels, plate_grey, 0.8, 1.0, 0.1, 1.0) > 0.3, "no plate at the right"
    assert fraction(pixels, target_red, 0.7, 1.0, 0.4, 1.0) > 0.0005, "no target line"
    # The left of the sky (between the close-up at the top left and the overlay at the bottom
    # left) is background.
    below_inset = closeup_box(pixels)[3] + 0.02
    assert fraction(pixels, plate_grey, 0.0, 0.1, below_inset, 0.55) < 0.01


@browser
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


@browser
def test_a_sessions_replay_shows_every_throw_in_one_scene(tmp_path, capsys):
    html, png = tmp_path / "session.html", tmp_path / "session.png"
    # At the default tolerance: the session stops where the default stop rule declares success.
    assert main(["--learn", "fixed", "--throws", "12", "--html", str(html), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["tolerance_m"] == TOLERANCE and summary["converged_at"] is not None, summary
    size_mb = html.stat().st_size / 1e6
    assert size_mb < MAX_SESSION_MB, f"{size_mb:.1f} MB for {len(summary['throws'])} throws"
    pixels, errors, outside, overlay = screenshot(html, png)
    keep(png, "replay_session.png")
    check_page(pixels, errors, outside)

    def coloured(r, g, b):  # viridis: anything well saturated (not grey, white or black)
        return (np.maximum(np.maximum(r, g), b) - np.minimum(np.minimum(r, g), b)) > 60

    def last_yellow(r, g, b):
        return (r > 200) & (g > 190) & (b < 130) & (r - b > 90)
    assert fraction(pixels, coloured, 0.55, 0.8, 0.2, 0.7) > 0.005, "no paths over the middle"
    assert fraction(pixels, last_yellow, 0.1, 0.9) > 0.0005, "no last (yellow) throw"
    # The tolerance band, green on the plate near the target line (the 3-D scene, right).
    assert fraction(pixels, band_green, 0.7, 1.0, 0.4, 1.0) > 0.0003, "no band on the plate"
    rows = [line for line in overlay.splitlines() if line.strip()[:2].strip().isdigit()]
    assert len(rows) == len(summary["throws"]), overlay
    assert "fixed-model learning" in overlay and "tolerance ±2 cm" in overlay, overlay
    # The close-up (top left) shows its band: green pixels in the inset's box.
    box = closeup_box(pixels)
    assert fraction(pixels, band_green, *box) > 0.02, "no band in the close-up"
    # The page holds the close-up's points at the measured heights, and the band at the
    # session's tolerance.
    svg = closeup_marks(html.read_text())
    assert svg["band"]["data-tolerance"] == repr(summary["tolerance_m"])
    heights = [t["hit_height_m"] for t in summary["throws"] if t["hit_height_m"] is not None]
    readings = [float(r["data-height"]) for r in svg["readings"]]
    inside = [h for h in heights if abs(h - summary["target_height_m"]) <= 4 * TOLERANCE]
    assert readings == inside, (readings, heights)
    assert len(svg["hits"]) == len(heights)
    # The 3-D scene's band on the plate: 2·tol high at the target height.
    size, centre = box_on_page(scene_commands(html.read_text()), "band")
    assert size[2] == pytest.approx(2 * summary["tolerance_m"], abs=1e-12), size
    assert centre[2] == pytest.approx(summary["target_height_m"], abs=1e-12), centre


def m2_scenario(lateral=0.3):
    s = load_scenario()
    return dataclasses.replace(s, target=dataclasses.replace(s.target, commands=2, lateral=lateral))


def result(z, y=None, *, reading=None, lateral_reading=None, target=-0.9, target_lateral=None):
    return ThrowResult(command=0.146, status="hit", seed=0, target_height=target,
                       hit_height=z if reading is None else reading, hit_height_true=z,
                       hit_lateral=y if lateral_reading is None else lateral_reading,
                       hit_lateral_true=y, target_lateral=target_lateral,
                       azimuth=None if y is None else 0.05)


@pytest.mark.parametrize("m", [1, 2])
def test_the_page_draws_the_target_and_its_tolerance_on_the_plate(m):
    """m = 1: a line across the plate and a band 2·tol high; m = 2: a point and a square of
    side 2·tol centred on (target_height, target_lateral), as ‖e‖∞ ≤ tol is."""
    from pydrake.geometry import Meshcat
    scenario = m2_scenario(0.3) if m == 2 else load_scenario()
    meshcat, tol = Meshcat(), 0.02
    frame_scene(meshcat, scenario, tolerance=tol)
    commands = scene_commands(meshcat.StaticHtml())
    band, at = box_on_page(commands, "band")
    target, target_at = box_on_page(commands, "target")
    plate_x, z = scenario.target.plate_x, scenario.target.height
    if m == 2:
        assert band[1:] == pytest.approx((0.04, 0.04), abs=1e-12)
        assert at[1:] == pytest.approx((0.3, -0.9), abs=1e-12)
        assert max(target[1:]) < 0.05 and target_at[1:] == pytest.approx((0.3, -0.9), abs=1e-12)
    else:
        assert band[1] >= 1.0 and band[2] == pytest.approx(0.04, abs=1e-12)
        assert at[1:] == pytest.approx((0.0, -0.9), abs=1e-12)
        assert target[1] >= 1.0 and target[2] < 0.02  # a line across the plate
    # On the plate's face, in front of it (the ball comes from −x), by under a centimetre.
    assert plate_x - 0.01 < at[0] < plate_x and plate_x - 0.01 < target_at[0] < plate_x
    assert z == -0.9


def test_the_closeup_puts_the_hits_at_their_heights_to_scale():
    """m = 1: a hit at target + tol sits on the band's top edge, one at the target on the
    target line, one at target − 5·tol (beyond the ± 4·tol view) hollow at the bottom edge;
    the reading is drawn at its own height. The scale by hand: the view's 168 px (250 high, less
    62 above and 20 below) hold 16 cm."""
    scenario, tol = load_scenario(), 0.02
    hits = [result(-0.9 + tol, reading=-0.9 + tol / 2), result(-0.9), result(-0.9 - 5 * tol)]
    svg = closeup_marks(closeup(hits, scenario, tolerance=tol))
    scale = float(svg["svg"]["data-px-per-m"])
    assert scale == pytest.approx(168 / 0.16)
    band = svg["band"]
    top, bottom = float(band["y"]), float(band["y"]) + float(band["height"])
    assert float(band["height"]) == pytest.approx(2 * tol * scale, abs=0.01)
    assert float(band["data-tolerance"]) == tol
    cy = [float(h["cy"]) for h in svg["hits"]]
    assert cy[0] == pytest.approx(top, abs=0.01)
    assert cy[1] == pytest.approx(float(svg["target"]["y1"]), abs=0.01)
    assert cy[1] == pytest.approx((top + bottom) / 2, abs=0.01)
    view_bottom = float(svg["svg"]["data-top-px"]) + 2 * float(svg["svg"]["data-span"]) * scale
    assert cy[2] == pytest.approx(view_bottom, abs=0.01)
    assert [h["data-clipped"] for h in svg["hits"]] == ["0", "0", "1"]
    assert svg["hits"][2]["fill"] == "none" and svg["hits"][0]["fill"] != "none"
    assert [float(h["data-height"]) for h in svg["hits"]] == [-0.9 + tol, -0.9, -0.9 - 5 * tol]
    # The reading of throw 0: half a tolerance up, a quarter of the band's height above its middle.
    reading = svg["readings"][0]
    ry = float(reading["transform"].split(",")[1].rstrip(")"))
    assert ry == pytest.approx((top + bottom) / 2 - tol / 2 * scale, abs=0.01)
    assert len(svg["readings"]) == 2  # the clipped one's reading is beyond the view too


def test_the_m2_closeup_is_the_plates_face_with_the_square():
    """m = 2: the band is a square of side 2·tol about the target point; a hit at
    (target_height + tol, target_lateral − tol) sits on its top-left corner."""
    scenario, tol = m2_scenario(0.3), 0.02
    hit = result(-0.9 + tol, 0.3 - tol, target_lateral=0.3)
    svg = closeup_marks(closeup([hit], scenario, tolerance=tol))
    scale = float(svg["svg"]["data-px-per-m"])
    band = {k: float(svg["band"][k]) for k in ("x", "y", "width", "height")}
    assert band["width"] == band["height"] == pytest.approx(2 * tol * scale, abs=0.01)
    target = svg["target"]
    assert float(target["cx"]) == pytest.approx(band["x"] + band["width"] / 2, abs=0.01)
    assert float(target["cy"]) == pytest.approx(band["y"] + band["height"] / 2, abs=0.01)
    assert (float(target["data-height"]), float(target["data-lateral"])) == (-0.9, 0.3)
    dot = svg["hits"][0]
    assert float(dot["cx"]) == pytest.approx(band["x"], abs=0.01)
    assert float(dot["cy"]) == pytest.approx(band["y"], abs=0.01)
    assert float(dot["data-lateral"]) == pytest.approx(0.3 - tol)


def test_a_miss_is_said_in_the_closeup():
    scenario = load_scenario()
    miss = ThrowResult(command=0.4, status="missed_plate", seed=0, target_height=-0.9)
    page = closeup([miss], scenario)
    assert closeup_marks(page)["hits"] == [] and "1 without a hit on the plate (missed_plate)" in page


def test_an_m2_hit_is_drawn_at_its_lateral_place_on_the_plate():
    """The session's small shift toward the camera moves an m = 2 throw's path only: its hit
    (a sphere) and its reading (a cross) stay where they are across the plate."""
    from pydrake.geometry import Meshcat

    from diagrams.throw.replay import draw_throw
    meshcat, scenario = Meshcat(), m2_scenario(0.3)
    hit = result(-0.88, 0.305, reading=-0.89, lateral_reading=0.31, target_lateral=0.3)
    draw_throw(meshcat, "throw_003", None, hit, scenario, y=-0.03)
    commands = scene_commands(meshcat.StaticHtml())

    def at(path):
        matrix = commands[("set_transform", f"{ROOT}/throw_003{path}")]["matrix"]
        return matrix[12:15]
    assert at("") == [0.0, 0.0, 0.0]
    assert at("/hit")[1:] == pytest.approx([0.305, -0.88]) and at("/hit")[0] < scenario.target.plate_x
    assert at("/reading")[1:] == pytest.approx([0.31, -0.89]) and at("/reading_z") == at("/reading")
