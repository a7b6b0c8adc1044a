"""The throwing robot as one Drake Diagram: the memo's block diagram, wired.

``build_diagram(scenario)`` adds the robot's plant (``diagrams.throw.plant``) and wires it to the
trajectory source, the PD + feedforward servo, the motor's envelope, air drag, the release
detector, the camera's noise and the plate monitor, with loggers of the arm, the desired
trajectory and the servo's torque. ``build_flight_diagram(scenario)`` is the fast path's
second half: the ball's flight alone, with the same drag, camera noise and plate monitor.
``diagrams.graphviz`` exports a diagram.

The m = 2 robot (``target.commands: 2``) adds the yaw servo on the arm's turntable (the arm's
state split into the shoulder's [θ, θ̇] and the yaw's [ψ, ψ̇] by selector gains, the two
torques multiplexed into the arm's actuation) and a second camera noise source for the hit's
lateral reading, in both diagrams. The m = 1 diagram has none of these. The release detector
is the same on both arms: it reads the plant's body poses and velocities, so the seat and the
swing plane turn with the link whatever the joints above it.

The scenario's ``simulation.flight_model`` picks the drag and the plate's sensors:
``continuous``, the default (``systems.drag.continuous_drag``, a Drake block, on the plant's
applied generalized force; in the flight diagram a ``PlateContactWitness``, in the reference
path's throw diagram the monitor at every plant step), or ``sampled``
(``QuadraticDrag`` held between samples, ``PlateImpactMonitor`` every sample period;
``diagrams/scenarios/sampled.yaml``).
"""

from __future__ import annotations

import dataclasses

from pydrake.common import RandomDistribution
from pydrake.geometry import Meshcat
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, MatrixGain, Multiplexer, RandomSource

from diagrams.replay_page import add_recording
from diagrams.throw.plant import FlightPlant, RobotPlant, add_flight_plant, add_robot_plant, plate_box
from diagrams.throw.scenario import Scenario
from systems.drag import QuadraticDrag, continuous_drag
from systems.models.swing import END_ANGLE, START_ANGLE
from systems.throw.controller import PdFeedforwardController
from systems.throw.motor import make_motor
from systems.throw.plate_monitor import PlateContactWitness, PlateImpactMonitor
from systems.throw.release_detector import ReleaseDetector
from systems.throw.trajectory import QuinticTrajectory
from systems.throw.yaw_servo import YawServo

LOG_PERIOD = 1e-3  # the arm's and the desired trajectory's loggers [s]


@dataclasses.dataclass
class ThrowDiagram:
    """The built Diagram and the named systems inside it that a throw sets or reads."""

    diagram: object
    robot: RobotPlant
    trajectory: QuinticTrajectory
    controller: PdFeedforwardController
    release: ReleaseDetector
    camera_noise: RandomSource
    monitor: PlateImpactMonitor
    arm_log: object  # VectorLogSink of the arm's [θ, θ̇]
    desired_log: object  # VectorLogSink of [θd, θ̇d, θ̈d]
    torque_log: object  # VectorLogSink of the servo's commanded torque, at its samples
    drag: QuadraticDrag | None = None
    meshcat_visualizer: object = None
    ball_log: object = None  # VectorLogSink of the ball's state, only with a Meshcat (a replay)
    yaw_servo: YawServo | None = None  # m = 2 only
    lateral_noise: RandomSource | None = None  # m = 2 only: the lateral reading's unit Gaussian
    yaw_log: object = None  # m = 2 only: VectorLogSink of the yaw's true [ψ, ψ̇]
    block_drag: object = None  # the continuous flight model's drag (a SymbolicVectorSystem)
    arm_state: object = None  # the OutputPort of the shoulder's [θ, θ̇] (the plant's, m = 1)


def _add_drag(builder, scenario: Scenario, plant, ball, ball_body, radius, state_view):
    truth = scenario.truth
    drag = builder.AddNamedSystem("drag", QuadraticDrag(
        body_index=ball_body.index(), state_view=state_view, air_density=truth.air_density,
        drag_coefficient=truth.drag_coefficient, radius=radius,
        period=scenario.simulation.sample_period, wind=[0.0, truth.wind_y, 0.0]))
    builder.Connect(plant.get_state_output_port(ball), drag.ball_state_port)
    builder.Connect(drag.spatial_forces_port, plant.get_applied_spatial_force_input_port())
    return drag


def _add_continuous_drag(builder, scenario: Scenario, plant, ball, ball_body, radius,
                         state_view, *, continuous_plant: bool):
    """The drag as a Drake block on the plant's applied generalized force
    (``systems.drag.continuous_drag``; the flight model ``continuous``)."""
    truth = scenario.truth
    drag = builder.AddNamedSystem("drag", continuous_drag(
        state_view=state_view, velocity_start=ball_body.floating_velocities_start_in_v(),
        num_velocities=plant.num_velocities(), air_density=truth.air_density,
        drag_coefficient=truth.drag_coefficient, radius=radius, wind=[0.0, truth.wind_y, 0.0],
        continuous_plant=continuous_plant))
    builder.Connect(plant.get_state_output_port(ball), drag.get_input_port())
    builder.Connect(drag.get_output_port(), plant.get_applied_generalized_force_input_port())
    return drag


def _add_drags(builder, scenario: Scenario, plant, ball, ball_body, radius, state_view, *,
               continuous_plant: bool):
    """The truth's drag (if any) of the scenario's flight model: (the sampled model's
    ``QuadraticDrag`` or None, the continuous model's block or None)."""
    if not scenario.truth.drag:
        return None, None
    if scenario.simulation.flight_model == "continuous":
        return None, _add_continuous_drag(builder, scenario, plant, ball, ball_body, radius,
                                          state_view, continuous_plant=continuous_plant)
    return _add_drag(builder, scenario, plant, ball, ball_body, radius, state_view), None


def _add_monitor(builder, scenario: Scenario, plant, ball, ball_body, plate_body, radius,
                 state_view, *, period: float, witness_box=None):
    """The plate monitor and its camera noise sources (the lateral one only for m = 2): a
    ``PlateImpactMonitor`` sampled every period [s], or with ``witness_box`` (the plate's
    ``plate_box``) a ``PlateContactWitness``."""
    truth = scenario.truth
    lateral = scenario.target.commands == 2
    # One unit Gaussian per throw: the interval is longer than any throw, and the seed of the
    # noise source's random context picks the sample.
    noise = builder.AddNamedSystem("camera_noise", RandomSource(
        RandomDistribution.kGaussian, 1, 1e3))
    lateral_sigma = truth.camera_noise_sigma if lateral else None
    if witness_box is None:
        monitor = builder.AddNamedSystem("plate_monitor", PlateImpactMonitor(
            ball_body=ball_body.index(), plate_body=plate_body.index(), state_view=state_view,
            plate_face_x=scenario.target.plate_x, ball_radius=radius,
            camera_sigma=truth.camera_noise_sigma, period=period, lateral_sigma=lateral_sigma))
        builder.Connect(plant.get_contact_results_output_port(), monitor.contact_results_port)
    else:
        monitor = builder.AddNamedSystem("plate_monitor", PlateContactWitness(
            state_view=state_view, plate_box=witness_box, plate_face_x=scenario.target.plate_x,
            ball_radius=radius, camera_sigma=truth.camera_noise_sigma,
            lateral_sigma=lateral_sigma))
    builder.Connect(plant.get_state_output_port(ball), monitor.ball_state_port)
    builder.Connect(noise.get_output_port(0), monitor.camera_noise_port)
    lateral_noise = None
    if lateral:
        lateral_noise = builder.AddNamedSystem("lateral_noise", RandomSource(
            RandomDistribution.kGaussian, 1, 1e3))
        builder.Connect(lateral_noise.get_output_port(0), monitor.lateral_noise_port)
    return noise, monitor, lateral_noise


def _add_sensors(builder, scenario: Scenario, robot: RobotPlant, arm_state, *,
                 python: bool = True):
    """The throw diagram's sensors: the truth's drag, the release detector, the camera's noise
    sources and the plate monitor: (drag, block drag, release, camera noise, monitor, lateral
    noise). Without ``python`` only the continuous flight model's drag, a Drake block: the
    others are Python LeafSystems (or, the noise sources, read only by one)."""
    sim = scenario.simulation
    plant, ball = robot.plant, robot.ball
    if not python:
        block_drag = None
        if sim.flight_model == "continuous":
            _, block_drag = _add_drags(builder, scenario, plant, ball, robot.ball_body,
                                       robot.ball_radius, robot.ball_state, continuous_plant=False)
        return None, block_drag, None, None, None, None
    drag, block_drag = _add_drags(builder, scenario, plant, ball, robot.ball_body,
                                  robot.ball_radius, robot.ball_state, continuous_plant=False)

    release = builder.AddNamedSystem("release_detector", ReleaseDetector(
        ball_body=robot.ball_body.index(), link_body=robot.link_body.index(),
        seat_in_link=robot.seat_in_link, swing_axis_in_link=robot.swing_axis_in_link,
        period=sim.sample_period))
    builder.Connect(plant.get_contact_results_output_port(), release.contact_results_port)
    builder.Connect(arm_state, release.arm_state_port)
    builder.Connect(plant.get_body_poses_output_port(), release.body_poses_port)
    builder.Connect(plant.get_body_spatial_velocities_output_port(),
                    release.body_spatial_velocities_port)

    # The continuous model's reference path reads the plate at every plant step; the fast
    # path's throw diagram hands the ball over before the plate, at its frames as before.
    continuous = sim.flight_model == "continuous"
    monitor_period = sim.time_step if continuous and sim.path == "reference" else sim.sample_period
    noise, monitor, lateral_noise = _add_monitor(
        builder, scenario, plant, ball, robot.ball_body, robot.plate_body, robot.ball_radius,
        robot.ball_state, period=monitor_period)
    return drag, block_drag, release, noise, monitor, lateral_noise


def build_diagram(scenario: Scenario, *, meshcat: Meshcat | None = None,
                  keep_scene: bool = False, sensors: bool = True) -> ThrowDiagram:
    """Wires the throwing robot of the scenario (and a Meshcat visualizer, if given; with
    ``keep_scene`` it draws into the scene another diagram made, as ``add_recording`` says).

    With ``sensors=False`` the diagram has none of the systems that are Python LeafSystems:
    no sampled drag, release detector, camera noise or plate monitor (their fields None, the
    plant's applied spatial force port free; the continuous flight model's drag, a Drake
    block, stays). ``diagrams.throw.sensor_loop`` steps such a diagram with a
    full diagram's sensors evaluated between its steps; every other system, port and period
    is the same."""
    truth = scenario.truth
    builder = DiagramBuilder()
    robot = add_robot_plant(builder, scenario)
    plant, arm, ball = robot.plant, robot.arm, robot.ball

    yaw_servo = yaw_log = None
    if robot.yaw is None:
        arm_state = plant.get_state_output_port(arm)
        shoulder_actuation = plant.get_actuation_input_port(arm)
    else:
        shoulder_sel = builder.AddNamedSystem("shoulder_state", MatrixGain(
            plant.MakeStateSelectorMatrix([robot.shoulder.index()])))
        yaw_sel = builder.AddNamedSystem("yaw_state", MatrixGain(
            plant.MakeStateSelectorMatrix([robot.yaw.index()])))
        for selector in (shoulder_sel, yaw_sel):
            builder.Connect(plant.get_state_output_port(), selector.get_input_port())
        arm_state = shoulder_sel.get_output_port()
        yaw_servo = builder.AddNamedSystem("yaw_servo", YawServo(
            kp=scenario.servo.yaw_kp, kv=scenario.servo.yaw_kv,
            encoder_offset=truth.yaw_encoder_offset, move_time=scenario.servo.yaw_move_time,
            period=scenario.servo.period, encoder_scale=truth.yaw_encoder_scale))
        builder.Connect(yaw_sel.get_output_port(), yaw_servo.yaw_state_port)
        actuation = builder.AddNamedSystem("actuation", Multiplexer([1, 1]))
        starts = {name: plant.GetJointActuatorByName(name, arm).input_start()
                  for name in ("shoulder", "yaw")}
        if sorted(starts.values()) != [0, 1]:
            raise RuntimeError(f"the yawing arm's actuators are not its only ones: {starts}")
        builder.Connect(yaw_servo.torque_port, actuation.get_input_port(starts["yaw"]))
        builder.Connect(actuation.get_output_port(), plant.get_actuation_input_port(arm))
        shoulder_actuation = actuation.get_input_port(starts["shoulder"])
        yaw_log = LogVectorOutput(yaw_sel.get_output_port(), builder, LOG_PERIOD)
        yaw_log.set_name("yaw_log")

    trajectory = builder.AddNamedSystem(
        "trajectory", QuinticTrajectory(start_angle=START_ANGLE, end_angle=END_ANGLE))
    controller = builder.AddNamedSystem("controller", PdFeedforwardController(
        kp=scenario.servo.kp, kv=scenario.servo.kv, inertia_hat=scenario.model.link_inertia,
        period=scenario.servo.period))
    builder.Connect(arm_state, controller.arm_state_port)
    builder.Connect(trajectory.desired_port, controller.desired_port)
    motor = builder.AddSystem(make_motor(stall_torque=truth.torque_limit,
                                         no_load_speed=truth.motor_no_load_speed))
    builder.Connect(controller.torque_port, motor.GetInputPort("torque_command"))
    builder.Connect(arm_state, motor.GetInputPort("arm_state"))
    builder.Connect(motor.GetOutputPort("torque"), shoulder_actuation)

    drag, block_drag, release, noise, monitor, lateral_noise = _add_sensors(
        builder, scenario, robot, arm_state, python=sensors)

    arm_log = LogVectorOutput(arm_state, builder, LOG_PERIOD)
    arm_log.set_name("arm_log")
    desired_log = LogVectorOutput(trajectory.desired_port, builder, LOG_PERIOD)
    desired_log.set_name("desired_log")
    torque_log = LogVectorOutput(controller.torque_port, builder, scenario.servo.period)
    torque_log.set_name("torque_log")

    # The ball's path, for the replay's trail (at the arm log's instants: no new events).
    visualizer, ball_log = add_recording(builder, robot.scene_graph, meshcat,
                                         plant.get_state_output_port(ball), publish_period=1 / 120,
                                         log_period=LOG_PERIOD, keep_scene=keep_scene)
    diagram = builder.Build()
    diagram.set_name("ball_throwing_robot")
    return ThrowDiagram(diagram=diagram, robot=robot, trajectory=trajectory,
                        controller=controller, release=release, camera_noise=noise,
                        monitor=monitor, arm_log=arm_log, desired_log=desired_log,
                        torque_log=torque_log, drag=drag, meshcat_visualizer=visualizer,
                        ball_log=ball_log, yaw_servo=yaw_servo, lateral_noise=lateral_noise,
                        yaw_log=yaw_log, block_drag=block_drag, arm_state=arm_state)


@dataclasses.dataclass
class FlightDiagram:
    """The ball's flight alone, and the systems a hand-off sets."""

    diagram: object
    flight: FlightPlant
    drag: QuadraticDrag | None  # the sampled flight model's drag (None: no drag, or continuous)
    camera_noise: RandomSource
    monitor: PlateImpactMonitor | PlateContactWitness
    lateral_noise: RandomSource | None = None  # m = 2 only
    meshcat_visualizer: object = None
    ball_log: object = None  # VectorLogSink of the ball's state, only with a Meshcat (a replay)
    block_drag: object = None  # the continuous flight model's drag (a SymbolicVectorSystem)


def build_flight_diagram(scenario: Scenario, *, meshcat: Meshcat | None = None) -> FlightDiagram:
    """The ball (free), the plate, drag and the plate monitor with its camera noise.

    The same LeafSystems as the throw's diagram, wired the same way, on a continuous plant:
    a throw hands its ball over to this diagram once the release is final. With the flight
    model ``continuous`` the drag is a Drake block (``systems.drag.continuous_drag``) and the
    monitor a ``PlateContactWitness``: no event but the witnesses', so the integrator takes
    the steps its accuracy allows. With a Meshcat, a visualizer draws the flight into the
    scene the throw's diagram drew (the same paths, nothing deleted), and a logger keeps the
    ball's path; both sample at the sensors' instants, so for the sampled model the
    integrator's steps, and the numbers, stay those of the flight without (the continuous
    model's steps are then at most a frame, its numbers within the integrator's accuracy).
    """
    builder = DiagramBuilder()
    flight = add_flight_plant(builder, scenario)
    plant, ball = flight.plant, flight.ball
    drag, block_drag = _add_drags(builder, scenario, plant, ball, flight.ball_body,
                                  flight.ball_radius, flight.ball_state, continuous_plant=True)
    witness_box = None
    if scenario.simulation.flight_model == "continuous":
        witness_box = plate_box(plant, flight.scene_graph, flight.plate_body)
    period = scenario.simulation.sample_period
    noise, monitor, lateral_noise = _add_monitor(
        builder, scenario, plant, ball, flight.ball_body, flight.plate_body, flight.ball_radius,
        flight.ball_state, period=period, witness_box=witness_box)
    visualizer, ball_log = add_recording(builder, flight.scene_graph, meshcat,
                                         plant.get_state_output_port(ball), publish_period=period,
                                         log_period=period, keep_scene=True)
    diagram = builder.Build()
    diagram.set_name("ball_flight")
    return FlightDiagram(diagram=diagram, flight=flight, drag=drag, camera_noise=noise,
                         monitor=monitor, lateral_noise=lateral_noise,
                         meshcat_visualizer=visualizer, ball_log=ball_log, block_drag=block_drag)
