"""A point mass on a line: a tiny analytic task with a known optimum that every learner must solve.

A check of a learner, and of the collection and evaluation paths, in a few seconds.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

#: Steps per episode.
STEPS = 20
#: |x| below which an episode's end counts as a success (one full step of the action).
TOLERANCE = 0.1


class PointMass(gym.Env):
    """x in [-1, 1], moved by the action: x += 0.1 a, a in [-1, 1]. Reward -|x| per step, 20 steps
    from x ~ U(-1, 1). The optimum drives x to 0 (within 10 steps from anywhere) and holds it: the
    final |x| is 0, against ~0.5 for a random policy. Its ``info["success"]``: the episode ended
    with |x| within :data:`TOLERANCE`.

    ``obs_scale``: the observation is ``obs_scale * x`` (e.g. 1000: x in mm), the case that
    observation normalisation (``algo.obs_norm``) is for."""

    action_space = gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)

    def __init__(self, obs_scale: float = 1.0) -> None:
        self.obs_scale = float(obs_scale)
        self.observation_space = gym.spaces.Box(-self.obs_scale, self.obs_scale, shape=(1,), dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.x, self.t = float(self.np_random.uniform(-1, 1)), 0
        return self._obs(), self._info()

    def step(self, action):
        self.x = float(np.clip(self.x + 0.1 * float(np.clip(action[0], -1, 1)), -1, 1))
        self.t += 1
        return self._obs(), -abs(self.x), False, self.t >= STEPS, self._info()

    def _obs(self) -> np.ndarray:
        return np.array([self.obs_scale * self.x], dtype=np.float32)

    def _info(self) -> dict[str, Any]:
        return {"success": self.t >= STEPS and abs(self.x) < TOLERANCE}
