"""The two ways a throw is simulated, each returning one ``RunRecord``
(``diagrams.throw.records``).

``ReferencePath`` steps the throw's diagram (``diagrams.throw.diagram.build_diagram``) at the
plant's time step through the whole throw. ``FastPath`` steps the same diagram, from a
settle computed once a scenario (kept in a ``diagrams.throw.settle_cache.SettleCache``),
until the release is final and the swing over, then hands the ball to the flight diagram
(``build_flight_diagram``: the ball alone on a continuous plant, with the same drag, camera
noise and plate monitor) and flies it with an error-controlled integrator; the camera's
draws it sets directly (``diagrams.throw.noise``). ``tests/throw/test_fast_path.py`` proves one
against the other. For the m = 2 robot the fast path also steps the yaw's move and hold,
before the swing, on the same diagram built with a coarser plant step (``YawPhase``, which
carries the throw's Context there and back with ``diagrams.throw.carry``);
``tests/throw/test_yaw_arm.py`` proves that against the reference.

Either path's ``run(c, psi, seed)`` returns a ``RunRecord``: what the plate monitor and the
release detector measured, the arm's logs, the ball's path (with a Meshcat), the end
message and the throw diagram's final Context. With a Meshcat both paths record the
simulation they run into the Meshcat's one recording; the fast path records its swing,
then its flight.
"""

from __future__ import annotations

import copy
import time

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.geometry import Meshcat
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig

from diagrams.throw.carry import add_samples, carry_state, join_logs, log_sinks
from diagrams.throw.diagram import FlightDiagram, ThrowDiagram, build_diagram, build_flight_diagram
from diagrams.throw.noise import camera_draws, lateral_seed
from diagrams.throw.records import Handoff, RunRecord, arm_logs
from diagrams.throw.scenario import Scenario, config_values
from diagrams.throw.sensor_loop import SensorLoop, handoff_monitor
from diagrams.throw.settle_cache import SETTLE_CACHE_SIZE, SettleCache
from systems.throw.release_detector import Release

RELEASE_GRACE = 0.5  # after the swing, a ball still seated is "never released" [s]
# The fast path hands the ball to the flight diagram once the release is final and this long
# after the swing's end (so the arm's logs hold the whole swing) [s].
HANDOFF_AFTER_SWING = 0.02
REPLAY_FPS = 120  # the Meshcat recording's frames per second

# The simulator's failures that mean the arm failed: its contact solver could not follow a
# state that left every physical bound. Any other exception is a bug, and propagates.
ARM_FAILURE_MESSAGES = ("failed to converge", "did not converge", "contact solver",
                        "SapSolver", "not finite", "NaN")


def is_arm_failure(error: RuntimeError) -> bool:
    return any(marker in str(error) for marker in ARM_FAILURE_MESSAGES)


def swing_start(scenario: Scenario) -> float:
    """When the swing starts [s]: after the settle, and for m = 2 the yaw's move and hold."""
    sim, servo = scenario.simulation, scenario.servo
    if scenario.target.commands == 1:
        return sim.settle_time
    return sim.settle_time + servo.yaw_move_time + servo.yaw_hold_time


def _status_message(status) -> str:
    return "" if status.reason() == status.reason().kReachedBoundaryTime else status.FormatMessage()


class YawPhase:
    """The m = 2 robot's yaw move and hold, stepped at ``simulation.yaw_time_step``.

    From the settle to the swing's start the base turns the arm to ψ and holds it there, the
    shoulder held at θ0 and the ball in its seat: nothing in that motion needs the swing's
    50 µs step. The fast path runs it on the throw's own diagram built with its plant at the
    coarser step (every LeafSystem, port and period the same), carrying the throw's Context
    there and back (``carry_state``); the loggers' samples of the phase join the throw's
    logs, so the record holds the whole throw. With a Meshcat the phase draws into the
    throw's recording."""

    def __init__(self, parts: ThrowDiagram, scenario: Scenario, meshcat: Meshcat | None = None):
        coarse = copy.deepcopy(scenario)
        coarse.simulation.time_step = scenario.simulation.yaw_time_step
        self.throw = parts
        self.parts = build_diagram(coarse, meshcat=meshcat, keep_scene=True)
        self._context = self.parts.diagram.CreateDefaultContext()

    def run(self, context, end: float) -> str | None:
        """Simulates the throw's context from its time to end [s] on the coarser plant, and
        sets context to the result. None, or the message of a throw that ended in the phase."""
        phase = self._context.Clone()
        carry_state(self.throw, context, self.parts, phase)
        simulator = Simulator(self.parts.diagram, phase)
        try:
            simulator.Initialize()
            status = simulator.AdvanceTo(end)
        finally:  # a failed phase too: the record reads where it stopped
            carry_state(self.parts, phase, self.throw, context)
            # The throw's own Simulator logs again at the instant the phase ended.
            join_logs(self.parts, phase, self.throw, context, before=phase.get_time())
        if status.reason() == status.reason().kReachedBoundaryTime:
            return None
        return _status_message(status)


class _Path:
    """What both paths share: the throw's diagram, its prepared Context, the commands.

    ``last_walls`` is where the last throw's wall time went [s], phase by phase: ``start``
    (the Context prepared), ``simulate`` (the reference's one simulation) or the fast path's
    ``yaw`` (m = 2), ``swing``, ``handoff`` and ``flight``, then ``record`` (the record read
    from the Contexts). The benchmark prints them; nothing else reads them."""

    name = ""
    last_handoff: Handoff | None = None  # the fast path's last hand-off

    def __init__(self, parts: ThrowDiagram, scenario: Scenario, default_context,
                 meshcat: Meshcat | None = None):
        self.parts, self.scenario, self.meshcat = parts, scenario, meshcat
        self._default_context = default_context
        self.swing_start = swing_start(scenario)
        self.last_walls: dict[str, float] = {}

    def _lap(self, phase: str, since: float) -> float:
        """Adds the wall time since ``since`` to the phase's in last_walls; returns now."""
        now = time.perf_counter()
        self.last_walls[phase] = self.last_walls.get(phase, 0.0) + now - since
        return now

    def set_command(self, context, c: float, psi: float | None = None) -> None:
        """The swing's duration c, the yaw's azimuth ψ (m = 2) and the release's deadline."""
        p, t0 = self.parts, self.swing_start
        p.trajectory.set_command(c, t0, context=context)
        if p.yaw_servo is not None:
            p.yaw_servo.set_command(0.0 if psi is None else psi,
                                    self.scenario.simulation.settle_time, context=context)
        p.release.set_deadline(p.release.GetMyMutableContextFromRoot(context),
                               t0 + c + RELEASE_GRACE)

    def end_time(self, c: float) -> float:
        return self.swing_start + c + self.scenario.simulation.max_flight_time

    def run(self, c: float, psi: float | None, seed: int) -> RunRecord:
        """Simulates one throw of duration c [s] (and azimuth ψ [rad], m = 2) with the
        camera noise of seed."""
        self.last_walls = {}
        tic = time.perf_counter()
        context = self.start(c, psi, seed)
        self._lap("start", tic)
        if self.meshcat is not None:
            self.meshcat.DeleteRecording()  # each throw's animation is that throw's alone
            self.meshcat.StartRecording(frames_per_second=REPLAY_FPS)
        flight_context = None
        try:
            message, flight_context = self.simulate(context, c, self.end_time(c))
        except RuntimeError as e:
            if not is_arm_failure(e):
                raise
            return RunRecord(context=context, message=str(e).strip().splitlines()[0],
                             failure=True, ball_path=self._ball_path(context, flight_context))
        finally:
            if self.meshcat is not None:
                self.meshcat.StopRecording()
                self.meshcat.PublishRecording()
        tic = time.perf_counter()
        record = self._record(context, message, flight_context)
        self._lap("record", tic)
        return record

    def simulate(self, context, c: float, end: float):
        """Simulates the prepared context to end: (message, the flight's Context or None)."""
        raise NotImplementedError

    def _monitor(self, context, flight_context):
        if flight_context is None:
            return self.parts.monitor, context
        return self._flight.monitor, flight_context

    def _record(self, context, message: str, flight_context=None) -> RunRecord:
        p = self.parts
        monitor, monitor_context = self._monitor(context, flight_context)
        robot = p.robot
        return RunRecord(
            context=context, message=message,
            impact=monitor.read(monitor.GetMyContextFromRoot(monitor_context)),
            release=p.release.read(p.release.GetMyContextFromRoot(context)),
            arm=arm_logs(p, context),
            final_angle=robot.shoulder.get_angle(robot.plant.GetMyContextFromRoot(context)),
            ball_path=self._ball_path(context, flight_context),
            handoff=self.last_handoff if flight_context is not None else None)

    def _ball_path(self, context, flight_context=None):
        """The ball's centre [m], 3×N, from the ball loggers a Meshcat brings (else None)."""
        if self.parts.ball_log is None:
            return None
        ball = self.parts.robot.ball_state(self.parts.ball_log.FindLog(context).data())
        return np.array([ball.x, ball.y, ball.z])


class ReferencePath(_Path):
    """One diagram stepped at the plant's time step through the whole throw."""

    name = "reference"

    def start(self, c: float, psi: float | None, seed: int):
        context = self._default_context.Clone()
        # The seed draws the camera's noise; only the noise sources are randomized, so the
        # prepared plant state stays as it is.
        noise = self.parts.camera_noise
        noise.SetRandomContext(noise.GetMyMutableContextFromRoot(context),
                               RandomGenerator(int(seed)))
        if self.parts.lateral_noise is not None:
            lateral = self.parts.lateral_noise
            lateral.SetRandomContext(lateral.GetMyMutableContextFromRoot(context),
                                     RandomGenerator(lateral_seed(seed)))
        self.set_command(context, c, psi)
        return context

    def simulate(self, context, c: float, end: float):
        tic = time.perf_counter()
        simulator = Simulator(self.parts.diagram, context)
        simulator.Initialize()
        message = _status_message(simulator.AdvanceTo(end))
        self._lap("simulate", tic)
        return message, None


class FastPath(_Path):
    """The throw's diagram from a settle computed once, to the hand-off; then the flight.

    A Simulator monitor ends the swing at the first step at which the release is final and
    the swing over (``handoff_after_swing`` after its end); ``handoff`` reads what the
    flight needs into a ``Handoff``, and ``fly`` flies it on the flight diagram. Its settle
    goes to, or comes from, settles (a ``SettleCache``; by default ``shared_settles``, the
    process's)."""

    name = "fast"
    handoff_after_swing = HANDOFF_AFTER_SWING
    HANDOFF_MESSAGE = "the release is final and the swing over: the ball goes to the flight"
    shared_settles = SettleCache(SETTLE_CACHE_SIZE)  # the settles of every FastPath given none

    def __init__(self, parts: ThrowDiagram, scenario: Scenario, default_context,
                 meshcat: Meshcat | None = None, *, settles: SettleCache | None = None):
        super().__init__(parts, scenario, default_context, meshcat)
        if settles is not None and not isinstance(settles, SettleCache):
            raise ValueError(f"settles must be a SettleCache, not {type(settles).__name__}")
        self.settles = self.shared_settles if settles is None else settles
        self._settled_context = None  # computed at the first throw
        # The settle, and the diagram's layout, depend on the scenario alone: its exact text
        # (floats repr'd exactly) names them. A diagram with a Meshcat is not kept (it would
        # keep the Meshcat's server alive) and takes no other's settle.
        self._settle_key = None if parts.meshcat_visualizer is not None else repr(scenario)
        self.settle_carried = False  # whether the settle came from another task's
        self._yaw_phase: YawPhase | None = None  # m = 2, built at the first throw
        self._sensor_loop: SensorLoop | None = None  # built at the first swing it can step
        self._flight: FlightDiagram | None = None
        self._flight_context = None
        self.last_handoff: Handoff | None = None
        self.last_flight_steps: int | None = None  # the last flight's integrator steps

    def settled_context(self):
        """The prepared Context simulated through the settle, once: before t0 nothing
        depends on the command or the seed (the trajectory holds θ0). A settle this process
        made for the same scenario in another task's diagram (kept in ``settles``) is
        carried over with its log samples (``carry_state``): the same numbers, bit
        for bit (tests/throw/test_paths.py)."""
        if self._settled_context is None:
            context = self._default_context.Clone()
            self.set_command(context, 0.010)
            settle = self.scenario.simulation.settle_time
            cached = None if self._settle_key is None else self.settles.get(self._settle_key)
            if cached is not None:
                parts, settled = cached
                carry_state(parts, settled, self.parts, context)
                join_logs(parts, settled, self.parts, context, before=settle)
                self.settle_carried = True
            else:
                simulator = Simulator(self.parts.diagram, context)
                simulator.Initialize()
                simulator.AdvanceTo(settle)
                # The loggers published at t = settle as this simulation ended; each throw's
                # own Simulator publishes there again as it starts, so keep only the earlier
                # samples.
                for sink in log_sinks(self.parts):
                    log = sink.FindMutableLog(context)
                    times, data = log.sample_times().copy(), log.data().copy()
                    log.Clear()
                    add_samples(log, times, data, before=settle)
                if self._settle_key is not None:
                    self.settles.keep(self._settle_key, self.parts, context)
            self._settled_context = context
        return self._settled_context

    def _noise_sources(self, parts):
        return [s for s in (parts.camera_noise, parts.lateral_noise) if s is not None]

    def start(self, c: float, psi: float | None, seed: int):
        context = self.settled_context().Clone()
        # The camera's unit draws of this seed, set directly (the settle ran the sources'
        # update at t = 0 already; these are the values that update gives for this seed).
        self._draws = camera_draws(self.scenario, seed)
        for source, draw in zip(self._noise_sources(self.parts), self._draws):
            source.GetMyMutableContextFromRoot(context).get_mutable_discrete_state_vector(
                ).SetFromVector([draw])
        self.set_command(context, c, psi)
        return context

    def yaw_phase(self) -> YawPhase | None:
        """The m = 2 robot's yaw move and hold at the coarser step (None: m = 1, or a
        yaw_time_step equal to the plant's, which steps it in the swing's diagram)."""
        sim = self.scenario.simulation
        if self.parts.yaw_servo is None or sim.yaw_time_step == sim.time_step:
            return None
        if self._yaw_phase is None:
            self._yaw_phase = YawPhase(self.parts, self.scenario, meshcat=self.meshcat)
        return self._yaw_phase

    def simulate(self, context, c: float, end: float):
        self.last_handoff = None
        tic = time.perf_counter()
        phase = self.yaw_phase()
        if phase is not None:
            try:
                message = phase.run(context, self.swing_start)
            finally:
                tic = self._lap("yaw", tic)
            if message is not None:
                return message, None
        try:
            message = self.swing(context, self.swing_start + c + self.handoff_after_swing, end)
        finally:
            tic = self._lap("swing", tic)
        if message is not None:
            return message, None
        self.last_handoff = self.handoff(context, self._draws)
        tic = self._lap("handoff", tic)
        try:
            return self.fly(self.last_handoff, end)
        finally:
            self._lap("flight", tic)

    def sensor_loop(self) -> SensorLoop | None:
        """The swing stepped with no Python LeafSystem in the plant's loop
        (``diagrams.throw.sensor_loop``); None with a Meshcat (a replay draws the diagram the
        numbers come from)."""
        if self.parts.meshcat_visualizer is not None:
            return None
        if self._sensor_loop is None:
            self._sensor_loop = SensorLoop(self.parts, self.scenario)
        return self._sensor_loop

    def swing(self, context, handoff: float, end: float) -> str | None:
        """Steps the throw diagram until its monitor sees the release final at or after the
        time handoff: on the sensor loop where it can (bit for bit the same), else, or for a
        throw that ends in the swing, on the throw diagram itself.

        Returns None when the ball is to be handed over, or the message of a throw that ended
        in this diagram (hit, missed, never released, or still seated at end)."""
        loop = self.sensor_loop()
        if loop is not None and loop.run(context, handoff, end, self.HANDOFF_MESSAGE) is None:
            return None
        p = self.parts
        simulator = Simulator(p.diagram, context)
        release_context = p.release.GetMyContextFromRoot(context)
        released = float(Release.RELEASED)
        handed = []
        monitor = handoff_monitor(
            p.diagram, handoff,
            lambda: release_context.get_discrete_state_vector().GetAtIndex(0) == released,
            self.HANDOFF_MESSAGE, handed)

        simulator.Initialize()
        # Until a step before the hand-off's earliest time nothing can be handed over: no
        # monitor there (it would be called at each of the plant's steps). Stopping between
        # steps changes no discrete state, and the monitor then sees every step it could
        # have fired at.
        quiet = max(handoff - self.scenario.simulation.time_step, context.get_time())
        status = simulator.AdvanceTo(min(quiet, end))
        if status.reason() != status.reason().kReachedBoundaryTime:
            return status.FormatMessage()
        simulator.set_monitor(monitor)
        status = simulator.AdvanceTo(end)
        return None if handed else _status_message(status)

    def handoff(self, context, noise_draws) -> Handoff:
        """The ball's state, the monitor's state, the camera's draws and the drag's held
        force in a throw diagram's Context, as a Handoff."""
        p = self.parts
        robot = p.robot
        plant_context = robot.plant.GetMyContextFromRoot(context)
        return Handoff(
            time=context.get_time(),
            ball_q=robot.plant.GetPositions(plant_context, robot.ball).copy(),
            ball_v=robot.plant.GetVelocities(plant_context, robot.ball).copy(),
            monitor_state=p.monitor.GetMyContextFromRoot(
                context).get_discrete_state_vector().CopyToVector(),
            noise_draws=np.array(noise_draws, dtype=float),
            drag_force=None if p.drag is None else p.drag.held_force(
                p.drag.GetMyContextFromRoot(context)))

    def flight_parts(self):
        """The flight diagram and its prepared Context (the truth's ball mass), built once."""
        if self._flight is None:
            self._flight = build_flight_diagram(self.scenario, meshcat=self.meshcat)
            context = self._flight.diagram.CreateDefaultContext()
            f = self._flight.flight
            f.ball_body.SetSpatialInertiaInBodyFrame(
                f.plant.GetMyMutableContextFromRoot(context),
                SpatialInertia.SolidSphereWithMass(self.scenario.truth.ball_mass, f.ball_radius))
            self._flight_context = context
        return self._flight, self._flight_context

    def fly(self, handoff: Handoff, end: float):
        """Flies a hand-off on the flight diagram to its end: (its end message, its Context)."""
        flight, prepared = self.flight_parts()
        fc = prepared.Clone()
        fc.SetTime(handoff.time)
        f = flight.flight
        plant_context = f.plant.GetMyMutableContextFromRoot(fc)
        f.plant.SetPositions(plant_context, f.ball, handoff.ball_q)
        f.plant.SetVelocities(plant_context, f.ball, handoff.ball_v)
        flight.monitor.GetMyMutableContextFromRoot(fc).get_mutable_discrete_state_vector(
            ).SetFromVector(handoff.monitor_state)
        for source, draw in zip(self._noise_sources(flight), handoff.noise_draws):
            source.GetMyMutableContextFromRoot(fc).get_mutable_discrete_state_vector(
                ).SetFromVector([draw])
        if flight.drag is not None:
            flight.drag.set_held_force(flight.drag.GetMyMutableContextFromRoot(fc),
                                       handoff.drag_force)
        simulator = self.flight_simulator(fc, handoff.time)
        simulator.Initialize()
        status = simulator.AdvanceTo(end)
        self.last_flight_steps = simulator.get_num_steps_taken()
        return _status_message(status), fc

    def flight_simulator(self, flight_context, start: float):
        """A Simulator of the flight diagram on flight_context with the scenario's
        ``simulation.flight`` (a SimulatorConfig) applied, starting at start [s]
        (ApplySimulatorConfig sets the Context's time to the config's start_time); for the
        continuous flight model the Context's accuracy too, which the plate's witness
        functions are isolated to."""
        flight, _ = self.flight_parts()
        simulator = Simulator(flight.diagram, flight_context)
        config = self.scenario.simulation.flight
        ApplySimulatorConfig(SimulatorConfig(**{**config_values(config), "start_time": start}),
                             simulator)
        if self.scenario.simulation.flight_model == "continuous":
            # The witnesses' isolation reads the Context's accuracy (to 1 % of it, in seconds).
            flight_context.SetAccuracy(config.accuracy)
        return simulator

    def _ball_path(self, context, flight_context=None):
        swing = super()._ball_path(context)
        if swing is None or flight_context is None:
            return swing
        swing_log = self.parts.ball_log.FindLog(context)
        flight_log = self._flight.ball_log.FindLog(flight_context)
        swing_t = swing_log.sample_times()
        after = flight_log.sample_times() > (swing_t[-1] if len(swing_t) else -np.inf)
        ball = self._flight.flight.ball_state(flight_log.data()[:, after])
        return np.hstack([swing, np.array([ball.x, ball.y, ball.z])])
