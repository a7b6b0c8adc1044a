"""Modular learning against task-level learning (AI Memo 1006, Sec. 3).

    python -m analysis.modular [--out DIR] [--scenario NAME_OR_FILE] [--seed N] [--seeds K]
                               [--quick] [--workers N] [--dask ADDRESS]

The memo: "learning can be applied to each module independently. This modular learning
approach can guarantee convergence in certain cases where task-level learning actually
degrades performance." The study of `analysis.shared.two_models` (the scenario's model and the
0.40 m model, camera noise σ = 1 cm; K sessions each, default 8, --quick 1, of 15 throws,
--quick 5) with three learners: modular learning (`systems.learners.modular.ModularLearner`: the
arm's release angle and rate from the encoders, the flight's radius from the camera, the
composed Ŝ_mod inverted), fixed-model (Eq. 6–9) and refined-model (Eq. 19–21) learning.
For the modular learner the fitted modules at its last command are reported beside the
truth there. Writes DIR/modular.png (|true miss| against throw, per learner, both models),
DIR/modular.json.xz (every session's throws) and DIR/modular.throws.jsonl.xz.
"""

from __future__ import annotations

import sys

from analysis.shared import two_models
from analysis.shared.two_models import QUICK_THROWS, Learner  # noqa: F401  (QUICK_THROWS: its --quick budget)

PROG = "python -m analysis.modular"
THROWS, SEEDS = 15, 8
LEARNERS = {
    "modular": Learner("modular", {}, "modular (arm + flight modules)", "tab:red", "o"),
    "fixed": Learner("fixed", {}, "fixed-model (Eq. 6–9)", "k", "s"),
    "refined": Learner("refined", {}, "refined-model (Eq. 19–21)", "tab:blue", "D"),
}


def main(argv=None) -> int:
    return two_models.main(
        argv, prog=PROG, name="modular", learners=LEARNERS, throws=THROWS, seeds=SEEDS,
        description="Memo Sec. 3: modular learning (arm and flight modules from the "
                    "encoders) against fixed- and refined-model learning, on the scenario's "
                    "model and a 0.40 m model.",
        figure="memo Sec. 3: modular against task-level learning",
        title="Modular against task-level learning (memo Sec. 3)")


if __name__ == "__main__":
    sys.exit(main())
