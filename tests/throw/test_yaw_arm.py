"""The m = 2 robot's pieces: the yawing arm's SDF, its scenario fields, and its plant."""

import math
import re

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from diagrams.scenario_files import ScenarioError
from diagrams.throw.plant import add_robot_plant, set_initial_state
from diagrams.throw.records import arm_logs
from diagrams.throw.scenario import default_scenario, load_scenario
from diagrams.throw.task import ThrowTask
from sdf import SDF_DIR, make_arm
from systems.models.swing import START_ANGLE


def test_arm_yaw_sdf_is_up_to_date_and_arm_sdf_keeps_its_one_joint():
    assert (SDF_DIR / "arm_yaw.sdf").read_text() == make_arm.arm_sdf(yaw=True), (
        "sdf/arm_yaw.sdf is stale: run `python -m sdf.make_arm`")
    assert (SDF_DIR / "arm.sdf").read_text() == make_arm.arm_sdf()
    assert "turntable" not in make_arm.arm_sdf()


def test_default_is_m1_and_m2_fields_validate():
    s = default_scenario()
    assert s.target.commands == 1 and s.target.lateral == 0.0
    assert s.truth.yaw_encoder_offset == 0.0
    m2 = load_scenario(data="target: {commands: 2, lateral: 0.3}")
    assert m2.target.commands == 2 and m2.target.lateral == 0.3
    for bad in ["target: {commands: 3}", "target: {lateral: 0.3}", "target: {commands: true}",
                "target: {commands: 2, lateral: 1.5}", "truth: {yaw_encoder_offset: 0.5}",
                "servo: {yaw_move_time: 0.0}", "servo: {yaw_hold_time: 1.0}",
                "simulation: {yaw_time_step: 2.0e-3}",  # above its range
                "target: {commands: 2, lateral: 0.3}\n"
                "simulation: {yaw_time_step: 2.0e-5}",  # finer than the plant's own step
                "target: {commands: 2, lateral: 0.3}\nservo: {period: 5.0e-4}\n"
                "simulation: {yaw_time_step: 1.0e-3}"]:  # coarser than the servo's samples
        with pytest.raises(ScenarioError):
            load_scenario(data=bad)


def test_m1_ignores_the_yaw_phases_step():
    # The m = 1 robot has no yaw: its coarsest step (1 ms, above the yaw phase's 0.5 ms) loads.
    assert load_scenario(data="simulation: {time_step: 0.001}").simulation.time_step == 0.001
    # For m = 2 the yaw phase's derived step follows the user's own plant step (the default's
    # 0.5 ms is shorter than 1 ms); only a yaw step the user gave is refused.
    m2 = load_scenario(data="target: {commands: 2, lateral: 0.3}\nsimulation: {time_step: 0.001}")
    assert m2.simulation.yaw_time_step == 0.001
    assert load_scenario(data="target: {commands: 2, lateral: 0.3}\nsimulation: {plant: {time_step: 1.0e-4}}"
                         ).simulation.yaw_time_step == 5.0e-4  # a finer plant step keeps the default
    with pytest.raises(ScenarioError, match="yaw_time_step"):
        load_scenario(data="target: {commands: 2, lateral: 0.3}\n"
                           "simulation: {time_step: 0.001, yaw_time_step: 5.0e-4}")


def _plant(data):
    scenario = load_scenario(data=data)
    builder = DiagramBuilder()
    robot = add_robot_plant(builder, scenario)
    context = robot.plant.CreateDefaultContext()
    set_initial_state(robot, context, scenario)
    return scenario, robot, context


def test_m1_plant_has_no_yaw():
    _, robot, _ = _plant("name: m1")
    assert robot.yaw is None and robot.plant.num_positions(robot.arm) == 1


def test_m2_plant_yaws_the_whole_arm_from_its_encoder_zero():
    offset = 0.05
    scenario, robot, context = _plant(
        f"target: {{commands: 2, lateral: 0.2}}\ntruth: {{yaw_encoder_offset: {offset}, "
        f"yaw_inertia: 0.07}}")
    plant = robot.plant
    assert plant.num_positions(robot.arm) == 2 and plant.num_actuated_dofs(robot.arm) == 2
    assert robot.yaw.get_angle(context) == offset
    assert robot.shoulder.get_angle(context) == START_ANGLE
    assert plant.GetJointActuatorByName("yaw", robot.arm).effort_limit() == \
        scenario.truth.yaw_torque_limit
    I = robot.turntable_body.CalcSpatialInertiaInBodyFrame(context).CalcRotationalInertia()
    assert I.get_moments()[2] == pytest.approx(0.07)
    # the ball sits in its seat, turned with the arm about the shoulder's vertical axis
    seat = plant.CalcRelativeTransform(
        context, plant.world_frame(), plant.GetFrameByName(make_arm.SEAT_FRAME, robot.arm))
    ball = plant.EvalBodyPoseInWorld(context, robot.ball_body)
    np.testing.assert_allclose(ball.translation(), seat.translation(), atol=1e-15)
    np.testing.assert_allclose(ball.translation(), _seat_by_hand("arm_yaw.sdf", START_ANGLE, offset),
                               rtol=0, atol=1e-15)


def _seat_by_hand(sdf: str, q: float, psi: float) -> np.ndarray:
    """The SDF's ball_seat (its pose in the link, as written) turned by q about the shoulder's
    −y (x' = cos q·x − sin q·z, z' = sin q·x + cos q·z), then by ψ about +z."""
    text = (SDF_DIR / sdf).read_text()
    pose = re.search(r'<frame name="ball_seat" attached_to="link">\s*<pose relative_to="link">'
                     r'([^<]+)</pose>', text).group(1).split()
    x, y, z, *rpy = map(float, pose)
    assert y == 0.0 and rpy == [0.0, 0.0, 0.0]
    x1, z1 = np.cos(q) * x - np.sin(q) * z, np.sin(q) * x + np.cos(q) * z
    return np.array([np.cos(psi) * x1, np.sin(psi) * x1, z1])


@pytest.mark.parametrize("data, psi", [("name: m1", 0.0),
                                       ("target: {commands: 2, lateral: 0.2}", 0.0),
                                       ("target: {commands: 2, lateral: 0.2}\n"
                                        "truth: {yaw_encoder_offset: -0.15}", -0.15)])
def test_the_ball_starts_in_the_sdfs_seat_pitched_and_yawed(data, psi):
    # θ = 225°, seat (0.164, 0, −0.0204283) in the link: cos θ = sin θ = −√2/2, so
    # x' = −√2/2 · 0.164 − (−√2/2)(−0.0204283) = −√2/2 · 0.1844283 = −0.1304105 m,
    # z' = −√2/2 · (0.164 − 0.0204283) = −√2/2 · 0.1435717 = −0.1015205 m; yawed by ψ.
    scenario, robot, context = _plant(data)
    p = robot.plant.EvalBodyPoseInWorld(context, robot.ball_body).translation()
    sdf = "arm.sdf" if robot.yaw is None else "arm_yaw.sdf"
    np.testing.assert_allclose(p, _seat_by_hand(sdf, START_ANGLE, psi), rtol=0, atol=1e-15)
    r = np.hypot(p[0], p[1])
    np.testing.assert_allclose([r, p[2]], [0.1304105, -0.1015205], atol=1e-7)
    np.testing.assert_allclose(p[:2] / r, [-np.cos(psi), -np.sin(psi)], atol=1e-12)


def _at_swing_start(task, psi):
    """The yaw's error ψ − ψ_cmd [rad] and the ball's centre in the seat's frame [m] at the
    swing's start, after the yaw's move to ψ and its hold (the reference diagram, stepped)."""
    context = task.path.start(0.138, psi, 0)
    simulator = Simulator(task.parts.diagram, context)
    simulator.Initialize()
    simulator.AdvanceTo(task.swing_start)
    robot = task.parts.robot
    plant_context = robot.plant.GetMyContextFromRoot(context)
    X_SW = robot.plant.CalcRelativeTransform(plant_context, robot.seat_frame, robot.plant.world_frame())
    ball = X_SW @ robot.plant.EvalBodyPoseInWorld(plant_context, robot.ball_body).translation()
    return robot.yaw.get_angle(plant_context) - psi, ball


def test_the_yaw_move_reaches_the_largest_azimuth_with_the_ball_seated(m2_task):
    # The studies' largest true azimuth: analysis.aim_2d's encoder-scale case (k = 0.4,
    # δ = 0.5°) commands up to 6.1°, so the arm turns to 0.5° + 6.1°/0.4 = 15.8° = 0.28 rad.
    # The quintic's peak acceleration 5.77 ψ/T² pushes the seated ball sideways at the seat;
    # too short a move lifts it out of the rim (measured: 0.12 s moves it 10 mm, 0.14 s
    # 0.4 mm). The move and hold must bring the yaw to ψ and leave the ball where ψ = 0 does.
    error0, seated = _at_swing_start(m2_task, 0.0)
    assert abs(error0) < 1e-15
    for psi in (0.28, -0.28):
        error, ball = _at_swing_start(m2_task, psi)
        assert abs(error) < 5e-4  # 0.5 mrad: 3 mm on the plate, 5.75 m away
        np.testing.assert_allclose(ball, seated, atol=1e-6)


DEFAULT_CASE = (0.1478, -0.2)  # a command of the default truth below, seed 3


@pytest.fixture(scope="module")
def default_throw(m2_task):
    """The default m = 2 task's throw at DEFAULT_CASE, seed 3: (ThrowResult, the throw
    diagram's Context at the hand-off), made once for the two tests that read it."""
    return m2_task.simulate(np.array(DEFAULT_CASE), seed=3)


def _m2_task(truth=(), **simulation):
    scenario = load_scenario(data="target: {commands: 2, lateral: 0.3}")
    for name, value in dict(truth).items():
        setattr(scenario.truth, name, value)
    for name, value in simulation.items():
        setattr(scenario.simulation, name, value)
    return ThrowTask(scenario)


# analysis.aim_2d's third case: the encoder reads k = 0.4 of the yaw, so the servo's loop is
# 0.4 as stiff and the yaw still settles at the swing's start; its study commands up to
# −6.15°, the arm turning to 0.5° − 6.15°/0.4 = −14.9°.
SCALE_CASE = dict(wind_y=1.0, yaw_encoder_offset=math.radians(0.5), yaw_encoder_scale=0.4)


@pytest.mark.parametrize("truth, c, tolerance", [
    ((), DEFAULT_CASE, 5e-5),
    (SCALE_CASE, (0.14051625620042267, math.radians(-6.147489727577786)), 3e-4)])
def test_the_fast_paths_coarser_yaw_phase_moves_a_hit_by_a_fraction_of_a_millimetre(truth, c, tolerance,
                                                                                   request):
    # The fast path steps the yaw's move and hold (ball seated) at yaw_time_step = 0.5 ms; the
    # reference steps them at the plant's 50 µs, as the fast path does given yaw_time_step =
    # time_step (tests/throw/test_task_2d.py compares the fast path with the reference path).
    # The phase's error is first order in its step (not the servos' one-step delay: a phase
    # whose servos' torque feeds the same step moved the scale case more, docs/numerics.md,
    # "The yaw phase's options"). Measured against the phase at 50 µs: 4 / 10 µm
    # at k = 1 (the yaw settled by the swing), 0.10 / 0.24 mm (height / lateral) in the
    # scale case (1 ms gave 0.22 / 0.53 mm, 0.25 ms 0.04 / 0.10 mm).
    # the default truth's coarse throw is the module's (default_throw, the same command and seed)
    coarse = request.getfixturevalue("m2_task") if not truth else _m2_task(truth)
    assert coarse.scenario.simulation.yaw_time_step == 5e-4
    assert coarse.path.yaw_phase() is not None
    fine = _m2_task(truth, yaw_time_step=coarse.scenario.simulation.time_step)
    assert fine.path.yaw_phase() is None
    r_coarse = (request.getfixturevalue("default_throw")[0] if not truth
                else coarse.throw(np.array(c), seed=3))
    r_fine = fine.throw(np.array(c), seed=3)
    assert r_coarse.status == r_fine.status == "hit"
    p_coarse = [r_coarse.hit_height_true, r_coarse.hit_lateral_true]
    p_fine = [r_fine.hit_height_true, r_fine.hit_lateral_true]
    np.testing.assert_allclose(p_coarse, p_fine, rtol=0, atol=tolerance)
    assert not np.array_equal(p_coarse, p_fine)  # the phase did run at its own step


def test_the_yaw_phases_logs_join_the_throws(m2_task, default_throw):
    # a throw with its yaw phase (a move to ψ = −0.2 and the hold) at the coarser step
    assert m2_task.path.yaw_phase() is not None
    _, context = default_throw
    c = DEFAULT_CASE[0]
    times = arm_logs(m2_task.parts, context).t  # one sample every log period from 0, none twice, none missing
    assert times[0] == 0.0 and times[-1] > m2_task.swing_start + c
    np.testing.assert_allclose(np.diff(times), np.diff(times)[0], rtol=1e-9)


def test_a_solver_failure_inside_the_yaw_phase_is_an_arm_failure_where_it_stopped(
        m2_task, default_throw, monkeypatch):
    """The phase's contact solver failing half way (as SAP reports it) ends the throw as an
    arm failure: the record's Context is where the phase stopped, its logs joined up to
    there; the task's next throw is the same as before, bit for bit."""
    import diagrams.throw.paths as paths
    fail_at = m2_task.path.swing_start / 2
    real = paths.Simulator

    class FailingHalfWay:
        def __init__(self, diagram, context):
            self.simulator = real(diagram, context)

        def Initialize(self):
            return self.simulator.Initialize()

        def AdvanceTo(self, end):
            assert end == m2_task.path.swing_start  # the phase's own simulator, not the swing's
            self.simulator.AdvanceTo(fail_at)
            raise RuntimeError("SapSolver: the contact solver failed to converge")

    with monkeypatch.context() as mp:
        mp.setattr(paths, "Simulator", FailingHalfWay)
        result, context = m2_task.simulate(np.array(DEFAULT_CASE), seed=3)
    assert result.status == "arm_failure" and "SapSolver" in result.message, result
    assert context.get_time() == pytest.approx(fail_at, abs=1e-12)
    times = arm_logs(m2_task.parts, context).t
    assert times[0] == 0.0 and fail_at - 2e-3 < times[-1] <= fail_at + 1e-12, times[-1]
    np.testing.assert_allclose(np.diff(times), np.diff(times)[0], rtol=1e-9)  # none missing
    again = m2_task.throw(np.array(DEFAULT_CASE), seed=3)
    assert again.to_json() == default_throw[0].to_json()
