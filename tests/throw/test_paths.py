"""The two simulation paths as objects of their own (``diagrams.throw.paths``): each returns one
run record that scoring reads without asking which path ran; a Meshcat records the path the
numbers come from."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from pydrake.common import RandomDistribution, RandomGenerator
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator
from pydrake.systems.primitives import RandomSource

from diagrams.throw.noise import lateral_seed, unit_gaussian_draws
from diagrams.throw.paths import FastPath, ReferencePath
from diagrams.throw.records import Handoff, RunRecord
from diagrams.throw.settle_cache import SettleCache
from diagrams.throw.task import ThrowTask
from systems.throw.release_detector import Release
from tests.helpers import scenario_from_yaml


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
    # The same throw: bit for bit up to the hand-off; in the flight the visualizer's frames end
    # steps of the error-controlled RK3 too (the continuous flight model has no 1 kHz events
    # they would fall on), so the hit agrees to nanometres (measured 8.5e-9 m, 7.8e-8 s).
    a, b = result.to_json(), task.throw(0.150, seed=3).to_json()
    near = {"hit_height_true_m", "hit_height_m", "error_m", "flight_time_s"}
    assert list(a) == list(b) and {k: a[k] for k in a if k not in near} == \
        {k: b[k] for k in b if k not in near}
    assert all(abs(a[k] - b[k]) < 1e-6 for k in near), {k: a[k] - b[k] for k in near}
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


def test_the_unit_draws_are_the_random_sources_own_without_simulating_it():
    source = RandomSource(RandomDistribution.kGaussian, 1, 1e3)
    seeds = list(range(200)) + [lateral_seed(s) for s in range(50)] + [2**32 - 1]
    for seed in seeds:
        context = source.CreateDefaultContext()
        source.SetRandomContext(context, RandomGenerator(seed))
        first = context.get_discrete_state_vector().GetAtIndex(0)
        Simulator(source, context).AdvanceTo(0.0)  # its periodic update at t = 0
        second = context.get_discrete_state_vector().GetAtIndex(0)
        assert unit_gaussian_draws(seed) == [first, second], seed  # bit for bit


def test_the_monitor_ends_the_swing_at_the_first_step_past_the_swing_not_on_a_poll(task):
    c = 0.14731  # the swing's end plus 20 ms is not on the plant's 50 µs grid
    record = task.path.run(c, None, 3)
    step = task.scenario.simulation.time_step
    after_swing = task.swing_start + c + task.path.handoff_after_swing
    t = record.handoff.time
    assert after_swing <= t < after_swing + step
    assert abs(t / step - round(t / step)) < 1e-6  # a step of the plant, not the 20 ms mark


def test_a_release_final_late_is_handed_over_at_the_next_step():
    fresh = ThrowTask()
    fresh.path.handoff_after_swing = -1.0  # hand over as soon as the release is final
    c = 0.150
    record = fresh.path.run(c, None, 3)
    t, step = record.handoff.time, fresh.scenario.simulation.time_step
    assert t < fresh.swing_start + c  # within the swing: no 20 ms mark, no 10 ms poll

    def phase_at(when):
        context = fresh.path.start(c, None, 3)
        simulator = Simulator(fresh.diagram, context)
        simulator.Initialize()
        simulator.AdvanceTo(when)
        return fresh.parts.release.read(fresh.parts.release.GetMyContextFromRoot(context))["phase"]

    # Final at the step just before the hand-off (its sample lies within the last step).
    assert phase_at(t) == Release.RELEASED and phase_at(t - 1.5 * step) != Release.RELEASED


def test_the_hand_off_is_plain_numbers_and_carries_all_the_flight_needs(task):
    record = task.path.run(0.150, None, 7)
    h = record.handoff
    assert isinstance(h, Handoff) and dataclasses.is_dataclass(h)
    # The continuous flight model's drag holds no force (the sampled model's: a 3-vector,
    # test_the_sampled_models_hand_off_carries_the_drags_held_force).
    assert h.ball_q.shape == (7,) and h.ball_v.shape == (6,) and h.drag_force is None
    assert list(h.noise_draws) == [unit_gaussian_draws(7)[1]]
    assert h.monitor_state[0] == 0.0 and math.isfinite(h.time)
    # Rebuilt from plain lists, the hand-off alone flies the same flight, to the bit.
    impact = _flown_from_plain_lists(task, h, 0.150)
    assert impact["status"] == record.impact["status"]
    assert impact["z_true"] == record.impact["z_true"] and impact["t"] == record.impact["t"]


def _flown_from_plain_lists(task, h: Handoff, c: float) -> dict:
    """The impact of the flight from the hand-off h rebuilt from plain lists and numbers."""
    plain = Handoff(**{k: (v if np.isscalar(v) or v is None else np.array(list(v)))
                       for k, v in dataclasses.asdict(h).items()})
    _, flight_context = task.path.fly(plain, task.path.end_time(c))
    monitor = task.path.flight_parts()[0].monitor
    return monitor.read(monitor.GetMyContextFromRoot(flight_context))


def test_the_sampled_models_hand_off_carries_the_drags_held_force():
    # The robot before (diagrams/scenarios/sampled.yaml): the drag held for 1 ms crosses the
    # hand-off as its force (3), and the hand-off alone, from plain lists, flies the same
    # flight to the bit.
    from diagrams.throw.scenario import load_scenario
    sampled = ThrowTask(load_scenario("sampled"))
    record = sampled.path.run(0.150, None, 7)
    h = record.handoff
    assert h.drag_force.shape == (3,) and np.all(np.isfinite(h.drag_force)) and h.drag_force[0] < 0
    impact = _flown_from_plain_lists(sampled, h, 0.150)
    assert impact["z_true"] == record.impact["z_true"] and impact["t"] == record.impact["t"]


def test_the_scenarios_configs_are_applied_to_the_built_plant_and_the_flight(task):
    from pydrake.systems.analysis import ExtractSimulatorConfig

    from diagrams.throw.scenario import config_values
    sim = task.scenario.simulation
    plant = task.parts.robot.plant
    assert plant.time_step() == sim.plant.time_step == 5e-5
    assert plant.get_discrete_contact_approximation().name == "kLagged"
    assert plant.get_contact_model().name == "kHydroelasticWithFallback"
    flight = task.path.flight_parts()[0].flight.plant
    assert flight.time_step() == 0.0 and flight.num_continuous_states() == 13  # continuous
    simulator = task.path.flight_simulator(task.path.flight_parts()[1].Clone(), 0.3)
    applied = config_values(ExtractSimulatorConfig(simulator))
    assert applied == {**config_values(sim.flight), "start_time": 0.3}
    assert type(simulator.get_integrator()).__name__.startswith("RungeKutta3Integrator")
    assert simulator.get_context().get_time() == 0.3


def test_another_flight_integrator_from_the_scenario_flies_the_same_throw():
    rk5 = ThrowTask(scenario_from_yaml("simulation:\n  flight: {integration_scheme: runge_kutta5}\n"))
    reference = ThrowTask(scenario_from_yaml("simulation:\n  flight: {integration_scheme: runge_kutta3}\n"))
    a, b = rk5.throw(0.150, seed=3), reference.throw(0.150, seed=3)
    assert a.hit_height_true != b.hit_height_true  # the scenario's scheme was applied
    assert abs(a.hit_height_true - b.hit_height_true) < 1e-5


def test_a_second_task_of_a_scenario_carries_the_first_ones_settle_bit_for_bit():
    settles = FastPath.shared_settles
    settles.clear()
    for data in ("simulation: {settle_time: 0.04}",
                 "target: {commands: 2, lateral: 0.3}\nsimulation: {settle_time: 0.04}"):
        first, second = (ThrowTask(scenario_from_yaml(data)) for _ in range(2))
        c = 0.142 if first.m == 1 else np.array([0.142, 0.06])
        r1 = first.throw(c, seed=4)
        r2 = second.throw(c, seed=4)
        assert not first.path.settle_carried and second.path.settle_carried
        assert r1.to_json() == r2.to_json()  # every number, bit for bit
        logs = [s.FindLog(t.path.settled_context()) for t in (first, second)
                for s in (t.parts.arm_log,)]
        assert np.array_equal(logs[0].sample_times(), logs[1].sample_times())
        assert np.array_equal(logs[0].data(), logs[1].data())
    # another scenario (a settle 1 ms longer) simulates its own
    other = ThrowTask(scenario_from_yaml("simulation: {settle_time: 0.041}"))
    other.path.settled_context()
    assert not other.path.settle_carried
    assert len(settles) <= settles.size


def test_a_settle_cache_keeps_its_last_settles_and_refuses_a_size_below_one():
    cache = SettleCache(2)
    for key in "abc":
        cache.keep(key, f"parts {key}", f"context {key}")
    assert len(cache) == 2 and cache.get("a") is None
    assert cache.get("b") == ("parts b", "context b")  # b now the most recent: c goes next
    cache.keep("d", "parts d", "context d")
    assert cache.get("c") is None and cache.get("b") is not None and len(cache) == 2
    for size in (0, 1.5, "4"):
        with pytest.raises(ValueError, match="size"):
            SettleCache(size)


def test_a_fast_path_given_its_own_settle_cache_takes_no_settle_from_the_processs(task):
    def path(**settles):
        made = FastPath(task.parts, task.scenario, task.default_context(), **settles)
        made.settled_context()
        return made

    path()  # now the process's cache holds the default scenario's settle
    assert path().settle_carried
    own = SettleCache()
    assert [path(settles=own).settle_carried for _ in range(2)] == [False, True]
    assert len(own) == 1
    with pytest.raises(ValueError, match="settles"):
        FastPath(task.parts, task.scenario, task.default_context(), settles={})


def test_carry_state_refuses_two_diagrams_that_are_not_one_robot():
    from diagrams.throw.carry import carry_state

    m1 = ThrowTask()
    m2 = ThrowTask(scenario_from_yaml("target: {commands: 2, lateral: 0.3}"))
    with pytest.raises(ValueError, match="not one robot"):
        carry_state(m1.parts, m1.default_context(), m2.parts, m2.default_context())
