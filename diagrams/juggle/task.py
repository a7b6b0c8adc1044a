"""The juggle as a task: ``JuggleTask`` implements the task interface of
``systems.learners.protocols.Task`` (``m``, ``model``, ``p_d``, ``sigma``, ``begin``, ``attempt``).

One continuous simulation per juggle: ``begin(seed=...)`` drops the ball and returns the first
incoming state as the camera estimated it; each ``attempt(c, seed=...)`` advances the same
Simulator through one hit: the planner (``systems.models.stroke_planner``) picks the impact time and
height from the estimated incoming ball and plans the stroke to hit it with c = (v_p, α, β);
the plant's contact makes the bounce; the camera's frames after it, fitted by
``systems.models.ball_flight``, give p (the apex, and where the ball will come down through the
impact plane) and the next incoming state, the result's ``context``. When the ball leaves the
paddle's reach, the result is "dropped" and ``final``.
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import SimulatorStatus
from pydrake.trajectories import PiecewisePolynomial

from diagrams.juggle.diagram import (
    build_juggle_diagram,
    fresh_integrator,
    make_juggle_simulator,
    set_juggle_initial_state,
)
from diagrams.juggle.results import JuggleResult
from diagrams.juggle.scenario import JuggleScenario, load_juggle_scenario
from diagrams.seeds import check_seed, seed_stream
from systems.juggle.hit_monitor import Juggle
from systems.juggle.paddle_servo import set_plan
from systems.models.ball_flight import fit_flight
from systems.models.juggle_model import GRAVITY, JuggleModel
from systems.models.stroke_planner import plan_stroke

# The commands the paddle can give: |v_p| up to 3 m/s, tilts inside the joints' ±0.35 rad.
COMMAND_LIMITS = np.array([3.0, 0.35, 0.35])
LATE = 0.5  # a ball not hit this long after its expected impact has been missed [s]
FIT_FRAMES = 3  # the fewest frames a flight's fit uses (the scenario's MIN_FIT_FRAMES leaves them)
# How much faster than its plan the servoed paddle may move at impact, in the bounce's energy
# check [m/s] (the default juggle's servo follows its stroke within a few cm/s).
ENERGY_BOUND_FACTOR = 2.0  # how far past the restitution-1 bound a bounce must gain to be refused
SERVO_SPEED_MARGIN = 0.5


class _TooFewFrames(Exception):
    """The camera saw fewer than FIT_FRAMES frames of a flight."""


def attempt_seed(seed: int) -> int:
    """The camera's seed for an attempt's seed: a stream apart from ``begin``'s (learn() gives
    attempt 0 the session's seed, which ``begin`` used for the drop)."""
    return seed_stream(seed, 2)


def _hold(q) -> PiecewisePolynomial:
    """A plan that holds the joints at q."""
    q = np.asarray(q, dtype=float).reshape(3, 1)
    return PiecewisePolynomial.CubicHermite([0.0, 1.0], np.hstack([q, q]), np.zeros((3, 2)))


class JuggleTask:
    """The juggling robot as p = S(c; s): one hit per ``attempt``."""

    task_name = "juggle"  # its registry spec's name (diagrams.juggle.TASK)
    m = 3

    def __init__(self, scenario: JuggleScenario | None = None, *, meshcat: Meshcat | None = None):
        if scenario is not None and not isinstance(scenario, JuggleScenario):
            raise ValueError(f"scenario must be a juggle scenario (diagrams.juggle.scenario.JuggleScenario), "
                             f"got {type(scenario).__name__}")
        self.scenario = load_juggle_scenario() if scenario is None else scenario
        self.meshcat = meshcat  # with one, the diagram draws into it and logs the ball's path
        self.juggle = build_juggle_diagram(self.scenario, meshcat=meshcat)
        self.simulator = make_juggle_simulator(self.juggle, self.scenario)
        self.advance_seconds = 0.0  # wall time spent in Simulator.AdvanceTo, all juggles
        self.model = JuggleModel(restitution=self.scenario.model.restitution, gravity=GRAVITY,
                                 max_tilt=float(COMMAND_LIMITS[1]))
        self.p_d = np.array([self.scenario.planner.apex_height, 0.0, 0.0])
        self.sigma = self.scenario.truth.camera_noise_sigma
        self.frame_period = 1.0 / self.scenario.simulation.camera_rate
        self._plan = None
        self._flight = None
        self._incoming = None
        self._final = True
        self._after = 0.0  # frames after this time belong to the current flight

    # -- reading the diagram -------------------------------------------------------------
    @property
    def context(self):
        return self.simulator.get_context()

    def _monitor(self) -> dict:
        monitor = self.juggle.monitor
        return monitor.read(monitor.GetMyContextFromRoot(self.context))

    def _frames(self, after: float):
        log = self.juggle.camera_log.FindLog(self.context)
        data = log.data()
        keep = (data[0] > after + 1e-9) & np.isfinite(data[0])
        return data[0, keep], data[1:, keep].T

    def _seed_camera(self, seed: int) -> None:
        noise = self.juggle.camera_noise
        noise.SetRandomContext(noise.GetMyMutableContextFromRoot(self.simulator.get_mutable_context()),
                               RandomGenerator(int(seed)))

    def _estimate(self, after: float):
        """The flight since ``after`` from the camera's frames, and the incoming state it predicts
        (``_TooFewFrames`` with fewer than FIT_FRAMES frames)."""
        z_c = self.juggle.z_plane
        times, positions = self._frames(after)
        if times.size < FIT_FRAMES:
            raise _TooFewFrames(times.size)
        flight = fit_flight(times, positions, gravity=GRAVITY)
        t_cross = flight.crossing_time(z_c)
        s = flight.state_at(t_cross)
        s[2] -= z_c
        return flight, t_cross, s

    def _advance(self, t: float) -> bool:
        """Advances to t; False if the ball left (the monitor ended the simulation) first.
        Its wall time adds up in ``advance_seconds`` (the benchmark's share in AdvanceTo)."""
        if t > self.context.get_time():
            start = time.perf_counter()
            status = self.simulator.AdvanceTo(t)
            self.advance_seconds += time.perf_counter() - start
            if status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition:
                return False
        return self._monitor()["status"] == Juggle.JUGGLING

    def ball_path(self) -> np.ndarray | None:
        """The ball's centre [m], 3×N, at the camera's instants since ``begin`` (with a Meshcat
        only, else None)."""
        if self.juggle.ball_log is None:
            return None
        ball = self.juggle.ball_state(self.juggle.ball_log.FindLog(self.context).data())
        return np.array([ball.x, ball.y, ball.z])

    # -- the task interface ----------------------------------------------------------------
    def begin(self, *, seed: int) -> np.ndarray:
        """Drops the ball on the paddle at rest; returns the first incoming state, estimated."""
        seed = check_seed(seed)
        sim = self.scenario.simulation
        context = self.simulator.get_mutable_context()
        self.juggle.diagram.SetDefaultContext(context)
        context.SetTime(0.0)
        self.juggle.camera_log.FindMutableLog(context).Clear()
        if self.juggle.ball_log is not None:
            self.juggle.ball_log.FindMutableLog(context).Clear()
        set_juggle_initial_state(self.juggle, self.juggle.plant.GetMyMutableContextFromRoot(context),
                                 self.scenario)
        self._plan = _hold(np.zeros(3))
        set_plan(self.juggle.servo, self._plan)
        self._seed_camera(seed)
        fresh_integrator(self.simulator, self.scenario)  # a session is a function of its seed
        self.simulator.Initialize()
        fall = np.sqrt(2 * sim.drop_height / GRAVITY)
        # Plan with the last 0.2 s of the fall left (at least 5 frames seen).
        self._advance(max(fall - 0.2, 5 * self.frame_period))
        self._after = -1.0
        try:
            self._flight, self._t_cross, self._incoming = self._estimate(self._after)
        except _TooFewFrames as e:
            raise ValueError(f"the scenario's camera saw {e.args[0]} frames of the drop before "
                             f"the first hit, the fit needs {FIT_FRAMES}: raise "
                             f"simulation.camera_rate or simulation.drop_height") from None
        self._final = False
        return self._incoming.copy()

    def attempt(self, c, *, seed: int) -> JuggleResult:
        """One hit with c = (v_p, α, β); the result's ``context`` is the next incoming ball."""
        seed = check_seed(seed)
        if self._final:
            raise RuntimeError("the juggle has ended (or not begun): call begin() first")
        c = np.asarray(c, dtype=float).reshape(-1)
        if c.shape != (3,):
            raise ValueError(f"a hit's command is (v_p, α, β), got {c}")
        cfg = self.scenario.planner
        incoming = self._incoming.copy()
        result = JuggleResult(command=c.copy(), status="hit", seed=int(seed), p_d=self.p_d.copy(),
                              incoming=incoming, t_planned=float(self._t_cross))
        before = self._monitor()
        if not (np.all(np.isfinite(c)) and np.all(np.abs(c) <= COMMAND_LIMITS)):
            result.status, result.final = "out_of_range", True
            result.message = (f"the command {np.round(c, 4).tolist()} is beyond the paddle's "
                              f"limits ±{COMMAND_LIMITS.tolist()}; the ball was not hit")
            self._final = True
            return result
        self._seed_camera(attempt_seed(seed))
        t_now = self.context.get_time()
        start = np.column_stack([self._plan.value(t_now).reshape(3),
                                 self._plan.EvalDerivative(t_now, 1).reshape(3),
                                 self._plan.EvalDerivative(t_now, 2).reshape(3)])
        stroke = plan_stroke(t_now=t_now, start=start, t_impact=self._t_cross, c=c,
                             ball_xy=incoming[:2], radius=self.juggle.ball_radius,
                             impact_acceleration=cfg.impact_acceleration,
                             return_time=cfg.return_time, tilt_lead=cfg.tilt_lead,
                             min_stroke_time=cfg.min_stroke_time)
        self._plan = PiecewisePolynomial.CubicHermite(stroke.times, stroke.positions, stroke.velocities)
        set_plan(self.juggle.servo, self._plan)
        self.simulator.get_mutable_context().SetTime(t_now)  # the plan changed: drop cached values
        # Through the impact, until the monitor has counted the bounce (or the ball has left).
        going = self._advance(stroke.t_impact + 2 * self.frame_period)
        while going and self._monitor()["hits"] == before["hits"] \
                and self.context.get_time() < stroke.t_impact + LATE:
            going = self._advance(self.context.get_time() + self.frame_period)
        after = self._monitor()
        result.hits = after["hits"]
        last_hit = before["t_hit"] if np.isfinite(before["t_hit"]) else -np.inf
        if np.isfinite(after["t_cross"]) and after["t_cross"] > last_hit:  # this ball's crossing
            result.incoming_landing_true = np.array([after["x_cross"], after["y_cross"]])
        if after["hits"] == before["hits"]:
            return self._dropped(result, self._miss_message(result.incoming_landing_true))
        # The flight after the bounce: frames until past its apex (and at least the fit window).
        t_hit = after["t_hit"]
        result.t_hit = t_hit
        gained = self._energy_gained(after, t_hit)
        if gained:
            return self._dropped(result, gained)
        if not self._advance(t_hit + cfg.fit_window):
            return self._dropped(result, "the ball left the paddle's reach after the hit")
        try:
            flight, _, _ = self._estimate(t_hit)
            t_apex = flight.t0 + max(flight.v0[2], 0.0) / GRAVITY
            if t_apex + self.frame_period > self.context.get_time():
                if not self._advance(t_apex + self.frame_period):
                    return self._dropped(result, "the ball left the paddle's reach after the hit")
            self._flight, self._t_cross, self._incoming = self._estimate(t_hit)
        except _TooFewFrames as e:
            return self._dropped(result, f"the camera saw {e.args[0]} frames of the flight after the "
                                         f"hit, its fit needs {FIT_FRAMES} (planner.fit_window × "
                                         f"simulation.camera_rate too small)")
        if not np.isfinite(self._t_cross):
            return self._dropped(result, "the camera saw no flight back to the paddle")
        result.frames = self._flight.frames
        result.apex_true = self._monitor()["z_max"] - self.juggle.z_plane
        result.p = np.array([self._flight.apex - self.juggle.z_plane, *self._incoming[:2]])
        result.context = self._incoming.copy()
        return result

    def _miss_message(self, landing) -> str:
        """Why no bounce was seen: where the ball came down through the impact plane, if it did."""
        if landing is None:
            return "the paddle missed the ball"
        x, y = landing
        where = f"({x:+.3f}, {y:+.3f}) m"
        if max(abs(x), abs(y)) > self.juggle.half_width:
            return f"the paddle missed the ball: it came down outside the paddle's face, at {where}"
        return (f"the paddle missed the ball: it came down over the paddle's face, at {where}, and "
                f"did not bounce within simulation.reach below the impact plane (the paddle too low "
                f"or too late, or the ball stepped through it)")

    def _energy_gained(self, state: dict, t_hit: float) -> str:
        """A message if the bounce gave the ball more energy than an impact with a restitution of
        at most 1 can, else "".

        Relative to the paddle's face the ball leaves no faster than it came (a restitution ≤ 1,
        friction that only takes): its speed after is at most |v_in| + 2 v_p, so its energy per
        unit mass gains at most 2 v_p (|v_in| + v_p), v_p the paddle's speed. v_p is bounded by
        the plan's fastest stroke between the frames either side of the bounce plus
        SERVO_SPEED_MARGIN, |v_in| by the incoming ball's speed at the lowest a juggling ball
        goes (``reach`` below the impact plane). An integrator that does not resolve the contact
        (a step longer than it) breaks the bound by far: the run reports it instead of a hit.
        """
        times = np.linspace(t_hit - self.frame_period, t_hit, 21)
        v_p = max(abs(float(self._plan.EvalDerivative(t, 1)[0, 0])) for t in times) + SERVO_SPEED_MARGIN
        v_in = np.sqrt(2 * max(state["energy_in"] + GRAVITY * self.scenario.simulation.reach, 0.0))
        # Twice the bound: the servo's true speed at the bounce is not the plan's, and a real
        # bounce under learning's larger strokes came within 10 % of it; an unresolved contact
        # breaks it tenfold.
        allowed = ENERGY_BOUND_FACTOR * 2 * v_p * (v_in + v_p)
        gained = state["energy_out"] - state["energy_in"]
        if gained <= allowed:
            return ""
        return (f"the bounce gave the ball {gained:.2f} J/kg, more than the {allowed:.2f} J/kg a "
                f"restitution of at most 1 allows off a paddle at {v_p:.2f} m/s: the simulation "
                f"did not resolve the contact (simulation.integration_scheme, max_step_size, accuracy)")

    def _dropped(self, result: JuggleResult, message: str) -> JuggleResult:
        result.status, result.final, result.message = "dropped", True, message
        self._final = True
        return result


class ModelOnly:
    """No learning: every hit's command is the model's, c = Ŝ⁻¹(p_d; s) for the incoming ball
    (the learner protocol of ``systems.learners.protocols``; its ``observe`` ignores the errors)."""

    name = "no learning"
    last_rule, last_clipped, delta = "model", False, None

    def __init__(self, model, p_d):
        self.model, self.p_d = model, np.asarray(p_d, dtype=float)

    def first_command(self) -> np.ndarray:
        return np.asarray(self.model.S_hat_inv(self.p_d), dtype=float)

    next_command = first_command

    def observe(self, c, e) -> None:
        pass
