"""The ``action_prior`` mechanism: a base controller that the policy corrects (residual learning).

The base controller follows the graph's grasp strategy.

:class:`ResidualAction` wraps a :class:`~kgad.envs.grasp.GraspEnv`. At each step the base
controller (:class:`~kgad.envs.scripted.ScriptedGrasp`, following the
:class:`~kgad.design.GraspStrategy` of the graph) proposes an action from the last observation,
and the environment executes ``clip(base + scale * policy_action, -1, 1)``. The policy sees the
same observation and has the same action space as without the mechanism, so every learner (PPO,
SAC, TD3, DDPG) and the one evaluation work unchanged; an action of zero is the base controller
alone. The learners' actors start with an output near zero (:mod:`kgad.algos`), so the policy
starts as the base controller and learns corrections. With ``scale < 1`` a correction can shade
the grip command but never reverse it: the strategy decides when to close and open.

The wrapped environment's reward, events and ``info`` are the environment's own: the
evaluation yardstick does not change.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from kgad.envs.scripted import ScriptedGrasp
from kgad.facts import GraspStrategy


class ResidualAction(gym.Wrapper):
    """``env`` driven by the base controller of ``strategy`` plus ``scale`` times the policy's
    action (a correction in [-1, 1]^5). See the module docstring."""

    def __init__(self, env: gym.Env, strategy: GraspStrategy, scale: float) -> None:
        if not 0.0 < scale <= 1.0:
            raise ValueError(f"kg_prior.residual_scale={scale!r} is not allowed: it must be in (0, 1]")
        super().__init__(env)
        self.strategy = strategy
        self.scale = float(scale)
        self.base = ScriptedGrasp.for_env(env, strategy)
        self._obs: np.ndarray | None = None

    def reset(self, **kwargs: Any):
        obs, info = self.env.reset(**kwargs)
        self.base.reset()
        self._obs = obs
        return obs, info

    def step(self, action):
        if self._obs is None:
            raise RuntimeError("ResidualAction.step() called before reset()")
        correction = np.asarray(action, dtype=np.float32).reshape(self.action_space.shape)
        act = np.clip(self.base(self._obs) + self.scale * correction, -1.0, 1.0)
        obs, reward, terminated, truncated, info = self.env.step(act)
        self._obs = obs
        return obs, reward, terminated, truncated, info


def residual_env(make_env: Callable[[], gym.Env], strategy: GraspStrategy, scale: float) -> ResidualAction:
    """``make_env()`` wrapped in :class:`ResidualAction` (a module-level function: a ``partial`` of
    it is a picklable environment factory for worker processes)."""
    return ResidualAction(make_env(), strategy, scale)
