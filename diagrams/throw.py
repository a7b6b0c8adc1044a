"""The throwing robot as a Drake Diagram, and the task that presents it as the memo's S(c).

``build_diagram(scenario)`` wires the plant (arm, ball, plate) to the trajectory source, the
servo, drag, the release detector and the plate monitor. ``ThrowTask`` builds it once and
runs each throw from a fresh Context: p = S(c).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import pathlib
import shutil
import subprocess
import sys

import numpy as np
from pydrake.common import RandomDistribution, RandomGenerator
from pydrake.geometry import (Meshcat, MeshcatVisualizer,
                              MeshcatVisualizerParams, ProximityProperties, RoleAssign)
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlantConfig
from pydrake.multibody.tree import RotationalInertia, SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, RandomSource

from diagrams.cli import OneLineParser, UsageError, finite_or_none, positive_float, positive_int
from diagrams.cli import seed as seed_type  # not to shadow the local name `seed`
from diagrams.scenario import Scenario, ScenarioError, load_scenario
from systems.ballistic_model import ThrowModel
from systems.controller import PdFeedforwardController
from systems.drag import QuadraticDrag
from systems.motor import make_motor
from systems.plate_monitor import Impact, PlateImpactMonitor
from systems.release_detector import Release, ReleaseDetector
from systems.trajectory import QuinticTrajectory

SDF_DIR = pathlib.Path(__file__).resolve().parent.parent / "sdf"
BALL_RADIUS = 0.020
START_ANGLE = math.radians(225.0)
END_ANGLE = math.radians(45.0)
# A throw whose arm strays this far from its trajectory, and whose ball misses, is an arm failure.
ARM_FAILURE_TRACKING_ERROR = math.radians(30.0)


def make_parser(plant) -> Parser:
    """A strict Parser that knows package://throwing."""
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(SDF_DIR / "package.xml"))
    parser.SetStrictParsing()
    return parser


def seat_in_link() -> np.ndarray:
    """The ball's seated centre in the link frame (from sdf/make_arm.py's geometry)."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("make_arm", SDF_DIR / "make_arm.py")
    make_arm = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(make_arm)
    return np.array(make_arm.rim_geometry()[1])


def model_of(scenario: Scenario) -> ThrowModel:
    """The model Ŝ that the scenario's robot believes in."""
    return ThrowModel(link_length=scenario.model.link_length,
                      release_angle_deg=scenario.model.release_angle_deg,
                      start_angle_deg=math.degrees(START_ANGLE),
                      end_angle_deg=math.degrees(END_ANGLE),
                      plate_x=scenario.target.plate_x)


def _set_contact(scene_graph, plant, geometry_id, *, friction, stiffness, dissipation):
    inspector = scene_graph.model_inspector()
    props = ProximityProperties(inspector.GetProximityProperties(geometry_id))
    for name, value in [("coulomb_friction", CoulombFriction(friction, friction)),
                        ("point_contact_stiffness", stiffness),
                        ("hunt_crossley_dissipation", dissipation)]:
        if props.HasProperty("material", name):
            props.UpdateProperty("material", name, value)
        else:
            props.AddProperty("material", name, value)
    scene_graph.AssignRole(plant.get_source_id(), geometry_id, props, RoleAssign.kReplace)


@dataclasses.dataclass
class Handles:
    """The named parts of a built diagram that a throw reads and sets."""

    plant: object
    scene_graph: object
    trajectory: QuinticTrajectory
    controller: PdFeedforwardController
    monitor: PlateImpactMonitor
    release: ReleaseDetector
    camera_noise: object
    arm_log: object
    desired_log: object
    torque_log: object  # the servo's commanded torque, at its samples
    arm: object
    ball: object
    link_body: object
    ball_body: object
    meshcat_visualizer: object = None


@dataclasses.dataclass
class RobotPlant:
    """The finalized plant of the throwing robot and its named parts."""

    plant: object
    scene_graph: object
    arm: object
    ball: object
    link_body: object
    ball_body: object
    plate_body: object


def add_robot_plant(builder: DiagramBuilder, scenario: Scenario) -> RobotPlant:
    """Adds the arm, ball and plate (with the scenario's truth) to builder, and finalizes."""
    truth, sim = scenario.truth, scenario.simulation
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(
        time_step=sim.time_step, discrete_contact_approximation=sim.contact_approximation),
        builder)
    plant.set_name("plant")
    scene_graph.set_name("scene_graph")
    parser = make_parser(plant)
    (arm,) = parser.AddModelsFromUrl("package://throwing/arm.sdf")
    (ball,) = parser.AddModelsFromUrl("package://throwing/ball.sdf")
    (plate,) = parser.AddModelsFromUrl("package://throwing/plate.sdf")
    link_body = plant.GetBodyByName("link", arm)
    ball_body = plant.GetBodyByName("ball", ball)
    plate_body = plant.GetBodyByName("plate", plate)
    plant.WeldFrames(plant.world_frame(), plate_body.body_frame(),
                     RigidTransform([scenario.target.plate_x, 0.0, 0.0]))
    plant.GetJointActuatorByName("shoulder", arm).set_effort_limit(truth.torque_limit)
    # The grip: ball and rim get the same material, so the pair's combined friction and
    # dissipation are the scenario's, and its combined (series) stiffness is too.
    grip = dict(friction=truth.grip_friction, stiffness=2 * truth.grip_stiffness,
                dissipation=truth.grip_dissipation)
    for body in (link_body, ball_body):
        for gid in plant.GetCollisionGeometriesForBody(body):
            _set_contact(scene_graph, plant, gid, **grip)
    plant.Finalize()
    return RobotPlant(plant=plant, scene_graph=scene_graph, arm=arm, ball=ball,
                      link_body=link_body, ball_body=ball_body, plate_body=plate_body)


def build_diagram(scenario: Scenario, *, meshcat: Meshcat | None = None):
    """Wires the throwing robot. Returns (diagram, Handles)."""
    truth, sim = scenario.truth, scenario.simulation
    builder = DiagramBuilder()
    robot = add_robot_plant(builder, scenario)
    plant, scene_graph, arm, ball = robot.plant, robot.scene_graph, robot.arm, robot.ball
    link_body, ball_body, plate_body = robot.link_body, robot.ball_body, robot.plate_body

    trajectory = builder.AddNamedSystem(
        "trajectory", QuinticTrajectory(start_angle=START_ANGLE, end_angle=END_ANGLE))
    controller = builder.AddNamedSystem("controller", PdFeedforwardController(
        kp=scenario.servo.kp, kv=scenario.servo.kv, inertia_hat=scenario.model.link_inertia,
        period=scenario.servo.period))
    builder.Connect(plant.get_state_output_port(arm), controller.arm_state_port)
    builder.Connect(trajectory.desired_state_port, controller.desired_state_port)
    builder.Connect(trajectory.desired_acceleration_port, controller.desired_acceleration_port)
    motor = builder.AddSystem(make_motor(stall_torque=truth.torque_limit,
                                         no_load_speed=truth.motor_no_load_speed))
    builder.Connect(controller.torque_port, motor.GetInputPort("torque_command"))
    builder.Connect(plant.get_state_output_port(arm), motor.GetInputPort("arm_state"))
    builder.Connect(motor.GetOutputPort("torque"), plant.get_actuation_input_port(arm))

    if truth.drag:
        drag = builder.AddNamedSystem("drag", QuadraticDrag(
            body_index=ball_body.index(), air_density=truth.air_density,
            drag_coefficient=truth.drag_coefficient, radius=BALL_RADIUS,
            period=sim.sample_period))
        builder.Connect(plant.get_state_output_port(ball), drag.ball_state_port)
        builder.Connect(drag.spatial_forces_port, plant.get_applied_spatial_force_input_port())

    release = builder.AddNamedSystem("release_detector", ReleaseDetector(
        ball_body=ball_body.index(), link_body=link_body.index(), seat_in_link=seat_in_link(),
        period=sim.sample_period))
    builder.Connect(plant.get_contact_results_output_port(), release.contact_results_port)
    builder.Connect(plant.get_state_output_port(arm), release.arm_state_port)
    builder.Connect(plant.get_state_output_port(ball), release.ball_state_port)

    # One unit Gaussian per throw: the interval is longer than any throw, and the seed of the
    # diagram's random context picks the sample.
    noise = builder.AddNamedSystem("camera_noise", RandomSource(
        RandomDistribution.kGaussian, 1, 1e3))
    monitor = builder.AddNamedSystem("plate_monitor", PlateImpactMonitor(
        ball_body=ball_body.index(), plate_body=plate_body.index(),
        plate_face_x=scenario.target.plate_x, ball_radius=BALL_RADIUS,
        camera_sigma=truth.camera_noise_sigma, period=sim.sample_period))
    builder.Connect(plant.get_contact_results_output_port(), monitor.contact_results_port)
    builder.Connect(plant.get_state_output_port(ball), monitor.ball_state_port)
    builder.Connect(noise.get_output_port(0), monitor.camera_noise_port)

    arm_log = LogVectorOutput(plant.get_state_output_port(arm), builder, 1e-3)
    arm_log.set_name("arm_log")
    desired_log = LogVectorOutput(trajectory.desired_state_port, builder, 1e-3)
    desired_log.set_name("desired_log")
    torque_log = LogVectorOutput(controller.torque_port, builder, scenario.servo.period)
    torque_log.set_name("torque_log")

    visualizer = None
    if meshcat is not None:
        visualizer = MeshcatVisualizer.AddToBuilder(
            builder, scene_graph, meshcat, MeshcatVisualizerParams(publish_period=1 / 120))
    diagram = builder.Build()
    diagram.set_name("ball_throwing_robot")
    return diagram, Handles(plant=plant, scene_graph=scene_graph, trajectory=trajectory,
                            controller=controller, monitor=monitor, release=release,
                            camera_noise=noise, arm_log=arm_log, desired_log=desired_log,
                            torque_log=torque_log,
                            arm=arm, ball=ball, link_body=link_body, ball_body=ball_body,
                            meshcat_visualizer=visualizer)


@dataclasses.dataclass
class ThrowResult:
    """One throw: the command and what the diagram measured (SI units)."""

    command: float  # c, the throw's duration [s]
    status: str  # "hit", "missed_plate", "never_released" or "arm_failure"
    seed: int
    target_height: float
    hit_height: float | None = None  # the camera's reading, with noise [m]
    hit_height_true: float | None = None  # where the ball really touched [m]
    release_angle: float | None = None  # link angle θ at release [rad]
    release_time: float | None = None  # after the swing began [s]
    release_speed: float | None = None  # [m/s]
    release_flight_angle: float | None = None  # the ball's direction above horizontal [rad]
    flight_time: float | None = None  # release to impact [s]
    message: str = ""

    @property
    def error(self) -> float | None:
        """e = p − p_d (Eq. 16/18)."""
        return None if self.hit_height is None else self.hit_height - self.target_height

    @property
    def p(self) -> np.ndarray | None:
        """The performance p as the learners read it (None unless the ball hit)."""
        return None if self.hit_height is None else np.array([self.hit_height])

    def to_json(self) -> dict:
        def deg(x):
            return None if x is None else math.degrees(x)
        return dict(command_ms=self.command * 1e3, status=self.status, seed=self.seed,
                    hit_height_m=self.hit_height, hit_height_true_m=self.hit_height_true,
                    target_height_m=self.target_height, error_m=self.error,
                    release_angle_deg=deg(self.release_angle),
                    release_time_ms=None if self.release_time is None else self.release_time * 1e3,
                    release_speed_mps=self.release_speed,
                    release_flight_angle_deg=deg(self.release_flight_angle),
                    flight_time_s=self.flight_time, message=self.message)


class _ThrowLog:
    """A JSON-lines file opened at its first line (so a run that throws nothing writes nothing)."""

    def __init__(self, path: pathlib.Path):
        self.path, self._file = path, None

    def write(self, record: dict) -> None:
        if self._file is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.path, "a", encoding="utf-8")
        self._file.write(json.dumps(record) + "\n")
        self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()


_THROW_LOGS: list[_ThrowLog] = []  # every throw appends to these (see throw_log)


@contextlib.contextmanager
def throw_log(path):
    """Within this block every ThrowTask.throw appends its result to path, a JSON line each.

    Each line is flushed as the throw lands, so an interrupted study keeps every throw it
    made. The file is created at the first throw.
    """
    log = _ThrowLog(pathlib.Path(path))
    _THROW_LOGS.append(log)
    try:
        yield log.path
    finally:
        _THROW_LOGS.remove(log)
        log.close()


class ThrowTask:
    """The whole robot as the memo's system S(c): command in, measured hit height out.

    The diagram is built once; each throw clones a prepared default Context (the truth's
    masses and inertias, the arm at 225°, the ball seated in its hole), sets the command c
    and the random seed in it, and simulates until the plate monitor or the release
    detector ends the throw, or the flight times out.
    """

    def __init__(self, scenario: Scenario | None = None, *, meshcat: Meshcat | None = None):
        self.scenario = scenario or Scenario()
        self.model = model_of(self.scenario)
        self.meshcat = meshcat
        self.diagram, self.handles = build_diagram(self.scenario, meshcat=meshcat)
        self._default_context = self.diagram.CreateDefaultContext()
        self._prepare(self._default_context)
        self.last_context = None

    def _prepare(self, context) -> None:
        h, truth = self.handles, self.scenario.truth
        plant_context = h.plant.GetMyMutableContextFromRoot(context)
        # The truth's link inertia about the joint, keeping the SDF's mass and COM.
        M = h.link_body.CalcSpatialInertiaInBodyFrame(plant_context)
        com = M.get_com()
        I_com = M.CalcRotationalInertia().ShiftToCenterOfMass(M.get_mass(), com)
        moments = np.diag(I_com.CopyToFullMatrix3()).copy()
        moments[1] = truth.link_inertia - M.get_mass() * (com[0] ** 2 + com[2] ** 2)
        if moments[1] <= 0:
            raise ScenarioError(f"truth.link_inertia {truth.link_inertia} kg m² is below "
                                f"the {M.get_mass() * (com[0] ** 2 + com[2] ** 2):.4f} kg m² "
                                "that the link's mass and centre of mass give")
        moments[2] = max(moments[2], moments[1])
        h.link_body.SetSpatialInertiaInBodyFrame(plant_context, SpatialInertia.MakeFromCentralInertia(
            M.get_mass(), com, RotationalInertia(*moments)))
        h.ball_body.SetSpatialInertiaInBodyFrame(
            plant_context, SpatialInertia.SolidSphereWithMass(truth.ball_mass, BALL_RADIUS))
        # Initial state: the arm at rest at 225°, the ball at its seat.
        joint = h.plant.GetJointByName("shoulder", h.arm)
        joint.set_angle(plant_context, START_ANGLE)
        seat = h.release.seat_in_world(START_ANGLE)
        h.plant.SetFreeBodyPose(plant_context, h.ball_body, RigidTransform(seat))
        h.plant.SetFreeBodySpatialVelocity(plant_context, h.ball_body, SpatialVelocity.Zero())

    def throw(self, c: float, *, seed: int = 0) -> ThrowResult:
        """Simulates one throw with duration c [s]."""
        c = float(np.asarray(c).reshape(-1)[0])
        if not (np.isfinite(c) and c > 0):
            raise ValueError(f"the throw's duration must be a positive number, got {c}")
        h, sim = self.handles, self.scenario.simulation
        context = self._default_context.Clone()
        # The seed draws the camera's noise; only the noise source is randomized, so the
        # prepared plant state stays as it is.
        noise = self.handles.camera_noise
        noise.SetRandomContext(noise.GetMyMutableContextFromRoot(context), RandomGenerator(int(seed)))
        t0 = sim.settle_time
        h.trajectory.set_command(h.trajectory.GetMyMutableContextFromRoot(context), c, t0)
        h.release.set_deadline(h.release.GetMyMutableContextFromRoot(context), t0 + c + 0.5)
        simulator = Simulator(self.diagram, context)
        simulator.Initialize()
        if self.meshcat is not None:
            self.meshcat.StartRecording(frames_per_second=120)
        message = ""
        try:
            status = simulator.AdvanceTo(t0 + c + sim.max_flight_time)
            message = status.FormatMessage() if status.reason() != status.reason().kReachedBoundaryTime else ""
        except RuntimeError as e:
            self.last_context = context
            result = ThrowResult(command=c, status="arm_failure", seed=seed,
                                 target_height=self.scenario.target.height,
                                 message=str(e).splitlines()[0])
            self._log(result)
            return result
        finally:
            if self.meshcat is not None:
                self.meshcat.StopRecording()
                self.meshcat.PublishRecording()
        self.last_context = context
        result = self._result(context, c, seed, t0, message)
        self._log(result)
        return result

    def _log(self, result: ThrowResult) -> None:
        for log in _THROW_LOGS:
            log.write(dict(scenario=self.scenario.name, **result.to_json()))

    __call__ = throw

    def _result(self, context, c, seed, t0, message) -> ThrowResult:
        h = self.handles
        impact = h.monitor.read(h.monitor.GetMyContextFromRoot(context))
        release = h.release.read(h.release.GetMyContextFromRoot(context))
        q, _ = h.plant.get_state_output_port(h.arm).Eval(h.plant.GetMyContextFromRoot(context))
        result = ThrowResult(command=c, status="hit", seed=seed,
                             target_height=self.scenario.target.height, message=message)
        if release["phase"] in (Release.LEAVING, Release.RELEASED):
            result.release_angle = finite_or_none(release["angle"])
            result.release_time = finite_or_none(release["t"] - t0)
            result.release_speed = finite_or_none(release["speed"])
            result.release_flight_angle = finite_or_none(release["flight_angle"])
        if impact["status"] == Impact.HIT:
            result.message = ""  # the monitor's termination is how every hit ends
            result.hit_height = finite_or_none(impact["z_measured"])
            result.hit_height_true = finite_or_none(impact["z_true"])
            if result.release_time is not None:
                result.flight_time = impact["t"] - t0 - result.release_time
        elif (stray := self.tracking_error(context) if np.isfinite(q) else math.inf) \
                > ARM_FAILURE_TRACKING_ERROR:
            result.status = "arm_failure"
            result.message = (result.message or "") + (
                f" the arm missed its trajectory by {math.degrees(stray):.0f}°")
        elif release["phase"] == Release.NEVER or (
                release["phase"] == Release.SEATED and impact["status"] == Impact.FLYING):
            result.status = "never_released"
        else:
            result.status = "missed_plate"
        return result

    def tracking_error(self, context=None) -> float:
        """The largest |θ − θd| over the logged throw [rad]."""
        (_, q, _), (_, qd, _) = self.arm_logs(context)
        return float(np.max(np.abs(q - qd))) if len(q) else 0.0

    def arm_logs(self, context=None):
        """(t, θ, θ̇) measured and (t, θd, θ̇d) desired, from the VectorLogSinks of a throw."""
        context = context or self.last_context
        h = self.handles
        arm = h.arm_log.FindLog(context)
        desired = h.desired_log.FindLog(context)
        return ((arm.sample_times(), arm.data()[0], arm.data()[1]),
                (desired.sample_times(), desired.data()[0], desired.data()[1]))


# ---------------------------------------------------------------------------------------
# The program: python -m diagrams.throw
# ---------------------------------------------------------------------------------------
def _parse_args(argv):
    parser = OneLineParser(prog="python -m diagrams.throw", description=(
        "Throw the ball once with the inverse model's command (or --duration-ms), or learn "
        "the task over several throws (--learn)."))
    parser.add_argument("--duration-ms", type=positive_float, help="the command c, in ms")
    parser.add_argument("--seed", type=seed_type, default=0, help="seed of the camera noise")
    parser.add_argument("--scenario", help="a scenario YAML file (or a name in diagrams/scenarios/)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--graphviz", metavar="FILE.dot", help="write the diagram's graphviz")
    parser.add_argument("--meshcat", action="store_true", help="show the throw in Meshcat")
    parser.add_argument("--html", metavar="FILE.html", help="save a standalone Meshcat replay")
    parser.add_argument("--learn", choices=["fixed", "refined"],
                        help="learn the task: fixed-model (Eq. 6-9) or refined-model (Eq. 16-21)")
    parser.add_argument("--throws", type=positive_int, default=12,
                        help="the throw budget of a learning session")
    parser.add_argument("--tolerance-cm", type=positive_float, default=2.0,
                        help="success when |e| is within this (default 2 cm)")
    parser.add_argument("--log", metavar="FILE.jsonl", help="append each throw as a JSON line")
    parser.add_argument("--max-step-ms", type=positive_float,
                        help="refined-model safeguard: believe an extrapolation this far at most")
    parser.add_argument("--bracket", action="store_true",
                        help="refined-model safeguard: interpolate once the target is bracketed")
    args = parser.parse_args(argv)
    if args.learn == "fixed" and (args.bracket or args.max_step_ms is not None):
        raise UsageError("--bracket and --max-step-ms are refined-model safeguards")
    return args


def write_graphviz(diagram, path: str) -> list[str]:
    """Writes the diagram's graphviz to path, and an SVG beside it when `dot` exists."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(diagram.GetGraphvizString(max_depth=1))
    written = [str(path)]
    if shutil.which("dot"):
        svg = path.with_suffix(".svg")
        subprocess.run(["dot", "-Tsvg", str(path), "-o", str(svg)], check=True)
        written.append(str(svg))
    return written


def _first_command(task: ThrowTask, duration_ms: float | None) -> float:
    if duration_ms is not None:
        return duration_ms * 1e-3
    try:
        return float(task.model.S_hat_inv(task.scenario.target.height)[0])
    except ValueError as e:
        raise UsageError(f"target out of reach: {e}") from None


def _print_throw(result: ThrowResult) -> None:
    j = result.to_json()
    print(f"command   {j['command_ms']:.1f} ms    status {result.status}")
    if result.hit_height is not None:
        print(f"hit       {result.hit_height:+.3f} m   (target {result.target_height:+.3f} m)")
        print(f"error     {result.error * 100:+.1f} cm")
    if result.release_angle is not None:
        print(f"release   {j['release_angle_deg']:.1f} deg at {j['release_time_ms']:.1f} ms "
              f"into the swing, {result.release_speed:.2f} m/s, "
              f"{j['release_flight_angle_deg']:.1f} deg above horizontal")
    if result.status != "hit" and result.message:
        print(f"note      {result.message}")


def _learn(task: ThrowTask, args) -> int:
    from diagrams.learn import learn
    tolerance = args.tolerance_cm * 1e-2
    log = None
    if args.log:
        pathlib.Path(args.log).parent.mkdir(parents=True, exist_ok=True)
        log = open(args.log, "a", encoding="utf-8")
    rows: list[dict] = []

    def on_throw(record, result: ThrowResult):
        row = dict(n=record.n, command_ms=float(record.c[0]) * 1e3,
                   hit_height_m=result.hit_height, error_m=result.error,
                   delta_m=None if record.delta is None else float(record.delta[0]),
                   status=record.status, rule=record.rule, seed=result.seed,
                   release_angle_deg=result.to_json()["release_angle_deg"])
        rows.append(row)
        if log is not None:
            log.write(json.dumps(dict(method=args.learn, **row)) + "\n")
            log.flush()
        if not args.json:
            err = "—" if row["error_m"] is None else f"{row['error_m'] * 100:+7.1f}"
            dlt = "" if row["delta_m"] is None else f"{row['delta_m'] * 100:+7.1f}"
            print(f"{row['n']:>3} {row['command_ms']:9.1f} {err:>9} {dlt:>9}  "
                  f"{row['status']:<14} {row['rule']}", flush=True)

    if not args.json:
        print(f"{args.learn}-model learning, target {task.scenario.target.height:+.3f} m, "
              f"tolerance {args.tolerance_cm:.1f} cm, up to {args.throws} throws")
        print("  n  c [ms]     e [cm]    Δ [cm]  status         rule")
    interrupted = False
    try:
        options = {}
        if args.learn == "refined":
            options = dict(bracket=args.bracket,
                           max_step=None if args.max_step_ms is None else args.max_step_ms * 1e-3)
        session = learn(task, args.learn, max_throws=args.throws, tolerance=tolerance,
                        seed=args.seed, on_throw=on_throw, **options)
        stop_reason, converged_at = session.result.stop_reason, session.result.converged_at
    except KeyboardInterrupt:
        interrupted, stop_reason = True, "interrupted"
        converged_at = next((r["n"] for r in rows if r["error_m"] is not None
                             and abs(r["error_m"]) <= tolerance), None)
    finally:
        if log is not None:
            log.close()
    summary = dict(method=args.learn, tolerance_m=tolerance,
                   target_height_m=task.scenario.target.height, converged_at=converged_at,
                   stop_reason=stop_reason, seed=args.seed, throws=rows)
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"stopped: {stop_reason}" + (f", within tolerance at throw {converged_at}"
                                           if converged_at is not None else ""))
    return 130 if interrupted else 0


def main(argv=None) -> int:
    try:
        args = _parse_args(argv)
        scenario = load_scenario(args.scenario)
        meshcat = None
        if args.meshcat or args.html:
            meshcat = Meshcat()
            if args.meshcat:
                print(f"Meshcat: {meshcat.web_url()}", file=sys.stderr)
        task = ThrowTask(scenario, meshcat=meshcat)
        if args.graphviz:
            for written in write_graphviz(task.diagram, args.graphviz):
                print(f"wrote {written}", file=sys.stderr)
        if args.learn:
            return _learn(task, args)
        c = _first_command(task, args.duration_ms)
        result = task.throw(c, seed=args.seed)
    except (UsageError, ScenarioError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    if args.json:
        print(json.dumps(result.to_json()))
    else:
        _print_throw(result)
    if args.html:
        pathlib.Path(args.html).parent.mkdir(parents=True, exist_ok=True)
        pathlib.Path(args.html).write_text(meshcat.StaticHtml())
        print(f"wrote {args.html}", file=sys.stderr)
    if args.meshcat and sys.stdin.isatty():
        try:
            input("Meshcat shows the throw (replay it from the Animations menu); press Enter to exit.")
        except (KeyboardInterrupt, EOFError):
            pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
