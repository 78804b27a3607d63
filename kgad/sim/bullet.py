"""PyBullet backend: the simulation, the robot carrying the design's gripper, and the scene.

This is the only module of kgad that imports pybullet. Each :class:`Sim` owns its own
``BulletClient`` (DIRECT, or GUI for ``render_mode="human"``), so several environments live side
by side in one process.

Frames: the robot base is at the origin, +x is the robot's forward direction, z up. The table
top lies at :data:`TABLE_TOP`. The gripper points down; at wrist yaw 0 its jaws close along world
y, and the wrist yaw turns the jaw axis about world z.

Robots (:func:`make_robot`), one interface:

* ``"kuka"`` (:class:`KukaArm`): the pybullet_data KUKA LBR iiwa with the gripper fixed at its
  flange, as one multibody; each control step is one differential-IK step, the joint targets
  interpolated over the substeps.
* ``"floating"`` (:class:`FloatingGripper`): the gripper URDF alone with a free base, driven by a
  fixed constraint to the world whose pivot (at the TCP) and orientation move every substep.
  Same gripper, same contacts, no arm dynamics: for fast sweeps.

In both the two prismatic fingers are coupled by a gear constraint (ratio -1 on their joint
values, the bidirectional screw of the paper's figure 2c), so the clamping centre stays fixed,
and each finger's motor is limited to ``design.force / 2``: the sum of both jaws' normal forces
when squeezing an object is ``design.force``. The fingers close and open at the gripper's
``closing_speed`` (:class:`~kgad.design.GripperFacts`). Finger masses and inertias follow from
the geometry and ``design.finger_density``.

Finger compliance: a finger bends like a cantilever, k = 3 E I / L^3, in series with its pad
(:func:`kgad.mechanics.finger_stiffness`). A bending joint would be an explicit spring whose
period (~0.5 ms for a short aluminium finger) is far below the 1/240 s step, so it would be
unstable; instead the finger's stiffness is the stiffness of its contacts. PyBullet's soft
contacts (``contactStiffness``/``contactDamping``, solved implicitly through ERP and CFM, stable
at any stiffness) act per contact point, so each finger's stiffness is spread over the points of
its current contact manifold (k / n each, re-set whenever n changes), and the pads' penetration
under the clamping force is the finger's compression F_n / k. Its beam part is the tip
deflection (:attr:`_Robot.tip_deflection`), critically damped with the finger's mass.
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from string import Template

import numpy as np

from kgad import mechanics
from kgad.design import Design
from kgad.facts import GripperFacts, ObjectSpec
from kgad.mechanics import G, cantilever_stiffness, finger_stiffness
from kgad.sim import frames
from kgad.sim.objects import box_inertia, object_urdf, urdf_dir
from kgad.sim.scene import TABLE_CENTER, TABLE_HALF_EXTENTS, TABLE_TOP, on_table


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
import pybullet_data  # noqa: E402
from pybullet_utils.bullet_client import BulletClient  # noqa: E402

#: Physics step [s].
TIMESTEP = 1.0 / 240.0
#: Table-object friction coefficient (the object's own coefficient is 1.0, see :class:`SceneObject`).
TABLE_FRICTION = 0.5
#: Friction of the object itself: PyBullet multiplies the two bodies' coefficients of a contact,
#: so with 1.0 here the pad-object coefficient is exactly ``design.friction``.
OBJECT_FRICTION = 1.0

#: Flange offset of the KUKA link 7 frame (where the gripper palm is mounted) [m].
FLANGE_Z = 0.045
#: Palm thickness [m].
PALM_THICKNESS = 0.02
#: Palm mass [kg]: fixed (a housing with the screw drive; it does not scale with the fingers).
PALM_MASS = 0.25
#: Lightest finger link [kg] (keeps tiny fingers numerically well-conditioned).
MIN_FINGER_MASS = 0.005
#: Height of the TCP above the fingertips [m] (or half the finger length if that is smaller).
TCP_ABOVE_TIP = 0.01
#: The pad ends this far above the fingertip, so the tip itself is the rigid finger [m].
PAD_TIP_GAP = 0.002
#: Density of the elastomer pads [kg/m^3] (rubbers and polyurethanes are 0.9-1.3 t/m^3).
PAD_DENSITY = 1100.0
#: A rest pose of the arm with the elbow up, used as the IK seed and the null-space rest pose.
ARM_REST = (0.0, 0.55, 0.0, -1.45, 0.0, 1.15, 0.0)
#: The robot kinds :func:`make_robot` builds.
ARMS: tuple[str, ...] = ("kuka", "floating")
#: Largest force of the floating gripper's world constraint [N].
FLOATING_MAX_FORCE = 200.0
#: Constraint-solver iterations per step. PyBullet's default 50 leaves the coupled finger motors
#: short of their force limit when squeezing a heavy object (about 70% of F for the 1.5 kg cube);
#: 100 lets them saturate, so the clamping force is F.
SOLVER_ITERATIONS = 100
#: Largest force of the finger coupling constraint [N].
COUPLING_MAX_FORCE = 1000.0
#: PyBullet IK iterations of :meth:`KukaArm.ik` (reset poses and callers that need an absolute solve).
IK_ITERATIONS = 20
#: Damping (lambda^2) of the differential IK's least-squares step [m^2].
IK_DAMPING = 1e-3
#: Gain of the differential IK's null-space pull toward the rest pose (elbow up), per control step.
NULL_SPACE_GAIN = 0.1
#: Target speed of the finger motors once both pads touch the object [m/s]: fast enough that the
#: velocity motor saturates at its force limit F/2 against the blocked fingers.
HOLD_SPEED = 1.0

__all__ = [
    "ARMS",
    "TABLE_TOP",
    "TIMESTEP",
    "FloatingGripper",
    "KukaArm",
    "SceneObject",
    "Sim",
    "add_table",
    "gripper_geometry",
    "gripper_urdf",
    "make_robot",
    "on_table",
    "robot_urdf",
    "urdf_dir",
]


def _template() -> Template:
    path = urdf_dir() / "gripper.urdf.in"
    if not path.is_file():
        raise FileNotFoundError(f"gripper URDF template is missing: expected it at {path}")
    return Template(path.read_text())


def gripper_geometry(design: Design, pad_thickness: float) -> dict[str, float]:
    """Derived dimensions of the gripper [m, kg] (in the palm frame, z from flange toward tips)."""
    h, x_w, length, stroke = design.finger_thickness, design.finger_width, design.length, design.stroke
    palm_x = max(x_w, 0.04)
    palm_y = stroke + 2.0 * (h + pad_thickness) + 0.01
    finger_mass = max(mechanics.finger_mass(design.finger_density, length, x_w, h), MIN_FINGER_MASS)
    tcp_above_tip = min(TCP_ABOVE_TIP, 0.5 * length)
    pad_length = max(length - PAD_TIP_GAP, 0.5 * length)
    return {
        "pad_thickness": pad_thickness,
        "pad_length": pad_length,
        "pad_tip_gap": length - pad_length,
        "pad_cy": 0.5 * pad_thickness,
        "pad_cz": 0.5 * pad_length,
        "pad_mass": max(PAD_DENSITY * pad_length * x_w * pad_thickness, 1e-4),
        "palm_x": palm_x,
        "palm_y": palm_y,
        "palm_z": PALM_THICKNESS,
        "palm_cz": 0.5 * PALM_THICKNESS,
        "palm_mass": PALM_MASS,
        "finger_mass": finger_mass,
        "finger_cy": pad_thickness + 0.5 * h,
        "finger_cz": 0.5 * length,
        "half_stroke": 0.5 * stroke,
        "tcp_above_tip": tcp_above_tip,
        "tcp_z": PALM_THICKNESS + length - tcp_above_tip,
        # flange to TCP along the gripper axis
        "flange_to_tcp": FLANGE_Z + PALM_THICKNESS + length - tcp_above_tip,
    }


def gripper_urdf(design: Design, pad_thickness: float) -> str:
    """The gripper URDF text (a standalone ``<robot>``) filled from the template."""
    g = gripper_geometry(design, pad_thickness)
    pi = box_inertia(g["palm_mass"], g["palm_x"], g["palm_y"], g["palm_z"])
    fi = box_inertia(g["finger_mass"], design.finger_width, design.finger_thickness, design.length)
    di = box_inertia(g["pad_mass"], design.finger_width, pad_thickness, g["pad_length"])
    values = {
        **{k: f"{v:.9g}" for k, v in g.items()},
        "length": f"{design.length:.9g}",
        "force": f"{design.force:.9g}",
        "friction": f"{design.friction:.9g}",
        "stroke": f"{design.stroke:.9g}",
        "finger_width": f"{design.finger_width:.9g}",
        "finger_thickness": f"{design.finger_thickness:.9g}",
        "finger_density": f"{design.finger_density:.9g}",
        "finger_force": f"{0.5 * design.force:.9g}",
        "finger_velocity": "1.0",
        "palm_ixx": f"{pi[0]:.9g}",
        "palm_iyy": f"{pi[1]:.9g}",
        "palm_izz": f"{pi[2]:.9g}",
        "finger_ixx": f"{fi[0]:.9g}",
        "finger_iyy": f"{fi[1]:.9g}",
        "finger_izz": f"{fi[2]:.9g}",
        "pad_ixx": f"{di[0]:.9g}",
        "pad_iyy": f"{di[1]:.9g}",
        "pad_izz": f"{di[2]:.9g}",
    }
    return _template().substitute(values)


def robot_urdf(design: Design, pad_thickness: float, visuals: bool = True) -> str:
    """One URDF: the pybullet_data KUKA iiwa (mesh paths made absolute) with the gripper fixed to
    ``lbr_iiwa_link_7`` at the flange. Loaded as one rigid multibody (no constraint drift)."""
    kuka_dir = Path(pybullet_data.getDataPath()) / "kuka_iiwa"
    kuka = (kuka_dir / "model.urdf").read_text()
    kuka = kuka.replace('filename="meshes/', f'filename="{kuka_dir / "meshes"}/')
    gripper = gripper_urdf(design, pad_thickness)
    body = gripper[gripper.index(">", gripper.index("<robot")) + 1 : gripper.rindex("</robot>")]
    mount = (
        '  <joint name="gripper_mount" type="fixed">\n'
        '    <parent link="lbr_iiwa_link_7"/>\n    <child link="gripper_palm"/>\n'
        f'    <origin xyz="0 0 {FLANGE_Z}" rpy="0 0 0"/>\n  </joint>\n'
    )
    text = kuka[: kuka.rindex("</robot>")] + mount + body + "</robot>\n"
    if not visuals:
        import re

        text = re.sub(r"<visual>.*?</visual>", "", text, flags=re.S)
    return text


def _load_urdf_text(sim: Sim, text: str, prefix: str, **kwargs) -> int:
    """Write ``text`` to a temporary file, load it, delete the file."""
    fd, path = tempfile.mkstemp(prefix=prefix, suffix=".urdf")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        return int(sim.client.loadURDF(path, flags=pybullet.URDF_USE_INERTIA_FROM_FILE, **kwargs))
    finally:
        os.unlink(path)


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
            if sys.platform.startswith("linux") and not (
                os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
            ):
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
    def add(self, name: str, body: int) -> int:
        self.bodies[name] = body
        return body

    def remove(self, name: str) -> None:
        body = self.bodies.pop(name, None)
        if body is not None:
            self.client.removeBody(body)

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


class _Robot:
    """The part shared by both robots: the coupled fingers, contacts and the TCP state.

    Each finger's joint value is its inner-face distance from the clamping centre, in
    [0, stroke/2]. Closing drives both fingers with velocity control limited to ``force/2`` each.
    Subclasses load the body (setting ``uid``) and call :meth:`_setup_gripper`.
    """

    uid: int

    def __init__(self, sim: Sim, design: Design, facts: GripperFacts) -> None:
        self.sim = sim
        self.design = design
        self.facts = facts
        self.geometry = gripper_geometry(design, facts.pad_thickness)
        self.close_speed = facts.closing_speed
        self.open_speed = facts.closing_speed  # the same screw drive both ways
        beam = cantilever_stiffness(facts.finger_modulus, design.finger_width, design.finger_thickness, design.length)
        #: a finger's stiffness at its pad, beam in series with the pad [N/m]
        self.stiffness = finger_stiffness(
            facts.finger_modulus, design.finger_width, design.finger_thickness, design.length, facts.pad_stiffness
        )
        #: share of a finger's compression that is beam bending (the rest is the pad)
        self.beam_share = self.stiffness / beam
        #: critical damping of the finger's mass on that stiffness [N s/m]
        self.damping = 2.0 * math.sqrt(self.stiffness * self.geometry["finger_mass"])
        self._points = [0, 0]
        #: mean pad penetration of each finger's contact points at the last :meth:`contacts` [m]
        self.compression = (0.0, 0.0)
        #: normal force of the palm on the body of the last :meth:`contacts` [N]
        self.palm_force = 0.0
        cid = sim.id
        self._link_state = functools.partial(pybullet.getLinkState, physicsClientId=cid)
        self._joint_states = functools.partial(pybullet.getJointStates, physicsClientId=cid)
        self._contacts = functools.partial(pybullet.getContactPoints, physicsClientId=cid)
        self._motor_array = functools.partial(pybullet.setJointMotorControlArray, physicsClientId=cid)
        self._vel_mode = pybullet.VELOCITY_CONTROL
        self._finger_force = [0.5 * design.force, 0.5 * design.force]
        self._closing: bool | None = None
        self._holding = False  # both pads on the object while closing: press at the force limit
        #: the commanded wrist yaw of the current control step's goal [rad]
        self.yaw = 0.0

    def _setup_gripper(self) -> None:
        c = self.sim.client
        uid = self.uid
        links: dict[str, int] = {}
        for j in range(c.getNumJoints(uid)):
            info = c.getJointInfo(uid, j)
            links[info[12].decode()] = j
        self.links = links
        self.left = links["gripper_left_finger"]
        self.right = links["gripper_right_finger"]
        self.tcp = links["gripper_tcp"]
        self.palm = -1 if "gripper_palm" not in links else links["gripper_palm"]
        self.fingers = [self.left, self.right]
        self.pads = [links["gripper_left_pad"], links["gripper_right_pad"]]
        #: contact link -> finger (0 left, 1 right): the pad and the rigid finger behind it
        self._side = {self.left: 0, self.pads[0]: 0, self.right: 1, self.pads[1]: 1}
        for link in (*self.fingers, *self.pads):
            c.changeDynamics(uid, link, lateralFriction=self.design.friction, spinningFriction=0.0, rollingFriction=0.0)
        self._change_dynamics = functools.partial(pybullet.changeDynamics, physicsClientId=self.sim.id)
        self._points = [0, 0]
        for i in range(2):
            self._spread_stiffness(i, 1)
        # the bidirectional screw: both joint values move together (q_left - q_right -> 0)
        self.coupling = c.createConstraint(
            uid, self.left, uid, self.right, pybullet.JOINT_GEAR, [0, 1, 0], [0, 0, 0], [0, 0, 0]
        )
        c.changeConstraint(self.coupling, gearRatio=-1.0, maxForce=COUPLING_MAX_FORCE, erp=0.2)

    # -- fingers ----------------------------------------------------------------------------------
    def reset_fingers(self, q: float | None = None) -> None:
        """Put both fingers at inner-face distance ``q`` from the centre (default: fully open)."""
        c = self.sim.client
        v = self.geometry["half_stroke"] if q is None else q
        for j in self.fingers:
            c.resetJointState(self.uid, j, v, 0.0)
        self._closing = None
        self._holding = False
        for i in range(2):
            self._spread_stiffness(i, 1)

    def grip(self, close: bool) -> None:
        """Close (toward the centre, force/2 per finger) or open (outward); only re-issued on change."""
        if close is self._closing:
            return
        self._closing = close
        self._holding = False
        self._drive()

    def _drive(self) -> None:
        """The screw drive's command: travel at the closing speed; once both pads are on the
        object, press with the force limit (PyBullet's velocity motor pushes with a force that
        grows with its velocity error, so a blocked finger tracking the slow closing speed
        would squeeze with only part of F/2; a fast target saturates it at its limit, as a
        gripper's force control does, while the object stops the fingers)."""
        if self._closing:
            speed = -(HOLD_SPEED if self._holding else self.close_speed)
        else:
            speed = self.open_speed
        self._motor_array(
            self.uid, self.fingers, self._vel_mode, targetVelocities=[speed, speed], forces=self._finger_force
        )

    def finger_state(self) -> tuple[float, float, float, float]:
        """(q_left, q_right, motor force left, motor force right)."""
        left, right = self._joint_states(self.uid, self.fingers)
        return left[0], right[0], left[3], right[3]

    # -- TCP ----------------------------------------------------------------------------------------
    def tcp_pose(self) -> tuple[tuple[float, float, float], tuple[float, float, float, float], tuple[float, float, float]]:
        """TCP world position, orientation quaternion (x, y, z, w) and linear velocity."""
        s = self._link_state(self.uid, self.tcp, computeLinkVelocity=1)
        return s[4], s[5], s[6]

    def _spread_stiffness(self, finger: int, points: int) -> None:
        """Give each of a finger's ``points`` contact points 1/points of its stiffness and damping."""
        self._points[finger] = points
        self._change_dynamics(
            self.uid,
            self.pads[finger],
            contactStiffness=self.stiffness / points,
            contactDamping=self.damping / points,
        )

    def contacts(self, body: int) -> tuple[bool, bool, float, float]:
        """(left finger touches body, right finger touches body, left normal force, right normal force) [N].

        The total clamping force is the sum of the two normal forces. Also updates
        :attr:`compression`, :attr:`palm_force` (the palm's normal force on ``body``: a finger too
        short presses the palm on the object) and spreads each finger's stiffness over its pad's
        contact points.
        """
        forces = [0.0, 0.0]
        depth = [0.0, 0.0]
        pad_points = [0, 0]
        touching = [False, False]
        side, pads, palm_link = self._side, self.pads, self.palm
        palm = 0.0
        for pt in self._contacts(bodyA=self.uid, bodyB=body):
            i = side.get(pt[3])
            if i is None:  # the palm or the arm
                if pt[3] == palm_link:
                    palm += pt[9]
                continue
            touching[i] = True
            forces[i] += pt[9]
            if pt[3] == pads[i]:
                pad_points[i] += 1
                depth[i] -= pt[8]
        depths = [max(depth[i] / pad_points[i], 0.0) if pad_points[i] else 0.0 for i in range(2)]
        for i in range(2):
            if pad_points[i] and pad_points[i] != self._points[i]:
                self._spread_stiffness(i, pad_points[i])
        self.compression = (depths[0], depths[1])
        self.palm_force = palm
        holding = bool(self._closing and pad_points[0] and pad_points[1])
        if holding is not self._holding:
            self._holding = holding
            self._drive()
        return touching[0], touching[1], forces[0], forces[1]

    @property
    def tip_deflection(self) -> float:
        """Beam bending at the tips now: the mean compression of both fingers times the beam's share [m]."""
        return 0.5 * (self.compression[0] + self.compression[1]) * self.beam_share

    def touches(self, body: int) -> bool:
        """Whether any part of the gripper is in contact with (or within 0 m of) ``body``."""
        return bool(self.sim.client.getClosestPoints(self.uid, body, 0.0))

    # -- motion (subclasses) ------------------------------------------------------------------------
    def reset_pose(self, tcp_position, yaw: float = 0.0) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def command(self, tcp_position, yaw: float = 0.0) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def substep(self, f: float) -> None:  # pragma: no cover - abstract
        raise NotImplementedError


class KukaArm(_Robot):
    """The KUKA iiwa carrying the design's two-finger translational gripper, as one multibody.

    :meth:`command` takes one damped-least-squares step of differential IK per control step from
    the arm's current state (:meth:`resolve_rate`); :meth:`substep` sets the arm's joint position
    targets interpolated between the previous and the new goal. Resets use PyBullet's iterative
    IK (:meth:`solve_pose`).
    """

    def __init__(
        self,
        sim: Sim,
        design: Design,
        facts: GripperFacts,
        name: str = "robot",
        visuals: bool = True,
    ) -> None:
        super().__init__(sim, design, facts)
        c = sim.client
        uid = _load_urdf_text(sim, robot_urdf(design, facts.pad_thickness, visuals=visuals), "kgad_robot_", basePosition=[0, 0, 0], useFixedBase=True)
        self.uid = sim.add(name, uid)
        self._setup_gripper()
        self.arm_joints: list[int] = []
        self.arm_forces: list[float] = []
        lower: list[float] = []
        upper: list[float] = []
        for j in range(c.getNumJoints(uid)):
            info = c.getJointInfo(uid, j)
            if info[2] != pybullet.JOINT_FIXED:
                lower.append(info[8])
                upper.append(info[9])
            if info[1].decode().startswith("lbr_iiwa_joint_"):
                self.arm_joints.append(j)
                self.arm_forces.append(float(info[10]))
        self.n_arm = len(self.arm_joints)
        # IK null space over all movable DOFs (7 arm + 2 fingers)
        self._ik_lower = lower
        self._ik_upper = upper
        self._ik_ranges = [u - lo for lo, u in zip(lower, upper, strict=True)]
        self._ik_rest = [*ARM_REST, 0.0, 0.0]
        cid = sim.id
        self._ik = functools.partial(pybullet.calculateInverseKinematics, physicsClientId=cid)
        self._pos_mode = pybullet.POSITION_CONTROL
        self._pose_cache: dict[tuple[float, ...], list[float]] = {}
        self._jacobian = functools.partial(pybullet.calculateJacobian, physicsClientId=cid)
        self._movable = [*self.arm_joints, *self.fingers]
        self._zeros = [0.0] * len(self._movable)
        self._q_rest = np.array(ARM_REST)
        self._damping_eye = IK_DAMPING * np.eye(6)
        self._ik_low = np.array(lower[: self.n_arm])
        self._ik_high = np.array(upper[: self.n_arm])
        self._q0: list[float] = list(ARM_REST)
        self._dq: list[float] = [0.0] * self.n_arm
        self._q_cmd: list[float] = list(ARM_REST)

    # -- arm --------------------------------------------------------------------------------------
    def ik(self, position, yaw: float = 0.0, iterations: int = IK_ITERATIONS, threshold: float = 1e-4) -> list[float]:
        """Arm joint angles putting the TCP at ``position`` pointing down at wrist ``yaw`` (one IK solve)."""
        q = self._ik(
            self.uid,
            self.tcp,
            position,
            frames.down(yaw),
            lowerLimits=self._ik_lower,
            upperLimits=self._ik_upper,
            jointRanges=self._ik_ranges,
            restPoses=self._ik_rest,
            maxNumIterations=iterations,
            residualThreshold=threshold,
        )
        return list(q[: self.n_arm])

    def solve_pose(self, position, yaw: float = 0.0, rounds: int = 30) -> list[float]:
        """Accurate IK by repeated solve-and-reset from the rest pose (at reset, cached per pose)."""
        key = (*(round(float(v), 9) for v in position), round(float(yaw), 9))
        cached = self._pose_cache.get(key)
        if cached is not None:
            return list(cached)
        q = list(ARM_REST)
        self.reset_arm(q)
        for _ in range(rounds):
            q = self.ik(position, yaw, iterations=100, threshold=1e-6)
            self.reset_arm(q)
        self._pose_cache[key] = list(q)
        return q

    def reset_arm(self, q) -> None:
        c = self.sim.client
        for j, v in zip(self.arm_joints, q, strict=True):
            c.resetJointState(self.uid, j, v, 0.0)

    def set_arm_targets(self, q) -> None:
        self._motor_array(self.uid, self.arm_joints, self._pos_mode, targetPositions=q, forces=self.arm_forces)

    # -- the robot interface -------------------------------------------------------------------------
    def reset_pose(self, tcp_position, yaw: float = 0.0) -> None:
        """Joint resets (no simulation): TCP at ``tcp_position``, pointing down at ``yaw``, fingers open."""
        q = self.solve_pose(list(tcp_position), yaw)
        self.reset_arm(q)
        self.set_arm_targets(q)
        self.reset_fingers()
        self.grip(False)
        self._q_cmd = list(q)
        self._q0 = list(q)
        self._dq = [0.0] * self.n_arm
        self.yaw = float(yaw)

    def resolve_rate(self, position, yaw: float = 0.0) -> list[float]:
        """Arm joint goals that move the TCP from where it is now to ``position``, pointing down at
        ``yaw``: q + J+ e + (I - J+ J) k (q_rest - q), J the TCP's 6x7 Jacobian at the current joint
        state, J+ its damped pseudo-inverse and e the position and (small-angle) orientation error.

        One linear step suffices for a control step's motion (at most 1 cm and 0.1 rad): measured
        over a 200-step path of such steps, 0.3 mm mean and 0.8 mm largest TCP error at 0.07 ms,
        against 0.7 mm / 1.0 mm at 0.12-0.17 ms for PyBullet's IK with 20 iterations (which starts
        from the same state but keeps iterating its whole null-space solve).
        """
        states = self._joint_states(self.uid, self._movable)
        q = [st[0] for st in states]
        link = self._link_state(self.uid, self.tcp)
        jl, ja = self._jacobian(self.uid, self.tcp, [0.0, 0.0, 0.0], q, self._zeros, self._zeros)
        n = self.n_arm
        jac = np.vstack((np.asarray(jl)[:, :n], np.asarray(ja)[:, :n]))
        qe = frames.mul(frames.down(yaw), frames.conj(link[5]))
        sign = 1.0 if qe[3] >= 0 else -1.0
        err = np.array(
            (position[0] - link[4][0], position[1] - link[4][1], position[2] - link[4][2],
             2.0 * sign * qe[0], 2.0 * sign * qe[1], 2.0 * sign * qe[2])
        )
        qa = np.asarray(q[:n])
        pull = NULL_SPACE_GAIN * (self._q_rest - qa)
        # J+ = J^T (J J^T + lambda I)^-1; the null-space projection (I - J+ J) applied to the pull
        y = np.linalg.solve(jac @ jac.T + self._damping_eye, np.column_stack((err, jac @ pull)))
        dq = jac.T @ (y[:, 0] - y[:, 1]) + pull
        return np.minimum(np.maximum(qa + dq, self._ik_low), self._ik_high).tolist()

    def command(self, tcp_position, yaw: float = 0.0) -> None:
        """The goal of this control step (one differential-IK step, :meth:`resolve_rate`)."""
        q_goal = self.resolve_rate(tcp_position, yaw)
        q0 = self._q_cmd
        self._q0 = q0
        self._dq = [g - s for g, s in zip(q_goal, q0, strict=True)]
        self._q_cmd = q_goal
        self.yaw = float(yaw)

    def substep(self, f: float) -> None:
        """Joint targets at fraction ``f`` in (0, 1] of this control step."""
        self.set_arm_targets([s + d * f for s, d in zip(self._q0, self._dq, strict=True)])


class FloatingGripper(_Robot):
    """The design's gripper alone, its free base held by a fixed constraint to the world.

    The constraint's pivot is the TCP; :meth:`substep` moves its target position and
    orientation (linearly interpolated over the control step) with :data:`FLOATING_MAX_FORCE`.
    """

    def __init__(
        self,
        sim: Sim,
        design: Design,
        facts: GripperFacts,
        name: str = "robot",
        start: tuple[float, float, float] = (0.55, 0.0, 0.3),
    ) -> None:
        super().__init__(sim, design, facts)
        g = self.geometry
        #: TCP offset from the base (palm centre of mass) along the palm's z axis [m]
        self._tcp_from_com = g["tcp_z"] - g["palm_cz"]
        orn = frames.down(0.0)
        base = self._com_position(start)
        uid = _load_urdf_text(sim, gripper_urdf(design, facts.pad_thickness), "kgad_gripper_", basePosition=list(base), baseOrientation=list(orn))
        self.uid = sim.add(name, uid)
        self._setup_gripper()
        c = sim.client
        self.constraint = c.createConstraint(
            uid,
            -1,
            -1,
            -1,
            pybullet.JOINT_FIXED,
            [0, 0, 0],
            [0.0, 0.0, self._tcp_from_com],
            list(start),
            childFrameOrientation=list(orn),
        )
        c.changeConstraint(self.constraint, list(start), jointChildFrameOrientation=list(orn), maxForce=FLOATING_MAX_FORCE)
        self._change = functools.partial(pybullet.changeConstraint, physicsClientId=sim.id)
        self._p0 = tuple(float(v) for v in start)
        self._dp = (0.0, 0.0, 0.0)
        self._yaw0 = 0.0
        self._dyaw = 0.0

    def _com_position(self, tcp) -> tuple[float, float, float]:
        # pointing down the palm z axis is world -z at any yaw: the base lies straight above the TCP
        return (float(tcp[0]), float(tcp[1]), float(tcp[2]) + self._tcp_from_com)

    def reset_pose(self, tcp_position, yaw: float = 0.0) -> None:
        """Base reset (no simulation): TCP at ``tcp_position``, pointing down at ``yaw``, fingers open."""
        c = self.sim.client
        orn = frames.down(yaw)
        c.resetBasePositionAndOrientation(self.uid, list(self._com_position(tcp_position)), list(orn))
        c.resetBaseVelocity(self.uid, [0, 0, 0], [0, 0, 0])
        c.changeConstraint(self.constraint, list(tcp_position), jointChildFrameOrientation=list(orn), maxForce=FLOATING_MAX_FORCE)
        self.reset_fingers()
        self.grip(False)
        self._p0 = tuple(float(v) for v in tcp_position)
        self._dp = (0.0, 0.0, 0.0)
        self._yaw0 = float(yaw)
        self._dyaw = 0.0
        self.yaw = float(yaw)

    def command(self, tcp_position, yaw: float = 0.0) -> None:
        """The goal of this control step."""
        p0 = self._p0
        self._p0 = p0 = (p0[0] + self._dp[0], p0[1] + self._dp[1], p0[2] + self._dp[2])
        self._dp = (float(tcp_position[0]) - p0[0], float(tcp_position[1]) - p0[1], float(tcp_position[2]) - p0[2])
        self._yaw0 = self._yaw0 + self._dyaw
        self._dyaw = float(yaw) - self._yaw0
        self.yaw = float(yaw)

    def substep(self, f: float) -> None:
        """Constraint target at fraction ``f`` in (0, 1] of this control step."""
        p0, dp = self._p0, self._dp
        self._change(
            self.constraint,
            (p0[0] + dp[0] * f, p0[1] + dp[1] * f, p0[2] + dp[2] * f),
            jointChildFrameOrientation=frames.down(self._yaw0 + self._dyaw * f),
            maxForce=FLOATING_MAX_FORCE,
        )


def make_robot(sim: Sim, design: Design, facts: GripperFacts, arm: str = "kuka", **kwargs) -> KukaArm | FloatingGripper:
    """The robot of kind ``arm`` (one of :data:`ARMS`) carrying the design's gripper."""
    if arm == "kuka":
        return KukaArm(sim, design, facts, **kwargs)
    if arm == "floating":
        return FloatingGripper(sim, design, facts, **kwargs)
    raise ValueError(f"arm={arm!r} is not supported; allowed: {', '.join(ARMS)}")


class SceneObject:
    """The graspable object built from an :class:`ObjectSpec` via its generated URDF
    (:func:`kgad.sim.objects.object_urdf`, written once to a private temporary folder); the body
    is re-loaded on every :meth:`spawn` so no contact state carries over between episodes.
    Cylinders (the cylinder shape, the gear's root) are loaded as implicit cylinders, not meshes."""

    def __init__(self, sim: Sim, spec: ObjectSpec, name: str = "object") -> None:
        self.sim = sim
        self.spec = spec
        self.name = name
        self._dir = tempfile.mkdtemp(prefix="kgad_object_")
        self.urdf_path = os.path.join(self._dir, f"{spec.shape}.urdf")
        with open(self.urdf_path, "w") as f:
            f.write(object_urdf(spec))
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
        uid = c.loadURDF(
            self.urdf_path,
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

    def __del__(self) -> None:
        shutil.rmtree(getattr(self, "_dir", ""), ignore_errors=True)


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
