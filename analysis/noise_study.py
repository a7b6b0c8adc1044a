"""Camera noise and learning (AI Memo 1006, Sec. 3): how σ affects each learner.

    python -m analysis.noise_study [--out DIR] [--scenario NAME_OR_FILE] [--seed N] [--seeds K] [--quick]
                                   [--workers N] [--dask ADDRESS]

The memo (Sec. 3) expects noise to "affect both the performance and stability of each
learning algorithm differently". For each camera noise σ in {0, 0.5, 1, 2, 3} cm (--quick:
{0, 2}) this builds one ThrowTask (σ is part of the scenario, scenario.truth.camera_noise_sigma)
and runs three learners on it: fixed-model (Eq. 6–9), refined-model (the memo's plain secant,
Eq. 16–21) and refined-model with the memo's safeguards (steps clipped to 5 ms, false
position once the target is bracketed). Each learner runs K sessions (default 4, --quick 1)
with base seeds seed, seed + 100, seed + 200, …; throw n of a session uses camera seed
base + n, and a budget of 15 throws (--quick 3) and the ±2 cm tolerance. The camera adds
σ·n to the true hit height with one unit Gaussian n per seed, so every σ sees the same n's.

Per (σ, learner) it reports the success fraction, the median throws to success among the
successes and the median |e| of the final throw. Plots the median throws to success against
σ [cm] (fixed: open squares, refined: open triangles, safeguarded refined: filled triangles,
the memo's convention) above the success fraction. Writes DIR/noise_study.png and
DIR/noise_study.json (every number, per session too). The sessions are one batch
(``diagrams.batch.run_many``), a job per (σ, base seed) holding its three learners, which
share throws; it runs on --workers processes or a --dask cluster.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import pathlib
import sys

from matplotlib.figure import Figure

from analysis.shared.measures import cm, median_or_none
from analysis.shared.runner import add_seeds_option, command_line, figure_parser, run_figure, save_png
from analysis.shared.throw_studies import SharedThrows, check_reach_of, provenance
from diagrams.batch import run_many
from diagrams.learn import TOLERANCE, check_seeds, learn
from diagrams.logs import AttemptLog
from diagrams.throw.scenario import Scenario
from diagrams.throw.task import ThrowTask

PROG = "python -m analysis.noise_study"
SIGMAS_CM, QUICK_SIGMAS_CM = (0.0, 0.5, 1.0, 2.0, 3.0), (0.0, 2.0)
THROWS, QUICK_THROWS = 15, 3
SEEDS, QUICK_SEEDS = 4, 1
SEED_STRIDE = 100  # session k's base seed is seed + SEED_STRIDE k; its throws use base + n
MAX_STEP = 0.005  # the safeguarded secant's largest step [s]
FIGSIZE, DPI = (7.0, 7.0), 120  # [in], [dots/in]

# key -> (method, learner options, legend label, marker, filled)
LEARNERS = {
    "fixed": ("fixed", {}, "fixed-model", "s", False),
    "refined": ("refined", {}, "refined-model (plain secant)", "^", False),
    "refined_safeguarded": ("refined", dict(max_step=MAX_STEP, bracket=True),
                            f"refined-model, safeguarded (max step {MAX_STEP * 1e3:g} ms, "
                            "bracket)", "^", True),
}


# ---------------------------------------------------------------------------------------
# Measuring
# ---------------------------------------------------------------------------------------
def p_reading_within_tolerance(sigma: float, tolerance: float = TOLERANCE) -> float:
    """P(|σ n| ≤ tolerance), n a unit Gaussian: the chance a throw at c* reads as a success."""
    return 1.0 if sigma == 0 else math.erf(tolerance / (sigma * math.sqrt(2)))


def _sessions_of_seed(task: ThrowTask, job: tuple) -> tuple[dict, int]:
    """A batch job (diagrams.batch.run_many): every learner's session from one base seed on
    one σ's task, sharing throws; ({learner: session record}, throws simulated)."""
    sigma_cm, seed, budget = job
    shared = SharedThrows(task)
    rows = {}
    for key, (method, options, *_) in LEARNERS.items():
        session = learn(shared, method, max_attempts=budget, tolerance=TOLERANCE, seed=seed,
                        stop_rule="first", stall_window=0, **options)
        final = session.attempts[-1] if session.attempts else None
        e_final = None if final is None else final.error
        true_e = (None if final is None or final.hit_height_true is None
                  else final.hit_height_true - final.target_height)
        rows[key] = dict(
            sigma_cm=sigma_cm, learner=key, seed=seed,
            throws_to_success=session.attempts_to_success,
            stop_reason=session.result.stop_reason,
            final_abs_error_cm=cm(None if e_final is None else abs(e_final)),
            final_true_abs_error_cm=cm(None if true_e is None else abs(true_e)),
            error_cm=[cm(e) for e in session.errors],
            command_ms=[t.command * 1e3 for t in session.attempts],
            status=[t.status for t in session.attempts],
            rule=[r.rule for r in session.result.history])
    return rows, shared.simulated


def measure(args, scenario: Scenario, log: AttemptLog) -> dict:
    """Every learner, K sessions each, at every σ; per (σ, learner) summaries."""
    sigmas_cm = QUICK_SIGMAS_CM if args.quick else SIGMAS_CM
    budget = QUICK_THROWS if args.quick else THROWS
    n_seeds = args.seeds or (QUICK_SEEDS if args.quick else SEEDS)
    seeds = [args.seed + SEED_STRIDE * k for k in range(n_seeds)]
    for seed in seeds:  # every session's seeds are valid camera seeds, before any throw
        check_seeds(seed, budget)
    # One batch job per (σ, seed): the three learners' sessions on that σ's task, sharing
    # their throws (a throw of one session's seed is shared only between learners).
    noisy = {sigma_cm: dataclasses.replace(scenario, truth=dataclasses.replace(
        scenario.truth, camera_noise_sigma=sigma_cm / 100)) for sigma_cm in sigmas_cm}
    jobs = [(noisy[sigma_cm], (sigma_cm, seed, budget)) for sigma_cm in sigmas_cm
            for seed in seeds]
    done = run_many(_sessions_of_seed, jobs, workers=args.pool, log=log)
    by_job = {(sigma_cm, seed): rows for (_, (sigma_cm, seed, _)), (rows, _) in zip(jobs, done)}
    sessions = [by_job[sigma_cm, seed][key] for sigma_cm in sigmas_cm for key in LEARNERS
                for seed in seeds]  # the order of σ, then learner, then seed
    made = sum(len(r["command_ms"]) for r in sessions)
    simulated = sum(n for _, n in done)

    def of(key, sigma_cm):
        return [r for r in sessions if r["learner"] == key and r["sigma_cm"] == sigma_cm]

    summary = {}
    for key, (method, options, label, *_) in LEARNERS.items():
        rows = [of(key, s) for s in sigmas_cm]
        summary[key] = dict(
            label=label, method=method, options=options,
            sessions=[len(r) for r in rows],
            successes=[sum(x["throws_to_success"] is not None for x in r) for r in rows],
            success_fraction=[sum(x["throws_to_success"] is not None for x in r) / len(r)
                              for r in rows],
            # Sessions that stopped with the ball really within tolerance, whatever it read.
            true_success_fraction=[sum(x["final_true_abs_error_cm"] is not None
                                       and x["final_true_abs_error_cm"] <= TOLERANCE * 100
                                       for x in r) / len(r) for r in rows],
            median_throws_to_success=[median_or_none(x["throws_to_success"] for x in r) for r in rows],
            median_final_abs_error_cm=[median_or_none(x["final_abs_error_cm"] for x in r)
                                       for r in rows],
            median_final_true_abs_error_cm=[median_or_none(x["final_true_abs_error_cm"] for x in r)
                                            for r in rows],
            stop_reasons=[{reason: sum(x["stop_reason"] == reason for x in r)
                           for reason in sorted({x["stop_reason"] for x in r})} for r in rows])
    return dict(
        figure="memo Sec. 3: camera noise and learning", **provenance(args, scenario),
        command=command_line(PROG, args), throw_budget=budget,
        target_height_m=scenario.target.height, tolerance_cm=TOLERANCE * 100,
        scenario_camera_noise_sigma_cm=scenario.truth.camera_noise_sigma * 100,
        sigmas_cm=list(sigmas_cm), seeds=seeds,
        p_reading_within_tolerance_at_c_star=[p_reading_within_tolerance(s / 100)
                                              for s in sigmas_cm],
        throws_made=made, throws_simulated=simulated,
        notes=[
            "σ = 0 cm: the camera reads the true hit height, which is continuous in c, so some "
            "command has |e| = 0 and the tolerance can always be met; every seed then gives "
            "the same session.",
            "The memo's robot had an error range of about 4 cm at 5.75 m (Sec. 3); read as "
            "±2σ, that is σ ≈ 1 cm, the default scenario's camera_noise_sigma.",
            "With noise a session stops at the first throw that reads within ±2 cm; "
            "p_reading_within_tolerance_at_c_star is the chance that a throw at the "
            "zero-error command c* does, and final_true_abs_error_cm is where the ball "
            "really hit on the final throw.",
            "true_success_fraction counts the sessions whose final throw really hit within "
            "±2 cm (noise-free), whether or not the session read it as a success.",
            "median_throws_to_success is over the successful sessions only (null if none); "
            "median_final_abs_error_cm is over sessions whose final throw was measured.",
            "Throws with the same command and seed are simulated once and shared between "
            "learners (throws_simulated ≤ throws_made).",
        ],
        summary=summary, sessions=sessions)


# ---------------------------------------------------------------------------------------
# Plotting
# ---------------------------------------------------------------------------------------
def plot(data: dict, path: pathlib.Path) -> None:
    """Top: median throws to success (grey: each successful session); bottom: success fraction."""
    fig = Figure(figsize=FIGSIZE, layout="constrained")
    ax, bx = fig.subplots(2, 1, sharex=True, height_ratios=[3, 2])
    sig = data["sigmas_cm"]
    span = (max(sig) - min(sig)) or 1.0
    offsets = {k: (i - 1) * 0.02 * span for i, k in enumerate(LEARNERS)}
    for key, (_, _, label, marker, filled) in LEARNERS.items():
        s = data["summary"][key]
        x = [v + offsets[key] for v in sig]
        style = dict(marker=marker, ms=9, mew=1.3, color="k", mfc="k" if filled else "none",
                     ls=":", lw=0.8)
        pts = [(a, y) for a, y in zip(x, s["median_throws_to_success"]) if y is not None]
        ax.plot(*(zip(*pts) if pts else ([], [])), label=label, **style)
        each = [(r["sigma_cm"] + offsets[key], r["throws_to_success"]) for r in data["sessions"]
                if r["learner"] == key and r["throws_to_success"] is not None]
        if each:
            ax.plot(*zip(*each), ls="none", marker=marker, ms=4, color="0.6",
                    mfc="0.6" if filled else "none", zorder=1)
        bx.plot(x, s["success_fraction"], **style)
        bx.plot(x, s["true_success_fraction"], marker=marker, ms=4, mew=1, color="tab:red",
                mfc="tab:red" if filled else "none", ls="none")
    ax.axhline(data["throw_budget"], color="0.4", ls="--", lw=0.9)
    ax.set_ylabel("median throws to success")
    ax.set_ylim(0, data["throw_budget"] + 1)
    ax.text(sig[0], data["throw_budget"] + 0.15, f"throw budget ({data['throw_budget']})",
            fontsize=8, color="0.4")
    n = len(data["seeds"])
    ax.set_title(f"Camera noise and learning (memo Sec. 3)\nscenario {data['scenario']}, "
                 f"{n} session{'s' * (n != 1)} per point, tolerance ±{data['tolerance_cm']:g} cm;"
                 " small grey: each successful session", fontsize=10)
    bx.set_title("success: a throw read within tolerance; small red: the final throw really "
                 f"within ±{data['tolerance_cm']:g} cm (noise-free)", fontsize=8)
    bx.set_ylim(-0.08, 1.08)
    bx.set_ylabel("success fraction")
    bx.set_xlabel(r"camera noise $\sigma$ [cm]  (the memo's robot: about 1 cm)")
    bx.set_xticks(sig)
    fig.legend(*ax.get_legend_handles_labels(), loc="outside lower center", ncol=2, fontsize=8)
    save_png(fig, path, dpi=DPI)


# ---------------------------------------------------------------------------------------
# The program
# ---------------------------------------------------------------------------------------
def make_arg_parser() -> argparse.ArgumentParser:
    p = figure_parser(PROG, "Memo Sec. 3: camera noise σ against the success and speed of "
                      "fixed-, refined- and safeguarded refined-model learning.",
                      seed_help="base camera seed of the first session (session k: seed + 100 k)",
                      workers=True)
    add_seeds_option(p, per="σ and learner", default=SEEDS, quick=QUICK_SEEDS)
    return p


def summary(data: dict) -> str:
    def num(x, fmt):
        return "—" if x is None else format(x, fmt)

    parts = []
    for key, s in data["summary"].items():
        cells = ", ".join(
            f"{sg:g} cm {ok}/{n}, {num(m, '.1f')} thr, |e| {num(e, '.2f')} cm"
            for sg, ok, n, m, e in zip(data["sigmas_cm"], s["successes"], s["sessions"],
                                       s["median_throws_to_success"],
                                       s["median_final_abs_error_cm"]))
        parts.append(f"{key}: {cells}")
    return f"noise study ({data['scenario']}): " + "; ".join(parts)


def main(argv=None) -> int:
    return run_figure(argv, prog=PROG, parser=make_arg_parser(), name="noise_study",
                      measure=measure, plot=plot, summary=summary, check=check_reach_of,
                      task="throw", commands=(1,))


if __name__ == "__main__":
    sys.exit(main())
