"""Noise and filtering (AI Memo 1006, Sec. 3): honest stopping and filtering learners.

    python -m analysis.noise_filtering [--out DIR] [--scenario NAME_OR_FILE] [--seed N]
                                       [--seeds K] [--quick] [--workers N] [--dask ADDRESS]

The memo: "it may be useful to filter the measured performance errors or the calculated
command corrections at the cost of reducing the rate of convergence". For each camera noise
σ in {0, 0.5, 1, 2, 3} cm (--quick: {0, 2}) this runs six learners: fixed-model (Eq. 6–9,
gain 1), fixed-model with gain 0.4 on the correction, stochastic approximation (gain 1/k from
the first reading within ±2 cm), a Kalman estimate of the zero-error command
(systems/learners/filtering.py), refined-model learning (Eq. 19–21) and the local model on Ŝ
(systems/learners/local_model.py). Each runs K sessions (default 50, --quick 1; σ = 0 one, since
without noise every seed's session is the same) from base seeds seed,
seed + 100, …, throw n of a session on camera seed base + n (common random numbers: every
learner and σ sees the same unit Gaussians). A session never stops by itself (tolerance 0,
divergence rule off) and makes 20 throws (--quick 6), so that one session answers for every
stop rule: ``systems.learners.sessions.first_declared`` replays it and says at which throw each rule
("first" reading within ±2 cm, the memo's and today's default; "consecutive": two readings in
a row; "filtered": the estimate of the miss from the readings near the last command, widened
by 1.645 standard deviations, within ±2 cm) would have declared success. The true miss at
that throw (the noise-free ``hit_height_true``) says whether the declared success is true.

Per (σ, learner, rule): the declared and true success fractions (95 % Wilson intervals), the
fraction of declared successes that are false, and the throws to declared success (median and
95th percentile over all sessions, a session that never declares counting as more than the
budget: then the percentile is null). Per (σ, learner): the RMS true miss over throws 6–20
(--quick: 4–6) pooled over sessions (95 % interval from the per-session mean squares), beside
the constant-gain theory σ g|J/Ĵ|/sqrt(1 − λ²) (systems/learners/filtering.py; J by a central
difference of two noise-free throws at ±0.5 ms around the σ = 0 Kalman session's last command,
Ĵ from the model) and a Monte Carlo of the same learner on the analytic linear S with that J, Ĵ
and the robot's first error, over the same throws (which keeps the transient the theory leaves
out). Writes DIR/noise_filtering.png, DIR/noise_filtering.json.xz and the throws log; the JSON's
sessions leave out their throws' numbers, which are the log's (``stored``), and ``read_figure``
gives back the whole JSON, every session's throws in it.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import pathlib
import sys

import numpy as np
from matplotlib.figure import Figure

from analysis.shared.measures import cm, first_within, percentile_or_none, true_misses, wilson
from analysis.shared.runner import (
    add_seeds_option,
    command_line,
    expect_throws,
    figure_log_path,
    figure_parser,
    read_figure_json,
    run_figure,
    save_png,
)
from analysis.shared.throw_studies import SharedThrows, check_reach_of, provenance
from diagrams.batch import run_many
from diagrams.learn import TOLERANCE, check_seeds, learn, make_learner
from diagrams.logs import AttemptLog, finite_or_none, read_attempt_log
from diagrams.throw.scenario import Scenario
from diagrams.throw.task import ThrowTask
from systems.learners.filtering import GainLearner, gain_eigenvalue, steady_state_rms
from systems.learners.model_adapters import LinearModel
from systems.learners.sessions import StopRule, first_declared, run_session

PROG = "python -m analysis.noise_filtering"
NAME = "noise_filtering"
SIGMAS_CM, QUICK_SIGMAS_CM = (0.0, 0.5, 1.0, 2.0, 3.0), (0.0, 2.0)
THROWS, QUICK_THROWS = 20, 6
RMS_FROM, QUICK_RMS_FROM = 6, 4  # the RMS true miss is over throws RMS_FROM … budget (1-based)
SEEDS, QUICK_SEEDS = 50, 1
SEED_STRIDE = 100
GAIN = 0.4  # the fixed-gain learner's g: RMS = σ sqrt(a/(2 − a)) ≤ σ/2 for a = g J/Ĵ ≤ 0.4
LINEAR_MC_SESSIONS = 2000  # Monte Carlo sessions on the analytic linear S per point
FD_STEP = 5e-4  # the central difference's half step for the robot's local J [s]
FIGSIZE, DPI = (11.0, 8.0), 110  # [in], [dots/in]

# key -> (method, learner options, label, marker, constant gain or None)
LEARNERS = {
    "fixed": ("fixed", {}, "fixed-model (g = 1)", "s", 1.0),
    "fixed_gain": ("fixed_gain", {"gain": GAIN}, f"fixed-model, gain {GAIN:g}", "D", GAIN),
    "stochastic": ("stochastic", {}, "stochastic approximation (1/k)", "v", None),
    "kalman": ("kalman", {}, "Kalman estimate of c*", "o", None),
    "refined": ("refined", {}, "refined-model (secant, Eq. 19-21)", "^", None),
    "local": ("local", {}, "local model on Ŝ (RLS, ρ = 0.9)", "P", None),
}
COLORS = ("k", "tab:blue", "tab:green", "tab:red", "tab:purple", "tab:orange")
RULES = {"first": "first reading within tolerance", "consecutive": "two readings in a row",
         "filtered": "filtered estimate + 1.645 std"}


def stop_rule(kind: str, sigma: float, budget: int) -> StopRule:
    """The rule; "filtered" averages up to the whole budget's readings near the last command
    (at σ = 3 cm six readings can never certify ±2 cm: 1.645 · 3/√6 > 2)."""
    return StopRule(kind, sigma=sigma, window=budget) if kind == "filtered" else StopRule(kind)


# ---------------------------------------------------------------------------------------
# Measuring
# ---------------------------------------------------------------------------------------
def _sessions_of_seed(task: ThrowTask, job: tuple) -> dict:
    """A batch job: every learner's session from one base seed on one σ's task, sharing
    throws, with each stop rule's declared throw; {learner: session record}."""
    sigma_cm, seed, budget = job
    shared = SharedThrows(task)
    sigma = task.scenario.truth.camera_noise_sigma
    rows = {}
    for key, (method, options, *_) in LEARNERS.items():
        # the stochastic learner's gain falls from the first reading within ±2 cm, not
        # from the sessions' tolerance 0; the Kalman and local learners assume σ
        def make(method=method, options=options):
            return make_learner(task, method, tolerance=TOLERANCE, **options)
        session = learn(shared, make(), max_attempts=budget, tolerance=0.0, seed=seed,
                        divergence_window=0, stop_rule="first", stall_window=0)
        true_e = true_misses(session.attempts)
        declared = {}
        for kind in RULES:
            n = first_declared(stop_rule(kind, sigma, budget), session.result.history,
                               TOLERANCE, make)
            declared[kind] = dict(
                throws=None if n is None else n + 1,
                true_abs_miss_cm=None if n is None or true_e[n] is None else cm(abs(true_e[n])))
        rows[key] = dict(
            sigma_cm=sigma_cm, learner=key, seed=seed, stop_reason=session.result.stop_reason,
            command_ms=[t.command * 1e3 for t in session.attempts],
            seeds=[t.seed for t in session.attempts],
            status=[t.status for t in session.attempts],
            error_cm=[cm(e) for e in session.errors], true_error_cm=[cm(e) for e in true_e],
            true_within=first_within(true_e, TOLERANCE),
            declared=declared)
    return rows


def _local_slope(task: ThrowTask, c: float) -> float:
    """J = dS/dc at c by a central difference of two noise-free throws (any seed)."""
    hi, lo = task.throw(c + FD_STEP, seed=0), task.throw(c - FD_STEP, seed=0)
    if hi.hit_height_true is None or lo.hit_height_true is None:
        raise ValueError(f"no hit near c = {c * 1e3:.1f} ms for the local slope")
    return (hi.hit_height_true - lo.hit_height_true) / (2 * FD_STEP)


def _slope_job(task: ThrowTask, c: float) -> tuple[float, float]:
    """(J by a central difference, the model's Ĵ) at c."""
    return _local_slope(task, c), float(task.model.J_hat(np.array([c]))[0, 0])


def linear_mc(sigma: float, gain: float, J: float, J_hat: float, e0: float, budget: int,
              first: int, sessions: int, seed: int = 0) -> float | None:
    """RMS true miss over throws first … budget (1-based) of `sessions` constant-gain
    sessions on p = p_d + J(c − c*) + σν whose first true miss is e0."""
    rng = np.random.default_rng(seed)
    c_star, c0 = 0.0, -e0 / J  # Ŝ⁻¹(p_d) = c0
    model = LinearModel([[J_hat]], [-J_hat * c0])
    squares = []
    for _ in range(sessions):
        true: list[float] = []

        def S(c, true=true):
            t = J * (float(c[0]) - c_star)
            true.append(t)
            return np.array([t + sigma * rng.standard_normal()])
        run_session(S, GainLearner(model, [0.0], gain=gain), tolerance=-1.0, max_attempts=budget,
                    divergence_window=0, stop_rule="first", stall_window=0)
        squares += [t * t for t in true[first - 1:]]
    return finite_or_none(math.sqrt(float(np.mean(squares)))) if squares else None


def measure(args, scenario: Scenario, log: AttemptLog) -> dict:
    sigmas_cm = QUICK_SIGMAS_CM if args.quick else SIGMAS_CM
    budget = QUICK_THROWS if args.quick else THROWS
    first = QUICK_RMS_FROM if args.quick else RMS_FROM
    n_seeds = args.seeds or (QUICK_SEEDS if args.quick else SEEDS)
    seeds = [args.seed + SEED_STRIDE * k for k in range(n_seeds)]
    for seed in seeds:
        check_seeds(seed, budget)
    noisy = {s: dataclasses.replace(scenario, truth=dataclasses.replace(
        scenario.truth, camera_noise_sigma=s / 100)) for s in sigmas_cm}


    def seeds_of(s):  # without noise every seed's session is the same: one is run
        return seeds if s > 0 else seeds[:1]
    jobs = [(noisy[s], (s, seed, budget)) for s in sigmas_cm for seed in seeds_of(s)]
    expect_throws(log, len(jobs) * budget * len(LEARNERS))
    done = run_many(_sessions_of_seed, jobs, workers=args.pool, log=log)
    by_job = {(s, seed): rows for (_, (s, seed, _)), rows in zip(jobs, done)}
    sessions = [by_job[s, seed][key] for s in sigmas_cm for key in LEARNERS
                for seed in seeds_of(s)]

    # The robot's local J near c*: around the last command of the first noise-free session
    # (σ = 0 if studied, else the lowest σ's Kalman session).
    ref = by_job[sigmas_cm[0], seeds[0]]["kalman"]
    c_ref = ref["command_ms"][-1] / 1e3
    zero = dataclasses.replace(scenario, truth=dataclasses.replace(scenario.truth,
                                                                   camera_noise_sigma=0.0))
    J, J_hat = run_many(_slope_job, [(zero, c_ref)], workers=args.pool, log=log)[0]
    e0 = ref["true_error_cm"][0] / 100

    def of(key, s):
        return [r for r in sessions if r["learner"] == key and r["sigma_cm"] == s]

    summary = {}
    for key, (method, options, label, _marker, gain) in LEARNERS.items():
        per_rule = {}
        for kind in RULES:
            cols = dict(declared=[], declared_ci=[], true=[], true_ci=[], false_of_declared=[],
                        median_throws=[], p95_throws=[])
            for s in sigmas_cm:
                rows = of(key, s)
                n = len(rows)
                dec = [r["declared"][kind] for r in rows]
                k_dec = sum(d["throws"] is not None for d in dec)
                k_true = sum(d["throws"] is not None and d["true_abs_miss_cm"] is not None
                             and d["true_abs_miss_cm"] <= TOLERANCE * 100 for d in dec)
                ts = [math.inf if d["throws"] is None else d["throws"] for d in dec]
                cols["declared"].append(k_dec / n)
                cols["declared_ci"].append(wilson(k_dec, n))
                cols["true"].append(k_true / n)
                cols["true_ci"].append(wilson(k_true, n))
                cols["false_of_declared"].append(None if k_dec == 0 else (k_dec - k_true) / k_dec)
                cols["median_throws"].append(percentile_or_none(ts, 50))
                cols["p95_throws"].append(percentile_or_none(ts, 95))
            per_rule[kind] = cols
        true_median, true_p95 = [], []
        for s in sigmas_cm:
            ts = [math.inf if r["true_within"] is None else r["true_within"] for r in of(key, s)]
            true_median.append(percentile_or_none(ts, 50))
            true_p95.append(percentile_or_none(ts, 95))
        rms, rms_ci, theory, mc = [], [], [], []
        for s in sigmas_cm:
            ms = []
            for r in of(key, s):
                tail = [x / 100 for x in r["true_error_cm"][first - 1:] if x is not None]
                if tail:
                    ms.append(float(np.mean(np.square(tail))))
            if ms:
                m, se = float(np.mean(ms)), float(np.std(ms, ddof=1) / math.sqrt(len(ms))
                                                   if len(ms) > 1 else 0.0)
                rms.append(cm(math.sqrt(m)))
                rms_ci.append([cm(math.sqrt(max(m - 1.96 * se, 0.0))),
                               cm(math.sqrt(m + 1.96 * se))])
            else:
                rms.append(None)
                rms_ci.append([None, None])
            if gain is None:
                theory.append(None)
                mc.append(None)
            else:
                theory.append(cm(steady_state_rms(s / 100, gain, J, J_hat)))
                mc.append(cm(linear_mc(s / 100, gain, J, J_hat, e0, budget, first,
                                        LINEAR_MC_SESSIONS // (10 if args.quick else 1))))
        summary[key] = dict(label=label, method=method, options=options, gain=gain,
                            lambda_=None if gain is None else gain_eigenvalue(gain, J, J_hat),
                            rules=per_rule, true_within_median_throws=true_median,
                            true_within_p95_throws=true_p95, rms_true_miss_cm=rms, rms_true_miss_ci_cm=rms_ci,
                            rms_theory_cm=theory, rms_linear_mc_cm=mc)
    return dict(
        figure="memo Sec. 3: noise and filtering", **provenance(args, scenario),
        command=command_line(PROG, args), throw_budget=budget, rms_throws=[first, budget],
        target_height_m=scenario.target.height, tolerance_cm=TOLERANCE * 100,
        sigmas_cm=list(sigmas_cm), seeds=seeds, rules=RULES, local_J=J, model_J_hat=J_hat,
        J_ratio=J / J_hat, slope_at_command_ms=c_ref * 1e3, first_true_error_cm=cm(e0),
        throws_made=sum(len(r["command_ms"]) for r in sessions),
        notes=[
            "Sessions never stop by themselves (tolerance 0, no divergence rule); each stop "
            "rule's declared throw is found by replaying the session's readings "
            "(systems.learners.sessions.first_declared), so every rule sees the same throws.",
            "σ = 0 has one session a learner: without noise every seed's is the same.",
            "true_within_*_throws: throws up to the first whose true miss is within ±2 cm "
            "(what the robot cannot see; the goal's measure).",
            "true: the throw at which the rule declared success really hit within ±2 cm "
            "(hit_height_true); false_of_declared: the declared successes that were not.",
            "median_throws / p95_throws: over all sessions, a session that never declares "
            "counting as more than the budget (null when the percentile falls there).",
            "rms_theory_cm is the steady state; rms_linear_mc_cm simulates the same "
            "learner on the linear S with the robot's J, Ĵ and first error over the same "
            "throws, so it keeps the transient (λ^n of the first error) the theory drops.",
            "The stochastic and Kalman learners have no constant gain: no theory line.",
        ],
        summary=summary, sessions=sessions)


# ---------------------------------------------------------------------------------------
# The JSON as written: each session's throws are the log's
# ---------------------------------------------------------------------------------------
# A session's per-throw arrays, each a number of one line of the figure's throws log
# (OUT/noise_filtering.throws.jsonl.xz): the written JSON leaves them out, ``read_figure``
# puts them back. The log holds each job's (σ, base seed) simulated throws in the order they
# were made (the learners in turn, a throw their SharedThrows had made once), then the local
# slope's SLOPE_THROWS; a session's throw is a new line of its job or, where it is the same
# throw as an earlier learner's throw n (the same numbers, bit for bit), that learner's. (Two
# throws simulated apart to the same numbers would leave the log a line over: read_figure
# refuses it, as any log that does not hold the sessions' throws line for line.)
PER_THROW = ("command_ms", "seeds", "status", "error_cm", "true_error_cm")
SLOPE_THROWS = 2  # _local_slope's two throws, the log's last lines


def _per_throw(record: dict) -> tuple:
    """A log record's numbers as a session holds them (PER_THROW)."""
    true = record["hit_height_true_m"]
    return (record["command_ms"], record["seed"], record["status"], cm(record["error_m"]),
            None if true is None else cm(true - record["target_height_m"]))


def _jobs(data: dict) -> list[list[dict]]:
    """The sessions, job by job in the order run (σ, then base seed), each job's in the
    learners' order."""
    by = {(r["sigma_cm"], r["learner"], r["seed"]): r for r in data["sessions"]}
    return [[by[s, key, seed] for key in data["summary"]]
            for s in data["sigmas_cm"] for seed in (data["seeds"] if s > 0 else data["seeds"][:1])]


def stored(data: dict) -> dict:
    """The JSON as written: each session's PER_THROW arrays replaced by ``throws`` (how many)
    and ``shared`` ([n, learner]: throw n is that earlier learner's throw n)."""
    lean = {}
    for job in _jobs(data):
        for k, r in enumerate(job):
            shared = []
            for n in range(len(r["command_ms"])):
                mine = json.dumps([r[f][n] for f in PER_THROW])
                earlier = [o["learner"] for o in job[:k] if n < len(o["command_ms"])
                           and json.dumps([o[f][n] for f in PER_THROW]) == mine]
                if earlier:
                    shared.append([n, earlier[0]])
            row = {}
            for key, value in r.items():
                if key == PER_THROW[0]:
                    row.update(throws=len(value), shared=shared)
                elif key not in PER_THROW:
                    row[key] = value
            lean[id(r)] = row
    return dict(data, sessions=[lean[id(r)] for r in data["sessions"]])


def read_figure(folder) -> dict:
    """The study's data as ``measure`` returned it: OUT/noise_filtering.json.xz with each
    session's PER_THROW arrays from the figure's throws log (a JSON that holds them, as
    ``--log`` writes it, is returned as it is). ValueError if the log does not hold the
    sessions' throws."""
    data = read_figure_json(folder, NAME)
    if all(PER_THROW[0] in r for r in data["sessions"]):
        return data
    log = read_attempt_log(figure_log_path(folder, NAME))
    full, at = {}, 0
    for job in _jobs(data):
        lines: dict[tuple[str, int], int] = {}
        for r in job:
            shared = dict((n, learner) for n, learner in r["shared"])
            numbers = []
            for n in range(r["throws"]):
                if n in shared:
                    line = lines[shared[n], n]
                else:
                    line, at = at, at + 1
                if line >= len(log) or log[line]["seed"] != r["seed"] + n:
                    raise ValueError(f"{NAME}: the log does not hold {r['learner']} σ = "
                                     f"{r['sigma_cm']:g} cm seed {r['seed']}'s throw {n}")
                lines[r["learner"], n] = line
                numbers.append(_per_throw(log[line]))
            row = {}
            for key, value in r.items():
                if key == "throws":
                    row.update(zip(PER_THROW, map(list, zip(*numbers)) if numbers
                                          else [[] for _ in PER_THROW]))
                elif key != "shared":
                    row[key] = value
            full[id(r)] = row
    if at + SLOPE_THROWS != len(log):
        raise ValueError(f"{NAME}: the log holds {len(log)} throws, the sessions {at} and the slope "
                         f"{SLOPE_THROWS}")
    return dict(data, sessions=[full[id(r)] for r in data["sessions"]])


# ---------------------------------------------------------------------------------------
# Plotting
# ---------------------------------------------------------------------------------------
def plot(data: dict, path: pathlib.Path) -> None:
    fig = Figure(figsize=FIGSIZE, layout="constrained")
    (ax, bx), (cx, dx) = fig.subplots(2, 2)
    sig = data["sigmas_cm"]
    span = (max(sig) - min(sig)) or 1.0
    colors = dict(zip(LEARNERS, COLORS))
    for i, (key, (_, _, label, marker, gain)) in enumerate(LEARNERS.items()):
        s, col = data["summary"][key], colors[key]
        dxo = (i - (len(LEARNERS) - 1) / 2) * 0.012 * span
        pts = [(x + dxo, y, lo, hi) for x, y, (lo, hi) in
               zip(sig, s["rms_true_miss_cm"], s["rms_true_miss_ci_cm"]) if y is not None]
        if pts:
            x, y, lo, hi = map(np.array, zip(*pts))
            ax.errorbar(x, y, yerr=[y - lo, hi - y], marker=marker, color=col, ls="none",
                        mfc="none", capsize=3, label=f"{label}: robot")
        if gain is not None:
            th = [(x, y) for x, y in zip(sig, s["rms_theory_cm"]) if y is not None]
            if th:
                ax.plot(*zip(*th), color=col, ls="--", lw=1,
                        label=f"theory, λ = {s['lambda_']:.2f}")
            mc = [(x, y) for x, y in zip(sig, s["rms_linear_mc_cm"]) if y is not None]
            if mc:
                ax.plot(*zip(*mc), color=col, ls=":", marker=".", lw=1, label="linear-S MC")
        f = s["rules"]["filtered"]
        med = [(x + dxo, m, p) for x, m, p in zip(sig, f["median_throws"], f["p95_throws"])
               if m is not None]
        tw = [(x + dxo, m) for x, m in zip(sig, s["true_within_median_throws"]) if m is not None]
        if tw:
            bx.plot(*zip(*tw), marker=marker, color=col, ls="--", lw=0.6, ms=3, alpha=0.7)
        if med:
            x, m, p = zip(*med)
            bx.plot(x, m, marker=marker, color=col, mfc="none", ls="-", lw=0.8, label=label)
            pp = [(a, b) for a, b in zip(x, p) if b is not None]
            if pp:
                bx.plot(*zip(*pp), marker=marker, color=col, mfc=col, ls=":", lw=0.8, ms=4)
        for kind, ls in zip(RULES, ("-", "--", ":")):
            fo = [(x, v) for x, v in zip(sig, s["rules"][kind]["false_of_declared"])
                  if v is not None]
            if fo:
                cx.plot(*zip(*fo), marker=marker, color=col, ls=ls, mfc="none", lw=0.9)
            tr = s["rules"][kind]
            lo = [a for a, _ in tr["true_ci"]]
            hi = [b for _, b in tr["true_ci"]]
            if kind == "filtered":
                dx.plot(sig, tr["true"], marker=marker, color=col, mfc="none", label=label)
                dx.fill_between(sig, lo, hi, color=col, alpha=0.12)
            elif kind == "first":
                dx.plot(sig, tr["true"], marker=marker, color=col, mfc="none", ls=":", lw=0.8)
    ax.plot(sig, [0.5 * v for v in sig], color="0.6", lw=0.8, label="goal: 0.5σ")
    ax.set_yscale("log")  # the secant's rare blow-ups span two decades above the others
    ax.set_xlabel(r"camera noise $\sigma$ [cm]")
    ax.set_ylabel(f"RMS true miss, throws {data['rms_throws'][0]}–{data['rms_throws'][1]} [cm]")
    ax.legend(fontsize=6, ncol=2)
    ax.set_title("(a) after convergence: robot (95 % CI), theory, linear-S Monte Carlo",
                 fontsize=9)
    bx.axhline(3, color="0.6", lw=0.8)
    bx.axhline(5, color="0.6", lw=0.8, ls=":")
    bx.text(0.0, 3.1, "goal: median ≤ 3, p95 ≤ 5 (true)", fontsize=6, color="0.4")
    bx.set_xlabel(r"camera noise $\sigma$ [cm]")
    bx.set_ylabel("throws to declared success")
    bx.set_title("(b) 'filtered' stop: median (open), p95 (filled); true ≤ 2 cm: median (--)",
                 fontsize=9)
    if bx.get_legend_handles_labels()[0]:
        bx.legend(fontsize=7)
    else:
        bx.text(0.5, 0.5, "no session declared success", transform=bx.transAxes, ha="center")
    cx.set_xlabel(r"camera noise $\sigma$ [cm]")
    cx.set_ylabel("false declared successes / declared")
    cx.set_ylim(-0.05, 1.05)
    cx.axhline(0.05, color="0.6", lw=0.8)
    cx.set_title("(c) false successes: first (—), two in a row (--), filtered (:)", fontsize=9)
    dx.set_xlabel(r"camera noise $\sigma$ [cm]")
    dx.set_ylabel("true success fraction")
    dx.set_ylim(-0.05, 1.05)
    dx.set_title("(d) true success: filtered (band: 95 % Wilson), first (dotted)", fontsize=9)
    dx.legend(fontsize=7)
    n = len(data["seeds"])
    fig.suptitle(f"Noise and filtering (memo Sec. 3): scenario {data['scenario']}, {n} "
                 f"session{'s' * (n != 1)} a point, budget {data['throw_budget']}, tolerance "
                 f"±{data['tolerance_cm']:g} cm; J/Ĵ = {data['J_ratio']:.2f}", fontsize=10)
    save_png(fig, path, dpi=DPI)


# ---------------------------------------------------------------------------------------
# The program
# ---------------------------------------------------------------------------------------
def make_arg_parser() -> argparse.ArgumentParser:
    p = figure_parser(PROG, "Memo Sec. 3: honest stopping rules and filtering learners "
                      "against camera noise σ.",
                      seed_help="base camera seed of the first session (session k: seed + 100 k)",
                      workers=True)
    add_seeds_option(p, per="σ and learner", default=SEEDS, quick=QUICK_SEEDS)
    return p


def summary(data: dict) -> str:
    def num(x, fmt=".2f"):
        return "—" if x is None else format(x, fmt)
    i = data["sigmas_cm"].index(1.0) if 1.0 in data["sigmas_cm"] else -1
    sg = data["sigmas_cm"][i]
    parts = []
    for key, s in data["summary"].items():
        f = s["rules"]["filtered"]
        parts.append(f"{key}: true ≤ 2 cm median {num(s['true_within_median_throws'][i], 'g')} "
                     f"p95 {num(s['true_within_p95_throws'][i], 'g')}, rms "
                     f"{num(s['rms_true_miss_cm'][i])} cm (theory "
                     f"{num(s['rms_theory_cm'][i])}), filtered median "
                     f"{num(f['median_throws'][i], 'g')} p95 {num(f['p95_throws'][i], 'g')}, "
                     f"false {num(f['false_of_declared'][i])}")
    return f"noise filtering ({data['scenario']}, σ = {sg:g} cm): " + "; ".join(parts)


def main(argv=None) -> int:
    return run_figure(argv, prog=PROG, parser=make_arg_parser(), name=NAME, measure=measure,
                      plot=plot, summary=summary, check=check_reach_of, stored=stored,
                      task="throw", commands=(1,))


if __name__ == "__main__":
    sys.exit(main())
