"""The memo's learners against what a practitioner would pick today, on the same attempts.

    python -m analysis.peers [--case throw|aim|juggle] [--out DIR] [--scenario NAME_OR_FILE]
                             [--seeds K] [--rl-episodes N] [--workers N] [--quick]

One case a run, each a figure of its own (OUT/peers-CASE.png, .json and its log):
``throw`` (m = 1, the default scenario ``paper``), ``aim`` (m = 2: the same scenario with
``target.commands: 2`` and the target ``AIM_LATERAL`` to the side, as ``analysis.aim_2d``
aims) and ``juggle`` (m = 3, ``juggle.yaml``). Every method sees the same seeds and camera
draws: session k has base seed ``seed + SPACING·k`` (throws: 0, 100, …, 1900; the juggle: 0,
1000, …, 19000, as ``analysis.juggle_hits``) and its attempt n the seed base + n.

The methods: the project's learners (``LEARNERS``, through ``diagrams.learn.learn`` with its
defaults except the stop rule "never", so every session runs its whole budget and the attempts
to a true 2 cm can be counted; the attempt at which the default stop rule would have declared
is replayed by ``systems.learners.sessions.first_declared``) and the peers of
``diagrams.peers`` that take the task's m, on the same budget (12 throws, 200 hits). On the
juggle, with ``--rl-episodes N`` > 0 (and the ``rl`` extra installed), a Stable-Baselines3 SAC
agent is trained through ``gymnasium.make("diagrams.gym_env:TaskLevel/Juggle-v0")`` for N
episodes (one hit from a fresh drop each; every one an attempt, logged), then its policy
(c = π(context)) juggles the same sessions as the others.

Measured per method: the attempts to a TRUE 2 cm (the first attempt whose true miss, the
monitor's, not the reading, is within 2 cm in every component: the throw's hit height and
lateral point, the juggle's true apex), their median and 90th percentile over the sessions (a
session that never gets there counts as beyond the budget) and the sessions that never get
there; for the juggle the hits kept and the true apex and landing RMS after hit ``SETTLE``; the
seconds per attempt inside ``task.attempt`` and in the method's own work.
"""

from __future__ import annotations

import argparse
import copy
import math
import pathlib
import sys
import time
from typing import Optional

import numpy as np
from matplotlib.figure import Figure

from analysis.shared.measures import cm, first_within, percentile_or_none
from analysis.shared.runner import (
    add_seeds_option,
    command_line,
    expect_throws,
    figure_parser,
    run_figure,
    save_png,
)
from diagrams.batch import run_many, unlogged
from diagrams.cli import int_in
from diagrams.learn import TOLERANCE, check_seeds, learn, make_learner, session_defaults, task_spec
from diagrams.peers import PEERS, peers_for, run_peer
from systems.learners.sessions import DEFAULT_STOP_RULE, first_declared, stop_rule_of

PROG = "python -m analysis.peers"
# The project's learners in the study; extend the list to add one (a name diagrams.learn takes).
LEARNERS = ["fixed", "refined", "local", "planned"]
AIM_LATERAL = 0.3  # [m]: the m = 2 target's lateral point (analysis.aim_2d's default)
SETTLE = 20  # the juggle's RMS is taken after this many hits (analysis.juggle_hits's SETTLE)
CASES = {
    # case: task, budget, session spacing, search reach [p's units], quick budget
    "throw": dict(task="throw", m=1, budget=12, spacing=100, reach=2.0, quick_budget=6),
    "aim": dict(task="throw", m=2, budget=12, spacing=100, reach=2.0, quick_budget=6),
    "juggle": dict(task="juggle", m=3, budget=200, spacing=1000, reach=0.2, quick_budget=25),
}
SEEDS, QUICK_SEEDS = 20, 2
RL_EPISODES, QUICK_RL_EPISODES = 500, 20
RL_WINDOW = 20  # the RL agent's training is judged by the RMS of its last RL_WINDOW episodes
FIGSIZE, DPI = (11.0, 7.0), 100


# ---------------------------------------------------------------------------------------
# One session (in a worker)
# ---------------------------------------------------------------------------------------
class _Timed:
    """The task, with the seconds spent inside ``attempt`` and ``begin`` counted."""

    def __init__(self, task):
        self._task, self.sim_s = task, 0.0

    def __getattr__(self, name):
        return getattr(self._task, name)

    def begin(self, **kwargs):
        t0 = time.perf_counter()
        try:
            return self._task.begin(**kwargs)
        finally:
            self.sim_s += time.perf_counter() - t0

    def attempt(self, c, **kwargs):
        t0 = time.perf_counter()
        try:
            return self._task.attempt(c, **kwargs)
        finally:
            self.sim_s += time.perf_counter() - t0


def true_errors(results, task_name: str) -> list[Optional[float]]:
    """Each attempt's true miss, the largest |component| [m] (None: nothing truly measured):
    the throw's hit height (and lateral point, m = 2) against the target, the juggle's true
    apex against p_d; for the juggle only the hits before the ball was lost."""
    out: list[Optional[float]] = []
    for r in results:
        j = r.to_json()
        if task_name == "juggle":
            if j["status"] != "hit":
                break
            apex = j.get("apex_true_m")
            out.append(None if apex is None else abs(apex - j["p_d"][0]))
            continue
        h = j.get("hit_height_true_m")
        if h is None:
            out.append(None)
            continue
        miss = abs(h - j["target_height_m"])
        if j.get("target_lateral_m") is not None:
            lat = j.get("hit_lateral_true_m")
            miss = math.inf if lat is None else max(miss, abs(lat - j["target_lateral_m"]))
        out.append(miss if math.isfinite(miss) else None)
    return out


def juggle_measures(results) -> dict:
    """The hits kept and the true apex and landing RMS after hit SETTLE [m]."""
    apex, land = [], []
    for n, r in enumerate(results):
        if r.status != "hit":
            break
        if n >= SETTLE:
            if r.apex_true is not None:
                apex.append(float(r.apex_true - r.p_d[0]))
            nxt = results[n + 1].incoming_landing_true if n + 1 < len(results) else None
            if nxt is not None:
                land.append(float(np.hypot(*nxt)))
    hits = sum(1 for r in results if r.status == "hit")

    def rms(v):
        return float(np.sqrt(np.mean(np.square(v)))) if v else None

    return dict(hits=hits, apex_rms_after_m=rms(apex), landing_rms_after_m=rms(land))


def session(task, job) -> dict:
    """One session of a job (method, kind, seed, budget, reach, policy) on the worker's task:
    its record, every attempt written to the batch's log as (method, seed0, n, the result)."""
    bare, log = unlogged(task)
    return _row(bare, job, log)


def _policy_row(task, job, log) -> dict:
    return _row(task, job, log)


def _row(bare, job, log) -> dict:
    method, kind, seed, budget = job["method"], job["kind"], job["seed"], job["budget"]
    timed = _Timed(bare)
    scenario_name = bare.scenario.name

    def on_attempt(record, result):
        if log is not None:
            log.write(dict(method=method, seed0=seed, n=record.n, scenario=scenario_name,
                           **result.to_json()))

    t0 = time.perf_counter()
    declared = None
    if kind == "learner":
        # the whole budget: no stop rule, no stall or divergence stop (in the committed runs
        # neither fired: every learner's session there ran its budget or lost its ball)
        s = learn(timed, method, seed=seed, max_attempts=budget, stop_rule="never",
                  stall_window=0, divergence_window=0, on_attempt=on_attempt)
        default = session_defaults(bare)["stop_rule"]
        if default != "never":
            rule = stop_rule_of(default, sigma=bare.sigma)
            at = first_declared(rule, s.result.history, TOLERANCE,
                                make_learner=lambda: make_learner(bare, method))
            declared = None if at is None else at + 1
    elif kind == "policy":
        s = _policy_session(timed, job, on_attempt)
    else:
        s = run_peer(timed, method, seed=seed, max_attempts=budget, reach=job["reach"],
                     on_attempt=on_attempt)
    wall = time.perf_counter() - t0
    name = task_spec(bare).name
    misses = true_errors(s.attempts, name)
    row = dict(method=method, kind=kind, seed=seed, attempts=len(s.attempts),
               stop_reason=s.result.stop_reason, first_true_success=first_within(misses, TOLERANCE),
               declared_at=declared, true_miss_cm=[cm(x) for x in misses],
               sim_s=timed.sim_s, own_s=max(wall - timed.sim_s, 0.0))
    if name == "juggle":
        row.update(juggle_measures(s.attempts))
    return row


def _policy_session(task, job, on_attempt):
    """A session of a trained policy: c_n = π(context_n), deterministic, the budget's attempts
    (until the task cannot go on)."""
    from diagrams.learn import Session
    from systems.learners.protocols import as_outcome
    from systems.learners.sessions import AttemptRecord, SessionResult

    policy = job["policy"]
    p_d = np.asarray(task.p_d, dtype=float)
    context = task.begin(seed=job["seed"])
    results, history, stop = [], [], "budget"
    for n in range(job["budget"]):
        c = np.asarray(policy(np.asarray(context, dtype=np.float64)), dtype=float).reshape(-1)
        result = task.attempt(c, seed=job["seed"] + n)
        out = as_outcome(result)
        e = None if out.p is None else out.p - p_d
        record = AttemptRecord(n=n, c=c, p=out.p, e=e, delta=None, status=out.status,
                               rule="policy", error_norm=None if e is None else float(np.max(np.abs(e))))
        results.append(result)
        history.append(record)
        on_attempt(record, result)
        if out.final:
            stop = "final"
            break
        context = out.context if out.context is not None else context
    return Session(method=job["method"], attempts=results,
                   result=SessionResult(method=job["method"], tolerance=TOLERANCE, p_d=p_d,
                                        converged_at=None, stop_reason=stop, history=history))


# ---------------------------------------------------------------------------------------
# The RL agent (juggle)
# ---------------------------------------------------------------------------------------
def train_rl(scenario, episodes: int, seed: int, log, *, session_length: int) -> dict:
    """The juggle's SAC agent (``diagrams.rl.train_sac``), each training episode logged as it
    lands (method "sac-training"): its record, with the trained ``Training`` under "_training".

    Its episodes are a juggle's hits in turn (``AttemptEnv(continue_session=True)``): each one
    the juggle's next hit, observing the ball the last hit sent up, a new juggle from a drop
    where the ball was lost or after ``session_length`` hits; so the agent trains on the
    contexts the sessions it is judged on meet (off the paddle, not only off a drop)."""
    from diagrams.rl import train_sac


    def on_episode(n, info):
        result = info["result"]
        if log is not None:
            log.write(dict(method="sac-training", seed0=seed, n=n, scenario=scenario.name,
                           session_seed=info["session_seed"], session_attempt=info["attempt"],
                           **result))

    training = train_sac("juggle", scenario, episodes=episodes, seed=seed, on_episode=on_episode,
                         env_options=dict(continue_session=True, session_length=session_length))
    errors = []
    for info in training.episodes:
        r = info["result"]
        apex = r.get("apex_true_m")
        errors.append(None if r["status"] != "hit" or apex is None else abs(apex - r["p_d"][0]))
    return dict(episodes=episodes, algorithm="SAC (stable-baselines3), MlpPolicy, its defaults "
                "but learning_starts", env_id="diagrams.gym_env:TaskLevel/Juggle-v0",
                episodes_are=f"a juggle's hits in turn (continue_session), a new juggle from a "
                f"drop where the ball was lost or after {session_length} hits",
                juggles_begun=sum(info["attempt"] == 0 for info in training.episodes),
                longest_juggle=1 + max(info["attempt"] for info in training.episodes),
                apex_true_error_m=errors, first_true_success=first_within(errors, TOLERANCE),
                hits=sum(e is not None for e in errors),
                last_window_rms_m=_window_rms(errors[-RL_WINDOW:]),
                last_window_median_m=percentile_or_none(
                    [e for e in errors[-RL_WINDOW:] if e is not None], 50),
                last_window_lost=sum(e is None for e in errors[-RL_WINDOW:]),
                env_s_per_episode=training.env_s / episodes, own_s_per_episode=training.own_s / episodes,
                _training=training)


def _window_rms(errors) -> Optional[float]:
    if not errors or any(e is None for e in errors):
        return None
    return float(math.sqrt(np.mean(np.square(errors))))


# ---------------------------------------------------------------------------------------
# Measuring
# ---------------------------------------------------------------------------------------
def case_of(argv) -> str:
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--case", default="throw")
    known, _ = pre.parse_known_args(argv)
    return known.case if known.case in CASES else "throw"


def case_scenario(case: str, scenario):
    """The case's scenario: the m = 2 throw aims AIM_LATERAL to the side."""
    if case != "aim" or scenario.target.commands == 2:
        return scenario
    s = copy.deepcopy(scenario)
    s.target.commands, s.target.lateral = 2, AIM_LATERAL
    return s


def settings(args) -> dict:
    case = CASES[args.case]
    seeds = args.seeds or (QUICK_SEEDS if args.quick else SEEDS)
    budget = case["quick_budget"] if args.quick else case["budget"]
    return dict(seeds=seeds, budget=budget,
                bases=[args.seed + case["spacing"] * k for k in range(seeds)])


def check(args, scenario) -> None:
    case = CASES[args.case]
    s = settings(args)
    check_seeds(s["bases"][-1], s["budget"])
    m = case["m"]
    if args.case == "aim":
        m = 2
    elif args.case == "throw" and scenario.target.commands != 1:
        raise ValueError("--case throw studies the m = 1 throw; this scenario has m = 2 (--case aim)")
    if args.rl_episodes and args.case != "juggle":
        raise ValueError("--rl-episodes: the RL agent is trained on the juggle only (--case juggle)")
    every = LEARNERS + peers_for(m)
    args.methods_given = args.methods is not None
    if args.methods is None:
        args.methods = every
        _check_installed(args.methods)
        return
    asked = [x.strip() for x in args.methods.split(",") if x.strip()]
    unknown = [x for x in asked if x not in every]
    if unknown or not asked or len(set(asked)) != len(asked):
        raise ValueError(f"--methods: {', '.join(unknown) or 'none or one twice'}; for m = {m}: "
                         f"{', '.join(every)}, each once")
    args.methods = [x for x in every if x in asked]
    _check_installed(args.methods)


def _check_installed(methods) -> None:
    """ValueError (so: one line, exit 2) for a peer whose library is not installed."""
    for m in methods:
        if m in PEERS:
            try:
                PEERS[m].check_installed()
            except ImportError as e:
                raise ValueError(str(e)) from None


def measure(args, scenario, log) -> dict:
    case = CASES[args.case]
    scenario = case_scenario(args.case, scenario)
    s = settings(args)
    jobs = [dict(method=m, kind="learner" if m in LEARNERS else "peer", seed=b,
                 budget=s["budget"], reach=case["reach"]) for m in args.methods for b in s["bases"]]
    expect_throws(log, len(jobs) * s["budget"])
    started = time.monotonic()
    training = None
    if args.case == "juggle" and args.rl_episodes:
        training = train_rl(scenario, args.rl_episodes, args.seed, log, session_length=s["budget"])
    rows = run_many(session, [(scenario, job) for job in jobs], workers=args.pool, log=log)
    if training is not None:  # the trained policy, in this process (torch's modules stay here)
        trained = training.pop("_training")
        task = task_spec(case["task"]).make_task(scenario)
        for b in s["bases"]:
            job = dict(method="sac", kind="policy", seed=b, budget=s["budget"], policy=trained.policy)
            rows.append(_policy_row(task, job, log))
        args.methods = args.methods + ["sac"]
    print(f"{len(rows)} sessions in {time.monotonic() - started:.0f} s", file=sys.stderr)
    summary = {m: summarise([r for r in rows if r["method"] == m], s["budget"], args.case)
               for m in args.methods}
    learners = [m for m in args.methods if m in LEARNERS]
    best = min(learners, key=lambda m: _rank(summary[m])) if learners else None
    if training is not None:
        target = None if best is None else summary[best].get("median_apex_rms_after_m")
        training["matched_at"] = _matched(training["apex_true_error_m"], target)
        training["best_learner_apex_rms_m"] = target
    return dict(
        figure="the memo's learners against today's peers, on the same attempts",
        case=args.case, task=case["task"], m=case["m"] if args.case != "aim" else 2,
        scenario=scenario.name,
        **({"flight_model": scenario.simulation.flight_model} if case["task"] == "throw" else {}),
        command=command_line(PROG, args) + f" --case {args.case}"
        + (f" --rl-episodes {args.rl_episodes}" if args.rl_episodes else "")
        + (f" --methods {','.join(args.methods)}" if args.methods_given else ""),
        quick=bool(args.quick), budget=s["budget"], tolerance_cm=TOLERANCE * 100, seeds=s["bases"],
        attempts_made=sum(r["attempts"] for r in rows)
        + (training["episodes"] if training is not None else 0),
        seed_rule=f"session k: base seed {args.seed} + {case['spacing']} k, attempt n: base + n",
        reach=case["reach"], sigma=float(getattr(scenario.truth, "camera_noise_sigma", 0.0)),
        learners=learners, peers={m: PEERS[m].what for m in args.methods if m in PEERS},
        best_learner=best, default_stop_rule=DEFAULT_STOP_RULE,
        summary=summary, rl_training=training, sessions=rows)


def _rank(s: dict):
    return (s["median_to_true"] if s["median_to_true"] is not None else math.inf, s["never"])


def summarise(rows: list[dict], budget: int, case: str) -> dict:
    """One method's sessions: attempts to a true 2 cm (median, 90th percentile: a session that
    never gets there counts as beyond the budget, so a statistic that falls on one is None),
    sessions that never do, the default stop rule's declarations, the time per attempt."""
    firsts = [r["first_true_success"] for r in rows]
    beyond = [math.inf if f is None else float(f) for f in firsts]
    attempts = sum(r["attempts"] for r in rows)
    declared = [r["declared_at"] for r in rows if r["declared_at"] is not None]
    out = dict(sessions=len(rows), median_to_true=percentile_or_none(beyond, 50),
               p90_to_true=percentile_or_none(beyond, 90),
               never=sum(f is None for f in firsts), attempts=attempts,
               sim_s_per_attempt=sum(r["sim_s"] for r in rows) / attempts if attempts else None,
               own_s_per_attempt=sum(r["own_s"] for r in rows) / attempts if attempts else None,
               declared=len(declared),
               median_declared_at=percentile_or_none([float(d) for d in declared], 50)
               if declared else None,
               stop_reasons={k: sum(r["stop_reason"] == k for r in rows)
                             for k in sorted({r["stop_reason"] for r in rows})})
    if case == "juggle":
        hits = [r["hits"] for r in rows]
        apex = [r["apex_rms_after_m"] for r in rows if r["apex_rms_after_m"] is not None]
        land = [r["landing_rms_after_m"] for r in rows if r["landing_rms_after_m"] is not None]
        out.update(median_hits=float(np.median(hits)), min_hits=int(min(hits)),
                   budget_reached=sum(h >= budget for h in hits),
                   median_apex_rms_after_m=float(np.median(apex)) if apex else None,
                   median_landing_rms_after_m=float(np.median(land)) if land else None)
    return out


def _matched(errors: list, target: Optional[float]) -> Optional[int]:
    """The first training episode (1-based) after which the RMS of the last RL_WINDOW episodes'
    true apex errors (a lost ball counts as missing) is within ``target``; None if none."""
    if target is None:
        return None
    for n in range(RL_WINDOW, len(errors) + 1):
        window = errors[n - RL_WINDOW:n]
        if all(e is not None for e in window) and math.sqrt(np.mean(np.square(window))) <= target:
            return n
    return None


# ---------------------------------------------------------------------------------------
# Plotting
# ---------------------------------------------------------------------------------------
def plot(data: dict, path: pathlib.Path) -> None:
    """Left: each session's attempts to a true 2 cm by method (beyond the budget: never), the
    median as a bar; right: the seconds per attempt, simulation and the method's own."""
    fig = Figure(figsize=FIGSIZE, layout="constrained")
    ax, bx = fig.subplots(1, 2, width_ratios=[2, 1])
    methods = list(data["summary"])
    budget = data["budget"]
    for i, m in enumerate(methods):
        rows = [r for r in data["sessions"] if r["method"] == m]
        ys = [budget + 1 if r["first_true_success"] is None else r["first_true_success"] for r in rows]
        xs = i + np.linspace(-0.25, 0.25, len(ys)) if len(ys) > 1 else [i]
        colour = "tab:blue" if m in data["learners"] else "tab:orange"
        ax.scatter(xs, ys, s=14, color=colour, alpha=0.7)
        med = data["summary"][m]["median_to_true"]
        ax.hlines(budget + 1 if med is None else med, i - 0.35, i + 0.35, color="k", lw=2)
    ax.axhline(budget + 0.5, color="0.6", ls=":", lw=1)
    ax.set_xticks(range(len(methods)),
                  [f"{m}\nmedian {_fmt(data['summary'][m]['median_to_true'])}\n"
                   f"never {data['summary'][m]['never']}" for m in methods], fontsize=8)
    ax.set_ylabel(f"attempts to a true {data['tolerance_cm']:g} cm (above the dotted line: never "
                  f"in {budget})")
    title = (f"{data['case']} (m = {data['m']}, scenario {data['scenario']}): "
             f"{len(data['seeds'])} sessions a method, the same seeds; blue: the project's learners, "
             f"orange: peers")
    ax.set_title(title, fontsize=9)
    sim = [data["summary"][m]["sim_s_per_attempt"] or 0 for m in methods]
    own = [data["summary"][m]["own_s_per_attempt"] or 0 for m in methods]
    y = np.arange(len(methods))
    bx.barh(y, sim, color="0.6", label="inside task.attempt")
    bx.barh(y, own, left=sim, color="tab:red", label="the method's own")
    bx.set_yticks(y, methods, fontsize=8)
    bx.invert_yaxis()
    bx.set_xlabel("seconds per attempt")
    bx.legend(fontsize=8)
    if data["case"] == "juggle":
        bx.set_title("\n".join(
            f"{m}: {data['summary'][m]['median_hits']:.0f} hits (median), apex RMS "
            f"{_fmt(cm(data['summary'][m]['median_apex_rms_after_m']))} cm" for m in methods),
            fontsize=7)
    save_png(fig, path, dpi=DPI)


def _fmt(x) -> str:
    return "—" if x is None else f"{x:g}" if isinstance(x, (int, float)) and x == int(x) else f"{x:.1f}"


# ---------------------------------------------------------------------------------------
# The program
# ---------------------------------------------------------------------------------------
def make_arg_parser(case: str) -> argparse.ArgumentParser:
    p = figure_parser(PROG, "The memo's learners against today's peers (SciPy's root finders, "
                      "Bayesian optimisation, CMA-ES, an RL agent) on the same attempts.",
                      seed_help="base seed of the first session", workers=True)
    p.add_argument("--case", choices=list(CASES), default="throw",
                   help="throw (m = 1), aim (m = 2) or juggle (default throw)")
    add_seeds_option(p, per="method", default=SEEDS, quick=QUICK_SEEDS, high=100)
    p.add_argument("--methods", default=None,
                   help="comma-separated learners and peers (default: every one that takes the "
                        "case's m: " + ", ".join(LEARNERS) + " and diagrams.peers' own)")
    p.add_argument("--rl-episodes", type=int_in(0, 100000), default=None,
                   help=f"the juggle's SAC agent's training episodes (default {RL_EPISODES}, "
                        f"--quick {QUICK_RL_EPISODES}, where the rl extra is installed; 0: none)")
    return p


def summary(data: dict) -> str:
    parts = []
    for m, s in data["summary"].items():
        part = (f"{m}: median {_fmt(s['median_to_true'])}, p90 {_fmt(s['p90_to_true'])}, "
                f"never {s['never']}/{s['sessions']}")
        if "median_hits" in s:
            part += f", {s['median_hits']:.0f} hits"
        parts.append(part)
    return f"peers {data['case']} ({data['scenario']}, budget {data['budget']}): " + "; ".join(parts)


def _rl_default(args) -> None:
    if args.rl_episodes is None:
        if args.case != "juggle":
            args.rl_episodes = 0
            return
        try:
            import stable_baselines3  # noqa: F401
        except ImportError:
            args.rl_episodes = 0
            print(f"{PROG}: no RL agent: stable-baselines3 is not installed (pip install '.[rl]')",
                  file=sys.stderr)
            return
        args.rl_episodes = QUICK_RL_EPISODES if args.quick else RL_EPISODES


def main(argv=None) -> int:
    case = case_of(sys.argv[1:] if argv is None else argv)

    def checked(args, scenario):
        _rl_default(args)
        check(args, scenario)

    return run_figure(argv, prog=PROG, parser=make_arg_parser(case), name=lambda a: f"peers-{a.case}",
                      measure=measure, plot=plot, summary=summary, check=checked,
                      task=CASES[case]["task"], commands=(1,) if case == "throw" else None)


if __name__ == "__main__":
    sys.exit(main())
