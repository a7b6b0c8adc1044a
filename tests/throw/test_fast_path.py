"""The fast path against the reference path: the same robot, proven over 130–170 ms.

The reference steps one diagram at 50 µs through the whole flight. The fast path starts
from a settle computed once, hands the ball over to a ball-and-plate diagram once the
release is final and the swing over, and flies it on a continuous plant (RK3, error
controlled). Camera noise is off, so the heights compared are the camera's readings.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from diagrams.throw.task import ThrowTask
from tests.helpers import scenario_from_yaml

COMMANDS_MS = [130, 134, 138, 141, 144, 148, 152, 156, 160, 165, 170]


def _pair(extra: str = ""):
    base = "truth:\n  camera_noise_sigma: 0.0\n" + extra
    return (ThrowTask(scenario_from_yaml(base + "simulation:\n  path: reference\n")),
            ThrowTask(scenario_from_yaml(base + "simulation:\n  path: fast\n")))


@pytest.fixture(scope="module")
def sweep():
    reference, fast = _pair()
    return {c: (reference.throw(c * 1e-3), fast.throw(c * 1e-3)) for c in COMMANDS_MS}


@pytest.mark.parametrize("c", COMMANDS_MS)
def test_the_fast_path_hits_where_the_reference_does(sweep, c):
    ref, fast = sweep[c]
    assert ref.status == fast.status == "hit"
    assert abs(fast.hit_height - ref.hit_height) < 0.005  # the goal: half the camera's σ
    assert abs(math.degrees(fast.release_angle - ref.release_angle)) < 0.5
    # Before the hand-off the two are the same simulation, to the bit.
    assert fast.release_angle == ref.release_angle and fast.release_speed == ref.release_speed


def test_the_flight_differs_only_by_the_reference_steps_own_error(sweep):
    # The proof of the default's flight (the continuous model, RK3 at 1e-3 and a witness at
    # the plate) against its reference (the one diagram at 50 µs, the drag and the plate read
    # at every step): within 0.5 mm over these commands, the bound a change of the flight's
    # numerics is held to. The reference's 50 µs step loses ≈ 0.35 mm over the 1.2 s flight
    # (helper survey: −7 mm per ms of step): a small, steady offset (measured +0.33 to
    # +0.35 mm).
    d = np.array([sweep[c][1].hit_height - sweep[c][0].hit_height for c in COMMANDS_MS])
    assert np.all(np.abs(d) < 5e-4) and np.ptp(d) < 2e-4, d * 1e3


def test_the_headline_figures_stay_within_1_cm_and_0_1_cm_per_ms(sweep):
    e = {c: (ref.error, fast.error) for c, (ref, fast) in sweep.items()}
    assert abs(e[138][1] - e[138][0]) < 0.01
    slope = [(e[148][k] - e[138][k]) / 10.0 * 100 for k in (0, 1)]  # cm/ms
    assert abs(slope[1] - slope[0]) < 0.1


def test_the_paper_system_scenario_agrees_too():
    from diagrams.throw.scenario import load_scenario
    base = load_scenario("paper-system")
    base.truth.camera_noise_sigma = 0.0
    results = {}
    for path in ("reference", "fast"):
        base.simulation.path = path
        task = ThrowTask(base)
        results[path] = [task.throw(c) for c in (0.138, 0.148)]
    (r138, r148), (f138, f148) = results["reference"], results["fast"]
    assert abs(f138.error - r138.error) < 0.01
    slope_ref = (r148.error - r138.error) / 10.0 * 100
    slope_fast = (f148.error - f138.error) / 10.0 * 100
    assert abs(slope_fast - slope_ref) < 0.1


@pytest.mark.parametrize("c,status", [(0.030, "arm_failure"), (0.250, "missed_plate")])
def test_the_outcomes_that_are_not_hits_are_the_same(c, status):
    reference, fast = _pair()
    ref, fst = reference.throw(c), fast.throw(c)
    assert ref.status == fst.status == status
    # The same end from the same monitor (in the flight diagram), within a camera frame or
    # two of the same time (a ball that falls to the floor crosses it a frame apart).
    def end(message):
        when = float(message.split(" at time ")[1].split(" ")[0])
        return when, message.split("message:")[-1]
    (t_fast, why_fast), (t_ref, why_ref) = end(fst.message), end(ref.message)
    assert why_fast == why_ref and abs(t_fast - t_ref) <= 2e-3 + 1e-9


def test_the_camera_reading_draws_the_same_noise_on_both_paths():
    reference = ThrowTask(scenario_from_yaml("simulation:\n  path: reference\n"))
    fast = ThrowTask(scenario_from_yaml("simulation:\n  path: fast\n"))
    for seed in (0, 7):
        ref, fst = reference.throw(0.140, seed=seed), fast.throw(0.140, seed=seed)
        assert (fst.hit_height - fst.hit_height_true) == pytest.approx(
            ref.hit_height - ref.hit_height_true, abs=1e-15)


def test_the_fast_path_logs_the_whole_swing(task):
    result, context = task.simulate(0.140)
    (t, q, _), (td, qd, vd) = task.arm_logs(context)
    settle = task.scenario.simulation.settle_time
    assert t[0] == 0.0 and t[-1] >= settle + 0.140  # from the settle to past the swing's end
    assert len(t) == len(td)
    assert abs(qd[-1] - math.radians(45.0)) < 1e-12 and vd[-1] == 0.0


def test_the_fast_paths_logs_are_the_reference_logs_up_to_the_hand_off():
    reference, fast = _pair()
    (_, ref_context), (_, fast_context) = reference.simulate(0.147), fast.simulate(0.147)
    for name in ("arm_log", "desired_log", "torque_log"):
        ref_log = getattr(reference.parts, name).FindLog(ref_context)
        fast_log = getattr(fast.parts, name).FindLog(fast_context)
        n = len(fast_log.sample_times())
        assert n > 150 and len(ref_log.sample_times()) > n, name
        np.testing.assert_array_equal(fast_log.sample_times(), ref_log.sample_times()[:n])
        np.testing.assert_array_equal(fast_log.data(), ref_log.data()[:, :n])
