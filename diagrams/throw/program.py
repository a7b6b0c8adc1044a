"""The program: one throw, or a learning session, on the simulated robot.

    python -m diagrams.throw [--duration-ms C] [--seed N] [--scenario FILE] [--json] ...
    python -m diagrams.throw --learn METHOD [--throws N] [--tolerance-cm T] ...
        (METHOD one of diagrams.learn.METHODS: fixed, refined, fixed_gain, stochastic,
        kalman, local, modular)
    python -m diagrams.throw --target-lateral-m Y [--azimuth-deg PSI] ...   (m = 2: aim at
        a point on the plate's face with two commands, c and the azimuth ψ)

The robot is ``diagrams.throw.task.ThrowTask``; a session is ``diagrams.learn.learn`` run by
``diagrams.session_loop`` (a row per throw, logged and printed as it lands). Bad
input follows ``diagrams.cli``: one line on stderr, exit code 2.
"""

from __future__ import annotations

import dataclasses
import html
import ipaddress
import json
import math
import re
import socket
import sys
import threading

from pydrake.geometry import Meshcat, MeshcatParams

from diagrams.cli import (
    OneLineParser,
    UsageError,
    float_in,
    int_in,
    positive_float,
    quiet_drake,
    run_program,
)
from diagrams.cli import seed as seed_type  # not to shadow the local name `seed`
from diagrams.graphviz import graphviz_files
from diagrams.learn import (
    DEFAULT_ATTEMPTS,
    DEFAULT_STALL_WINDOW,
    MEMO_STOP_RULE,
    TOLERANCE,
    check_seeds,
    learner_names,
    make_learner,
)
from diagrams.logs import AttemptLog
from diagrams.outputs import RunFiles, write_text
from diagrams.replay_page import with_overlay
from diagrams.scenario_files import ScenarioError, scenario_path
from diagrams.session_loop import run_rows
from diagrams.throw.checks import check_learner, first_command
from diagrams.throw.replay import closeup, draw_throw, frame_scene, session_colour, session_table, throw_lines
from diagrams.throw.results import ThrowResult
from diagrams.throw.scenario import DEFAULT_SCENARIO, RANGES, load_scenario, validate
from diagrams.throw.task import COMMAND_RANGE, ThrowTask

PROG = "python -m diagrams.throw"
MAX_THROWS = 1000
# Options that only a learning session uses (dest: the flag).
LEARNING_OPTIONS = {"throws": "--throws", "tolerance_cm": "--tolerance-cm",
                    "max_step_ms": "--max-step-ms", "bracket": "--bracket",
                    "stall_window": "--stall-window"}
# The budget and the stall window are the library's (diagrams.learn); the program's success
# is the memo's: the first reading within tolerance.
RESOLVE_TIMEOUT = 3.0  # [s] to resolve --meshcat-host before it is refused
_HOSTNAME = re.compile(r"(?!-)[A-Za-z0-9-]{1,63}(?<!-)(\.(?!-)[A-Za-z0-9-]{1,63}(?<!-))*\.?")


def check_meshcat_host(host: str) -> str:
    """The host Meshcat is to listen on, refused (UsageError) unless it is '*' (every
    interface), an IP address, or a hostname (no port, no spaces) that resolves within
    RESOLVE_TIMEOUT. Resolved in a worker thread, so a resolver that hangs cannot hang the
    program, and Ctrl-C or SIGTERM still end it."""
    if host == "*":
        return host
    try:
        ipaddress.ip_address(host)
        return host
    except ValueError:
        pass
    if not _HOSTNAME.fullmatch(host) or len(host) > 253:
        raise UsageError(f"--meshcat-host {host!r} is not a hostname or an IP address (no port, "
                         "no spaces; '*' for every interface)")
    outcome: list = []

    def lookup():
        try:
            outcome.append(socket.getaddrinfo(host, None))
        except OSError as e:
            outcome.append(e)

    worker = threading.Thread(target=lookup, daemon=True, name="meshcat-host")
    worker.start()
    worker.join(RESOLVE_TIMEOUT)
    if not outcome:
        raise UsageError(f"--meshcat-host {host}: not resolved within {RESOLVE_TIMEOUT:g} s")
    if isinstance(outcome[0], OSError):
        raise UsageError(f"--meshcat-host {host} cannot be resolved: "
                         f"{outcome[0].strerror or outcome[0]}")
    return host


def _parse_args(argv):
    low, high = (x * 1e3 for x in COMMAND_RANGE)
    parser = OneLineParser(prog=PROG, description=(
        "Throw the ball once with the inverse model's command (or --duration-ms), or learn "
        "the task over several throws (--learn)."))
    parser.add_argument("--duration-ms", type=float_in(low, high, "ms"),
                        help=f"the command c, in ms ({low:g} to {high:g})")
    parser.add_argument("--seed", type=seed_type, default=0, help="seed of the camera noise")
    lat_low, lat_high, _ = RANGES["target.lateral"]
    parser.add_argument("--target-lateral-m", type=float_in(lat_low, lat_high, "m"),
                        help="the m = 2 task: aim at this lateral position on the plate's face "
                             "too (with the command c and the azimuth ψ)")
    parser.add_argument("--azimuth-deg", type=float_in(-60.0, 60.0, "deg"),
                        help="the m = 2 command ψ of one throw, in degrees (default: the "
                             "inverse model's)")
    parser.add_argument("--scenario", help="a scenario YAML file (or a name in diagrams/scenarios/)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--graphviz", metavar="FILE.dot", help="write the diagram's graphviz")
    parser.add_argument("--meshcat", action="store_true", help="show the throw in Meshcat")
    parser.add_argument("--meshcat-host", default=None,
                        help="with --meshcat: the address Meshcat listens on (default localhost "
                             "only; '*': every interface)")
    parser.add_argument("--html", metavar="FILE.html", help="save a standalone Meshcat replay")
    parser.add_argument("--learn",
                        choices=learner_names("throw"),
                        help="learn the task: fixed-model (fixed, Eq. 6-9), refined-model "
                             "(refined, Eq. 16-21), the filtering learners of systems/learners/filtering.py "
                             "(fixed_gain, stochastic, kalman), the local model on Ŝ of "
                             "systems/learners/local_model.py (local), the planned learner of "
                             "systems/learners/planned.py (planned), or modular learning of "
                             "systems/learners/modular.py (modular; the m = 1 task only)")
    parser.add_argument("--throws", type=int_in(1, MAX_THROWS), default=None,
                        help=f"the throw budget of a learning session (default {DEFAULT_ATTEMPTS})")
    parser.add_argument("--tolerance-cm", type=positive_float, default=None,
                        help=f"success when |e| is within this (default {TOLERANCE * 100:g} cm)")
    parser.add_argument("--stall-window", type=int_in(0, MAX_THROWS), default=None,
                        help="stop a session as not_converging when its last N errors are no "
                             "better than 0.8 times the best before them and above twice the "
                             f"tolerance (default {DEFAULT_STALL_WINDOW}; 0: never)")
    parser.add_argument("--log", metavar="FILE.jsonl", help="append each throw as a JSON line")
    parser.add_argument("--max-step-ms", type=positive_float,
                        help="refined-model safeguard: believe an extrapolation this far at most")
    parser.add_argument("--bracket", action="store_true", default=None,
                        help="refined-model safeguard: interpolate once the target is bracketed")
    parser.add_argument("--verbose", action="store_true", help="show Drake's INFO messages")
    args = parser.parse_args(argv)
    if args.learn is None:
        given = [flag for dest, flag in LEARNING_OPTIONS.items() if getattr(args, dest) is not None]
        if given:
            raise UsageError(f"{', '.join(given)} only apply with --learn")
    else:
        if args.duration_ms is not None:
            raise UsageError("--duration-ms does not apply with --learn: a session starts at "
                             "the inverse model's command")
        if args.learn != "refined" and (args.bracket or args.max_step_ms is not None):
            raise UsageError("--bracket and --max-step-ms are refined-model safeguards")
        args.throws = DEFAULT_ATTEMPTS if args.throws is None else args.throws
        if args.stall_window is None:
            args.stall_window = DEFAULT_STALL_WINDOW
        try:
            check_seeds(args.seed, args.throws)
        except ValueError as e:
            raise UsageError(str(e)) from None
    if args.azimuth_deg is not None and args.learn:
        raise UsageError("--azimuth-deg does not apply with --learn: a session starts at "
                         "the inverse model's command")
    if args.meshcat_host is not None and not args.meshcat:
        raise UsageError("--meshcat-host applies with --meshcat only (an --html page is "
                         "recorded on localhost)")
    args.meshcat_host = "localhost" if args.meshcat_host is None else \
        check_meshcat_host(args.meshcat_host)
    _check_files(args)
    return args


def _check_files(args) -> None:
    """The scenario and every output, each a file of its own (diagrams.outputs)."""
    files = RunFiles()
    if args.scenario is None:
        files.input(scenario_path(DEFAULT_SCENARIO), "the default scenario")
    else:
        files.input(scenario_path(args.scenario), "--scenario")
    args.graphviz_files = None if args.graphviz is None else graphviz_files(files, args.graphviz)
    if args.html is not None:
        files.output(args.html, "--html")
    if args.log is not None:
        files.log(args.log, "--log")


def _first_command(scenario, args):
    """c₀ = Ŝ⁻¹(p_d): the duration [s] (m = 1), or the commands [c, ψ] (m = 2); refused (a
    learner that does not learn the task's m, a target out of the model's reach) before
    anything is built, shown or written (``diagrams.throw.checks``)."""
    try:
        if args.learn:
            check_learner(args.learn, scenario.target.commands, bracket=bool(args.bracket))
        return first_command(scenario)
    except ValueError as e:
        raise UsageError(str(e)) from None


def _scenario(args):
    scenario = load_scenario(args.scenario)
    if args.target_lateral_m is not None:
        target = dataclasses.replace(scenario.target, commands=2, lateral=args.target_lateral_m)
        scenario = dataclasses.replace(scenario, target=target)
        try:
            validate(scenario)
        except ScenarioError as e:
            raise UsageError(str(e)) from None
    elif args.azimuth_deg is not None and scenario.target.commands != 2:
        raise UsageError("--azimuth-deg needs the m = 2 task (--target-lateral-m, or a "
                         "scenario with target.commands: 2)")
    return scenario


def _print_throw(result: ThrowResult) -> None:
    j = result.to_json()
    print(f"command   {j['command_ms']:.1f} ms    status {result.status}")
    if result.hit_height is not None:
        print(f"hit       {result.hit_height:+.3f} m   (target {result.target_height:+.3f} m)")
        print(f"error     {result.error * 100:+.1f} cm")
    if result.target_lateral is not None:
        print(f"azimuth   {j['azimuth_deg']:+.2f} deg")
        if result.hit_lateral is not None:
            print(f"lateral   {result.hit_lateral:+.3f} m   (target {result.target_lateral:+.3f} "
                  f"m), error {result.lateral_error * 100:+.1f} cm")
    if result.release_angle is not None:
        print(f"release   {j['release_angle_deg']:.1f} deg at {j['release_time_ms']:.1f} ms "
              f"into the swing, {result.release_speed:.2f} m/s, "
              f"{j['release_flight_angle_deg']:.1f} deg above horizontal")
    if result.status != "hit" and result.message:
        print(f"note      {result.message}")


def _write_html(meshcat, path, overlay_html: str, title: str, inset_html: str = "") -> None:
    write_text(path, with_overlay(meshcat.StaticHtml(), overlay_html, title, inset_html))
    print(f"wrote {path}", file=sys.stderr)


def _show_session(task: ThrowTask, args, rows, throws, tolerance, stop_reason, converged_at):
    """Every throw's path (coloured by n) and hit, the target and its band, in one scene."""
    meshcat, scenario = task.meshcat, task.scenario
    frame_scene(meshcat, scenario, tolerance=tolerance, paths=[p for p, _ in throws])
    colours = [session_colour(k, len(throws)) for k in range(len(throws))]
    for k, (path, result) in enumerate(throws):
        draw_throw(meshcat, f"throw_{k:03d}", path, result, scenario,
                   colours[k], y=-0.01 * k)  # the last one in front
    if args.html:
        table = session_table(rows, method=args.learn, target=scenario.target.height,
                              tolerance=tolerance, stop_reason=stop_reason,
                              converged_at=converged_at)
        _write_html(meshcat, args.html, table,
                    f"{args.learn}-model learning, {len(rows)} throws: {stop_reason}",
                    closeup([r for _, r in throws], scenario, tolerance=tolerance, colours=colours))


def _throw_row(task: ThrowTask, record, result: ThrowResult) -> dict:
    """The program's row of one throw of a session (its --log line and its --json entry)."""
    row = dict(n=record.n, command_ms=float(record.c[0]) * 1e3,
               hit_height_m=result.hit_height, error_m=result.error,
               delta_m=None if record.delta is None else float(record.delta[0]),
               status=record.status, rule=record.rule, seed=result.seed,
               release_angle_deg=result.to_json()["release_angle_deg"])
    if task.m == 2:  # the two commands and the two errors
        row.update(azimuth_deg=math.degrees(float(record.c[1])),
                   hit_lateral_m=result.hit_lateral, lateral_error_m=result.lateral_error,
                   c=[float(x) for x in record.c],
                   e=None if record.e is None else [float(x) for x in record.e])
    return row


def _throw_line(row: dict) -> str:
    """The printed line of a row of ``_throw_row``."""
    err = "—" if row["error_m"] is None else f"{row['error_m'] * 100:+7.1f}"
    dlt = "" if row["delta_m"] is None else f"{row['delta_m'] * 100:+7.1f}"
    lateral = ""
    if "azimuth_deg" in row:  # the m = 2 task
        ey = row["lateral_error_m"]
        lateral = f" ψ {row['azimuth_deg']:+6.2f}° e_y " + (
            "—" if ey is None else f"{ey * 100:+6.1f}")
    return (f"{row['n']:>3} {row['command_ms']:9.1f} {err:>9} {dlt:>9}  "
            f"{row['status']:<14} {row['rule']}{lateral}")


def _learn(task: ThrowTask, args) -> int:
    tolerance = (TOLERANCE * 100 if args.tolerance_cm is None else args.tolerance_cm) * 1e-2
    throws: list = []  # (ball path, ThrowResult) of each throw, for the Meshcat scene

    def row(record, result: ThrowResult) -> dict:
        made = _throw_row(task, record, result)
        if task.meshcat is not None:  # the path of the throw just made
            throws.append((task.last_ball_path if result.status != "out_of_range" else None,
                           result))
        return made

    options = {}
    if args.learn == "refined":
        options = dict(bracket=bool(args.bracket),
                       max_step=None if args.max_step_ms is None else args.max_step_ms * 1e-3)
    learner = make_learner(task, args.learn, tolerance=tolerance, **options)
    if not args.json:
        print(f"{learner.name} learning, target {task.scenario.target.height:+.3f} m, "
              f"tolerance {tolerance * 100:.1f} cm, up to {args.throws} throws")
        print("  n  c [ms]     e [cm]    Δ [cm]  status         rule")
    run = run_rows(task, learner, row=row, line=None if args.json else _throw_line,
                   log=args.log, log_fields=dict(method=args.learn), max_attempts=args.throws,
                   tolerance=tolerance, seed=args.seed, stall_window=args.stall_window,
                   stop_rule=MEMO_STOP_RULE)
    rows, stop_reason, converged_at = run.rows, run.stop_reason, run.converged_at
    if run.interrupted:  # the memo's rule on the throws made: the first within tolerance
        converged_at = next((r["n"] for r in rows if r["error_m"] is not None
                             and abs(r["error_m"]) <= tolerance
                             and abs(r.get("lateral_error_m") or 0.0) <= tolerance), None)
    summary = dict(method=args.learn, tolerance_m=tolerance,
                   target_height_m=task.scenario.target.height, converged_at=converged_at,
                   stop_reason=stop_reason, seed=args.seed, throws=rows)
    if task.m == 2:
        summary["target_lateral_m"] = task.scenario.target.lateral
    if args.json:
        print(json.dumps(summary, allow_nan=False))
    else:
        print(f"stopped: {stop_reason}" + (f", within tolerance at throw {converged_at}"
                                           if converged_at is not None else ""))
    if task.meshcat is not None and throws:
        _show_session(task, args, rows, throws, tolerance, stop_reason, converged_at)
    return 130 if run.interrupted else 0


def _main(argv) -> int:
    args = _parse_args(argv)
    quiet_drake(args.verbose)
    scenario = _scenario(args)
    c = _first_command(scenario, args)
    meshcat = None
    if args.meshcat or args.html:
        try:
            meshcat = Meshcat(MeshcatParams(host=args.meshcat_host))
        except RuntimeError as e:
            raise UsageError(f"Meshcat cannot listen on {args.meshcat_host}: {e}") from None
    task = ThrowTask(scenario, meshcat=meshcat)
    if args.meshcat:
        where = " (on every interface)" if args.meshcat_host == "*" else ""
        print(f"Meshcat: {meshcat.web_url()}{where}", file=sys.stderr)
    if args.graphviz_files is not None:
        args.graphviz_files.write_and_report(task.diagram)
    if args.duration_ms is not None:
        if task.m == 2:
            c[0] = args.duration_ms * 1e-3
        else:
            c = args.duration_ms * 1e-3
    if args.azimuth_deg is not None:
        c[1] = math.radians(args.azimuth_deg)
    if args.learn:
        code = _learn(task, args)
        _wait_for_viewer(args)
        return code
    if args.log:
        task.log = AttemptLog(args.log)
    try:
        result = task.throw(c, seed=args.seed)
    finally:
        if task.log is not None:
            task.log.close()
    if args.json:
        print(json.dumps(result.to_json(), allow_nan=False))
    else:
        _print_throw(result)
    if meshcat is not None:
        path = task.last_ball_path if result.status != "out_of_range" else None
        frame_scene(meshcat, scenario, paths=[path])
        draw_throw(meshcat, "throw", path, result, scenario)
        if args.html:
            lines = throw_lines(result)
            _write_html(meshcat, args.html, "<br>".join(html.escape(x) for x in lines),
                        " · ".join(lines), closeup([result], scenario))
    _wait_for_viewer(args)
    return 0


def _wait_for_viewer(args) -> None:
    if args.meshcat and sys.stdin.isatty():
        try:
            input("Meshcat shows the scene (replay the last throw from the Animations menu); "
                  "press Enter to exit.")
        except (KeyboardInterrupt, EOFError):
            pass


def main(argv=None) -> int:
    return run_program(lambda: _main(argv), prog=PROG)


if __name__ == "__main__":
    sys.exit(main())
