"""The juggling robot as one Drake Diagram: paddle, ball, servo, camera, monitor, drag.

``build_juggle_diagram(scenario)`` parses ``sdf/paddle.sdf`` (a 0.30 m paddle on a vertical
stroke and two tilts) and ``sdf/tennis_ball.sdf`` into a *continuous* MultibodyPlant with
point contact (the bounce's restitution comes from the ball's Hunt–Crossley dissipation; a
discrete plant damps it), and wires the paddle's servo (``systems.juggle.paddle_servo``), the camera
(``systems.juggle.ball_camera``) with its seeded noise, the hit monitor (``systems.juggle.hit_monitor``), and
the throw's air drag (``systems.drag.QuadraticDrag``); with a Meshcat (a replay), a
visualizer and a logger of the ball's state, both at the camera's instants, so that the
integrator's steps, and the numbers, stay those of the juggle without. ``make_juggle_simulator`` applies the
scenario's ``SimulatorConfig`` (an error-controlled integrator; its max step must stay short
of the contact, or the ball is stepped through the paddle). ``set_juggle_initial_state`` puts
the paddle at home and the ball at rest above it.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.common import RandomDistribution
from pydrake.geometry import (
    Meshcat,
)
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlantConfig
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, RandomSource

from diagrams.juggle.scenario import JuggleScenario
from diagrams.replay_page import add_recording
from sdf import make_parser
from systems.body_state import body_state_view
from systems.contacts import set_contact_material
from systems.drag import QuadraticDrag
from systems.juggle.ball_camera import BallCamera
from systems.juggle.hit_monitor import HitMonitor
from systems.juggle.paddle_servo import JOINTS, make_paddle_servo

SURFACE_FRAME = "paddle_surface"


@dataclasses.dataclass
class JuggleDiagram:
    """The built Diagram and the named parts a juggle sets or reads."""

    diagram: object
    plant: object
    scene_graph: object
    paddle: object  # ModelInstanceIndex
    ball: object  # ModelInstanceIndex
    ball_body: object
    joints: list  # the stroke and the two tilts, in the servo's order
    servo: object  # the paddle_servo Diagram (its TrajectorySource "plan")
    camera: BallCamera
    camera_noise: RandomSource
    monitor: HitMonitor
    camera_log: object  # VectorLogSink of the camera's frames
    drag: QuadraticDrag | None
    ball_radius: float  # [m], from the ball's collision sphere
    surface_home: float  # the paddle surface's height with every joint at zero [m], from the SDF
    half_width: float  # half the paddle's side [m], from its collision box
    ball_state: object = None  # the namedview of the ball's state (systems.body_state)
    meshcat_visualizer: object = None  # only with a Meshcat (a replay)
    ball_log: object = None  # VectorLogSink of the ball's state, only with a Meshcat

    @property
    def z_plane(self) -> float:
        """The impact plane: the ball centre's height when it touches the paddle at home [m]."""
        return self.surface_home + self.ball_radius


def build_juggle_diagram(scenario: JuggleScenario, *, meshcat: Meshcat | None = None) -> JuggleDiagram:
    """Wires the juggling robot of the scenario (and a Meshcat visualizer, if given)."""
    truth, sim, servo_cfg, model = scenario.truth, scenario.simulation, scenario.servo, scenario.model
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(
        time_step=0.0, contact_model="point", stiction_tolerance=sim.stiction_tolerance), builder)
    plant.set_name("plant")
    scene_graph.set_name("scene_graph")
    parser = make_parser(plant)
    (paddle,) = parser.AddModelsFromUrl("package://throwing/paddle.sdf")
    (ball,) = parser.AddModelsFromUrl("package://throwing/tennis_ball.sdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", paddle), RigidTransform())
    ball_body = plant.GetBodyByName("ball", ball)
    paddle_body = plant.GetBodyByName("paddle", paddle)
    # The truth's contact: the ball's compliance and dissipation (the paddle is near rigid,
    # so the pair's series stiffness and combined dissipation are the ball's); one friction
    # on both, so the pair's is the truth's.
    friction = CoulombFriction(truth.ball_friction, truth.ball_friction)
    (ball_geometry,) = plant.GetCollisionGeometriesForBody(ball_body)
    set_contact_material(scene_graph, plant, ball_geometry, {
        "coulomb_friction": friction, "point_contact_stiffness": float(truth.ball_stiffness),
        "hunt_crossley_dissipation": float(truth.ball_dissipation)})
    (paddle_geometry,) = plant.GetCollisionGeometriesForBody(paddle_body)
    set_contact_material(scene_graph, plant, paddle_geometry, {"coulomb_friction": friction})
    inspector = scene_graph.model_inspector()
    ball_radius = float(inspector.GetShape(ball_geometry).radius())
    half_width = float(min(inspector.GetShape(paddle_geometry).width(),
                           inspector.GetShape(paddle_geometry).depth()) / 2)
    plant.Finalize()
    joints = [plant.GetJointByName(name, paddle) for name in JOINTS]
    starts = [plant.GetJointActuatorByName(name, paddle).input_start() for name in JOINTS]
    if starts != [0, 1, 2]:
        raise RuntimeError(f"the paddle's actuators are not in the servo's order: {starts}")
    surface_home = float(plant.GetFrameByName(SURFACE_FRAME, paddle).CalcPoseInWorld(
        plant.CreateDefaultContext()).translation()[2])

    servo = builder.AddSystem(make_paddle_servo(
        kp=[servo_cfg.stroke_kp, servo_cfg.tilt_kp, servo_cfg.tilt_kp],
        kv=[servo_cfg.stroke_kv, servo_cfg.tilt_kv, servo_cfg.tilt_kv],
        feedforward=[model.stroke_mass, model.tilt_inertia, model.tilt_inertia],
        limits=[truth.stroke_force_limit, truth.tilt_torque_limit, truth.tilt_torque_limit],
        encoder_offset=[0.0, truth.tilt_encoder_offset_x, truth.tilt_encoder_offset_y]))
    builder.Connect(plant.get_state_output_port(paddle), servo.get_input_port())
    builder.Connect(servo.get_output_port(), plant.get_actuation_input_port(paddle))

    ball_state = body_state_view(plant, ball_body, "BallState")
    period = 1.0 / sim.camera_rate
    noise = builder.AddNamedSystem("camera_noise", RandomSource(
        RandomDistribution.kGaussian, 3, period))
    camera = builder.AddNamedSystem("camera", BallCamera(sigma=truth.camera_noise_sigma,
                                                         state_view=ball_state, period=period))
    builder.Connect(plant.get_state_output_port(ball), camera.ball_state_port)
    builder.Connect(noise.get_output_port(0), camera.camera_noise_port)
    camera_log = LogVectorOutput(camera.frame_port, builder, period)
    camera_log.set_name("camera_log")
    monitor = builder.AddNamedSystem("hit_monitor", HitMonitor(
        z_plane=surface_home + ball_radius, reach=sim.reach, state_view=ball_state, period=period))
    builder.Connect(plant.get_state_output_port(ball), monitor.ball_state_port)

    drag = None
    if truth.drag:
        drag = builder.AddNamedSystem("drag", QuadraticDrag(
            body_index=ball_body.index(), state_view=ball_state, air_density=truth.air_density,
            drag_coefficient=truth.drag_coefficient, radius=ball_radius, period=sim.drag_period))
        builder.Connect(plant.get_state_output_port(ball), drag.ball_state_port)
        builder.Connect(drag.spatial_forces_port, plant.get_applied_spatial_force_input_port())
    # At the camera's period and offset: no instant the juggle without a Meshcat lacks.
    visualizer, ball_log = add_recording(builder, scene_graph, meshcat, plant.get_state_output_port(ball),
                                         publish_period=period, log_period=period, keep_scene=True)
    diagram = builder.Build()
    diagram.set_name("juggling_robot")
    return JuggleDiagram(diagram=diagram, plant=plant, scene_graph=scene_graph, paddle=paddle,
                         ball=ball, ball_body=ball_body, joints=joints, servo=servo, camera=camera,
                         camera_noise=noise, monitor=monitor, camera_log=camera_log, drag=drag,
                         ball_radius=ball_radius, surface_home=surface_home, half_width=half_width,
                         ball_state=ball_state, meshcat_visualizer=visualizer, ball_log=ball_log)


def simulator_config(scenario: JuggleScenario) -> SimulatorConfig:
    sim = scenario.simulation
    return SimulatorConfig(integration_scheme=sim.integration_scheme, accuracy=sim.accuracy,
                           max_step_size=sim.max_step_size, use_error_control=True)


def make_juggle_simulator(juggle: JuggleDiagram, scenario: JuggleScenario) -> Simulator:
    """A Simulator of the diagram with the scenario's integrator (``ApplySimulatorConfig``)."""
    simulator = Simulator(juggle.diagram)
    fresh_integrator(simulator, scenario)
    return simulator


def fresh_integrator(simulator: Simulator, scenario: JuggleScenario) -> None:
    """Gives the simulator a new integrator of the scenario's (``ApplySimulatorConfig`` builds
    one). An error-controlled integrator carries its next step's size from its last step, also
    across ``Simulator.Initialize``, so a juggle begun on a used simulator would step (and end,
    at round-off, 1e-15 m in the first incoming ball) otherwise than on a new one: a session's
    numbers would depend on the sessions run before it in the same process."""
    ApplySimulatorConfig(simulator_config(scenario), simulator)


def set_juggle_initial_state(juggle: JuggleDiagram, plant_context, scenario: JuggleScenario) -> None:
    """The truth's ball mass (a thin shell), the paddle at rest at home, the ball at rest at the
    drop point: ``drop_height`` above the impact plane, (drop_x, drop_y) from the centre."""
    sim = scenario.simulation
    plant = juggle.plant
    juggle.ball_body.SetSpatialInertiaInBodyFrame(plant_context, SpatialInertia.HollowSphereWithMass(
        scenario.truth.ball_mass, juggle.ball_radius))
    plant.SetPositions(plant_context, juggle.paddle, np.zeros(3))
    plant.SetVelocities(plant_context, juggle.paddle, np.zeros(3))
    plant.SetFreeBodyPose(plant_context, juggle.ball_body, RigidTransform(
        [sim.drop_x, sim.drop_y, juggle.z_plane + sim.drop_height]))
    plant.SetFreeBodySpatialVelocity(plant_context, juggle.ball_body, SpatialVelocity.Zero())
