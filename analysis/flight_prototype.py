"""Issue 26, item 2, measured and not adopted: the flight stepped by its accuracy alone.

``python -m analysis.flight_prototype [--json] [--accuracy A ...]``

Today's flight (``diagrams.throw.diagram.build_flight_diagram``) holds the drag for 1 ms and
samples the camera and the force sensor at 1 kHz, so RK3's steps are 1 ms at most (≈ 1170 a
flight). This prototype flies the same hand-offs on the same continuous plant with no 1 kHz
event at all: the drag continuous, −½ρCdA|u|u (u = v − w), as a ``SymbolicVectorSystem`` on the
plant's applied generalized force (C++: no Python per step), and the camera read where the ball
reaches the plate's plane (x = face − r), found by a witness function on that distance (a
second witness on the floor ends a miss), the height carried to the plane from the isolated
instant under gravity. RK3 with error control at each ``--accuracy`` (max step ``MAX_STEP``,
10 ms).

For the twelve baseline throws (the eleven commands of ``tests/throw/test_fast_path.py`` and
the inverse model's c₀, camera noise off) it prints, in one run: the reference path's hit, the
fast path's, the prototype's, the differences, the fast path's flight wall against the
prototype's, and the steps. It is a change of the robot's truth (a continuous drag, a camera
at the contact), so it is not on any path; the numbers are for deciding whether it should be.
"""

from __future__ import annotations

import copy
import json
import sys
import time

import numpy as np
from pydrake.multibody.tree import SpatialInertia
from pydrake.symbolic import Variable, sqrt
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import (
    DiagramBuilder,
    EventStatus,
    LeafSystem,
    PublishEvent,
    WitnessFunctionDirection,
)
from pydrake.systems.primitives import SymbolicVectorSystem

from diagrams.cli import OneLineParser, float_in, int_in, run_program
from diagrams.throw.plant import add_flight_plant
from diagrams.throw.scenario import load_scenario
from diagrams.throw.task import ThrowTask

PROG = "python -m analysis.flight_prototype"
COMMANDS_MS = [130, 134, 138, 141, 144, 148, 152, 156, 160, 165, 170]  # test_fast_path's
# At 0.1 s a drag-free flight steps across the plane into the plate and back, unseen by the
# witness (tests/throw/test_flight_prototype.py): the step is bounded at 10 ms.
MAX_STEP = 0.01  # [s]


class PlaneWitness(LeafSystem):
    """Ends the flight where the ball's centre reaches x = plane_x (or falls to floor_z), and
    keeps (t, the ball's state) there in ``reached``."""

    def __init__(self, *, state_view, plane_x: float, floor_z: float, reached: list):
        super().__init__()
        fields = state_view.get_fields()
        self.ball_state_port = self.DeclareVectorInputPort("ball_state", len(fields))
        ix, iz = fields.index("x"), fields.index("z")

        def end(why):
            def callback(context, event):
                reached.append((why, context.get_time(),
                                self.ball_state_port.Eval(context).copy()))
                return EventStatus.ReachedTermination(self, why)
            return PublishEvent(callback)

        down = WitnessFunctionDirection.kPositiveThenNonPositive
        self._witnesses = [
            self.MakeWitnessFunction("plane", down, lambda c: plane_x - self.ball_state_port.Eval(
                c)[ix], end("hit")),
            self.MakeWitnessFunction("floor", down, lambda c: self.ball_state_port.Eval(
                c)[iz] - floor_z, end("missed"))]

    def DoGetWitnessFunctions(self, context):
        return self._witnesses


class Prototype:
    """The flight diagram of item 2: the plant, continuous drag, the witness."""

    def __init__(self, scenario):
        truth = scenario.truth
        builder = DiagramBuilder()
        self.flight = f = add_flight_plant(builder, scenario)
        plant = f.plant
        fields = f.ball_state.get_fields()
        velocities = fields[plant.num_positions():]
        if plant.num_velocities() != 6 or sorted(velocities[3:]) != ["vx", "vy", "vz"]:
            raise RuntimeError(f"the flight plant's velocities are not the ball's: {velocities}")
        x = [Variable(name) for name in fields]
        wind = [0.0, truth.wind_y, 0.0]
        u = [x[fields.index(n)] - w for n, w in zip(("vx", "vy", "vz"), wind)]
        k = -0.5 * truth.air_density * truth.drag_coefficient * (np.pi * f.ball_radius**2)
        speed = sqrt(u[0] ** 2 + u[1] ** 2 + u[2] ** 2)
        force = dict(vx=k * speed * u[0], vy=k * speed * u[1], vz=k * speed * u[2])
        # (A state of one constant: pydrake 1.51's SymbolicVectorSystem without state fails
        # its DoCalcTimeDerivatives inside a continuous diagram.)
        dummy = Variable("unused")
        drag = builder.AddNamedSystem("continuous_drag", SymbolicVectorSystem(
            state=[dummy], dynamics=[0.0 * dummy], input=x,
            output=[force.get(n, 0.0 * x[0]) for n in velocities]))
        builder.Connect(plant.get_state_output_port(f.ball), drag.get_input_port())
        builder.Connect(drag.get_output_port(), plant.get_applied_generalized_force_input_port())
        self.reached = []
        self.plane_x = scenario.target.plate_x - f.ball_radius
        witness = builder.AddNamedSystem("plane_witness", PlaneWitness(
            state_view=f.ball_state, plane_x=self.plane_x, floor_z=-4.5, reached=self.reached))
        builder.Connect(plant.get_state_output_port(f.ball), witness.ball_state_port)
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        f.ball_body.SetSpatialInertiaInBodyFrame(
            plant.GetMyMutableContextFromRoot(self.context),
            SpatialInertia.SolidSphereWithMass(truth.ball_mass, f.ball_radius))
        self.gravity = -plant.gravity_field().gravity_vector()[2]
        self.max_flight_time = scenario.simulation.max_flight_time

    def fly(self, handoff, accuracy: float):
        """(status, hit height [m] at the plane, steps, wall [s]) of a fast path's hand-off."""
        context = self.context.Clone()
        f = self.flight
        plant_context = f.plant.GetMyMutableContextFromRoot(context)
        context.SetTime(handoff.time)
        f.plant.SetPositions(plant_context, f.ball, handoff.ball_q)
        f.plant.SetVelocities(plant_context, f.ball, handoff.ball_v)
        self.reached.clear()
        tic = time.perf_counter()
        simulator = Simulator(self.diagram, context)
        ApplySimulatorConfig(SimulatorConfig(
            integration_scheme="runge_kutta3", max_step_size=MAX_STEP, accuracy=accuracy,
            use_error_control=True, start_time=handoff.time), simulator)
        context.SetAccuracy(accuracy)  # the witness's isolation reads it
        simulator.Initialize()
        simulator.AdvanceTo(handoff.time + self.max_flight_time)
        wall = time.perf_counter() - tic
        steps = simulator.get_num_steps_taken()
        if not self.reached:
            return "none", float("nan"), steps, wall
        why, _, state = self.reached[0]
        if why != "hit":
            return why, float("nan"), steps, wall
        ball = f.ball_state(state)
        tau = (self.plane_x - ball.x) / ball.vx  # the isolation's remainder, under gravity
        return why, float(ball.z + ball.vz * tau - 0.5 * self.gravity * tau**2), steps, wall


def measure(accuracies: list[float], repeats: int) -> dict:
    scenario = load_scenario(None)
    scenario.truth.camera_noise_sigma = 0.0
    fast = ThrowTask(scenario)
    reference_scenario = copy.deepcopy(scenario)
    reference_scenario.simulation.path = "reference"
    reference = ThrowTask(reference_scenario)
    prototype = Prototype(scenario)
    rows = []
    for c in [ms * 1e-3 for ms in COMMANDS_MS] + [fast.c0]:
        ref = reference.throw(c)
        walls = []
        for _ in range(repeats):
            result, _ = fast.simulate(c)
            walls.append(fast.path.last_walls["flight"])
        handoff = fast.path.last_handoff
        row = dict(command_ms=c * 1e3, reference_status=ref.status, fast_status=result.status,
                   reference_hit_m=ref.hit_height_true, fast_hit_m=result.hit_height_true,
                   fast_flight_wall_s=float(np.median(walls)), prototype={})
        for accuracy in accuracies:
            runs = [prototype.fly(handoff, accuracy) for _ in range(repeats)]
            status, hit, steps, _ = runs[0]
            row["prototype"][f"{accuracy:g}"] = dict(
                status=status, hit_m=hit, steps=steps,
                flight_wall_s=float(np.median([r[3] for r in runs])),
                minus_reference_m=hit - ref.hit_height_true,
                minus_fast_m=hit - result.hit_height_true)
        rows.append(row)
    summary = {}
    for accuracy in accuracies:
        key = f"{accuracy:g}"
        p = [r["prototype"][key] for r in rows]
        summary[key] = dict(
            max_abs_minus_reference_m=max(abs(x["minus_reference_m"]) for x in p),
            max_abs_minus_fast_m=max(abs(x["minus_fast_m"]) for x in p),
            median_steps=float(np.median([x["steps"] for x in p])),
            median_flight_wall_s=float(np.median([x["flight_wall_s"] for x in p])))
    return dict(throws=rows, summary=summary,
                fast_median_flight_wall_s=float(np.median([r["fast_flight_wall_s"]
                                                           for r in rows])),
                fast_max_abs_minus_reference_m=max(abs(r["fast_hit_m"] - r["reference_hit_m"])
                                                   for r in rows))


def format_table(r: dict) -> str:
    lines = [f"{'c [ms]':>8} {'reference':>10} {'fast':>9} | " + " | ".join(
        f"acc {k}: hit, −ref [mm], steps, wall [ms]" for k in r["summary"])]
    for row in r["throws"]:
        cells = [f"{row['command_ms']:8.3f} {row['reference_hit_m']:10.5f} "
                 f"{(row['fast_hit_m'] - row['reference_hit_m']) * 1e3:+8.3f}mm"]
        for x in row["prototype"].values():
            cells.append(f"{x['hit_m']:.5f} {x['minus_reference_m'] * 1e3:+7.3f} "
                         f"{x['steps']:4d} {x['flight_wall_s'] * 1e3:6.1f}")
        lines.append(" | ".join(cells) + f"   (fast flight {row['fast_flight_wall_s'] * 1e3:.1f} ms)")
    lines.append(f"fast path: max |hit − reference| {r['fast_max_abs_minus_reference_m'] * 1e3:.3f} mm, "
                 f"median flight {r['fast_median_flight_wall_s'] * 1e3:.1f} ms")
    for k, x in r["summary"].items():
        lines.append(f"prototype at accuracy {k}: max |hit − reference| "
                     f"{x['max_abs_minus_reference_m'] * 1e3:.3f} mm, max |hit − fast| "
                     f"{x['max_abs_minus_fast_m'] * 1e3:.3f} mm, median {x['median_steps']:.0f} "
                     f"steps, median flight {x['median_flight_wall_s'] * 1e3:.1f} ms")
    return "\n".join(lines)


def _main(argv) -> int:
    p = OneLineParser(prog=PROG, description="Item 2's flight prototype against the paths.")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--accuracy", type=float_in(1e-12, 1e-2, ""), action="append",
                   help="RK3's accuracy (repeatable; default 1e-6 and 1e-8)")
    p.add_argument("--repeats", type=int_in(1, 20), default=3,
                   help="timed repeats of each flight (default 3; medians)")
    args = p.parse_args(argv)
    result = measure(args.accuracy or [1e-6, 1e-8], args.repeats)
    print(json.dumps(result, allow_nan=False) if args.json else format_table(result))
    return 0


def main(argv=None) -> int:
    return run_program(lambda: _main(argv), prog=PROG)


if __name__ == "__main__":
    sys.exit(main())
