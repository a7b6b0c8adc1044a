"""The juggle's replay (``python -m diagrams.juggle --html FILE``): a Meshcat costs the juggle
nothing (the same JSON with and without), the page holds the recording of the whole juggle and
an overlay whose rows are the JSON's, the program's output refusals hold for --html, and in
headless Chromium (tests/throw/test_replay.py's manner, skipped without it) the page shows the paddle.
"""

from __future__ import annotations

import base64
import json
import os
import pathlib
import re
import shutil
from html import escape
from html.parser import HTMLParser

import msgpack
import numpy as np
import pytest

import diagrams.juggle.task
from diagrams.juggle.program import main
from diagrams.juggle.scenario import DEFAULT_JUGGLE_SCENARIO
from diagrams.scenario_files import scenario_path
from tests.helpers import browser, fraction, keep, not_white, screenshot

PROG_ERROR = "python -m diagrams.juggle: error:"
HITS = 5


def run_json(capsys, argv):
    code = main(argv)
    out, err = capsys.readouterr()
    assert code == 0, err
    return out


def test_a_meshcat_costs_the_juggle_nothing_and_the_page_holds_the_whole_juggle(capsys, tmp_path):
    page = tmp_path / "replay" / "juggle.html"
    argv = ["--hits", str(HITS), "--seed", "3", "--json"]
    with_html = run_json(capsys, argv + ["--html", str(page)])
    without = run_json(capsys, argv)
    assert with_html == without  # byte for byte: the visualizer adds no instant to the juggle
    summary = json.loads(with_html)
    assert summary["consecutive_hits"] == HITS and summary["stop_reason"] == "budget"
    text = page.read_text()
    # Self-contained: Meshcat's scripts are in the page (the browser test sees nothing fetched).
    assert len(text) > 100_000 and not re.search(r"""<script[^>]*src=""", text)
    # The recording: the paddle's and the ball's tracks, over the whole juggle (past the last
    # hit's time, at the camera's 60 frames a second).
    animation = next(cmd for cmd in commands(text) if cmd.get("type") == "set_animation")
    tracks = {a["path"]: a["clip"] for a in animation["animations"]}
    assert "/drake/visualizer/paddle/paddle" in tracks and "/drake/visualizer/tennis_ball/ball" in tracks
    clip = tracks["/drake/visualizer/tennis_ball/ball"]
    last = max(k["time"] for t in clip["tracks"] for k in t["keys"]) / clip["fps"]
    assert clip["fps"] == 60.0 and last > summary["hits"][-1]["t_hit_s"] + 0.1, last
    # The ball's motion is recorded: its height rises and falls through HITS bounces.
    z = np.array([k["value"][2] for t in clip["tracks"] if t["name"] == ".position" for k in t["keys"]])
    assert z.max() - z.min() > 0.4
    # The overlay's rows are the JSON's rows, value for value, and its result the JSON's.
    table = overlay_rows(text)
    assert [r["n"] for r in table["rows"]] == [h["n"] for h in summary["hits"]]
    for row, hit in zip(table["rows"], summary["hits"]):
        assert row["status"] == hit["status"] and row["c"] == hit["c"]
        assert row["e_apex"] == hit["e"][0] and row["landing"] == hit["p"][1:]
    assert table["result"] == (summary["consecutive_hits"], summary["stop_reason"])
    assert f"{HITS} consecutive hits of {HITS} (budget)" in text


def commands(page: str) -> list[dict]:
    """Every Meshcat command the static page replays (base64 msgpack data URLs)."""
    found = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", page)
    return [cmd for cmd in (msgpack.unpackb(base64.b64decode(b)) for b in found) if isinstance(cmd, dict)]


def overlay_rows(page: str) -> dict:
    """The overlay's hit rows (their data-* values, parsed as JSON) and its result."""
    out = dict(rows=[], result=None)

    class Rows(HTMLParser):
        def handle_starttag(self, tag, attrs):
            a = dict(attrs)
            if a.get("class") == "hit-row":
                out["rows"].append(dict(n=int(a["data-n"]), status=json.loads(a["data-status"]),
                                        c=json.loads(a["data-c"]), e_apex=json.loads(a["data-e-apex"]),
                                        landing=json.loads(a["data-landing"])))
            elif a.get("id") == "juggle-result":
                out["result"] = (int(a["data-consecutive-hits"]), json.loads(a["data-stop-reason"]))
    Rows().feed(page[page.find("<div id='throw-overlay'"):])
    return out


def refused(capsys, argv) -> str:
    code = main(argv)
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith(PROG_ERROR) and not out, (argv, err)
    return lines[0]


@pytest.fixture
def no_juggle(monkeypatch):
    def refuse(self, *args, **kwargs):
        raise AssertionError("simulated before refusing")
    monkeypatch.setattr(diagrams.juggle.task.JuggleTask, "begin", refuse)


def test_an_html_on_an_input_or_another_output_or_not_a_file_is_refused(capsys, tmp_path, monkeypatch,
                                                                         no_juggle):
    monkeypatch.chdir(tmp_path)
    shutil.copyfile(scenario_path(DEFAULT_JUGGLE_SCENARIO), "in.yaml")
    pathlib.Path("link-to-in.yaml").symlink_to("in.yaml")
    os.mkfifo("fifo")
    before = sorted((p.name, p.stat().st_size) for p in tmp_path.iterdir() if p.is_file())
    for argv in (["--scenario", "in.yaml", "--html", "in.yaml"],
                 ["--scenario", "in.yaml", "--html", "link-to-in.yaml"],
                 ["--log", "x", "--html", "x"], ["--graphviz", "x.dot", "--html", "./x.dot"],
                 ["--html", str(scenario_path(DEFAULT_JUGGLE_SCENARIO))]):
        assert "same file" in refused(capsys, argv), argv
    assert "is a folder" in refused(capsys, ["--html", str(tmp_path)])
    assert "fifo" in refused(capsys, ["--html", "fifo"]).lower()
    after = sorted((p.name, p.stat().st_size) for p in tmp_path.iterdir() if p.is_file())
    assert after == before and not pathlib.Path("x").exists()


@browser
def test_the_juggles_replay_shows_the_paddle_the_ball_and_the_hits(tmp_path, capsys):
    page, png = tmp_path / "juggle.html", tmp_path / "juggle.png"
    summary = json.loads(run_json(capsys, ["--hits", str(HITS), "--seed", "3", "--json",
                                           "--html", str(page)]))
    pixels, errors, outside, overlay = screenshot(page, png)
    keep(png, "replay_juggle.png")
    assert not errors, f"JavaScript errors: {errors}"
    assert not outside, f"the page fetched from outside the file: {outside[:3]}"
    assert fraction(pixels, not_white, 0, 1) > 0.05, "a blank frame"

    def paddle_blue(r, g, b):  # sdf/paddle.sdf's paddle: diffuse (0.15, 0.35, 0.7)
        return (b > 120) & (b > r + 60) & (b > g + 30)

    def ball_yellow(r, g, b):  # sdf/tennis_ball.sdf: diffuse (0.8, 0.9, 0.2)
        return (r > 150) & (g > 160) & (b < 120)

    def red(r, g, b):
        return (r > 150) & (g < 70) & (b < 70)
    # The scene stands in the right of the page (the overlay at the bottom left): the paddle in
    # the lower right, the desired apex's red line above it, the ball somewhere over it.
    assert fraction(pixels, paddle_blue, 0.5, 1.0, 0.6, 1.0) > 0.05, "no paddle at the lower right"
    assert fraction(pixels, paddle_blue, 0.0, 0.5, 0.0, 1.0) < 0.001
    assert fraction(pixels, red, 0.5, 1.0, 0.1, 0.5) > 0.001, "no desired apex's line"
    assert fraction(pixels, ball_yellow, 0.5, 1.0, 0.0, 0.9) > 0.001, "no ball"
    rows = [line for line in overlay.splitlines() if line.strip()[:1].isdigit()]
    assert len(rows) == len(summary["hits"]), overlay
    assert f"{HITS} consecutive hits of {HITS}" in overlay, overlay


def on_screen(commands_: list[dict], point) -> tuple[float, float]:
    """Where a world point falls on the page (fractions of width and height, from the top left),
    seen by the camera the page sets: Meshcat's perspective camera (FOV_DEG vertical, the
    window ASPECT), its position and target in three.js's y-up frame (x, z, −y)."""
    from diagrams.replay_page import ASPECT, FOV_DEG
    position = next(c["value"] for c in commands_ if c.get("path") == "/Cameras/default/rotated/<object>"
                    and c.get("property") == "position")
    target = next(c["value"] for c in commands_ if c.get("type") == "set_target")
    world = lambda v: np.array([v[0], -v[2], v[1]])  # noqa: E731
    eye, look = world(position), world(target)
    forward = (look - eye) / np.linalg.norm(look - eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    d = np.asarray(point, dtype=float) - eye
    depth, tan_v = d @ forward, np.tan(np.radians(FOV_DEG / 2))
    return 0.5 + (d @ right) / (depth * tan_v * ASPECT) / 2, 0.5 - (d @ up) / (depth * tan_v) / 2


@pytest.mark.parametrize("highest", [0.7, 1.4])
def test_the_camera_frames_the_paddle_and_the_highest_apex_right_of_the_overlay(highest):
    """The paddle's four corners and the ball's highest point (a drop of 0.7 m, or an apex of
    1.4 m above the impact plane) fall inside the page, right of its middle (the overlay holds
    the bottom left), the highest point in the top fifth: the framing is tight. (on_screen checked
    by hand against the browser's screenshot of a 5-hit juggle: the paddle's corners at (714, 580)
    and (772, 711) px, the drop's top at (907, 65) px of 1200 × 800, as computed.)"""
    from pydrake.geometry import Meshcat

    from diagrams.juggle.replay import frame_juggle
    surface, half, z_plane = 1.0, 0.15, 1.033
    t = np.linspace(0.0, 1.0, 50)
    path = np.vstack([0.02 + 0.03 * t, -0.01 + 0.0 * t, z_plane + highest * (1 - t) ** 2])
    meshcat = Meshcat()
    framed = frame_juggle(meshcat, surface_home=surface, half_width=half, z_plane=z_plane,
                          apex_height=0.5, path=path)
    assert framed["highest"] == pytest.approx(z_plane + highest)
    cmds = commands(meshcat.StaticHtml())
    corners = [(sx * half, sy * half, surface) for sx in (-1, 1) for sy in (-1, 1)]
    for corner in corners:
        x, y = on_screen(cmds, corner)
        assert 0.55 < x < 0.98 and 0.5 < y < 1.0, (corner, x, y)
    x, y = on_screen(cmds, (0.02, -0.01, z_plane + highest + 0.033))
    assert 0.55 < x < 0.98 and 0.0 < y < 0.2, (x, y)


def test_a_dropped_ball_is_a_row_of_the_page_not_a_crash(capsys, tmp_path):
    """The secant learner loses the ball within a few hits (docs/juggling.md): the page is
    written, its last row the drop (no apex error, no landing), its result the JSON's."""
    page = tmp_path / "dropped.html"
    summary = json.loads(run_json(capsys, ["--learn", "refined", "--hits", "20", "--json",
                                           "--html", str(page)]))
    assert summary["hits"][-1]["status"] == "dropped" and summary["consecutive_hits"] < 20
    table = overlay_rows(page.read_text())
    assert [r["status"] for r in table["rows"]] == [h["status"] for h in summary["hits"]]
    assert table["rows"][-1]["e_apex"] is None and table["rows"][-1]["landing"] is None
    assert table["result"] == (summary["consecutive_hits"], summary["stop_reason"])
    assert summary["message"] and escape(summary["message"]) in page.read_text()
