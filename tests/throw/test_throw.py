"""The whole diagram: real throws, the graphviz export and the program's interface."""

import json
import math
import shutil

import numpy as np
import pytest
from pydrake.common import RandomDistribution, RandomGenerator
from pydrake.systems.analysis import Simulator
from pydrake.systems.primitives import RandomSource

from diagrams.logs import AttemptLog
from diagrams.throw.program import main
from diagrams.throw.scenario import default_scenario, load_scenario
from diagrams.throw.task import ThrowTask
from tests.helpers import scenario_from_yaml


def test_inverse_model_command_is_near_the_memos_138_ms(task):
    assert abs(task.c0 - 0.138) < 1e-3


def test_a_real_throw_hits_and_the_release_emerges_between_120_and_150_degrees(first_throw):
    r = first_throw
    assert r.status == "hit"
    assert 120.0 <= math.degrees(r.release_angle) <= 150.0
    # Released during the swing's second half (after mid-swing at c/2, before the end).
    assert r.command / 2 * 0.8 < r.release_time < r.command
    # The tip moves at L·θ̇ ≈ 7 m/s near mid-swing; the ball leaves at a similar speed.
    assert 5.0 < r.release_speed < 10.0
    assert r.flight_time is not None and 0.5 < r.flight_time < 2.0
    assert np.isfinite(r.hit_height) and r.error == pytest.approx(r.hit_height + 0.9)


def test_camera_noise_is_the_only_difference_between_measured_and_true_height(task, first_throw):
    # The reading is the truth plus σ·n, n the unit Gaussian that a RandomSource seeded
    # with the throw's seed (3) holds after its periodic update at t = 0: drawn here by a
    # source of its own, simulated past t = 0.
    source = RandomSource(RandomDistribution.kGaussian, 1, 1e3)
    context = source.CreateDefaultContext()
    source.SetRandomContext(context, RandomGenerator(3))
    Simulator(source, context).AdvanceTo(1.0)
    (n,) = source.get_output_port(0).Eval(context)
    sigma = task.scenario.truth.camera_noise_sigma
    assert sigma == 0.01 and n != 0.0
    assert first_throw.hit_height - first_throw.hit_height_true == pytest.approx(sigma * n,
                                                                                abs=1e-12)


def test_the_same_seed_gives_identical_results_and_another_seed_other_noise(task, first_throw):
    again = task.throw(first_throw.command, seed=3)
    assert again.to_json() == first_throw.to_json()
    other = task.throw(first_throw.command, seed=4)
    assert other.hit_height_true == first_throw.hit_height_true
    assert other.hit_height != first_throw.hit_height


def test_a_shorter_throw_goes_faster_and_hits_higher(task):
    fast, slow = task.throw(0.140), task.throw(0.160)
    assert fast.release_speed > slow.release_speed
    assert fast.hit_height_true > slow.hit_height_true


def test_a_slow_throw_that_falls_short_is_an_outcome_not_a_crash(task):
    r = task.throw(0.400)
    assert r.status == "missed_plate"
    assert r.hit_height is None and r.error is None and r.p is None


def test_an_arm_too_weak_to_follow_its_trajectory_is_an_arm_failure():
    scenario = scenario_from_yaml("truth: {torque_limit: 1.0}")  # the quintic needs ≈ 19 N·m
    r = ThrowTask(scenario).throw(0.150)
    assert r.status == "arm_failure"
    assert r.p is None and "trajectory" in r.message


def test_velocity_logs_record_the_desired_and_actual_arm_motion(task, first_throw):
    _, context = task.simulate(first_throw.command, seed=3)
    (t, q, v), (td, qd, vd) = task.arm_logs(context)
    assert len(t) > 100 and len(td) == len(t)
    # Peak desired speed is (15/8)·π/c (hand formula for the quintic).
    assert np.max(np.abs(vd)) == pytest.approx(15 / 8 * math.pi / first_throw.command, rel=1e-2)
    assert np.max(np.abs(v)) > 0.8 * np.max(np.abs(vd))


def test_graphviz_names_the_systems(tmp_path, capsys):
    dot = tmp_path / "throw.dot"
    assert main(["--graphviz", str(dot), "--duration-ms", "150", "--json"]) == 0
    text = dot.read_text()
    for name in ["ball_throwing_robot", "trajectory", "controller", "plant", "drag",
                 "plate_monitor", "release_detector", "camera_noise", "scene_graph"]:
        assert name in text, name
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "hit"
    if shutil.which("dot"):  # CI installs graphviz; the SVG is written beside the .dot
        assert "plate_monitor" in dot.with_suffix(".svg").read_text()


def test_json_output_has_the_documented_fields(capsys):
    assert main(["--json", "--seed", "7"]) == 0
    out = json.loads(capsys.readouterr().out)
    for field in ["command_ms", "hit_height_m", "target_height_m", "error_m",
                  "release_angle_deg", "release_speed_mps", "status", "seed"]:
        assert field in out, field
    assert out["seed"] == 7
    assert out["command_ms"] == pytest.approx(137.94, abs=0.05)
    assert out["error_m"] == pytest.approx(out["hit_height_m"] - out["target_height_m"])


def _bad(capsys, argv):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err
    return err


@pytest.mark.parametrize("value", ["-3", "0", "abc", "nan", "inf"])
def test_a_bad_duration_is_one_line_and_exit_2(capsys, value):
    assert "duration" in _bad(capsys, ["--duration-ms", value])


def test_an_unreadable_or_invalid_scenario_is_one_line_and_exit_2(capsys, tmp_path):
    assert "not found" in _bad(capsys, ["--scenario", str(tmp_path / "missing.yaml")])
    bad = tmp_path / "bad.yaml"
    bad.write_text("truth:\n  bogus_field: 1\n")
    assert "bogus_field" in _bad(capsys, ["--scenario", str(bad)])
    bad.write_text("truth: [\n")
    assert "invalid scenario" in _bad(capsys, ["--scenario", str(bad)])
    bad.write_text("truth:\n  ball_mass: -0.02\n")
    assert "ball_mass" in _bad(capsys, ["--scenario", str(bad)])


def test_a_physically_impossible_inertia_is_one_line_and_exit_2(capsys, tmp_path):
    light = tmp_path / "light.yaml"
    light.write_text("truth:\n  link_inertia: 0.001\n")
    assert "link_inertia" in _bad(capsys, ["--scenario", str(light)])


def test_an_unreachable_target_is_one_line_and_exit_2(capsys, tmp_path):
    high = tmp_path / "high.yaml"
    # A 100° release throws 10° upward: it cannot rise above ≈ 1.2 m at the plate.
    high.write_text("model:\n  release_angle_deg: 100.0\ntarget:\n  height: 3.0\n")
    assert "out of reach" in _bad(capsys, ["--scenario", str(high)])
    assert "out of reach" in _bad(capsys, ["--scenario", str(high), "--learn", "fixed"])


def test_the_example_scenario_file_changes_only_what_it_says():
    example, default = load_scenario("example"), default_scenario()
    assert example.name == "example" and example.truth.camera_noise_sigma == 0.0
    example.name, example.truth.camera_noise_sigma = default.name, default.truth.camera_noise_sigma
    assert example == default


def test_html_replay_is_a_standalone_file(tmp_path, capsys):
    html = tmp_path / "replay" / "throw.html"
    assert main(["--html", str(html), "--duration-ms", "150", "--json"]) == 0
    text = html.read_text()
    assert len(text) > 100_000 and "meshcat" in text.lower()
    assert json.loads(capsys.readouterr().out)["status"] == "hit"


def test_throw_log_appends_each_throw_as_it_lands(tmp_path):
    path = tmp_path / "logs" / "throws.jsonl"
    with AttemptLog(path) as log:
        logged = ThrowTask(log=log)
        logged.throw(0.150, seed=1)
        assert len(path.read_text().splitlines()) == 1  # flushed as it landed
        logged.throw(0.400)
    lines = [json.loads(line) for line in path.read_text().splitlines()]
    assert [line["status"] for line in lines] == ["hit", "missed_plate"]
    assert lines[0]["scenario"] == "paper" and lines[0]["seed"] == 1


@pytest.mark.parametrize("value", ["-1", "x", str(2**32)])
def test_a_bad_seed_is_one_line_and_exit_2(capsys, value):
    assert "seed" in _bad(capsys, ["--seed", value])


class _FailingSimulator:
    """Stands in for Drake's Simulator on the throw's own diagrams (the throw's, its sensor
    loop's and the flight's): AdvanceTo raises the given error (any other system, e.g. the
    camera's noise sampler, gets a real Simulator)."""

    def __init__(self, task, error):
        self.task, self.error = task, error

    def __call__(self, system, context):
        if system is self.task.diagram or system.get_name() in ("ball_throwing_robot",
                                                                "ball_flight"):
            self.context = context
            return self
        return Simulator(system, context)

    def Initialize(self):
        pass

    def set_monitor(self, monitor):
        pass

    def get_context(self):
        return self.context

    def AdvanceTo(self, t):
        raise self.error


@pytest.mark.parametrize("path", ["fast", "reference"])
def test_only_a_solver_failure_is_an_arm_failure_and_a_bug_propagates(monkeypatch, path):
    import diagrams.throw.paths as paths_module
    import diagrams.throw.sensor_loop as loop_module
    task = ThrowTask(scenario_from_yaml(f"simulation:\n  path: {path}\n"))
    task.throw(0.150)  # the fast path's settle, computed once, with the real Simulator

    def fail_with(error):
        for module in (paths_module, loop_module):
            monkeypatch.setattr(module, "Simulator", _FailingSimulator(task, error))

    fail_with(RuntimeError("SapSolver failed to converge"))
    r = task.throw(0.150)
    assert r.status == "arm_failure" and "SapSolver" in r.message and r.p is None
    fail_with(RuntimeError("a bug"))
    with pytest.raises(RuntimeError, match="a bug"):
        task.throw(0.150)


@pytest.mark.parametrize("c", [0.0099, 5.01, -1.0, float("nan"), float("inf"), 1e308])
def test_a_command_outside_the_robots_range_is_an_outcome_not_simulated(task, c):
    r, context = task.simulate(c)
    assert r.status == "out_of_range" and context is None and r.p is None
    assert "10 ms to 5000 ms" in r.message
    json.dumps(r.to_json(), allow_nan=False)  # strict JSON, whatever c was


def test_the_replays_ball_path_is_the_balls_centre():
    # The path (from the ball logger, read by the plant's state names) starts where the plant
    # places the ball's body at t = 0 (its seat), and ends within one logger period (1 ms at
    # under 10 m/s: < 1 cm) of where the plant has the ball at the throw's end, on the plate.
    from pydrake.geometry import Meshcat

    from diagrams.throw.plant import set_initial_state
    # The reference path: its one diagram holds the ball to the plate (the fast path's
    # joined path is tests/throw/test_paths.py's).
    task = ThrowTask(scenario_from_yaml("simulation:\n  path: reference\n"), meshcat=Meshcat())
    result, context = task.simulate(0.150, seed=2)
    path = task.last_ball_path
    robot = task.parts.robot
    start = robot.plant.CreateDefaultContext()
    set_initial_state(robot, start, task.scenario)
    assert path.shape[0] == 3 and path.shape[1] > 100
    assert np.array_equal(path[:, 0],
                          robot.plant.EvalBodyPoseInWorld(start, robot.ball_body).translation())
    end = robot.plant.EvalBodyPoseInWorld(robot.plant.GetMyContextFromRoot(context),
                                          robot.ball_body).translation()
    assert result.status == "hit" and abs(end[0] - 5.73) < 0.01
    assert np.linalg.norm(path[:, -1] - end) < 0.01
