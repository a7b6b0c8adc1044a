"""What the throw's studies share beyond ``analysis.shared.runner``: the scenario they study
(``scenario_for_analysis``: the throw's, --quick coarsening its step), the provenance every
figure's JSON records, the up-front checks of sessions (``reach``, ``session_check``,
``check_reach_of``) and ``SharedThrows``, a ThrowTask whose throws are remembered by (c, seed)
for studies whose learners share their first throws."""

from __future__ import annotations

from typing import Callable

import numpy as np

from diagrams.learn import check_seeds
from diagrams.throw.checks import check_reach
from diagrams.throw.results import ThrowResult
from diagrams.throw.scenario import QUICK_TIME_STEP, Scenario, load_scenario
from diagrams.throw.task import ThrowTask


def scenario_for_analysis(name_or_path: str | None, quick: bool = False) -> Scenario:
    """The scenario a script studies (default paper.yaml); --quick coarsens its time step."""
    scenario = load_scenario(name_or_path)
    if quick:
        scenario.simulation.time_step = QUICK_TIME_STEP
    return scenario


def provenance(args, scenario: Scenario) -> dict:
    """What every figure's JSON records about the run that made it."""
    return dict(scenario=scenario.name, scenario_arg=args.scenario, seed=args.seed,
                quick=args.quick, time_step_s=scenario.simulation.time_step,
                path=scenario.simulation.path, flight_model=scenario.simulation.flight_model)


def reach(*scenarios: Scenario) -> None:
    """ValueError ("target out of reach: ...") unless every scenario's model reaches its
    target: a session there would end before its first throw (``diagrams.throw.checks``)."""
    for scenario in scenarios:
        check_reach(scenario)


def budget_of(args, *, default: int, quick: int) -> int:
    """The throw budget a run asked for: --throws, else the script's default (--quick's)."""
    return args.throws or (quick if args.quick else default)


def session_check(*, default: int, quick: int) -> Callable:
    """The ``check`` of a script of sessions from --seed with a --throws budget: every seed
    the budget uses is a camera seed, and the model reaches the target (before any throw)."""
    def check(args, scenario: Scenario) -> None:
        check_seeds(args.seed, budget_of(args, default=default, quick=quick))
        reach(scenario)
    return check


def check_reach_of(args, scenario: Scenario) -> None:
    """The ``check`` of a study whose sessions start at the scenario's own Ŝ⁻¹(p_d)."""
    reach(scenario)


class SharedThrows:
    """A ThrowTask whose throws are remembered by (c, seed), so learners share them.

    A throw is a deterministic function of its command and seed, and learners that start with
    fixed-model steps make the same first throws (the refined learners take them until they
    have m + 1 measurements: two for m = 1, three for m = 2), so those throws of each seed are
    simulated once. For m = 2 the command c is (c, ψ), remembered exactly.
    """

    def __init__(self, task: ThrowTask):
        self.task, self.scenario, self.model = task, task.scenario, task.model
        self.m, self.p_d, self.sigma = task.m, task.p_d, task.sigma
        self._done: dict[tuple[float, int], ThrowResult] = {}
        self.simulated = 0

    def begin(self, *, seed: int = 0) -> None:
        return self.task.begin(seed=seed)

    def throw(self, c, *, seed: int = 0) -> ThrowResult:
        commands = np.asarray(c, dtype=float).reshape(-1)
        c = float(commands[0]) if self.m == 1 else commands.copy()
        key = (tuple(commands[:self.m].tolist()), int(seed))
        if key not in self._done:
            self._done[key] = self.task.throw(c, seed=seed)
            self.simulated += 1
        return self._done[key]

    __call__ = attempt = throw
