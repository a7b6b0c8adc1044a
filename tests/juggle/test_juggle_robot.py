"""The juggling robot: its models, scenario, camera and monitor alone, and the bounce.

The restitution is an outcome of the ball's point contact (its Hunt–Crossley dissipation), not a
parameter of a bounce law: measured here from drops, against the issue's prototype facts.
"""

import subprocess
import sys
import time

import numpy as np
import pytest
from pydrake.common.containers import namedview
from pydrake.geometry import AddContactMaterial, Box, ProximityProperties, RoleAssign
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlantConfig
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder

from diagrams.juggle.diagram import (
    build_juggle_diagram,
    make_juggle_simulator,
    set_juggle_initial_state,
    simulator_config,
)
from diagrams.juggle.scenario import JUGGLE_RANGES, default_juggle_scenario, load_juggle_scenario
from diagrams.juggle.task import JuggleTask
from diagrams.scenario_files import ScenarioError
from sdf import make_parser
from systems.juggle.ball_camera import BallCamera
from systems.juggle.hit_monitor import HitMonitor, HitState, Juggle

G = 9.81
# A free body's state names, as body_state_view gives them for the ball.
BALL_STATE = namedview("BallState", ["qw", "qx", "qy", "qz", "x", "y", "z", "wx", "wy", "wz",
                                     "vx", "vy", "vz"])


def test_the_models_parse_strictly_with_the_issues_numbers():
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), builder)
    parser = make_parser(plant)
    (paddle,) = parser.AddModelsFromUrl("package://throwing/paddle.sdf")
    (ball,) = parser.AddModelsFromUrl("package://throwing/tennis_ball.sdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", paddle))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    assert plant.GetBodyByName("ball", ball).default_mass() == pytest.approx(0.057)
    moving = sum(plant.GetBodyByName(n, paddle).default_mass() for n in ("carriage", "gimbal", "paddle"))
    assert moving == pytest.approx(3.0)
    assert [plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices()] == [
        "stroke", "tilt_x", "tilt_y"]
    assert plant.GetFrameByName("paddle_surface").CalcPoseInWorld(context).translation() == \
        pytest.approx([0, 0, 1.0])


def test_the_default_scenario_loads_and_every_range_is_enforced():
    s = load_juggle_scenario()
    assert s.name == "juggle" and s.truth.ball_mass == 0.057
    # The model's errors are of a real robot's size: a restitution below 1, offsets of 1-2°.
    assert 0.5 < s.model.restitution < 1.0
    assert 1.0 <= abs(np.degrees(s.truth.tilt_encoder_offset_x)) <= 2.0
    assert 0.5 <= abs(np.degrees(s.truth.tilt_encoder_offset_y)) <= 2.0
    for name, (low, high, _) in JUGGLE_RANGES.items():
        section, field = name.split(".")
        for bad in (low - 1.0 - abs(low), high + 1.0 + abs(high)):
            with pytest.raises(ScenarioError, match=name):
                load_juggle_scenario(data=f"{section}:\n  {field}: {bad!r}\n")
    with pytest.raises(ScenarioError, match="integration_scheme"):
        load_juggle_scenario(data="simulation: {integration_scheme: euler_forward}")
    with pytest.raises(ScenarioError, match="duplicate"):
        load_juggle_scenario(data="model: {restitution: 0.7}\nmodel: {restitution: 0.8}")
    with pytest.raises(ScenarioError):
        load_juggle_scenario(data="model: {restitutio: 0.7}")


def _drop_on_a_rigid_plate(height: float, dissipation: float) -> float:
    """The tennis ball dropped on a welded, near-rigid plate (the issue's prototype): v_out/v_in."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(
        time_step=0.0, contact_model="point", stiction_tolerance=1e-2), builder)
    (ball,) = make_parser(plant).AddModelsFromUrl("package://throwing/tennis_ball.sdf")
    props = ProximityProperties()
    AddContactMaterial(dissipation=0.0, point_stiffness=1e9, friction=CoulombFriction(0.6, 0.6),
                       properties=props)
    plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform([0, 0, -0.01]),
                                    Box(0.3, 0.3, 0.02), "plate", props)
    body = plant.GetBodyByName("ball", ball)
    plant.Finalize()
    diagram = builder.Build()
    inspector = scene_graph.model_inspector()
    (gid,) = plant.GetCollisionGeometriesForBody(body)
    p = ProximityProperties(inspector.GetProximityProperties(gid))
    p.UpdateProperty("material", "hunt_crossley_dissipation", float(dissipation))
    simulator = Simulator(diagram)
    ApplySimulatorConfig(simulator_config(load_juggle_scenario()), simulator)
    context = simulator.get_mutable_context()
    scene_graph.AssignRole(scene_graph.GetMyMutableContextFromRoot(context), plant.get_source_id(),
                           gid, p, RoleAssign.kReplace)
    pc = plant.GetMyMutableContextFromRoot(context)
    plant.SetFreeBodyPose(pc, body, RigidTransform([0, 0, 0.033 + height]))
    simulator.AdvanceTo(np.sqrt(2 * height / G) + 0.03)
    return _restitution(plant, pc, body, 0.033, height)


def _restitution(plant, plant_context, body, z_plane, height) -> float:
    """e = sqrt(E'/E) from the ball's energy per unit mass over the contact plane, ½v² + g(z − z_c),
    which stays constant in free flight after the bounce (no drag): the drop's E is g·h."""
    v = plant.EvalBodySpatialVelocityInWorld(plant_context, body).translational()
    z = plant.EvalBodyPoseInWorld(plant_context, body).translation()[2]
    return float(np.sqrt((0.5 * v @ v + G * (z - z_plane)) / (G * height)))


def test_restitution_on_a_rigid_plate_is_what_the_dissipation_gives():
    # The issue's prototype (pydrake 1.51.1, a 0.5 m drop): d = 0, 0.10, 0.20 s/m give e = 1.00,
    # 0.83, 0.70; and e falls with impact speed (0.83, 0.76, 0.69 for 0.2, 0.5, 1.0 m at d = 0.15).
    for d, e in [(0.0, 1.00), (0.10, 0.83), (0.20, 0.70)]:
        assert _drop_on_a_rigid_plate(0.5, d) == pytest.approx(e, abs=0.015), d
    falling = [_drop_on_a_rigid_plate(h, 0.15) for h in (0.2, 0.5, 1.0)]
    assert falling == pytest.approx([0.83, 0.76, 0.69], abs=0.015)


def _drop_on_the_robot(height: float, dissipation: float):
    s = load_juggle_scenario(data=(
        f"truth: {{drag: false, tilt_encoder_offset_x: 0.0, tilt_encoder_offset_y: 0.0, "
        f"ball_dissipation: {dissipation}}}\n"
        f"simulation: {{drop_x: 0.0, drop_y: 0.0, drop_height: {height}}}"))
    juggle = build_juggle_diagram(s)
    simulator = make_juggle_simulator(juggle, s)
    context = simulator.get_mutable_context()
    pc = juggle.plant.GetMyMutableContextFromRoot(context)
    set_juggle_initial_state(juggle, pc, s)
    simulator.Initialize()
    simulator.AdvanceTo(np.sqrt(2 * height / G) + 0.05)
    e = _restitution(juggle.plant, pc, juggle.ball_body, juggle.z_plane, height)
    # The camera and the monitor read the ball by the plant's own state names.
    assert juggle.camera._view.get_fields() == BALL_STATE.get_fields()
    return e, juggle.monitor.read(juggle.monitor.GetMyContextFromRoot(context))


def test_on_the_servoed_paddle_the_ball_meets_a_free_3_kg_mass():
    # The paddle's 20 Hz servo barely acts within the 5 ms contact: the ball meets a free 3 kg
    # mass M, so without dissipation it comes back with (M − m)/(M + m) = 0.963 of its speed,
    # and with the default dissipation below the rigid plate's e.
    m, M = 0.057, 3.0
    e0, state0 = _drop_on_the_robot(0.5, 0.0)
    e1, state1 = _drop_on_the_robot(0.5, 0.10)
    assert e0 == pytest.approx((M - m) / (M + m), abs=0.01)
    assert e1 == pytest.approx(e0 * _drop_on_a_rigid_plate(0.5, 0.10), abs=0.01)
    assert state0["hits"] == state1["hits"] == 1 and state1["status"] == Juggle.JUGGLING


def test_juggle_upper_is_juggle_with_the_errors_its_comment_states():
    # diagrams/scenarios/juggle-upper.yaml: the tilt encoders 2.0° and −2.0° off, the ball's
    # dissipation 0.25 s/m, which on the paddle gives e = 0.68, 0.63, 0.60 at impacts of 2.5,
    # 3.1 and 3.5 m/s against the model's 0.80 (two tenths off at the juggle's 3.5 m/s); all
    # else is juggle.yaml's.
    upper, default = load_juggle_scenario("juggle-upper"), load_juggle_scenario()
    assert np.degrees([upper.truth.tilt_encoder_offset_x, upper.truth.tilt_encoder_offset_y]) \
        == pytest.approx([2.0, -2.0], abs=1e-3)
    upper.name, upper.truth.tilt_encoder_offset_x, upper.truth.tilt_encoder_offset_y = \
        default.name, default.truth.tilt_encoder_offset_x, default.truth.tilt_encoder_offset_y
    d = upper.truth.ball_dissipation
    upper.truth.ball_dissipation = default.truth.ball_dissipation
    assert upper == default
    e = [_drop_on_the_robot(v * v / (2 * G), d)[0] for v in (2.5, 3.1, 3.5)]
    assert e == pytest.approx([0.68, 0.63, 0.60], abs=0.01)
    assert default.model.restitution - e[2] == pytest.approx(0.2, abs=0.01)


def test_the_camera_adds_its_noise_to_the_true_position():
    camera = BallCamera(sigma=0.01, state_view=BALL_STATE, period=1 / 60)
    context = camera.CreateDefaultContext()
    ball = np.zeros(13)
    ball[4:7] = [0.1, -0.2, 1.3]
    camera.ball_state_port.FixValue(context, ball)
    camera.camera_noise_port.FixValue(context, [1.0, -2.0, 0.5])
    context.SetTime(0.5)
    state = camera.EvalUniquePeriodicDiscreteUpdate(context)
    np.testing.assert_allclose(state.get_vector().CopyToVector(), [0.5, 0.11, -0.22, 1.305])




def test_the_monitor_counts_a_bounce_finds_the_crossing_and_ends_when_the_ball_has_left():
    monitor = HitMonitor(z_plane=1.0, reach=0.1, state_view=BALL_STATE, period=0.01)
    context = monitor.CreateDefaultContext()
    frames = [(0.00, 1.05, -1.0, 0.0), (0.01, 1.01, -1.2, 0.0),  # coming down
              (0.02, 1.02, 2.0, 0.1),  # moving up near the paddle: a hit
              (0.03, 1.20, 1.0, 0.2), (0.04, 1.30, 0.0, 0.3), (0.05, 1.25, -0.5, 0.4),
              (0.06, 1.04, -2.0, 0.5), (0.07, 0.96, -2.2, 0.7),  # through the plane at 1.0
              (0.08, 0.85, -2.5, 0.8)]  # 15 cm below: left
    for t, z, vz, x in frames:
        ball = np.zeros(13)
        ball[4:7], ball[12] = [x, 0.0, z], vz
        monitor.ball_state_port.FixValue(context, ball)
        context.SetTime(t)
        values = monitor.EvalUniquePeriodicDiscreteUpdate(context)
        context.SetDiscreteState(values.get_vector().CopyToVector())
    s = HitState(context.get_discrete_state_vector().CopyToVector())
    assert s.hits == 1 and s.t_hit == 0.02 and s.z_max == 1.30
    assert s.t_cross == pytest.approx(0.065) and s.x_cross == pytest.approx(0.6)
    assert s.status == Juggle.LEFT
    # The energy per unit mass over the plane on either side of the bounce: ½v² + g(z − z_plane).
    assert s.energy_in == pytest.approx(0.5 * 1.2**2 + G * 0.01)
    assert s.energy_out == pytest.approx(0.5 * 2.0**2 + G * 0.02)


# -- a juggle at the scenario's bounds: refused up front, or run to an honest outcome ------------

def _model_hit(task, incoming, seed=0):
    task.model.set_context(incoming)
    return task.attempt(task.model.S_hat_inv(task.p_d), seed=seed)


def test_a_fixed_step_integrator_is_refused_and_a_bounce_that_gains_energy_is_no_hit():
    # Drake's runge_kutta2 is fixed-step: at the 10 ms max step its contact gave a "hit" whose
    # true apex was 3.66 m, from a paddle at 0.1 m/s and a ball coming in at 3.7 m/s.
    with pytest.raises(ScenarioError, match="integration_scheme") as refused:
        load_juggle_scenario(data="simulation: {integration_scheme: runge_kutta2}")
    assert "\n" not in str(refused.value)
    scenario = default_juggle_scenario()  # past the validation: the run's own check is the net
    scenario.simulation.integration_scheme = "runge_kutta2"
    task = JuggleTask(scenario)
    result = _model_hit(task, task.begin(seed=0))
    assert result.status == "dropped" and result.final and result.p is None
    assert "restitution of at most 1" in result.message
    # The default integrator's bounces stay far inside the bound the check applies.
    task = JuggleTask()
    result = _model_hit(task, task.begin(seed=0))
    state = task._monitor()
    assert result.status == "hit" and state["energy_out"] < state["energy_in"]


@pytest.mark.parametrize("text, words", [
    ("simulation: {camera_rate: 10}", "simulation.camera_rate must be between 40"),
    ("planner: {fit_window: 0.05}", "fit_window × simulation.camera_rate"),
    ("planner: {fit_window: 0.08}", "fit_window × simulation.camera_rate"),  # 4.8 frames at 60 Hz
    ("simulation: {camera_rate: 40, drop_height: 0.05}", "frames of the drop"),
])
def test_a_camera_too_slow_for_the_fits_is_refused_in_one_line(text, words):
    with pytest.raises(ScenarioError, match=words) as refused:
        load_juggle_scenario(data=text)
    assert "\n" not in str(refused.value)


def test_the_shortest_fit_window_loads_at_a_camera_fast_enough_and_too_few_frames_end_the_juggle():
    s = load_juggle_scenario(data="planner: {fit_window: 0.05}\nsimulation: {camera_rate: 100}")
    assert s.planner.fit_window * s.simulation.camera_rate == pytest.approx(5)
    scenario = default_juggle_scenario()  # past the validation: 3 frames' window, 1 in the fit
    scenario.planner.fit_window = 0.05
    task = JuggleTask(scenario)
    result = _model_hit(task, task.begin(seed=0))
    assert result.status == "dropped" and result.final and "frames of the flight" in result.message


def test_the_lowest_stiction_tolerance_juggles_as_the_default_and_its_cost_is_printed():
    # A benchmark beside the test: the time a hit costs is printed (pytest -s), not asserted.
    low = JUGGLE_RANGES["simulation.stiction_tolerance"][0]
    apexes = {}
    for tolerance in (low, load_juggle_scenario().simulation.stiction_tolerance):
        task = JuggleTask(load_juggle_scenario(data=f"simulation: {{stiction_tolerance: {low!r}}}")
                          if tolerance == low else None)
        incoming, rows = task.begin(seed=0), []
        start = time.perf_counter()
        for n in range(3):
            result = _model_hit(task, incoming, seed=n)
            assert result.status == "hit", result.message
            rows.append(result.apex_true)
            incoming = result.context
        print(f"stiction_tolerance {tolerance:g} m/s: {(time.perf_counter() - start) / 3:.2f} s a hit")
        apexes[tolerance] = rows
    np.testing.assert_allclose(*apexes.values(), atol=0.005)


@pytest.mark.parametrize("text", ["simulation: {integration_scheme: runge_kutta2}\n",
                                  "planner: {fit_window: 0.05}\n"])
def test_the_program_refuses_such_a_scenario_in_one_line_with_exit_2(tmp_path, text):
    path = tmp_path / "bounds.yaml"
    path.write_text(text, encoding="utf-8")
    done = subprocess.run([sys.executable, "-m", "diagrams.juggle", "--scenario", str(path), "--hits", "2"],
                          capture_output=True, text=True, timeout=120)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and not done.stdout, done.stderr
    assert lines[0].startswith("python -m diagrams.juggle: error:")
