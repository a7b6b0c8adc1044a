"""How often the library's default stop rule declares a false success: a rate, with intervals.

    python -m analysis.stop_rule_rate [--out DIR] [--scenario NAME_OR_FILE] [--seed S] [--seeds N]
                                      [--quick] [--workers N] [--dask ADDRESS]

``diagrams.learn.learn(task, method)`` with its defaults declares success by the "filtered"
rule (``systems.learners.sessions.DEFAULT_STOP_RULE``) at the task's camera noise σ, with
z = 1.645, a budget of 12 throws (``DEFAULT_ATTEMPTS``) and a stall window of 3. This study
runs N sessions (default 200, --quick 2) of each of fixed-model, refined-model and local
learning with exactly those defaults (``diagrams.batch.learn_many`` jobs that give no stop
rule, stall window or budget of their own) on the default scenario (paper.yaml, σ = 1 cm),
and counts, per learner:

- the sessions that declared success, and the declarations that were false: the declared
  throw's true miss (the monitor's ``hit_height_true`` − the target, which the robot never
  sees) beyond the ±2 cm tolerance, a declared throw that missed the plate counting as false
  (``false_declaration``);
- the false rate among declarations and among sessions, each with its Wilson 95 % interval;
- the median throw (1-based) at which success was declared;
- the sessions that stopped for another reason (the budget, not_converging, diverged, ...).

What the rule promises. At a declaration the filtered estimate ê of the miss at the last
command lies within tolerance by z·σ/√k. If the k readings behind it were independent,
unbiased and Gaussian with the σ the robot assumes, and Ĵ moved them to the last command
exactly, then P(true miss beyond ê + z·σ/√k) = Φ(−z) = 5 % for z = 1.645 (one-sided): that
is the designed rate, ``designed_rate`` in the JSON, and it holds for one declaration taken
at a fixed, pre-chosen throw. It does not promise that 5 % of the rule's declarations are
false. A session declares at the *first* throw at which the bound is crossed, so it tests
the bound throw after throw and stops on the first reading that passes: a stopping time,
and the chance that some test of the session passes on a lucky reading is larger than the
chance that one test does. Nor are its assumptions exact here: the readings near c_n are
moved to it along the model's slope Ĵ, not the true J. So the measured rate can exceed 5 %.

Seeds. The rule was fixed before these seeds were chosen, and they were chosen once:
session k of every learner (k = 0 … N − 1) has base seed S + 12 k (default S = 100000) and
throw n of it camera seed base + n, so with the 12-throw budget the sessions use the seeds
S, S + 1, … each once (no session's camera noise is a shifted copy of another's), and the
three learners see the same seeds. No earlier study here used seeds at or above 100000 (the
committed figures' seeds all lie below 20000: the juggle's 0, 1000, …, 19000).
Writes DIR/stop_rule_rate.png, DIR/stop_rule_rate.json (every count, every session's
declared throw and true miss) and every throw to DIR/stop_rule_rate.throws.jsonl.xz, in
the order of the sessions (learner, then k).
"""

from __future__ import annotations

import argparse
import math
import pathlib
import sys
import time

from matplotlib.figure import Figure

from analysis.shared.measures import cm, declaration_counts, false_declaration, first_within, true_misses
from analysis.shared.runner import (
    add_seeds_option,
    command_line,
    expect_throws,
    figure_parser,
    run_figure,
    save_png,
)
from analysis.shared.throw_studies import check_reach_of, provenance
from diagrams.batch import LearnJob, learn_many
from diagrams.learn import DEFAULT_ATTEMPTS, TOLERANCE, check_seeds, session_defaults
from diagrams.logs import AttemptLog
from diagrams.throw.scenario import Scenario
from systems.learners.sessions import stop_rule_of

PROG = "python -m analysis.stop_rule_rate"
METHODS = {"fixed": "fixed-model", "refined": "refined-model (secant)", "local": "local model on Ŝ"}
SEEDS, QUICK_SEEDS = 200, 2
FIRST_SEED = 100000  # chosen after the rule; no earlier study used seeds this high
FIGSIZE, DPI = (8.0, 6.5), 110  # [in], [dots/in]


# ---------------------------------------------------------------------------------------
# Counting
# ---------------------------------------------------------------------------------------
def session_row(seed: int, session) -> dict:
    """One session's record: its base seed, throws, stop reason, the throw at which success was
    declared (1-based, None if none), that throw's reading and true miss [cm] and the first
    throw whose true miss was within tolerance."""
    misses = true_misses(session.attempts)
    at = session.attempts_to_success
    declared = None if at is None else session.attempts[at - 1]
    return dict(seed=seed, throws=len(session.attempts), stop_reason=session.result.stop_reason,
                declared_at=at,
                declared_reading_cm=None if declared is None else cm(declared.error),
                declared_true_miss_cm=None if at is None else cm(misses[at - 1]),
                first_true_success=first_within(misses, TOLERANCE))


def designed_rate(z: float) -> float:
    """Φ(−z): the one-sided chance that a Gaussian estimate understates the miss by more than
    z of its standard deviations (0.05 for z = 1.645)."""
    return 0.5 * math.erfc(z / math.sqrt(2))


# ---------------------------------------------------------------------------------------
# Measuring
# ---------------------------------------------------------------------------------------
def check(args, scenario: Scenario) -> None:
    """Every session's seeds are camera seeds and the model reaches the target."""
    n = args.seeds or (QUICK_SEEDS if args.quick else SEEDS)
    check_seeds(args.seed, n * DEFAULT_ATTEMPTS)
    check_reach_of(args, scenario)


def measure(args, scenario: Scenario, log: AttemptLog) -> dict:
    n = args.seeds or (QUICK_SEEDS if args.quick else SEEDS)
    seeds = [args.seed + DEFAULT_ATTEMPTS * k for k in range(n)]
    # The library's defaults: no stop rule, stall window, divergence window or budget of the job's own.
    jobs = [LearnJob(method, seed=seed) for method in METHODS for seed in seeds]
    expect_throws(log, len(jobs) * DEFAULT_ATTEMPTS)
    started = time.monotonic()
    sessions = learn_many(scenario, jobs, workers=args.pool, log=log)
    # The wall time is said, not stored: where and how fast the sessions ran changes no number.
    print(f"{len(jobs)} sessions in {time.monotonic() - started:.0f} s", file=sys.stderr)
    rows = {method: [] for method in METHODS}
    for job, session in zip(jobs, sessions):
        rows[job.method].append(session_row(job.seed, session))
    defaults = session_defaults("throw")
    sigma = scenario.truth.camera_noise_sigma
    rule = stop_rule_of(defaults["stop_rule"], sigma=sigma)
    made = sum(r["throws"] for method_rows in rows.values() for r in method_rows)
    return dict(
        figure="the default stop rule's false declarations, as a rate",
        **provenance(args, scenario), command=command_line(PROG, args),
        throw_budget=DEFAULT_ATTEMPTS, tolerance_cm=TOLERANCE * 100,
        target_height_m=scenario.target.height, camera_noise_sigma_cm=sigma * 100,
        stop_rule=rule.to_dict(), stall_window=defaults["stall_window"],
        divergence_window=defaults["divergence_window"],
        designed_rate=designed_rate(rule.z),
        designed_rate_means=(
            f"z = {rule.z:g}: under the rule's own assumptions (independent, unbiased Gaussian "
            "readings of the assumed σ, moved to the last command along the true slope), the "
            "filtered estimate of one declaration, taken at a throw fixed in advance, "
            f"understates the true miss by more than z·σ/√k with probability Φ(−z) = "
            f"{designed_rate(rule.z):.3f} (one-sided)."),
        designed_rate_does_not_mean=(
            "that at most that fraction of declarations is false: a session declares at the "
            "first throw whose bound is within tolerance (a stopping time: the bound is tested "
            "after every throw and the first lucky reading stops the session), and the "
            "readings are moved along the model's slope Ĵ, not the true J, so the rate of "
            "false declarations can exceed it."),
        seeds=seeds, seed_rule=(
            f"session k of every learner has base seed {args.seed} + {DEFAULT_ATTEMPTS} k, its "
            f"throw n camera seed base + n: the seeds {args.seed}, {args.seed + 1}, … each once "
            "per learner, chosen after the rule (no earlier study used seeds ≥ 100000)"),
        methods=dict(METHODS), throws_made=made,
        summary={method: declaration_counts(rows[method]) for method in METHODS},
        sessions=rows)


# ---------------------------------------------------------------------------------------
# Plotting
# ---------------------------------------------------------------------------------------
def plot(data: dict, path: pathlib.Path) -> None:
    """Top: the false rate among declarations and among sessions, with Wilson 95 % intervals,
    against the designed 5 %; bottom: the throw at which each session declared, false ones red."""
    fig = Figure(figsize=FIGSIZE, layout="constrained")
    ax, bx = fig.subplots(2, 1, height_ratios=[1, 1])
    methods = list(data["summary"])
    for i, method in enumerate(methods):
        s = data["summary"][method]
        for dx, key, marker, label in ((-0.1, "declared", "o", "of declarations"),
                                       (0.1, "sessions", "s", "of sessions")):
            rate = s[f"false_rate_of_{key}"]
            lo, hi = s[f"false_rate_of_{key}_ci95"]
            mid = rate if rate is not None else (lo + hi) / 2
            ax.errorbar([i + dx], [100 * mid], yerr=[[100 * (mid - lo)], [100 * (hi - mid)]],
                        marker=marker, mfc="k" if rate is not None else "none", color="k",
                        capsize=4, ls="none", label=label if i == 0 else None)
    ax.axhline(100 * data["designed_rate"], color="tab:red", ls="--", lw=1,
               label=f"designed rate Φ(−{data['stop_rule']['z']:g}) = "
                     f"{100 * data['designed_rate']:.0f} %")
    ax.set_xticks(range(len(methods)),
                  [f"{data['methods'][m]}\n{data['summary'][m]['false']} false of "
                   f"{data['summary'][m]['declared']} declared, {data['summary'][m]['sessions']} "
                   "sessions" for m in methods], fontsize=8)
    ax.set_xlim(-0.5, len(methods) - 0.5)
    ax.set_ylim(bottom=0)
    ax.set_ylabel("false successes [%]\n(Wilson 95 % interval)")
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title(f"The default stop rule ({data['stop_rule']['kind']}, z = "
                 f"{data['stop_rule']['z']:g}, σ = {data['camera_noise_sigma_cm']:g} cm), "
                 f"scenario {data['scenario']}, {data['throw_budget']} throws, seeds from "
                 f"{data['seeds'][0]}", fontsize=9)
    budget = data["throw_budget"]
    width = 0.8 / len(methods)
    for i, method in enumerate(methods):
        rows = data["sessions"][method]
        x = [n + (i - (len(methods) - 1) / 2) * width for n in range(1, budget + 1)]
        true_ = [sum(r["declared_at"] == n and not _false(r, data) for r in rows)
                 for n in range(1, budget + 1)]
        false_ = [sum(r["declared_at"] == n and _false(r, data) for r in rows)
                  for n in range(1, budget + 1)]
        shade = str(0.2 + 0.3 * i)
        bx.bar(x, true_, width, color=shade, label=f"{data['methods'][method]}: true")
        bx.bar(x, false_, width, bottom=true_, color="tab:red", edgecolor=shade,
               label="false" if i == len(methods) - 1 else None)
    bx.set_xticks(range(1, budget + 1))
    bx.set_xlabel("throw at which success was declared")
    bx.set_ylabel("sessions")
    bx.legend(fontsize=8)
    fig.text(0.5, 0.0, "Φ(−z) is the designed rate of one declaration taken at a throw fixed in "
             "advance; a session declares at the first throw\nwhose bound passes (a stopping "
             "time) and moves its readings along Ĵ, not J, so the rate of false declarations can "
             f"exceed it.\nFalse: the declared throw's true miss beyond ±{data['tolerance_cm']:g} "
             "cm, or a miss of the plate.", ha="center", va="bottom", fontsize=7, color="0.3")
    fig.get_layout_engine().set(rect=(0, 0.06, 1, 0.94))
    save_png(fig, path, dpi=DPI)


def _false(row: dict, data: dict) -> bool:
    miss = row["declared_true_miss_cm"]
    return false_declaration(None if miss is None else miss / 100, data["tolerance_cm"] / 100)


# ---------------------------------------------------------------------------------------
# The program
# ---------------------------------------------------------------------------------------
def make_arg_parser() -> argparse.ArgumentParser:
    p = figure_parser(PROG, "The false declarations of the library's default stop rule, as a "
                      "rate with Wilson intervals, for fixed, refined and local learning.",
                      seed_help=f"camera seed of the first session's first throw (default "
                                f"{FIRST_SEED}; session k starts at seed + {DEFAULT_ATTEMPTS} k)",
                      workers=True)
    p.set_defaults(seed=FIRST_SEED)
    add_seeds_option(p, per="learner", default=SEEDS, quick=QUICK_SEEDS)
    return p


def summary(data: dict) -> str:
    def pct(x):
        return "—" if x is None else f"{100 * x:.1f} %"

    parts = []
    for method, s in data["summary"].items():
        lo, hi = s["false_rate_of_declared_ci95"]
        parts.append(f"{method}: {s['false']} false of {s['declared']} declared "
                     f"({pct(s['false_rate_of_declared'])}, 95 % {100 * lo:.1f}–{100 * hi:.1f} %) "
                     f"in {s['sessions']} sessions, median throw "
                     f"{'—' if s['median_declared_at'] is None else format(s['median_declared_at'], 'g')}"
                     f", {s['other_stops']} stopped otherwise")
    return (f"stop rule rate ({data['scenario']}, designed {pct(data['designed_rate'])}): "
            + "; ".join(parts))


def main(argv=None) -> int:
    return run_figure(argv, prog=PROG, parser=make_arg_parser(), name="stop_rule_rate",
                      measure=measure, plot=plot, summary=summary, check=check,
                      task="throw", commands=(1,))


if __name__ == "__main__":
    sys.exit(main())

