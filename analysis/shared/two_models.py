"""Several learners on two models of one robot (AI Memo 1006, Sec. 3): the shared study.

The scenario's own model (link_length 0.164 m by default) and the "0.40 m model" (the
scenario with model.link_length 0.40 m, whose c0 ≈ 335 ms misses the plate and on which
fixed-model learning oscillates), both with camera noise σ = 1 cm. On each, K sessions of
each learner from base seeds seed, seed + 100, … (throw n of a session on camera seed
base + n; every learner sees the same noise). A session never stops by itself (tolerance 0,
divergence rule off).

Per (model, learner): the throws to the first TRUE miss within ±2 cm (``hit_height_true``,
which the robot never sees) and to the throw from which every true miss stays within ±2 cm
to the budget's end ("settled"), median and 95th percentile over sessions (a session that
never gets there counting as more than the budget: then the percentile is null); the throw at
which the "first" stop rule (a reading within ±2 cm) would have declared success and whether
the true miss there was within ±2 cm; the final throw's true miss; the RMS true miss over
throws RMS_FROM … budget. For a modular learner the fitted modules at its last command
beside the truth there: the release angle and rate the encoders read, the ball's effective
radius (its real release speed over |θ̇|; the flight module's r), and the real link, 0.164 m.

`analysis.modular` and `analysis.local_model` are this study with their learners: a learner
is ``key -> Learner(method, options, label, colour, marker)``, the method one of
``diagrams.learn.METHODS``.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
from typing import NamedTuple

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from analysis.shared.measures import cm, deg, first_within, median_or_none, percentile_or_none, true_misses
from analysis.shared.runner import (
    add_seeds_option,
    command_line,
    expect_throws,
    figure_parser,
    run_figure,
    save_png,
)
from analysis.shared.throw_studies import SharedThrows, provenance, reach
from diagrams.batch import run_many
from diagrams.learn import TOLERANCE, check_seeds, learn, make_learner
from diagrams.logs import AttemptLog, finite_or_none
from diagrams.throw.scenario import Scenario
from diagrams.throw.task import ThrowTask
from sdf.make_arm import LINK_LENGTH  # the real link: shoulder to the hole's centre [m]
from systems.learners.sessions import first_declared

SEED_STRIDE = 100
SIGMA = 0.01  # the camera noise of every session [m]
WRONG_LINK = 0.40  # the "0.40 m model": the link length the model believes [m]
RMS_FROM = 6  # the RMS true miss is over throws RMS_FROM … budget (1-based)
QUICK_THROWS, QUICK_SEEDS = 5, 1  # --quick: sessions of 5 throws, one a model
FIGSIZE, DPI = (11.0, 4.6), 110  # [in], [dots/in]


class Learner(NamedTuple):
    """One learner of a study: ``METHODS[method](model, p_d, **options)``, and its style."""

    method: str
    options: dict
    label: str
    colour: str
    marker: str


def models(scenario: Scenario) -> dict[str, Scenario]:
    """The two models of the robot: the scenario's, and the scenario with a 0.40 m link
    believed (the truth unchanged); both with camera noise SIGMA."""
    noisy = dataclasses.replace(scenario, truth=dataclasses.replace(
        scenario.truth, camera_noise_sigma=SIGMA))
    wrong = dataclasses.replace(noisy, name=f"{scenario.name}, model link {WRONG_LINK:g} m",
                                model=dataclasses.replace(noisy.model, link_length=WRONG_LINK))
    return {"scenario": noisy, "model-0.40": wrong}


def _rms_tail(rows, first: int) -> float | None:
    """RMS true miss over throws first … budget (1-based) pooled over the sessions [cm]."""
    tail = [e for r in rows for e in r["true_error_cm"][first - 1:] if e is not None]
    return finite_or_none(math.sqrt(float(np.mean(np.square(tail))))) if tail else None


# ---------------------------------------------------------------------------------------
# Measuring
# ---------------------------------------------------------------------------------------
def _sessions_of_seed(task: ThrowTask, job: tuple) -> dict:
    """A batch job: every learner's session from one base seed on one model's task, sharing
    throws; {learner: session record}. ``job`` = (model key, seed, budget, ((key, method,
    options), ...))."""
    model_key, seed, budget, specs = job
    shared = SharedThrows(task)
    rows = {}
    for key, method, options in specs:
        learner = make_learner(task, method, **options)
        session = learn(shared, learner, max_attempts=budget, tolerance=0.0, seed=seed,
                        divergence_window=0, stop_rule="first", stall_window=0)
        throws = session.attempts
        true_e = true_misses(throws)
        to_true = first_within(true_e, TOLERANCE)
        # from this throw on, every true miss is within ±2 cm (None: not at the budget's end)
        settled = None
        for i in range(len(true_e), 0, -1):
            if true_e[i - 1] is None or abs(true_e[i - 1]) > TOLERANCE:
                break
            settled = i
        n = first_declared("first", session.result.history, TOLERANCE)
        declared = dict(throws=None if n is None else n + 1,
                        true_abs_miss_cm=None if n is None or true_e[n] is None
                        else cm(abs(true_e[n])))
        row = dict(
            model=model_key, learner=key, seed=seed, stop_reason=session.result.stop_reason,
            command_ms=[t.command * 1e3 for t in throws], seeds=[t.seed for t in throws],
            status=[t.status for t in throws], rule=[r.rule for r in session.result.history],
            error_cm=[cm(t.error) for t in throws], true_error_cm=[cm(e) for e in true_e],
            release_angle_deg=[deg(t.release_angle) for t in throws],
            release_rate_rad_s=[finite_or_none(t.release_rate) if t.release_rate is not None
                                else None for t in throws],
            throws_to_true=to_true, throws_to_settled=settled, declared_first=declared,
            final_true_abs_miss_cm=None if true_e[-1] is None else cm(abs(true_e[-1])))
        if method == "modular":
            last = throws[-1]
            fitted = learner.parameters(last.command)
            truth = dict(
                link_length_m=LINK_LENGTH,
                release_angle_deg=deg(last.release_angle),
                release_rate_rad_s=finite_or_none(last.release_rate)
                if last.release_rate is not None else None,
                effective_radius_m=None if last.release_speed is None or not last.release_rate
                else finite_or_none(last.release_speed / abs(last.release_rate)))
            row["modules"] = dict(fitted=fitted, truth_at_last_command=truth)
        rows[key] = row
    return rows


def measure(args, scenario: Scenario, log: AttemptLog, *, learners: dict[str, Learner],
            budget: int, n_seeds: int, figure: str, title: str, prog: str) -> dict:
    """The study of ``learners`` on the two models, K = n_seeds sessions of budget throws."""
    seeds = [args.seed + SEED_STRIDE * k for k in range(n_seeds)]
    for seed in seeds:
        check_seeds(seed, budget)
    cases = models(scenario)
    specs = tuple((key, spec.method, dict(spec.options)) for key, spec in learners.items())
    jobs = [(sc, (key, seed, budget, specs)) for key, sc in cases.items() for seed in seeds]
    expect_throws(log, len(jobs) * budget * len(learners))
    done = run_many(_sessions_of_seed, jobs, workers=args.pool, log=log)
    sessions = [rows[key] for rows in done for key in learners]

    summary = {}
    for mkey, sc in cases.items():
        summary[mkey] = {}
        for key, spec in learners.items():
            label = spec.label
            rows = [r for r in sessions if r["model"] == mkey and r["learner"] == key]
            to_true = [math.inf if r["throws_to_true"] is None else r["throws_to_true"]
                       for r in rows]
            settled = [math.inf if r["throws_to_settled"] is None else r["throws_to_settled"]
                       for r in rows]
            dec = [r["declared_first"] for r in rows]
            decl = [math.inf if d["throws"] is None else d["throws"] for d in dec]
            k_dec = sum(d["throws"] is not None for d in dec)
            k_false = sum(d["throws"] is not None and (d["true_abs_miss_cm"] is None
                                                       or d["true_abs_miss_cm"] > TOLERANCE * 100)
                          for d in dec)
            s = dict(
                label=label, sessions=len(rows),
                median_throws_to_true=percentile_or_none(to_true, 50),
                p95_throws_to_true=percentile_or_none(to_true, 95),
                reached_true=sum(r["throws_to_true"] is not None for r in rows),
                median_throws_to_settled=percentile_or_none(settled, 50),
                p95_throws_to_settled=percentile_or_none(settled, 95),
                settled=sum(r["throws_to_settled"] is not None for r in rows),
                median_throws_to_declared=percentile_or_none(decl, 50),
                p95_throws_to_declared=percentile_or_none(decl, 95),
                declared=k_dec, false_declared=k_false,
                median_final_true_abs_miss_cm=median_or_none(r["final_true_abs_miss_cm"] for r in rows),
                max_final_true_abs_miss_cm=max((r["final_true_abs_miss_cm"] for r in rows
                                                if r["final_true_abs_miss_cm"] is not None),
                                               default=None),
                final_misses=sum(r["final_true_abs_miss_cm"] is None for r in rows),
                rms_true_miss_cm=_rms_tail(rows, min(RMS_FROM, budget)))
            if spec.method == "modular":
                fit = [r["modules"]["fitted"] for r in rows]
                tru = [r["modules"]["truth_at_last_command"] for r in rows]
                s["modules"] = dict(
                    model_link_length_m=sc.model.link_length,
                    model_release_angle_deg=sc.model.release_angle_deg,
                    real_link_length_m=LINK_LENGTH,
                    median_fitted_r_m=median_or_none(f["r_m"] for f in fit),
                    median_effective_radius_m=median_or_none(t["effective_radius_m"] for t in tru),
                    median_fitted_release_angle_deg=median_or_none(f["release_angle_deg"] for f in fit),
                    median_real_release_angle_deg=median_or_none(t["release_angle_deg"] for t in tru),
                    median_fitted_release_rate_rad_s=median_or_none(f["release_rate_rad_s"]
                                                             for f in fit),
                    median_real_release_rate_rad_s=median_or_none(t["release_rate_rad_s"] for t in tru))
            summary[mkey][key] = s
    return dict(
        figure=figure, title=title, **provenance(args, scenario),
        command=command_line(prog, args), throw_budget=budget, seeds=seeds,
        learners={key: spec._asdict() for key, spec in learners.items()},
        rms_throws=[min(RMS_FROM, budget), budget],
        camera_noise_sigma_cm=SIGMA * 100, real_link_length_m=LINK_LENGTH, tolerance_cm=TOLERANCE * 100,
        target_height_m=scenario.target.height,
        models={k: dict(name=sc.name, link_length_m=sc.model.link_length,
                        release_angle_deg=sc.model.release_angle_deg)
                for k, sc in cases.items()},
        throws_made=sum(len(r["command_ms"]) for r in sessions),
        notes=[
            "Sessions never stop by themselves (tolerance 0, no divergence rule); "
            "throws_to_true is the first throw whose true miss (hit_height_true, never seen "
            "by the robot) is within ±2 cm; declared_first replays the readings with the "
            "'first' stop rule (a reading within ±2 cm).",
            "throws_to_settled: the throw from which every true miss to the budget's end is "
            "within ±2 cm (null: the last one is not).",
            "median/p95 are over sessions, a session that never gets there counting as more "
            "than the budget (null when the percentile falls there).",
            "modules: the modular learner's fit at its last command (systems.learners.modular: the "
            "arm's release angle and rate, the flight's radius r) beside the truth there "
            "(the encoders' release and the ball's real release speed over |θ̇|, which the "
            "learner never sees).",
        ],
        summary=summary, sessions=sessions)


# ---------------------------------------------------------------------------------------
# Plotting
# ---------------------------------------------------------------------------------------
def plot(data: dict, path: pathlib.Path) -> None:
    fig = Figure(figsize=FIGSIZE, layout="constrained")
    axes = fig.subplots(1, len(data["models"]), sharey=True)
    budget = data["throw_budget"]
    floor = 0.05  # |miss| drawn at least this [cm] on the log axis
    for ax, (mkey, m) in zip(np.atleast_1d(axes), data["models"].items()):
        for key, spec in data["learners"].items():
            label, col, marker = spec["label"], spec["colour"], spec["marker"]
            rows = [r for r in data["sessions"] if r["model"] == mkey and r["learner"] == key]
            grid = np.full((len(rows), budget), np.nan)
            for i, r in enumerate(rows):
                for n, e in enumerate(r["true_error_cm"]):
                    if e is not None:
                        grid[i, n] = max(abs(e), floor)
                ax.plot(np.arange(1, budget + 1), grid[i], color=col, lw=0.5, alpha=0.35)
                missed = [n + 1 for n, e in enumerate(r["true_error_cm"]) if e is None]
                ax.plot(missed, [400.0] * len(missed), ls="none", marker="v", color=col,
                        ms=4, alpha=0.5)
            with np.errstate(all="ignore"):
                med = np.array([np.nanmedian(c) if np.any(np.isfinite(c)) else np.nan
                                for c in grid.T])
            s = data["summary"][mkey][key]
            fmt = lambda x: "—" if x is None else f"{x:g}"  # noqa: E731
            ax.plot(np.arange(1, budget + 1), med, color=col, marker=marker, mfc="none", lw=1.5,
                    label=f"{label}: to ≤2 cm {fmt(s['median_throws_to_true'])} / "
                          f"{fmt(s['p95_throws_to_true'])}, stays {fmt(s['median_throws_to_settled'])}"
                          f" / {fmt(s['p95_throws_to_settled'])} (median / p95)")
        ax.axhline(data["tolerance_cm"], color="tab:green", lw=0.8, ls="--")
        ax.set_yscale("log")
        ax.set_ylim(floor * 0.8, 600)
        ax.set_xlabel("throw n")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_title(f"model link {m['link_length_m']:g} m (the real link "
                     f"{data['real_link_length_m']:g} m)", fontsize=9)
        ax.legend(fontsize=7, loc="upper right")
    np.atleast_1d(axes)[0].set_ylabel("|true miss| [cm] (▼: missed the plate)")
    n = len(data["seeds"])
    fig.suptitle(f"{data['title']}: scenario "
                 f"{data['scenario']}, σ = {data['camera_noise_sigma_cm']:g} cm, {n} "
                 f"session{'s' * (n != 1)} each (thin), median (thick)", fontsize=10)
    save_png(fig, path, dpi=DPI)




def summary(name: str, data: dict) -> str:
    """One line: per model and learner, the throws to a true miss ≤ 2 cm (median/p95)."""
    def num(x):
        return "—" if x is None else format(x, "g")
    parts = []
    for mkey, per in data["summary"].items():
        inner = ", ".join(f"{key} {num(s['median_throws_to_true'])}/{num(s['p95_throws_to_true'])}"
                          f" (settled {num(s['median_throws_to_settled'])})"
                          for key, s in per.items())
        parts.append(f"{mkey}: {inner}")
    return f"{name}: throws to a true miss ≤ 2 cm (median/p95): " + "; ".join(parts)


def main(argv, *, prog: str, name: str, description: str, learners: dict[str, Learner],
         throws: int, seeds: int, figure: str, title: str) -> int:
    """A study script's program: its parser (the figure options and --seeds), measure, plot
    and summary, with ``learners``; ``throws`` and ``seeds`` are its defaults."""
    parser = figure_parser(prog, description, workers=True,
                           seed_help="base camera seed of the first session (session k: "
                                     "seed + 100 k)")
    add_seeds_option(parser, per="model and learner", default=seeds, quick=QUICK_SEEDS)

    def measure_study(args, scenario, log) -> dict:
        return measure(args, scenario, log, learners=learners,
                       budget=QUICK_THROWS if args.quick else throws,
                       n_seeds=args.seeds or (QUICK_SEEDS if args.quick else seeds),
                       figure=figure, title=title, prog=prog)

    def check(args, scenario) -> None:  # before the first throw and the first worker
        budget = QUICK_THROWS if args.quick else throws
        for k in range(args.seeds or (QUICK_SEEDS if args.quick else seeds)):
            check_seeds(args.seed + SEED_STRIDE * k, budget)
        reach(*models(scenario).values())

    return run_figure(argv, prog=prog, parser=parser, name=name, measure=measure_study,
                      plot=plot, summary=lambda data: summary(name.replace("_", " "), data),
                      check=check,
                      task="throw", commands=(1,))
