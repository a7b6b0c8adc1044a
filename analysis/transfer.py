"""Transfer to related tasks (AI Memo 1006, Sec. 3): what a learner carries to a new target.

    python -m analysis.transfer [--out DIR] [--scenario NAME_OR_FILE] [--seed N] [--seeds K]
                                [--quick] [--workers N] [--dask ADDRESS]

The memo asks how what was learned at one target helps at another. After a session at the
scenario's target (START_THROWS throws), each learner visits a sequence of TARGETS (plates
4 to 7 m away, heights −1.5 to 0 m) in turn, carrying what it learned from target to target
(``carry_to``): fixed-model learning its correction Δ (its first command at a new target is
Ŝ'⁻¹(p_d' + Δ)), the local model on Ŝ its correction a + B(c − c̄) with the offset's
uncertainty restored (systems/learners/local_model.py), modular learning its modules (the arm's
release as a function of c, the flight's effective radius, the old task's hits weighted
0.1: systems/learners/modular.py). Beside each, the same learner starts cold at every target (its
first command Ŝ'⁻¹(p_d')), on the same camera seeds. Every session at a new target makes
TARGET_THROWS throws and never stops by itself (tolerance 0, no divergence rule), so the
throws to the first *true* miss within ±2 cm (hit_height_true; the goal's measure) and the
throw at which a reading-only rule would declare success ("first" reading within ±2 cm;
"consecutive": two in a row) are read off the same sessions.

K sessions (default 10, --quick 1, with 2 targets, 2 throws each and 3 at the start), session
k's throws at target j on camera seeds seed + 100 (k (len(TARGETS) + 1) + j) + n.
Writes DIR/transfer.png and DIR/transfer.json.xz (every session's throws) and a throws log.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import pathlib
import sys

import numpy as np
from matplotlib.figure import Figure
from pydrake.common.yaml import yaml_dump_typed

from analysis.shared.measures import cm, first_within, percentile_or_none
from analysis.shared.runner import (
    add_seeds_option,
    command_line,
    expect_throws,
    figure_parser,
    run_figure,
    save_png,
)
from analysis.shared.throw_studies import provenance, reach
from diagrams.batch import run_many
from diagrams.learn import TOLERANCE, check_seeds, learn, make_learner
from diagrams.logs import AttemptLog, finite_or_none
from diagrams.throw.scenario import Scenario
from diagrams.throw.task import ThrowTask
from systems.learners.sessions import first_declared

PROG = "python -m analysis.transfer"
# (plate distance [m], target height [m]) of the new tasks, visited in this order. The issue
# asked for heights −1.5 … 0 m on plates 4 … 7 m; the robot cannot reach all of them. Its
# highest hit (measured, noise-free, at its best command ≈ 125–130 ms: the motor limits a
# faster swing) is +1.29 m at 4 m, +0.92 at 4.5, +0.44 at 5, −0.52 at 5.75, −0.90 at 6,
# −1.76 at 6.5 and −2.75 m at 7 m. So every target here is at least 0.3 m below its plate's
# highest hit, and at 6.5 and 7 m the heights are −2.2 and −3.2 m, below the range asked.
TARGETS = ((5.75, -1.5), (4.0, 0.0), (6.0, -1.5), (5.0, 0.0), (7.0, -3.2), (4.5, -0.5),
           (5.75, -1.2), (6.5, -2.2), (4.0, -1.5), (5.0, -1.5))
HIGHEST_HIT_M = {4.0: 1.29, 4.5: 0.92, 5.0: 0.44, 5.75: -0.52, 6.0: -0.90, 6.5: -1.76,
                 7.0: -2.75}  # measured as above, for the figure and the JSON
# --quick: two targets (the second is reached from the first: a carried learner carried
# again), two throws at each (a learning step after the first), three at the start
QUICK_TARGETS = 2
START_THROWS, QUICK_START_THROWS = 10, 3
TARGET_THROWS, QUICK_TARGET_THROWS = 6, 2
SEEDS, QUICK_SEEDS = 10, 1
SEED_STRIDE = 100
RULES = ("first", "consecutive")
# key -> (method of diagrams.learn.METHODS, label, marker, colour)
LEARNERS = {
    "fixed": ("fixed", "fixed-model: carries Δ", "s", "k"),
    "local": ("local", "local model on Ŝ: carries a + B(c − c̄)", "P", "tab:orange"),
    "modular": ("modular", "modular: carries the modules", "o", "tab:green"),
}
FIGSIZE, DPI = (11.0, 7.5), 110  # [in], [dots/in]

_TASKS: dict[str, ThrowTask] = {}  # this process's tasks of the targets, by scenario YAML


def target_scenario(scenario: Scenario, plate_x: float, height: float) -> Scenario:
    """The scenario with another plate distance and target height (the robot is the same)."""
    target = dataclasses.replace(scenario.target, plate_x=plate_x, height=height)
    return dataclasses.replace(scenario, name=f"{scenario.name} plate {plate_x:g} m "
                               f"height {height:g} m", target=target)


def _task_at(task: ThrowTask, plate_x: float, height: float) -> ThrowTask:
    """A ThrowTask of the job's robot at another target (built once a process), whose throws
    go to the job's task's log."""
    scenario = target_scenario(task.scenario, plate_x, height)
    key = yaml_dump_typed(scenario)
    if key not in _TASKS:
        _TASKS[key] = ThrowTask(scenario)
    other = _TASKS[key]
    other.log = task.log
    return other


def _record(session, p_d: float, seed: int) -> dict:
    true_e = [None if t.hit_height_true is None else t.hit_height_true - p_d
              for t in session.attempts]
    history = session.result.history
    return dict(
        seed=seed, stop_reason=session.result.stop_reason,
        command_ms=[t.command * 1e3 for t in session.attempts],
        seeds=[t.seed for t in session.attempts], status=[t.status for t in session.attempts],
        rule=[r.rule for r in history],
        error_cm=[cm(e) for e in session.errors], true_error_cm=[cm(e) for e in true_e],
        true_within=first_within(true_e, TOLERANCE),
        declared={kind: (None if (n := first_declared(kind, history, TOLERANCE)) is None
                         else n + 1) for kind in RULES})


def _chain(task: ThrowTask, job: tuple) -> dict:
    """A batch job: one learner's start session, then its carried and cold sessions at
    every target, on session k's seeds."""
    key, k, targets, start_throws, target_throws, seed0 = job
    method = LEARNERS[key][0]
    stride = SEED_STRIDE * k * (len(TARGETS) + 1)
    seed = seed0 + stride

    learner = make_learner(task, method)
    start = learn(task, learner, max_attempts=start_throws, tolerance=0.0, seed=seed,
                  divergence_window=0, stop_rule="first", stall_window=0)
    out = dict(learner=key, k=k, start=_record(start, task.scenario.target.height, seed),
               carried=[], cold=[])
    for j, (plate_x, height) in enumerate(targets, start=1):
        t = _task_at(task, plate_x, height)
        seed_j = seed + SEED_STRIDE * j
        try:
            learner = learner.carry_to(t.model, t.p_d)
            for mode, start in (("carried", learner), ("cold", make_learner(t, method))):
                session = learn(t, start, max_attempts=target_throws, tolerance=0.0,
                                seed=seed_j, divergence_window=0, stop_rule="first",
                                stall_window=0)
                out[mode].append(_record(session, height, seed_j))
        finally:
            t.log = None
    return out


def check(args, scenario: Scenario) -> None:
    """Before the first throw: the scenario's model reaches its target and every other."""
    targets = TARGETS[:QUICK_TARGETS] if args.quick else TARGETS
    reach(scenario, *(target_scenario(scenario, x, h) for x, h in targets))


def measure(args, scenario: Scenario, log: AttemptLog) -> dict:
    targets = TARGETS[:QUICK_TARGETS] if args.quick else TARGETS
    start_throws = QUICK_START_THROWS if args.quick else START_THROWS
    target_throws = QUICK_TARGET_THROWS if args.quick else TARGET_THROWS
    n_seeds = args.seeds or (QUICK_SEEDS if args.quick else SEEDS)
    last = args.seed + SEED_STRIDE * ((n_seeds - 1) * (len(TARGETS) + 1) + len(targets))
    check_seeds(last, max(start_throws, target_throws))
    jobs = [(scenario, (key, k, targets, start_throws, target_throws, args.seed))
            for k in range(n_seeds) for key in LEARNERS]
    expect_throws(log, len(jobs) * (start_throws + 2 * len(targets) * target_throws))
    chains = run_many(_chain, jobs, workers=args.pool, log=log)

    summary = {}
    for key in LEARNERS:
        rows = [c for c in chains if c["learner"] == key]
        per = dict(carried=dict(median=[], p95=[], first_abs_true_miss_cm=[]),
                   cold=dict(median=[], p95=[], first_abs_true_miss_cm=[]))
        for mode in per:
            for j in range(len(targets)):
                ts = [math.inf if r[mode][j]["true_within"] is None else r[mode][j]["true_within"]
                      for r in rows]
                per[mode]["median"].append(percentile_or_none(ts, 50))
                per[mode]["p95"].append(percentile_or_none(ts, 95))
                first = [abs(r[mode][j]["true_error_cm"][0]) for r in rows
                         if r[mode][j]["true_error_cm"][0] is not None]
                per[mode]["first_abs_true_miss_cm"].append(
                    finite_or_none(float(np.median(first))) if first else None)
            pooled = [math.inf if r[mode][j]["true_within"] is None else r[mode][j]["true_within"]
                      for r in rows for j in range(len(targets))]
            per[mode]["pooled_median"] = percentile_or_none(pooled, 50)
            per[mode]["pooled_p95"] = percentile_or_none(pooled, 95)
            per[mode]["targets_with_median_at_most_2"] = sum(
                m is not None and m <= 2 for m in per[mode]["median"])
        summary[key] = dict(label=LEARNERS[key][1], **per)
    return dict(
        figure="memo Sec. 3: transfer to related tasks", **provenance(args, scenario),
        command=command_line(PROG, args), tolerance_cm=TOLERANCE * 100,
        start_target=dict(plate_x_m=scenario.target.plate_x, height_m=scenario.target.height),
        start_throws=start_throws, target_throws=target_throws,
        targets=[dict(plate_x_m=x, height_m=h, highest_hit_m=HIGHEST_HIT_M.get(x))
                 for x, h in targets],
        seeds=[args.seed + SEED_STRIDE * k * (len(TARGETS) + 1) for k in range(n_seeds)],
        camera_noise_sigma_cm=scenario.truth.camera_noise_sigma * 100,
        throws_made=sum(len(c["start"]["command_ms"])
                        + sum(len(s["command_ms"]) for s in c["carried"] + c["cold"])
                        for c in chains),
        notes=[
            "median / p95: throws up to the first whose true miss (hit_height_true) is within "
            "±2 cm, over the K sessions; a session that never gets there counts as more than "
            "the budget (then the percentile is null).",
            "carried: the learner arrives from the previous target with what it learned; cold: "
            "the same learner from scratch, on the same camera seeds.",
            "declared: the throw at which a reading-only rule would have declared success.",
        ],
        summary=summary, sessions=chains)


# ---------------------------------------------------------------------------------------
# Plotting
# ---------------------------------------------------------------------------------------
def plot(data: dict, path: pathlib.Path) -> None:
    fig = Figure(figsize=FIGSIZE, layout="constrained")
    ax, bx = fig.subplots(2, 1)
    labels = [f"{t['plate_x_m']:g} m\n{t['height_m']:+g} m" for t in data["targets"]]
    x = np.arange(len(labels))
    budget = data["target_throws"]
    for i, (key, (_, label, marker, col)) in enumerate(LEARNERS.items()):
        s = data["summary"][key]
        off = (i - 1) * 0.2
        for mode, fill, dx in (("carried", col, -0.05), ("cold", "none", 0.05)):
            med = [budget + 1 if m is None else m for m in s[mode]["median"]]
            p95 = [budget + 1 if m is None else m for m in s[mode]["p95"]]
            ax.errorbar(x + off + dx, med, yerr=[np.zeros(len(med)), np.subtract(p95, med)],
                        marker=marker, color=col, mfc=fill, ls="none", capsize=2,
                        label=f"{label} ({mode})" if mode == "carried" else "cold start")
            first = [np.nan if v is None else v for v in s[mode]["first_abs_true_miss_cm"]]
            bx.plot(x + off + dx, first, marker=marker, color=col, mfc=fill, ls="none")
    ax.axhline(2, color="0.6", lw=0.8)
    ax.axhline(budget + 1, color="0.8", lw=0.8, ls=":")
    ax.text(-0.4, budget + 1.1, "never within the budget", fontsize=7, ha="left")
    ax.set_ylim(0.5, budget + 3.2)  # room above the data for the legend
    ax.set_xticks(x, labels, fontsize=7)
    ax.set_ylabel("throws to a true miss ≤ 2 cm")
    ax.set_title("(a) median (marker) and 95th percentile (bar); carried filled, cold start "
                 "open; grey line: the goal, 2", fontsize=9)
    ax.legend(fontsize=7, ncol=3, loc="upper center")
    bx.axhline(TOLERANCE * 100, color="0.6", lw=0.8)
    bx.set_yscale("log")
    bx.set_xticks(x, labels, fontsize=7)
    bx.set_ylabel("|true miss| of the first throw [cm]")
    bx.set_title("(b) the first throw at each target: median over the sessions", fontsize=9)
    n = len(data["seeds"])
    fig.suptitle(f"Transfer (memo Sec. 3): scenario {data['scenario']}, {n} session"
                 f"{'s' * (n != 1)}, σ = {data['camera_noise_sigma_cm']:g} cm; after "
                 f"{data['start_throws']} throws at {data['start_target']['plate_x_m']:g} m, "
                 f"{data['start_target']['height_m']:+g} m, {budget} throws a target",
                 fontsize=10)
    save_png(fig, path, dpi=DPI)


# ---------------------------------------------------------------------------------------
# The program
# ---------------------------------------------------------------------------------------
def make_arg_parser() -> argparse.ArgumentParser:
    p = figure_parser(PROG, "Memo Sec. 3: transfer of what was learned to new targets.",
                      seed_help="base camera seed (session k, target j: seed + 100 (11 k + j))",
                      workers=True)
    add_seeds_option(p, per="learner", default=SEEDS, quick=QUICK_SEEDS)
    return p


def summary(data: dict) -> str:
    def num(x):
        return "—" if x is None else format(x, "g")
    parts = []
    for key, s in data["summary"].items():
        c, o = s["carried"], s["cold"]
        parts.append(f"{key}: carried median {num(c['pooled_median'])} p95 "
                     f"{num(c['pooled_p95'])} ({c['targets_with_median_at_most_2']}/"
                     f"{len(data['targets'])} targets ≤ 2), cold median "
                     f"{num(o['pooled_median'])} p95 {num(o['pooled_p95'])}")
    return f"transfer ({data['scenario']}): " + "; ".join(parts)


def main(argv=None) -> int:
    return run_figure(argv, prog=PROG, parser=make_arg_parser(), name="transfer",
                      measure=measure, plot=plot, summary=summary, check=check,
                      task="throw", commands=(1,))


if __name__ == "__main__":
    sys.exit(main())
