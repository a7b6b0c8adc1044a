"""Learning sessions on the simulated robot, for the analysis scripts."""

from __future__ import annotations

from diagrams.learn import METHODS, Session, learn

__all__ = ["METHODS", "Session", "learn", "scenario_for_analysis"]
from diagrams.scenario import Scenario, load_scenario


def scenario_for_analysis(name_or_path: str | None, *, quick: bool = False) -> Scenario:
    """The scenario a script studies; --quick coarsens the time step for a fast smoke run."""
    scenario = load_scenario(name_or_path)
    if quick:
        scenario.simulation.time_step = 1e-4
    return scenario
