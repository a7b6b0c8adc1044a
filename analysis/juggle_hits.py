"""Consecutive hits before the ball leaves the paddle (issue 19; Aboaf, Drucker and Atkeson 1989),
without learning and with each learner of diagrams.learn, over seeds, and each juggle's true
apex error and landing point hit by hit.

    python -m analysis.juggle_hits [--out docs/figures] [--seeds 20] [--hits 200] [--quick]
                                   [--scenario NAME_OR_FILE] [--methods none,fixed,...]

Writes OUT/NAME.png, OUT/NAME.json (every plotted number) and OUT/NAME.hits.jsonl.gz (every
hit as it lands), NAME ``juggle_hits`` for the default scenario (juggle.yaml) and
``juggle_hits-STEM`` for another (STEM its file's name without ``.yaml``), so that a study of
another scenario never replaces the default's in the same folder. A juggle is ``learn(task, METHOD,
stop_rule="never", divergence_window=0, stall_window=0)``: it runs its budget or until the ball leaves.
"The true error" of hit n is the monitor's: the apex the ball truly reached above the impact
plane against p_d, and where it truly came down (read at the next hit) from the paddle's centre.
"""

from __future__ import annotations

import json
import pathlib
import sys
import time

import numpy as np

from diagrams.cli import OneLineParser, int_in, raise_if_terminated, run_program
from diagrams.cli import seed as seed_type
from diagrams.juggle_scenario import DEFAULT_JUGGLE_SCENARIO, load_juggle_scenario
from diagrams.juggle_task import JUGGLE_LEARNERS, JuggleTask, juggle_learner
from diagrams.learn import METHODS, learn
from diagrams.outputs import check_output_folder, writing
from diagrams.results import ThrowLog
from diagrams.scenario import scenario_path

PROG = "python -m analysis.juggle_hits"
NAME = "juggle_hits"
METHOD_NAMES = ["none"] + [m for m in METHODS if m != "modular"] + list(JUGGLE_LEARNERS)
SETTLE = 20  # the RMS true errors are over the hits after this one


def study_name(scenario: str | None) -> str:
    """The outputs' NAME: ``juggle_hits`` for the default scenario, ``juggle_hits-STEM`` else."""
    default = scenario_path(DEFAULT_JUGGLE_SCENARIO).resolve()
    if scenario is None or scenario_path(scenario).resolve() == default:
        return NAME
    return f"{NAME}-{scenario_path(scenario).stem}"


def true_errors(throws, p_d) -> dict:
    """Per hit: the true apex error [m] and the true landing point (x, y) [m] (None: unknown)."""
    apex, landing = [], []
    for n, r in enumerate(throws):
        if r.status != "hit":
            break
        apex.append(None if r.apex_true is None else float(r.apex_true - p_d[0]))
        nxt = throws[n + 1].incoming_landing_true if n + 1 < len(throws) else None
        landing.append(None if nxt is None else [float(v) for v in nxt])
    return dict(apex=apex, landing=landing)


def _rms(values) -> float | None:
    v = [x for x in values if x is not None]
    return float(np.sqrt(np.mean(np.square(v)))) if v else None


def juggle(task, method: str, *, hits: int, seed: int, log) -> dict:
    def on_throw(record, result):
        log.write(dict(method=method, seed0=seed, n=record.n, **result.to_json()))
        raise_if_terminated()

    t0 = time.perf_counter()
    session = learn(task, juggle_learner(task, method), max_throws=hits, seed=seed, stop_rule="never",
                    divergence_window=0, stall_window=0, on_throw=on_throw)
    wall = time.perf_counter() - t0
    consecutive = sum(1 for r in session.throws if r.status == "hit")
    errors = true_errors(session.throws, task.p_d)
    late_land = [None if x is None else float(np.hypot(*x)) for x in errors["landing"][SETTLE:]]
    return dict(method=method, seed=seed, consecutive_hits=consecutive,
                stop_reason=session.result.stop_reason, message=session.result.message,
                wall_s=wall, simulated_s=float(task.context.get_time()),
                apex_true_error=errors["apex"], landing_true=errors["landing"],
                apex_rms_after=_rms(errors["apex"][SETTLE:]), landing_rms_after=_rms(late_land))
    # each hit's measured e is in the hits log (OUT/juggle_hits.hits.jsonl.gz), not here


def measure(args, log) -> dict:
    scenario = load_juggle_scenario(args.scenario)
    task = JuggleTask(scenario)
    runs = []
    for method in args.methods:
        for k in range(args.seeds):
            run = juggle(task, method, hits=args.hits, seed=args.seed + 1000 * k, log=log)
            runs.append(run)
            print(f"{method:>10} seed {run['seed']:>6}: {run['consecutive_hits']:>4} hits "
                  f"({run['stop_reason']}), {run['wall_s']:.1f} s", file=sys.stderr, flush=True)
    summary = {}
    for method in args.methods:
        mine = [r for r in runs if r["method"] == method]
        hits = [r["consecutive_hits"] for r in mine]
        apex = [r["apex_rms_after"] for r in mine if r["apex_rms_after"] is not None]
        land = [r["landing_rms_after"] for r in mine if r["landing_rms_after"] is not None]
        summary[method] = dict(median_hits=float(np.median(hits)), min_hits=int(min(hits)),
                               budget_reached=sum(h >= args.hits for h in hits), seeds=len(hits),
                               median_apex_rms_after_m=float(np.median(apex)) if apex else None,
                               median_landing_rms_after_m=float(np.median(land)) if land else None)
    return dict(scenario=scenario.name, hits_budget=args.hits, seeds=args.seeds, seed=args.seed,
                settle=SETTLE, p_d=[float(x) for x in task.p_d], summary=summary, runs=runs)


def best_learner(summary: dict, learners: list[str]) -> str:
    """The learner with the most hits (the median), then the most juggles that reached the
    budget (a median of 200 hits may hide 6 of 20 dropped), then the smallest landing error."""
    return max(learners, key=lambda m: (summary[m]["median_hits"], summary[m]["budget_reached"],
                                        -(summary[m]["median_landing_rms_after_m"] or np.inf)))


def plot(data: dict, path: pathlib.Path) -> None:
    import matplotlib.pyplot as plt

    methods = list(data["summary"])
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    ax = axes[0]
    for i, m in enumerate(methods):
        hits = [r["consecutive_hits"] for r in data["runs"] if r["method"] == m]
        ax.scatter(np.full(len(hits), i) + np.linspace(-0.2, 0.2, len(hits)), hits, s=12)
        ax.hlines(np.median(hits), i - 0.3, i + 0.3, color="k")
    ax.set_xticks(range(len(methods)), methods, rotation=30)
    ax.set_yscale("log")
    ax.set_ylabel("consecutive hits (budget %d)" % data["hits_budget"])
    ax.set_title("hits before the ball leaves the paddle")
    learners = [m for m in methods if m != "none"] or methods
    best = best_learner(data["summary"], learners)
    for m, colour in (("none", "tab:red"), (best, "tab:blue")):
        for r in [r for r in data["runs"] if r["method"] == m][:5]:
            apex = [np.nan if a is None else a * 100 for a in r["apex_true_error"]]
            first = r["seed"] == data["seed"]
            axes[1].plot(apex, color=colour, lw=0.8, alpha=0.7, label=m if first else None)
            land = np.array([x for x in r["landing_true"] if x is not None]).reshape(-1, 2) * 100
            axes[2].scatter(land[:, 0], land[:, 1], s=4, color=colour, alpha=0.5,
                            label=m if first else None)
    axes[1].set_xlabel("hit n")
    axes[1].set_ylabel("true apex error [cm]")
    axes[1].set_title("the apex, hit by hit (5 seeds)")
    axes[1].legend()
    axes[2].add_patch(plt.Rectangle((-15, -15), 30, 30, fill=False, color="grey"))
    axes[2].set_aspect("equal")
    axes[2].set_xlabel("x [cm]")
    axes[2].set_ylabel("y [cm]")
    axes[2].set_title("where the ball truly came down (the 30 cm paddle)")
    axes[2].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _main(argv) -> int:
    p = OneLineParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument("--out", default="out", help="output folder (default out/)")
    p.add_argument("--scenario", default=None, help="a juggle scenario (default juggle.yaml)")
    p.add_argument("--seed", type=seed_type, default=0, help="seed of the first juggle (then +1000 each)")
    p.add_argument("--seeds", type=int_in(1, 100), default=None, help="juggles per method (default 20)")
    p.add_argument("--hits", type=int_in(1, 1000), default=None, help="the budget (default 200)")
    p.add_argument("--methods", default=",".join(METHOD_NAMES),
                   help=f"comma-separated, of {', '.join(METHOD_NAMES)}")
    p.add_argument("--quick", action="store_true", help="2 seeds of 25 hits")
    args = p.parse_args(argv)
    args.methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    unknown = [m for m in args.methods if m not in METHOD_NAMES]
    if unknown or not args.methods:
        p.error(f"--methods: unknown {', '.join(unknown) or '(none given)'}; use {', '.join(METHOD_NAMES)}")
    args.seeds = args.seeds or (2 if args.quick else 20)
    args.hits = args.hits or (25 if args.quick else 200)
    if args.seed + 1000 * (args.seeds - 1) + args.hits > 2**32 - 1:
        p.error("the seeds would pass 2^32 - 1")
    load_juggle_scenario(args.scenario)  # a bad scenario is refused before any juggle
    out = check_output_folder(args.out, "--out")
    name = study_name(args.scenario)
    with ThrowLog(out / f"{name}.hits.jsonl.gz", replace=True) as log:
        data = measure(args, log)
    with writing(out / f"{name}.json", out / f"{name}.png") as (json_temp, png_temp):
        json_temp.write_text(json.dumps(data, separators=(",", ":"), allow_nan=False) + "\n",
                             encoding="utf-8")
        plot(data, png_temp)
    print(f"wrote {out / (name + '.png')} and {out / (name + '.json')}")
    def cm(x):
        return "—" if x is None else f"{100 * x:.1f} cm"

    for m, s in data["summary"].items():
        print(f"{m:>10}: median {s['median_hits']:.0f} hits, {s['budget_reached']}/{s['seeds']} reached "
              f"{data['hits_budget']}; RMS true apex error after hit {SETTLE} "
              f"{cm(s['median_apex_rms_after_m'])}, landing {cm(s['median_landing_rms_after_m'])}")
    return 0


def main(argv=None) -> int:
    return run_program(lambda: _main(argv), prog=PROG)


if __name__ == "__main__":
    sys.exit(main())
