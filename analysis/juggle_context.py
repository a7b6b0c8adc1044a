"""Why the learners that remember commands lose the juggled ball: one juggle each of
the refined (secant), Kalman and local learners, hit by hit, beside what the model says of it.

    python -m analysis.juggle_context [--out docs/figures] [--scenario NAME_OR_FILE] [--seed 0]
                                      [--hits 30] [--quick]

Writes OUT/juggle_context.png and OUT/juggle_context.json (every plotted number). Each juggle is
``learn(task, METHOD)`` under the juggle's session defaults (stop rule "never"), as the hits
study runs it, the learners unchanged; what is shown is computed from the session's commands
c_n, errors e_n and contexts s_n (the incoming ball of hit n) with the task's model Ŝ(c; s):

- refined (Eq. 19–21): for each secant step, the window's ΔC = [c_i − c_n], ΔE = [e_i − e_n]
  and their condition numbers; the secant's slope ΔE ΔC⁻¹ against the model's Ĵ(c_n; s_n);
  and ΔE's parts: the context's, Ŝ(c_i; s_i) − Ŝ(c_i; s_n) (what the ball's change alone does
  to p at the same command), and the command's, Ŝ(c_i; s_n) − Ŝ(c_n; s_n). The slope with the
  context's part taken out, (ΔE − context) ΔC⁻¹, says how much of the secant's error is the
  context and how much the rest (the conditioning of ΔC, noise, the model's own errors).
- kalman: the zero-error command z_n = Ŝ⁻¹(Ŝ(c_n) − e_n; s_n) each ball points to (the
  filter's pseudo-measurement), the command it gave (its estimate of one constant c*), and the
  incoming ball's vertical speed.
- local (the seed ``--seed`` and the first of the next seeds at which it loses the ball):
  ‖B‖ of its fitted correction p ≈ Ŝ(c; s) + a + B(c − c̄) against ‖Ĵ‖ (Ĵ at the last command,
  where its Newton starts, in the new ball's context), and the condition number of its
  corrected slope Ĵ + B there, as each command was chosen.
"""

from __future__ import annotations

import pathlib
import sys

import numpy as np

from analysis.shared.runner import run_figure, save_png, study_parser
from diagrams.cli import int_in
from diagrams.cli import seed as seed_type
from diagrams.juggle.task import JuggleTask
from diagrams.learn import check_seeds, learn, make_learner
from systems.learners.vectors import condition_number

PROG = "python -m analysis.juggle_context"
NAME = "juggle_context"
LOCAL_SEEDS = 20  # seeds tried (seed, seed + 1000, …) for a local juggle that loses the ball


def _nested(x) -> list:
    """An array (a vector or a matrix: J) as nested lists of floats, its shape kept."""
    return np.asarray(x, dtype=float).tolist()


def _rel(A: np.ndarray, B: np.ndarray) -> float:
    """‖A − B‖_F / ‖B‖_F."""
    return float(np.linalg.norm(A - B) / np.linalg.norm(B))


def secant_parts(model, cs, es, contexts) -> dict:
    """The secant step's window taken apart (module docstring): the last len(cs) measured attempts,
    the newest last, and the context each was made in; ``model`` has set_context, S_hat, J_hat."""
    c_n, e_n, s_n = cs[-1], es[-1], contexts[-1]
    dC = np.column_stack([c - c_n for c in cs[:-1]])
    dE = np.column_stack([e - e_n for e in es[:-1]])
    context_part, command_part = [], []
    for c, s in zip(cs[:-1], contexts[:-1]):
        model.set_context(s)
        own = np.asarray(model.S_hat(c), dtype=float)
        model.set_context(s_n)
        here = np.asarray(model.S_hat(c), dtype=float)
        context_part.append(own - here)
        command_part.append(here - np.asarray(model.S_hat(c_n), dtype=float))
    model.set_context(s_n)
    J_hat = np.atleast_2d(model.J_hat(c_n))
    context_part, command_part = np.column_stack(context_part), np.column_stack(command_part)
    J_secant = dE @ np.linalg.inv(dC)
    J_without_context = (dE - context_part) @ np.linalg.inv(dC)
    return dict(cond_dC=condition_number(dC), cond_dE=condition_number(dE),
                cond_J_hat=condition_number(J_hat), norm_dE=float(np.linalg.norm(dE)),
                norm_context=float(np.linalg.norm(context_part)),
                norm_command=float(np.linalg.norm(command_part)),
                J_hat=_nested(J_hat), J_secant=_nested(J_secant),
                J_without_context=_nested(J_without_context),
                secant_error=_rel(J_secant, J_hat), without_context_error=_rel(J_without_context, J_hat))


def _juggle(task, learner, *, hits: int, seed: int, on_throw=None):
    return learn(task, learner, max_attempts=hits, seed=seed, on_attempt=on_throw)


def _contexts(task, session) -> list:
    """The context each attempt was chosen in: begin's, then each result's."""
    first = task.begin(seed=session.attempts[0].seed)  # the same drop, the same camera seed
    return [first] + [r.context for r in session.attempts[:-1]]


def _rows(session, contexts) -> list:
    return [dict(n=r.n, c=_nested(r.c), e=None if r.e is None else _nested(r.e), status=r.status,
                 rule=r.rule, incoming=_nested(s)) for r, s in zip(session.result.history, contexts)]


def refined(task, *, hits: int, seed: int) -> dict:
    session = _juggle(task, make_learner(task, "refined"), hits=hits, seed=seed)
    contexts = _contexts(task, session)
    history = session.result.history
    m, steps = task.m, []
    measured = [k for k, r in enumerate(history) if r.e is not None]
    for j in range(m, len(measured)):
        window = measured[j - m:j + 1]
        n = window[-1]
        if n + 1 >= len(history) or history[n + 1].rule != "secant":
            continue
        parts = secant_parts(task.model, [history[k].c for k in window], [history[k].e for k in window],
                             [contexts[k] for k in window])
        steps.append(dict(after_hit=n, **parts))
    return dict(seed=seed, hits=_rows(session, contexts), steps=steps,
                consecutive_hits=sum(r.status == "hit" for r in session.attempts),
                stop_reason=session.result.stop_reason)


def kalman(task, *, hits: int, seed: int) -> dict:
    session = _juggle(task, make_learner(task, "kalman"), hits=hits, seed=seed)
    contexts = _contexts(task, session)
    zero_error = []
    for r, s in zip(session.result.history, contexts):
        if r.e is None:
            zero_error.append(None)
            continue
        task.model.set_context(s)
        zero_error.append(_nested(task.model.S_hat_inv(task.model.S_hat(r.c) - r.e)))
    return dict(seed=seed, hits=_rows(session, contexts), zero_error_command=zero_error,
                consecutive_hits=sum(r.status == "hit" for r in session.attempts),
                stop_reason=session.result.stop_reason)


def local(task, *, hits: int, seed: int) -> dict:
    def one(s):
        learner = make_learner(task, "local")
        trace = []

        def on_throw(record, result):
            a, B, _ = learner.correction  # fitted from the readings before this command
            # Ĵ where Newton started, the last command, in this hit's context (the model's)
            J = np.atleast_2d(task.model.J_hat(trace[-1]["c"] if trace else record.c))
            trace.append(dict(n=record.n, norm_B=float(np.linalg.norm(B)),
                              norm_J_hat=float(np.linalg.norm(J)),
                              cond_corrected=condition_number(J + B), status=record.status,
                              c=_nested(record.c)))

        session = _juggle(task, learner, hits=hits, seed=s, on_throw=on_throw)
        return dict(seed=s, consecutive_hits=sum(r.status == "hit" for r in session.attempts),
                    stop_reason=session.result.stop_reason, trace=trace)

    runs = [one(seed)]
    for k in range(1, LOCAL_SEEDS):
        run = one(seed + 1000 * k)
        if run["consecutive_hits"] < hits:
            runs.append(run)
            break
    return dict(runs=runs, seeds_tried=LOCAL_SEEDS)


def measure(args, scenario, log) -> dict:
    task = JuggleTask(scenario)
    return dict(scenario=scenario.name, seed=args.seed, hits_budget=args.hits, p_d=_nested(task.p_d),
                refined=refined(task, hits=args.hits, seed=args.seed),
                kalman=kalman(task, hits=args.hits, seed=args.seed),
                local=local(task, hits=args.hits, seed=args.seed))


def plot(data: dict, path: pathlib.Path) -> None:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    ax = axes[0]
    steps = data["refined"]["steps"]
    n = [s["after_hit"] for s in steps]
    ax.semilogy(n, [s["cond_dC"] for s in steps], "o-", label="cond ΔC")
    ax.semilogy(n, [s["secant_error"] for s in steps], "s-", label="‖ΔE ΔC⁻¹ − Ĵ‖ / ‖Ĵ‖")
    ax.semilogy(n, [s["without_context_error"] for s in steps], "^-", label="the same, context removed")
    ax.semilogy(n, [s["norm_context"] / s["norm_command"] for s in steps], "d--",
                label="‖ΔE's context part‖ / ‖command part‖")
    ax.set_xlabel("secant step after hit n")
    ax.set_title(f"refined, seed {data['refined']['seed']}: {data['refined']['consecutive_hits']} hits")
    ax.legend(fontsize=8)
    ax = axes[1]
    hits = data["kalman"]["hits"]
    z = data["kalman"]["zero_error_command"]
    ax.plot([h["n"] for h in hits], [h["c"][0] for h in hits], "o-", label="v_p commanded (the filter's c*)")
    ax.plot([h["n"] for h, zz in zip(hits, z) if zz], [zz[0] for zz in z if zz], "s--",
            label="v_p this ball needed (z_n)")
    ax.plot([h["n"] for h in hits], [-h["incoming"][5] for h in hits], "^:", label="incoming ball's −v_z")
    ax.set_xlabel("hit n")
    ax.set_ylabel("m/s")
    ax.set_title(f"kalman, seed {data['kalman']['seed']}: {data['kalman']['consecutive_hits']} hits")
    ax.legend(fontsize=8)
    ax = axes[2]
    for run in data["local"]["runs"]:
        t = [x for x in run["trace"] if x["norm_B"] > 0]  # B = 0 until two readings
        ax.semilogy([x["n"] for x in t], [x["norm_B"] / x["norm_J_hat"] for x in t], "o-",
                    label=f"‖B‖/‖Ĵ‖, seed {run['seed']} ({run['consecutive_hits']} hits)")
    ax.set_xlim(-0.5, 15.5)
    ax.set_xlabel("hit n (the first 16)")
    ax.set_title("local: the fitted slope correction B")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_png(fig, path, dpi=110)
    plt.close(fig)


def made(data: dict) -> int:
    """The attempts of the study's juggles."""
    return (len(data["refined"]["hits"]) + len(data["kalman"]["hits"])
            + sum(len(run["trace"]) for run in data["local"]["runs"]))


def make_arg_parser():
    p = study_parser(PROG, __doc__.splitlines()[0], task="juggle")
    p.add_argument("--seed", type=seed_type, default=0, help="seed of the juggles (local: then +1000 each)")
    p.add_argument("--hits", type=int_in(5, 1000), default=None, help="the budget (default 30)")
    p.add_argument("--quick", action="store_true", help="a budget of 8 hits")
    return p


def check(args, scenario) -> None:
    """Every seed the juggles may use (the local ones' seed + 1000 k + n) is a camera seed;
    fills in the budget."""
    args.hits = args.hits or (8 if args.quick else 30)
    check_seeds(args.seed + 1000 * (LOCAL_SEEDS - 1), args.hits)


def summary(data: dict) -> str:
    lines = []
    for s in data["refined"]["steps"]:
        lines.append(f"refined, secant after hit {s['after_hit']}: cond ΔC {s['cond_dC']:.0f}, "
                     f"ΔE {s['cond_dE']:.0f}; "
                     f"‖ΔE ΔC⁻¹ − Ĵ‖/‖Ĵ‖ {s['secant_error']:.2f}, context removed "
                     f"{s['without_context_error']:.2f}; ‖ΔE's context part‖ "
                     f"{s['norm_context']:.3f} m, command part {s['norm_command']:.3f} m")
    k = data["kalman"]
    lines.append(f"kalman: {k['consecutive_hits']} hits; v_p commanded "
                 + ", ".join(f"{h['c'][0]:.2f}" for h in k["hits"]) + "; needed "
                 + ", ".join("—" if z is None else f"{z[0]:.2f}" for z in k["zero_error_command"])
                 + " m/s")
    for run in data["local"]["runs"]:
        worst = max(run["trace"], key=lambda x: x["norm_B"] / x["norm_J_hat"])
        lines.append(f"local, seed {run['seed']}: {run['consecutive_hits']} hits "
                     f"({run['stop_reason']}); largest ‖B‖/‖Ĵ‖ "
                     f"{worst['norm_B'] / worst['norm_J_hat']:.2f} at hit {worst['n']}")
    return "\n".join(lines)


def main(argv=None) -> int:
    return run_figure(argv, prog=PROG, parser=make_arg_parser(), task="juggle",
                      name=NAME, measure=measure, plot=plot, summary=summary, check=check,
                      log=None, made=made)


if __name__ == "__main__":
    sys.exit(main())
