"""Consecutive hits before the ball leaves the paddle (Aboaf, Drucker and Atkeson 1989),
without learning and with each learner of diagrams.learn, over seeds, and each juggle's true
apex error and landing point hit by hit.

    python -m analysis.juggle_hits [--out docs/figures] [--seeds 20] [--hits 200] [--quick]
                                   [--scenario NAME_OR_FILE] [--methods none,fixed,...]

Writes OUT/NAME.png, OUT/NAME.json and OUT/NAME.hits.jsonl.xz (every hit as it lands:
``HitsLog``, each line without what it can recompute exactly; ``read_hits`` reads every record
back), NAME ``juggle_hits`` for the default scenario (juggle.yaml) and
``juggle_hits-STEM`` for another (STEM its file's name without ``.yaml``), so that a study of
another scenario never replaces the default's in the same folder. The JSON and the log hold
every plotted number once: each run's per-hit true errors are the log's own numbers, which the
JSON does not repeat (``PER_HIT``), and ``read_figure`` puts them back, bit for bit. A juggle
is ``learn(task, METHOD)``, under the juggle's session defaults (stop rule "never", no stall or
divergence rule): it runs its budget or until the ball leaves.
"The true error" of hit n is the monitor's: the apex the ball truly reached above the impact
plane against p_d, and where it truly came down (read at the next hit) from the paddle's centre.
"""

from __future__ import annotations

import json
import pathlib
import sys
import time

import numpy as np

from analysis.shared.runner import figure_json_path, figure_log_path, run_figure, save_png, study_parser
from diagrams.cli import int_in, raise_if_terminated
from diagrams.cli import seed as seed_type
from diagrams.juggle.results import JuggleResult
from diagrams.juggle.scenario import DEFAULT_JUGGLE_SCENARIO
from diagrams.juggle.task import JuggleTask
from diagrams.learn import check_seeds, learn, learner_names
from diagrams.logs import AttemptLog, read_attempt_log, read_json_file
from diagrams.scenario_files import scenario_path

PROG = "python -m analysis.juggle_hits"
NAME = "juggle_hits"
# The juggle's learners (diagrams.learn.learner_names), "none" (no learning) first.
METHOD_NAMES = ["none"] + [m for m in learner_names("juggle") if m != "none"]
SETTLE = 20  # the RMS true errors are over the hits after this one


def study_name(scenario: str | None) -> str:
    """The outputs' NAME: ``juggle_hits`` for the default scenario, ``juggle_hits-STEM`` else."""
    default = scenario_path(DEFAULT_JUGGLE_SCENARIO).resolve()
    if scenario is None or scenario_path(scenario).resolve() == default:
        return NAME
    return f"{NAME}-{scenario_path(scenario).stem}"


def true_errors(throws, p_d) -> dict:
    """Per hit: the true apex error [m] and the true landing point (x, y) [m] (None: unknown)."""
    return _true_errors([(r.status, r.apex_true, r.incoming_landing_true) for r in throws], p_d)


def _true_errors(hits, p_d) -> dict:
    """``true_errors`` of (status, true apex, true incoming landing) per attempt, in order."""
    apex, landing = [], []
    for n, (status, apex_true, _) in enumerate(hits):
        if status != "hit":
            break
        apex.append(None if apex_true is None else float(apex_true - p_d[0]))
        nxt = hits[n + 1][2] if n + 1 < len(hits) else None
        landing.append(None if nxt is None else [float(v) for v in nxt])
    return dict(apex=apex, landing=landing)


# A run's per-hit arrays that are the hits log's numbers (apex_true_m, and the next hit's
# incoming_landing_true_m): the written JSON leaves them out, ``read_figure`` derives them.
PER_HIT = ("apex_true_error", "landing_true")


def stored(data: dict) -> dict:
    """The JSON as written: ``data`` without each run's ``PER_HIT`` arrays."""
    return dict(data, runs=[{k: v for k, v in r.items() if k not in PER_HIT} for r in data["runs"]])


# The hits log: one line a hit, each the study's record, ``FIELDS`` in order (the run's method
# and first seed, the attempt n, then ``JuggleResult.to_json``). A line leaves out what the
# line itself and the run's previous line (the last one before it of the same method and
# seed0) give exactly (the same JSON text, so -0.0 is not 0.0), and ``read_hits`` puts it back:
# p_d (the previous line's), e = p − p_d, seed = seed0 + n, hits = n + 1 after a hit (n else),
# incoming (the previous line's context); context's first two entries are p's landing (x, y),
# and the line holds the rest as ``context_rest``. Where a recomputation differs (a run's first
# line, a kept 0 hits after out_of_range), the line keeps the field.
FIELDS = ("method", "seed0", "n",
          *JuggleResult(command=np.zeros(3), status="hit", seed=0, p_d=np.zeros(3), incoming=None).to_json())
DERIVED = (  # in the order read_hits puts them back (e needs p_d)
    ("p_d", lambda r, previous: previous["p_d"]),
    ("e", lambda r, previous: None if r["p"] is None else [p - d for p, d in zip(r["p"], r["p_d"],
                                                                                 strict=True)]),
    ("seed", lambda r, previous: r["seed0"] + r["n"]),
    ("hits", lambda r, previous: r["n"] + (r["status"] == "hit")),
    ("incoming", lambda r, previous: previous["context"]),
)


_UNKNOWN = object()


def _derive(rule, record, previous):
    """The rule's value, or ``_UNKNOWN`` where record and previous do not give one."""
    try:
        return rule(record, previous)
    except (KeyError, TypeError, ValueError):
        return _UNKNOWN


def _same(a, b) -> bool:
    return b is not _UNKNOWN and json.dumps(a) == json.dumps(b)


def lean_hit(record: dict, previous: dict | None) -> dict:
    """The hits log's line of record (a study record: ``FIELDS``; previous: the run's previous
    record, or None), without what ``full_hit`` recomputes exactly."""
    if tuple(record) != FIELDS:
        raise ValueError(f"not a juggle study's hit record: {', '.join(record)}")
    dropped = {name for name, rule in DERIVED if _same(record[name], _derive(rule, record, previous))}
    line = {}
    for k, v in record.items():
        if k == "context" and _landing_first(v, record["p"]):
            line["context_rest"] = v[2:]
        elif k not in dropped:
            line[k] = v
    return line


def _landing_first(context, p) -> bool:
    return isinstance(context, list) and isinstance(p, list) and len(p) == 3 and _same(context[:2], p[1:])


def full_hit(line: dict, previous: dict | None) -> dict:
    """The study's record of a hits log line (``lean_hit``'s inverse; previous: the run's
    previous record, or None). ValueError if line lacks a field it cannot give back."""
    record = dict(line)
    if "context_rest" in record:
        if not isinstance(record.get("p"), list):
            raise ValueError("a hits log line holds context_rest without p")
        record["context"] = record["p"][1:] + record.pop("context_rest")
    for name, rule in DERIVED:
        if name not in record:
            value = _derive(rule, record, previous)
            if value is _UNKNOWN:
                raise ValueError(f"a hits log line lacks {name} and cannot give it back")
            record[name] = value
    if set(record) != set(FIELDS):
        raise ValueError(f"not a juggle study's hit line: {', '.join(line)}")
    return {k: record[k] for k in FIELDS}


class HitsLog(AttemptLog):
    """The study's hits log (a figure's own ``AttemptLog``, which ``run_figure`` opens on a
    temporary renamed into place with the PNG and JSON): each record written as it lands, as
    its ``lean_hit`` line."""

    def __init__(self, path):
        super().__init__(path, replace=True)
        self._previous: dict[tuple, dict] = {}

    def write(self, record: dict) -> None:
        key = (record.get("method"), record.get("seed0"))
        line = lean_hit(record, self._previous.get(key))
        super().write(line)
        self._previous[key] = record


def read_hits(path) -> list[dict]:
    """The study's records of a hits log (as ``read_attempt_log`` reads it, strict JSON: of a
    run cut short, its whole lines), every field back (``full_hit``)."""
    records, previous = [], {}
    for line in read_attempt_log(path):
        key = (line.get("method"), line.get("seed0"))
        previous[key] = full_hit(line, previous.get(key))
        records.append(previous[key])
    return records


def read_figure(folder, name: str = NAME) -> dict:
    """The study's data as ``measure`` returned it: OUT/NAME.json with each run's ``PER_HIT``
    arrays derived from OUT/NAME.hits.jsonl.xz (ValueError if a run's hits are not in the
    log, in order); NAME as ``study_name`` gives it."""
    data = read_json_file(figure_json_path(folder, name))
    attempts: dict[tuple[str, int], list] = {}
    for x in read_hits(figure_log_path(folder, name, "hits")):
        mine = attempts.setdefault((x["method"], x["seed0"]), [])
        if x["n"] != len(mine):
            raise ValueError(f"{name}: the log's {x['method']} seed {x['seed0']} skips to hit {x['n']}")
        mine.append((x["status"], x["apex_true_m"], x["incoming_landing_true_m"]))
    runs = []
    for r in data["runs"]:
        errors = _true_errors(attempts.get((r["method"], r["seed"]), []), data["p_d"])
        if len(errors["apex"]) != r["consecutive_hits"]:
            raise ValueError(f"{name}: the log lacks {r['method']} seed {r['seed']}'s hits")
        runs.append(dict(r, apex_true_error=errors["apex"], landing_true=errors["landing"]))
    return dict(data, runs=runs)


def _rms(values) -> float | None:
    v = [x for x in values if x is not None]
    return float(np.sqrt(np.mean(np.square(v)))) if v else None


def juggle(task, method: str, *, hits: int, seed: int, log) -> dict:
    def on_throw(record, result):
        log.write(dict(method=method, seed0=seed, n=record.n, **result.to_json()))
        raise_if_terminated()

    t0 = time.perf_counter()
    session = learn(task, method, max_attempts=hits, seed=seed, on_attempt=on_throw)
    wall = time.perf_counter() - t0
    consecutive = sum(1 for r in session.attempts if r.status == "hit")
    errors = true_errors(session.attempts, task.p_d)
    late_land = [None if x is None else float(np.hypot(*x)) for x in errors["landing"][SETTLE:]]
    return dict(method=method, seed=seed, consecutive_hits=consecutive,
                stop_reason=session.result.stop_reason, message=session.result.message,
                wall_s=wall, simulated_s=float(task.context.get_time()),
                apex_rms_after=_rms(errors["apex"][SETTLE:]), landing_rms_after=_rms(late_land),
                apex_true_error=errors["apex"], landing_true=errors["landing"])  # PER_HIT, last
    # each hit's measured e is in the hits log (OUT/juggle_hits.hits.jsonl.xz), not here


def measure(args, scenario, log) -> dict:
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
    save_png(fig, path, dpi=110)
    plt.close(fig)


def make_arg_parser():
    p = study_parser(PROG, __doc__.splitlines()[0], task="juggle")
    p.add_argument("--seed", type=seed_type, default=0, help="seed of the first juggle (then +1000 each)")
    p.add_argument("--seeds", type=int_in(1, 100), default=None, help="juggles per method (default 20)")
    p.add_argument("--hits", type=int_in(1, 1000), default=None, help="the budget (default 200)")
    p.add_argument("--methods", default=",".join(METHOD_NAMES),
                   help=f"comma-separated, of {', '.join(METHOD_NAMES)}, each once")
    p.add_argument("--quick", action="store_true", help="2 seeds of 25 hits")
    return p


def check(args, scenario) -> None:
    """The options' own checks (before any juggle): --methods known and each once, and every
    seed the juggles use (seed + 1000 k + n) a camera seed; fills in the defaults."""
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    unknown = [m for m in methods if m not in METHOD_NAMES]
    if unknown or not methods:
        raise ValueError(f"--methods: unknown {', '.join(unknown) or '(none given)'}; "
                         f"use {', '.join(METHOD_NAMES)}")
    twice = sorted({m for m in methods if methods.count(m) > 1})
    if twice:
        raise ValueError(f"--methods: {', '.join(twice)} given more than once")
    args.methods = methods
    args.seeds = args.seeds or (2 if args.quick else 20)
    args.hits = args.hits or (25 if args.quick else 200)
    check_seeds(args.seed + 1000 * (args.seeds - 1), args.hits)


def summary(data: dict) -> str:
    def cm(x):
        return "—" if x is None else f"{100 * x:.1f} cm"

    return "\n".join(
        f"{m:>10}: median {s['median_hits']:.0f} hits, {s['budget_reached']}/{s['seeds']} reached "
        f"{data['hits_budget']}; RMS true apex error after hit {SETTLE} "
        f"{cm(s['median_apex_rms_after_m'])}, landing {cm(s['median_landing_rms_after_m'])}"
        for m, s in data["summary"].items())


def main(argv=None) -> int:
    return run_figure(argv, prog=PROG, parser=make_arg_parser(), task="juggle",
                      name=lambda args: study_name(args.scenario), measure=measure, plot=plot,
                      summary=summary, check=check, stored=stored, log="hits", own_log=HitsLog)


if __name__ == "__main__":
    sys.exit(main())
