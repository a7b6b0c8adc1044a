"""Two dimensions (m = 2): aiming at a point on the plate with two commands, c and ψ.

    python -m analysis.aim_2d [--out DIR] [--scenario NAME_OR_FILE] [--seed N] [--throws N]
                              [--target-lateral-m Y] [--camera-noise-cm S] [--quick]

For each model error (the truth's cross-wind and yaw encoder offset, small and large, and a
yaw encoder whose scale makes an eigenvalue's modulus exceed 1) on the m = 2 robot
(``target.commands: 2``) it measures
- J, the 2×2 Jacobian of the real S(c, ψ) = (hit height, lateral), by central differences,
  and Ĵ, the model's (``systems.models.ballistic_model_2d``), at c₀ = Ŝ⁻¹(p_d) and at c*, the
  refined-model session's last command (within the tolerance of S(c*) = p_d when it
  converged: the fixed point that fixed-model learning approaches; when it did not, c* is
  c₀, and J there is the one measured at c₀, not thrown again);
- the eigenvalues of I − Ĵ⁻¹J (Eq. 15, possibly complex) and their spectral radius ρ at both;
  ρ at c* is the prediction of the fixed-model contraction;
- a fixed-model (Eq. 8–9) and a refined-model (Eq. 19–21, the secant from m + 1 = 3 throws)
  session from the same seeds, until ‖e‖∞ is within ±2 cm, the budget is spent, or the error
  grows three throws running (the unstable case stops itself so);
- the observed contraction of fixed-model learning: the geometric mean of ‖e_{n+1}‖₂/‖e_n‖₂
  over its last three throws, never the first step (which also removes the fast mode): the
  commands there are nearest c*. JSON also gives the mean over every step after the first.

With ``--seeds N`` (N > 1) it also runs, for the first model error only, N seeded pairs of
sessions (camera seeds seed + 1000 k; the first pair, k = 0, is that model error's own pair of
sessions, not run again) and reports the median throws to success of each learner (a session
that never succeeds counts as budget + 1); use it with camera noise. JSON's
``throws_simulated`` counts the throws made (and logged): the sessions of one seed share the
throws they have in common (the refined learner's first three are fixed-model steps).

The camera is noise-free by default (``--camera-noise-cm`` sets it), so the contraction is
the physics'. Writes DIR/aim_2d.png (the learning paths on the plate's face, |e_n| against n,
ρ predicted against observed) and DIR/aim_2d.json (every plotted number).
"""

from __future__ import annotations

import argparse
import copy
import math
import pathlib
import sys

import numpy as np
from matplotlib.figure import Figure

from analysis.shared.runner import add_throws_option, expect_throws, figure_parser, run_figure, save_png
from analysis.shared.throw_studies import SharedThrows, budget_of, provenance, reach
from diagrams.cli import float_in, int_in
from diagrams.learn import TOLERANCE, check_seeds, learn
from diagrams.logs import AttemptLog
from diagrams.throw.scenario import RANGES, Scenario, validate
from diagrams.throw.task import ThrowTask
from systems.learners.memo import fixed_model_eigenvalues

PROG = "python -m analysis.aim_2d"
THROWS, QUICK_THROWS = 10, 5
TARGET_LATERAL = 0.3  # [m]
SEED_STUDY_STRIDE = 1000  # the seed study's session k starts at camera seed seed + 1000 k
TAIL = 3  # the observed contraction's steps, the last of the fixed-model session
STEP = (2e-3, math.radians(1.0))  # the central differences' half-steps in (c [s], ψ [rad])
# (name, truth changes): the model ignores all of them.
CASES = [
    ("small: wind 1 m/s, δ = 0.5°", dict(wind_y=1.0, yaw_encoder_offset=math.radians(0.5))),
    ("large: wind 4 m/s, δ = 3°", dict(wind_y=4.0, yaw_encoder_offset=math.radians(3.0))),
    ("encoder scale 0.4 (|λ| > 1)", dict(wind_y=1.0, yaw_encoder_offset=math.radians(0.5),
                                         yaw_encoder_scale=0.4)),
]
QUICK_CASES = CASES
FIGSIZE, DPI = (14, 9), 100
METHODS = {"fixed": dict(marker="s", label="fixed-model"),
           "refined": dict(marker="^", label="refined-model")}


def case_scenario(base: Scenario, changes: dict, lateral: float, sigma: float) -> Scenario:
    s = copy.deepcopy(base)
    s.target.commands, s.target.lateral = 2, lateral
    s.truth.camera_noise_sigma = sigma
    for field, value in changes.items():
        setattr(s.truth, field, value)
    return validate(s)


def measured_jacobian(task: ThrowTask, c: np.ndarray, seed: int) -> tuple[np.ndarray, list]:
    """J by central differences of the true hit (no camera noise) at c; the throws made."""
    J, throws = np.empty((2, 2)), []
    for j, h in enumerate(STEP):
        dc = np.zeros(2)
        dc[j] = h
        hits = []
        for sign in (+1, -1):
            r = task.throw(c + sign * dc, seed=seed)
            throws.append(r)
            if r.hit_height_true is None or r.hit_lateral_true is None:
                raise ValueError(f"no hit at {c + sign * dc} ({r.status}: {r.message}): "
                                 "cannot measure J")
            hits.append(np.array([r.hit_height_true, r.hit_lateral_true]))
        J[:, j] = (hits[0] - hits[1]) / (2 * h)
    return J, throws


def contraction(errors: list, last: int | None = TAIL) -> float | None:
    """The geometric mean of ‖e_{n+1}‖/‖e_n‖ over the last `last` steps with n ≥ 1 (all of
    them with last None); None with fewer than 3 errors."""
    norms = [float(np.linalg.norm(e)) for e in errors if e is not None]
    ratios = [b / a for a, b in zip(norms[1:], norms[2:]) if a > 0]
    if last is not None:
        ratios = ratios[-last:]
    return float(np.exp(np.mean(np.log(ratios)))) if ratios else None


def session_json(session) -> dict:
    history = session.result.history
    return dict(
        method=session.method, stop_reason=session.result.stop_reason,
        converged_at=session.result.converged_at, throws_to_success=session.attempts_to_success,
        n=[r.n for r in history],
        command_ms=[float(r.c[0]) * 1e3 for r in history],
        azimuth_deg=[math.degrees(float(r.c[1])) for r in history],
        error_cm=[None if r.e is None else [float(x) * 100 for x in r.e] for r in history],
        hit_cm=[None if t.p is None else [float(x) * 100 for x in t.p] for t in session.attempts],
        status=[r.status for r in history], rule=[r.rule for r in history])


def measure(args, scenario: Scenario, log: AttemptLog) -> dict:
    budget = budget_of(args, default=THROWS, quick=QUICK_THROWS)
    cases = QUICK_CASES if args.quick else CASES
    # at most: per case 8 Jacobian throws and two sessions; the seed study's first pair is the
    # first case's own
    expect_throws(log, len(cases) * (8 + 2 * budget)
                  + (2 * budget * (args.seeds - 1) if args.seeds > 1 else 0))
    out, first_sessions, simulated = [], None, 0
    for name, changes in cases:
        s = case_scenario(scenario, changes, args.target_lateral_m, args.camera_noise_cm / 100)
        task = ThrowTask(s, log=log)
        c0 = task.model.S_hat_inv(task.p_d)
        # the refined session's first m + 1 = 3 throws are the fixed session's: made once
        shared = SharedThrows(task)
        sessions = {m: learn(shared, m, max_attempts=budget, tolerance=TOLERANCE, seed=args.seed,
                             stop_rule="first", stall_window=0)
                    for m in METHODS}
        if first_sessions is None:
            first_sessions = sessions
        case_simulated = shared.simulated
        refined = sessions["refined"].result
        c_star = refined.history[-1].c if refined.converged else c0
        local = {}
        for where, c in (("c0", c0), ("c_star", c_star)):
            if where == "c_star" and not refined.converged:
                local[where] = local["c0"]  # c* is c₀: the same throws, the same J
                continue
            J, throws = measured_jacobian(task, c, args.seed)
            case_simulated += len(throws)
            J_hat = task.model.J_hat(c)
            lam = fixed_model_eigenvalues(J, J_hat)
            local[where] = dict(c=[float(x) for x in c], J=J.tolist(), J_hat=J_hat.tolist(),
                                eigenvalues=[[float(z.real), float(z.imag)] for z in lam],
                                spectral_radius=float(np.max(np.abs(lam))))
        fixed_errors = [r.e for r in sessions["fixed"].result.history]
        observed = contraction(fixed_errors)
        simulated += case_simulated
        out.append(dict(
            name=name, truth=changes, at=local, c_star_converged=refined.converged,
            throws_simulated=case_simulated,
            eigenvalues=local["c_star"]["eigenvalues"],
            spectral_radius=local["c_star"]["spectral_radius"],
            observed_contraction=observed,
            observed_contraction_every_step=contraction(fixed_errors, None),
            sessions={m: session_json(v) for m, v in sessions.items()}))
    seed_study = None
    if args.seeds > 1:
        name, changes = cases[0]
        s = case_scenario(scenario, changes, args.target_lateral_m, args.camera_noise_cm / 100)
        shared = SharedThrows(ThrowTask(s, log=log))
        seed_study = dict(case=name, seeds=[args.seed + SEED_STUDY_STRIDE * k for k in range(args.seeds)],
                          throws_to_success={m: [] for m in METHODS})
        for seed in seed_study["seeds"]:
            for m in METHODS:
                if seed == args.seed:  # the first case's own session, from the same seed
                    session = first_sessions[m]
                else:
                    session = learn(shared, m, max_attempts=budget, tolerance=TOLERANCE, seed=seed,
                                    stop_rule="first", stall_window=0)
                seed_study["throws_to_success"][m].append(session.attempts_to_success)
        simulated += shared.simulated
        seed_study["median"] = {
            m: float(np.median([budget + 1 if k is None else k for k in v]))
            for m, v in seed_study["throws_to_success"].items()}
    return dict(figure="m = 2: aiming at a point on the plate", **provenance(args, scenario),
                seed_study=seed_study, throws_simulated=simulated,
                throw_budget=budget, tolerance_cm=TOLERANCE * 100,
                target_cm=[scenario.target.height * 100, args.target_lateral_m * 100],
                camera_noise_cm=args.camera_noise_cm, jacobian_steps=list(STEP), cases=out)


def plot(data: dict, path: pathlib.Path) -> None:
    cases = data["cases"]
    fig = Figure(figsize=FIGSIZE, layout="constrained")
    grid = fig.subplots(2, max(len(cases), 2), squeeze=False)
    target, tol = data["target_cm"], data["tolerance_cm"]
    for ax, case in zip(grid[0], cases):
        ax.add_patch(_square(target[1], target[0], tol))
        ax.plot(target[1], target[0], "k+", ms=14, label="target")
        for method, style in METHODS.items():
            hits = [h for h in case["sessions"][method]["hit_cm"] if h is not None]
            if hits:
                z, y = zip(*hits)
                ax.plot(y, z, ls=":", lw=0.8, color="k", marker=style["marker"], mfc="none",
                        label=style["label"])
                for k, (yy, zz) in enumerate(zip(y, z)):
                    ax.annotate(str(k), (yy, zz), fontsize=7, xytext=(3, 3),
                                textcoords="offset points")
        ax.set_title(case["name"], fontsize=10)
        ax.set_xlabel("lateral y [cm]")
        ax.set_ylabel("height z [cm]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.legend(fontsize=7)
    ax = grid[1][0]
    for case, colour in zip(cases, ("tab:blue", "tab:orange", "tab:red", "tab:green")):
        for method, style in METHODS.items():
            s = case["sessions"][method]
            # the success test's norm: ‖e‖∞ within the tolerance
            pts = [(n, max(abs(x) for x in e)) for n, e in zip(s["n"], s["error_cm"]) if e is not None]
            if pts:
                ax.semilogy(*zip(*pts), marker=style["marker"], mfc="none", color=colour,
                            ls="-" if method == "fixed" else "--",
                            label=f"{case['name'].split(':')[0]}, {method}")
    ax.axhline(tol, color="0.4", ls="--", lw=0.9)
    ax.set_xlabel("throw n")
    ax.set_ylabel(r"$\|e_n\|_\infty$ [cm]")
    ax.legend(fontsize=7)
    ax = grid[1][1]
    pred = [c["spectral_radius"] for c in cases]
    obs = [c["observed_contraction"] for c in cases]
    hi = max([*pred, *[o for o in obs if o is not None], 1.0]) * 1.1
    ax.plot([0, hi], [0, hi], color="0.6", lw=0.8)
    ax.fill_between([0, hi], [-0.1, hi - 0.1], [0.1, hi + 0.1], color="0.92")
    for c, p, o in zip(cases, pred, obs):
        if o is not None:
            ax.plot(p, o, "o")
            ax.annotate(c["name"].split(":")[0], (p, o), fontsize=8, xytext=(4, -10),
                        textcoords="offset points")
    ax.axvline(1.0, color="tab:red", lw=0.8, ls=":")
    ax.set_xlabel(r"predicted $\rho(I - \hat J^{-1} J)$")
    ax.set_ylabel(r"observed contraction of fixed-model learning")
    for extra in grid[1][2:]:
        extra.axis("off")
        lines = [f"{c['name']}: λ = " + ", ".join(
            f"{re:+.2f}{im:+.2f}i" for re, im in c["eigenvalues"]) for c in cases]
        extra.text(0, 1, "\n".join(lines), va="top", fontsize=8, family="monospace")
    fig.suptitle(f"Two commands (c, ψ) → (height, lateral): scenario {data['scenario']}, "
                 f"seed {data['seed']}, camera σ {data['camera_noise_cm']:g} cm")
    save_png(fig, path, dpi=DPI)


def _square(x, y, r):
    """The tolerance ‖e‖∞ ≤ r about (x, y): a square of side 2r, as the success test is."""
    from matplotlib.patches import Rectangle
    return Rectangle((x - r, y - r), 2 * r, 2 * r, color="0.85", zorder=0, label=f"±{r:g} cm (‖e‖∞)")


def summary(data: dict) -> str:
    parts = []
    for c in data["cases"]:
        f, r = c["sessions"]["fixed"], c["sessions"]["refined"]
        obs = c["observed_contraction"]
        parts.append(f"{c['name'].split(':')[0]}: ρ {c['spectral_radius']:.2f}, observed "
                     f"{'—' if obs is None else f'{obs:.2f}'}; fixed "
                     f"{f['throws_to_success'] or f['stop_reason']}, refined "
                     f"{r['throws_to_success'] or r['stop_reason']}")
    study = data.get("seed_study")
    if study:
        parts.append(f"median throws to success over {len(study['seeds'])} seeds: "
                     + ", ".join(f"{m} {v:g}" for m, v in study["median"].items()))
    return f"aim_2d ({data['scenario']}, seed {data['seed']}): " + "; ".join(parts)


def make_arg_parser() -> argparse.ArgumentParser:
    p = figure_parser(PROG, "m = 2: learn (c, ψ) to hit a point on the plate; J, Ĵ, λ.")
    add_throws_option(p, of="each session", default=THROWS, quick=QUICK_THROWS)
    low, high, _ = RANGES["target.lateral"]
    p.add_argument("--target-lateral-m", type=float_in(low, high, "m"), default=TARGET_LATERAL,
                   help=f"the target's lateral position (default {TARGET_LATERAL} m)")
    p.add_argument("--seeds", type=int_in(1, 1000), default=1,
                   help="seeded session pairs of the first model error (default 1: none)")
    p.add_argument("--camera-noise-cm", type=float_in(0.0, 100.0, "cm"), default=0.0,
                   help="the camera's σ for both readings (default 0: noise-free)")
    return p


def check(args, scenario: Scenario) -> None:
    """Before the first throw: the seed study does something, every session's seeds are
    camera seeds, and every case's model reaches the m = 2 target."""
    if args.seeds > 1 and args.camera_noise_cm == 0:
        raise ValueError("--seeds K > 1 needs --camera-noise-cm above 0 (without camera noise "
                         "every seed's session is the same)")
    budget = budget_of(args, default=THROWS, quick=QUICK_THROWS)
    check_seeds(args.seed + SEED_STUDY_STRIDE * (args.seeds - 1), budget)
    reach(*(case_scenario(scenario, changes, args.target_lateral_m, args.camera_noise_cm / 100)
            for _, changes in (QUICK_CASES if args.quick else CASES)))


def main(argv=None) -> int:
    return run_figure(argv, prog=PROG, parser=make_arg_parser(), name="aim_2d",
                      measure=measure, plot=plot, summary=summary, check=check, commands=(1, 2),
                      task="throw")


if __name__ == "__main__":
    sys.exit(main())
