"""diagrams.gym_env: every task passes Gymnasium's checker; an episode is one attempt of the task
interface, seeded as a session's attempt 0, scored from the reading; the IDs make envs."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from diagrams import registry  # noqa: E402
from diagrams.gym_env import GENERIC_ID, MISS_REWARD, AttemptEnv, env_id, register_envs  # noqa: E402
from systems.learners.protocols import as_outcome  # noqa: E402
from tests.helpers import EVERY_TASK, ROOT, each_throw_simulated_once  # noqa: E402

TASKS = EVERY_TASK  # tests/helpers.py: diagrams' own and the toy
# A coarse plant step keeps the throw's attempts fast; the others run their defaults.
SCENARIOS = {"throw": "simulation: {time_step: 1.0e-4}"}
# Commands each task refuses (beyond its action space's bounds).
OUT_OF_RANGE = {"throw": [6.0], "juggle": [10.0, 0.0, 0.0], "tests.toy_task": [50.0]}


def make(task: str, **options) -> AttemptEnv:
    return AttemptEnv(task, SCENARIOS.get(task), **options)


def model_command(env: AttemptEnv, observation) -> np.ndarray:
    """The model's command c = Ŝ⁻¹(p_d) (in the observed context, for a task with one)."""
    if env.has_context:
        env.task.model.set_context(observation)
    return np.asarray(env.task.model.S_hat_inv(env.p_d), dtype=float)


@pytest.mark.parametrize("task", TASKS)
def test_gymnasiums_checker_passes(task):
    env = make(task)
    env.action_space.seed(3)  # the checker's own first step: a short command (for speed only)
    # The checker repeats a seeded episode to compare; a throw is simulated once per (scenario,
    # command, seed) and scored anew each time (its determinism: tests/throw/test_throw.py).
    with each_throw_simulated_once():
        check_env(env.unwrapped, skip_render_check=True)
    assert env.action_space.dtype == np.float64 and env.action_space.shape == (env.task.m,)
    assert np.all(np.isfinite(env.action_space.low)) and np.all(np.isfinite(env.action_space.high))


@pytest.mark.parametrize("task", ["juggle", "tests.toy_task"])
def test_a_seed_repeats_the_episode_and_another_seed_does_not(task):
    env = make(task)
    runs = []
    for seed in (5, 5, 6):
        observation, info = env.reset(seed=seed)
        c = model_command(env, observation)
        _, reward, terminated, truncated, step_info = env.step(c)
        assert terminated and not truncated
        runs.append((observation, info["attempt_seed"], reward, step_info["reading"]))
    (o1, s1, r1, p1), (o2, s2, r2, p2), (_, s3, r3, _) = runs
    np.testing.assert_array_equal(o1, o2)
    assert s1 == s2 and r1 == r2
    np.testing.assert_array_equal(p1, p2)
    assert s3 != s1 and r3 != r1  # the seed reaches the camera


@pytest.mark.parametrize("task", ["juggle", "tests.toy_task"])
def test_an_attempt_seed_is_a_sessions_attempt_0(task):
    """reset(options={"attempt_seed": k}) and step(c) are begin(seed=k) and attempt(c, seed=k)
    on a new task: what diagrams.learn.learn's attempt 0 from seed k does."""
    k = 41
    env = make(task)
    env.reset(seed=0)
    env.step(env.action_space.sample())  # an episode before: the next one must not depend on it
    observation, info = env.reset(options={"attempt_seed": k})
    c = model_command(env, observation)
    _, reward, _, _, step_info = env.step(c)
    spec = registry.spec_of(task)
    fresh = spec.make_task(env.scenario)
    context = fresh.begin(seed=k)
    result = fresh.attempt(c, seed=k)
    assert info["attempt_seed"] == step_info["attempt_seed"] == k
    np.testing.assert_array_equal(observation, env.p_d if context is None else context)
    np.testing.assert_array_equal(step_info["reading"], result.p)
    assert reward == -float(np.linalg.norm(np.asarray(result.p) - env.p_d))
    assert step_info["result"] == result.to_json()


def test_the_reward_is_the_readings_error_not_the_truths():
    env = AttemptEnv("tests.toy_task", "truth: {camera_noise_sigma: 0.05}")
    env.reset(seed=2)
    _, reward, _, _, info = env.step([6.0])
    reading, truth = info["reading"][0], info["truth"]["height_true_m"]
    assert abs(reading - truth) > 1e-3  # the camera's noise: the two differ
    assert reward == pytest.approx(-abs(reading - env.p_d[0]), abs=1e-12)
    assert reward != pytest.approx(-abs(truth - env.p_d[0]), abs=1e-4)
    np.testing.assert_allclose(info["error"], [reading - env.p_d[0]])


@pytest.mark.parametrize("task", TASKS)
def test_a_command_out_of_range_is_an_outcome_with_the_miss_reward(task):
    env = make(task, miss_reward=-7.5)
    env.reset(seed=1)
    action = np.array(OUT_OF_RANGE[task])
    assert action not in env.action_space
    _, reward, terminated, truncated, info = env.step(action)
    assert info["status"] == "out_of_range" and info["reading"] is None and info["error"] is None
    assert reward == -7.5 and terminated and not truncated


def test_an_episode_is_one_attempt_and_bad_arguments_are_refused():
    env = make("tests.toy_task")
    with pytest.raises(RuntimeError, match="before reset"):
        env.step([6.0])
    env.reset(seed=0)
    env.step([6.0])
    with pytest.raises(RuntimeError, match="before reset"):
        env.step([6.0])
    with pytest.raises(ValueError, match="unknown 'seed'"):
        env.reset(options={"seed": 3})
    with pytest.raises(ValueError, match="attempt_seed"):
        env.reset(options={"attempt_seed": -1})
    with pytest.raises(ValueError, match="miss_reward"):
        make("tests.toy_task", miss_reward=float("-inf"))
    with pytest.raises(ValueError, match="not a toy scenario"):
        AttemptEnv("tests.toy_task", registry.spec_of("juggle").load_scenario())
    assert MISS_REWARD < 0 and np.isfinite(MISS_REWARD)


def test_register_envs_registers_each_task_and_the_generic_id():
    registry.spec_of("tests.toy_task")
    ids = [env_id(s) for s in registry.tasks().values()]
    assert {"TaskLevel/Throw-v0", "TaskLevel/Juggle-v0", "TaskLevel/Toy-v0"} <= set(ids)
    for name in ids + [GENERIC_ID]:
        gymnasium.registry.pop(name, None)
    assert sorted(register_envs()) == sorted(ids + [GENERIC_ID])
    assert register_envs() == []  # registered once
    env = gymnasium.make("TaskLevel/Toy-v0")
    generic = gymnasium.make(GENERIC_ID, task="tests.toy_task", miss_reward=-3.0)
    juggle = gymnasium.make("TaskLevel/Juggle-v0")
    throw = gymnasium.make("TaskLevel/Throw-v0", scenario=SCENARIOS["throw"])
    assert throw.unwrapped.task_spec.name == "throw" and juggle.unwrapped.task_spec.name == "juggle"
    for e in (env, generic):
        assert e.unwrapped.task_spec.name == "toy"
        e.reset(seed=0)
        assert e.step([50.0])[1] == e.unwrapped.miss_reward
    assert generic.unwrapped.miss_reward == -3.0


def test_a_fresh_interpreter_makes_an_env_from_the_module_qualified_id():
    code = ("import gymnasium\n"
            "env = gymnasium.make('diagrams.gym_env:TaskLevel/Juggle-v0')\n"
            "obs, info = env.reset(seed=0)\n"
            "print(env.unwrapped.task_spec.name, obs.shape, info['attempt_seed'])\n")
    run = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                         timeout=300, env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert run.returncode == 0, run.stderr[-2000:]
    name, *_ = run.stdout.split()
    assert name == "juggle" and "(6,)" in run.stdout


def test_gymnasium_reads_no_plugin_entry_points_so_the_project_declares_none():
    """docs/gym.md: Gymnasium ≥ 1.0 dropped ``load_plugin_envs`` (the ``gymnasium.envs``
    entry-point group), so a declared entry point would be read by nothing. If a Gymnasium
    brings it back, this fails: then declare ``[project.entry-points."gymnasium.envs"]``."""
    import inspect

    from gymnasium.envs import registration

    assert not hasattr(registration, "load_plugin_envs")
    assert "entry_points(" not in inspect.getsource(registration)


@pytest.mark.parametrize("task", ["juggle", "tests.toy_task"])
def test_a_continued_session_is_learns_session_attempt_by_attempt(task):
    """continue_session: a reset given its attempt seed s begins a session, and each reset after
    observes the context the last attempt gave and is the session's attempt n, seeded s + n:
    what begin(seed=s) and attempt(c_n, seed=s + n) on one task give."""
    env = make(task, continue_session=True)
    direct = registry.spec_of(task).make_task(env.scenario)
    context = direct.begin(seed=9)
    for n in range(3):
        observation, info = env.reset(options={"attempt_seed": 9}) if n == 0 else env.reset()
        assert (info["attempt_seed"], info["session_seed"], info["attempt"]) == (9 + n, 9, n)
        np.testing.assert_array_equal(observation, env.p_d if context is None else context)
        c = model_command(env, observation)
        _, reward, terminated, _, step_info = env.step(c)
        result = direct.attempt(c, seed=9 + n)
        assert terminated and step_info["result"] == result.to_json()
        np.testing.assert_array_equal(step_info["reading"], result.p)
        outcome = as_outcome(result)
        assert not outcome.final
        context = outcome.context


def test_a_session_ends_at_its_length_at_a_seed_and_where_the_task_cannot_go_on():
    env = make("tests.toy_task", continue_session=True, session_length=2)
    attempts = []
    for _ in range(5):
        _, info = env.reset()
        attempts.append(info["attempt"])
        env.step([6.0])
    assert attempts == [0, 1, 0, 1, 0]  # session_length 2
    _, info = env.reset(seed=4)
    assert info["attempt"] == 0 and info["session_seed"] == info["attempt_seed"]
    env.step([6.0])
    assert env.reset(options={"attempt_seed": 7})[1]["attempt"] == 0
    juggle = make("juggle", continue_session=True)
    juggle.reset(seed=2)
    juggle.step(np.array(OUT_OF_RANGE["juggle"]))  # refused: no ball sent up, no context
    assert juggle.reset()[1]["attempt"] == 0
    fresh = make("tests.toy_task")  # the default: every episode a session's attempt 0
    fresh.reset(seed=1)
    fresh.step([6.0])
    assert fresh.reset()[1]["attempt"] == 0
    for bad in (dict(continue_session=1), dict(session_length=0), dict(session_length=True)):
        with pytest.raises(ValueError, match="continue_session|session_length"):
            make("tests.toy_task", **bad)


@pytest.mark.parametrize("task", ["juggle", "tests.toy_task"])
def test_gymnasiums_checker_passes_on_a_continued_session(task):
    env = make(task, continue_session=True)
    env.action_space.seed(3)
    check_env(env.unwrapped, skip_render_check=True)
