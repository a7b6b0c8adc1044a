"""Three throws (issue 27): the planned learner against fixed, refined and local learning.

    python -m analysis.three_throws [--out DIR] [--scenario NAME_OR_FILE] [--seed S] [--seeds N]
                                    [--rate-sessions N] [--quick] [--workers N] [--dask ADDRESS]

Every session is ``diagrams.learn.learn(task, METHOD)`` with its defaults (a budget of 12
throws, ``DEFAULT_ATTEMPTS``; the default stop rule, "filtered" at the task's σ; a stall window
of 3), run as ``diagrams.batch.learn_many`` jobs that give no option of their own, on the
scenario's robot (default paper.yaml, σ = 1 cm). Measured:

- m = 1, for each of fixed, refined, local and planned learning, on the same seeds: the throw
  (1-based) of the first *true* miss (the monitor's ``hit_height_true`` − the target, which the
  robot never sees) within ±2 cm (median, 90th percentile; a session never there within its
  throws, including one that stopped before, is a failure and counts as beyond the budget),
  the throw at which the default rule declared success, and how many declarations were false
  (the declared throw's true miss beyond ±2 cm, or no hit). Seed set A: base seeds S + 100 k,
  k = 0 … N − 1 (default S = 0, N = 20: 0, 100, …, 1900); seed set B, chosen before the
  planned learner was written: 200000 + 12 k, k = 0 … N − 1 (no earlier study used seeds ≥
  200000). Throw n of a session has camera seed base + n.
- the default rule's false declarations for the planned learner alone over --rate-sessions
  sessions (default 200) on exactly the seeds of analysis.stop_rule_rate (base 100000 + 12 k),
  to read beside that study's committed rates (docs/figures/stop_rule_rate.json), counted as it
  counts them, with Wilson 95 % intervals.
- m = 2 (the target at LATERAL m sideways, ``target.commands: 2``), the planned learner alone:
  analysis.aim_2d's three cases (their truth changes, copied here as M2_CASES: a script imports
  no other script) and the plain robot, M2_SEEDS sessions each (base seeds 100 k), a true miss
  being the larger of the height's and the lateral one.
- the carry to new targets (analysis.transfer's measure, its targets copied as TARGETS): the
  planned learner's START_THROWS-throw session at the scenario's target, then ``carry_to`` each
  target in turn, TARGET_THROWS throws at each, tolerance 0 and rule "first" so that it never
  stops by itself, on transfer's seeds (session k's throws at target j on seeds
  100 (11 k + j) + n); the throws to the first true miss within ±2 cm at each target, pooled.

--quick: 1 session a set, 1 rate session, one m = 2 case with 1 session, one target with 2
throws after 3; too small to say anything, it checks the machinery. Writes
DIR/three_throws.png, DIR/three_throws.json and every throw to
DIR/three_throws.throws.jsonl.xz, in the order: m = 1 sets (A then B; method, then session),
the rate's sessions, the m = 2 cases, the carries.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import math
import pathlib
import sys
import time
from typing import Optional, Sequence

from matplotlib.figure import Figure

from analysis.shared import measures
from analysis.shared.measures import cm, declaration_counts, first_within, percentile_or_none, true_misses
from analysis.shared.runner import (
    add_seeds_option,
    command_line,
    expect_throws,
    figure_parser,
    run_figure,
    save_png,
)
from analysis.shared.throw_studies import provenance, reach
from diagrams.batch import LearnJob, learn_many, run_many
from diagrams.cli import int_in
from diagrams.learn import DEFAULT_ATTEMPTS, TOLERANCE, check_seeds, learn, make_learner, session_defaults
from diagrams.logs import AttemptLog
from diagrams.throw.scenario import Scenario, validate
from diagrams.throw.task import ThrowTask
from systems.learners.sessions import stop_rule_of

PROG = "python -m analysis.three_throws"
NAME = "three_throws"
METHODS = {"fixed": "fixed-model", "refined": "refined-model (secant)",
           "local": "local model on Ŝ", "planned": "planned (this study)"}
NEW = "planned"
SEEDS, QUICK_SEEDS = 20, 1
SET_A_STRIDE = 100  # set A: S + 100 k
SET_B_FIRST, SET_B_STRIDE = 200000, 12  # set B: 200000 + 12 k, chosen before the learner
RATE_FIRST, RATE_STRIDE = 100000, DEFAULT_ATTEMPTS  # analysis.stop_rule_rate's seeds
RATE_SESSIONS, QUICK_RATE_SESSIONS = 200, 1
# analysis.aim_2d's cases (name, truth changes; the model ignores all of them), and the plain robot
M2_CASES = [
    ("plain robot", {}),
    ("small: wind 1 m/s, δ = 0.5°", dict(wind_y=1.0, yaw_encoder_offset=math.radians(0.5))),
    ("large: wind 4 m/s, δ = 3°", dict(wind_y=4.0, yaw_encoder_offset=math.radians(3.0))),
    ("encoder scale 0.4 (|λ| > 1)", dict(wind_y=1.0, yaw_encoder_offset=math.radians(0.5),
                                         yaw_encoder_scale=0.4)),
]
LATERAL = 0.3  # [m], aim_2d's default target
M2_SEEDS, QUICK_M2_SEEDS = 5, 1  # five a case: what the session's time allowed on 2026-12-22
M2_STRIDE = 100
# analysis.transfer's targets (plate distance [m], target height [m]), visited in this order
TARGETS = ((5.75, -1.5), (4.0, 0.0), (6.0, -1.5), (5.0, 0.0), (7.0, -3.2), (4.5, -0.5),
           (5.75, -1.2), (6.5, -2.2), (4.0, -1.5), (5.0, -1.5))
QUICK_TARGETS = 1
START_THROWS, QUICK_START_THROWS = 10, 3
TARGET_THROWS, QUICK_TARGET_THROWS = 6, 2
TRANSFER_SESSIONS, QUICK_TRANSFER_SESSIONS = 3, 1  # transfer.py has 10; three: the time there was
TRANSFER_STRIDE = 100
FIGSIZE, DPI = (12.0, 8.5), 100  # [in], [dots/in]


# ---------------------------------------------------------------------------------------
# Counting
# ---------------------------------------------------------------------------------------
def false_declaration(true_miss_cm: Optional[float]) -> bool:
    """measures.false_declaration of a true miss in cm (None: no hit), at the tolerance."""
    return measures.false_declaration(None if true_miss_cm is None else true_miss_cm / 100)


def session_row(seed: int, session, misses: Sequence[Optional[float]]) -> dict:
    """One session: base seed, throws, stop reason, the declared throw (1-based, None) and its
    true miss [cm], the first true success (1-based, None) and every throw's true miss [cm]."""
    at = session.attempts_to_success
    return dict(seed=seed, throws=len(session.attempts), stop_reason=session.result.stop_reason,
                rules=[r.rule for r in session.result.history],
                declared_at=at,
                declared_true_miss_cm=None if at is None else cm(misses[at - 1]),
                first_true_success=first_within(misses, TOLERANCE),
                true_miss_cm=[cm(x) for x in misses])


def m2_misses(throws) -> list[Optional[float]]:
    """m = 2: each throw's true miss, the larger of |height| and |lateral| [m] (None: no hit)."""
    out = []
    for t in throws:
        if t.hit_height_true is None or t.hit_lateral_true is None:
            out.append(None)
        else:
            out.append(max(abs(t.hit_height_true - t.target_height),
                           abs(t.hit_lateral_true - t.target_lateral)))
    return out


def attempts_summary(rows: Sequence[dict], budget: int = DEFAULT_ATTEMPTS) -> dict:
    """Median and 90th percentile of the first true success (a failure counts as beyond the
    budget: a percentile falling on one is None), failures, and the declarations: how many,
    how many false, the median declared throw."""
    firsts = [math.inf if r["first_true_success"] is None else r["first_true_success"]
              for r in rows]
    counts = declaration_counts(rows)
    return dict(sessions=len(rows), median_first_true=percentile_or_none(firsts, 50),
                p90_first_true=percentile_or_none(firsts, 90),
                failures=sum(r["first_true_success"] is None for r in rows), budget=budget,
                declared=counts["declared"], false=counts["false"],
                median_declared_at=counts["median_declared_at"],
                p90_declared_at=percentile_or_none(
                    [math.inf if r["declared_at"] is None else r["declared_at"] for r in rows], 90))


def rate_summary(rows: Sequence[dict]) -> dict:
    """analysis.stop_rule_rate's counts (``measures.declaration_counts``): declarations, false
    ones, their rates (of declarations, of sessions) with Wilson 95 % intervals, the median
    declared throw, the other stops by reason."""
    return {k: v for k, v in declaration_counts(rows).items() if k != "other_stops"}


# ---------------------------------------------------------------------------------------
# Measuring
# ---------------------------------------------------------------------------------------
def _sizes(args) -> dict:
    q = args.quick
    return dict(seeds=args.seeds or (QUICK_SEEDS if q else SEEDS),
                rate=args.rate_sessions or (QUICK_RATE_SESSIONS if q else RATE_SESSIONS),
                m2_cases=M2_CASES[:1] if q else M2_CASES,
                m2_seeds=QUICK_M2_SEEDS if q else M2_SEEDS,
                targets=TARGETS[:QUICK_TARGETS] if q else TARGETS,
                start_throws=QUICK_START_THROWS if q else START_THROWS,
                target_throws=QUICK_TARGET_THROWS if q else TARGET_THROWS,
                transfer_sessions=QUICK_TRANSFER_SESSIONS if q else TRANSFER_SESSIONS)


def seed_sets(args) -> dict:
    n = _sizes(args)["seeds"]
    return {"A": [args.seed + SET_A_STRIDE * k for k in range(n)],
            "B": [SET_B_FIRST + SET_B_STRIDE * k for k in range(n)]}


def m2_scenario(base: Scenario, changes: dict) -> Scenario:
    """The m = 2 robot aiming LATERAL m sideways, its truth changed as the case says."""
    s = copy.deepcopy(base)
    s.target.commands, s.target.lateral = 2, LATERAL
    for field, value in changes.items():
        setattr(s.truth, field, value)
    return validate(s)


def target_scenario(scenario: Scenario, plate_x: float, height: float) -> Scenario:
    """The scenario with another plate distance and target height (the robot is the same)."""
    target = dataclasses.replace(scenario.target, plate_x=plate_x, height=height)
    return dataclasses.replace(scenario, name=f"{scenario.name} plate {plate_x:g} m "
                               f"height {height:g} m", target=target)


_TASKS: dict = {}


def _carry(task: ThrowTask, job: tuple) -> dict:
    """A batch job: the planned learner's start session, then carried to every target."""
    k, targets, start_throws, target_throws = job
    seed = TRANSFER_STRIDE * k * (len(TARGETS) + 1)
    learner = make_learner(task, NEW)
    never = dict(tolerance=0.0, divergence_window=0, stop_rule="first", stall_window=0)
    start = learn(task, learner, max_attempts=start_throws, seed=seed, **never)
    out = dict(k=k, start_seed=seed, start_true_miss_cm=[cm(x) for x in true_misses(start.attempts)],
               carried=[])
    for j, (plate_x, height) in enumerate(targets, start=1):
        key = (plate_x, height)
        if key not in _TASKS:
            _TASKS[key] = ThrowTask(target_scenario(task.scenario, plate_x, height))
        t = _TASKS[key]
        t.log = task.log
        seed_j = seed + TRANSFER_STRIDE * j
        try:
            learner = learner.carry_to(t.model, t.p_d)
            session = learn(t, learner, max_attempts=target_throws, seed=seed_j, **never)
        finally:
            t.log = None
        misses = true_misses(session.attempts)
        out["carried"].append(dict(plate_x_m=plate_x, height_m=height, seed=seed_j,
                                   rules=[r.rule for r in session.result.history],
                                   true_miss_cm=[cm(x) for x in misses],
                                   true_within=first_within(misses, TOLERANCE)))
    return out


def check(args, scenario: Scenario) -> None:
    """Every session's seeds are camera seeds; the model reaches every target (before any throw)."""
    sizes = _sizes(args)
    for seeds in seed_sets(args).values():
        check_seeds(max(seeds), DEFAULT_ATTEMPTS)
    check_seeds(RATE_FIRST + RATE_STRIDE * (sizes["rate"] - 1), DEFAULT_ATTEMPTS)
    reach(scenario, *(m2_scenario(scenario, changes) for _, changes in sizes["m2_cases"]),
          *(target_scenario(scenario, x, h) for x, h in sizes["targets"]))


def measure(args, scenario: Scenario, log: AttemptLog) -> dict:
    sizes = _sizes(args)
    sets = seed_sets(args)
    rate_seeds = [RATE_FIRST + RATE_STRIDE * k for k in range(sizes["rate"])]
    # The library's defaults: no stop rule, stall window, divergence window or budget of the job's own.
    jobs = [(name, LearnJob(method, seed=seed)) for name, seeds in sets.items()
            for method in METHODS for seed in seeds]
    jobs += [("rate", LearnJob(NEW, seed=seed)) for seed in rate_seeds]
    m2_jobs = len(sizes["m2_cases"]) * sizes["m2_seeds"]
    carries = sizes["transfer_sessions"]
    expect_throws(log, (len(jobs) + m2_jobs) * DEFAULT_ATTEMPTS
                  + carries * (sizes["start_throws"] + len(sizes["targets"]) * sizes["target_throws"]))
    started = time.monotonic()
    sessions = learn_many(scenario, [job for _, job in jobs], workers=args.pool, log=log)
    m1 = {name: {method: [] for method in METHODS} for name in sets}
    rate = []
    for (name, job), session in zip(jobs, sessions):
        row = session_row(job.seed, session, true_misses(session.attempts))
        (rate if name == "rate" else m1[name][job.method]).append(row)
    m2 = []
    for case, changes in sizes["m2_cases"]:
        seeds = [M2_STRIDE * k for k in range(sizes["m2_seeds"])]
        done = learn_many(m2_scenario(scenario, changes), [LearnJob(NEW, seed=s) for s in seeds],
                          workers=args.pool, log=log)
        rows = [session_row(s, ses, m2_misses(ses.attempts)) for s, ses in zip(seeds, done)]
        m2.append(dict(case=case, truth_changes=changes, sessions=rows,
                       summary=attempts_summary(rows)))
    chains = run_many(_carry, [(scenario, (k, sizes["targets"], sizes["start_throws"],
                                           sizes["target_throws"])) for k in range(carries)],
                      workers=args.pool, log=log)
    print(f"sessions and carries in {time.monotonic() - started:.0f} s", file=sys.stderr)
    pooled = [math.inf if c["true_within"] is None else c["true_within"]
              for chain in chains for c in chain["carried"]]
    per_target = [percentile_or_none([math.inf if chain["carried"][j]["true_within"] is None
                                      else chain["carried"][j]["true_within"] for chain in chains], 50)
                  for j in range(len(sizes["targets"]))]
    defaults = session_defaults("throw")
    rule = stop_rule_of(defaults["stop_rule"], sigma=scenario.truth.camera_noise_sigma)
    made = (sum(r["throws"] for rows in m1.values() for method_rows in rows.values() for r in method_rows)
            + sum(r["throws"] for r in rate)
            + sum(r["throws"] for case in m2 for r in case["sessions"])
            + sum(len(c["start_true_miss_cm"]) + sum(len(t["true_miss_cm"]) for t in c["carried"])
                  for c in chains))
    return dict(
        figure="three throws: the planned learner against fixed, refined and local learning",
        **provenance(args, scenario), command=command_line(PROG, args)
        + (f" --rate-sessions {args.rate_sessions}" if args.rate_sessions else ""),
        throw_budget=DEFAULT_ATTEMPTS, tolerance_cm=TOLERANCE * 100,
        camera_noise_sigma_cm=scenario.truth.camera_noise_sigma * 100,
        stop_rule=rule.to_dict(), stall_window=defaults["stall_window"],
        divergence_window=defaults["divergence_window"], methods=dict(METHODS),
        seed_sets=sets, seed_rule=(
            f"set A: base seeds {args.seed} + {SET_A_STRIDE} k; set B: {SET_B_FIRST} + "
            f"{SET_B_STRIDE} k, chosen before the planned learner was written (no earlier study "
            f"used seeds ≥ {SET_B_FIRST}); throw n of a session: camera seed base + n"),
        m1=dict(summary={name: {method: attempts_summary(rows[method]) for method in METHODS}
                         for name, rows in m1.items()},
                sessions=m1),
        rate=dict(method=NEW, seeds=rate_seeds, seed_rule=(
            f"analysis.stop_rule_rate's: base {RATE_FIRST} + {RATE_STRIDE} k"),
            summary=rate_summary(rate), sessions=rate),
        m2=dict(lateral_m=LATERAL, seeds_per_case=sizes["m2_seeds"], method=NEW,
                true_miss="max(|height|, |lateral|)", cases=m2),
        transfer=dict(method=NEW, start_throws=sizes["start_throws"],
                      target_throws=sizes["target_throws"],
                      targets=[dict(plate_x_m=x, height_m=h) for x, h in sizes["targets"]],
                      pooled_median=percentile_or_none(pooled, 50),
                      pooled_p90=percentile_or_none(pooled, 90),
                      per_target_median=per_target, chains=chains),
        throws_made=made)


# ---------------------------------------------------------------------------------------
# Plotting
# ---------------------------------------------------------------------------------------
def plot(data: dict, path: pathlib.Path) -> None:
    """Top: for each set and method, each session's first true success (failures above the
    budget) with the median; bottom left: the declared throw (false ones red); bottom right:
    the planned learner's m = 2 cases and carried targets."""
    fig = Figure(figsize=FIGSIZE, layout="constrained")
    ax, bx, dx = fig.subplot_mosaic([["a", "a"], ["b", "d"]]).values()
    budget = data["throw_budget"]
    methods = list(data["methods"])
    ticks, labels = [], []
    for i, (name, by_method) in enumerate(data["m1"]["sessions"].items()):
        for j, method in enumerate(methods):
            x = i * (len(methods) + 1) + j
            rows = by_method[method]
            ys = [budget + 1 if r["first_true_success"] is None else r["first_true_success"]
                  for r in rows]
            jitter = [(k % 5 - 2) * 0.06 for k in range(len(ys))]
            ax.scatter([x + d for d in jitter], ys, s=12, color="0.4")
            s = data["m1"]["summary"][name][method]
            if s["median_first_true"] is not None:
                ax.hlines(s["median_first_true"], x - 0.3, x + 0.3, color="tab:red", lw=2)
            ticks.append(x)
            labels.append(f"{method}\nset {name}\nmedian {_g(s['median_first_true'])}, "
                          f"p90 {_g(s['p90_first_true'])}")
    ax.axhline(budget + 0.5, color="0.7", ls=":", lw=1)
    ax.set_xticks(ticks, labels, fontsize=7)
    ax.set_ylabel("throw of the first true miss within ±2 cm\n(above the dotted line: never)")
    ax.set_title(f"m = 1, scenario {data['scenario']}, σ = {data['camera_noise_sigma_cm']:g} cm, "
                 f"learn() defaults (budget {budget}, rule {data['stop_rule']['kind']})",
                 fontsize=9)
    width = 0.8 / len(methods)
    for j, method in enumerate(methods):
        rows = [r for by in data["m1"]["sessions"].values() for r in by[method]]
        x = [n + (j - (len(methods) - 1) / 2) * width for n in range(1, budget + 1)]
        true_ = [sum(r["declared_at"] == n and not false_declaration(r["declared_true_miss_cm"])
                     for r in rows) for n in range(1, budget + 1)]
        false_ = [sum(r["declared_at"] == n and false_declaration(r["declared_true_miss_cm"])
                      for r in rows) for n in range(1, budget + 1)]
        shade = str(0.15 + 0.2 * j)
        bx.bar(x, true_, width, color=shade, label=f"{method}: true")
        bx.bar(x, false_, width, bottom=true_, color="tab:red", edgecolor=shade,
               label="false" if j == len(methods) - 1 else None)
    r = data["rate"]["summary"]
    bx.set_title(f"throw at which the default rule declared (sets A and B);\nplanned over "
                 f"{r['sessions']} rate sessions: {r['false']} false of {r['declared']}",
                 fontsize=9)
    bx.set_ylim(0, 1.1 * bx.get_ylim()[1])  # the tallest bar below the frame's top
    bx.set_xticks(range(1, budget + 1))
    bx.set_xlabel("throw")
    bx.set_ylabel("sessions")
    bx.legend(fontsize=7)
    names = [c["case"] for c in data["m2"]["cases"]] + ["carried to new targets (pooled)"]
    meds = [c["summary"]["median_first_true"] for c in data["m2"]["cases"]]
    meds.append(data["transfer"]["pooled_median"])
    p90s = [c["summary"]["p90_first_true"] for c in data["m2"]["cases"]]
    p90s.append(data["transfer"]["pooled_p90"])
    ys = range(len(names))
    dx.barh(list(ys), [budget + 1 if m is None else m for m in meds], color="0.5", label="median")
    dx.scatter([budget + 1 if p is None else p for p in p90s], list(ys), color="k", marker="|",
               s=200, label="90th percentile")
    dx.set_yticks(list(ys), names, fontsize=7)
    dx.set_xlim(0, budget + 1.5)
    dx.set_xlabel("throw of the first true miss within ±2 cm (planned)")
    dx.set_title(f"planned: m = 2 ({data['m2']['seeds_per_case']} sessions a case), and carried",
                 fontsize=9)
    dx.legend(fontsize=7)
    save_png(fig, path, dpi=DPI)


def _g(x) -> str:
    return "—" if x is None else format(x, "g")


# ---------------------------------------------------------------------------------------
# The program
# ---------------------------------------------------------------------------------------
def make_arg_parser() -> argparse.ArgumentParser:
    p = figure_parser(PROG, "The planned learner against fixed, refined and local learning: "
                      "throws to a true 2 cm, the default rule's declarations and their false "
                      "rate; m = 2 and carried to new targets.",
                      seed_help="seed set A's first base seed (set A: seed + 100 k; set B, the "
                                "rate's, m = 2's and the carries' seeds are fixed)",
                      workers=True)
    add_seeds_option(p, per="seed set and learner", default=SEEDS, quick=QUICK_SEEDS)
    p.add_argument("--rate-sessions", type=int_in(1, 1000), default=None,
                   help=f"the planned learner's sessions for the false rate (default "
                        f"{RATE_SESSIONS}; --quick {QUICK_RATE_SESSIONS})")
    return p


def summary(data: dict) -> str:
    parts = []
    for name, by in data["m1"]["summary"].items():
        parts.append(f"set {name}: " + ", ".join(
            f"{m} {_g(s['median_first_true'])}/{_g(s['p90_first_true'])} "
            f"(declared {_g(s['median_declared_at'])}, {s['false']} false of {s['declared']})"
            for m, s in by.items()))
    r = data["rate"]["summary"]
    rate = "—" if r["false_rate_of_declared"] is None else f"{100 * r['false_rate_of_declared']:.1f} %"
    parts.append(f"planned rate: {r['false']} false of {r['declared']} declared ({rate}) in "
                 f"{r['sessions']} sessions")
    parts.append("m = 2: " + ", ".join(f"{c['case']} {_g(c['summary']['median_first_true'])}"
                                       for c in data["m2"]["cases"]))
    parts.append(f"carried: median {_g(data['transfer']['pooled_median'])}")
    return "three throws (median/p90 throws to a true 2 cm): " + "; ".join(parts)


def main(argv=None) -> int:
    return run_figure(argv, prog=PROG, parser=make_arg_parser(), name=NAME,
                      measure=measure, plot=plot, summary=summary, check=check,
                      task="throw", commands=(1,))


if __name__ == "__main__":
    sys.exit(main())
