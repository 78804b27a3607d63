"""Gymnasium environments of kgad. Importing this package registers ``kgad/Grasp-v0`` (one step = one
20 Hz robot command) and ``kgad/GraspSkill-v0`` (one step = one grasp attempt); their entry points
(:mod:`kgad.pipeline.registered`) build the graph's design for ``task=`` with design values as
keyword overrides. It does not import the physics engine (``GraspEnv`` loads on first use), so the
config schemas can import the reward's and the task's value types without pybullet."""

from __future__ import annotations

import importlib
from typing import Any

import gymnasium

from kgad.envs.reward import TERM_NAMES, RewardConfig
from kgad.envs.task import MAX_EPISODE_STEPS

#: Every environment id this package registers -> (its entry point, its episode's step limit:
#: the control-level env's truncation; None on the grasp level, whose every attempt terminates).
REGISTRY: dict[str, tuple[str, int | None]] = {
    "kgad/Grasp-v0": ("kgad.pipeline.registered:grasp", MAX_EPISODE_STEPS),
    "kgad/GraspSkill-v0": ("kgad.pipeline.registered:grasp_skill", None),
}
#: Every environment id this package registers.
ENV_IDS: tuple[str, ...] = tuple(REGISTRY)

for _id, (_entry, _steps) in REGISTRY.items():
    if _id not in gymnasium.registry:
        gymnasium.register(id=_id, entry_point=_entry, max_episode_steps=_steps)

__all__ = ["ENV_IDS", "TERM_NAMES", "GraspEnv", "RewardConfig"]


def __getattr__(name: str) -> Any:
    if name == "GraspEnv":
        return importlib.import_module("kgad.envs.grasp").GraspEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
