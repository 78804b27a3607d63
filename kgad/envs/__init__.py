"""Gymnasium environments of kgad. Importing this package registers ``kgad/Grasp-v0``; it does not
import the physics engine (``GraspEnv`` loads on first use), so the config schemas can import the
reward's and the task's value types without pybullet."""

from __future__ import annotations

import importlib
from typing import Any

import gymnasium

from kgad.envs.reward import TERM_NAMES, RewardConfig

#: Every environment id this package registers.
ENV_IDS: tuple[str, ...] = ("kgad/Grasp-v0",)

if "kgad/Grasp-v0" not in gymnasium.registry:
    gymnasium.register(id="kgad/Grasp-v0", entry_point="kgad.envs.grasp:GraspEnv")

__all__ = ["ENV_IDS", "TERM_NAMES", "GraspEnv", "RewardConfig"]


def __getattr__(name: str) -> Any:
    if name == "GraspEnv":
        return importlib.import_module("kgad.envs.grasp").GraspEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
