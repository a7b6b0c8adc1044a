"""Speed of the juggle: 200 hits of one juggle against the goal of 20 s of wall time.

    python -m analysis.juggle_benchmark [--hits 200] [--method fixed] [--repeats 1]

Prints the wall time of ``learn(JuggleTask(), METHOD)`` over the budget, the simulated time, the
ratio to the goal (≤ 1 meets it), the time per hit, and where it goes: the Simulator's
``AdvanceTo`` (the plant, its integrator, and the LeafSystems' 60 Hz events) against the rest
(planning, fitting, the learner). A benchmark prints; no test asserts on wall time.
"""

from __future__ import annotations

import sys
import time

from diagrams.cli import OneLineParser, int_in, run_program
from diagrams.juggle.task import JuggleTask
from diagrams.learn import learn, learner_names

PROG = "python -m analysis.juggle_benchmark"
GOAL_S = 20.0  # 200 hits in 20 s of wall time: a 10th of a second a hit [s]


def measure(*, hits: int, method: str) -> dict:
    task = JuggleTask()
    t0 = time.perf_counter()
    session = learn(task, method, max_attempts=hits, seed=0)
    wall = time.perf_counter() - t0
    made = sum(1 for r in session.attempts if r.status == "hit")
    return dict(hits=made, wall_s=wall, simulated_s=task.context.get_time(), advance_s=task.advance_seconds,
                steps=task.simulator.get_num_steps_taken())


def _main(argv) -> int:
    p = OneLineParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument("--hits", type=int_in(1, 1000), default=200)
    p.add_argument("--method", choices=learner_names("juggle"), default="fixed")
    p.add_argument("--repeats", type=int_in(1, 20), default=1)
    args = p.parse_args(argv)
    for _ in range(args.repeats):
        m = measure(hits=args.hits, method=args.method)
        goal = GOAL_S * m["hits"] / 200
        print(f"{m['hits']} hits ({args.method}) in {m['wall_s']:.2f} s of wall time for "
              f"{m['simulated_s']:.1f} s simulated ({m['steps']} steps): {m['wall_s'] / goal:.2f} of "
              f"the goal ({goal:.1f} s), {1e3 * m['wall_s'] / max(m['hits'], 1):.1f} ms a hit, "
              f"{m['advance_s'] / m['wall_s']:.0%} in AdvanceTo", flush=True)
    return 0


def main(argv=None) -> int:
    return run_program(lambda: _main(argv), prog=PROG)


if __name__ == "__main__":
    sys.exit(main())
