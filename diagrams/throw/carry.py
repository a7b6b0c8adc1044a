"""A throw's state carried from one throw diagram's Context to another's: ``carry_by_name``
(time, discrete states, numeric parameters and commands of the systems two diagrams share by
name), ``carry_state`` (that and the drag's held force, for two diagrams of one scenario that
differ only in their plant's step) and ``join_logs`` (the loggers' samples), over the
diagram's loggers (``log_sinks``)."""

from __future__ import annotations

import numpy as np

from diagrams.throw.diagram import ThrowDiagram


def log_sinks(parts: ThrowDiagram) -> list:
    """The throw diagram's VectorLogSinks (the ball's only with a Meshcat, the yaw's m = 2)."""
    sinks = [parts.arm_log, parts.desired_log, parts.torque_log, parts.yaw_log, parts.ball_log]
    return [s for s in sinks if s is not None]


def add_samples(log, times, data, before: float) -> None:
    """Appends to a VectorLog the samples (times, data) taken before the time before [s]."""
    for k in np.flatnonzero(times < before):
        log.AddData(times[k], data[:, k])


def join_logs(src: ThrowDiagram, src_context, dst: ThrowDiagram, dst_context,
              before: float) -> None:
    """Appends the loggers' samples in src_context taken before the time before [s] to the
    same loggers' in dst_context (two diagrams of one scenario, as ``carry_state`` takes)."""
    for mine, theirs in zip(log_sinks(src), log_sinks(dst)):
        log = mine.FindLog(src_context)
        add_samples(theirs.FindMutableLog(dst_context), log.sample_times(), log.data(), before)


def carry_by_name(src: ThrowDiagram, src_context, dst: ThrowDiagram, dst_context) -> None:
    """Sets the time, and every discrete state and numeric parameter of each system that the
    two throw diagrams share by name (the plant's q and v, the servo's held torque, ...),
    from src_context into dst_context, and the commands (the trajectory's c and t0 and the
    yaw's ψ and start, which the trajectory sources hold). The scene graph's geometry is each
    diagram's own and not carried, nor the plant's step memory (its next step does not read
    it: two diagrams so carried give bit-identical throws)."""
    dst_context.SetTime(src_context.get_time())
    shared = {system.get_name() for system in src.diagram.GetSystems()}
    for system in dst.diagram.GetSystems():
        if system is dst.robot.scene_graph or system.get_name() not in shared:
            continue
        mine = src.diagram.GetSubsystemByName(system.get_name()).GetMyContextFromRoot(
            src_context)
        carry_context(mine, system.GetMyMutableContextFromRoot(dst_context))
    dst.trajectory.set_command(*src.trajectory.command(), context=dst_context)
    if src.yaw_servo is not None:
        dst.yaw_servo.set_command(*src.yaw_servo.command(), context=dst_context)


def carry_context(mine, theirs) -> None:
    """One system's discrete state groups and numeric parameters, one Context into another."""
    for i in range(mine.num_discrete_state_groups()):
        theirs.get_mutable_discrete_state(i).SetFrom(mine.get_discrete_state(i))
    for i in range(mine.num_numeric_parameter_groups()):
        theirs.get_mutable_numeric_parameter(i).SetFrom(mine.get_numeric_parameter(i))


def carry_state(src: ThrowDiagram, src_context, dst: ThrowDiagram, dst_context) -> None:
    """Sets dst_context to src_context's throw: two throw diagrams of one scenario that differ
    only in their plant's step (so their states have one layout). Carries what
    ``carry_by_name`` carries (the time, every discrete state: the plant's q and v, the
    servos' held torques, the release detector, the monitor, the camera's draws; every
    system's numeric parameters, the truth's inertias; the commands) and the drag's held
    force. Not carried: the geometry (each diagram's own), the loggers' samples, and the noise
    sources' generators, which next draw at 1000 s."""
    if [src_context.num_discrete_state_groups(), src_context.num_abstract_states()] != [
            dst_context.num_discrete_state_groups(), dst_context.num_abstract_states()]:
        raise ValueError("the two diagrams' states differ in layout: not one robot")
    carry_by_name(src, src_context, dst, dst_context)
    if src.drag is not None:
        dst.drag.set_held_force(dst.drag.GetMyMutableContextFromRoot(dst_context),
                                src.drag.held_force(src.drag.GetMyContextFromRoot(src_context)))
