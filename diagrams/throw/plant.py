"""The throwing robot's plant: the arm, the ball and the plate, and their initial state.

``add_robot_plant`` parses the models of ``sdf/`` into a MultibodyPlant made by Drake's
``AddMultibodyPlant`` from the scenario's ``simulation.plant`` (a MultibodyPlantConfig: the
time step, the contact approximation) with its truth (grip contact, effort limit, plate
distance);
``set_initial_state`` gives a plant Context the truth's masses and inertias and the state
every throw starts from: the arm at rest at 225°, the ball at rest in its seat.
A scenario with ``target.commands: 2`` gets the yawing arm of ``sdf/arm_yaw.sdf`` (its
shoulder on a turntable about +z), starting at rest where its encoder reads 0 (truly at the
encoder's offset δ); the m = 1 robot keeps ``sdf/arm.sdf``, so its numerics are untouched.
``add_flight_plant`` is the ball's flight alone: the ball and the plate, with the same
contact, on a continuous plant (the fast path's second half).
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlantConfig
from pydrake.multibody.tree import RotationalInertia, SpatialInertia

from diagrams.scenario_files import ScenarioError
from diagrams.throw.scenario import Scenario, config_values
from sdf import make_parser
from sdf.make_arm import SEAT_FRAME
from systems.body_state import body_state_view
from systems.contacts import set_contact_material
from systems.models.swing import START_ANGLE


@dataclasses.dataclass
class RobotPlant:
    """The finalized plant of the throwing robot and its named parts."""

    plant: object  # MultibodyPlant
    scene_graph: object  # SceneGraph
    arm: object  # ModelInstanceIndex of the arm
    ball: object  # ModelInstanceIndex of the ball
    link_body: object  # the arm's link (RigidBody)
    ball_body: object
    plate_body: object
    shoulder: object  # the revolute joint; its angle is the memo's θ
    seat_frame: object  # the SDF's frame ball_seat on the link: the ball's seated centre
    seat_in_link: np.ndarray  # that frame's origin in the link frame [m]
    swing_axis_in_link: np.ndarray  # the shoulder's axis in the link frame (the SDF's −y)
    ball_radius: float  # [m], from the ball's collision sphere
    ball_state: type  # namedview of the ball's state, from the plant's state names
    yaw: object = None  # the base's yaw joint (m = 2 only); its angle is the azimuth ψ
    turntable_body: object = None  # the base that yaws (m = 2 only)


def _add_ball_and_plate(plant, scene_graph, parser, scenario: Scenario, bodies: list):
    """The ball and the plate welded at the scenario's distance; the grip's material on the
    ball and on the other bodies given. Returns (ball instance, ball body, plate body, r)."""
    truth = scenario.truth
    (ball,) = parser.AddModelsFromUrl("package://throwing/ball.sdf")
    (plate,) = parser.AddModelsFromUrl("package://throwing/plate.sdf")
    ball_body = plant.GetBodyByName("ball", ball)
    plate_body = plant.GetBodyByName("plate", plate)
    plant.WeldFrames(plant.world_frame(), plate_body.body_frame(),
                     RigidTransform([scenario.target.plate_x, 0.0, 0.0]))
    # The grip: ball and rim get the same material, so the pair's combined friction and
    # dissipation are the scenario's, and its combined (series) stiffness is too.
    grip = {"coulomb_friction": CoulombFriction(truth.grip_friction, truth.grip_friction),
            "point_contact_stiffness": 2 * truth.grip_stiffness,
            "hunt_crossley_dissipation": truth.grip_dissipation}
    for body in [*bodies, ball_body]:
        for gid in plant.GetCollisionGeometriesForBody(body):
            set_contact_material(scene_graph, plant, gid, grip)
    (ball_geometry,) = plant.GetCollisionGeometriesForBody(ball_body)
    ball_radius = scene_graph.model_inspector().GetShape(ball_geometry).radius()
    return ball, ball_body, plate_body, float(ball_radius)


def plate_box(plant, scene_graph, plate_body) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The plate's collision box in the world, from its geometry: (centre [m], rotation,
    half-extents [m])."""
    inspector = scene_graph.model_inspector()
    context = plant.CreateDefaultContext()
    X_WB = plate_body.EvalPoseInWorld(context)
    (gid,) = plant.GetCollisionGeometriesForBody(plate_body)
    box = inspector.GetShape(gid)
    X_WG = X_WB.multiply(inspector.GetPoseInFrame(gid))
    half = np.array([box.width(), box.depth(), box.height()]) / 2
    return X_WG.translation().copy(), X_WG.rotation().matrix().copy(), half


def plate_span(plant, scene_graph, plate_body) -> tuple[float, float]:
    """(bottom, top) of the plate's collision box in the world, z [m], from its geometry."""
    center, rotation, half = plate_box(plant, scene_graph, plate_body)
    zs = [float((center + rotation @ np.array(corner))[2])
          for corner in itertools.product(*[(-h, h) for h in half])]
    return min(zs), max(zs)


def add_robot_plant(builder, scenario: Scenario) -> RobotPlant:
    """Adds the arm, ball and plate (with the scenario's truth) to builder, and finalizes."""
    truth = scenario.truth
    plant, scene_graph = AddMultibodyPlant(scenario.simulation.plant, builder)
    plant.set_name("plant")
    scene_graph.set_name("scene_graph")
    parser = make_parser(plant)
    yawing = scenario.target.commands == 2
    (arm,) = parser.AddModelsFromUrl(
        f"package://throwing/{'arm_yaw' if yawing else 'arm'}.sdf")
    link_body = plant.GetBodyByName("link", arm)
    ball, ball_body, plate_body, ball_radius = _add_ball_and_plate(
        plant, scene_graph, parser, scenario, [link_body])
    plant.GetJointActuatorByName("shoulder", arm).set_effort_limit(truth.torque_limit)
    if yawing:
        plant.GetJointActuatorByName("yaw", arm).set_effort_limit(truth.yaw_torque_limit)
    seat = plant.GetFrameByName(SEAT_FRAME, arm)
    if seat.body().index() != link_body.index():
        raise RuntimeError(f"the arm's {SEAT_FRAME} frame is not on its link")
    plant.Finalize()
    shoulder = plant.GetJointByName("shoulder", arm)
    if shoulder.frame_on_child().body().index() != link_body.index():
        raise RuntimeError("the arm's shoulder does not turn its link")
    # The joint turns about its axis, the same in its frames on the parent and on the child.
    axis_in_link = shoulder.frame_on_child().GetFixedPoseInBodyFrame().rotation().multiply(
        shoulder.revolute_axis())
    return RobotPlant(plant=plant, scene_graph=scene_graph, arm=arm, ball=ball,
                      link_body=link_body, ball_body=ball_body, plate_body=plate_body,
                      shoulder=shoulder, swing_axis_in_link=axis_in_link,
                      seat_frame=seat, seat_in_link=seat.GetFixedPoseInBodyFrame().translation().copy(),
                      ball_radius=ball_radius,
                      ball_state=body_state_view(plant, ball_body, "BallState"),
                      yaw=plant.GetJointByName("yaw", arm) if yawing else None,
                      turntable_body=plant.GetBodyByName("turntable", arm) if yawing else None)


@dataclasses.dataclass
class FlightPlant:
    """The finalized continuous plant of the ball's flight: the ball and the plate."""

    plant: object
    scene_graph: object
    ball: object  # ModelInstanceIndex
    ball_body: object
    plate_body: object
    ball_radius: float
    ball_state: type  # namedview of the ball's state, from the plant's state names


def flight_plant_config(scenario: Scenario) -> MultibodyPlantConfig:
    """The flight's plant: the scenario's plant config, continuous (time_step 0)."""
    fields = config_values(scenario.simulation.plant)
    return MultibodyPlantConfig(**{**fields, "time_step": 0.0})


def add_flight_plant(builder, scenario: Scenario) -> FlightPlant:
    """Adds the ball and the plate, with the robot plant's contact, on a continuous plant."""
    plant, scene_graph = AddMultibodyPlant(flight_plant_config(scenario), builder)
    plant.set_name("flight_plant")
    scene_graph.set_name("flight_scene_graph")
    ball, ball_body, plate_body, ball_radius = _add_ball_and_plate(
        plant, scene_graph, make_parser(plant), scenario, [])
    plant.Finalize()
    return FlightPlant(plant=plant, scene_graph=scene_graph, ball=ball, ball_body=ball_body,
                       plate_body=plate_body, ball_radius=ball_radius,
                       ball_state=body_state_view(plant, ball_body, "BallState"))


def set_initial_state(robot: RobotPlant, plant_context, scenario: Scenario) -> None:
    """The truth's link inertia and ball mass, the arm at rest at 225°, the ball in its seat."""
    truth = scenario.truth
    # The truth's link inertia about the joint, keeping the SDF's mass and COM.
    M = robot.link_body.CalcSpatialInertiaInBodyFrame(plant_context)
    com = M.get_com()
    I_com = M.CalcRotationalInertia().ShiftToCenterOfMass(M.get_mass(), com)
    moments = np.diag(I_com.CopyToFullMatrix3()).copy()
    offset = M.get_mass() * (com[0] ** 2 + com[2] ** 2)
    moments[1] = truth.link_inertia - offset
    if moments[1] <= 0:
        raise ScenarioError(f"truth.link_inertia {truth.link_inertia} kg m² is below the "
                            f"{offset:.4f} kg m² that the link's mass and centre of mass give")
    moments[2] = max(moments[2], moments[1])
    robot.link_body.SetSpatialInertiaInBodyFrame(plant_context, SpatialInertia.MakeFromCentralInertia(
        M.get_mass(), com, RotationalInertia(*moments)))
    robot.ball_body.SetSpatialInertiaInBodyFrame(
        plant_context, SpatialInertia.SolidSphereWithMass(truth.ball_mass, robot.ball_radius))
    robot.shoulder.set_angle(plant_context, START_ANGLE)
    robot.shoulder.set_angular_rate(plant_context, 0.0)
    if robot.yaw is not None:
        # The turntable's truth inertia about the axis (the link's own is the SDF's and the
        # truth's above); at rest where the encoder reads 0, truly at ψ = δ.
        T = robot.turntable_body.CalcSpatialInertiaInBodyFrame(plant_context)
        robot.turntable_body.SetSpatialInertiaInBodyFrame(
            plant_context, SpatialInertia.MakeFromCentralInertia(
                T.get_mass(), T.get_com(), RotationalInertia(
                    truth.yaw_inertia / 2, truth.yaw_inertia / 2, truth.yaw_inertia)))
        psi0 = truth.yaw_encoder_offset
        robot.yaw.set_angle(plant_context, psi0)
        robot.yaw.set_angular_rate(plant_context, 0.0)
    # The ball at rest in its seat: the SDF frame ball_seat where the plant has it now.
    seat = robot.seat_frame.CalcPoseInWorld(plant_context).translation()
    robot.plant.SetFreeBodyPose(plant_context, robot.ball_body, RigidTransform(seat))
    robot.plant.SetFreeBodySpatialVelocity(plant_context, robot.ball_body, SpatialVelocity.Zero())
