"""PyBullet simulation backend. :mod:`kgad.sim.client` is the only module that imports pybullet
(the world, :class:`~kgad.sim.client.Sim`); :mod:`kgad.sim.robots` (the robot carrying the gripper)
and :mod:`kgad.sim.bodies` (the object and the table) take it from there. :mod:`kgad.sim.urdf`,
:mod:`kgad.sim.objects`, :mod:`kgad.sim.frames` and :mod:`kgad.sim.scene` are pure Python, and
importing this package (or them) does not import pybullet: the backend's names below load on
first use."""

from __future__ import annotations

import importlib
from typing import Any

from kgad.sim.objects import jaw_alignment, object_urdf
from kgad.sim.scene import TABLE_TOP

#: The backend's public names -> the module (of kgad.sim) each is loaded from on first use.
_BACKEND = {
    "ARMS": "robots",
    "TIMESTEP": "client",
    "FloatingGripper": "robots",
    "KukaArm": "robots",
    "SceneObject": "bodies",
    "Sim": "client",
    "add_table": "bodies",
    "gripper_urdf": "urdf",
    "make_robot": "robots",
    "robot_urdf": "urdf",
}

__all__ = ["TABLE_TOP", "jaw_alignment", "object_urdf", *_BACKEND]


def __getattr__(name: str) -> Any:
    if name in _BACKEND:
        return getattr(importlib.import_module(f"kgad.sim.{_BACKEND[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
