"""An RL agent as a peer: Stable-Baselines3's SAC trained on a task through ``gymnasium.make``.

``train_sac(task, scenario, episodes=N, seed=s)`` makes the task's environment by its ID
(``gymnasium.make("diagrams.gym_env:TaskLevel/<Name>-v0", scenario=...)``: one attempt an
episode, scored −‖e‖ from the reading, a miss ``diagrams.gym_env.MISS_REWARD``), trains SAC
for N episodes (each one attempt, so N attempts; ``learning_starts`` a tenth of them, at most
100) and returns ``Training``: each episode's result JSON and the policy c = π(observation)
(deterministic). ``on_episode(n, info)`` is called as each episode lands (a study's log).
It needs the ``rl`` extra (``pip install '.[rl]'``: stable-baselines3, which brings torch;
a missing one is a one-line ImportError naming the extra).
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any, Callable, Optional

import numpy as np


@dataclasses.dataclass
class Training:
    """What training gave: each episode's ``info`` (``diagrams.gym_env.AttemptEnv.step``'s:
    status, result, truth, attempt_seed), the seconds inside the env's steps and resets and in
    SB3's own work, and the trained agent."""

    episodes: list[dict]
    env_s: float
    own_s: float
    agent: Any

    def policy(self, observation) -> np.ndarray:
        action, _ = self.agent.predict(np.asarray(observation, dtype=np.float64), deterministic=True)
        return np.asarray(action, dtype=float)


def train_sac(task: str, scenario=None, *, episodes: int, seed: int = 0,
              on_episode: Optional[Callable[[int, dict], None]] = None,
              env_options: Optional[dict] = None, **sac_options) -> Training:
    """SAC on the task's environment for ``episodes`` episodes; ``env_options`` go to the
    environment (``diagrams.gym_env.AttemptEnv``'s keywords: e.g. ``continue_session=True``, an
    episode the session's next attempt), ``sac_options`` to SAC."""
    try:
        import gymnasium
        from stable_baselines3 import SAC
        from stable_baselines3.common.callbacks import BaseCallback
    except ImportError:
        raise ImportError("the RL agent needs stable-baselines3: pip install '.[rl]'") from None
    import diagrams.gym_env as gym_env
    from diagrams.registry import spec_of

    gym_env.register_envs()  # a task registered since diagrams.gym_env was imported (the toy)

    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    env = gymnasium.make(f"diagrams.gym_env:{gym_env.env_id(spec_of(task))}", scenario=scenario,
                         **(env_options or {}))
    timed = {"env_s": 0.0}
    inner_step, inner_reset = env.step, env.reset

    def step(action):
        t0 = time.perf_counter()
        try:
            return inner_step(action)
        finally:
            timed["env_s"] += time.perf_counter() - t0

    def reset(**kwargs):
        t0 = time.perf_counter()
        try:
            return inner_reset(**kwargs)
        finally:
            timed["env_s"] += time.perf_counter() - t0

    env.step, env.reset = step, reset
    seen: list[dict] = []

    class Record(BaseCallback):
        def _on_step(self) -> bool:
            for info in self.locals.get("infos", []):
                seen.append(info)
                if on_episode is not None:
                    on_episode(len(seen) - 1, info)
            return True

    import torch

    torch.set_num_threads(1)  # a small MLP: threads only contend (0.8 s a gradient step on 2 cores)
    options = dict(learning_starts=min(100, max(1, episodes // 10)), seed=seed, verbose=0,
                   device="cpu")
    options.update(sac_options)
    t0 = time.perf_counter()
    agent = SAC("MlpPolicy", env, **options)
    agent.learn(total_timesteps=episodes, callback=Record())
    wall = time.perf_counter() - t0
    return Training(episodes=seen, env_s=timed["env_s"], own_s=max(wall - timed["env_s"], 0.0),
                    agent=agent)
