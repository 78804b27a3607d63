"""Learners. Each knows the environment only through a factory and knows no MLflow.

:func:`train` is the one entry: ``algo`` (the config of ``conf/algo/<name>.yaml``) picks PPO or an
off-policy learner; every learner returns a :class:`TrainResult` whose actor maps
``"observation"`` to ``"action"``, evaluated by the one :func:`evaluate`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import gymnasium as gym

from kgad.algos.evaluate import EvalResult, evaluate
from kgad.algos.offpolicy import ALGORITHMS as OFF_POLICY
from kgad.algos.offpolicy import train_offpolicy
from kgad.algos.ppo import TrainResult, train_ppo
from kgad.config import OffPolicyConfig, PPOConfig

#: Every learner ``algo=`` names.
LEARNERS: tuple[str, ...] = ("ppo", *OFF_POLICY)


def train(
    make_env: Callable[[], gym.Env],
    algo: Mapping[str, Any],
    *,
    total_frames: int,
    frames_per_batch: int,
    seed: int,
    progress: bool = True,
) -> TrainResult:
    """Train the learner ``algo["name"]`` with the hyperparameters ``algo``."""
    name = algo.get("name")
    kwargs = dict(total_frames=total_frames, frames_per_batch=frames_per_batch, seed=seed, progress=progress)
    if name == "ppo":
        return train_ppo(make_env, PPOConfig(**algo), **kwargs)  # type: ignore[arg-type]
    if name in OFF_POLICY:
        return train_offpolicy(make_env, OffPolicyConfig(**algo), **kwargs)  # type: ignore[arg-type]
    raise ValueError(f"algo.name={name!r} is not a learner; allowed: {', '.join(LEARNERS)}")


__all__ = ["LEARNERS", "EvalResult", "TrainResult", "evaluate", "train", "train_offpolicy", "train_ppo"]
