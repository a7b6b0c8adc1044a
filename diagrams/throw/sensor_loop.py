"""The throw's swing with no Python LeafSystem in the plant's loop (issue 26, item 1).

A Python LeafSystem in a diagram whose MultibodyPlant has sampled output ports costs each
plant step ≈ 10 µs whether or not it does anything (measured: an idle one, no ports and no
state, on the throw's plant: 29.7 → 39.8 µs a step; 22.8 → 23.7 µs with live output ports;
a second one ≈ 1 µs more). The throw's diagram has three (the drag, the release detector,
the plate monitor). ``SensorLoop`` steps the swing on the same diagram built without them
(``build_diagram(sensors=False)``: every other system, port and period the same) and
evaluates those three systems, the very objects of the full diagram on Contexts of their
own, between its steps, at each sample t_k = k·period (Drake's periodic times):

1. ``Simulator.AdvanceTo(t_k)`` stops at t_k with the events due there pending;
2. the drag's next force is computed from the state there (in the full diagram the drag's
   update is simultaneous with the plant's step at t_k, which uses the force held before);
3. ``AdvanceTo(t_k)`` again handles the events due at t_k (the plant's step, the servo's
   sample) without advancing;
4. the release detector's and the monitor's updates read the plant's (sampled) output ports
   there, as their discrete updates at t_k do in the full diagram; then the drag's new
   force is fixed on the plant's applied-force port.

So the swing is the full diagram's, bit for bit: every discrete state, the held force and
the loggers' samples (``tests/throw/test_sensor_loop.py``, three commands). A sensor that
would end the throw in the swing (never released, a hit or miss before the hand-off) or a
swing that reaches its end without a hand-off makes ``run`` return ``FALLBACK`` with the
Context untouched, for the full diagram to run.

Not used by the fast path yet: measured on c₀ (docs/numerics.md, "The sensors out of the
plant's loop"), the sensor-free diagram's swing costs its bare plant (445 against 437 ms), but
the loop's Python (≈ 0.36 ms a sample: seven FixValues, the systems' updates on their
Contexts, two AdvanceTo calls) takes back most of it: 502 ms against the full diagram's 530.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus

from diagrams.throw.carry import join_logs
from diagrams.throw.diagram import ThrowDiagram, build_diagram
from diagrams.throw.scenario import Scenario
from systems.throw.release_detector import Release

FALLBACK = "fallback"  # run's answer for a throw whose swing the full diagram must run


def _ended(status) -> bool:
    return status.severity() == EventStatus.Severity.kReachedTermination


def carry_by_name(src: ThrowDiagram, src_context, dst: ThrowDiagram, dst_context) -> None:
    """Sets the time, and every discrete state and numeric parameter of each system that the
    two throw diagrams share by name (the plant's q and v, the servo's held torque, ...),
    from src_context into dst_context; the trajectory's command too. The scene graph's
    geometry is each diagram's own and not carried (nor the plant's step memory, which its
    next step does not read: carrying two full diagrams so gives bit-identical throws)."""
    dst_context.SetTime(src_context.get_time())
    shared = {system.get_name() for system in src.diagram.GetSystems()}
    for system in dst.diagram.GetSystems():
        if system is dst.robot.scene_graph or system.get_name() not in shared:
            continue
        theirs = system.GetMyMutableContextFromRoot(dst_context)
        mine = src.diagram.GetSubsystemByName(system.get_name()).GetMyContextFromRoot(
            src_context)
        _carry_context(mine, theirs)
    dst.trajectory.set_command(*src.trajectory.command(), context=dst_context)


def _carry_context(mine, theirs) -> None:
    """A leaf Context's discrete state groups and numeric parameters, one into another."""
    for i in range(mine.num_discrete_state_groups()):
        theirs.get_mutable_discrete_state(i).SetFrom(mine.get_discrete_state(i))
    for i in range(mine.num_numeric_parameter_groups()):
        theirs.get_mutable_numeric_parameter(i).SetFrom(mine.get_numeric_parameter(i))


class SensorLoop:
    """The swing of a full throw diagram (``parts``) stepped on its sensor-free twin, its
    drag, release detector and plate monitor evaluated between the steps (module doc)."""

    def __init__(self, parts: ThrowDiagram, scenario: Scenario):
        if parts.yaw_servo is not None or parts.meshcat_visualizer is not None:
            raise ValueError("the sensor loop steps the m = 1 robot without a Meshcat")
        if scenario.simulation.flight_model != "sampled":
            raise ValueError("the sensor loop steps the sampled flight model's sensors")
        self.full = parts
        self.lean = build_diagram(scenario, sensors=False)
        self.period = scenario.simulation.sample_period
        self._lean_context = self.lean.diagram.CreateDefaultContext()
        self._plant_context = self.lean.robot.plant.GetMyMutableContextFromRoot(
            self._lean_context)
        # The sensors' own Contexts, their inputs fixed from the lean plant at each sample.
        self._sensors = [s for s in (parts.drag, parts.release, parts.monitor) if s is not None]
        self._contexts = {s.get_name(): s.CreateDefaultContext() for s in self._sensors}

    # -- the states in and out -------------------------------------------------------------

    def _load(self, context) -> None:
        """The full diagram's throw (its Context, at the swing's start) into the loop's."""
        carry_by_name(self.full, context, self.lean, self._lean_context)
        for s in self._sensors:
            _carry_context(s.GetMyContextFromRoot(context), self._contexts[s.get_name()])
        drag = self.full.drag
        if drag is not None:
            drag.set_held_force(self._contexts[drag.get_name()],
                                drag.held_force(drag.GetMyContextFromRoot(context)))
            self._fix_force()
        # The camera's draws (the monitor reads them at a hit).
        monitor = self.full.monitor
        for port, source in ((monitor.camera_noise_port, self.full.camera_noise),
                             (monitor.lateral_noise_port, self.full.lateral_noise)):
            if port is not None:
                port.FixValue(self._contexts[monitor.get_name()],
                              source.GetMyContextFromRoot(context).get_discrete_state_vector(
                                  ).CopyToVector())
        for sink in (self.lean.arm_log, self.lean.desired_log, self.lean.torque_log):
            sink.FindMutableLog(self._lean_context).Clear()

    def _store(self, context) -> None:
        """The loop's throw back into the full diagram's Context: states, held force, logs."""
        carry_by_name(self.lean, self._lean_context, self.full, context)
        for s in self._sensors:
            _carry_context(self._contexts[s.get_name()],
                           s.GetMyMutableContextFromRoot(context))
        drag = self.full.drag
        if drag is not None:
            drag.set_held_force(drag.GetMyMutableContextFromRoot(context),
                                drag.held_force(self._contexts[drag.get_name()]))
        join_logs(self.lean, self._lean_context, self.full, context, before=np.inf)

    def _fix_force(self) -> None:
        drag = self.full.drag
        held = self._contexts[drag.get_name()].get_abstract_state(drag.state_index)
        self.lean.robot.plant.get_applied_spatial_force_input_port().FixValue(
            self._plant_context, held)

    # -- one sample ----------------------------------------------------------------------

    def _drag_force(self):
        """The drag's next held force, from the ball's state at the loop's time (None: no
        drag)."""
        drag = self.full.drag
        if drag is None:
            return None
        robot = self.lean.robot
        dc = self._contexts[drag.get_name()]
        dc.SetTime(self._lean_context.get_time())
        drag.ball_state_port.FixValue(
            dc, robot.plant.get_state_output_port(robot.ball).Eval(self._plant_context))
        return drag.calc_force(dc)

    def _hold(self, force) -> None:
        drag = self.full.drag
        if drag is not None:
            drag.set_held_force(self._contexts[drag.get_name()], force)
            self._fix_force()

    def _sense(self) -> bool:
        """The release detector's and the monitor's updates at the loop's time, from the
        plant's (sampled) output ports; False if one ends the throw."""
        robot, pc = self.lean.robot, self._plant_context
        plant = robot.plant
        t = self._lean_context.get_time()
        contacts = plant.get_contact_results_output_port().Eval(pc)
        release = self.full.release
        rc = self._contexts[release.get_name()]
        rc.SetTime(t)
        release.contact_results_port.FixValue(rc, contacts)
        release.arm_state_port.FixValue(rc, plant.get_state_output_port(robot.arm).Eval(pc))
        release.body_poses_port.FixValue(rc, plant.get_body_poses_output_port().Eval(pc))
        release.body_spatial_velocities_port.FixValue(
            rc, plant.get_body_spatial_velocities_output_port().Eval(pc))
        monitor = self.full.monitor
        mc = self._contexts[monitor.get_name()]
        mc.SetTime(t)
        monitor.contact_results_port.FixValue(mc, contacts)
        monitor.ball_state_port.FixValue(
            mc, plant.get_state_output_port(robot.ball).Eval(pc))
        ended = _ended(release._update(rc, rc.get_mutable_discrete_state()))
        return not (_ended(monitor._update(mc, mc.get_mutable_discrete_state())) or ended)

    def released(self) -> bool:
        rc = self._contexts[self.full.release.get_name()]
        return rc.get_discrete_state_vector().GetAtIndex(0) == float(Release.RELEASED)

    # -- the swing -------------------------------------------------------------------------

    def run(self, context, handoff: float, end: float, message: str) -> str | None:
        """The swing from the full diagram's Context to the hand-off: the first plant step at
        or after the time handoff at which the release is final (as ``FastPath.swing``).
        Sets context to the result and returns None; or returns FALLBACK, context untouched,
        for a throw whose swing the full diagram must run."""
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

        def monitor(root_context):
            if root_context.get_time() >= handoff and self.released():
                handed.append(root_context.get_time())
                return EventStatus.ReachedTermination(self.lean.diagram, message)
            return EventStatus.Succeeded()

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
            if not self._sense():
                return FALLBACK
            self._hold(force)
            if not watching and (k + 1) * self.period >= handoff - self.full.robot.plant.time_step():
                simulator.set_monitor(monitor)
                watching = True
            k += 1
        self._store(context)
        return None
