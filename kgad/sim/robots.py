"""The robots carrying the design's gripper, one interface: the KUKA arm and the floating gripper.

Frames: the robot base is at the origin, +x is the robot's forward direction, z up. The table
top lies at :data:`kgad.sim.scene.TABLE_TOP`. The gripper points down; at wrist yaw 0 its jaws
close along world y, and the wrist yaw turns the jaw axis about world z.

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
``closing_speed`` (:class:`~kgad.facts.GripperFacts`). Finger masses and inertias follow from
the geometry and ``design.finger_density`` (:mod:`kgad.sim.urdf`).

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

import functools
import math

import numpy as np

from kgad.design import Design
from kgad.facts import GripperFacts
from kgad.mechanics import cantilever_stiffness, finger_stiffness
from kgad.sim import frames
from kgad.sim.client import Sim, pybullet
from kgad.sim.urdf import gripper_geometry, gripper_urdf, robot_urdf

#: A rest pose of the arm with the elbow up, used as the IK seed and the null-space rest pose.
ARM_REST = (0.0, 0.55, 0.0, -1.45, 0.0, 1.15, 0.0)
#: The robot kinds :func:`make_robot` builds.
ARMS: tuple[str, ...] = ("kuka", "floating")
#: Largest force of the floating gripper's world constraint [N].
FLOATING_MAX_FORCE = 200.0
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

__all__ = ["ARMS", "FloatingGripper", "KukaArm", "make_robot"]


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
        uid = sim.load_urdf_text(robot_urdf(design, facts.pad_thickness, visuals=visuals), "kgad_robot_", flags=pybullet.URDF_USE_INERTIA_FROM_FILE, basePosition=[0, 0, 0], useFixedBase=True)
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

        One linear step suffices for a control step's motion (at most 1 cm and 0.1 rad), and it is
        more accurate and faster than PyBullet's iterative IK from the same state.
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
        uid = sim.load_urdf_text(gripper_urdf(design, facts.pad_thickness), "kgad_gripper_", flags=pybullet.URDF_USE_INERTIA_FROM_FILE, basePosition=list(base), baseOrientation=list(orn))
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
        self._orn: frames.Quat | None = orn  #: the orientation of every substep while the yaw holds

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
        self._orn = orn
        self.yaw = float(yaw)

    def command(self, tcp_position, yaw: float = 0.0) -> None:
        """The goal of this control step."""
        p0 = self._p0
        self._p0 = p0 = (p0[0] + self._dp[0], p0[1] + self._dp[1], p0[2] + self._dp[2])
        self._dp = (float(tcp_position[0]) - p0[0], float(tcp_position[1]) - p0[1], float(tcp_position[2]) - p0[2])
        self._yaw0 = self._yaw0 + self._dyaw
        self._dyaw = float(yaw) - self._yaw0
        self.yaw = float(yaw)
        # the wrist holds its yaw over most control steps: its orientation is then computed once
        self._orn = frames.down(self._yaw0) if self._dyaw == 0.0 else None

    def substep(self, f: float) -> None:
        """Constraint target at fraction ``f`` in (0, 1] of this control step."""
        p0, dp = self._p0, self._dp
        self._change(
            self.constraint,
            (p0[0] + dp[0] * f, p0[1] + dp[1] * f, p0[2] + dp[2] * f),
            jointChildFrameOrientation=self._orn or frames.down(self._yaw0 + self._dyaw * f),
            maxForce=FLOATING_MAX_FORCE,
        )


def make_robot(sim: Sim, design: Design, facts: GripperFacts, arm: str = "kuka", **kwargs) -> KukaArm | FloatingGripper:
    """The robot of kind ``arm`` (one of :data:`ARMS`) carrying the design's gripper."""
    if arm == "kuka":
        return KukaArm(sim, design, facts, **kwargs)
    if arm == "floating":
        return FloatingGripper(sim, design, facts, **kwargs)
    raise ValueError(f"arm={arm!r} is not supported; allowed: {', '.join(ARMS)}")
