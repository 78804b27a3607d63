"""The learners behind one :func:`train`; they know the environment only through a factory, and no MLflow.

:func:`train` is the one entry: ``algo`` (a :class:`PPOConfig` or :class:`OffPolicyConfig`, or
the mapping of one, e.g. ``conf/algo/<name>.yaml``) picks PPO or an off-policy learner; every
learner returns a :class:`TrainResult` whose actor maps ``"observation"`` to ``"action"``,
evaluated by the one :func:`evaluate`. Importing this package imports no torch: the learners
load on first use (the hyperparameter schemas, :mod:`kgad.algos.hyperparams`, are pure Python).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import gymnasium as gym

from kgad.algos.hyperparams import LEARNERS, OFF_POLICY, OffPolicyConfig, PPOConfig

if TYPE_CHECKING:
    from kgad.algos.evaluation import EvalResult, evaluate
    from kgad.algos.offpolicy import train_offpolicy
    from kgad.algos.ppo import TrainResult, train_ppo

#: Names loaded from their modules on first use: name -> module.
_LAZY = {"EvalResult": "kgad.algos.evaluation", "evaluate": "kgad.algos.evaluation", "TrainResult": "kgad.algos.ppo",
         "train_ppo": "kgad.algos.ppo", "train_offpolicy": "kgad.algos.offpolicy"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def train(
    make_env: Callable[[], gym.Env],
    algo: PPOConfig | OffPolicyConfig | Mapping[str, Any],
    *,
    total_frames: int,
    frames_per_batch: int,
    seed: int,
    workers: int = 1,
    progress: bool = True,
    on_batch: Callable[[TrainResult], None] | None = None,
) -> TrainResult:
    """Train the learner ``algo.name`` with the hyperparameters ``algo``, with its
    ``torch_threads`` intra-op threads (:func:`kgad.algos.runtime.torch_threads`), its frames
    collected by ``workers`` processes (:mod:`kgad.algos.collect`). ``on_batch(result)`` is called
    once before training (0 frames: the untrained policy) and after every batch's update (the
    actor is ``result.actor``)."""
    from kgad.algos.offpolicy import train_offpolicy
    from kgad.algos.ppo import train_ppo
    from kgad.algos.runtime import torch_threads

    cfg = algo if isinstance(algo, PPOConfig | OffPolicyConfig) else _typed(algo)
    learner: Callable[..., TrainResult] = train_ppo if isinstance(cfg, PPOConfig) else train_offpolicy
    with torch_threads(cfg.torch_threads):
        return learner(make_env, cfg, total_frames=total_frames, frames_per_batch=frames_per_batch, seed=seed,
                       workers=workers, progress=progress, on_batch=on_batch)


def _typed(algo: Mapping[str, Any]) -> PPOConfig | OffPolicyConfig:
    name = algo.get("name")
    if name == "ppo":
        return PPOConfig(**algo)
    if name in OFF_POLICY:
        return OffPolicyConfig(**algo)
    raise ValueError(f"algo.name={name!r} is not a learner; allowed: {', '.join(LEARNERS)}")


__all__ = ["LEARNERS", "EvalResult", "OffPolicyConfig", "PPOConfig", "TrainResult", "evaluate", "train",
           "train_offpolicy", "train_ppo"]
