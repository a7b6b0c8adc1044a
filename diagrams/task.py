"""The whole robot as the memo's system S(c): a command in, a ThrowResult out.

``ThrowTask`` builds the diagram of ``diagrams.diagram`` once and runs each throw from a
clone of one prepared Context (the truth's masses and inertias, the arm at 225°, the ball
seated): ``task.throw(c, seed=...)`` returns the ThrowResult; ``task.simulate(c, ...)``
returns it with the throw's final Context, for whoever reads the loggers. A ``ThrowLog``
(``diagrams.results``) passed to the task gets every throw as a JSON line as it lands.

Names follow the memo: command c (the throw's duration, s), performance p (the hit height,
m), error e = p − p_d.

With ``target.commands: 2`` the task is the m = 2 one: commands (c, ψ), ψ the azimuth the yaw
servo is to reach before the swing [rad], and performance p = (hit height, hit lateral
position) [m]; its model is ``systems.ballistic_model_2d.ThrowModel2D``. The yaw moves after
the settle (the fast path's cached settle is ψ-free) and the swing starts once it is held.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common import RandomDistribution, RandomGenerator
from pydrake.geometry import Meshcat
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.primitives import RandomSource

from diagrams.diagram import FlightDiagram, ThrowDiagram, build_diagram, build_flight_diagram
from diagrams.results import ThrowLog, ThrowResult, finite_or_none
from diagrams.robot import plate_span, set_initial_state
from diagrams.scenario import Scenario, default_scenario
from systems.ballistic_model import ThrowModel
from systems.ballistic_model_2d import MAX_AZIMUTH, ThrowModel2D
from systems.plate_monitor import Impact
from systems.release_detector import Release

# The commands the robot runs: a swing of 10 ms to 5 s. Outside, a throw is refused as an
# outcome ("out_of_range") without simulating. Inside, 20–80 ms give arm failures,
# 100–180 ms hits and 200 ms and more misses (default scenario): all outcomes.
COMMAND_RANGE = (0.010, 5.0)  # [s]
RELEASE_GRACE = 0.5  # after the swing, a ball still seated is "never released" [s]
# A throw whose arm strays this far from its trajectory, and whose ball misses, is an arm failure.
ARM_FAILURE_TRACKING_ERROR = math.radians(30.0)
# The fast path hands the ball to the flight diagram once the release is final and this long
# after the swing's end (so the arm's logs hold the whole swing) [s].
HANDOFF_AFTER_SWING = 0.02
HANDOFF_POLL = 0.01  # while the release is not yet final, look again this much later [s]
# The flight's error-controlled integrator (RK3): its target accuracy, and a step no longer
# than the sensors' sample period (which bounds it anyway).

FLIGHT_INTEGRATOR = "runge_kutta3"
FLIGHT_ACCURACY = 1e-6


def model_of(scenario: Scenario) -> ThrowModel | ThrowModel2D:
    """The model Ŝ that the scenario's robot believes in (ThrowModel2D when m = 2)."""
    plane = ThrowModel(link_length=scenario.model.link_length,
                       release_angle_deg=scenario.model.release_angle_deg,
                       plate_x=scenario.target.plate_x)
    return ThrowModel2D(plane) if scenario.target.commands == 2 else plane


def lateral_seed(seed: int) -> int:
    """The lateral camera's seed for a throw's seed: an independent 32-bit stream."""
    return int(np.random.SeedSequence([int(seed), 1]).generate_state(1)[0])


# The simulator's failures that mean the arm failed: its contact solver could not follow a
# state that left every physical bound. Any other exception is a bug, and propagates.
ARM_FAILURE_MESSAGES = ("failed to converge", "did not converge", "contact solver",
                        "SapSolver", "not finite", "NaN")


def _is_arm_failure(error: RuntimeError) -> bool:
    return any(marker in str(error) for marker in ARM_FAILURE_MESSAGES)


class ThrowTask:
    """The whole robot as the memo's system S(c): command in, measured hit height out.

    The diagram is built once; each throw clones a prepared default Context, sets the
    command c and the camera's seed in it, and simulates until the plate monitor or the
    release detector ends the throw, or the flight times out.
    """

    def __init__(self, scenario: Scenario | None = None, *, meshcat: Meshcat | None = None,
                 log: ThrowLog | None = None):
        self.scenario = scenario if scenario is not None else default_scenario()
        self.model = model_of(self.scenario)
        self.meshcat = meshcat
        self.log = log
        self.parts: ThrowDiagram = build_diagram(self.scenario, meshcat=meshcat)
        self.diagram = self.parts.diagram
        self._default_context = self.diagram.CreateDefaultContext()
        robot = self.parts.robot
        set_initial_state(robot, robot.plant.GetMyMutableContextFromRoot(self._default_context),
                          self.scenario)
        self._settled_context = None  # the fast path's settle, computed at its first throw
        self._flight: FlightDiagram | None = None
        self._flight_context = None
        # Draws the camera's unit Gaussian for a seed as the diagram's source does: its value
        # after the periodic update at t = 0 (the fast path starts after that update).
        self._noise_sampler = RandomSource(RandomDistribution.kGaussian, 1, 1e3)
        self.m = self.scenario.target.commands
        self.plate_span = plate_span(robot.plant, robot.scene_graph, robot.plate_body)
        self.last_ball_path = None  # with a Meshcat: the last simulated throw's ball path

    @property
    def fast(self) -> bool:
        """Whether throws take the fast path (a Meshcat recording takes the reference path)."""
        return self.scenario.simulation.path == "fast" and self.meshcat is None

    @property
    def c0(self) -> float:
        """The inverse model's first command c₀ = Ŝ⁻¹(p_d) [s]; ValueError if out of reach."""
        return float(self.model.S_hat_inv(self.p_d)[0])

    @property
    def p_d(self) -> np.ndarray:
        """The desired performance: [height] (m = 1) or [height, lateral] (m = 2) [m]."""
        target = self.scenario.target
        return np.array([target.height] if self.m == 1 else [target.height, target.lateral])

    @property
    def swing_start(self) -> float:
        """When the swing starts [s]: after the settle, and for m = 2 the yaw's move and hold."""
        sim, servo = self.scenario.simulation, self.scenario.servo
        if self.m == 1:
            return sim.settle_time
        return sim.settle_time + servo.yaw_move_time + servo.yaw_hold_time

    def default_context(self):
        """A clone of the prepared Context every throw starts from."""
        return self._default_context.Clone()

    def throw(self, c, *, seed: int = 0) -> ThrowResult:
        """Simulates one throw with duration c [s] (m = 2: c = (duration [s], ψ [rad]))."""
        return self.simulate(c, seed=seed)[0]

    __call__ = throw

    # -- the task interface (systems.learning.Task) ------------------------------------------
    @property
    def sigma(self) -> float:
        """The camera noise the robot assumes in its readings [m]."""
        return self.scenario.truth.camera_noise_sigma

    def begin(self, *, seed: int = 0) -> None:
        """A throwing session has no context: every throw starts from the same seated ball."""
        return None

    def attempt(self, c, *, seed: int = 0) -> ThrowResult:
        """One attempt of the task: a throw."""
        return self.throw(c, seed=seed)

    def simulate(self, c: float, *, seed: int = 0):
        """One throw: (ThrowResult, the throw diagram's Context at its end, or None if it was
        not simulated). On the fast path that Context ends at the hand-off, after the swing."""
        commands = np.asarray(c, dtype=float).reshape(-1)
        c, psi = float(commands[0]), None
        target = self.scenario.target.height
        extra = {}
        if self.m == 2:
            if len(commands) != 2:
                raise ValueError(f"the m = 2 task takes commands (c, ψ), got {commands}")
            psi = float(commands[1])
            extra = dict(azimuth=psi, target_lateral=self.scenario.target.lateral)
        low, high = COMMAND_RANGE
        refusal = None
        if not (low <= c <= high):
            refusal = (f"the robot runs commands of {low * 1e3:g} ms to "
                       f"{high * 1e3:g} ms, not {c * 1e3:g} ms")
        elif psi is not None and not abs(psi) <= MAX_AZIMUTH:
            refusal = (f"the robot yaws within ±{math.degrees(MAX_AZIMUTH):g}°, "
                       f"not {math.degrees(psi):g}°")
        if refusal is not None:
            result = ThrowResult(command=c, status="out_of_range", seed=seed, target_height=target,
                                 message=refusal, **extra)
            self._log(result)
            return result, None
        sim = self.scenario.simulation
        t0 = self.swing_start
        end = t0 + c + sim.max_flight_time
        if self.fast:
            context = self.settled_context().Clone()
            self._set_camera_noise(context, seed)
        else:
            context = self._default_context.Clone()
            # The seed draws the camera's noise; only the noise source is randomized, so
            # the prepared plant state stays as it is.
            noise = self.parts.camera_noise
            noise.SetRandomContext(noise.GetMyMutableContextFromRoot(context),
                                   RandomGenerator(int(seed)))
            if self.parts.lateral_noise is not None:
                lateral = self.parts.lateral_noise
                lateral.SetRandomContext(lateral.GetMyMutableContextFromRoot(context),
                                         RandomGenerator(lateral_seed(seed)))
        self._set_command(context, c, psi)
        simulator = Simulator(self.diagram, context)
        simulator.Initialize()
        if self.meshcat is not None:
            self.meshcat.DeleteRecording()  # each throw's animation is that throw's alone
            self.meshcat.StartRecording(frames_per_second=120)
        message, flight_context = "", None
        try:
            if self.fast:
                status = self._advance_to_handoff(simulator, t0 + c + HANDOFF_AFTER_SWING, end)
                if status is None:
                    flight_context, message = self._fly(context, end)
                else:
                    message = status
            else:
                status = simulator.AdvanceTo(end)
                if status.reason() != status.reason().kReachedBoundaryTime:
                    message = status.FormatMessage()
        except RuntimeError as e:
            if not _is_arm_failure(e):
                raise
            result = ThrowResult(command=c, status="arm_failure", seed=seed, target_height=target,
                                 message=str(e).strip().splitlines()[0], **extra)
            self._log(result)
            return result, context
        finally:
            if self.meshcat is not None:
                self.meshcat.StopRecording()
                self.meshcat.PublishRecording()
                self.last_ball_path = self.ball_path(context)
        result = self._result(context, c, seed, t0, message, flight_context)
        if self.m == 2:
            result.azimuth, result.target_lateral = psi, self.scenario.target.lateral
            impact = self._impact(context, flight_context)
            if impact["status"] == Impact.HIT:
                result.hit_lateral = finite_or_none(impact["y_measured"])
                result.hit_lateral_true = finite_or_none(impact["y_true"])
        self._log(result)
        return result, context

    # -- the fast path ----------------------------------------------------------------------
    def _set_command(self, context, c: float, psi: float | None = None) -> None:
        p, t0 = self.parts, self.swing_start
        p.trajectory.set_command(p.trajectory.GetMyMutableContextFromRoot(context), c, t0)
        if p.yaw_servo is not None:
            p.yaw_servo.set_command(p.yaw_servo.GetMyMutableContextFromRoot(context),
                                    0.0 if psi is None else psi,
                                    self.scenario.simulation.settle_time)
        p.release.set_deadline(p.release.GetMyMutableContextFromRoot(context),
                               t0 + c + RELEASE_GRACE)

    def settled_context(self):
        """The prepared Context simulated through the settle, once: before t0 nothing
        depends on the command or the seed (the trajectory holds θ0)."""
        if self._settled_context is None:
            context = self._default_context.Clone()
            self._set_command(context, COMMAND_RANGE[0])
            simulator = Simulator(self.diagram, context)
            simulator.Initialize()
            settle = self.scenario.simulation.settle_time
            simulator.AdvanceTo(settle)
            # The loggers published at t = settle as this simulation ended; each throw's own
            # Simulator publishes there again as it starts, so keep only the earlier samples.
            sinks = [self.parts.arm_log, self.parts.desired_log, self.parts.torque_log]
            if self.parts.yaw_log is not None:
                sinks.append(self.parts.yaw_log)
            for sink in sinks:
                log = sink.FindMutableLog(context)
                times, data = log.sample_times().copy(), log.data().copy()
                log.Clear()
                for k in np.flatnonzero(times < settle):
                    log.AddData(times[k], data[:, k])
            self._settled_context = context
        return self._settled_context

    def _set_camera_noise(self, context, seed: int) -> None:
        sources = [(self.parts.camera_noise, int(seed))]
        if self.parts.lateral_noise is not None:
            sources.append((self.parts.lateral_noise, lateral_seed(seed)))
        sampler = self._noise_sampler
        for noise, noise_seed in sources:
            sampler_context = sampler.CreateDefaultContext()
            sampler.SetRandomContext(sampler_context, RandomGenerator(noise_seed))
            Simulator(sampler, sampler_context).AdvanceTo(0.0)  # its update at t = 0
            noise.GetMyMutableContextFromRoot(context).get_mutable_discrete_state(
                0).SetFromVector(sampler_context.get_discrete_state(0).CopyToVector())

    def _advance_to_handoff(self, simulator, handoff: float, end: float) -> str | None:
        """Steps the throw diagram to the hand-off: the swing over and the release final.

        Returns None when the ball is to be handed over, or the message of a throw that ended
        in this diagram (hit, missed, never released)."""
        p = self.parts
        context = simulator.get_context()
        t = min(handoff, end)
        while True:
            status = simulator.AdvanceTo(t)
            if status.reason() != status.reason().kReachedBoundaryTime:
                return status.FormatMessage()
            if p.monitor.read(p.monitor.GetMyContextFromRoot(context))["status"] != Impact.FLYING:
                return ""
            if p.release.read(p.release.GetMyContextFromRoot(context))["phase"] == Release.RELEASED:
                return None
            if t >= end:
                return ""
            t = min(t + HANDOFF_POLL, end)

    def _flight_parts(self):
        if self._flight is None:
            self._flight = build_flight_diagram(self.scenario)
            context = self._flight.diagram.CreateDefaultContext()
            f = self._flight.flight
            f.ball_body.SetSpatialInertiaInBodyFrame(
                f.plant.GetMyMutableContextFromRoot(context),
                SpatialInertia.SolidSphereWithMass(self.scenario.truth.ball_mass, f.ball_radius))
            self._flight_context = context
        return self._flight, self._flight_context

    def _fly(self, context, end: float):
        """Hands the ball, the drag's held force, the monitor's frame and the camera's noise
        over to the flight diagram, and simulates the flight to its end.

        Returns the flight's Context and the message of its end."""
        p = self.parts
        flight, prepared = self._flight_parts()
        fc = prepared.Clone()
        fc.SetTime(context.get_time())
        robot, f = p.robot, flight.flight
        plant_context = robot.plant.GetMyContextFromRoot(context)
        flight_plant_context = f.plant.GetMyMutableContextFromRoot(fc)
        f.plant.SetPositionsAndVelocities(
            flight_plant_context, f.ball,
            robot.plant.GetPositionsAndVelocities(plant_context, robot.ball))
        pairs = [(flight.monitor, p.monitor), (flight.camera_noise, p.camera_noise)]
        if p.lateral_noise is not None:
            pairs.append((flight.lateral_noise, p.lateral_noise))
        for mine, theirs in pairs:
            mine.GetMyMutableContextFromRoot(fc).get_mutable_discrete_state(0).SetFromVector(
                theirs.GetMyContextFromRoot(context).get_discrete_state(0).CopyToVector())
        if flight.drag is not None:
            flight.drag.set_held_force(flight.drag.GetMyMutableContextFromRoot(fc),
                                       p.drag.held_force(p.drag.GetMyContextFromRoot(context)))
        simulator = Simulator(flight.diagram, fc)
        integrator = ResetIntegratorFromFlags(simulator, FLIGHT_INTEGRATOR,
                                              self.scenario.simulation.sample_period)
        if FLIGHT_ACCURACY is not None:
            integrator.set_target_accuracy(FLIGHT_ACCURACY)
        simulator.Initialize()
        status = simulator.AdvanceTo(end)
        message = ""
        if status.reason() != status.reason().kReachedBoundaryTime:
            message = status.FormatMessage()
        return fc, message

    def _log(self, result: ThrowResult) -> None:
        if self.log is not None:
            self.log.write(dict(scenario=self.scenario.name, **result.to_json()))

    def _impact(self, context, flight_context=None) -> dict:
        p = self.parts
        if flight_context is None:
            return p.monitor.read(p.monitor.GetMyContextFromRoot(context))
        monitor = self._flight.monitor
        return monitor.read(monitor.GetMyContextFromRoot(flight_context))

    def _result(self, context, c, seed, t0, message, flight_context=None) -> ThrowResult:
        p = self.parts
        impact = self._impact(context, flight_context)
        release = p.release.read(p.release.GetMyContextFromRoot(context))
        result = ThrowResult(command=c, status="hit", seed=seed,
                             target_height=self.scenario.target.height, message=message)
        if release["phase"] in (Release.LEAVING, Release.RELEASED):
            result.release_angle = finite_or_none(release["angle"])
            result.release_time = finite_or_none(release["t"] - t0)
            result.release_speed = finite_or_none(release["speed"])
            result.release_flight_angle = finite_or_none(release["flight_angle"])
            (t_log, _, rate_log), _ = self.arm_logs(context)
            if len(t_log) and t_log[0] <= release["t"] <= t_log[-1]:
                result.release_rate = finite_or_none(np.interp(release["t"], t_log, rate_log))
        if impact["status"] == Impact.HIT:
            result.message = ""  # the monitor's termination is how every hit ends
            result.hit_height = finite_or_none(impact["z_measured"])
            result.hit_height_true = finite_or_none(impact["z_true"])
            if result.release_time is not None:
                result.flight_time = impact["t"] - t0 - result.release_time
        elif (stray := self.tracking_error(context)) > ARM_FAILURE_TRACKING_ERROR:
            result.status = "arm_failure"
            result.message = (result.message or "") + (
                f" the arm missed its trajectory by {math.degrees(stray):.0f}°")
        elif release["phase"] == Release.NEVER or (
                release["phase"] == Release.SEATED and impact["status"] == Impact.FLYING):
            result.status = "never_released"
        else:
            result.status = "missed_plate"
            bottom, top = self.plate_span
            z = impact.get("crossing_z", math.nan)
            result.miss_side = "above" if z > top else "below" if z < bottom else None
            if result.miss_side is not None:
                result.plate_span = self.plate_span
        return result

    def tracking_error(self, context) -> float:
        """The largest |θ − θd| over the logged throw [rad] (inf if θ was not finite)."""
        robot = self.parts.robot
        q_end = robot.shoulder.get_angle(robot.plant.GetMyContextFromRoot(context))
        if not math.isfinite(q_end):
            return math.inf
        (_, q, _), (_, qd, _) = self.arm_logs(context)
        if not len(q):
            return 0.0
        stray = np.abs(q - qd)
        return float(np.max(stray)) if np.all(np.isfinite(stray)) else math.inf

    def arm_logs(self, context):
        """(t, θ, θ̇) measured and (t, θd, θ̇d) desired, from the VectorLogSinks of a throw."""
        arm = self.parts.arm_log.FindLog(context)
        desired = self.parts.desired_log.FindLog(context)
        return ((arm.sample_times(), arm.data()[0], arm.data()[1]),
                (desired.sample_times(), desired.data()[0], desired.data()[1]))

    def ball_path(self, context):
        """The ball's centre [m], 3×N at the logger's samples, from the ball logger that a
        task with a Meshcat has (None without one)."""
        if self.parts.ball_log is None:
            return None
        ball = self.parts.robot.ball_state(self.parts.ball_log.FindLog(context).data())
        return np.array([ball.x, ball.y, ball.z])
