"""The swing stepped on the sensor-free diagram with the sensors evaluated between its steps
(``diagrams.throw.sensor_loop``) is the full diagram's swing, bit for bit; the throws it cannot
run it hands back untouched."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.framework import Diagram

from diagrams.throw.diagram import build_diagram
from diagrams.throw.scenario import load_scenario
from diagrams.throw.sensor_loop import FALLBACK, SensorLoop
from diagrams.throw.task import ThrowTask

PYTHON_SYSTEMS = {"drag", "release_detector", "plate_monitor", "camera_noise"}


@pytest.fixture(scope="module")
def loop(task):
    return SensorLoop(task.parts, task.scenario)


@pytest.fixture(scope="module")
def models(task, loop):
    """Each flight model's task and loop: the continuous default's (its drag a Drake block the
    sensor-free diagram keeps) and the sampled robot's (its drag a Python system the loop
    samples, its held force carried)."""
    sampled = ThrowTask(load_scenario("sampled"))
    return {"continuous": (task, loop),
            "sampled": (sampled, SensorLoop(sampled.parts, sampled.scenario))}


def _states(context):
    return np.concatenate([context.get_discrete_state(i).value()
                           for i in range(context.num_discrete_state_groups())])


def _swing(task, c, runner):
    path = task.path
    context = path.start(c, None, 3)
    message = runner(context, path.swing_start + c + path.handoff_after_swing, path.end_time(c))
    return context, message


@pytest.mark.parametrize("model", ["continuous", "sampled"])
def test_the_sensor_free_diagram_is_the_full_one_without_its_python_systems(models, model):
    task = models[model][0]
    lean = build_diagram(task.scenario, sensors=False)
    full_names = {s.get_name() for s in task.parts.diagram.GetSystems()}
    lean_names = {s.get_name() for s in lean.diagram.GetSystems()}
    # The continuous model's drag is a Drake block: the sensor-free diagram keeps it.
    kept = {"drag"} if model == "continuous" else set()
    assert full_names - lean_names == PYTHON_SYSTEMS - kept
    assert lean_names < full_names
    assert lean.drag is lean.release is lean.monitor is lean.camera_noise is None
    assert (lean.block_drag is not None) == (model == "continuous") == \
        (task.parts.block_drag is not None) == (task.parts.drag is None)
    # Nothing left in it is a Python LeafSystem: every leaf is Drake's (its Diagrams, as the
    # servo's, compose Drake's blocks).
    def leaves(system):
        if isinstance(system, Diagram):
            return [leaf for child in system.GetSystems() for leaf in leaves(child)]
        return [system]
    for leaf in leaves(lean.diagram):
        assert type(leaf).__module__.startswith("pydrake"), leaf.get_name()
    assert any(not type(leaf).__module__.startswith("pydrake") for leaf in leaves(
        task.parts.diagram))


@pytest.mark.parametrize("model", ["continuous", "sampled"])
@pytest.mark.parametrize("c", [0.130, 0.1379, 0.170])
def test_the_loop_swing_is_the_full_diagrams_bit_for_bit(models, model, c):
    task, loop = models[model]
    path = task.path
    full, message_full = _swing(task, c, path.swing)
    lean, message_lean = _swing(task, c, lambda ctx, h, e: loop.run(ctx, h, e,
                                                                   path.HANDOFF_MESSAGE))
    assert message_full is None and message_lean is None  # both handed the ball over
    assert lean.get_time() == full.get_time()
    # Every discrete state: the plant's q and v, the servo, the release, the monitor, ...
    assert np.array_equal(_states(lean), _states(full), equal_nan=True)
    p = task.parts
    if model == "sampled":  # the drag's held force (the continuous drag holds none)
        assert p.drag.held_force(p.drag.GetMyContextFromRoot(lean)).tolist() == \
            p.drag.held_force(p.drag.GetMyContextFromRoot(full)).tolist()
    for sink in (p.arm_log, p.desired_log, p.torque_log):
        a, b = sink.FindLog(full), sink.FindLog(lean)
        assert np.array_equal(a.sample_times(), b.sample_times())
        assert np.array_equal(a.data(), b.data())
    # And so the hand-off, and the throw from it, are the same.
    a, b = path.handoff(full, [0.3]), path.handoff(lean, [0.3])
    assert a.time == b.time
    for field in ("ball_q", "ball_v", "monitor_state", "drag_force"):
        x, y = getattr(a, field), getattr(b, field)
        assert (x is None and y is None) if field == "drag_force" and model == "continuous" \
            else np.array_equal(x, y, equal_nan=True), field


def test_a_swing_the_loop_cannot_finish_is_handed_back_untouched(task, loop):
    path = task.path
    c = 0.150
    context = path.start(c, None, 3)
    before = _states(context), context.get_time()
    # An end before the hand-off: the full diagram must say how the swing ended.
    assert loop.run(context, path.swing_start + c + path.handoff_after_swing,
                    path.swing_start + c / 2, path.HANDOFF_MESSAGE) == FALLBACK
    assert np.array_equal(_states(context), before[0], equal_nan=True)
    assert context.get_time() == before[1]


def test_the_loop_refuses_a_diagram_with_a_meshcat():
    from pydrake.geometry import Meshcat
    watched = ThrowTask(meshcat=Meshcat())
    with pytest.raises(ValueError, match="Meshcat"):
        SensorLoop(watched.parts, watched.scenario)
    assert watched.path.sensor_loop() is None


def _without_loops(task: ThrowTask) -> ThrowTask:
    """The task's fast path made to run the full diagrams (no sensor loop)."""
    task.path.sensor_loop = lambda: None
    return task


@pytest.fixture(scope="module")
def without_loops():
    """The default robot's task whose fast path runs the full diagrams (no loops)."""
    return _without_loops(ThrowTask())


# The eleven commands of tests/throw/test_fast_path.py and c0, short and long non-hits.
COMMANDS = [0.030, 0.130, 0.134, 0.138, 0.1379355, 0.142, 0.146, 0.150, 0.154, 0.158, 0.162,
            0.166, 0.170, 0.250]


def _same_throw(task, full, c, seed):
    mine, context = task.simulate(c, seed=seed)
    theirs, full_context = full.simulate(c, seed=seed)
    assert mine.to_json() == theirs.to_json()  # every reading, the outcome, bit for bit
    assert context.get_time() == full_context.get_time()
    a, b = task.path.last_handoff, full.path.last_handoff
    assert (a is None) == (b is None)
    if a is not None:
        assert a.time == b.time and np.array_equal(a.ball_v, b.ball_v)
    mine_logs, their_logs = task.arm_logs(context), full.arm_logs(full_context)
    for x, y in zip(mine_logs, their_logs):
        for u, v in zip(x, y):
            assert np.array_equal(u, v)


@pytest.mark.parametrize("c", COMMANDS)
def test_a_throw_on_the_loops_is_the_throw_on_the_full_diagrams(task, without_loops, c):
    assert task.path.sensor_loop() is not None
    _same_throw(task, without_loops, c, 5)


@pytest.mark.parametrize("command", [(0.1379, 0.0), (0.150, 0.25), (0.134, -0.3), (0.030, 0.1)])
def test_the_m2_swing_on_the_loop_is_the_full_diagrams(m2_task, command):
    full = _without_loops(ThrowTask(m2_task.scenario))
    assert m2_task.path.sensor_loop() is not None
    _same_throw(m2_task, full, np.array(command), 7)


@pytest.mark.parametrize("c", [0.1379355, 0.150, 0.250])
def test_the_sampled_flight_models_swing_on_the_loop_is_its_full_diagrams(c):
    # The robot before (diagrams/scenarios/sampled.yaml): its drag a Python system the loop
    # samples, where the continuous default's is a Drake block the sensor-free diagram keeps.
    scenario = load_scenario("sampled")
    task, full = ThrowTask(scenario), _without_loops(ThrowTask(scenario))
    assert task.parts.block_drag is None and task.path.sensor_loop().lean.block_drag is None
    _same_throw(task, full, c, 5)


def test_a_swing_the_loop_hands_back_is_the_full_diagrams(task, without_loops):
    # A swing that reaches its end before the hand-off: the loop hands it back and the fast
    # path runs it on the full diagram, as the path without the loop does.
    c = 0.150
    results = []
    for t in (task, without_loops):
        path = t.path
        context = path.start(c, None, 3)
        message = path.swing(context, path.swing_start + c + path.handoff_after_swing,
                             path.swing_start + c / 2)
        results.append((message, context.get_time(), _states(context)))
    (m1, t1, x1), (m2, t2, x2) = results
    assert m1 == m2 and t1 == t2 == pytest.approx(task.path.swing_start + c / 2)
    assert np.array_equal(x1, x2, equal_nan=True)
