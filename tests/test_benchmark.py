"""The benchmark program's output and interface (not its figures: timings are noisy)."""

import json
import math

import pytest

from analysis.benchmark import main
from diagrams.scenario import Scenario

NUMERIC_FIELDS = [
    "throw_wall_s", "bare_plant_wall_s", "ratio", "real_time_factor", "sim_time_s", "steps",
    "throw_us_per_step", "bare_us_per_step", "repeats", "command_ms", "target_ratio",
]


def test_json_run_reports_every_field_consistently(capsys):
    assert main(["--json", "--repeats", "1"]) == 0
    out = capsys.readouterr().out
    r = json.loads(out)  # exactly one JSON object on stdout
    assert isinstance(r, dict)
    for name in NUMERIC_FIELDS:
        assert name in r, name
        assert isinstance(r[name], (int, float)) and not isinstance(r[name], bool), name
        assert math.isfinite(r[name]) and r[name] > 0, (name, r[name])
    assert isinstance(r["drake_version"], str) and r["drake_version"]
    assert r["repeats"] == 1
    assert r["target_ratio"] == 1.25
    assert r["ratio"] == pytest.approx(r["throw_wall_s"] / r["bare_plant_wall_s"], rel=1e-9)
    assert r["real_time_factor"] == pytest.approx(r["sim_time_s"] / r["throw_wall_s"], rel=1e-9)
    time_step = Scenario().simulation.time_step
    assert r["steps"] == pytest.approx(r["sim_time_s"] / time_step, rel=1e-9)
    assert r["throw_us_per_step"] == pytest.approx(r["throw_wall_s"] / r["steps"] * 1e6, rel=1e-9)
    assert r["bare_us_per_step"] == pytest.approx(
        r["bare_plant_wall_s"] / r["steps"] * 1e6, rel=1e-9)
    # The command defaults to the inverse model's, near the memo's 138 ms.
    assert abs(r["command_ms"] - 138.0) < 1.0
    # The supplementary replay baseline, when present, is consistent too.
    if r.get("replay_wall_s") is not None:
        assert math.isfinite(r["replay_wall_s"]) and r["replay_wall_s"] > 0
        assert r["replay_ratio"] == pytest.approx(
            r["throw_wall_s"] / r["replay_wall_s"], rel=1e-9)


@pytest.mark.parametrize("argv", [
    ["--repeats", "0"],
    ["--repeats", "-2"],
    ["--repeats", "two"],
    ["--duration-ms", "-3"],
    ["--duration-ms", "0"],
    ["--duration-ms", "nan"],
    ["--duration-ms", "fast"],
    ["--scenario", "/nonexistent/scenario.yaml"],
    ["--no-such-flag"],
])
def test_bad_input_is_one_line_on_stderr_and_exit_code_2(capsys, argv):
    assert main(argv + ["--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err
    assert "error" in lines[0]


def test_an_invalid_scenario_file_is_exit_code_2(capsys, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("simulation:\n  time_step: -1.0\n")
    assert main(["--scenario", str(bad), "--json"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "time_step" in err[0]


def test_the_replay_follows_the_throw_from_the_logged_servo_torque():
    import numpy as np
    from pydrake.systems.analysis import Simulator

    from analysis.benchmark import BarePlant, servo_torque
    from diagrams.throw import ThrowTask
    task = ThrowTask()
    task.throw(0.147)
    (t, q, _), _ = task.arm_logs()
    breaks, torques = servo_torque(task)
    assert len(breaks) == len(torques) and np.all(np.diff(breaks) > 0)
    replay = BarePlant(task, replay=(breaks, torques))
    context = replay._default_context.Clone()
    simulator = Simulator(replay.diagram, context)
    simulator.Initialize()
    simulator.AdvanceTo(0.150)  # mid-swing, with the ball in the rim
    k = int(np.argmin(np.abs(t - 0.150)))
    assert abs(replay.arm_angle(context) - q[k]) < 2e-3  # rad; an arm held at 225° would be 2 rad off
