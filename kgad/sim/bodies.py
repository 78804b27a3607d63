"""The scene's bodies in a :class:`~kgad.sim.client.Sim`: the graspable object and the table.

The table's geometry is :mod:`kgad.sim.scene`'s; the object's URDF is :mod:`kgad.sim.objects`'.
"""

from __future__ import annotations

import functools
import math

from kgad.facts import ObjectSpec
from kgad.sim.client import Sim, pybullet
from kgad.sim.objects import object_urdf
from kgad.sim.scene import TABLE_CENTER, TABLE_HALF_EXTENTS, TABLE_TOP

#: Table-object friction coefficient (the object's own coefficient is 1.0, see :class:`SceneObject`).
TABLE_FRICTION = 0.5
#: Friction of the object itself: PyBullet multiplies the two bodies' coefficients of a contact,
#: so with 1.0 here the pad-object coefficient is exactly ``design.friction``.
OBJECT_FRICTION = 1.0

__all__ = ["SceneObject", "add_table"]


class SceneObject:
    """The graspable object built from an :class:`ObjectSpec` via its generated URDF
    (:func:`kgad.sim.objects.object_urdf`, loaded from its text: no file outlives a load); the body
    is re-loaded on every :meth:`spawn` so no contact state carries over between episodes.
    Cylinders (the cylinder shape, the gear's root) are loaded as implicit cylinders, not meshes."""

    def __init__(self, sim: Sim, spec: ObjectSpec, name: str = "object") -> None:
        self.sim = sim
        self.spec = spec
        self.name = name
        self.urdf = object_urdf(spec)  #: its URDF text, loaded afresh by each spawn (no file kept)
        #: height of the centre above the table top when resting
        self.rest_z = TABLE_TOP + 0.5 * spec.size[2]
        self.uid = -1
        self._pose = functools.partial(pybullet.getBasePositionAndOrientation, physicsClientId=sim.id)
        self._velocity = functools.partial(pybullet.getBaseVelocity, physicsClientId=sim.id)
        self._euler = functools.partial(pybullet.getEulerFromQuaternion, physicsClientId=sim.id)
        self._contacts = functools.partial(pybullet.getContactPoints, physicsClientId=sim.id)

    def spawn(self, x: float, y: float, yaw: float) -> int:
        """(Re)create the body resting on the table at (x, y) with the given yaw."""
        c = self.sim.client
        self.sim.remove(self.name)
        orn = c.getQuaternionFromEuler([0.0, 0.0, yaw])
        uid = self.sim.load_urdf_text(
            self.urdf, f"kgad_object_{self.spec.shape}_",
            basePosition=[x, y, self.rest_z + 1e-4],
            baseOrientation=orn,
            flags=pybullet.URDF_USE_INERTIA_FROM_FILE | pybullet.URDF_USE_IMPLICIT_CYLINDER,
        )
        c.changeDynamics(
            uid, -1, lateralFriction=OBJECT_FRICTION, spinningFriction=0.0, rollingFriction=0.0, restitution=0.0
        )
        self.uid = self.sim.add(self.name, uid)
        return uid

    def pose(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """World position and roll-pitch-yaw."""
        pos, orn = self._pose(self.uid)
        return pos, self._euler(orn)

    def pose_quat(self) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
        """World position and orientation quaternion (x, y, z, w)."""
        return self._pose(self.uid)

    def velocity(self) -> tuple[float, float, float]:
        return self._velocity(self.uid)[0]

    def speed(self) -> float:
        v, _ = self._velocity(self.uid)
        return math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])

    def touches(self, body: int, distance: float = 5e-4) -> bool:
        """Whether the object touches ``body``: a contact point closer than ``distance`` [m]
        (PyBullet also reports points a few millimetres apart, inside its contact margin)."""
        for pt in self._contacts(bodyA=self.uid, bodyB=body):
            if pt[8] <= distance:
                return True
        return False

    def collision_shapes(self) -> int:
        """Number of collision shapes of the loaded body."""
        return len(self.sim.client.getCollisionShapeData(self.uid, -1))


def add_table(sim: Sim, name: str = "table") -> int:
    """A static box whose top is at :data:`TABLE_TOP`."""
    c = sim.client
    hx, hy, hz = TABLE_HALF_EXTENTS
    col = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[hx, hy, hz])
    vis = c.createVisualShape(pybullet.GEOM_BOX, halfExtents=[hx, hy, hz], rgbaColor=[0.55, 0.4, 0.3, 1.0])
    uid = c.createMultiBody(
        baseMass=0.0,
        baseCollisionShapeIndex=col,
        baseVisualShapeIndex=vis,
        basePosition=[TABLE_CENTER[0], TABLE_CENTER[1], TABLE_TOP - hz],
    )
    c.changeDynamics(uid, -1, lateralFriction=TABLE_FRICTION)
    return sim.add(name, uid)
