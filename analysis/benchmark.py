"""How fast is one S(c)? The whole throwing diagram against its bare plant, in one run.

``python -m analysis.benchmark [--json] [--repeats N] [--scenario FILE] [--duration-ms X]``

(X within the robot's command range, 10 to 5000 ms; default the inverse model's c₀.)

Timed, interleaved (throw, bare, replay, throw, bare, replay, ...) so that the machine's
noise falls on all alike, each the median over N repeats after one warm-up:

* ``throw_wall_s``: one ``ThrowTask.throw(c)``. The task (and its diagram) is built once,
  outside the timing.
* ``bare_plant_wall_s``: the same plant alone (``diagrams.robot.add_robot_plant``: the same
  parser, SDFs, plate weld, grip contact, effort limit, time step and contact
  approximation; ``set_initial_state``: the same masses, inertias and initial state, the
  arm at 225° and the ball in its seat) in a Diagram with nothing but its SceneGraph,
  stepped by a Simulator under a constant torque (FixValue) that holds the arm still
  against gravity, for the same simulated time as the throw (which ends early once the
  ball hits the plate). Each repeat clones a fresh Context, as ``ThrowTask.throw``
  does. ``ratio`` = throw_wall_s / bare_plant_wall_s.
* ``replay_wall_s`` (a supplement): the same bare plant, driven through a Drake
  TrajectorySource and the motor's torque–speed envelope (Drake blocks) by the torque that
  the throw's servo commanded, read from the diagram's ``torque_log``. Open loop, the arm
  follows the throw's path to within about 4e-4 rad and the ball flies as it did, so the
  plant does the throw's contact work; ``replay_ratio`` = throw_wall_s / replay_wall_s is
  the cost of the project's Python LeafSystems, loggers and event handling on top of the
  same physics. (With the arm held still, the ball stays seated on the rim for the whole
  run, and a seated ball's contact costs the plant far more per step than a ball in flight,
  so the constant-torque baseline does more work than the throw and ``ratio`` understates
  the overhead.) The replay is skipped (its fields are null) when nothing was logged.

``target_ratio`` is the goal the ratio is measured against. The figures are noisy: this
program prints them, it does not judge them.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import statistics
import sys
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from diagrams.cli import OneLineParser, UsageError, float_in, int_in, run_program
from diagrams.robot import add_robot_plant, set_initial_state
from diagrams.scenario import load_scenario
from diagrams.task import COMMAND_RANGE, ThrowTask
from systems.motor import make_motor

PROG = "python -m analysis.benchmark"
TARGET_RATIO = 1.25
DEFAULT_REPEATS = 5


def drake_version() -> str:
    try:
        return importlib.metadata.version("drake")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def servo_torque(task: ThrowTask, context) -> tuple[np.ndarray, np.ndarray] | None:
    """The shoulder torque that a throw's servo commanded, as (breaks, torques) of a
    zero-order hold, read from the diagram's ``torque_log`` (a VectorLogSink at the servo's
    rate) in the throw's final Context. The log records the held torque at each sample
    before that sample's update, so the value logged at t_k is the one that acted until t_k.
    None when nothing was logged.
    """
    log = task.parts.torque_log.FindLog(context)
    t, torque = log.sample_times(), log.data()[0]
    if len(t) < 2:
        return None
    step = task.scenario.simulation.time_step
    end = context.get_time() + 1.0
    breaks = np.concatenate([t[:-1] + step, [end]])
    return breaks, np.concatenate([torque[1:], [torque[-1]]])


class BarePlant:
    """The throw's plant with none of the project's LeafSystems.

    Under a constant torque that holds the arm still (``replay=None``), or driven by a
    TrajectorySource holding ``replay`` = (breaks, torques).
    """

    def __init__(self, task: ThrowTask, replay=None):
        scenario = task.scenario
        builder = DiagramBuilder()
        robot = add_robot_plant(builder, scenario)
        plant, arm = robot.plant, robot.arm
        if replay is not None:
            breaks, torques = (np.asarray(x, dtype=float) for x in replay)
            source = builder.AddSystem(TrajectorySource(
                PiecewisePolynomial.ZeroOrderHold(breaks, torques.reshape(1, -1))))
            # The same motor envelope as the throw's (Drake blocks, no project LeafSystem).
            truth = scenario.truth
            motor = builder.AddSystem(make_motor(stall_torque=truth.torque_limit,
                                                 no_load_speed=truth.motor_no_load_speed))
            builder.Connect(source.get_output_port(), motor.GetInputPort("torque_command"))
            builder.Connect(plant.get_state_output_port(arm), motor.GetInputPort("arm_state"))
            builder.Connect(motor.GetOutputPort("torque"), plant.get_actuation_input_port(arm))
        self.diagram = builder.Build()
        self.plant, self.robot = plant, robot
        throw_step = task.parts.robot.plant.time_step()
        if plant.time_step() != throw_step:
            raise ValueError(f"the bare plant steps every {plant.time_step()} s, the throw's "
                             f"every {throw_step} s")

        # The prepared Context, cloned for each run: the state every throw starts from.
        context = self.diagram.CreateDefaultContext()
        plant_context = plant.GetMyMutableContextFromRoot(context)
        set_initial_state(robot, plant_context, scenario)

        # The torque that holds the arm still: minus the gravity torques about the joint,
        # the link's own (from the plant) and the seated ball's. About the joint's axis −y,
        # a weight m·g at horizontal position x exerts τ = −m·g·x.
        joint = robot.shoulder
        tau_link = plant.CalcGravityGeneralizedForces(plant_context)[joint.velocity_start()]
        g = -plant.gravity_field().gravity_vector()[2]
        m_ball = robot.ball_body.CalcSpatialInertiaInBodyFrame(plant_context).get_mass()
        seat_x = plant.EvalBodyPoseInWorld(plant_context, robot.ball_body).translation()[0]
        self.hold_torque = float(-(tau_link - m_ball * g * seat_x))
        if replay is None:
            plant.get_actuation_input_port(arm).FixValue(plant_context, [self.hold_torque])
        self._default_context = context

    def default_context(self):
        """A clone of the prepared Context every run starts from."""
        return self._default_context.Clone()

    def run(self, duration: float):
        """Simulates from a fresh Context for ``duration`` simulated seconds."""
        context = self.default_context()
        simulator = Simulator(self.diagram, context)
        simulator.Initialize()
        simulator.AdvanceTo(duration)
        return context

    def arm_angle(self, context) -> float:
        return self.robot.shoulder.get_angle(self.plant.GetMyContextFromRoot(context))

    def ball_position(self, context) -> np.ndarray:
        pose = self.plant.EvalBodyPoseInWorld(self.plant.GetMyContextFromRoot(context),
                                              self.robot.ball_body)
        return pose.translation()


def _timed(fn, times: list) -> None:
    t = time.perf_counter()
    fn()
    times.append(time.perf_counter() - t)


def measure(task: ThrowTask, c: float, repeats: int) -> dict:
    """Times ``task.throw(c)``, the held bare plant and the replayed bare plant, interleaved."""
    result, context = task.simulate(c)  # warm-up, and the simulated time the throw takes
    sim_time = float("nan") if context is None else context.get_time()
    if not (np.isfinite(sim_time) and sim_time > 0):
        raise ValueError(f"the throw at c = {c * 1e3:.3f} ms simulated no time "
                         f"({result.status}: {result.message})")
    bare = BarePlant(task)
    bare.run(sim_time)  # warm-up
    torque = servo_torque(task, context)
    replay = None
    if torque is not None:
        replay = BarePlant(task, replay=torque)
        end = replay.run(sim_time)  # warm-up
        replay_ball_x = float(replay.ball_position(end)[0])
    throw_times, bare_times, replay_times = [], [], []
    for _ in range(repeats):
        # task.simulate is task.throw, keeping the Context to check the throw's length.
        ended = []
        _timed(lambda: ended.append(task.simulate(c)[1]), throw_times)
        if ended[0].get_time() != sim_time:
            raise RuntimeError("the throw is not deterministic: it ended at "
                               f"{sim_time} s, then at {ended[0].get_time()} s")
        _timed(lambda: bare.run(sim_time), bare_times)
        if replay is not None:
            _timed(lambda: replay.run(sim_time), replay_times)
    time_step = task.scenario.simulation.time_step
    steps = sim_time / time_step
    if abs(steps - round(steps)) < 1e-6:
        steps = round(steps)
    throw_wall = statistics.median(throw_times)
    bare_wall = statistics.median(bare_times)
    replay_wall = statistics.median(replay_times) if replay_times else None
    return dict(
        throw_wall_s=throw_wall,
        bare_plant_wall_s=bare_wall,
        ratio=throw_wall / bare_wall,
        target_ratio=TARGET_RATIO,
        real_time_factor=sim_time / throw_wall,
        sim_time_s=sim_time,
        time_step_s=time_step,
        steps=steps,
        throw_us_per_step=throw_wall / steps * 1e6,
        bare_us_per_step=bare_wall / steps * 1e6,
        repeats=repeats,
        command_ms=c * 1e3,
        throw_status=result.status,
        hold_torque_nm=bare.hold_torque,
        replay_wall_s=replay_wall,
        replay_ratio=None if replay_wall is None else throw_wall / replay_wall,
        replay_us_per_step=None if replay_wall is None else replay_wall / steps * 1e6,
        replay_ball_x_m=None if replay is None else replay_ball_x,
        drake_version=drake_version(),
    )


def format_table(r: dict) -> str:
    rows = [
        ("command c", f"{r['command_ms']:.3f} ms ({r['throw_status']})"),
        ("simulated", f"{r['sim_time_s']:.4f} s = {r['steps']:.0f} steps of "
                      f"{r['time_step_s'] * 1e3:g} ms"),
        ("throw", f"{r['throw_wall_s'] * 1e3:9.1f} ms  {r['throw_us_per_step']:7.1f} µs/step"),
        ("bare plant, held", f"{r['bare_plant_wall_s'] * 1e3:9.1f} ms  "
                             f"{r['bare_us_per_step']:7.1f} µs/step"),
    ]
    if r["replay_wall_s"] is not None:
        rows.append(("bare plant, replayed", f"{r['replay_wall_s'] * 1e3:9.1f} ms  "
                                             f"{r['replay_us_per_step']:7.1f} µs/step"))
    rows += [
        ("ratio (vs held)", f"{r['ratio']:.3f}  (target {r['target_ratio']:g})"),
    ]
    if r["replay_ratio"] is not None:
        rows.append(("ratio (vs replayed)", f"{r['replay_ratio']:.3f}"))
    rows += [
        ("real-time factor", f"{r['real_time_factor']:.3f}"),
        ("repeats (medians)", f"{r['repeats']}"),
        ("drake", r["drake_version"]),
    ]
    width = max(len(name) for name, _ in rows)
    return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)


def make_arg_parser() -> argparse.ArgumentParser:
    low, high = (x * 1e3 for x in COMMAND_RANGE)
    p = OneLineParser(prog=PROG,
                      description="Times one S(c) (ThrowTask.throw) against the bare plant.")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--repeats", type=int_in(1, 100), default=DEFAULT_REPEATS,
                   help=f"timed repeats of each (default {DEFAULT_REPEATS})")
    p.add_argument("--scenario", default=None,
                   help="scenario YAML file, or a name in diagrams/scenarios/")
    p.add_argument("--duration-ms", type=float_in(low, high, "ms"), default=None,
                   help=f"the command c, {low:g} to {high:g} ms "
                        "(default: the inverse model's Ŝ⁻¹(target))")
    return p


def _main(argv) -> int:
    args = make_arg_parser().parse_args(argv)
    task = ThrowTask(load_scenario(args.scenario))
    try:
        c = task.c0 if args.duration_ms is None else args.duration_ms * 1e-3
        result = measure(task, c, args.repeats)
    except ValueError as e:  # the target out of the model's reach; a throw of no time
        raise UsageError(str(e)) from None
    if args.json:
        print(json.dumps(result, allow_nan=False))
    else:
        print(format_table(result))
    return 0


def main(argv=None) -> int:
    return run_program(lambda: _main(argv), prog=PROG)


if __name__ == "__main__":
    sys.exit(main())
