"""Convergence of fixed-model learning (AI Memo 1006, Fig. 7): observed |e_n| and |e_0|·|λ|^n.

    python -m analysis.figure7 [--out DIR] [--scenario NAME_OR_FILE] [--seed N] [--throws N] [--quick]

Predicts the geometric rate of fixed-model learning, the eigenvalue λ of I − Ĵ⁻¹J (Eq. 15),
with J measured on the simulated robot by a central difference of the noise-free S at the
zero-error command c* (``analysis.shared.convergence.predict``: |S(c*) − p_d| < 0.1 mm, --quick
2 cm) and Ĵ the model's at c*. Then runs a fixed-model session (Eq. 6–9, tolerance ±2 cm;
throw n uses camera seed seed + n) and plots its observed |e_n| [cm] (open boxes) against
the theoretical |e_0|·|λ|^n (small filled squares) from the same first error. The observed
rate is the geometric mean of e_{n+1}/e_n over the errors above twice the camera's σ
(``observed_rate``). Writes DIR/figure7.png and DIR/figure7.json (every plotted number).
"""

from __future__ import annotations

import argparse
import pathlib
import sys

from matplotlib.figure import Figure

from analysis.shared.convergence import C_STAR_TOL, QUICK_C_STAR_TOL, observed_rate, predict
from analysis.shared.runner import add_throws_option, figure_parser, run_figure, save_png
from analysis.shared.throw_studies import budget_of, provenance, session_check
from diagrams.learn import TOLERANCE, learn
from diagrams.logs import AttemptLog, finite_or_none
from diagrams.throw.scenario import Scenario
from diagrams.throw.task import ThrowTask

PROG = "python -m analysis.figure7"
THROWS, QUICK_THROWS = 12, 4
FIGSIZE, DPI = (6.4, 4.6), 120  # [in], [dots/in]


# ---------------------------------------------------------------------------------------
# Measuring
# ---------------------------------------------------------------------------------------
check = session_check(default=THROWS, quick=QUICK_THROWS)  # seeds and reach, before any throw


def measure(args, scenario: Scenario, log: AttemptLog) -> dict:
    """λ predicted at c* (Eq. 15), then a fixed-model session and its observed rate."""
    budget = budget_of(args, default=THROWS, quick=QUICK_THROWS)
    task = ThrowTask(scenario, log=log)
    conv = predict(task, tol=QUICK_C_STAR_TOL if args.quick else C_STAR_TOL)
    session = learn(task, "fixed", max_attempts=budget, tolerance=TOLERANCE, seed=args.seed,
                    stop_rule="first", stall_window=0)
    if not session.attempts:
        raise ValueError(f"the session made no throw ({session.result.stop_reason}: "
                         f"{session.result.message})")
    floor = 2 * scenario.truth.camera_noise_sigma
    errors = session.errors
    e0 = errors[0]
    n = [r.n for r in session.result.history]
    theory = [None if e0 is None else finite_or_none(abs(e0) * 100 * abs(conv.eigenvalue) ** k)
              for k in n]
    return dict(
        figure="memo Fig. 7: convergence of fixed-model learning",
        **provenance(args, scenario), throw_budget=budget,
        target_height_m=scenario.target.height, tolerance_cm=TOLERANCE * 100,
        camera_noise_sigma_cm=scenario.truth.camera_noise_sigma * 100,
        predicted=dict(**conv.to_json(),
                       note="J: central difference (±4 ms) of the noise-free S at c*; "
                            "J_hat: the model's at c*; eigenvalue of I − J_hat⁻¹J (Eq. 15)"),
        n=n, command_ms=[t.command * 1e3 for t in session.attempts],
        error_cm=[None if e is None else finite_or_none(e * 100) for e in errors],
        status=[t.status for t in session.attempts],
        theory_abs_error_cm=theory,
        rate_floor_cm=floor * 100,
        observed_rate=finite_or_none(observed_rate(errors, floor=floor)),
        observed_ratios=[None if a is None or b is None or a == 0 else finite_or_none(b / a)
                         for a, b in zip(errors, errors[1:])],
        stop_reason=session.result.stop_reason, converged_at=session.result.converged_at,
        throws_to_success=session.attempts_to_success)


# ---------------------------------------------------------------------------------------
# Plotting
# ---------------------------------------------------------------------------------------
def plot(data: dict, path: pathlib.Path) -> None:
    fig = Figure(figsize=FIGSIZE, layout="constrained")
    ax = fig.subplots()
    obs = [(n, abs(e)) for n, e in zip(data["n"], data["error_cm"]) if e is not None and e != 0]
    lam = data["predicted"]["eigenvalue"]
    ax.plot(data["n"], data["theory_abs_error_cm"], ls="none", marker="s", ms=4, color="k",
            label=rf"theory $|e_0|\,|\lambda|^n$, $\lambda$ = {lam:.3f}")
    if obs:
        ax.plot(*zip(*obs), ls="none", marker="s", mfc="none", ms=10, mew=1.2, color="k",
                label=f"observed $|e_n|$ (rate {data['observed_rate']:.3f})"
                if data["observed_rate"] is not None else "observed $|e_n|$")
    floor = data["rate_floor_cm"]
    if floor > 0:
        ax.axhline(floor, color="tab:red", ls=":", lw=1,
                   label=f"2σ camera noise ({floor:g} cm): left out of the rate")
    ax.axhline(data["tolerance_cm"], color="0.4", ls="--", lw=0.9,
               label=f"tolerance {data['tolerance_cm']:g} cm")
    ax.set_yscale("log")
    ax.set_xlabel("throw $n$")
    ax.set_ylabel("$|e_n|$ [cm]")
    ax.set_xticks(data["n"])
    ax.set_title(f"Convergence of fixed-model learning (memo Fig. 7): {data['scenario']}")
    ax.legend(fontsize=8)
    save_png(fig, path, dpi=DPI)


# ---------------------------------------------------------------------------------------
# The program
# ---------------------------------------------------------------------------------------
def make_arg_parser() -> argparse.ArgumentParser:
    p = figure_parser(PROG, "Memo Fig. 7: observed and predicted convergence of "
                      "fixed-model learning.")
    add_throws_option(p, of="the session", default=THROWS, quick=QUICK_THROWS)
    return p


def summary(data: dict) -> str:
    pr = data["predicted"]
    rate = data["observed_rate"]
    return (f"figure 7 ({data['scenario']}): c* = {pr['c_star_ms']:.1f} ms, "
            f"J = {pr['J_cm_per_ms']:.2f}, Ĵ = {pr['J_hat_cm_per_ms']:.2f} cm/ms, predicted "
            f"λ = {pr['eigenvalue']:.3f}, observed rate "
            f"{'n/a' if rate is None else f'{rate:.3f}'} (errors above {data['rate_floor_cm']:g} cm), "
            f"{data['stop_reason']} after {len(data['n'])} throws")


def main(argv=None) -> int:
    return run_figure(argv, prog=PROG, parser=make_arg_parser(), name="figure7",
                      measure=measure, plot=plot, summary=summary, check=check,
                      task="throw", commands=(1,))


if __name__ == "__main__":
    sys.exit(main())
