"""The m = 2 task on the robot: (c, ψ) → (hit height, lateral). The yaw joint at ψ = 0 throws
as the m = 1 arm does; the encoder's offset, the cross-wind and the lateral camera each do
what they should; the fast path agrees with the reference."""

import math

import pytest

from diagrams.throw.noise import lateral_seed
from diagrams.throw.scenario import load_scenario
from diagrams.throw.task import ThrowTask

M2 = "target: {commands: 2, lateral: 0.3}\n"


def task(text="", path="fast"):
    return ThrowTask(load_scenario(data=f"simulation: {{path: {path}}}\n" + text))


@pytest.mark.parametrize("path, tolerance", [("reference", 1e-9), ("fast", 1e-6)])
def test_the_yaw_joint_at_zero_throws_as_the_m1_arm(path, tolerance):
    # The same swing start: m = 1 settles 0.5 s; m = 2 settles 0, moves its yaw 0.3 s, holds
    # it 0.2 s. The reference path agrees to ~1e-14 m; the fast path to ~5e-8 m (measured
    # 4.8e-8 m on the continuous flight, as on the sampled one), its release to ~1e-8 rad (the
    # m = 1 task's cached settle restarts its Simulator at 0.5 s, the m = 2 one's at 0). The m = 2
    # fast path's yaw phase at the plant's own step here (its 1 ms default moves this hit by
    # 1.3 µm: tests/throw/test_yaw_arm.py bounds that phase against the reference).
    m1 = ThrowTask(load_scenario(data=f"simulation: {{path: {path}, settle_time: 0.5}}"))
    m2 = ThrowTask(load_scenario(data=f"simulation: {{path: {path}, settle_time: 0.0, "
                                      f"yaw_time_step: 5.0e-5}}\n" + M2
                                 + "servo: {yaw_move_time: 0.3, yaw_hold_time: 0.2}"))
    assert m2.swing_start == m1.swing_start == 0.5
    r1, r2 = m1.throw(0.138), m2.throw([0.138, 0.0])
    assert r1.status == r2.status == "hit"
    assert abs(r2.hit_height_true - r1.hit_height_true) < tolerance
    assert abs(r2.hit_lateral_true) < 1e-12
    assert r2.release_angle == pytest.approx(r1.release_angle, abs=1e-13 if path == "reference"
                                             else 1e-7)


def test_m2_result_and_json(m2_task, first_throw):
    t = m2_task
    assert list(t.p_d) == [-0.9, 0.3] and t.m == 2
    assert t.sigma == 0.01  # the default camera noise, which the draws below are scaled by
    r = t.throw([0.138, 0.05], seed=3)
    assert r.status == "hit"
    assert r.commands.tolist() == [0.138, 0.05]
    assert r.p.tolist() == [r.hit_height, r.hit_lateral]
    j = r.to_json()
    assert j["azimuth_deg"] == pytest.approx(math.degrees(0.05))
    assert j["target_lateral_m"] == 0.3 and j["hit_lateral_m"] == r.hit_lateral
    assert j["lateral_error_m"] == pytest.approx(r.hit_lateral - 0.3)
    # The yawed plane: y ≈ (X_p − r) tan ψ, the model's X_p tan ψ less the ball's radius.
    assert r.hit_lateral_true == pytest.approx(5.73 * math.tan(0.05), abs=1e-3)
    # Each reading has its own noise: the two unit Gaussians differ.
    n_z = (r.hit_height - r.hit_height_true) / 0.01
    n_y = (r.hit_lateral - r.hit_lateral_true) / 0.01
    assert abs(n_z - n_y) > 1e-3 and lateral_seed(3) != 3
    m1 = first_throw.to_json()  # the default m = 1 task's throw at c0 (conftest's, shared)
    assert first_throw.status == "hit" and first_throw.azimuth is None
    assert "hit_lateral_m" not in m1 and "azimuth_deg" not in m1


def test_the_encoder_offset_and_the_wind_move_the_hit_sideways(m2_task):
    base = m2_task.throw([0.138, 0.0])
    offset = task(M2 + "truth: {yaw_encoder_offset: 0.02}").throw([0.138, 0.0])
    # The arm stands at δ = 0.02 rad: the ball lands ≈ 5.73 tan δ to the side, and lower.
    assert offset.hit_lateral_true == pytest.approx(5.73 * math.tan(0.02), abs=1e-3)
    assert offset.hit_height_true < base.hit_height_true
    windy = task(M2 + "truth: {wind_y: 3.0}").throw([0.138, 0.0])
    assert windy.hit_lateral_true > 0.01  # blown toward +y
    calm = task(M2 + "truth: {wind_y: -3.0}").throw([0.138, 0.0])
    assert calm.hit_lateral_true == pytest.approx(-windy.hit_lateral_true, rel=1e-3)


def test_fast_path_agrees_with_the_reference_in_two_dimensions(m2_task):
    assert m2_task.scenario.simulation.path == "fast"
    fast = m2_task.throw([0.14, 0.08], seed=1)
    ref = task(M2, "reference").throw([0.14, 0.08], seed=1)
    assert abs(fast.hit_height_true - ref.hit_height_true) < 1e-3
    assert abs(fast.hit_lateral_true - ref.hit_lateral_true) < 1e-4
    assert fast.hit_lateral - fast.hit_lateral_true == pytest.approx(
        ref.hit_lateral - ref.hit_lateral_true, abs=1e-15)  # the same lateral noise


def test_m2_refuses_a_wild_azimuth_and_a_one_command_throw(m2_task):
    t = m2_task
    r = t.throw([0.138, 1.5])
    assert r.status == "out_of_range" and "yaws" in r.message
    with pytest.raises(ValueError):
        t.throw(0.138)


def test_the_program_on_the_m2_task(capsys):
    import json

    from diagrams.throw.program import main
    assert main(["--target-lateral-m", "0.3", "--duration-ms", "140", "--azimuth-deg", "3",
                 "--json"]) == 0
    j = json.loads(capsys.readouterr().out)
    assert j["command_ms"] == pytest.approx(140.0) and j["azimuth_deg"] == pytest.approx(3.0)
    assert j["target_lateral_m"] == 0.3 and j["status"] == "hit"
    assert j["hit_lateral_m"] == pytest.approx(5.73 * math.tan(math.radians(3)), abs=0.03)
    assert main(["--target-lateral-m", "0.3", "--learn", "refined", "--throws", "4",
                 "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["target_lateral_m"] == 0.3 and len(s["throws"]) == 4
    first = s["throws"][0]
    assert len(first["c"]) == 2 and len(first["e"]) == 2
    assert first["e"] == pytest.approx([first["error_m"], first["lateral_error_m"]])
    # The refined learner's secant (from m + 1 = 3 attempts) cuts the height error
    assert abs(s["throws"][-1]["error_m"]) < abs(first["error_m"])
    assert main(["--azimuth-deg", "3"]) == 2  # m = 1: no azimuth
    assert "needs the m = 2 task" in capsys.readouterr().err
