"""What a run's scenario and learner decide, checked before the first throw.

Each check is cheap (the model Ŝ only: no diagram is built, nothing is simulated) and raises
a ValueError whose words the programs print as their one-line refusal:

- ``first_command(scenario)``: the inverse model's first command c₀ = Ŝ⁻¹(p_d) (the duration
  [s] for m = 1, [c, ψ] for m = 2); "target out of reach: ..." when the scenario's model
  cannot reach its target (every session would then end before its first throw);
- ``check_learner(method, m)``: a learner the throw offers (``diagrams.learn.learner_names``)
  that learns the task of m commands (``diagrams.learn.check_learner`` asks the throw's spec);
- ``check_commands(scenario, supported, what)``: a study of the m = 1 task given an m = 2
  scenario (or the other way round).
"""

from __future__ import annotations

import numpy as np

from diagrams.learn import check_learner as check_learner_of
from diagrams.throw.scenario import Scenario
from diagrams.throw.task import model_of

__all__ = ["check_commands", "check_learner", "check_reach", "first_command"]

def _p_d(scenario: Scenario) -> np.ndarray:
    target = scenario.target
    return np.array([target.height] if target.commands == 1 else [target.height, target.lateral])


def first_command(scenario: Scenario):
    """c₀ = Ŝ⁻¹(p_d) of the scenario's model: a float [s] (m = 1) or [c, ψ] (m = 2);
    ValueError "target out of reach: ..." if the model cannot reach the target."""
    try:
        c = np.asarray(model_of(scenario).S_hat_inv(_p_d(scenario)), dtype=float).reshape(-1)
    except ValueError as e:
        raise ValueError(f"target out of reach: {e}") from None
    return float(c[0]) if scenario.target.commands == 1 else c


def check_reach(scenario: Scenario) -> None:
    """ValueError unless the scenario's model reaches its target (see ``first_command``)."""
    first_command(scenario)


def check_learner(method: str, m: int, *, bracket: bool = False) -> None:
    """ValueError unless the throw's learner ``method`` learns a throw of m commands (and, with
    ``bracket``, the refined learner's bracketing, an m = 1 safeguard): the shared check on the
    throw's spec, its message naming the scenario's field."""
    check_learner_of("throw", method, m, bracket=bracket, source=f"target.commands: {m}")


def check_commands(scenario: Scenario, supported: tuple[int, ...], what: str) -> None:
    """ValueError unless ``what`` (a study) supports the scenario's m (target.commands)."""
    m = scenario.target.commands
    if m not in supported:
        only = " or ".join(f"m = {k}" for k in supported)
        raise ValueError(f"{what} studies the {only} task, and this scenario has m = {m} "
                         f"(target.commands: {m})")
