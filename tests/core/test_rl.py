"""diagrams.rl: SAC trains through gymnasium.make, every episode one attempt of the task, each
reported as it lands; its policy acts within the action space. Needs the rl extra."""

import numpy as np
import pytest

pytest.importorskip("gymnasium")
try:
    import stable_baselines3  # noqa: F401
except ImportError:
    pytest.skip("stable-baselines3 is not installed (pip install '.[rl]'): the RL agent is untested",
                allow_module_level=True)

import tests.toy_task  # noqa: E402,F401  (registers the toy)
from diagrams.rl import train_sac  # noqa: E402


def test_sac_trains_through_gymnasium_make_one_attempt_an_episode():
    seen = []
    training = train_sac("tests.toy_task", episodes=8, seed=3, learning_starts=4,
                         on_episode=lambda n, info: seen.append((n, info["attempt_seed"])))
    assert [n for n, _ in seen] == list(range(8)) and len(training.episodes) == 8
    assert all(info["status"] in ("ok", "out_of_range") for info in training.episodes)
    assert len({s for _, s in seen}) == 8  # each episode its own camera seed
    env = training.agent.get_env()
    assert env.get_attr("spec")[0].id == "TaskLevel/Toy-v0"  # made by its ID
    action = training.policy(env.get_attr("p_d")[0])
    low, high = env.action_space.low, env.action_space.high
    assert action.shape == (1,) and np.all(low <= action) and np.all(action <= high)
    assert training.env_s > 0 and training.own_s > 0


def test_a_bad_episode_count_is_refused():
    with pytest.raises(ValueError, match="episodes"):
        train_sac("tests.toy_task", episodes=0)


def test_sac_trains_on_continued_sessions_through_the_env_options():
    """env_options reach the environment: with continue_session each episode is the session's
    next attempt (seeded session_seed + n), a new session after session_length."""
    training = train_sac("tests.toy_task", episodes=8, seed=3, learning_starts=4,
                         env_options=dict(continue_session=True, session_length=3))
    assert [info["attempt"] for info in training.episodes] == [0, 1, 2, 0, 1, 2, 0, 1]
    assert all(info["attempt_seed"] == info["session_seed"] + info["attempt"]
               for info in training.episodes)
    assert len({info["session_seed"] for info in training.episodes}) == 3
