"""Each LeafSystem of systems/ alone: fixed inputs, one update, values worked out by hand.

The periodic events of these systems are not force-triggered, so ``CalcForced*Update``
would not run them. A discrete update is read with ``EvalUniquePeriodicDiscreteUpdate``
(which leaves the Context alone); a held output, an unrestricted update or an event's
EventStatus is read from a Simulator on the system alone, advanced just past a sample.

The plate monitor and the release detector read ContactResults, which pydrake cannot
fill by hand (it has no public way to add a point pair), so ``ContactScene`` builds a tiny
plant (a free 2 cm sphere "ball", a welded box "plate" whose face is at x = 5.75 m, a
welded box "link" at the origin) and evaluates its contact results with the ball placed
where a test needs it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.common.containers import namedview
from pydrake.common.value import AbstractValue
from pydrake.geometry import AddContactMaterial, Box, ProximityProperties, Sphere
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, ContactModel, CoulombFriction, MultibodyPlant
from pydrake.multibody.tree import BodyIndex, SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from sdf import make_parser
from sdf.make_arm import LINK_LENGTH, SEAT_FRAME
from systems.body_state import body_state_view
from systems.drag import QuadraticDrag, drag_force
from systems.throw.controller import PdFeedforwardController
from systems.throw.plate_monitor import Impact, ImpactState, PlateImpactMonitor
from systems.throw.release_detector import Release, ReleaseDetector, ReleaseState
from systems.throw.trajectory import QuinticTrajectory, quintic, quintic_path

DEG = math.pi / 180
R = 0.020  # ball radius [m]
FACE = 5.75  # the plate's face [m]
G = 9.81


def _ball_plant():
    plant = MultibodyPlant(0.0)
    (ball,) = make_parser(plant).AddModelsFromUrl("package://throwing/ball.sdf")
    plant.Finalize()
    return plant, plant.GetBodyByName("ball", ball)


# The view the robot's LeafSystems read the ball's state through: the plant's own names.
BALL_STATE = body_state_view(*_ball_plant(), "BallState")
# A unit quaternion and a spin that are not zero, so that reading the wrong slice shows.
Q_TILTED = (0.5, 0.5, -0.5, 0.5)
W_SPIN = (10.0, -20.0, 30.0)


def ball_state(p, v, w=W_SPIN, quaternion=Q_TILTED) -> np.ndarray:
    """The ball's state, set field by field through the plant's names."""
    x = BALL_STATE(np.full(len(BALL_STATE.get_fields()), np.nan))
    x.qw, x.qx, x.qy, x.qz = quaternion
    x.x, x.y, x.z = p
    x.wx, x.wy, x.wz = w
    x.vx, x.vy, x.vz = v
    assert np.all(np.isfinite(x[:]))  # every field set
    return x[:]


def test_the_ball_state_view_reads_what_the_plant_reads():
    # A ball turned and spinning: the view's position and velocity are the plant's own
    # pose and spatial velocity of the body, its quaternion the pose's rotation.
    plant, ball = _ball_plant()
    context = plant.CreateDefaultContext()
    R_WB = RotationMatrix(RollPitchYaw(0.3, -1.1, 2.0))
    plant.SetFreeBodyPose(context, ball, RigidTransform(R_WB, [1.0, -2.0, 3.0]))
    plant.SetFreeBodySpatialVelocity(context, ball, SpatialVelocity([4.0, -5.0, 6.0], [7.0, 8.0, -9.0]))
    assert BALL_STATE.get_fields() == ("qw", "qx", "qy", "qz", "x", "y", "z",
                                       "wx", "wy", "wz", "vx", "vy", "vz")
    x = BALL_STATE(plant.get_state_output_port().Eval(context))
    X_WB = plant.EvalBodyPoseInWorld(context, ball)
    V_WB = plant.EvalBodySpatialVelocityInWorld(context, ball)
    assert_allclose([x.x, x.y, x.z], X_WB.translation(), rtol=0, atol=0)
    assert_allclose([x.wx, x.wy, x.wz], V_WB.rotational(), rtol=0, atol=1e-15)
    assert_allclose([x.vx, x.vy, x.vz], V_WB.translational(), rtol=0, atol=0)
    q = X_WB.rotation().ToQuaternion()
    assert_allclose(np.abs([x.qw, x.qx, x.qy, x.qz]), np.abs([q.w(), q.x(), q.y(), q.z()]),
                    atol=1e-15)


def test_a_state_view_without_the_fields_a_system_reads_is_refused():
    with pytest.raises(ValueError, match="lacks \\['vx', 'vy', 'vz'\\]"):
        QuadraticDrag(body_index=BodyIndex(1), state_view=namedview("V", ["x", "y", "z"]))
    with pytest.raises(ValueError, match="PlateImpactMonitor"):
        PlateImpactMonitor(ball_body=BodyIndex(1), plate_body=BodyIndex(2),
                           state_view=namedview("V", ["vx", "vy", "vz"]), plate_face_x=FACE,
                           ball_radius=R, camera_sigma=0.0)
    with pytest.raises(ValueError, match="not its joint's alone"):
        plant = MultibodyPlant(0.0)
        plant.AddRigidBody("one", SpatialInertia.SolidSphereWithMass(1.0, 0.1))
        two = plant.AddRigidBody("two", SpatialInertia.SolidSphereWithMass(1.0, 0.1))
        plant.Finalize()
        body_state_view(plant, two)


def advance_past(simulator: Simulator, t: float):
    """Runs the simulator half a millisecond past t, so the sample at t is processed."""
    return simulator.AdvanceTo(t + 0.5e-3)


# -- QuinticTrajectory --------------------------------------------------------------------
T_SWING = 0.138
T0 = 0.05


def desired_at(trajectory, context, t):
    context.SetTime(t)
    return np.array(trajectory.desired_port.Eval(context))


@pytest.fixture
def trajectory():
    trajectory = QuinticTrajectory(start_angle=225 * DEG, end_angle=45 * DEG)
    context = trajectory.CreateDefaultContext()
    trajectory.set_command(T_SWING, T0)
    return trajectory, context


def test_quintic_normalised_by_hand():
    # s = 1/4: h = 10/64 − 15/256 + 6/1024 = (160 − 60 + 6)/1024 = 106/1024,
    # h' = 30·(1/16)·(3/4)² = 270/256, h'' = 60·(1/4)·(3/4)·(1/2) = 45/8.
    assert_allclose(quintic(0.25), [106 / 1024, 270 / 256, 45 / 8], rtol=1e-12)
    # s = 1/2: h = 1/2, h' = 30·(1/4)·(1/4) = 15/8, h'' = 0.
    assert_allclose(quintic(0.5), [0.5, 15 / 8, 0.0], rtol=1e-12, atol=1e-12)
    assert_allclose(quintic(0.0), [0, 0, 0])
    assert_allclose(quintic(1.0), [1, 0, 0], atol=1e-12)


def test_trajectory_default_command():
    trajectory = QuinticTrajectory()
    assert trajectory.command() == pytest.approx((0.138, 0.0))
    trajectory.set_command(0.150)  # t0 left as it was
    assert trajectory.command() == pytest.approx((0.150, 0.0))


def test_trajectory_ends_at_rest(trajectory):
    trajectory, context = trajectory
    # At t0: θd = 225°, at rest. At t0 + T: θd = 45°, at rest.
    assert_allclose(desired_at(trajectory, context, T0), [225 * DEG, 0, 0], atol=1e-12)
    assert_allclose(desired_at(trajectory, context, T0 + T_SWING), [45 * DEG, 0, 0],
                    atol=1e-9)


def test_trajectory_mid_swing_is_peak_speed(trajectory):
    trajectory, context = trajectory
    # s = 1/2: θd = 225° − 180°·1/2 = 135°; θ̇d = −π·(15/8)/T = −π·1.875/0.138
    # = −42.685 rad/s; θ̈d = 0.
    expected = [135 * DEG, -math.pi * 15 / 8 / T_SWING, 0.0]
    assert expected[1] == pytest.approx(-42.6846, abs=1e-3)
    assert_allclose(desired_at(trajectory, context, T0 + T_SWING / 2), expected,
                    rtol=1e-12, atol=1e-9)


def test_trajectory_quarter_swing_by_hand(trajectory):
    trajectory, context = trajectory
    # s = 1/4: θd = 225° − 180°·106/1024 = 225° − 18.6328125° = 206.3671875°;
    # θ̇d = −π·(270/256)/T = −24.0100 rad/s;
    # θ̈d = −π·(45/8)/T² = −17.6715/0.019044 = −927.93 rad/s².
    expected = [206.3671875 * DEG, -math.pi * (270 / 256) / T_SWING,
                -math.pi * (45 / 8) / T_SWING**2]
    assert expected[1] == pytest.approx(-24.0100, abs=1e-3)
    assert expected[2] == pytest.approx(-927.93, abs=0.01)
    assert_allclose(desired_at(trajectory, context, T0 + T_SWING / 4), expected, rtol=1e-12)


def test_trajectory_holds_outside_the_swing(trajectory):
    trajectory, context = trajectory
    for t in (0.0, T0 - 1e-3):
        assert_allclose(desired_at(trajectory, context, t), [225 * DEG, 0, 0], atol=1e-12)
    for t in (T0 + T_SWING + 1e-3, 2.0):
        assert_allclose(desired_at(trajectory, context, t), [45 * DEG, 0, 0], atol=1e-12)


def test_trajectory_new_command_reaches_a_context_that_evaluated_the_old(trajectory):
    trajectory, context = trajectory
    before = desired_at(trajectory, context, T0 + T_SWING / 2)
    trajectory.set_command(2 * T_SWING, T0, context=context)
    # s = 1/4 of the new swing: the values above, at twice the duration.
    expected = [206.3671875 * DEG, -math.pi * (270 / 256) / (2 * T_SWING),
                -math.pi * (45 / 8) / (2 * T_SWING) ** 2]
    assert_allclose(trajectory.desired_port.Eval(context), expected, rtol=1e-12)
    assert before[1] != expected[1]
    assert_allclose(trajectory.evaluate(T0 + T_SWING / 2), expected, rtol=1e-12)


def test_trajectory_is_drakes_blocks_alone():
    # Nothing in it is a Python LeafSystem (each costs pydrake's per-step price).
    leaves = QuinticTrajectory().GetSystems()
    assert {s.get_name(): type(s).__name__ for s in leaves} == {"quintic": "TrajectorySource"}
    assert all(type(s).__module__.startswith("pydrake.") for s in leaves)


def test_quintic_path_is_the_quintic_to_round_off():
    path = quintic_path(start_angle=225 * DEG, end_angle=45 * DEG, c=T_SWING, t0=T0)
    for s_ in np.linspace(0.0, 1.0, 23):
        h, dh, ddh = quintic(s_)
        t = T0 + s_ * T_SWING
        expected = [225 * DEG - math.pi * h, -math.pi * dh / T_SWING, -math.pi * ddh / T_SWING**2]
        got = [path.EvalDerivative(t, k)[0, 0] for k in range(3)]
        assert_allclose(got, expected, rtol=1e-13, atol=1e-12)
    # Outside the swing: the constant segments, and their derivatives exactly zero.
    for t in (-5.0, T0 - 0.5, T0 + T_SWING + 0.5, 50.0):
        assert [path.EvalDerivative(t, k)[0, 0] for k in (1, 2)] == [0.0, 0.0]
    assert path.value(50.0)[0, 0] == 45 * DEG and path.value(-5.0)[0, 0] == 225 * DEG


@pytest.mark.parametrize("c", [0.0, -0.1, float("nan")])
def test_trajectory_rejects_non_positive_duration(c):
    trajectory = QuinticTrajectory()
    with pytest.raises(ValueError, match="positive"):
        trajectory.set_command(c)
    assert trajectory.command() == pytest.approx((0.138, 0.0))  # unchanged


# -- PdFeedforwardController (Eq. 5) ------------------------------------------------------
KP, KV, I_HAT = 180.0, 3.8, 0.020
# θ = 2.0, θ̇ = −10, θd = 2.1, θ̇d = −12, θ̈d = −500:
# T = 0.02·(−500) − 180·(2.0 − 2.1) − 3.8·(−10 + 12) = −10 + 18 − 7.6 = 0.4 N·m.
INPUTS = dict(arm_state=[2.0, -10.0], desired=[2.1, -12.0, -500.0])
TORQUE = 0.4
# A second set: θ = 0.5, θ̇ = 1, θd = 0.5, θ̇d = 0, θ̈d = 100:
# T = 0.02·100 − 0 − 3.8·1 = 2 − 3.8 = −1.8 N·m.
INPUTS_2 = dict(arm_state=[0.5, 1.0], desired=[0.5, 0.0, 100.0])
TORQUE_2 = -1.8


def fix_controller_inputs(controller, context, inputs):
    controller.arm_state_port.FixValue(context, inputs["arm_state"])
    controller.desired_port.FixValue(context, inputs["desired"])


@pytest.fixture
def controller():
    controller = PdFeedforwardController(kp=KP, kv=KV, inertia_hat=I_HAT, period=1e-3)
    context = controller.CreateDefaultContext()
    fix_controller_inputs(controller, context, INPUTS)
    return controller, context


def test_controller_eq5_by_hand(controller):
    controller, context = controller
    assert controller.calc_torque(context) == pytest.approx(TORQUE, abs=1e-12)
    fix_controller_inputs(controller, context, INPUTS_2)
    assert controller.calc_torque(context) == pytest.approx(TORQUE_2, abs=1e-12)


def test_controller_computes_eq5_as_written_to_round_off():
    # B·u = −Kp·θ − Kv·θ̇ + Kp·θd + Kv·θ̇d + Î·θ̈d: Eq. 5, summed in another order.
    controller = PdFeedforwardController(kp=KP, kv=KV, inertia_hat=I_HAT, period=1e-3)
    context = controller.CreateDefaultContext()
    rng = np.random.default_rng(5)
    for _ in range(200):
        q, v, qd, vd = rng.normal(size=4) * [3, 40, 3, 40]
        ad = rng.normal() * 1e3
        fix_controller_inputs(controller, context, dict(arm_state=[q, v], desired=[qd, vd, ad]))
        scale = abs(I_HAT * ad) + KP * (abs(q) + abs(qd)) + KV * (abs(v) + abs(vd))
        assert controller.calc_torque(context) == pytest.approx(
            I_HAT * ad - KP * (q - qd) - KV * (v - vd), abs=4e-16 * scale)


def test_controller_is_drakes_blocks_alone():
    leaves = PdFeedforwardController(kp=KP, kv=KV, inertia_hat=I_HAT).GetSystems()
    assert {s.get_name(): type(s).__name__ for s in leaves} == {
        "inputs": "Multiplexer", "eq5": "AffineSystem"}
    assert all(type(s).__module__.startswith("pydrake.") for s in leaves)


def test_controller_output_is_held_state(controller):
    controller, context = controller
    # Zero before the first update, whatever the inputs.
    assert_allclose(controller.torque_port.Eval(context), [0.0])
    update = controller.EvalUniquePeriodicDiscreteUpdate(context)
    assert_allclose(update.get_vector(0).value(), [TORQUE], atol=1e-12)
    assert_allclose(controller.torque_port.Eval(context), [0.0])  # the Context is untouched
    simulator = Simulator(controller, context)
    advance_past(simulator, 0.0)
    assert_allclose(controller.torque_port.Eval(context), [TORQUE], atol=1e-12)


def test_controller_is_a_periodic_discrete_update_at_its_period():
    controller = PdFeedforwardController(kp=KP, kv=KV, inertia_hat=I_HAT, period=2e-3)
    timing = controller.GetUniquePeriodicDiscreteUpdateAttribute()
    assert timing is not None
    assert (timing.period_sec(), timing.offset_sec()) == (2e-3, 0.0)
    assert controller.period == 2e-3


def test_controller_holds_torque_between_samples(controller):
    controller, context = controller
    simulator = Simulator(controller, context)
    simulator.AdvanceTo(0.3e-3)  # the sample at t = 0 computed T = 0.4
    assert_allclose(controller.torque_port.Eval(context), [TORQUE], atol=1e-12)
    fix_controller_inputs(controller, context, INPUTS_2)  # the inputs change at 0.3 ms ...
    simulator.AdvanceTo(0.9e-3)
    assert_allclose(controller.torque_port.Eval(context), [TORQUE], atol=1e-12)  # ... held
    advance_past(simulator, 1e-3)  # the sample at 1 ms picks up the new inputs
    assert_allclose(controller.torque_port.Eval(context), [TORQUE_2], atol=1e-12)


# -- QuadraticDrag ------------------------------------------------------------------------
# ½·ρ·Cd·π·r² = 0.5 · 1.2 · 0.47 · π · 0.02² = 0.282 · 4e-4 · π = 3.5437e-4 kg/m.
HALF_RHO_CD_A = 3.5437165e-4
V_BALL = np.array([3.0, 0.0, 4.0])  # |v| = 5 m/s
# F = −3.5437e-4 · 5 · (3, 0, 4) = (−5.3156e-3, 0, −7.0874e-3) N.
F_BALL = np.array([-5.3155748e-3, 0.0, -7.0874330e-3])
COEFFICIENTS = dict(air_density=1.2, drag_coefficient=0.47, radius=0.02)


def test_drag_force_by_hand():
    assert 0.5 * 1.2 * 0.47 * math.pi * 0.02**2 == pytest.approx(HALF_RHO_CD_A, rel=1e-7)
    F = drag_force(V_BALL, **COEFFICIENTS)
    assert_allclose(F, F_BALL, rtol=1e-7, atol=1e-12)
    # Opposite the velocity, and quadratic in speed.
    assert np.dot(F, V_BALL) / (np.linalg.norm(F) * 5.0) == pytest.approx(-1.0)
    assert_allclose(drag_force(2 * V_BALL, **COEFFICIENTS), 4 * F_BALL, rtol=1e-7)
    assert_allclose(drag_force(np.zeros(3), **COEFFICIENTS), np.zeros(3))


def forces_after_one_update(v, *, body_index=7):
    drag = QuadraticDrag(body_index=BodyIndex(body_index), state_view=BALL_STATE, period=1e-3,
                         **COEFFICIENTS)
    context = drag.CreateDefaultContext()
    # Orientation, position and spin are non-zero so that reading the wrong slice shows.
    drag.ball_state_port.FixValue(context, ball_state([1.0, 2.0, -0.5], v))
    (before,) = drag.spatial_forces_port.Eval(context)
    assert_allclose(before.F_Bq_W.get_coeffs(), np.zeros(6))  # zero before the first update
    assert_allclose(drag.calc_force(context), drag_force(np.asarray(v), **COEFFICIENTS))
    advance_past(Simulator(drag, context), 0.0)
    return drag.spatial_forces_port.Eval(context)


def test_drag_output_after_one_update():
    forces = forces_after_one_update(V_BALL)
    assert len(forces) == 1
    (applied,) = forces
    assert int(applied.body_index) == 7
    assert_allclose(applied.p_BoBq_B, np.zeros(3))
    assert_allclose(applied.F_Bq_W.rotational(), np.zeros(3))
    assert_allclose(applied.F_Bq_W.translational(), F_BALL, rtol=1e-7, atol=1e-12)


def test_drag_is_zero_at_rest():
    (applied,) = forces_after_one_update(np.zeros(3), body_index=2)
    assert int(applied.body_index) == 2
    assert_allclose(applied.F_Bq_W.get_coeffs(), np.zeros(6))


# -- Synthetic contact results ------------------------------------------------------------
class ContactScene:
    """A tiny plant whose contact results a test can set by placing the ball.

    The plate is the real plate's box (0.2 × 1.5 × 4 m, its face at x = 5.75 m, spanning
    z ∈ [−2.5, 1.5]); the link is a 10 cm cube at the origin.
    """

    def __init__(self):
        builder = DiagramBuilder()
        # Continuous, so the contact results are computed from the state as it is set; a
        # discrete plant's are sampled at its steps and are empty before the first one.
        plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
        plant.set_contact_model(ContactModel.kPoint)
        props = ProximityProperties()
        AddContactMaterial(dissipation=2.0, point_stiffness=2000.0,
                           friction=CoulombFriction(0.5, 0.5), properties=props)
        self.ball = plant.AddRigidBody("ball", SpatialInertia.SolidSphereWithMass(0.02, R))
        self.plate = plant.AddRigidBody("plate",
                                        SpatialInertia.SolidBoxWithMass(50, 0.2, 1.5, 4.0))
        self.link = plant.AddRigidBody("link", SpatialInertia.SolidBoxWithMass(1.0, 0.1, 0.1, 0.1))
        plant.RegisterCollisionGeometry(self.ball, RigidTransform(), Sphere(R), "ball", props)
        plant.RegisterCollisionGeometry(self.plate, RigidTransform([0.1, 0, -0.5]),
                                        Box(0.2, 1.5, 4.0), "plate", props)
        plant.RegisterCollisionGeometry(self.link, RigidTransform(), Box(0.1, 0.1, 0.1),
                                        "link", props)
        plant.WeldFrames(plant.world_frame(), self.plate.body_frame(), RigidTransform([FACE, 0, 0]))
        plant.WeldFrames(plant.world_frame(), self.link.body_frame(), RigidTransform())
        plant.Finalize()
        self.plant = plant
        self.diagram = builder.Build()
        self._contexts = []  # ContactResults refer to their plant; keep what made them alive

    def contact_results(self, ball_position) -> AbstractValue:
        context = self.diagram.CreateDefaultContext()
        self._contexts.append(context)
        plant_context = self.plant.GetMyMutableContextFromRoot(context)
        self.plant.SetFreeBodyPose(plant_context, self.ball, RigidTransform(ball_position))
        return AbstractValue.Make(
            self.plant.get_contact_results_output_port().Eval(plant_context))


@pytest.fixture(scope="module")
def scene():
    return ContactScene()


def test_contact_scene(scene):
    # The ball 1 mm into the plate's face, into the link's top, and in free air.
    on_plate = scene.contact_results([FACE - R + 1e-3, 0, -0.9]).get_value()
    assert on_plate.num_point_pair_contacts() == 1
    info = on_plate.point_pair_contact_info(0)
    bodies = {int(info.bodyA_index()), int(info.bodyB_index())}
    assert bodies == {int(scene.ball.index()), int(scene.plate.index())}
    # The contact point is midway between the two deepest points (FACE + 1 mm, −0.9) and
    # (FACE, −0.9): (FACE + 0.5 mm, 0, −0.9).
    assert_allclose(info.contact_point(), [FACE + 0.5e-3, 0, -0.9], atol=1e-9)
    on_link = scene.contact_results([0, 0, 0.05 + R - 1e-3]).get_value()
    assert on_link.num_point_pair_contacts() == 1
    assert scene.contact_results([3.0, 0, 0]).get_value().num_point_pair_contacts() == 0


# -- PlateImpactMonitor -------------------------------------------------------------------
SIGMA = 0.01
# The last free-flight frame, at t = 0: x = 5.725, z = −0.85, vx = 5, vz = −3.
FRAME = dict(p=[5.725, 0.0, -0.85], v=[5.0, 0.0, -3.0])
# It touches at x = FACE − r = 5.73: τ = (5.75 − 0.02 − 5.725)/5 = 1 ms, and
# z = −0.85 + (−3)(0.001) − ½·9.81·0.001² = −0.85 − 0.003 − 4.905e-6 = −0.853004905 m.
Z_TOUCH = -0.853004905
NOISE = 1.5  # z_measured = z_true + σ·n = −0.853004905 + 0.015 = −0.838004905 m
# At the next frame (t = 1 ms) the ball is 1 mm into the plate, its centre 2 mm lower.
CONTACT = dict(p=[FACE - R + 1e-3, 0.0, -0.856], v=[5.0, 0.0, -3.01])


@pytest.fixture
def monitor(scene):
    monitor = PlateImpactMonitor(ball_body=scene.ball.index(), plate_body=scene.plate.index(),
                                 state_view=BALL_STATE, plate_face_x=FACE, ball_radius=R, camera_sigma=SIGMA,
                                 gravity=G, period=1e-3, floor_z=-3.0)
    context = monitor.CreateDefaultContext()
    monitor.camera_noise_port.FixValue(context, [NOISE])
    return monitor, context


def fix_monitor_inputs(monitor, context, scene, *, p, v, contact_at=None):
    monitor.ball_state_port.FixValue(context, ball_state(p, v))
    monitor.contact_results_port.FixValue(
        context, scene.contact_results(p if contact_at is None else contact_at))


def monitor_state(monitor, context):
    return context.get_discrete_state(0).CopyToVector()


def test_touch_height_by_hand(monitor):
    monitor, _ = monitor
    assert monitor.touch_height(x=5.725, z=-0.85, vx=5.0, vz=-3.0) == pytest.approx(
        Z_TOUCH, abs=1e-12)
    # τ = (5.73 − 5.70)/2 = 15 ms: z = 0.1 + 1·0.015 − 4.905·0.015² = 0.113896375 m.
    assert monitor.touch_height(x=5.70, z=0.1, vx=2.0, vz=1.0) == pytest.approx(
        0.113896375, abs=1e-12)
    assert np.isnan(monitor.touch_height(x=5.7, z=0.0, vx=0.0, vz=0.0))


def test_monitor_flying_stores_the_frame(monitor, scene):
    monitor, context = monitor
    assert monitor.read(context)["status"] == Impact.FLYING
    fix_monitor_inputs(monitor, context, scene, **FRAME)
    x = ImpactState(monitor.EvalUniquePeriodicDiscreteUpdate(context).get_vector(0).CopyToVector())
    assert x.status == Impact.FLYING
    assert_allclose([x.t_prev, x.x_prev, x.z_prev, x.vx_prev, x.vz_prev],
                    [0.0, 5.725, -0.85, 5.0, -3.0])
    assert np.all(np.isnan([x.t_hit, x.z_true, x.z_measured, x.contact_z]))


def test_monitor_ignores_the_ball_touching_the_link(monitor, scene):
    monitor, context = monitor
    fix_monitor_inputs(monitor, context, scene, p=[1.0, 0, 0], v=[5.0, 0, 3.0],
                       contact_at=[0, 0, 0.05 + R - 1e-3])
    status = advance_past(Simulator(monitor, context), 0.0)
    assert status.reason() == status.reason().kReachedBoundaryTime
    assert monitor.read(context)["status"] == Impact.FLYING


def test_monitor_hit_interpolates_the_last_frame(monitor, scene):
    monitor, context = monitor
    simulator = Simulator(monitor, context)
    fix_monitor_inputs(monitor, context, scene, **FRAME)
    advance_past(simulator, 0.0)
    assert monitor.read(context)["status"] == Impact.FLYING
    fix_monitor_inputs(monitor, context, scene, **CONTACT)
    status = advance_past(simulator, 1e-3)
    assert status.reason() == status.reason().kReachedTerminationCondition
    assert status.system() is monitor
    assert "hit the plate" in status.message()
    assert context.get_time() == pytest.approx(1e-3)  # it stopped at the hit sample
    impact = monitor.read(context)
    assert impact["status"] == Impact.HIT
    assert impact["t"] == pytest.approx(1e-3)
    assert impact["z_true"] == pytest.approx(Z_TOUCH, abs=1e-12)
    assert impact["z_measured"] == pytest.approx(-0.838004905, abs=1e-12)
    assert impact["contact_z"] == pytest.approx(-0.856, abs=1e-9)  # the contact point's z
    # Once ended, another sample changes nothing and ends the simulation again.
    before = monitor_state(monitor, context)
    status = Simulator(monitor, context).AdvanceTo(3.5e-3)
    assert status.reason() == status.reason().kReachedTerminationCondition
    assert "ended" in status.message()
    assert_allclose(monitor_state(monitor, context), before, equal_nan=True)


def test_monitor_hit_without_a_previous_frame_uses_the_contact_point(monitor, scene):
    monitor, context = monitor
    fix_monitor_inputs(monitor, context, scene, **CONTACT)
    status = advance_past(Simulator(monitor, context), 0.0)
    assert status.reason() == status.reason().kReachedTerminationCondition
    impact = monitor.read(context)
    assert impact["status"] == Impact.HIT
    assert impact["z_true"] == pytest.approx(-0.856, abs=1e-9)
    assert impact["z_measured"] == pytest.approx(-0.856 + SIGMA * NOISE, abs=1e-9)


@pytest.mark.parametrize("p", [
    [FACE + 0.01, 0.0, 2.0],  # past the plate's plane, above its top edge (z = 1.5)
    [3.0, 0.0, -3.1],  # below the floor
], ids=["beyond_plate", "below_floor"])
def test_monitor_miss(monitor, scene, p):
    monitor, context = monitor
    fix_monitor_inputs(monitor, context, scene, p=p, v=[5.0, 0, -3.0])
    assert scene.contact_results(p).get_value().num_point_pair_contacts() == 0
    simulator = Simulator(monitor, context)
    context.SetTime(0.004)  # so the sample at t = 4 ms is the first one
    status = advance_past(simulator, 0.004)
    assert status.reason() == status.reason().kReachedTerminationCondition
    assert "missed" in status.message()
    impact = monitor.read(context)
    assert impact["status"] == Impact.MISSED
    assert impact["t"] == pytest.approx(0.004)
    assert np.isnan(impact["z_true"]) and np.isnan(impact["z_measured"])


# -- ReleaseDetector ----------------------------------------------------------------------
# The seat from sdf/make_arm.py: ring radius a = 0.0175 + 0.003 = 0.0205 m, the seat
# d = √(0.023² − 0.0205²) = √1.0875e-4 = 0.0104283 m off the ring plane z = −0.01, so
# seat_in_link = (L, 0, −0.0204283), L = 164 mm.
SEAT_Z = -0.01 - 0.0104283268
L = LINK_LENGTH
SEAT = np.array([L, 0.0, SEAT_Z])


def test_the_arm_models_seat_frame_is_the_seat_by_hand():
    plant = MultibodyPlant(0.0)
    (arm,) = make_parser(plant).AddModelsFromUrl("package://throwing/arm.sdf")
    plant.Finalize()
    frame = plant.GetFrameByName(SEAT_FRAME, arm)
    assert frame.body().name() == "link"
    assert round(L * 1000) == 164
    assert_allclose(frame.GetFixedPoseInBodyFrame().translation(), SEAT, atol=1e-9)


@pytest.fixture
def detector(scene):
    detector = ReleaseDetector(ball_body=scene.ball.index(), link_body=scene.link.index(),
                               seat_in_link=SEAT, swing_axis_in_link=[0.0, -1.0, 0.0],
                               period=1e-3, release_distance=0.05, deadline=10.0)
    return detector, detector.CreateDefaultContext()


def link_pose(q: float, psi: float = 0.0) -> RigidTransform:
    """The link turned by q about the shoulder's −y, on a base yawed by ψ about +z."""
    return RigidTransform(RotationMatrix.MakeZRotation(psi) @ RotationMatrix.MakeYRotation(-q))


def seat_at(q: float, psi: float = 0.0) -> np.ndarray:
    return link_pose(q, psi).multiply(SEAT)


def fix_detector_inputs(detector, context, scene, *, q, p, v, touching, psi=0.0):
    """The shoulder at q (on a base yawed by ψ), the ball at p moving at v, spinning."""
    detector.arm_state_port.FixValue(context, [q, -40.0])
    poses = [RigidTransform([7.0, 8.0, 9.0])] * scene.plant.num_bodies()  # the others: far off
    velocities = [SpatialVelocity([1.0, 2.0, 3.0], [4.0, 5.0, 6.0])] * scene.plant.num_bodies()
    poses[int(scene.link.index())] = link_pose(q, psi)
    poses[int(scene.ball.index())] = RigidTransform(RotationMatrix(RollPitchYaw(0.4, 0.5, 0.6)), p)
    velocities[int(scene.ball.index())] = SpatialVelocity(W_SPIN, v)
    velocities[int(scene.link.index())] = SpatialVelocity([0.0, 40.0, 0.0], [9.0, 9.0, 9.0])
    detector.body_poses_port.FixValue(context, poses)
    detector.body_spatial_velocities_port.FixValue(context, velocities)
    # Touching: the ball 1 mm into the link's top face; otherwise in free air.
    detector.contact_results_port.FixValue(
        context, scene.contact_results([0, 0, 0.05 + R - 1e-3] if touching else [3.0, 0, 0]))


def test_seat_by_hand():
    # The joint turns about −y: x_W = cos q·x − sin q·z, z_W = sin q·x + cos q·z.
    # q = 90°: (−z, 0, x) = (0.0204283, 0, L); q = 180°: (−x, 0, −z); q = 0: as in the link.
    assert_allclose(seat_at(90 * DEG), [-SEAT_Z, 0, L], atol=1e-12)
    assert_allclose(seat_at(180 * DEG), [-L, 0, -SEAT_Z], atol=1e-12)
    assert_allclose(seat_at(0.0), SEAT, atol=1e-12)
    # Yawed by 90° about +z: (x, y) → (−y, x).
    assert_allclose(seat_at(90 * DEG, 90 * DEG), [0, -SEAT_Z, L], atol=1e-12)


@pytest.mark.parametrize("psi", [0.0, 30 * DEG, -100 * DEG])
def test_the_seat_and_the_swing_plane_turn_with_the_link(detector, scene, psi):
    detector, context = detector
    q = 90 * DEG
    # At the seat (−SEAT_Z, 0, L) yawed by ψ: distance 0; 3 cm above it (along the world's z,
    # in the swing plane whatever ψ): 0.03; 3 cm across the swing plane: 0.03 too.
    across = np.array([-math.sin(psi), math.cos(psi), 0.0])
    for offset, distance in [(np.zeros(3), 0.0), (np.array([0, 0, 0.03]), 0.03),
                             (0.03 * across, 0.03)]:
        p = RotationMatrix.MakeZRotation(psi) @ np.array([-SEAT_Z, 0, L]) + offset
        fix_detector_inputs(detector, context, scene, q=q, psi=psi, p=p, v=[0, 0, 0],
                            touching=False)
        assert detector.seat_distance(context) == pytest.approx(distance, abs=1e-12)
    # A velocity (3, 0, 4) in the yawed swing plane flies atan2(4, 3) = 53.130° above its
    # horizontal; a sideways part (across the plane) does not change that angle.
    for v_plane in ([3.0, 0.0, 4.0], [3.0, 2.5, 4.0]):
        v = RotationMatrix.MakeZRotation(psi) @ np.array(v_plane)
        assert detector.flight_angle(context, v) == pytest.approx(math.radians(53.130102354),
                                                                   rel=1e-9)
    # Straight back along the plane, rising: 180° − 53.130°.
    v = RotationMatrix.MakeZRotation(psi) @ np.array([-3.0, 0.0, 4.0])
    assert detector.flight_angle(context, v) == pytest.approx(math.radians(126.869897646),
                                                               rel=1e-9)


def test_the_detector_reads_the_robots_own_seat_frame():
    # The m = 2 robot's plant, yawed and pitched: its body poses put the ball, placed at the
    # SDF frame ball_seat, at distance 0 from the detector's seat; 4 cm up, at 0.04.
    import yaml

    from diagrams.throw.plant import add_robot_plant
    from diagrams.throw.scenario import load_scenario
    scenario = load_scenario(data=yaml.safe_dump({"target": {"commands": 2, "lateral": 0.3}}))
    robot = add_robot_plant(DiagramBuilder(), scenario)
    plant = robot.plant
    assert_allclose(robot.swing_axis_in_link, [0.0, -1.0, 0.0], atol=0)  # the SDF's axis
    assert_allclose(robot.seat_in_link, SEAT, atol=1e-9)
    detector = ReleaseDetector(ball_body=robot.ball_body.index(), link_body=robot.link_body.index(),
                               seat_in_link=robot.seat_in_link,
                               swing_axis_in_link=robot.swing_axis_in_link)
    context = detector.CreateDefaultContext()
    plant_context = plant.CreateDefaultContext()
    for q, psi in [(225 * DEG, 0.0), (140 * DEG, 20 * DEG), (60 * DEG, -35 * DEG)]:
        robot.shoulder.set_angle(plant_context, q)
        robot.yaw.set_angle(plant_context, psi)
        seat = plant.GetFrameByName(SEAT_FRAME).CalcPoseInWorld(plant_context).translation()
        assert_allclose(seat, seat_at(q, psi), atol=1e-15)
        for up, distance in [(0.0, 0.0), (0.04, 0.04)]:
            plant.SetFreeBodyPose(plant_context, robot.ball_body,
                                  RigidTransform(seat + [0.0, 0.0, up]))
            detector.body_poses_port.FixValue(
                context, plant.get_body_poses_output_port().Eval(plant_context))
            assert detector.seat_distance(context) == pytest.approx(distance, abs=1e-15)
        # The swing plane's horizontal is (cos ψ, sin ψ, 0): a ball moving along it at 45°.
        v = np.array([math.cos(psi), math.sin(psi), 1.0])
        assert detector.flight_angle(context, v) == pytest.approx(math.pi / 4, rel=1e-12)


@pytest.mark.parametrize("psi", [0.0, 30 * DEG], ids=["m1", "yawed"])
def test_release_sequence(detector, scene, psi):
    detector, context = detector
    simulator = Simulator(detector, context)
    assert detector.read(context)["phase"] == Release.SEATED
    up = np.array([0.0, 0.0, 1.0])
    Rz = RotationMatrix.MakeZRotation(psi)  # the base yawed by ψ: the same release

    # t = 0: in contact, at the seat.
    q = 200 * DEG
    fix_detector_inputs(detector, context, scene, q=q, p=seat_at(q, psi),
                        v=Rz @ np.array([1.0, 0, -2.0], dtype=float), touching=True, psi=psi)
    advance_past(simulator, 0.0)
    assert detector.read(context)["phase"] == Release.SEATED
    assert ReleaseState(context.get_discrete_state(0).CopyToVector()).had_contact == 1.0

    # t = 1 ms: first sample without contact, 1 cm from the seat. It records θ = 140°,
    # |v| = |(3, 0, 4)| = 5 m/s and the flight angle atan2(4, 3) = 53.130°.
    q = 140 * DEG
    fix_detector_inputs(detector, context, scene, q=q, p=seat_at(q, psi) + 0.01 * up,
                        v=Rz @ np.array([3.0, 0, 4.0], dtype=float), touching=False, psi=psi)
    advance_past(simulator, 1e-3)
    release = detector.read(context)
    assert release["phase"] == Release.LEAVING
    assert_allclose([release["t"], release["angle"], release["speed"], release["flight_angle"]],
                    [1e-3, 140 * DEG, 5.0, math.radians(53.130102354)], rtol=1e-9)

    # t = 2 ms: still 3 cm (< 5 cm) from the seat, faster: leaving, the record unchanged.
    q = 139 * DEG
    fix_detector_inputs(detector, context, scene, q=q, p=seat_at(q, psi) + 0.03 * up,
                        v=Rz @ np.array([6.0, 0, 8.0], dtype=float), touching=False, psi=psi)
    advance_past(simulator, 2e-3)
    assert detector.read(context)["phase"] == Release.LEAVING
    assert detector.read(context)["speed"] == pytest.approx(5.0)

    # t = 3 ms: 6 cm from the seat: released, with the first no-contact sample's values.
    q = 138 * DEG
    fix_detector_inputs(detector, context, scene, q=q, p=seat_at(q, psi) + 0.06 * up,
                        v=Rz @ np.array([6.0, 0, 8.0], dtype=float), touching=False, psi=psi)
    status = advance_past(simulator, 3e-3)
    assert status.reason() == status.reason().kReachedBoundaryTime  # a release does not stop
    release = detector.read(context)
    assert release["phase"] == Release.RELEASED
    assert_allclose([release["t"], release["angle"], release["speed"]],
                    [1e-3, 140 * DEG, 5.0], rtol=1e-9)

    # Afterwards nothing changes, even back in contact.
    before = context.get_discrete_state(0).CopyToVector()
    fix_detector_inputs(detector, context, scene, q=q, p=seat_at(q, psi),
                        v=Rz @ np.array([0, 0, 0], dtype=float), touching=True, psi=psi)
    advance_past(simulator, 4e-3)
    assert_allclose(context.get_discrete_state(0).CopyToVector(), before)


def test_release_candidate_cleared_by_a_bounce(detector, scene):
    detector, context = detector
    simulator = Simulator(detector, context)
    q = 150 * DEG
    seat = seat_at(q)
    for t, touching, v in [(0.0, True, [1, 0, 1]), (1e-3, False, [3, 0, 4]),
                           (2e-3, True, [2, 0, 2]), (3e-3, False, [0, 0, 2])]:
        fix_detector_inputs(detector, context, scene, q=q, p=seat, v=v, touching=touching)
        advance_past(simulator, t)
    # The candidate at 1 ms was cleared by the contact at 2 ms; the one at 3 ms is recorded:
    # |v| = 2 m/s, straight up (90°).
    release = detector.read(context)
    assert release["phase"] == Release.LEAVING
    assert_allclose([release["t"], release["speed"], release["flight_angle"]],
                    [3e-3, 2.0, math.pi / 2], rtol=1e-9)


def test_release_deadline_never(detector, scene):
    detector, context = detector
    detector.set_deadline(context, 1.5e-3)
    q = 225 * DEG
    fix_detector_inputs(detector, context, scene, q=q, p=seat_at(q),
                        v=[0, 0, 0], touching=True)
    simulator = Simulator(detector, context)
    status = simulator.AdvanceTo(1.2e-3)  # samples at 0 and 1 ms: before the deadline
    assert status.reason() == status.reason().kReachedBoundaryTime
    assert detector.read(context)["phase"] == Release.SEATED
    status = advance_past(simulator, 2e-3)  # the sample at 2 ms is past it
    assert status.reason() == status.reason().kReachedTerminationCondition
    assert status.system() is detector
    assert "never left" in status.message()
    assert context.get_time() == pytest.approx(2e-3)
    assert detector.read(context)["phase"] == Release.NEVER


def test_release_never_without_any_contact(detector, scene):
    # A ball that never touched the link is not "released" by being away from it.
    detector, context = detector
    detector.set_deadline(context, 2.5e-3)
    fix_detector_inputs(detector, context, scene, q=0.0, p=[1.0, 0, 1.0], v=[3, 0, 4],
                        touching=False)
    status = advance_past(Simulator(detector, context), 3e-3)
    assert status.reason() == status.reason().kReachedTerminationCondition
    assert detector.read(context)["phase"] == Release.NEVER
    assert np.isnan(detector.read(context)["speed"])


# ---------------------------------------------------------------------------------------
# The lateral half of the m = 2 task's sensing and physics: cross-wind in the drag (with no
# wind, the still-air force bit for bit) and the plate monitor's lateral reading.
# ---------------------------------------------------------------------------------------
def test_drag_on_the_velocity_relative_to_the_air_by_hand():
    # v = (3, 0, 0) m/s in a wind w = (0, −4, 0) m/s: u = v − w = (3, 4, 0), |u| = 5,
    # F = −3.5437e-4 · 5 · (3, 4, 0) N.
    F = drag_force([3.0, 0.0, 0.0], wind=[0.0, -4.0, 0.0], **COEFFICIENTS)
    assert_allclose(F, -3.5437165e-4 * 5 * np.array([3.0, 4.0, 0.0]), rtol=1e-7)
    assert F[1] < 0  # the wind blowing toward −y pushes the ball toward −y
    # A ball moving with the air feels no drag.
    assert_allclose(drag_force([1.0, 2.0, 3.0], wind=[1.0, 2.0, 3.0], **COEFFICIENTS), 0.0)


@pytest.mark.parametrize("v", [[3.0, 0.1, 4.0], [-0.3, 1e-9, 7.123456789]])
def test_still_air_is_bit_identical(v):
    still = QuadraticDrag(body_index=BodyIndex(7), state_view=BALL_STATE, period=1e-3,
                          **COEFFICIENTS)
    zero = QuadraticDrag(body_index=BodyIndex(7), state_view=BALL_STATE, period=1e-3,
                         wind=[0.0, 0.0, 0.0], **COEFFICIENTS)
    windy = QuadraticDrag(body_index=BodyIndex(7), state_view=BALL_STATE, period=1e-3,
                          wind=[0.0, 2.0, 0.0], **COEFFICIENTS)
    forces = []
    for drag in (still, zero, windy):
        context = drag.CreateDefaultContext()
        drag.ball_state_port.FixValue(context, ball_state([1.0, 2.0, -0.5], v))
        forces.append(drag.calc_force(context))
    assert np.array_equal(forces[0], forces[1]) and still.wind is None
    assert np.array_equal(drag_force(np.asarray(v), wind=[0.0, 0.0, 0.0], **COEFFICIENTS),
                          drag_force(np.asarray(v), **COEFFICIENTS))
    assert_allclose(forces[2], drag_force(v, wind=[0.0, 2.0, 0.0], **COEFFICIENTS), rtol=1e-14)


@pytest.mark.parametrize("lateral", [False, True])
def test_monitor_reads_the_lateral_hit(scene, lateral):
    # The last frame at y = 0.3 m moving at vy = 2 m/s: τ = 1 ms, so y = 0.302 m; the
    # lateral camera (m = 2) reads 0.302 + 0.02 · (−0.5) = 0.292 m.
    monitor = PlateImpactMonitor(ball_body=scene.ball.index(), plate_body=scene.plate.index(),
                                 state_view=BALL_STATE, plate_face_x=FACE, ball_radius=R, camera_sigma=SIGMA,
                                 gravity=G, period=1e-3, floor_z=-3.0,
                                 lateral_sigma=0.02 if lateral else None)
    context = monitor.CreateDefaultContext()
    monitor.camera_noise_port.FixValue(context, [NOISE])
    assert (monitor.lateral_noise_port is not None) == lateral
    if lateral:
        monitor.lateral_noise_port.FixValue(context, [-0.5])
    assert monitor.touch_lateral(x=5.725, y=0.3, vx=5.0, vy=2.0) == pytest.approx(0.302)
    simulator = Simulator(monitor, context)
    frame = dict(p=[5.725, 0.3, -0.85], v=[5.0, 2.0, -3.0])
    fix_monitor_inputs(monitor, context, scene, **frame)
    advance_past(simulator, 0.0)
    x = ImpactState(context.get_discrete_state(0).CopyToVector())
    assert (x.y_prev, x.vy_prev) == (0.3, 2.0)
    fix_monitor_inputs(monitor, context, scene, p=[FACE - R + 1e-3, 0.302, -0.856],
                       v=[5.0, 2.0, -3.01])
    advance_past(simulator, 1e-3)
    impact = monitor.read(context)
    assert impact["status"] == Impact.HIT
    assert impact["z_true"] == pytest.approx(Z_TOUCH, abs=1e-12)
    assert impact["y_true"] == pytest.approx(0.302, abs=1e-12)
    if lateral:
        assert impact["y_measured"] == pytest.approx(0.292, abs=1e-12)
    else:
        assert np.isnan(impact["y_measured"])

