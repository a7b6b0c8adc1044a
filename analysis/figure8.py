"""Actual and desired arm trajectories for the final throw (AI Memo 1006, Fig. 8).

    python -m analysis.figure8 [--out DIR] [--scenario NAME_OR_FILE] [--seed N] [--throws N] [--quick]

Runs a fixed-model session (Eq. 6–9, tolerance ±2 cm; throw n uses camera seed seed + n),
then throws its final command again with the same seed and reads that throw's
VectorLogSinks (``ThrowTask.arm_logs`` of the throw's Context): the desired link speed −θ̇d
from the quintic trajectory and the actual −θ̇ of the simulated arm, against time from the
swing's start.
(The link swings from 225° down to 45°, so θ̇ < 0; the plot shows the swing speed −θ̇.)
The release the ReleaseDetector measured on that throw is marked. Writes DIR/figure8.png
and DIR/figure8.json (every plotted number).
"""

from __future__ import annotations

import argparse
import math
import pathlib
import sys

import numpy as np
from matplotlib.figure import Figure

from analysis.shared.measures import cm, ms
from analysis.shared.runner import add_throws_option, figure_parser, run_figure, save_png
from analysis.shared.throw_studies import budget_of, provenance, session_check
from diagrams.learn import TOLERANCE, learn
from diagrams.logs import AttemptLog, finite_or_none
from diagrams.throw.scenario import Scenario
from diagrams.throw.task import ThrowTask

PROG = "python -m analysis.figure8"
THROWS, QUICK_THROWS = 12, 3
BEFORE, AFTER = 0.010, 0.060  # plotted before the swing starts and after it should end [s]
FIGSIZE, DPI = (6.6, 5.6), 120  # [in], [dots/in]


# ---------------------------------------------------------------------------------------
# Measuring
# ---------------------------------------------------------------------------------------
def _json_list(a) -> list:
    return [finite_or_none(x) for x in a]


def _window(t, v, t0, t_end):
    """(t − t0 [ms], −v) over the plotted window, as arrays."""
    keep = (t >= t0 - BEFORE - 1e-9) & (t <= t_end + 1e-9)
    return (t[keep] - t0) * 1e3, -v[keep]


check = session_check(default=THROWS, quick=QUICK_THROWS)  # seeds and reach, before any throw


def measure(args, scenario: Scenario, log: AttemptLog) -> dict:
    """A fixed-model session, then its final throw again, read from the throw's loggers."""
    budget = budget_of(args, default=THROWS, quick=QUICK_THROWS)
    task = ThrowTask(scenario, log=log)
    session = learn(task, "fixed", max_attempts=budget, tolerance=TOLERANCE, seed=args.seed,
                    stop_rule="first", stall_window=0)
    if not session.attempts:
        raise ValueError(f"the session made no throw ({session.result.stop_reason}: "
                         f"{session.result.message})")
    last = session.attempts[-1]
    again, context = task.simulate(last.command, seed=last.seed)
    if context is None:
        raise ValueError(f"the final command {last.command * 1e3:g} ms was not simulated "
                         f"({again.status}: {again.message})")
    (t, _, v), (td, _, vd) = task.arm_logs(context)
    t0 = scenario.simulation.settle_time
    t_end = t0 + again.command + AFTER
    (td_ms, speed_d), (ta_ms, speed_a) = _window(td, vd, t0, t_end), _window(t, v, t0, t_end)
    if not (np.any(np.isfinite(speed_d)) and np.any(np.isfinite(speed_a))):
        raise ValueError(f"the final throw ({again.status}) logged no finite arm speed")
    ia, idd = int(np.nanargmax(speed_a)), int(np.nanargmax(speed_d))
    release = dict(time_ms=ms(again.release_time),
                   angle_deg=None if again.release_angle is None else math.degrees(again.release_angle),
                   ball_speed_m_s=finite_or_none(again.release_speed), actual_speed_rad_s=None)
    if again.release_time is not None:
        release["actual_speed_rad_s"] = finite_or_none(-np.interp(t0 + again.release_time, t, v))
    return dict(
        figure="memo Fig. 8: actual and desired arm trajectories for the final throw",
        **provenance(args, scenario), throw_budget=budget,
        settle_time_ms=t0 * 1e3, log_period_ms=float(np.median(np.diff(t))) * 1e3,
        session=dict(stop_reason=session.result.stop_reason,
                     converged_at=session.result.converged_at,
                     throws_to_success=session.attempts_to_success,
                     command_ms=[x.command * 1e3 for x in session.attempts],
                     error_cm=[cm(x.error) for x in session.attempts]),
        final_throw=dict(n=len(session.attempts) - 1, seed=last.seed, status=again.status,
                         error_cm=cm(again.error),
                         hit_height_true_m=again.hit_height_true,
                         reproduced=again.hit_height_true == last.hit_height_true),
        command_ms=again.command * 1e3,
        # Peaks over the plotted window.
        peak_desired_rad_s=float(speed_d[idd]), peak_desired_time_ms=float(td_ms[idd]),
        peak_actual_rad_s=float(speed_a[ia]), peak_actual_time_ms=float(ta_ms[ia]),
        release=release,
        desired=dict(t_ms=td_ms.tolist(), speed_rad_s=_json_list(speed_d)),
        actual=dict(t_ms=ta_ms.tolist(), speed_rad_s=_json_list(speed_a)),
        # −θ̇ − (−θ̇d) at the actual log's sample times (θ̇d interpolated there).
        actual_minus_desired=dict(t_ms=ta_ms.tolist(),
                                  speed_rad_s=_json_list(speed_a - np.interp(ta_ms, td_ms, speed_d))))


# ---------------------------------------------------------------------------------------
# Plotting
# ---------------------------------------------------------------------------------------
def plot(data: dict, path: pathlib.Path) -> None:
    fig = Figure(figsize=FIGSIZE, layout="constrained")
    ax, bx = fig.subplots(2, 1, sharex=True, height_ratios=[3, 1])
    d, a = data["desired"], data["actual"]
    ax.plot(d["t_ms"], d["speed_rad_s"], color="k", ls="--", lw=1.4,
            label=rf"desired $-\dot\theta_d$ (peak {data['peak_desired_rad_s']:.1f} rad/s)")
    ax.plot(a["t_ms"], a["speed_rad_s"], color="tab:blue", lw=1.6,
            label=rf"actual $-\dot\theta$ (peak {data['peak_actual_rad_s']:.1f} rad/s)")
    ax.axvline(0, color="0.6", lw=0.6)
    ax.axvline(data["command_ms"], color="0.6", lw=0.6)
    r = data["release"]
    if r["time_ms"] is not None:
        ax.axvline(r["time_ms"], color="tab:red", ls=":", lw=1.2)
        ax.plot([r["time_ms"]], [r["actual_speed_rad_s"]], ls="none", marker="o",
                color="tab:red", label=f"release measured at {r['time_ms']:.0f} ms, "
                f"θ = {r['angle_deg']:.0f}°")
    ax.axhline(0, color="0.6", lw=0.6)
    ax.set_ylabel("link speed [rad/s]")
    diff = data["actual_minus_desired"]
    bx.plot(diff["t_ms"], diff["speed_rad_s"], color="tab:blue", lw=1.2)
    bx.axhline(0, color="0.6", lw=0.6)
    for x in (0, data["command_ms"]):
        bx.axvline(x, color="0.6", lw=0.6)
    if r["time_ms"] is not None:
        bx.axvline(r["time_ms"], color="tab:red", ls=":", lw=1.2)
    bx.set_ylabel("actual − desired\n[rad/s]", fontsize=9)
    bx.set_xlabel(f"time from the swing's start [ms] (command c = {data['command_ms']:.1f} ms)")
    e = data["final_throw"]["error_cm"]
    ax.set_title(f"Arm trajectories for the final throw (memo Fig. 8): {data['scenario']}\n"
                 f"throw {data['final_throw']['n']} of a fixed-model session, e = "
                 + ("no hit" if e is None else f"{e:+.1f} cm"), fontsize=10)
    ax.legend(fontsize=8, loc="upper right")
    save_png(fig, path, dpi=DPI)


# ---------------------------------------------------------------------------------------
# The program
# ---------------------------------------------------------------------------------------
def make_arg_parser() -> argparse.ArgumentParser:
    p = figure_parser(PROG, "Memo Fig. 8: desired and actual arm speed on the "
                      "final throw of a fixed-model session.")
    add_throws_option(p, of="the session", default=THROWS, quick=QUICK_THROWS)
    return p


def summary(data: dict) -> str:
    r, f = data["release"], data["final_throw"]
    rel = ("no release" if r["time_ms"] is None else
           f"release at {r['time_ms']:.0f} ms, {r['angle_deg']:.1f}°, "
           f"arm {r['actual_speed_rad_s']:.1f} rad/s")
    return (f"figure 8 ({data['scenario']}): final throw n = {f['n']}, c = {data['command_ms']:.1f} ms, "
            f"e = {'—' if f['error_cm'] is None else format(f['error_cm'], '+.1f')} cm; peak speed "
            f"desired {data['peak_desired_rad_s']:.2f} rad/s at {data['peak_desired_time_ms']:.0f} ms, "
            f"actual {data['peak_actual_rad_s']:.2f} rad/s at {data['peak_actual_time_ms']:.0f} ms; {rel}")


def main(argv=None) -> int:
    return run_figure(argv, prog=PROG, parser=make_arg_parser(), name="figure8",
                      measure=measure, plot=plot, summary=summary, check=check,
                      task="throw", commands=(1,))


if __name__ == "__main__":
    sys.exit(main())
