"""Modular learning against task-level learning (AI Memo 1006, Sec. 3).

    python -m analysis.modular [--out DIR] [--scenario NAME_OR_FILE] [--seed N] [--seeds K]
                               [--quick] [--workers N] [--dask ADDRESS]

The memo: "learning can be applied to each module independently. This modular learning
approach can guarantee convergence in certain cases where task-level learning actually
degrades performance." The study of `analysis.two_models` (the scenario's model and the
0.40 m model, camera noise σ = 1 cm; K sessions each, default 8, --quick 1, of 15 throws,
--quick 5) with three learners: modular learning (`systems.modular.ModularLearner`: the
arm's release angle and rate from the encoders, the flight's radius from the camera, the
composed Ŝ_mod inverted), fixed-model (Eq. 6–9) and refined-model (Eq. 19–21) learning.
For the modular learner the fitted modules at its last command are reported beside the
truth there. Writes DIR/modular.png (|true miss| against throw, per learner, both models),
DIR/modular.json (every session's throws) and DIR/modular.throws.jsonl.
"""

from __future__ import annotations

import argparse
import sys

from analysis import two_models
from analysis.runner import figure_parser, run_figure
from analysis.two_models import Learner
from diagrams.cli import int_in

PROG = "python -m analysis.modular"
THROWS, QUICK_THROWS = 15, 5
SEEDS, QUICK_SEEDS = 8, 1
LEARNERS = {
    "modular": Learner("modular", {}, "modular (arm + flight modules)", "tab:red", "o"),
    "fixed": Learner("fixed", {}, "fixed-model (Eq. 6–9)", "k", "s"),
    "refined": Learner("refined", {}, "refined-model (Eq. 19–21)", "tab:blue", "D"),
}


def measure(args, scenario, log) -> dict:
    return two_models.measure(
        args, scenario, log, learners=LEARNERS,
        budget=QUICK_THROWS if args.quick else THROWS,
        n_seeds=args.seeds or (QUICK_SEEDS if args.quick else SEEDS),
        figure="memo Sec. 3: modular against task-level learning",
        title="Modular against task-level learning (memo Sec. 3)", prog=PROG)


def make_arg_parser() -> argparse.ArgumentParser:
    p = figure_parser(PROG, "Memo Sec. 3: modular learning (arm and flight modules from the "
                      "encoders) against fixed- and refined-model learning, on the scenario's "
                      "model and a 0.40 m model.",
                      seed_help="base camera seed of the first session (session k: seed + 100 k)",
                      workers=True)
    p.add_argument("--seeds", type=int_in(1, 1000), default=None,
                   help=f"sessions per model and learner (default {SEEDS}; --quick {QUICK_SEEDS})")
    return p


def main(argv=None) -> int:
    return run_figure(argv, prog=PROG, parser=make_arg_parser(), name="modular",
                      measure=measure, plot=two_models.plot,
                      summary=lambda data: two_models.summary("modular", data))


if __name__ == "__main__":
    sys.exit(main())
