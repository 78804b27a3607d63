"""The scene's fixed geometry, in pure Python (no pybullet): where the table is.

:mod:`kgad.sim.bodies` builds the table from these numbers; the task and the scripted grasp read
them without importing the physics engine.
"""

from __future__ import annotations

#: Height of the table top in the world frame [m].
TABLE_TOP = 0.0
#: Table box: centre (x, y) and half extents (x, y, z) [m].
TABLE_CENTER = (0.6, 0.0)
TABLE_HALF_EXTENTS = (0.35, 0.4, 0.025)


def on_table(x: float, y: float) -> bool:
    """Whether (x, y) lies over the table top."""
    return abs(x - TABLE_CENTER[0]) <= TABLE_HALF_EXTENTS[0] and abs(y - TABLE_CENTER[1]) <= TABLE_HALF_EXTENTS[1]
