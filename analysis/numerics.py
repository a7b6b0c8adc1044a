"""The numerical settings that were tried: each one's error against the reference, and its cost.

    python -m analysis.numerics [--out DIR] [--scenario NAME_OR_FILE] [--seed N] [--quick]

The reference is ``simulation.path: reference`` (one diagram stepped through the whole
throw) at the scenario's own time step (50 µs in paper.yaml) with the ``lagged`` contact
approximation. The variants are ``path: fast`` at 25, 50 and 100 µs, each with the
``lagged``, ``similar`` and ``sap`` contact approximations, and ``path: reference`` at
100 µs ``lagged`` (what a coarser reference would give). The camera's noise is off in every
one of them, so the heights compared are where the ball really touched (the camera reads
the same). Each variant throws once at each command (130, 140, 150, 160, 170 ms; throw i
uses camera seed seed + i in every variant), and is compared with the reference's throw at
the same command: Δ hit height [mm] and Δ release angle [deg].

Wall time: ``time.perf_counter`` around ``task.throw``. Every task first makes one warm-up
throw (at the first command; logged, not timed), so that the fast path's one-off settle and
the flight diagram's build are not counted. The timed throws are then interleaved command by
command over the tasks (the reference first), so that the machine's load falls on all
alike. speedup = the reference's mean wall time ÷ the variant's, measured in the same run.

--quick throws only the reference and the fast path at 100 µs and 50 µs ``lagged``, at 138
and 150 ms. (It does not coarsen the reference's step: the variants set their own steps.)
Writes DIR/numerics.png (left: max |Δ hit| against mean wall time per throw, one point per
variant, and the 5 mm goal; right: Δ hit against command) and DIR/numerics.json (every
number). Each throw is logged under its own scenario name, "<scenario> numerics: <variant>".
"""

from __future__ import annotations

import copy
import dataclasses
import math
import pathlib
import sys
import time

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.text import Text
from matplotlib.transforms import Bbox

from analysis.shared.runner import figure_parser, run_figure, save_png
from analysis.shared.throw_studies import provenance
from diagrams.logs import AttemptLog, finite_or_none
from diagrams.throw.scenario import Scenario, load_scenario, validate
from diagrams.throw.task import ThrowTask

PROG = "python -m analysis.numerics"
COMMANDS_MS, QUICK_COMMANDS_MS = (130, 140, 150, 160, 170), (138, 150)
FAST_STEPS_US = (25, 50, 100)
CONTACTS = ("lagged", "similar", "sap")
GOAL_MM = 5.0  # the goal: half the camera's σ (1 cm in paper.yaml) [mm]
DELTA_FLOOR_MM = 1e-3  # a max |Δ| of 0 is drawn here on the log axis [mm]
FIGSIZE, DPI = (13.5, 5.2), 120  # [in], [dots/in]
TIMING = ("wall time: time.perf_counter around task.throw, after one warm-up throw per task "
          "(at the first command, logged, not timed) so that the fast path's one-off settle "
          "and the flight diagram's build are not counted; the timed throws interleaved "
          "command by command over the tasks, the reference first")


@dataclasses.dataclass(frozen=True)
class Setting:
    path: str
    time_step_us: float
    contact: str

    def __post_init__(self):
        object.__setattr__(self, "time_step_us", round(float(self.time_step_us), 6))

    @property
    def label(self) -> str:
        return f"{self.path} {self.time_step_us:g} µs {self.contact}"


def settings(quick: bool) -> list[Setting]:
    """The variants, in the order they are thrown."""
    if quick:
        return [Setting("fast", 100, "lagged"), Setting("fast", 50, "lagged")]
    return ([Setting("fast", dt, contact) for dt in FAST_STEPS_US for contact in CONTACTS]
            + [Setting("reference", 100, "lagged")])


def _scenario(base: Scenario, setting: Setting) -> Scenario:
    s = copy.deepcopy(base)
    s.name = f"{base.name[:60]} numerics: {setting.label}"  # within the 100 characters
    s.truth.camera_noise_sigma = 0.0
    s.simulation.path = setting.path
    s.simulation.time_step = setting.time_step_us * 1e-6
    s.simulation.contact_approximation = setting.contact
    return validate(s)


# ---------------------------------------------------------------------------------------
# Measuring
# ---------------------------------------------------------------------------------------
def _timed(task: ThrowTask, c: float, seed: int):
    start = time.perf_counter()
    result = task.throw(c, seed=seed)
    return result, time.perf_counter() - start


def _difference(a, b, scale: float) -> float | None:
    return None if a is None or b is None else finite_or_none((a - b) * scale)


def measure(args, scenario: Scenario, log: AttemptLog) -> dict:
    """Every setting's throws at every command, timed, against the reference's."""
    base = copy.deepcopy(scenario)
    if args.quick:  # the reference keeps the scenario's own step, not --quick's coarse one
        base.simulation.time_step = load_scenario(args.scenario).simulation.time_step
    commands_ms = QUICK_COMMANDS_MS if args.quick else COMMANDS_MS
    seeds = [args.seed + i for i in range(len(commands_ms))]
    reference = Setting("reference", base.simulation.time_step * 1e6, "lagged")
    order = [reference] + settings(args.quick)
    tasks, builds, warmups = [], [], []
    for setting in order:
        start = time.perf_counter()
        task = ThrowTask(_scenario(base, setting), log=log)
        builds.append(time.perf_counter() - start)
        warmups.append(_timed(task, commands_ms[0] * 1e-3, seeds[0])[1])
        tasks.append(task)
    throws = [[] for _ in order]  # throws[setting][command]: (ThrowResult, wall [s])
    for c_ms, seed in zip(commands_ms, seeds):
        for k, task in enumerate(tasks):
            throws[k].append(_timed(task, c_ms * 1e-3, seed))
    ref = [r for r, _ in throws[0]]
    if not any(r.status == "hit" for r in ref):
        raise ValueError(f"the reference hit the plate at none of the commands "
                         f"{', '.join(f'{c:g}' for c in commands_ms)} ms: nothing to compare")

    def entry(k: int) -> dict:
        setting, results = order[k], [r for r, _ in throws[k]]
        walls = [w for _, w in throws[k]]
        delta_mm = [_difference(r.hit_height_true, q.hit_height_true, 1e3)
                    if r.status == q.status == "hit" else None for r, q in zip(results, ref)]
        delta_deg = [_difference(r.release_angle, q.release_angle, 180 / math.pi)
                     for r, q in zip(results, ref)]
        known = [abs(d) for d in delta_mm if d is not None]
        complete = all(r.status == q.status for r, q in zip(results, ref)) and \
            len(known) == sum(q.status == "hit" for q in ref)
        max_mm = max(known) if known else None
        return dict(
            label=setting.label, path=setting.path, time_step_us=setting.time_step_us,
            contact_approximation=setting.contact, scenario_name=tasks[k].scenario.name,
            status=[r.status for r in results],
            hit_height_m=[finite_or_none(r.hit_height_true) for r in results],
            release_angle_deg=[None if r.release_angle is None else math.degrees(r.release_angle)
                               for r in results],
            delta_hit_mm=delta_mm, delta_release_angle_deg=delta_deg, wall_s=walls,
            max_abs_delta_hit_mm=max_mm,
            max_abs_delta_release_angle_deg=max((abs(d) for d in delta_deg if d is not None),
                                                default=None),
            same_outcomes=complete,
            within_goal=bool(complete and max_mm is not None and max_mm <= GOAL_MM),
            mean_wall_s=float(np.mean(walls)), build_wall_s=builds[k], warmup_wall_s=warmups[k])

    entries = [entry(k) for k in range(len(order))]
    ref_entry, variants = entries[0], entries[1:]
    for v in variants:
        v["speedup"] = ref_entry["mean_wall_s"] / v["mean_wall_s"]
    ranked = sorted(variants, key=_rank)
    return dict(
        figure="numerics: error against the reference path, and wall time per throw",
        **provenance(args, base),
        camera_noise_sigma_m=0.0, compared="hit_height_true (the camera's noise is off)",
        goal_mm=GOAL_MM, timing=TIMING, command_ms=[float(c) for c in commands_ms],
        throw_seed=seeds, warmup_command_ms=float(commands_ms[0]),
        reference=ref_entry, variants=variants,
        ranking="smallest max |Δ hit| first (outcomes that differ from the reference last)",
        best_first=[v["label"] for v in ranked])


def _rank(v: dict):
    m = v["max_abs_delta_hit_mm"]
    return (not v["same_outcomes"] or m is None, math.inf if m is None else m, v["mean_wall_s"])


# ---------------------------------------------------------------------------------------
# Plotting
# ---------------------------------------------------------------------------------------
STEP_COLORS = {25: "tab:blue", 50: "tab:green", 100: "tab:orange"}
CONTACT_MARKERS = {"lagged": "o", "similar": "s", "sap": "^"}


def _style(v: dict) -> dict:
    if v["path"] == "reference":
        return dict(color="k", marker="D", ls="--")
    return dict(color=STEP_COLORS.get(round(v["time_step_us"]), "tab:gray"),
                marker=CONTACT_MARKERS.get(v["contact_approximation"], "x"), ls="-")


def plot(data: dict, path: pathlib.Path) -> None:
    fig = Figure(figsize=FIGSIZE, layout="constrained")
    left, right = fig.subplots(1, 2, width_ratios=(1.15, 1))
    ref = data["reference"]
    notes, ys = [], []
    for v in data["variants"]:
        style = _style(v)
        m = v["max_abs_delta_hit_mm"]
        y = DELTA_FLOOR_MM if m is None or m < DELTA_FLOOR_MM else m
        ys.append(y)
        note = "" if v["same_outcomes"] else " (outcomes differ)"
        left.plot(v["mean_wall_s"], y, ls="none", marker=style["marker"], color=style["color"],
                  mfc="none" if v["path"] == "reference" else style["color"], ms=8)
        notes.append(left.annotate(f"{v['label']}{note}: {v['speedup']:.1f}×",
                                   (v["mean_wall_s"], y), xytext=(7, 0),
                                   textcoords="offset points", fontsize=7, va="center",
                                   arrowprops=dict(arrowstyle="-", lw=0.4, color="0.5",
                                                   shrinkA=0, shrinkB=4)))
        right.plot(data["command_ms"], [np.nan if d is None else d for d in v["delta_hit_mm"]],
                   color=style["color"], marker=style["marker"], ls=style["ls"], lw=1, ms=5,
                   label=v["label"])
    left.axhline(data["goal_mm"], color="tab:red", lw=1.2,
                 label=f"goal: {data['goal_mm']:g} mm (½ camera σ)")
    left.axvline(ref["mean_wall_s"], color="k", ls=":", lw=1,
                 label=f"{ref['label']}: {ref['mean_wall_s']:.2f} s/throw")
    left.set_yscale("log")
    left.set_ylim(bottom=min(ys + [data["goal_mm"]]) / 3)
    walls = [v["mean_wall_s"] for v in data["variants"]] + [ref["mean_wall_s"]]
    left.set_xlim(0, max(walls) * 1.6)
    left.set_xlabel("mean wall time per throw [s] (after a warm-up throw)")
    left.set_ylabel("max |Δ hit height| against the reference [mm]")
    left.set_title("Error against cost, per numerical setting")
    left.legend(fontsize=8, loc="upper right")
    right.set_yscale("symlog", linthresh=1.0)  # linear within ±1 mm, logarithmic beyond
    right.axhline(0.0, color="k", lw=0.6)
    for sign in (1, -1):
        right.axhline(sign * data["goal_mm"], color="tab:red", lw=0.8, ls=":")
    right.set_xlabel("command $c$: throw duration [ms]")
    right.set_ylabel("Δ hit height: variant − reference [mm]")
    right.set_title(f"Δ hit height per command (goal ±{data['goal_mm']:g} mm dotted)")
    right.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.suptitle(f"Numerical settings against the reference path: scenario {data['scenario']}"
                 f"{' (quick)' if data['quick'] else ''}, camera noise off")
    _spread(fig, notes)
    save_png(fig, path, dpi=DPI)


def _spread(fig: Figure, notes: list) -> None:
    """Moves each label up or down, a few points at a time, off the markers and the labels
    placed before it."""
    fig.draw_without_rendering()  # the constrained layout, before measuring
    renderer = FigureCanvasAgg(fig).get_renderer()
    pad = 6.0 * fig.dpi / 72  # a marker's half size [pixels]
    placed = []
    for note in notes:
        x, y = note.axes.transData.transform(note.xy)
        placed.append(Bbox([[x - pad, y - pad], [x + pad, y + pad]]))
    for note in sorted(notes, key=lambda n: n.xy[0]):
        for k in range(60):
            dy = (k + 1) // 2 * 3.0 * (1 if k % 2 else -1)
            note.set_position((9, dy))
            box = Text.get_window_extent(note, renderer)  # the text alone, not its line
            if not any(box.overlaps(other) for other in placed):
                break
        else:
            note.set_position((9, 0))
        placed.append(Text.get_window_extent(note, renderer))


# ---------------------------------------------------------------------------------------
# The program
# ---------------------------------------------------------------------------------------
def make_arg_parser():
    return figure_parser(PROG, "The numerical settings tried: error against the reference "
                               "path and wall time per throw.",
                         seed_help="camera seed of the first command's throws")


def summary(data: dict) -> str:
    by_label = {v["label"]: v for v in data["variants"]}
    width = max(len(label) for label in by_label)
    ref = data["reference"]
    lines = [f"numerics ({data['scenario']}): against {ref['label']} "
             f"({ref['mean_wall_s']:.2f} s/throw), over "
             f"{', '.join(f'{c:g}' for c in data['command_ms'])} ms, best first:"]
    for label in data["best_first"]:
        v = by_label[label]
        m = v["max_abs_delta_hit_mm"]
        delta = "n/a" if m is None else f"{m:.2f} mm"
        note = "" if v["same_outcomes"] else "   outcomes differ"
        lines.append(f"{label:<{width}}   max |Δ| {delta}   {v['mean_wall_s']:.2f} s/throw   "
                     f"{v['speedup']:.1f}×{note}")
    return "\n".join(lines)


def main(argv=None) -> int:
    return run_figure(argv, prog=PROG, parser=make_arg_parser(), name="numerics",
                      measure=measure, plot=plot, summary=summary,
                      task="throw", commands=(1,))


if __name__ == "__main__":
    sys.exit(main())
