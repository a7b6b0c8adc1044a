"""The juggle's replay (``python -m diagrams.juggle --html FILE``): a Meshcat costs the juggle
nothing (the same JSON with and without), the page holds the recording of the whole juggle and
an overlay whose rows are the JSON's, the program's output refusals hold for --html, and in
headless Chromium (tests/test_replay.py's manner, skipped without it) the page shows the paddle.
"""

from __future__ import annotations

import base64
import json
import os
import pathlib
import re
import shutil
from html.parser import HTMLParser

import msgpack
import numpy as np
import pytest

import diagrams.juggle_task
from diagrams.juggle import main
from diagrams.juggle_scenario import DEFAULT_JUGGLE_SCENARIO
from diagrams.scenario import scenario_path
from tests.test_replay import browser, fraction, keep, not_white, screenshot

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
    monkeypatch.setattr(diagrams.juggle_task.JuggleTask, "begin", refuse)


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
