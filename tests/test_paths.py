"""The two simulation paths as objects of their own (``diagrams.paths``): each returns one
run record that scoring reads without asking which path ran; a Meshcat records the path the
numbers come from."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import scenario_from_yaml
from pydrake.geometry import Meshcat

from diagrams.paths import FastPath, ReferencePath, RunRecord
from diagrams.task import ThrowTask


@pytest.fixture(scope="module")
def meshcat():
    return Meshcat()


def test_each_scenario_path_is_its_own_object_and_returns_one_record(task):
    assert isinstance(task.path, FastPath)
    reference = ThrowTask(scenario_from_yaml("simulation:\n  path: reference\n"))
    assert isinstance(reference.path, ReferencePath)
    for t in (task, reference):
        record = t.path.run(0.150, None, 3)
        assert isinstance(record, RunRecord) and not record.failure
        # Scoring reads the record alone: the same throw from the record as from the task.
        assert t._result(record, 0.150, 3).to_json() == t.throw(0.150, seed=3).to_json()


def test_a_meshcat_records_the_fast_path_the_numbers_come_from(task, meshcat):
    watched = ThrowTask(meshcat=meshcat)
    assert isinstance(watched.path, FastPath)  # a Meshcat no longer switches to the reference
    result = watched.throw(0.150, seed=3)
    assert result.to_json() == task.throw(0.150, seed=3).to_json()  # bit for bit
    # The ball's path: the swing diagram's logger, then the flight diagram's, to the plate.
    path = watched.last_ball_path
    assert path.shape[0] == 3 and path.shape[1] > 1000
    assert abs(path[0, 0] - (-0.130)) < 0.01  # from the seat at 225°
    plate_x = watched.scenario.target.plate_x
    assert plate_x - 0.1 < path[0, -1] <= plate_x  # to the plate's face
    assert abs(path[2, -1] - result.hit_height_true) < 0.02
    x = path[0]
    assert np.all(np.diff(x[x > 0.3]) > 0)  # one flight, forward
    assert np.max(np.linalg.norm(np.diff(path, axis=1), axis=0)) < 0.01  # no jump at the hand-off
    # The flight's visualizer draws into the swing's scene: the arm is still there.
    assert meshcat.HasPath("/drake/visualizer/arm/link")
    assert meshcat.HasPath("/drake/visualizer/ball/ball")
