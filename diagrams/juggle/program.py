"""The program: a juggle of up to N hits on the simulated paddle, with or without learning.

    python -m diagrams.juggle [--hits N] [--seed S] [--learn METHOD] [--json] [--log FILE.jsonl]
                              [--scenario FILE] [--graphviz FILE.dot] [--html FILE.html]

The robot is ``diagrams.juggle.task.JuggleTask``; a learning juggle is ``diagrams.learn.learn``
on it with the stop rule "never" (a juggle runs its budget: the count of hits is the result)
and neither the divergence nor the stall rule. Without ``--learn`` every hit is the model's
own command for the incoming ball. ``--html`` records the whole juggle in a Meshcat (its
visualizer at the camera's instants: the numbers are those without) and writes a standalone
replay (``diagrams.juggle.replay``). Bad input follows ``diagrams.cli``: one line on stderr, exit code 2.
"""

from __future__ import annotations

import json
import math
import sys

from pydrake.geometry import Meshcat, MeshcatParams

from diagrams.cli import (
    OneLineParser,
    UsageError,
    int_in,
    quiet_drake,
    run_program,
)
from diagrams.cli import seed as seed_type
from diagrams.graphviz import graphviz_files
from diagrams.juggle.replay import frame_juggle, juggle_table
from diagrams.juggle.scenario import DEFAULT_JUGGLE_SCENARIO, load_juggle_scenario
from diagrams.juggle.task import JuggleTask
from diagrams.learn import check_seeds, learner_names
from diagrams.outputs import RunFiles, write_text
from diagrams.replay_page import with_overlay
from diagrams.scenario_files import scenario_path
from diagrams.session_loop import run_rows

PROG = "python -m diagrams.juggle"
DEFAULT_HITS = 50
MAX_HITS = 1000
REPLAY_FPS = 60  # the recording's frames per second (the camera's rate)


def _parse_args(argv):
    parser = OneLineParser(prog=PROG, description=(
        "Juggle a tennis ball on the paddle for up to --hits hits, each with the model's command "
        "for the incoming ball, or learned (--learn)."))
    parser.add_argument("--hits", type=int_in(1, MAX_HITS), default=DEFAULT_HITS,
                        help=f"the budget of hits (default {DEFAULT_HITS}, at most {MAX_HITS})")
    parser.add_argument("--seed", type=seed_type, default=0,
                        help="seed of the camera noise (hit n uses seed + n)")
    parser.add_argument("--learn", choices=learner_names("juggle"),
                        help="learn the task with a learner of diagrams.learn, or 'surface' "
                             "(systems/learners/context_surface.py), or 'none' (the default: "
                             "no learning)")
    parser.add_argument("--scenario", help="a juggle scenario YAML file (or a name in diagrams/scenarios/)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--log", metavar="FILE.jsonl", help="append each hit as a JSON line as it lands")
    parser.add_argument("--graphviz", metavar="FILE.dot", help="write the diagram's graphviz")
    parser.add_argument("--html", metavar="FILE.html", help="save a standalone Meshcat replay of the juggle")
    parser.add_argument("--verbose", action="store_true", help="show Drake's INFO messages")
    args = parser.parse_args(argv)
    try:
        check_seeds(args.seed, args.hits)
    except ValueError as e:
        raise UsageError(str(e)) from None
    # The scenario and every output, each a file of its own (diagrams.outputs).
    files = RunFiles()
    files.input(scenario_path(args.scenario or DEFAULT_JUGGLE_SCENARIO),
                "--scenario" if args.scenario else "the default scenario")
    args.graphviz_files = None if args.graphviz is None else graphviz_files(files, args.graphviz)
    if args.html is not None:
        files.output(args.html, "--html")
    if args.log is not None:
        files.log(args.log, "--log")
    return args


def _row(record, result) -> dict:
    j = result.to_json()
    return dict(n=record.n, c=j["c"], incoming=j["incoming"], p=j["p"], e=j["e"],
                status=record.status, rule=record.rule, seed=result.seed,
                apex_true_m=j["apex_true_m"], incoming_landing_true_m=j["incoming_landing_true_m"],
                t_hit_s=j["t_hit_s"], message=result.message)


def _fmt(x, scale=100.0, width=6) -> str:
    return "—".rjust(width) if x is None else f"{x * scale:+{width}.1f}"


def _line(row: dict) -> str:
    """The printed line of a row of ``_row``."""
    c, e = row["c"], row["e"] or [None] * 3
    return (f"{row['n']:>4} {c[0]:+6.3f} {math.degrees(c[1]):+6.2f} {math.degrees(c[2]):+6.2f}  "
            f"{_fmt(e[0])} {_fmt(e[1])} {_fmt(e[2])}  {row['status']:<12} {row['rule']}")


def _main(argv) -> int:
    args = _parse_args(argv)
    quiet_drake(args.verbose)
    scenario = load_juggle_scenario(args.scenario)
    meshcat = None
    if args.html:
        try:
            meshcat = Meshcat(MeshcatParams(host="localhost"))
        except RuntimeError as e:
            raise UsageError(f"Meshcat cannot start on localhost: {e}") from None
    task = JuggleTask(scenario, meshcat=meshcat)
    if args.graphviz_files is not None:
        args.graphviz_files.write_and_report(task.juggle.diagram)
    method = args.learn or "none"
    if not args.json:
        print(f"juggle, {method} learning, apex {task.p_d[0]:.2f} m, up to {args.hits} hits")
        print("   n  v_p     α°     β°     e_apex  e_x    e_y [cm]  status       rule")
    if meshcat is not None:
        meshcat.StartRecording(frames_per_second=REPLAY_FPS)
    try:
        run = run_rows(task, method, row=_row, line=None if args.json else _line, log=args.log,
                       log_fields=dict(method=method), max_attempts=args.hits, seed=args.seed)
    finally:
        if meshcat is not None:
            meshcat.StopRecording()
    rows, stop_reason, message = run.rows, run.stop_reason, run.message
    consecutive = sum(1 for r in rows if r["status"] == "hit")
    summary = dict(method=method, seed=args.seed, budget=args.hits, consecutive_hits=consecutive,
                   stop_reason=stop_reason, message=message, apex_height_m=float(task.p_d[0]),
                   hits=rows)
    if args.json:
        print(json.dumps(summary, allow_nan=False))
    else:
        print(f"consecutive hits: {consecutive} of {args.hits} ({stop_reason}"
              + (f": {message}" if message else "") + ")")
    if args.html:
        _write_html(task, args.html, summary)
    return 130 if run.interrupted else 0


def _write_html(task: JuggleTask, path, summary: dict) -> None:
    """The page: the recording of the whole juggle, framed on the paddle and the highest apex,
    and the overlay of its hits."""
    meshcat, juggle = task.meshcat, task.juggle
    meshcat.PublishRecording()
    frame_juggle(meshcat, surface_home=juggle.surface_home, half_width=juggle.half_width,
                 z_plane=juggle.z_plane, apex_height=summary["apex_height_m"], path=task.ball_path())
    table = juggle_table(summary["hits"], method=summary["method"], budget=summary["budget"],
                         consecutive=summary["consecutive_hits"], stop_reason=summary["stop_reason"],
                         message=summary["message"], apex_height=summary["apex_height_m"])
    title = f"juggle, {summary['method']}: {summary['consecutive_hits']} consecutive hits"
    write_text(path, with_overlay(meshcat.StaticHtml(), table, title))
    print(f"wrote {path}", file=sys.stderr)


def main(argv=None) -> int:
    return run_program(lambda: _main(argv), prog=PROG)


if __name__ == "__main__":
    sys.exit(main())
