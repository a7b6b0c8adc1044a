"""Command–performance behaviour (AI Memo 1006, Fig. 6): p against c, system and model.

    python -m analysis.figure6 [--out DIR] [--scenario NAME_OR_FILE] [--seed N] [--commands N] [--quick]
                               [--workers N] [--dask ADDRESS]

Throws the simulated robot (the system S) once at each of N commands evenly spaced over
130–170 ms (throw i uses camera seed seed + i) and plots the hit height p [m]: the noise-free
height where the ball touched the plate (``hit_height_true``) as points, and the camera's
noisy reading of the same throw as small dots. The model Ŝ (Eq. 3–4) is drawn as a line.
Each is fitted by a straight line over the same commands, as the memo fits them; the slopes
are J (from the noise-free heights) and Ĵ, in cm/ms. The target p_d is a horizontal line.
Writes DIR/figure6.png and DIR/figure6.json (every plotted number). The throws are one
batch (``diagrams.batch.throw_many``), run on --workers processes or a --dask cluster.
"""

from __future__ import annotations

import argparse
import pathlib
import sys

import numpy as np
from matplotlib.figure import Figure

from analysis.shared.convergence import linear_fit
from analysis.shared.runner import expect_throws, figure_parser, run_figure, save_png
from analysis.shared.throw_studies import provenance
from diagrams.batch import throw_many
from diagrams.cli import int_in
from diagrams.logs import AttemptLog, finite_or_none
from diagrams.throw.scenario import Scenario
from diagrams.throw.task import model_of

PROG = "python -m analysis.figure6"
C_RANGE = (0.130, 0.170)  # [s]
COMMANDS, QUICK_COMMANDS = 9, 3
MODEL_SAMPLES = 81  # points of the drawn Ŝ curve
FIGSIZE, DPI = (6.6, 4.8), 120  # [in], [dots/in]


# ---------------------------------------------------------------------------------------
# Measuring
# ---------------------------------------------------------------------------------------
def measure(args, scenario: Scenario, log: AttemptLog) -> dict:
    """One throw per command over C_RANGE; the model's Ŝ on the same commands and a fine grid."""
    n = args.commands or (QUICK_COMMANDS if args.quick else COMMANDS)
    commands = np.linspace(C_RANGE[0], C_RANGE[1], n)
    expect_throws(log, n)
    throws = throw_many(scenario, commands, [args.seed + i for i in range(n)],
                        workers=args.pool, log=log)
    true_m = [finite_or_none(t.hit_height_true) for t in throws]
    camera_m = [finite_or_none(t.hit_height) for t in throws]
    hits = [p for p in true_m if p is not None]
    if len(hits) < 2:
        raise ValueError(f"only {len(hits)} of {len(commands)} throws hit the plate: no fit")
    model = model_of(scenario)
    model_m = [float(model.S_hat(c)[0]) for c in commands]
    J, b = linear_fit(commands, [np.nan if p is None else p for p in true_m])
    J_cam, b_cam = linear_fit(commands, [np.nan if p is None else p for p in camera_m])
    J_hat, b_hat = linear_fit(commands, model_m)
    grid = np.linspace(C_RANGE[0], C_RANGE[1], MODEL_SAMPLES)
    try:  # c_0 = Ŝ⁻¹(p_d), as ThrowTask.c0
        c0_ms = float(model.S_hat_inv(scenario.target.height)[0]) * 1e3
    except ValueError:  # the target is out of the model's reach: no c_0 to mark
        c0_ms = None
    return dict(
        figure="memo Fig. 6: command-performance behaviour", **provenance(args, scenario),
        camera_noise_sigma_cm=scenario.truth.camera_noise_sigma * 100,
        command_ms=[float(c) * 1e3 for c in commands],
        status=[t.status for t in throws], throw_seed=[t.seed for t in throws],
        hit_height_true_m=true_m, hit_height_camera_m=camera_m, model_height_m=model_m,
        model_curve=dict(command_ms=(grid * 1e3).tolist(),
                         height_m=[finite_or_none(float(model.S_hat(c)[0])) for c in grid]),
        target_height_m=scenario.target.height,
        model_command_ms=c0_ms,
        # Fits p ≈ slope·c + intercept, slopes in cm/ms (the memo's units), intercepts at c = 0.
        fit_system=dict(slope_cm_per_ms=J * 0.1, intercept_m=b, of="hit_height_true_m"),
        fit_system_camera=dict(slope_cm_per_ms=J_cam * 0.1, intercept_m=b_cam,
                               of="hit_height_camera_m"),
        fit_model=dict(slope_cm_per_ms=J_hat * 0.1, intercept_m=b_hat, of="model_height_m"),
        eigenvalue_of_fits=finite_or_none(1.0 - J / J_hat),  # 1 − Ĵ⁻¹J, fitted slopes (Eq. 15)
    )


# ---------------------------------------------------------------------------------------
# Plotting
# ---------------------------------------------------------------------------------------
def plot(data: dict, path: pathlib.Path) -> None:
    fig = Figure(figsize=FIGSIZE, layout="constrained")
    ax = fig.subplots()
    c = np.array(data["command_ms"])
    span = np.array([c.min(), c.max()])
    J, Jh = data["fit_system"], data["fit_model"]
    curve = data["model_curve"]
    ax.plot(curve["command_ms"], curve["height_m"], color="tab:blue", lw=1.8,
            label=r"model $\hat{S}(c)$")
    ax.plot(span, Jh["slope_cm_per_ms"] * 10 * span * 1e-3 + Jh["intercept_m"], color="tab:blue",
            ls="--", lw=1, label=rf"model fit: $\hat{{J}}$ = {Jh['slope_cm_per_ms']:.2f} cm/ms")
    pts = [(ci, p) for ci, p in zip(c, data["hit_height_true_m"]) if p is not None]
    ax.plot(*zip(*pts), ls="none", marker="o", color="k", mfc="none", ms=7,
            label="system $S(c)$: noise-free hit height")
    cam = [(ci, p) for ci, p in zip(c, data["hit_height_camera_m"]) if p is not None]
    ax.plot(*zip(*cam), ls="none", marker=".", color="tab:red", ms=4,
            label=f"camera readings (σ = {data['camera_noise_sigma_cm']:g} cm)")
    ax.plot(span, J["slope_cm_per_ms"] * 10 * span * 1e-3 + J["intercept_m"], color="k",
            ls="--", lw=1, label=f"system fit: $J$ = {J['slope_cm_per_ms']:.2f} cm/ms")
    misses = [ci for ci, p in zip(c, data["hit_height_true_m"]) if p is None]
    if misses:
        ax.plot(misses, [data["target_height_m"]] * len(misses), ls="none", marker="x",
                color="tab:red", label="no hit")
    ax.axhline(data["target_height_m"], color="tab:green", lw=1.2,
               label=rf"target $p_d$ = {data['target_height_m']:+.2f} m")
    ax.set_xlabel("command $c$: throw duration [ms]")
    ax.set_ylabel("performance $p$: hit height [m]")
    ax.set_title(f"Command–performance behaviour (memo Fig. 6): scenario {data['scenario']}")
    ax.legend(fontsize=8)
    save_png(fig, path, dpi=DPI)


# ---------------------------------------------------------------------------------------
# The program
# ---------------------------------------------------------------------------------------
def make_arg_parser() -> argparse.ArgumentParser:
    p = figure_parser(PROG, "Memo Fig. 6: hit height against command, system and model.",
                      workers=True)
    p.add_argument("--commands", type=int_in(2, 1000), default=None,
                   help=f"throws over 130–170 ms (default {COMMANDS}; --quick {QUICK_COMMANDS})")
    return p


def summary(data: dict) -> str:
    lam = data["eigenvalue_of_fits"]
    hits = sum(p is not None for p in data["hit_height_true_m"])
    return (f"figure 6 ({data['scenario']}): over {data['command_ms'][0]:.0f}–"
            f"{data['command_ms'][-1]:.0f} ms ({hits}/{len(data['command_ms'])} hits), "
            f"J = {data['fit_system']['slope_cm_per_ms']:.2f} cm/ms (camera: "
            f"{data['fit_system_camera']['slope_cm_per_ms']:.2f}), "
            f"Ĵ = {data['fit_model']['slope_cm_per_ms']:.2f} cm/ms, "
            f"1 − J/Ĵ = {'n/a' if lam is None else format(lam, '.2f')}")


def main(argv=None) -> int:
    return run_figure(argv, prog=PROG, parser=make_arg_parser(), name="figure6",
                      measure=measure, plot=plot, summary=summary,
                      task="throw", commands=(1,))


if __name__ == "__main__":
    sys.exit(main())
