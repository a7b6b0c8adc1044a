"""Predicted against observed convergence rate of fixed-model learning, over a family of models.

    python -m analysis.model_family [--out DIR] [--scenario NAME_OR_FILE] [--seed N]
                                    [--throws N] [--start {common,model}] [--quick]
                                    [--workers N] [--dask ADDRESS]

A figure the memo lacks: Eq. 15 says fixed-model learning shrinks the command error by
λ = 1 − Ĵ⁻¹J per throw near c*. Here the *system* stays the same (the scenario's truth, with
the camera's noise off) while the model's belief about the link length L varies: Ĵ ∝ 1/L²
(systems/models/ballistic_model.py), so a family of L gives J/Ĵ from about 0.2 to 2.3, i.e.
λ from 0.8 down to −1.3. J is measured once, at c* (``analysis.shared.convergence.predict``,
noise-free, |S(c*) − p_d| < 0.1 mm, --quick 2 cm); each model's Ĵ is its own at c*. Each
model learns in a fixed-model session (tolerance 0.1 mm, so that it keeps going) and its
observed rate is the geometric mean of e_{n+1}/e_n over the errors above 1 mm
(``observed_rate``). The ones with |λ| > 1 must
diverge, and the session's divergence detection should stop them ("diverged").

The model's link length also moves its first command, Ŝ⁻¹(p_d) ∝ L (about 67 ms at
J/Ĵ = 0.2 and 227 ms at 2.3 on the default scenario, where the ball hits far above the plate's
usable range or misses it). So by default (``--start common``) every session starts from the
same command c_0 = c* − 3 ms instead, with Δ_0 = Ŝ(c_0) − p_d so that Eq. 9 gives that c_0;
``--start model`` uses each model's own Ŝ⁻¹(p_d) (Δ_0 = 0, as the memo does). Writes
DIR/model_family.png and DIR/model_family.json (every plotted number). The search for c*
is sequential; the members' sessions are one batch (``diagrams.batch.run_many``) on
--workers processes or a --dask cluster.
"""

from __future__ import annotations

import argparse
import copy
import math
import pathlib
import sys

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure

from analysis.shared.convergence import C_STAR_TOL, QUICK_C_STAR_TOL, observed_rate, predict
from analysis.shared.runner import add_throws_option, figure_parser, run_figure, save_png
from analysis.shared.throw_studies import budget_of, provenance, reach
from diagrams.batch import run_many
from diagrams.learn import check_seeds, learn
from diagrams.logs import AttemptLog, finite_or_none
from diagrams.throw.scenario import Scenario
from diagrams.throw.task import ThrowTask, model_of
from systems.learners.memo import FixedModelLearner, fixed_model_eigenvalues

PROG = "python -m analysis.model_family"
RATIOS = (0.2, 0.5, 0.8, 1.1, 1.4, 1.7, 1.9, 2.3)  # J/Ĵ(c*) of the family
QUICK_RATIOS = (0.5, 1.4, 2.3)
THROWS, QUICK_THROWS = 8, 3
SESSION_TOLERANCE = 1e-4  # [m]: tiny, so that a session keeps going (not the memo's 2 cm)
RATE_FLOOR = 1e-3  # [m]: errors within 1 mm say nothing about the rate
START_OFFSET = -3e-3  # c_0 = c* + this in --start common [s]
FIGSIZE, DPI = (11, 4.8), 110  # [in], [dots/in]


# ---------------------------------------------------------------------------------------
# Measuring
# ---------------------------------------------------------------------------------------
def link_length_for(scenario: Scenario, *, J: float, c_star: float, ratio: float) -> float:
    """The model link length L whose Ĵ(c*) makes J/Ĵ = ratio (Ĵ ∝ 1/L², nearly)."""
    s = copy.deepcopy(scenario)
    L = s.model.link_length
    for _ in range(50):
        s.model.link_length = L
        r = J / float(model_of(s).J_hat(c_star)[0, 0])
        if not (math.isfinite(r) and r > 0):
            raise ValueError(f"J/Ĵ = {r} at c* = {c_star * 1e3:.1f} ms: J and Ĵ must share a sign")
        L_next = L * math.sqrt(ratio / r)
        if abs(L_next - L) < 1e-12 * L:
            break
        L = L_next
    return L


def member_scenario(scenario: Scenario, *, J: float, c_star: float, ratio: float) -> Scenario:
    """The scenario of one model of the family: the same truth, the model's L for J/Ĵ = ratio."""
    s = copy.deepcopy(scenario)
    s.model.link_length = link_length_for(scenario, J=J, c_star=c_star, ratio=ratio)
    return s


def _member_session(task: ThrowTask, job: tuple) -> dict:
    """A batch job (diagrams.batch.run_many): one model's Ĵ and λ at c*, and its session."""
    J, c_star, ratio, start, max_throws, seed = job
    s = task.scenario
    p_d = np.array([s.target.height])
    J_hat = float(task.model.J_hat(c_star)[0, 0])
    (lam,) = fixed_model_eigenvalues(J, J_hat)
    try:
        own_c0 = task.c0
    except ValueError:  # this model cannot reach the target
        own_c0 = None
    if start == "common":
        # Fixed-model learning (Eq. 8–9) begun at c* + START_OFFSET: Δ_0 = Ŝ(c_0) − p_d.
        delta_0 = task.model.S_hat(c_star + START_OFFSET) - p_d
        learner = FixedModelLearner(task.model, p_d, delta_0=delta_0)
    else:
        learner = FixedModelLearner(task.model, p_d)
    session = learn(task, learner, max_attempts=max_throws, tolerance=SESSION_TOLERANCE, seed=seed,
                    stop_rule="first", stall_window=0)
    rate = observed_rate(session.errors, floor=RATE_FLOOR)
    return dict(
        ratio_target=ratio, link_length_m=s.model.link_length, J_hat_cm_per_ms=J_hat * 0.1,
        J_over_J_hat=finite_or_none(J / J_hat),
        predicted_eigenvalue=finite_or_none(float(np.real(lam))),
        observed_rate=finite_or_none(rate),
        model_first_command_ms=None if own_c0 is None else own_c0 * 1e3,
        start_command_ms=session.attempts[0].command * 1e3 if session.attempts else None,
        stop_reason=session.result.stop_reason, message=session.result.message,
        command_ms=[t.command * 1e3 for t in session.attempts],
        error_cm=[None if t.error is None else finite_or_none(t.error * 100)
                  for t in session.attempts],
        status=[t.status for t in session.attempts],
        rule=[r.rule for r in session.result.history])


def check(args, scenario: Scenario) -> None:
    """Before the search for c* throws: every member's session seeds (the same seeds), and
    with --start model the scenario's model reaching the target (the members differ from it
    in link length only; one that still cannot reach makes no throw, and if none makes one
    the run is refused)."""
    check_seeds(args.seed, budget_of(args, default=THROWS, quick=QUICK_THROWS))
    if args.start == "model":
        reach(scenario)


def measure(args, scenario: Scenario, log: AttemptLog) -> dict:
    """J at c* on the system (camera off), then every model of the family learning on it."""
    scenario = copy.deepcopy(scenario)
    scenario.truth.camera_noise_sigma = 0.0
    budget = budget_of(args, default=THROWS, quick=QUICK_THROWS)
    ratios = QUICK_RATIOS if args.quick else RATIOS
    tol = QUICK_C_STAR_TOL if args.quick else C_STAR_TOL
    conv = predict(ThrowTask(scenario, log=log), tol=tol)  # sequential: a secant search for c*
    # The members' sessions are one batch: each runs on its own model's task.
    members = run_many(_member_session, [
        (member_scenario(scenario, J=conv.J, c_star=conv.c_star, ratio=r),
         (conv.J, conv.c_star, r, args.start, budget, args.seed)) for r in ratios],
        workers=args.pool, log=log)
    if not any(m["command_ms"] for m in members):
        raise ValueError("no model of the family made a throw: "
                         + "; ".join(sorted({m["message"] or m["stop_reason"] for m in members})))
    return dict(
        figure="predicted against observed convergence rate over a family of models",
        **provenance(args, scenario), camera_noise_sigma_cm=0.0,
        throw_budget=budget, tolerance_cm=SESSION_TOLERANCE * 100, rate_floor_cm=RATE_FLOOR * 100,
        c_star_ms=conv.c_star * 1e3, J_cm_per_ms=conv.J * 0.1,
        scenario_model=dict(link_length_m=scenario.model.link_length,
                            J_hat_cm_per_ms=conv.J_hat * 0.1, eigenvalue=conv.eigenvalue),
        start=args.start,
        start_note=("every session starts at c_0 = c* − 3 ms (Δ_0 = Ŝ(c_0) − p_d)"
                    if args.start == "common" else
                    "each session starts at its model's own c_0 = Ŝ⁻¹(p_d) (Δ_0 = 0)"),
        note=("Only the model's link length differs between members (the truth, and so J, is "
              "the same). Changing the link length changes the model's first command "
              "Ŝ⁻¹(p_d) too (model_first_command_ms), roughly in proportion to L."),
        models=members)


# ---------------------------------------------------------------------------------------
# Plotting
# ---------------------------------------------------------------------------------------
def plot(data: dict, path: pathlib.Path) -> None:
    fig = Figure(figsize=FIGSIZE, layout="constrained")
    ax, bx = fig.subplots(1, 2)
    members = data["models"]
    lams = [m["predicted_eigenvalue"] for m in members]
    lo = min(-1.5, min(lams) - 0.2)
    hi = max(1.2, max(lams) + 0.2)
    for a, b in ((lo, -1.0), (1.0, hi)):
        ax.axvspan(a, b, color="tab:red", alpha=0.08, lw=0)
    ax.text(lo + 0.03, hi - 0.05, "|λ| > 1:\nshould diverge", color="tab:red", fontsize=8, va="top")
    ax.plot([lo, hi], [lo, hi], color="0.5", ls="--", lw=1, label="observed = predicted")
    ax.axhline(0, color="0.7", lw=0.6)
    ax.axvline(0, color="0.7", lw=0.6)
    labelled = set()
    for m in members:
        if m["observed_rate"] is None:
            continue
        diverged = m["stop_reason"] == "diverged"
        key = "diverged" if diverged else "other"
        label = ("stopped: diverged" if diverged else
                 f"not diverged (budget, or within {data['tolerance_cm']:g} cm)")
        ax.plot([m["predicted_eigenvalue"]], [m["observed_rate"]], ls="none",
                marker="X" if diverged else "o", ms=9 if diverged else 7,
                color="tab:red" if diverged else "k", mfc="tab:red" if diverged else "none",
                label=None if key in labelled else label)
        labelled.add(key)
        ax.annotate(f"L = {m['link_length_m'] * 100:.1f} cm", (m["predicted_eigenvalue"],
                    m["observed_rate"]), textcoords="offset points", xytext=(6, -10), fontsize=7)
    unrated = [f"λ = {m['predicted_eigenvalue']:+.2f} (L = {m['link_length_m'] * 100:.1f} cm): "
               f"no rate, {m['stop_reason']} ({', '.join(m['status'])})"
               for m in members if m["observed_rate"] is None]
    if unrated:
        ax.text(0.5 * (lo + hi) + 0.1, lo + 0.45, "\n".join(unrated), fontsize=7, color="tab:red",
                ha="center", va="bottom", bbox=dict(fc="white", ec="none", alpha=0.85))
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_aspect("equal")
    ax.set_xlabel(r"predicted $\lambda = 1 - J/\hat{J}$ at $c^*$ (Eq. 15)")
    ax.set_ylabel(r"observed rate: geometric mean of $e_{n+1}/e_n$")
    ax.set_title(f"J = {data['J_cm_per_ms']:.2f} cm/ms measured at c* = {data['c_star_ms']:.1f} ms",
                 fontsize=9)
    ax.legend(fontsize=8, loc="lower right")

    cmap = colormaps["coolwarm"]
    for m in members:
        pts = [(n, abs(e)) for n, e in enumerate(m["error_cm"]) if e is not None and e != 0]
        if not pts:
            continue
        lam = m["predicted_eigenvalue"]
        color = cmap(0.5 + 0.5 * max(-1.0, min(1.0, -lam / 1.3)))
        bx.plot(*zip(*pts), marker="X" if m["stop_reason"] == "diverged" else "o", ms=4,
                color=color, lw=1, label=f"λ = {lam:+.2f} ({m['stop_reason']})")
    bx.axhline(data["rate_floor_cm"], color="0.4", ls=":", lw=1,
               label=f"{data['rate_floor_cm']:g} cm: left out of the rate")
    bx.set_yscale("log")
    bx.set_xticks(range(max((len(m["error_cm"]) for m in members), default=1)))
    bx.set_xlabel("throw $n$")
    bx.set_ylabel(r"$|e_n|$ [cm] (camera noise off)")
    bx.set_title(f"each model's session (start: {data['start']})", fontsize=9)
    bx.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.suptitle(f"Fixed-model learning over a family of models: scenario {data['scenario']}")
    save_png(fig, path, dpi=DPI)


# ---------------------------------------------------------------------------------------
# The program
# ---------------------------------------------------------------------------------------
def make_arg_parser() -> argparse.ArgumentParser:
    p = figure_parser(PROG, "Predicted (Eq. 15) against observed convergence rate of "
                      "fixed-model learning, for models of different link length.",
                      seed_help="seed of the first throw (the camera is off)", workers=True)
    add_throws_option(p, of="each session", default=THROWS, quick=QUICK_THROWS)
    p.add_argument("--start", choices=["common", "model"], default="common",
                   help="first command: c* − 3 ms for every model (default), or each model's Ŝ⁻¹(p_d)")
    return p


def summary(data: dict) -> str:
    rows = ", ".join(
        f"λ {m['predicted_eigenvalue']:+.2f} → "
        f"{'n/a' if m['observed_rate'] is None else format(m['observed_rate'], '+.2f')}"
        + (" (diverged)" if m["stop_reason"] == "diverged" else "") for m in data["models"])
    return (f"model family ({data['scenario']}, J = {data['J_cm_per_ms']:.2f} cm/ms at c* = "
            f"{data['c_star_ms']:.1f} ms, start {data['start']}): predicted → observed: {rows}")


def main(argv=None) -> int:
    return run_figure(argv, prog=PROG, parser=make_arg_parser(), name="model_family",
                      measure=measure, plot=plot, summary=summary, check=check,
                      task="throw", commands=(1,))


if __name__ == "__main__":
    sys.exit(main())
