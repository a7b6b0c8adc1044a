"""Numerical fidelity: halving the plant's time step moves the hit by less than 1 cm."""

import pytest

from diagrams.throw.scenario import default_scenario
from diagrams.throw.task import ThrowTask


def _task(time_step):
    scenario = default_scenario()
    scenario.truth.camera_noise_sigma = 0.0
    scenario.simulation.time_step = time_step
    return ThrowTask(scenario)


@pytest.fixture(scope="module")
def tasks():
    dt = default_scenario().simulation.time_step
    return _task(dt), _task(dt / 2)


@pytest.mark.parametrize("command_ms", [130, 140, 150, 160, 170])
def test_halving_the_time_step_changes_the_hit_height_by_less_than_1_cm(tasks, command_ms):
    coarse, fine = (t.throw(command_ms * 1e-3) for t in tasks)
    assert coarse.status == fine.status == "hit"
    assert abs(coarse.hit_height - fine.hit_height) < 0.01
