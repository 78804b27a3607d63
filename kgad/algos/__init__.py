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
from kgad.algos.runtime import torch_threads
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
    workers: int = 1,
    progress: bool = True,
    on_batch: Callable[[TrainResult], None] | None = None,
) -> TrainResult:
    """Train the learner ``algo["name"]`` with the hyperparameters ``algo``, with its
    ``torch_threads`` intra-op threads (:func:`kgad.algos.runtime.torch_threads`), its frames
    collected by ``workers`` processes (:mod:`kgad.algos.collect`). ``on_batch(result)`` is called
    after every batch's update (the actor is ``result.actor``)."""
    name = algo.get("name")
    kwargs = dict(total_frames=total_frames, frames_per_batch=frames_per_batch, seed=seed, workers=workers,
                  progress=progress, on_batch=on_batch)
    if name == "ppo":
        cfg: PPOConfig | OffPolicyConfig = PPOConfig(**algo)
        learner: Callable[..., TrainResult] = train_ppo
    elif name in OFF_POLICY:
        cfg, learner = OffPolicyConfig(**algo), train_offpolicy
    else:
        raise ValueError(f"algo.name={name!r} is not a learner; allowed: {', '.join(LEARNERS)}")
    with torch_threads(cfg.torch_threads):
        return learner(make_env, cfg, **kwargs)


__all__ = ["LEARNERS", "EvalResult", "TrainResult", "evaluate", "train", "train_offpolicy", "train_ppo"]
