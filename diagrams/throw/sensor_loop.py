"""The throw's swing with no Python LeafSystem in the plant's loop.

A Python LeafSystem in a diagram whose MultibodyPlant has sampled output ports costs each
plant step ≈ 10 µs whether or not it does anything (measured: an idle one, no ports and no
state, on the throw's plant: 29.7 → 39.8 µs a step; 22.8 → 23.7 µs with live output ports;
a second one ≈ 1 µs more). The throw's diagram has three (the drag, the release detector,
the plate monitor). ``SensorLoop`` steps the swing on the same diagram built without them
(``build_diagram(sensors=False)``: every other system, port and period the same) and
evaluates those three systems (the very objects of the full diagram, their samples read as
plain values) between its steps, at each sample t_k = k·period (Drake's periodic times):

1. ``Simulator.AdvanceTo(t_k)`` stops at t_k with the events due there pending;
2. the drag's next force is computed from the state there (in the full diagram the drag's
   update is simultaneous with the plant's step at t_k, which uses the force held before);
3. ``AdvanceTo(t_k)`` again handles the events due at t_k (the plant's step, the servo's
   sample) without advancing;
4. the release detector's and the monitor's updates read the plant's (sampled) output ports
   there, as their discrete updates at t_k do in the full diagram; then the drag's new
   force is fixed on the plant's applied-force port.

So the swing is the full diagram's, bit for bit: every discrete state, the held force, the
loggers' samples and so every throw's record (``tests/throw/test_sensor_loop.py``: 14 m = 1
commands from 30 to 250 ms, 4 m = 2 throws, 3 on the sampled flight model). A sensor
that would end the throw in the swing (never released, a hit or miss before the hand-off) or
a swing that reaches its end without a hand-off makes ``run`` return ``FALLBACK`` with the
Context untouched, and the fast path runs that swing on the full diagram. The sensors are
read as plain values (``ReleaseDetector.sample``, ``PlateImpactMonitor.sample``,
``QuadraticDrag.force_of``: what their LeafSystems' updates call), without Contexts.

The fast path's swing runs on it whenever there is no Meshcat (a replay draws the diagram the
numbers come from). Measured (docs/numerics.md, "The sensors out of the plant's loop"): the
sensor-free diagram's swing costs its bare plant (1.02–1.06), the loop's Python ≈ 0.1 ms a
sample, the swing 1.13 of its floor where the full diagram's is 1.26. Not used where a sample
has few plant steps: the m = 2 yaw phase (0.5 ms steps, two a sample) costs the same either
way (its Python systems' tax is per step, the loop's per sample).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus

from diagrams.throw.carry import carry_by_name, join_logs, log_sinks
from diagrams.throw.diagram import ThrowDiagram, build_diagram
from diagrams.throw.scenario import Scenario
from systems.throw.release_detector import Release

FALLBACK = "fallback"  # run's answer for a throw whose swing the full diagram must run


def _ended(status) -> bool:
    return status.severity() == EventStatus.Severity.kReachedTermination


def handoff_monitor(diagram, handoff: float, released, message: str, handed: list):
    """The Simulator monitor that ends a swing at its first step at or after the time handoff
    [s] at which ``released()`` holds (the release final), appending that time to ``handed``."""
    def monitor(root_context):
        if root_context.get_time() >= handoff and released():
            handed.append(root_context.get_time())
            return EventStatus.ReachedTermination(diagram, message)
        return EventStatus.Succeeded()
    return monitor


class _PlantReadings:
    """The release detector's inputs read from the plant's output ports (and the shoulder's
    state from the diagram's ``arm_state`` port), each when asked."""

    def __init__(self, parts: ThrowDiagram, context):
        self.plant = parts.robot.plant
        self.plant_context = self.plant.GetMyContextFromRoot(context)
        self.arm_state_port = parts.arm_state
        self.arm_state_context = parts.arm_state.get_system().GetMyContextFromRoot(context)

    def contact_results(self):
        return self.plant.get_contact_results_output_port().Eval(self.plant_context)

    def arm_state(self):
        return self.arm_state_port.Eval(self.arm_state_context)

    def body_poses(self):
        return self.plant.get_body_poses_output_port().Eval(self.plant_context)

    def body_spatial_velocities(self):
        return self.plant.get_body_spatial_velocities_output_port().Eval(self.plant_context)


class SensorLoop:
    """The swing of a full throw diagram (``parts``) stepped on its sensor-free twin, its
    drag, release detector and plate monitor evaluated between the steps (module doc)."""

    def __init__(self, parts: ThrowDiagram, scenario: Scenario):
        if parts.meshcat_visualizer is not None:
            raise ValueError("the sensor loop steps a throw diagram without a Meshcat")
        self.full = parts
        self.lean = build_diagram(scenario, sensors=False)
        self.period = scenario.simulation.sample_period
        self._lean_context = self.lean.diagram.CreateDefaultContext()
        robot = self.lean.robot
        self._plant_context = robot.plant.GetMyMutableContextFromRoot(self._lean_context)
        self._ball_state_port = robot.plant.get_state_output_port(robot.ball)
        self._force_port = robot.plant.get_applied_spatial_force_input_port()
        self._readings = _PlantReadings(self.lean, self._lean_context)
        # The sensors' states, as plain vectors, while the loop runs.
        self._release = self._monitor = self._force = self._draws = None
        self._deadline = np.inf

    # -- the states in and out -------------------------------------------------------------

    def _load(self, context) -> None:
        """The full diagram's throw (its Context, at the swing's start) into the loop's."""
        p = self.full
        carry_by_name(p, context, self.lean, self._lean_context)
        release = p.release.GetMyContextFromRoot(context)
        self._release = release.get_discrete_state_vector().CopyToVector()
        self._deadline = p.release.deadline(release)
        self._monitor = p.monitor.GetMyContextFromRoot(
            context).get_discrete_state_vector().CopyToVector()
        self._draws = p.monitor.camera_draws(p.monitor.GetMyContextFromRoot(context))
        if p.drag is not None:
            self._hold(p.drag.held_force(p.drag.GetMyContextFromRoot(context)))
        for sink in log_sinks(self.lean):
            sink.FindMutableLog(self._lean_context).Clear()

    def _store(self, context) -> None:
        """The loop's throw back into the full diagram's Context: states, held force, logs."""
        p = self.full
        carry_by_name(self.lean, self._lean_context, p, context)
        p.release.GetMyMutableContextFromRoot(context).get_mutable_discrete_state_vector(
            ).SetFromVector(self._release)
        p.monitor.GetMyMutableContextFromRoot(context).get_mutable_discrete_state_vector(
            ).SetFromVector(self._monitor)
        if p.drag is not None:
            p.drag.set_held_force(p.drag.GetMyMutableContextFromRoot(context), self._force)
        join_logs(self.lean, self._lean_context, p, context, before=np.inf)

    def _hold(self, force) -> None:
        """The drag's force [N] held on the plant until the next sample."""
        self._force = force
        self._force_port.FixValue(self._plant_context, self.full.drag.applied_forces(force))

    # -- one sample ----------------------------------------------------------------------

    def _drag_force(self):
        """The drag's next force, from the ball's state now (None: no drag)."""
        if self.full.drag is None:
            return None
        return self.full.drag.force_of(self._ball_state_port.Eval(self._plant_context))

    def _sense(self, t: float) -> bool:
        """The release detector's and the monitor's samples at t, from the plant's (sampled)
        output ports; False if one ends the throw."""
        p, readings = self.full, self._readings
        ended = p.release.sample(self._release, t, self._deadline, readings)
        message = p.monitor.sample(self._monitor, t,
                                   self._ball_state_port.Eval(self._plant_context),
                                   readings.contact_results, lambda: self._draws)
        return not (ended or message is not None)

    def released(self) -> bool:
        return self._release[0] == float(Release.RELEASED)

    def _step(self, simulator, k: int, handoff, end: float, monitor, handed: list):
        """The samples from the k-th on, until the hand-off (``handed`` filled by the
        Simulator monitor); FALLBACK if the full diagram must finish the swing."""
        step = self.full.robot.plant.time_step()
        watching = False
        while True:
            t_k = k * self.period
            if t_k > end:
                return FALLBACK
            # AdvanceTo(t) stops at t with the events due there pending; called again at t it
            # handles them and stops there. In the full diagram the drag's update at t_k is
            # simultaneous with the plant's step (both unrestricted: the step uses the force
            # held before), and the release detector's and the monitor's (discrete) read the
            # state after it.
            if t_k > self._lean_context.get_time():
                simulator.AdvanceTo(t_k)
            if handed:
                break
            force = self._drag_force()
            simulator.AdvanceTo(t_k)
            if handed:
                break
            if not self._sense(t_k):
                return FALLBACK
            if force is not None:
                self._hold(force)
            if not watching and (k + 1) * self.period >= handoff - step:
                simulator.set_monitor(monitor)
                watching = True
            k += 1
        return None

    # -- the swing -------------------------------------------------------------------------

    def run(self, context, handoff: float, end: float, message: str) -> str | None:
        """The swing from the full diagram's Context to the hand-off: the first plant step at
        or after the time handoff at which the release is final (as ``FastPath.swing``).
        Sets context to the result and returns None; or returns FALLBACK, context untouched,
        for a throw whose swing the full diagram must run. A solver's failure (a RuntimeError)
        propagates with context set to where it stopped, as the full diagram's Simulator leaves
        its Context."""
        self._load(context)
        simulator = Simulator(self.lean.diagram, self._lean_context)
        simulator.Initialize()
        # The first sample at or after the start: k·period, as Drake's periodic events' times.
        start = self._lean_context.get_time()
        k = int(round(start / self.period))
        while k * self.period < start:
            k += 1
        while k > 0 and (k - 1) * self.period >= start:
            k -= 1
        handed = []
        monitor = handoff_monitor(self.lean.diagram, handoff, self.released, message, handed)
        try:
            if self._step(simulator, k, handoff, end, monitor, handed) is FALLBACK:
                return FALLBACK
        except RuntimeError:  # a solver's failure: the record reads where it stopped
            self._store(context)
            raise
        self._store(context)
        return None

