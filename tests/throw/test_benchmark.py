"""The benchmark program's output and interface (not its figures: timings are noisy)."""

import dataclasses
import json
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from analysis.benchmark import PROG, BarePlant, main, servo_torque
from diagrams.throw.scenario import default_scenario
from diagrams.throw.task import ThrowTask, model_of

NUMERIC_FIELDS = [
    "reference_wall_s", "throw_wall_s", "speedup", "swing_plant_wall_s", "floor_ratio",
    "replay_wall_s", "replay_ratio", "real_time_factor", "sim_time_s", "steps",
    "reference_us_per_step", "replay_us_per_step", "repeats", "command_ms", "target_speedup",
    "target_floor_ratio",
]


def _strict_json(text: str):
    def refuse(name):
        raise AssertionError(f"{name} in the JSON")
    return json.loads(text, parse_constant=refuse)


@pytest.fixture(scope="module")
def task():
    return ThrowTask()


@pytest.fixture(scope="module")
def throw_147(task):
    """One default-path throw at c = 147 ms: (ThrowResult, its Context at the hand-off), which
    the swing plant's and the replay's tests both read (and neither changes)."""
    return task.simulate(0.147)


def test_json_run_reports_every_field_consistently(capsys):
    # The batch: 2 throws (the least that spreads over 2 workers), each run twice, serially
    # and on the pool, and compared by the program.
    assert main(["--json", "--repeats", "1", "--batch", "2", "--workers", "2"]) == 0
    out = capsys.readouterr().out
    r = _strict_json(out)  # exactly one strict JSON object on stdout
    assert isinstance(r, dict)
    for name in NUMERIC_FIELDS:
        assert name in r, name
        assert isinstance(r[name], (int, float)) and not isinstance(r[name], bool), name
        assert math.isfinite(r[name]) and r[name] > 0, (name, r[name])
    assert isinstance(r["drake_version"], str) and r["drake_version"]
    assert r["repeats"] == 1 and r["path"] == "fast"
    assert r["target_speedup"] == 5.0 and r["target_floor_ratio"] == 1.25
    assert r["m2_ratio"] == pytest.approx(r["m2_throw_wall_s"] / r["throw_wall_s"], rel=1e-9)
    assert r["target_m2_ratio"] == 1.3
    # Where the time went: the fast path's phases and the rest (scoring), each a wall time.
    phases = r["phases_wall_s"]
    assert list(phases) == ["start", "swing", "handoff", "flight", "record", "scoring"]
    assert all(math.isfinite(v) and v >= 0 for v in phases.values()), phases
    # One repeat: the phases are that throw's, and they add up to its wall.
    assert sum(phases.values()) == pytest.approx(r["throw_wall_s"], rel=1e-9)
    assert phases["swing"] > 0 and phases["flight"] > 0
    assert r["swing_floor_ratio"] == pytest.approx(phases["swing"] / r["swing_plant_wall_s"],
                                                   rel=1e-9)
    assert list(r["m2_phases_wall_s"]) == ["start", "yaw", "swing", "handoff", "flight", "record",
                                           "scoring"]
    assert sum(r["m2_phases_wall_s"].values()) == pytest.approx(r["m2_throw_wall_s"], rel=1e-9)
    assert r["throw_status"] == r["reference_status"] == "hit"
    # The default path hits where the reference does (tests/throw/test_fast_path.py: < 5 mm).
    assert abs(r["hit_difference_m"]) < 0.005
    assert r["speedup"] == pytest.approx(r["reference_wall_s"] / r["throw_wall_s"], rel=1e-9)
    assert r["floor_ratio"] == pytest.approx(r["throw_wall_s"] / r["swing_plant_wall_s"], rel=1e-9)
    assert r["replay_ratio"] == pytest.approx(r["reference_wall_s"] / r["replay_wall_s"], rel=1e-9)
    assert r["real_time_factor"] == pytest.approx(r["sim_time_s"] / r["throw_wall_s"], rel=1e-9)
    scenario = default_scenario()
    time_step = scenario.simulation.time_step
    assert r["time_step_s"] == time_step
    assert r["steps"] == pytest.approx(r["sim_time_s"] / time_step, rel=1e-9)
    assert r["reference_us_per_step"] == pytest.approx(
        r["reference_wall_s"] / r["steps"] * 1e6, rel=1e-9)
    assert r["replay_us_per_step"] == pytest.approx(r["replay_wall_s"] / r["steps"] * 1e6, rel=1e-9)
    # The swing the floor is timed over: from the settle to the fast path's hand-off, which
    # comes after the swing's end (c after the settle).
    start, handoff = r["swing_s"]
    assert start == scenario.simulation.settle_time
    assert handoff > start + r["command_ms"] * 1e-3
    # The command defaults to the inverse model's c_0 = Ŝ⁻¹(p_d), near the memo's 138 ms.
    c0 = model_of(scenario).S_hat_inv(scenario.target.height)[0]
    assert r["command_ms"] == pytest.approx(c0 * 1e3, rel=1e-12)
    assert abs(r["command_ms"] - 138.0) < 1.0
    # The replayed ball flies toward the plate, as the throw's did.
    assert r["replay_ball_x_m"] > 1.0
    # The sampled flight model's throw (the robot before), against the same floor: its phases
    # are the fast path's, its flight takes far more steps (the 1 kHz events), and it hits
    # ≈ 0.7 mm below the continuous default (tests/throw/test_continuous_flight.py).
    assert r["flight_model"] == "continuous" and r["flight_model_other"] == "sampled"
    assert r["floor_ratio_other"] == pytest.approx(
        r["throw_other_wall_s"] / r["swing_plant_wall_s"], rel=1e-9)
    sampled = r["phases_wall_s_other"]
    assert list(sampled) == list(phases)
    assert sum(sampled.values()) == pytest.approx(r["throw_other_wall_s"], rel=1e-9)
    assert r["flight_steps"] < 400 < 1000 < r["flight_steps_other"]
    assert -1e-3 < r["hit_difference_other_m"] < 0
    # The batch: 2 throws on 2 workers, the same results as serially (the program checks).
    assert r["batch_throws"] == 2 and r["batch_workers"] == 2
    assert r["target_batch_speedup"] == 1.7
    assert r["batch_speedup"] == pytest.approx(
        r["batch_serial_wall_s"] / r["batch_parallel_wall_s"], rel=1e-9)


def test_the_swing_plant_starts_from_the_settled_throw_and_follows_it(task, throw_147):
    """The floor does the fast throw's own contact work: same start, same arm path."""
    result, context = throw_147
    reference = ThrowTask(dataclasses.replace(
        task.scenario, simulation=dataclasses.replace(task.scenario.simulation, path="reference")))
    _, ref_context = reference.simulate(0.147)
    plant = BarePlant(reference, replay=servo_torque(reference, ref_context))
    start = plant.start_from(task, task.settled_context())
    assert start.get_time() == task.scenario.simulation.settle_time
    end = plant.run(context.get_time(), start)
    (t, q, _), _ = task.arm_logs(context)
    assert abs(plant.arm_angle(end) - q[-1]) < 2e-3


@pytest.mark.parametrize("argv", [
    ["--repeats", "0"],
    ["--repeats", "-2"],
    ["--repeats", "two"],
    ["--duration-ms", "-3"],
    ["--duration-ms", "0"],
    ["--duration-ms", "nan"],
    ["--duration-ms", "fast"],
    ["--duration-ms", "9.9"],  # below the robot's command range (10 ms to 5 s)
    ["--duration-ms", "5000.1"],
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
    assert lines[0].startswith(f"{PROG}: error: ")


def test_an_invalid_scenario_file_is_exit_code_2(capsys, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("simulation:\n  time_step: -1.0\n")
    assert main(["--scenario", str(bad), "--json"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "time_step" in err[0]


def test_the_bare_plant_starts_where_every_throw_starts(task):
    """The same plant state, masses and inertias as the throw's prepared Context."""
    bare = BarePlant(task)
    mine = bare.plant.GetMyContextFromRoot(bare.default_context())
    robot = task.parts.robot
    theirs = robot.plant.GetMyContextFromRoot(task.default_context())
    assert bare.plant.time_step() == robot.plant.time_step()
    np.testing.assert_array_equal(bare.plant.GetPositionsAndVelocities(mine),
                                  robot.plant.GetPositionsAndVelocities(theirs))
    for body in ("link_body", "ball_body"):
        a = getattr(bare.robot, body).CalcSpatialInertiaInBodyFrame(mine)
        b = getattr(robot, body).CalcSpatialInertiaInBodyFrame(theirs)
        assert a.get_mass() == b.get_mass(), body
        np.testing.assert_array_equal(a.CopyToFullMatrix6(), b.CopyToFullMatrix6())
    # Held still: after a while at the hold torque the arm has not moved.
    end = bare.run(0.2)
    assert abs(bare.arm_angle(end) - robot.shoulder.get_angle(theirs)) < 1e-3


def test_the_replay_follows_the_throw_from_the_logged_servo_torque(task, throw_147):
    result, context = throw_147
    assert result.status == "hit"
    (t, q, _), _ = task.arm_logs(context)
    breaks, torques = servo_torque(task, context)
    assert len(breaks) == len(torques) and np.all(np.diff(breaks) > 0)
    replay = BarePlant(task, replay=(breaks, torques))
    replay_context = replay.default_context()
    simulator = Simulator(replay.diagram, replay_context)
    simulator.Initialize()
    simulator.AdvanceTo(0.150)  # mid-swing, with the ball in the rim
    k = int(np.argmin(np.abs(t - 0.150)))
    # rad; an arm held at 225° would be 2 rad off
    assert abs(replay.arm_angle(replay_context) - q[k]) < 2e-3
