"""How fast is one S(c)? The default path against the reference path and the plant's floor.

``python -m analysis.benchmark [--json] [--repeats N] [--scenario FILE] [--duration-ms X]``

(X within the robot's command range, 10 to 5000 ms; default the inverse model's c₀.)

Timed in one run, interleaved (reference, throw, swing plant, replay, reference, ...) so
that the machine's noise falls on all alike, each the median over N repeats after one
warm-up; the tasks and their diagrams are built outside the timing:

* ``reference_wall_s``: one throw on the reference path (``simulation.path: reference``,
  the one diagram stepped at the scenario's step through the whole flight).
* ``throw_wall_s``: one ``ThrowTask.throw(c)`` on the scenario's own path (the default:
  ``fast``). ``speedup`` = reference_wall_s / throw_wall_s (goal ``target_speedup``).
* ``swing_plant_wall_s``: the physical floor of a fast throw. The same plant alone
  (``diagrams.throw.plant.add_robot_plant``, nothing but its SceneGraph and Drake blocks), driven
  open loop through the motor's envelope by the torque that the throw's servo commanded
  (read from its ``torque_log``), from the settled state to the fast path's hand-off: the
  contact work of the swing, without the project's LeafSystems, loggers, settle or flight.
  ``floor_ratio`` = throw_wall_s / swing_plant_wall_s (goal ``target_floor_ratio``).
* ``phases_wall_s``: where the throw's time went, phase by phase (each the median over the
  repeats of the path's ``last_walls``, ``diagrams.throw.paths``): on the fast path ``start``
  (the settled Context cloned, the command set), ``swing`` (the throw's diagram from the
  swing's start to the hand-off: the same interval as the swing plant, so
  ``swing_floor_ratio`` = swing ÷ swing plant is the swing's own price above its physics),
  ``handoff``, ``flight`` (the flight diagram, RK3), ``record`` (the run's record read), and
  ``scoring`` (the rest of the throw's wall: the task's checks and its ThrowResult); on the
  reference path ``simulate`` in place of swing, hand-off and flight. For an m = 1 task the
  m = 2 throw's phases too (``m2_phases_wall_s``, with its ``yaw`` phase).
* ``throw_other_wall_s``, ``floor_ratio_other``, ``phases_wall_s_other``: the same throw
  with the other flight model, ``flight_model_other`` (the scenario with
  ``simulation.flight_model`` and ``simulation.flight`` as that model's scenario gives them:
  ``diagrams/scenarios/sampled.yaml``'s for the continuous default, ``paper.yaml``'s for a
  sampled scenario), timed in the same interleaving against
  the same swing plant. ``flight_model`` is the scenario's own (that of ``throw_wall_s``);
  ``flight_steps`` and ``flight_steps_other`` the two flights' integrator steps;
  ``hit_difference_other_m`` the other model's hit minus the scenario's own.
* ``replay_wall_s``: that bare plant replaying the reference throw from t = 0 for the
  reference's whole simulated time; ``replay_ratio`` = reference_wall_s / replay_wall_s,
  the cost of the LeafSystems and events on top of the same physics.

* ``m2_throw_wall_s``: for an m = 1 scenario, the m = 2 robot's throw (the same scenario
  with ``target.commands: 2``, aiming ``M2_LATERAL`` beside, at its model's c₀);
  ``m2_ratio`` = m2_throw_wall_s / throw_wall_s (goal ``target_m2_ratio``).

* ``batch_speedup`` (``--batch N`` throws, default 40; 0 skips it): N throws over
  130–170 ms, one after the other on the task already built, against the same N throws
  through ``diagrams.batch.throw_many`` on ``--workers`` processes (default: the machine's
  cores) whose pool was started and warmed before the timing (``batch_pool_start_s`` says
  what starting it cost). The two give the same results, value for value (checked).
  Goal ``target_batch_speedup``.

The figures are noisy: this program prints them beside their goals; it judges nothing.
"""

from __future__ import annotations

import argparse
import copy
import importlib.metadata
import json
import statistics
import sys
import time

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from diagrams.batch import Workers, throw_many
from diagrams.cli import OneLineParser, UsageError, float_in, int_in, run_program
from diagrams.throw.checks import check_commands, first_command
from diagrams.throw.plant import add_robot_plant, set_initial_state
from diagrams.throw.scenario import load_scenario
from diagrams.throw.task import COMMAND_RANGE, ThrowTask
from systems.throw.motor import make_motor

PROG = "python -m analysis.benchmark"
TARGET_SPEEDUP = 5.0
TARGET_FLOOR_RATIO = 1.25
TARGET_M2_RATIO = 1.3  # an m = 2 throw against an m = 1 throw, timed in the same run
M2_LATERAL = 0.3  # the m = 2 throw's target beside the m = 1 one [m]
TARGET_BATCH_SPEEDUP = 1.7
DEFAULT_BATCH = 40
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
        # the link's own (from the plant) and the seated ball's weight m·g carried at the
        # seat, τ = J_vᵀ·(m·g) with J_v the seat's translational Jacobian (the plant's, for
        # whatever axis the joint has).
        joint = robot.shoulder
        tau_link = plant.CalcGravityGeneralizedForces(plant_context)[joint.velocity_start()]
        m_ball = robot.ball_body.CalcSpatialInertiaInBodyFrame(plant_context).get_mass()
        world = plant.world_frame()
        J_seat = plant.CalcJacobianTranslationalVelocity(
            plant_context, JacobianWrtVariable.kV, robot.seat_frame, np.zeros(3), world, world)
        tau_ball = J_seat[:, joint.velocity_start()] @ (m_ball * plant.gravity_field().gravity_vector())
        self.hold_torque = float(-(tau_link + tau_ball))
        if replay is None:
            plant.get_actuation_input_port(arm).FixValue(plant_context, [self.hold_torque])
        self._default_context = context

    def default_context(self):
        """A clone of the prepared Context every run starts from."""
        return self._default_context.Clone()

    def start_from(self, task: ThrowTask, task_context):
        """A Context of this plant in the plant state (and at the time) of a throw's Context."""
        context = self.default_context()
        theirs = task.parts.robot.plant.GetMyContextFromRoot(task_context)
        self.plant.SetPositionsAndVelocities(self.plant.GetMyMutableContextFromRoot(context),
                                             task.parts.robot.plant.GetPositionsAndVelocities(theirs))
        context.SetTime(task_context.get_time())
        return context

    def run(self, end: float, start=None):
        """Simulates from a fresh Context (or a clone of ``start``) until time ``end``."""
        context = self.default_context() if start is None else start.Clone()
        simulator = Simulator(self.diagram, context)
        simulator.Initialize()
        simulator.AdvanceTo(end)
        return context

    def arm_angle(self, context) -> float:
        return self.robot.shoulder.get_angle(self.plant.GetMyContextFromRoot(context))

    def ball_position(self, context) -> np.ndarray:
        pose = self.plant.EvalBodyPoseInWorld(self.plant.GetMyContextFromRoot(context),
                                              self.robot.ball_body)
        return pose.translation()


def _timed(fn, times: list, phases: list | None = None, path=None) -> None:
    """Times fn() into times; with a path, its ``last_walls`` into phases, the rest of the
    wall as ``scoring``."""
    t = time.perf_counter()
    fn()
    wall = time.perf_counter() - t
    times.append(wall)
    if phases is not None:
        walls = dict(path.last_walls)
        walls["scoring"] = wall - sum(walls.values())
        phases.append(walls)


def _median_phases(phases: list) -> dict:
    names = list(dict.fromkeys(k for walls in phases for k in walls))
    return {k: statistics.median(walls.get(k, 0.0) for walls in phases) for k in names}


def _reference_of(task: ThrowTask) -> ThrowTask:
    scenario = copy.deepcopy(task.scenario)
    scenario.simulation.path = "reference"
    return ThrowTask(scenario)


def _other_flight_of(task: ThrowTask) -> ThrowTask:
    """The task's robot with the other flight model and its flight integrator: the sampled
    one as diagrams/scenarios/sampled.yaml gives them, or the continuous default's."""
    scenario = copy.deepcopy(task.scenario)
    sampled = task.scenario.simulation.flight_model == "sampled"
    numerics = load_scenario(None if sampled else "sampled").simulation
    scenario.simulation.flight_model = numerics.flight_model
    scenario.simulation.flight = numerics.flight
    return ThrowTask(scenario)


def _m2_of(task: ThrowTask):
    """The m = 2 robot of an m = 1 task's scenario (aiming M2_LATERAL beside), and its c₀."""
    scenario = copy.deepcopy(task.scenario)
    scenario.target.commands, scenario.target.lateral = 2, M2_LATERAL
    m2 = ThrowTask(scenario)
    return m2, m2.model.S_hat_inv(m2.p_d)


def measure(task: ThrowTask, c: float, repeats: int) -> dict:
    """Times the reference throw, the task's throw, the swing plant and the replay (and, for an
    m = 1 task, the m = 2 robot's throw), interleaved."""
    reference = _reference_of(task)
    other = _other_flight_of(task)
    m2, c2 = _m2_of(task) if task.m == 1 else (None, None)
    if m2 is not None:
        m2.throw(c2)  # warm-up (and its settle)
    ref_result, ref_context = reference.simulate(c)  # warm-up; the reference's length
    result, context = task.simulate(c)  # warm-up (and the fast path's one-off settle)
    steps_own = getattr(task.path, "last_flight_steps", None)
    result_other, _ = other.simulate(c)  # warm-up (its settle, its flight diagram)
    steps_other = getattr(other.path, "last_flight_steps", None)
    for r, ctx in [(ref_result, ref_context), (result, context)]:
        if ctx is None or not ctx.get_time() > 0:
            raise ValueError(f"the throw at c = {c * 1e3:.3f} ms simulated no time "
                             f"({r.status}: {r.message})")
    sim_time, handoff = ref_context.get_time(), context.get_time()
    torque = servo_torque(reference, ref_context)
    if torque is None:
        raise ValueError(f"the throw at c = {c * 1e3:.3f} ms logged no servo torque")
    plant = BarePlant(reference, replay=torque)
    settled = plant.start_from(task, task.settled_context()) if task.path.name == "fast" else None
    swing_start = task.scenario.simulation.settle_time if task.path.name == "fast" else 0.0
    end = plant.run(sim_time)  # warm-up
    replay_ball_x = float(plant.ball_position(end)[0])
    plant.run(handoff, settled)  # warm-up
    times = {k: [] for k in ("reference", "throw", "other", "swing", "replay", "m2")}
    phases = {k: [] for k in ("throw", "other", "m2")}
    for _ in range(repeats):
        ended = []
        _timed(lambda ended=ended: ended.append(reference.simulate(c)[1]), times["reference"])
        _timed(lambda ended=ended: ended.append(task.simulate(c)[1]), times["throw"],
               phases["throw"], task.path)
        if [x.get_time() for x in ended] != [sim_time, handoff]:
            raise RuntimeError(f"the throws are not deterministic: they ended at {sim_time} "
                               f"and {handoff} s, then at {[x.get_time() for x in ended]} s")
        _timed(lambda: other.simulate(c), times["other"], phases["other"], other.path)
        _timed(lambda: plant.run(handoff, settled), times["swing"])
        _timed(lambda: plant.run(sim_time), times["replay"])
        if m2 is not None:
            _timed(lambda: m2.throw(c2), times["m2"], phases["m2"], m2.path)
    wall = {k: statistics.median(v) for k, v in times.items() if v}
    throw_phases = _median_phases(phases["throw"])
    time_step = task.scenario.simulation.time_step
    steps = sim_time / time_step
    if abs(steps - round(steps)) < 1e-6:
        steps = round(steps)
    return dict(
        reference_wall_s=wall["reference"],
        throw_wall_s=wall["throw"],
        speedup=wall["reference"] / wall["throw"],
        target_speedup=TARGET_SPEEDUP,
        swing_plant_wall_s=wall["swing"],
        floor_ratio=wall["throw"] / wall["swing"],
        target_floor_ratio=TARGET_FLOOR_RATIO,
        phases_wall_s=throw_phases,
        swing_floor_ratio=(throw_phases["swing"] / wall["swing"] if "swing" in throw_phases
                           else None),
        replay_wall_s=wall["replay"],
        replay_ratio=wall["reference"] / wall["replay"],
        path=task.scenario.simulation.path,
        real_time_factor=sim_time / wall["throw"],
        sim_time_s=sim_time,
        swing_s=[swing_start, handoff],
        time_step_s=time_step,
        steps=steps,
        reference_us_per_step=wall["reference"] / steps * 1e6,
        replay_us_per_step=wall["replay"] / steps * 1e6,
        repeats=repeats,
        command_ms=c * 1e3,
        throw_status=result.status,
        reference_status=ref_result.status,
        hit_difference_m=(None if result.hit_height_true is None or ref_result.hit_height_true
                          is None else result.hit_height_true - ref_result.hit_height_true),
        replay_ball_x_m=replay_ball_x,
        drake_version=drake_version(),
        flight_model=task.scenario.simulation.flight_model,
        flight_steps=steps_own,
        flight_model_other=other.scenario.simulation.flight_model,
        throw_other_wall_s=wall["other"],
        floor_ratio_other=wall["other"] / wall["swing"],
        phases_wall_s_other=_median_phases(phases["other"]),
        flight_steps_other=steps_other,
        hit_difference_other_m=(
            None if result.hit_height_true is None or result_other.hit_height_true is None
            else result_other.hit_height_true - result.hit_height_true),
        m2_throw_wall_s=wall.get("m2"),
        m2_phases_wall_s=_median_phases(phases["m2"]) if phases["m2"] else None,
        m2_ratio=wall["m2"] / wall["throw"] if "m2" in wall else None,
        target_m2_ratio=TARGET_M2_RATIO,
    )


def measure_batch(task: ThrowTask, n: int, workers: int | None) -> dict:
    """N throws serially on the task, then on a warmed pool of workers; their walls."""
    commands = list(np.linspace(0.130, 0.170, n))
    seeds = list(range(n))
    t = time.perf_counter()
    serial = [task.throw(c, seed=s) for c, s in zip(commands, seeds)]
    serial_wall = time.perf_counter() - t
    with Workers(workers) as pool:
        t = time.perf_counter()
        throw_many(task.scenario, commands[:pool.count], seeds[:pool.count], workers=pool)
        start = time.perf_counter() - t  # spawning, importing Drake, building, settling
        t = time.perf_counter()
        parallel = throw_many(task.scenario, commands, seeds, workers=pool)
        parallel_wall = time.perf_counter() - t
        count = pool.count
    if [r.to_json() for r in parallel] != [r.to_json() for r in serial]:
        raise RuntimeError("the batch's throws differ from the serial throws")
    return dict(batch_throws=n, batch_workers=count, batch_serial_wall_s=serial_wall,
                batch_parallel_wall_s=parallel_wall, batch_speedup=serial_wall / parallel_wall,
                target_batch_speedup=TARGET_BATCH_SPEEDUP, batch_pool_start_s=start)


def _phase_row(name: str, walls: dict) -> tuple[str, str]:
    return name, ", ".join(f"{k} {v * 1e3:.1f}" for k, v in walls.items()) + " ms (medians)"


def format_table(r: dict) -> str:
    diff = "—" if r["hit_difference_m"] is None else f"{r['hit_difference_m'] * 1e3:+.2f} mm"
    rows = [
        ("command c", f"{r['command_ms']:.3f} ms ({r['throw_status']}; reference "
                      f"{r['reference_status']}; hit differs by {diff})"),
        ("simulated", f"{r['sim_time_s']:.4f} s on the reference = {r['steps']:.0f} steps of "
                      f"{r['time_step_s'] * 1e6:g} µs"),
        ("reference throw", f"{r['reference_wall_s'] * 1e3:9.1f} ms"),
        (f"throw ({r['path']})", f"{r['throw_wall_s'] * 1e3:9.1f} ms"),
        ("swing plant", f"{r['swing_plant_wall_s'] * 1e3:9.1f} ms  (bare plant, "
                        f"{r['swing_s'][0]:.3f}–{r['swing_s'][1]:.3f} s)"),
        ("replay plant", f"{r['replay_wall_s'] * 1e3:9.1f} ms  (bare plant, the whole reference)"),
        ("speedup", f"{r['speedup']:.2f}  (goal ≥ {r['target_speedup']:g})"),
        ("floor ratio", f"{r['floor_ratio']:.2f}  (goal ≤ {r['target_floor_ratio']:g}; "
                        f"flight model {r['flight_model']})"),
        ("replay ratio", f"{r['replay_ratio']:.2f}"),
    ]
    rows += [_phase_row("where it went", r["phases_wall_s"])]
    other = r["flight_model_other"]
    odiff = ("—" if r["hit_difference_other_m"] is None
             else f"{r['hit_difference_other_m'] * 1e3:+.2f} mm")
    rows += [(f"throw ({other})", f"{r['throw_other_wall_s'] * 1e3:9.1f} ms  (hit moves by "
                                  f"{odiff}; flight steps {r['flight_steps_other']}, "
                                  f"the scenario's {r['flight_steps']})"),
             (f"floor ratio ({other})", f"{r['floor_ratio_other']:.2f}"),
             _phase_row(f"{other} went", r["phases_wall_s_other"])]
    if r.get("swing_floor_ratio") is not None:
        rows += [("swing ÷ floor", f"{r['swing_floor_ratio']:.2f}  (the swing in the throw's "
                                   "diagram ÷ the swing plant)")]
    if r.get("m2_ratio") is not None:
        rows += [("m = 2 throw", f"{r['m2_throw_wall_s'] * 1e3:9.1f} ms  (lateral {M2_LATERAL:g} m, its c₀)"),
                 ("m = 2 ratio", f"{r['m2_ratio']:.2f}  (goal ≤ {r['target_m2_ratio']:g})"),
                 _phase_row("m = 2 went", r["m2_phases_wall_s"])]
    if r.get("batch_speedup") is not None:
        rows += [
            ("batch", f"{r['batch_throws']} throws: {r['batch_serial_wall_s']:.1f} s serial, "
                      f"{r['batch_parallel_wall_s']:.1f} s on {r['batch_workers']} workers "
                      f"(pool start {r['batch_pool_start_s']:.1f} s, not counted)"),
            ("batch speedup", f"{r['batch_speedup']:.2f}  (goal ≥ {r['target_batch_speedup']:g})"),
        ]
    rows += [
        ("real-time factor", f"{r['real_time_factor']:.2f}"),
        ("repeats (medians)", f"{r['repeats']}"),
        ("drake", r["drake_version"]),
    ]
    width = max(len(name) for name, _ in rows)
    return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)


def make_arg_parser() -> argparse.ArgumentParser:
    low, high = (x * 1e3 for x in COMMAND_RANGE)
    p = OneLineParser(prog=PROG,
                      description="Times one S(c) against the reference path and the bare plant.")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--repeats", type=int_in(1, 100), default=DEFAULT_REPEATS,
                   help=f"timed repeats of each (default {DEFAULT_REPEATS})")
    p.add_argument("--scenario", default=None,
                   help="scenario YAML file, or a name in diagrams/scenarios/")
    p.add_argument("--batch", type=int_in(0, 1000), default=DEFAULT_BATCH,
                   help=f"throws in the batch timing (default {DEFAULT_BATCH}; 0: none)")
    p.add_argument("--workers", type=int_in(1, 64), default=None,
                   help="processes of the batch (default: the machine's cores)")
    p.add_argument("--duration-ms", type=float_in(low, high, "ms"), default=None,
                   help=f"the command c, {low:g} to {high:g} ms "
                        "(default: the inverse model's Ŝ⁻¹(target))")
    return p


def _main(argv) -> int:
    args = make_arg_parser().parse_args(argv)
    if args.batch == 0 and args.workers is not None:
        raise UsageError("--workers applies to the batch timing: not with --batch 0")
    scenario = load_scenario(args.scenario)
    try:  # before the robot is built: the m = 1 task (its one command c), in reach
        check_commands(scenario, (1,), PROG)
        if args.duration_ms is None:
            first_command(scenario)
    except ValueError as e:
        raise UsageError(str(e)) from None
    task = ThrowTask(scenario)
    try:
        c = task.c0 if args.duration_ms is None else args.duration_ms * 1e-3
        result = measure(task, c, args.repeats)
        if args.batch:
            result.update(measure_batch(task, args.batch, args.workers))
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
