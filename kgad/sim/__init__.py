"""PyBullet simulation backend. :mod:`kgad.sim.bullet` is the only module that imports pybullet;
:mod:`kgad.sim.objects`, :mod:`kgad.sim.frames` and :mod:`kgad.sim.scene` are pure Python, and
importing this package (or them) does not import pybullet: the backend's names below load on
first use."""

from __future__ import annotations

import importlib
from typing import Any

from kgad.sim.objects import jaw_alignment, object_urdf
from kgad.sim.scene import TABLE_TOP

#: The backend's public names, loaded from kgad.sim.bullet on first use.
_BULLET = ("ARMS", "TIMESTEP", "FloatingGripper", "KukaArm", "SceneObject", "Sim", "add_table", "gripper_urdf",
           "make_robot", "robot_urdf")

__all__ = ["TABLE_TOP", "jaw_alignment", "object_urdf", *_BULLET]


def __getattr__(name: str) -> Any:
    if name in _BULLET:
        return getattr(importlib.import_module("kgad.sim.bullet"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
