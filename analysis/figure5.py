"""Learning performance (AI Memo 1006, Fig. 5): e_n against n, fixed- and refined-model.

    python -m analysis.figure5 [--out DIR] [--scenario NAME_OR_FILE] [--seed N] [--throws N] [--quick]

Runs fixed-model learning (Eq. 6–9) and refined-model learning (Eq. 16–21) on the same
simulated robot with the same camera seeds (throw n of each session uses seed + n), each until
|e| is within the tolerance (±2 cm) or the throw budget is spent, and plots the performance
error e_n = p_n − p_d [cm] of each throw: open squares for fixed-model, open triangles for
refined-model learning, as in the memo. Writes DIR/figure5.png and DIR/figure5.json (every
plotted number). Throw n = 0 is the inverse model's first command c_0 = Ŝ⁻¹(p_d).
"""

from __future__ import annotations

import argparse
import pathlib
import sys

from matplotlib.figure import Figure

from analysis.shared.runner import add_throws_option, figure_parser, run_figure, save_png
from analysis.shared.throw_studies import budget_of, provenance, session_check
from diagrams.learn import TOLERANCE, Session, learn
from diagrams.logs import AttemptLog, finite_or_none
from diagrams.throw.scenario import Scenario
from diagrams.throw.task import ThrowTask

PROG = "python -m analysis.figure5"
THROWS, QUICK_THROWS = 12, 3
FIGSIZE, DPI = (10, 4.4), 110  # [in], [dots/in]
STYLE = {"fixed": dict(marker="s", label="fixed-model"),
         "refined": dict(marker="^", label="refined-model")}


# ---------------------------------------------------------------------------------------
# Measuring
# ---------------------------------------------------------------------------------------
check = session_check(default=THROWS, quick=QUICK_THROWS)  # seeds and reach, before any throw


def measure(args, scenario: Scenario, log: AttemptLog) -> dict:
    """A fixed- and a refined-model session on one task, from the same seeds."""
    budget = budget_of(args, default=THROWS, quick=QUICK_THROWS)
    task = ThrowTask(scenario, log=log)
    sessions = {m: learn(task, m, max_attempts=budget, tolerance=TOLERANCE, seed=args.seed,
                         stop_rule="first", stall_window=0)
                for m in ("fixed", "refined")}
    return dict(
        figure="memo Fig. 5: learning performance", **provenance(args, scenario),
        throw_budget=budget,
        target_height_m=scenario.target.height, tolerance_cm=TOLERANCE * 100,
        camera_noise_sigma_cm=scenario.truth.camera_noise_sigma * 100,
        sessions={m: session_json(s) for m, s in sessions.items()})


def session_json(s: Session) -> dict:
    """One session's plotted numbers (cm, ms) and how it ended."""
    return dict(
        method=s.method, stop_reason=s.result.stop_reason, converged_at=s.result.converged_at,
        throws_to_success=s.attempts_to_success, message=s.result.message,
        n=[r.n for r in s.result.history],
        command_ms=[t.command * 1e3 for t in s.attempts],
        error_cm=[None if e is None else finite_or_none(e * 100) for e in s.errors],
        status=[t.status for t in s.attempts],
        rule=[r.rule for r in s.result.history],
        delta_cm=[None if r.delta is None else finite_or_none(float(r.delta[0]) * 100)
                  for r in s.result.history],
        seed=[t.seed for t in s.attempts])


# ---------------------------------------------------------------------------------------
# Plotting
# ---------------------------------------------------------------------------------------


def plot(data: dict, path: pathlib.Path) -> None:
    """Left: every throw; right: the same throws near the target (±5 tolerances)."""
    fig = Figure(figsize=FIGSIZE, layout="constrained")
    axes = fig.subplots(1, 2)
    tol = data["tolerance_cm"]
    last_n = max((n for s in data["sessions"].values() for n in s["n"]), default=0)
    for ax in axes:
        ax.axhspan(-tol, tol, color="0.92", zorder=0)
        for y in (-tol, tol):
            ax.axhline(y, color="0.4", ls="--", lw=0.9, zorder=1)
        ax.axhline(0, color="0.6", lw=0.6, zorder=1)
        for method, s in data["sessions"].items():
            pts = [(n, e) for n, e in zip(s["n"], s["error_cm"]) if e is not None]
            k = s["throws_to_success"]
            outcome = (f"within ±{tol:g} cm after {k} throw{'s' * (k != 1)}" if k is not None
                       else f"not within ±{tol:g} cm in {len(s['n'])} throws ({s['stop_reason']})")
            if pts:
                ax.plot(*zip(*pts), ls=":", lw=0.8, color="k", marker=STYLE[method]["marker"],
                        mfc="none", ms=8, mew=1.2, label=f"{STYLE[method]['label']}: {outcome}")
            misses = [n for n, e in zip(s["n"], s["error_cm"]) if e is None]
            if misses:
                ax.plot(misses, [0] * len(misses), ls="none", marker="x", color="tab:red",
                        label=f"{STYLE[method]['label']}: no hit measured")
        ax.set_xlabel(r"throw $n$  ($n = 0$: the model's command $\hat{S}^{-1}(p_d)$)")
        ax.set_xticks(range(0, last_n + 1))
    axes[0].plot([], [], color="0.4", ls="--", lw=0.9, label=f"tolerance ±{tol:g} cm")
    axes[0].set_ylabel(r"performance error $e_n = p_n - p_d$ [cm]")
    axes[0].set_title("every throw")
    axes[0].legend(fontsize=8)
    axes[1].set_ylim(-5 * tol, 5 * tol)
    axes[1].set_title(f"near the target (±{5 * tol:g} cm)")
    fig.suptitle(f"Learning performance (memo Fig. 5): scenario {data['scenario']}, "
                 f"seed {data['seed']}")
    save_png(fig, path, dpi=DPI)


# ---------------------------------------------------------------------------------------
# The program
# ---------------------------------------------------------------------------------------
def make_arg_parser() -> argparse.ArgumentParser:
    p = figure_parser(PROG, "Memo Fig. 5: fixed- and refined-model learning, e_n vs n.")
    add_throws_option(p, of="each session", default=THROWS, quick=QUICK_THROWS)
    return p


def summary(data: dict) -> str:
    parts = []
    for m, s in data["sessions"].items():
        k = s["throws_to_success"]
        errs = ", ".join("—" if e is None else f"{e:+.1f}" for e in s["error_cm"])
        parts.append(f"{m}: {'success after ' + str(k) + ' throws' if k else s['stop_reason']}"
                     f" (e = {errs} cm)")
    return (f"figure 5 ({data['scenario']}, seed {data['seed']}): " + "; ".join(parts))


def main(argv=None) -> int:
    return run_figure(argv, prog=PROG, parser=make_arg_parser(), name="figure5",
                      measure=measure, plot=plot, summary=summary, check=check,
                      task="throw", commands=(1,))


if __name__ == "__main__":
    sys.exit(main())
