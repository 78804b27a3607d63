"""The PyBullet client: one physics world per :class:`Sim`, its bodies addressed by name.

This is the only module of kgad that imports pybullet (with its import banner silenced); the other
modules of :mod:`kgad.sim` take ``pybullet`` from here. Each :class:`Sim` owns its own
``BulletClient`` (DIRECT, or GUI for ``render_mode="human"``), so several environments live side
by side in one process.
"""

from __future__ import annotations

import contextlib
import functools
import os
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from kgad.mechanics import G


@contextlib.contextmanager
def _silenced() -> Iterator[None]:
    """Send what C code writes on file descriptors 1 and 2 to /dev/null (PyBullet prints its build
    time on import and ``argv[0]=`` on connect, which is noise on a user's terminal)."""
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    saved = (os.dup(1), os.dup(2))
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, null):
            os.close(fd)


with _silenced():
    import pybullet
from pybullet_utils.bullet_client import BulletClient  # noqa: E402

#: Physics step [s].
TIMESTEP = 1.0 / 240.0
#: Constraint-solver iterations per step. PyBullet's default 50 leaves the coupled finger motors
#: short of their force limit when squeezing a heavy object; 100 lets them saturate, so the
#: clamping force is F.
SOLVER_ITERATIONS = 100

__all__ = ["SOLVER_ITERATIONS", "TIMESTEP", "Sim", "pybullet"]


def has_display() -> bool:
    """Whether the PyBullet GUI can open here (on Linux: DISPLAY or WAYLAND_DISPLAY is set)."""
    return not sys.platform.startswith("linux") or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class Sim:
    """One PyBullet world, with bodies addressed by name.

    Args:
        gui: connect with the GUI (needs a display) instead of DIRECT.
        solver_iterations: constraint-solver iterations per step (:data:`SOLVER_ITERATIONS`).

    Attributes:
        client: the per-instance ``BulletClient``.
        bodies: name -> body unique id.
        physics_time: cumulative wall time spent in ``stepSimulation`` [s] (never reset).
    """

    def __init__(
        self,
        timestep: float = TIMESTEP,
        gravity: float = G,
        substeps: int = 12,
        gui: bool = False,
        solver_iterations: int = SOLVER_ITERATIONS,
    ) -> None:
        if gui:
            if not has_display():
                raise RuntimeError(
                    "render_mode='human' opens the PyBullet GUI and needs a display, but neither DISPLAY "
                    "nor WAYLAND_DISPLAY is set; use render_mode='rgb_array' (or kgad.envs.media.record_gif) "
                    "on a headless machine"
                )
            try:
                self.client = BulletClient(connection_mode=pybullet.GUI)
            except pybullet.error as err:
                raise RuntimeError(f"could not open the PyBullet GUI (render_mode='human'): {err}") from err
        else:
            with _silenced():
                self.client = BulletClient(connection_mode=pybullet.DIRECT)
        self.gui = gui
        self.id: int = self.client._client
        if self.id < 0:
            raise RuntimeError("could not connect to PyBullet")
        self.timestep = timestep
        self.substeps = substeps
        self.client.setTimeStep(timestep)
        self.client.setGravity(0.0, 0.0, -gravity)
        self.client.setPhysicsEngineParameter(
            deterministicOverlappingPairs=1, numSolverIterations=int(solver_iterations)
        )
        self.bodies: dict[str, int] = {}
        self.physics_time = 0.0
        self._step_simulation = functools.partial(pybullet.stepSimulation, physicsClientId=self.id)

    # -- bodies ---------------------------------------------------------------------------------
    def load_urdf_text(self, text: str, prefix: str, **kwargs: Any) -> int:
        """Load a body from URDF ``text``: written to a temporary file only while PyBullet reads it,
        so no file outlives the call, whatever ends the process later."""
        fd, path = tempfile.mkstemp(prefix=prefix, suffix=".urdf")
        try:
            with os.fdopen(fd, "w") as f:
                f.write(text)
            return int(self.client.loadURDF(path, **kwargs))
        finally:
            os.unlink(path)

    def add(self, name: str, body: int) -> int:
        self.bodies[name] = body
        return body

    def remove(self, name: str) -> None:
        body = self.bodies.pop(name, None)
        if body is not None:
            self.client.removeBody(body)

    def add_marker(self, name: str, position: tuple[float, float, float], radius: float = 0.025,
                   rgba: tuple[float, float, float, float] = (0.85, 0.1, 0.1, 0.7)) -> int:
        """A flat disc that is seen and never touched (no collision shape, no mass): e.g. where
        an object is to be placed, for pictures."""
        c = self.client
        shape = c.createVisualShape(pybullet.GEOM_CYLINDER, radius=radius, length=0.001, rgbaColor=list(rgba))
        return self.add(name, c.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=-1,
                                                baseVisualShapeIndex=shape, basePosition=list(position)))

    def __getitem__(self, name: str) -> int:
        try:
            return self.bodies[name]
        except KeyError:
            raise KeyError(f"no body named {name!r}; bodies: {', '.join(self.bodies) or 'none'}") from None

    # -- stepping -------------------------------------------------------------------------------
    def step(self, n: int | None = None, hook: Callable[[float], None] | None = None) -> None:
        """Advance ``n`` physics steps (default: ``substeps``); ``physics_time`` accumulates the time
        of the ``stepSimulation`` calls alone.

        ``hook(f)`` runs before each physics step with ``f = k / n`` for k = 1..n (the fraction of
        the control step reached after it): the robot interpolates its command there.
        """
        step = self._step_simulation
        n = self.substeps if n is None else n
        clock = time.perf_counter
        if hook is None:
            t0 = clock()
            for _ in range(n):
                step()
            self.physics_time += clock() - t0
            return
        spent = 0.0
        for k in range(1, n + 1):
            hook(k / n)
            t0 = clock()
            step()
            spent += clock() - t0
        self.physics_time += spent

    def render(
        self,
        width: int = 320,
        height: int = 240,
        target: tuple[float, float, float] = (0.6, 0.0, 0.05),
        distance: float = 0.9,
        yaw: float = 50.0,
        pitch: float = -30.0,
    ) -> np.ndarray:
        """An RGB image (height, width, 3) uint8, with the CPU TinyRenderer."""
        c = self.client
        view = c.computeViewMatrixFromYawPitchRoll(list(target), distance, yaw, pitch, 0.0, 2)
        proj = c.computeProjectionMatrixFOV(60.0, width / height, 0.02, 5.0)
        _, _, rgba, _, _ = c.getCameraImage(width, height, view, proj, renderer=pybullet.ER_TINY_RENDERER)
        return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3].copy()

    def close(self) -> None:
        if self.id >= 0:
            try:
                self.client.disconnect()
            except pybullet.error:
                pass
            self.id = -1
