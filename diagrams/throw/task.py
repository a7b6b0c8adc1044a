"""The whole robot as the memo's system S(c): a command in, a ThrowResult out.

``ThrowTask`` is the task: it checks the commands, has the scenario's path
(``diagrams.throw.paths``: ``FastPath`` or ``ReferencePath``) simulate them from one prepared
Context (the truth's masses and inertias, the arm at 225°, the ball seated), and scores the
path's ``RunRecord``: ``task.throw(c, seed=...)`` returns the ThrowResult;
``task.simulate(c, ...)`` returns it with the throw diagram's final Context, for whoever
reads the loggers. A ``AttemptLog`` (``diagrams.results``) passed to the task gets every throw
as a JSON line as it lands. A Meshcat records the throw the numbers come from.

Names follow the memo: command c (the throw's duration, s), performance p (the hit height,
m), error e = p − p_d.

With ``target.commands: 2`` the task is the m = 2 one: commands (c, ψ), ψ the azimuth the yaw
servo is to reach before the swing [rad], and performance p = (hit height, hit lateral
position) [m]; its model is ``systems.models.ballistic_model_2d.ThrowModel2D``. The yaw moves after
the settle (the fast path's cached settle is ψ-free) and the swing starts once it is held.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.geometry import Meshcat

from diagrams.logs import AttemptLog, finite_or_none
from diagrams.seeds import check_seed
from diagrams.throw.diagram import ThrowDiagram, build_diagram
from diagrams.throw.paths import FastPath, ReferencePath, swing_start
from diagrams.throw.plant import plate_span, set_initial_state
from diagrams.throw.records import RunRecord, arm_logs
from diagrams.throw.results import ThrowResult
from diagrams.throw.scenario import Scenario, default_scenario
from systems.models.ballistic_model import ThrowModel
from systems.models.ballistic_model_2d import MAX_AZIMUTH, ThrowModel2D
from systems.throw.plate_monitor import Impact
from systems.throw.release_detector import Release

# The commands the robot runs: a swing of 10 ms to 5 s. Outside, a throw is refused as an
# outcome ("out_of_range") without simulating. Inside, 20–80 ms give arm failures,
# 100–180 ms hits and 200 ms and more misses (default scenario): all outcomes.
COMMAND_RANGE = (0.010, 5.0)  # [s]
# A throw whose arm strays this far from its trajectory, and whose ball misses, is an arm failure.
ARM_FAILURE_TRACKING_ERROR = math.radians(30.0)
PATHS = {"fast": FastPath, "reference": ReferencePath}


def model_of(scenario: Scenario) -> ThrowModel | ThrowModel2D:
    """The model Ŝ that the scenario's robot believes in (ThrowModel2D when m = 2)."""
    plane = ThrowModel(link_length=scenario.model.link_length,
                       release_angle_deg=scenario.model.release_angle_deg,
                       plate_x=scenario.target.plate_x)
    return ThrowModel2D(plane) if scenario.target.commands == 2 else plane


def tracking_error(record: RunRecord) -> float:
    """The largest |θ − θd| over the logged throw [rad] (inf if θ was not finite)."""
    if not math.isfinite(record.final_angle):
        return math.inf
    if not len(record.arm.q):
        return 0.0
    stray = np.abs(record.arm.q - record.arm.q_desired)
    return float(np.max(stray)) if np.all(np.isfinite(stray)) else math.inf


class ThrowTask:
    """The whole robot as the memo's system S(c): command in, measured hit height out.

    The diagram is built once; each throw's path (the scenario's ``simulation.path``)
    clones a prepared Context, sets the command c and the camera's seed in it, and
    simulates until the plate monitor or the release detector ends the throw, or the flight
    times out. The task scores the path's record.
    """

    task_name = "throw"  # its registry spec's name (diagrams.throw.TASK)

    def __init__(self, scenario: Scenario | None = None, *, meshcat: Meshcat | None = None,
                 log: AttemptLog | None = None):
        if scenario is not None and not isinstance(scenario, Scenario):
            raise ValueError(f"scenario must be a throw scenario (diagrams.throw.scenario.Scenario), "
                             f"got {type(scenario).__name__}")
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
        self.path = PATHS[self.scenario.simulation.path](
            self.parts, self.scenario, self._default_context, meshcat=meshcat)
        self.m = self.scenario.target.commands
        self.plate_span = plate_span(robot.plant, robot.scene_graph, robot.plate_body)
        self.last_ball_path = None  # with a Meshcat: the last simulated throw's ball path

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
        return swing_start(self.scenario)

    def default_context(self):
        """A clone of the prepared Context every throw starts from."""
        return self._default_context.Clone()

    def throw(self, c, *, seed: int = 0) -> ThrowResult:
        """Simulates one throw with duration c [s] (m = 2: c = (duration [s], ψ [rad]))."""
        return self.simulate(c, seed=seed)[0]

    __call__ = throw

    # -- the task interface (systems.learners.protocols.Task) ------------------------------------------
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
        seed = check_seed(seed)
        commands = np.asarray(c, dtype=float).reshape(-1)
        if len(commands) != self.m:
            raise ValueError(f"c: the m = {self.m} task takes "
                             f"{'a duration c' if self.m == 1 else 'commands (c, ψ)'}, got {commands}")
        c, psi = float(commands[0]), None
        target = self.scenario.target.height
        extra = {}
        if self.m == 2:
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
        record = self.path.run(c, psi, seed)
        if self.meshcat is not None:
            self.last_ball_path = record.ball_path
        if record.failure:
            result = ThrowResult(command=c, status="arm_failure", seed=seed, target_height=target,
                                 message=record.message, **extra)
        else:
            result = self._result(record, c, seed)
            if self.m == 2:
                result.azimuth, result.target_lateral = psi, self.scenario.target.lateral
                if record.impact["status"] == Impact.HIT:
                    result.hit_lateral = finite_or_none(record.impact["y_measured"])
                    result.hit_lateral_true = finite_or_none(record.impact["y_true"])
        self._log(result)
        return result, record.context

    def settled_context(self):
        """The fast path's Context at the end of its settle (computed once)."""
        return self.path.settled_context()

    def _log(self, result: ThrowResult) -> None:
        if self.log is not None:
            self.log.write(dict(scenario=self.scenario.name, **result.to_json()))

    def _result(self, record: RunRecord, c, seed) -> ThrowResult:
        """The ThrowResult of a simulated throw, from its run record alone."""
        t0 = self.swing_start
        impact, release = record.impact, record.release
        result = ThrowResult(command=c, status="hit", seed=seed,
                             target_height=self.scenario.target.height, message=record.message)
        if release["phase"] in (Release.LEAVING, Release.RELEASED):
            result.release_angle = finite_or_none(release["angle"])
            result.release_time = finite_or_none(release["t"] - t0)
            result.release_speed = finite_or_none(release["speed"])
            result.release_flight_angle = finite_or_none(release["flight_angle"])
            t_log, rate_log = record.arm.t, record.arm.v
            if len(t_log) and t_log[0] <= release["t"] <= t_log[-1]:
                result.release_rate = finite_or_none(np.interp(release["t"], t_log, rate_log))
        if impact["status"] == Impact.HIT:
            result.message = ""  # the monitor's termination is how every hit ends
            result.hit_height = finite_or_none(impact["z_measured"])
            result.hit_height_true = finite_or_none(impact["z_true"])
            if result.release_time is not None:
                result.flight_time = impact["t"] - t0 - result.release_time
        elif (stray := tracking_error(record)) > ARM_FAILURE_TRACKING_ERROR:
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

    def arm_logs(self, context):
        """(t, θ, θ̇) measured and (t, θd, θ̇d) desired, from the VectorLogSinks of a throw."""
        return arm_logs(self.parts, context).pairs()
