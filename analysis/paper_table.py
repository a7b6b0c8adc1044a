"""The memo's numbers beside ours: one table of AI Memo 1006's reported values and the same
quantities measured on the simulated robot.

    python -m analysis.paper_table [--json] [--markdown FILE.md] [--readme README.md] [--quick]
                                   [--seed N] [--scenario NAME] [--system-scenario NAME]
                                   [--workers N] [--dask ADDRESS]

Each row is ``{quantity, paper, ours, paper_system, units}`` (and ``key``, and ``note`` when
there is something to say). ``paper`` is the memo's value, typed in from its text (Sec. 2.1,
2.2 and 3; ``analysis.shared.paper_table_render.QUANTITIES`` holds them and is the only typed-in
data). ``ours`` is measured in this run on ``--scenario`` (default: the default scenario,
``paper``), ``paper_system`` on ``--system-scenario`` (default ``paper-system``; null, with a
note, while that file does not exist). Both columns use the same seed. What is measured,
per scenario:

- a fixed-model and a refined-model learning session (``diagrams.learn.learn``, 2 cm
  tolerance, a budget of 15 throws): the first, second and successful throws' commands,
  errors (the camera's reading) and the fixed-model correction Δ behind the successful
  command, and the throws to success counted as the memo counts them (1-based);
- J and Ĵ as the memo estimated them (Fig. 6): slopes of least-squares lines through the
  noise-free S(c) and through the model Ŝ(c) over 138–160 ms, and the eigenvalue
  1 − J/Ĵ of I − Ĵ⁻¹J from those two slopes; beside it the local eigenvalue at the
  zero-error command c* (``analysis.shared.convergence.predict``, searching first within ±4 ms of
  the sessions' best command);
- the noise range: max − min of the camera's reading over 20 throws of one command (c*, or
  the model's c_0 when c* could not be found), seeds seed … seed + 19.

Units are the memo's: ms, cm, cm/ms, m, throws. ``--quick`` (for tests) uses the 100 µs step
of ``scenario_for_analysis(..., quick=True)``, a budget of 8 throws, two commands for the
fits, c* within 2 cm (not 0.1 mm) and four noise throws.

This module measures and runs the program; ``analysis.shared.paper_table_render`` shows the table
(text, markdown, the README block). Every output (``--markdown``, ``--readme``, ``--log``)
is checked before the first throw; errors follow ``diagrams.cli.run_program``. The two
scenarios are measured as one batch (``diagrams.batch.run_many``), on --workers processes
(default: the machine's cores; at most two are used) or a --dask cluster; the table is the
same either way.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import pathlib
import sys
import time

import numpy as np

from analysis.shared.convergence import C_STAR_TOL, QUICK_C_STAR_TOL, linear_fit, predict, true_heights
from analysis.shared.paper_table_render import (
    BEGIN_MARKER,
    END_MARKER,
    QUANTITIES,
    markdown,
    replace_block,
    text_table,
)
from analysis.shared.runner import (
    ProgressLog,
    add_worker_options,
    open_workers,
    progress_wanted,
    scenario_input,
)
from analysis.shared.throw_studies import scenario_for_analysis
from diagrams.batch import run_many
from diagrams.cli import OneLineParser, UsageError, int_in, run_program
from diagrams.cli import seed as seed_type  # not to shadow the local name `seed`
from diagrams.learn import TOLERANCE, learn
from diagrams.logs import AttemptLog, finite_or_none
from diagrams.outputs import RunFiles, check_input_file, write_text
from diagrams.scenario_files import SCENARIO_DIR, scenario_path
from diagrams.throw.checks import check_commands, check_reach
from diagrams.throw.scenario import Scenario
from diagrams.throw.task import ThrowTask

PROG = "python -m analysis.paper_table"
DEFAULT_SYSTEM_SCENARIO = "paper-system"
FIG6_RANGE = (0.138, 0.160)  # the commands of the memo's Fig. 6 [s]


@dataclasses.dataclass(frozen=True)
class Budget:
    max_throws: int  # per learning session
    fit_commands: int  # commands of the Fig. 6 linear fits
    noise_throws: int  # throws of one command for the noise range
    c_star_tol: float = C_STAR_TOL  # the search for c* ends at |S(c*) − p_d| < this [m]


FULL = Budget(max_throws=15, fit_commands=5, noise_throws=20)
QUICK = Budget(max_throws=8, fit_commands=2, noise_throws=4, c_star_tol=QUICK_C_STAR_TOL)


# ---------------------------------------------------------------------------------------
# Measuring
# ---------------------------------------------------------------------------------------
def measure(scenario: Scenario, *, seed: int = 0, budget: Budget = FULL,
            tolerance: float = TOLERANCE, log: AttemptLog | None = None,
            task: ThrowTask | None = None) -> dict:
    """Every quantity of the table on one scenario, in the memo's units.

    Returns {"values": {key: value or None}, "notes": {key: text}}. Throws on ``task`` if
    given (a ThrowTask of the scenario), else on a ThrowTask of its own, which appends every
    throw to log (if given).
    """
    task = ThrowTask(scenario, log=log) if task is None else task
    values: dict = {}
    notes: dict = {}
    budget_text = f"not within {tolerance * 100:g} cm in {budget.max_throws} throws"

    fixed = learn(task, "fixed", max_attempts=budget.max_throws, tolerance=tolerance, seed=seed,
                  stop_rule="first", stall_window=0)
    history, throws = fixed.result.history, fixed.attempts
    for i, (c_key, e_key) in enumerate([("first_command", "first_error"),
                                        ("second_command", "second_error")]):
        if len(history) > i:
            values[c_key] = float(history[i].c[0]) * 1e3
            e = throws[i].error
            values[e_key] = None if e is None else e * 100
            if e is None:
                notes[e_key] = f"throw {i + 1}: {throws[i].status}"
        else:
            values[c_key] = values[e_key] = None
            notes[c_key] = f"the session stopped after {len(history)} throw(s)"
    n = fixed.result.converged_at
    if n is None:
        values["final_command"] = values["final_delta"] = None
        notes["final_command"] = notes["final_delta"] = (
            f"{budget_text} ({fixed.result.stop_reason})")
    else:
        values["final_command"] = float(history[n].c[0]) * 1e3
        delta = history[n].delta
        values["final_delta"] = None if delta is None else float(delta[0]) * 100
    values["throws_fixed"] = fixed.attempts_to_success
    if fixed.attempts_to_success is None:
        notes["throws_fixed"] = f"{budget_text} ({fixed.result.stop_reason})"

    refined = learn(task, "refined", max_attempts=budget.max_throws, tolerance=tolerance,
                    seed=seed, stop_rule="first", stall_window=0)
    values["throws_refined"] = refined.attempts_to_success
    if refined.attempts_to_success is None:
        notes["throws_refined"] = f"{budget_text} ({refined.result.stop_reason})"

    # Fig. 6: straight lines through the system's and the model's command-performance curves.
    commands = np.linspace(*FIG6_RANGE, budget.fit_commands)
    p = true_heights(task, commands)
    p_hat = np.array([float(task.model.S_hat(c)[0]) for c in commands])
    J_hat = linear_fit(commands, p_hat)[0]
    try:
        J = linear_fit(commands, p)[0]
    except ValueError as e:
        J = None
        notes["J"] = notes["eigenvalue"] = str(e)
    values["J"] = None if J is None else J * 0.1  # m/s -> cm/ms
    values["J_hat"] = J_hat * 0.1
    values["eigenvalue"] = None if J is None else 1.0 - J / J_hat  # scalar I − Ĵ⁻¹J

    c_noise = task.c0
    noise_from = "the model's c_0"
    try:
        conv = _predict_near(task, _best_command(fixed, refined), tol=budget.c_star_tol)
    except ValueError as e:
        values["eigenvalue_c_star"] = None
        notes["eigenvalue_c_star"] = str(e)
    else:
        values["eigenvalue_c_star"] = finite_or_none(conv.eigenvalue)
        notes["eigenvalue_c_star"] = (f"c* = {conv.c_star * 1e3:.1f} ms, J = {conv.J * 0.1:.2f}, "
                                      f"Ĵ = {conv.J_hat * 0.1:.2f} cm/ms")
        if np.isfinite(conv.c_star):
            c_noise, noise_from = conv.c_star, "c*"

    heights = [task.throw(c_noise, seed=seed + k).hit_height for k in range(budget.noise_throws)]
    hits = [h for h in heights if h is not None]
    values["noise_range"] = float(max(hits) - min(hits)) if len(hits) >= 2 else None
    notes["noise_range"] = (f"{len(hits)} hits of {budget.noise_throws} throws of "
                            f"{noise_from} = {c_noise * 1e3:.1f} ms, seeds {seed}…"
                            f"{seed + budget.noise_throws - 1}")
    return {"values": {k: (finite_or_none(v) if isinstance(v, float) else v)
                       for k, v in values.items()},
            "notes": notes}


def _best_command(*sessions) -> float | None:
    """The command of the sessions' throw with the smallest |e| (None if none hit)."""
    hits = [(abs(t.error), t.command) for s in sessions for t in s.attempts if t.error is not None]
    return min(hits)[1] if hits else None


def _predict_near(task: ThrowTask, c_best: float | None, *, half_width: float = 0.004,
                  tol: float = C_STAR_TOL):
    """predict(task, tol=tol), searching c* first within ±half_width of the best measured
    command (fewer throws than predict's default 130–175 ms bracket), then in that default
    bracket."""
    if c_best is not None:
        try:
            return predict(task, c_lo=c_best - half_width, c_hi=c_best + half_width, tol=tol)
        except ValueError:
            pass
    return predict(task, tol=tol)


def _measure_job(task: ThrowTask, job: tuple) -> dict:
    """A batch job (diagrams.batch.run_many): one scenario's measurements on its task."""
    seed, budget = job
    return measure(task.scenario, seed=seed, budget=budget, task=task)


def rows_from(ours: dict, system: dict | None, *, system_note: str | None = None) -> list[dict]:
    """The table's rows from the two scenarios' measurements (system None: a null column)."""
    rows = []
    for q in QUANTITIES:
        row = dict(key=q.key, quantity=q.quantity, paper=q.memo, ours=ours["values"].get(q.key),
                   paper_system=None if system is None else system["values"].get(q.key),
                   units=q.units)
        notes = []
        if q.key in ours["notes"]:
            notes.append(f"ours: {ours['notes'][q.key]}")
        if system is not None and q.key in system["notes"]:
            notes.append(f"paper_system: {system['notes'][q.key]}")
        if system_note:
            notes.append(system_note)
        if notes:
            row["note"] = "; ".join(notes)
        rows.append(row)
    return rows


# ---------------------------------------------------------------------------------------
# The program
# ---------------------------------------------------------------------------------------
def _parse_args(argv):
    parser = OneLineParser(prog=PROG, description=__doc__.strip().splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON list of rows")
    parser.add_argument("--markdown", metavar="FILE.md", help="also write the table as markdown")
    parser.add_argument("--readme", metavar="README.md", help=(
        f"replace the lines between {BEGIN_MARKER} and {END_MARKER} with the table"))
    parser.add_argument("--quick", action="store_true",
                        help="a 100 µs step and smaller budgets (for tests)")
    parser.add_argument("--seed", type=seed_type, default=0,
                        help="camera seed, the same for both columns")
    parser.add_argument("--scenario", help="the scenario of the `ours` column (default: paper)")
    parser.add_argument("--system-scenario", default=DEFAULT_SYSTEM_SCENARIO,
                        help="the scenario of the `paper_system` column (default: paper-system)")
    parser.add_argument("--max-throws", type=int_in(1, 1000),
                        help="the throw budget of each learning session (default 15; quick 8)")
    parser.add_argument("--log", metavar="FILE.jsonl",
                        help="append every throw, as it lands, as a JSON line (both scenarios)")
    parser.add_argument("--quiet", action="store_true",
                        help="no progress bar (there is none either when stderr is not a terminal)")
    add_worker_options(parser)
    return parser.parse_args(argv)


def _shown_path(path: pathlib.Path) -> str:
    try:
        return str(path.resolve().relative_to(SCENARIO_DIR.resolve().parent.parent))
    except ValueError:
        return str(path)


def _label(name: str | None, scenario: Scenario) -> str:
    return scenario.name if name is None else pathlib.Path(name).stem


def _check_readme(path: str) -> str:
    """The README's text, refused (UsageError) unless it is a regular file, readable and has
    both markers in order (that it can be written is RunFiles.output's check)."""
    check_input_file(path, "--readme")
    try:
        text = pathlib.Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise UsageError(f"--readme {path} cannot be read: "
                         f"{getattr(e, 'strerror', None) or e}") from None
    try:
        replace_block(text, "")
    except ValueError as e:
        raise UsageError(f"--readme {path}: {e}") from None
    return text


def _main(argv) -> int:
    args = _parse_args(argv)
    # Everything that can be refused is refused here, before the first throw: each output
    # can be written, and none is an input (a scenario) or another output.
    files = RunFiles()
    scenario_input(files, args.scenario, task="throw")
    scenario_input(files, args.system_scenario, "--system-scenario", task="throw")
    if args.readme:
        _check_readme(args.readme)  # read, then updated in place: an output
        files.output(args.readme, "--readme")
    if args.markdown:
        files.output(args.markdown, "--markdown")
    if args.log:
        files.log(args.log, "--log")
    ours_scenario = scenario_for_analysis(args.scenario, quick=args.quick)
    system_scenario, system_missing = None, None
    system_path = scenario_path(args.system_scenario)
    if args.system_scenario == DEFAULT_SYSTEM_SCENARIO and not system_path.exists():
        system_missing = (f"paper_system is null: {_shown_path(system_path)} does not "
                          "exist yet (the calibration has not written it).")
    else:
        system_scenario = scenario_for_analysis(args.system_scenario, quick=args.quick)

    budget = QUICK if args.quick else FULL
    if args.max_throws is not None:
        budget = dataclasses.replace(budget, max_throws=args.max_throws)
    try:  # before the first worker or throw: the memo's m = 1 task, each target in reach
        for s in (ours_scenario, system_scenario):
            if s is not None:
                check_commands(s, (1,), PROG)
                check_reach(s)
    except ValueError as e:
        raise UsageError(str(e)) from None
    ours_label = _label(args.scenario, ours_scenario)
    system_label = pathlib.Path(args.system_scenario).stem
    jobs = [(ours_scenario, (args.seed, budget))]
    if system_scenario is not None:
        jobs.append((system_scenario, (args.seed, budget)))
    start = time.perf_counter()
    with open_workers(args) as pool, contextlib.ExitStack() as stack:
        log = None if args.log is None else stack.enter_context(AttemptLog(args.log))
        log = stack.enter_context(ProgressLog(log, desc="paper_table", unit="throw",
                                              enabled=progress_wanted(args)))
        where = ("" if len(jobs) < 2 or pool.kind == "serial" else
                 f" on dask ({args.dask})" if pool.kind == "dask" else
                 f" in {min(pool.count, len(jobs))} processes")
        print(f"{PROG}: measuring {', '.join([ours_label] + [system_label] * (len(jobs) - 1))}"
              f"{where}...", file=sys.stderr, flush=True)
        try:
            measured = run_many(_measure_job, jobs, workers=pool, log=log)
        except ValueError as e:  # e.g. the target is out of the model's reach
            raise UsageError(str(e)) from None
    print(f"{PROG}: measured in {time.perf_counter() - start:.0f} s", file=sys.stderr, flush=True)

    rows = rows_from(measured[0], measured[1] if len(measured) > 1 else None,
                     system_note=system_missing)
    labels = dict(ours_label=ours_label, system_label=system_label)
    if args.json:
        print(json.dumps(rows, allow_nan=False))
    else:
        print(text_table(rows, omit_note=system_missing, **labels))
        if system_missing:
            print(f"\n{system_missing}")
    md = dict(generated_by=PROG, seed=args.seed, quick=args.quick,
              system_missing=system_missing, **labels)
    if args.markdown:
        path = pathlib.Path(args.markdown)
        write_text(path, markdown(rows, **md))
        print(f"wrote {path}", file=sys.stderr)
    if args.readme:
        text = _check_readme(args.readme)  # again: it may have changed while measuring
        block = markdown(rows, with_differences=False, **md)
        write_text(args.readme, replace_block(text, block))
        print(f"updated {args.readme}", file=sys.stderr)
    return 0


def main(argv=None) -> int:
    return run_program(lambda: _main(argv), prog=PROG)


if __name__ == "__main__":
    sys.exit(main())
