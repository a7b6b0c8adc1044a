"""A local model on top of the structural model (AI Memo 1006, Sec. 3).

    python -m analysis.local_model [--out DIR] [--scenario NAME_OR_FILE] [--seed N]
                                   [--seeds K] [--quick] [--workers N] [--dask ADDRESS]

Refined-model learning (Eq. 19–21) keeps only the last m + 1 attempts; the local model
(`systems.learners.local_model.LocalModelLearner`) keeps Ŝ and fits p ≈ Ŝ(c) + a + B x(c) to *all*
of them by recursive least squares with forgetting (ρ = 0.9), x(c) = c − c̄ (the command
basis, the default) or Ŝ(c) − Ŝ(c̄) (the model basis, exact for a wrong link length). The
study of `analysis.shared.two_models` (the scenario's model and the 0.40 m model, camera noise
σ = 1 cm; K sessions each, default 8, --quick 1, of 20 throws, --quick 5) with both bases
beside refined- and fixed-model learning; the RMS true miss over throws 6–20 says what
using every attempt buys against noise. Writes DIR/local_model.png, DIR/local_model.json.xz
(every session's throws) and DIR/local_model.throws.jsonl.xz.
"""

from __future__ import annotations

import sys

from analysis.shared import two_models
from analysis.shared.two_models import QUICK_THROWS, Learner  # noqa: F401  (QUICK_THROWS: its --quick budget)

PROG = "python -m analysis.local_model"
THROWS, SEEDS = 20, 8
LEARNERS = {
    "local": Learner("local", {"sigma": two_models.SIGMA}, "local model, c − c̄ basis",
                     "tab:orange", "P"),
    "local_model_basis": Learner("local", {"sigma": two_models.SIGMA, "basis": "model"},
                                 "local model, Ŝ(c) − Ŝ(c̄) basis", "tab:brown", "X"),
    "refined": Learner("refined", {}, "refined-model (Eq. 19–21)", "tab:blue", "D"),
    "fixed": Learner("fixed", {}, "fixed-model (Eq. 6–9)", "k", "s"),
}


def main(argv=None) -> int:
    return two_models.main(
        argv, prog=PROG, name="local_model", learners=LEARNERS, throws=THROWS, seeds=SEEDS,
        description="Memo Sec. 3: a local model on Ŝ fitted to every attempt, against "
                    "refined- and fixed-model learning, on the scenario's model and a 0.40 m "
                    "model.",
        figure="memo Sec. 3: a local model on the structural model",
        title="A local model on Ŝ against refined-model learning (memo Sec. 3)")


if __name__ == "__main__":
    sys.exit(main())
