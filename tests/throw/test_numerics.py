"""analysis/numerics.py, run once through main() in --quick mode: the figure, its JSON
(recomputed from the throws log) and the proof the fast path's default rests on."""

import os

os.environ["MPLBACKEND"] = "Agg"  # before anything imports matplotlib

import contextlib
import io
import json

import numpy as np
import pytest
from matplotlib.image import imread

from analysis import numerics
from diagrams.logs import attempt_log_lines


def _strict_json(text: str):
    def refuse(name):
        raise AssertionError(f"{name} in the JSON")
    return json.loads(text, parse_constant=refuse)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("numerics")
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        assert numerics.main(["--quick", "--out", str(out)]) == 0
    data = _strict_json((out / "numerics.json").read_text(encoding="utf-8"))
    lines = [json.loads(line) for line in
             attempt_log_lines(out / "numerics.throws.jsonl.xz")]
    return out, data, lines, stdout.getvalue()


def _entries(data):
    return [data["reference"]] + data["variants"]


def test_it_writes_a_png_that_is_not_blank_and_a_strict_json(run):
    out, data, _, printed = run
    image = imread(out / "numerics.png")
    assert image.ndim == 3 and image.shape[0] > 300 and image.shape[1] > 600
    assert np.ptp(image[..., :3]) > 0.5 and image[..., :3].std() > 0.02
    assert data["quick"] is True and data["time_step_s"] == pytest.approx(50e-6)
    assert data["command_ms"] == [138.0, 150.0]
    assert "warm-up" in data["timing"] and "perf_counter" in data["timing"]
    labels = [v["label"] for v in data["variants"]]
    assert sorted(labels) == ["fast 100 µs lagged", "fast 50 µs lagged"]
    assert data["reference"]["label"] == "reference 50 µs lagged"
    assert sorted(data["best_first"]) == sorted(labels)
    # One printed line per variant, best first, after the header.
    rows = printed.strip().splitlines()[3:]
    assert [r.split("   ")[0].strip() for r in rows] == data["best_first"]


def test_the_deltas_are_the_logged_throws_differences(run):
    _, data, lines, _ = run
    commands = data["command_ms"]
    by_name = {}
    for line in lines:
        by_name.setdefault(line["scenario"], []).append(line)
    assert len(lines) == len(_entries(data)) * (1 + len(commands))  # a warm-up each
    logged = {}
    for e in _entries(data):
        warmup, *timed = by_name[e["scenario_name"]]
        assert warmup["command_ms"] == pytest.approx(data["warmup_command_ms"])
        assert [t["command_ms"] for t in timed] == pytest.approx(commands)
        assert all(t["hit_height_m"] == t["hit_height_true_m"] for t in timed)  # noise off
        assert [t["status"] for t in timed] == e["status"]
        # The warm-up is the same throw as the timed one at its command, to the bit.
        assert warmup["hit_height_true_m"] == timed[0]["hit_height_true_m"]
        logged[e["label"]] = timed
    ref = logged[data["reference"]["label"]]
    for e in _entries(data):
        mine = logged[e["label"]]
        assert e["hit_height_m"] == [t["hit_height_true_m"] for t in mine]
        for d, t, r in zip(e["delta_hit_mm"], mine, ref):
            assert d == pytest.approx((t["hit_height_true_m"] - r["hit_height_true_m"]) * 1e3,
                                      rel=1e-12, abs=1e-12)
        for d, t, r in zip(e["delta_release_angle_deg"], mine, ref):
            assert d == pytest.approx(t["release_angle_deg"] - r["release_angle_deg"],
                                      rel=1e-9, abs=1e-9)
        assert e["max_abs_delta_hit_mm"] == max(abs(d) for d in e["delta_hit_mm"])
    assert data["reference"]["delta_hit_mm"] == [0.0] * len(commands)


def test_the_speedups_are_the_ratios_of_the_mean_walls(run):
    _, data, _, _ = run
    ref = data["reference"]
    for e in _entries(data):
        assert len(e["wall_s"]) == len(data["command_ms"])
        assert all(w > 0 for w in e["wall_s"])
        assert e["mean_wall_s"] == pytest.approx(np.mean(e["wall_s"]), rel=1e-12)
    for v in data["variants"]:
        assert v["speedup"] == pytest.approx(ref["mean_wall_s"] / v["mean_wall_s"], rel=1e-12)


def test_the_default_50_us_lagged_fast_path_is_within_half_a_cm_of_the_reference(run):
    _, data, _, _ = run
    (default,) = [v for v in data["variants"] if v["label"] == "fast 50 µs lagged"]
    assert default["status"] == data["reference"]["status"] == ["hit"] * len(data["command_ms"])
    assert all(abs(d) < 5.0 for d in default["delta_hit_mm"]), default["delta_hit_mm"]
    assert default["within_goal"] and default["max_abs_delta_hit_mm"] < data["goal_mm"]
    # Until the hand-off it is the reference's own simulation: the same release.
    assert default["delta_release_angle_deg"] == [0.0] * len(data["command_ms"])


@pytest.mark.parametrize("argv", [["--scenario", "/nonexistent.yaml"], ["--seed", "x"],
                                  ["--seed", "-1"], ["--bogus"]])
def test_bad_input_is_exit_code_2_and_one_line_on_stderr(capsys, tmp_path, argv):
    assert numerics.main(argv + ["--quick", "--out", str(tmp_path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{numerics.PROG}: error: "), captured.err
    assert "Traceback" not in captured.err
    assert not list(tmp_path.iterdir())

