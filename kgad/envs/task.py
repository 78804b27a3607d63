"""The grasp-lift-move-place task (paper section 2.1.1): its scene, its episode state and its events.

:class:`GraspTask` owns the table and the object, places the object at a random seeded pose on
reset, and turns each control step's observation and contact forces into :class:`Events`
(aligned, grasped, lifted, moved, placed, damaged, dropped), tracking the handling quality (slip,
rotation, impact, tilt) and the success criteria in one :class:`EpisodeState`. Of the reward it
knows only how to measure the approach distance; :class:`kgad.envs.grasp.GraspEnv` composes it
with the robot and the reward.

Where the TCP goes is the policy's choice: the task states only the region a grasp must reach
(:meth:`GraspTask.approach_distance`: over the object, the fingertips down to ``grasp_depth`` of
its height), the same for every design. A finger too short for the
object meets the physics instead: the palm lands on the object's top before the pads are deep
enough.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING

import numpy as np

from kgad.envs.success import SuccessConfig
from kgad.facts import ObjectSpec
from kgad.mechanics import hertz_peak_pressure
from kgad.sim import frames
from kgad.sim.objects import jaw_alignment, yaw_error
from kgad.sim.scene import TABLE_TOP, on_table

if TYPE_CHECKING:  # the physics engine loads only when a task builds its scene
    from kgad.sim.client import Sim

#: Nominal object position (x, y) on the table [m].
NOMINAL_XY = (0.55, 0.0)
#: The task's geometry unless a config says otherwise (paper section 2.1.1): the object's initial
#: area as offsets from NOMINAL_XY (x_min, x_max, y_min, y_max), the lift, the move along +x [m].
AREA: tuple[float, float, float, float] = (-0.03, 0.03, -0.03, 0.03)
LIFT_HEIGHT = 0.10
MOVE_DISTANCE = 0.10
#: Control steps (20 Hz) before a grasp attempt is truncated, unless a config says otherwise.
MAX_EPISODE_STEPS = 100
#: A world pose: position [m] and quaternion (x, y, z, w).
Pose = tuple[tuple[float, float, float], tuple[float, float, float, float]]
#: Control steps without any finger contact after which a lifted object counts as dropped.
DROP_STEPS = 3


@dataclass(frozen=True)
class TaskThresholds:
    """Thresholds of the task's events and the facts of its design checks. Distances in metres.

    Event thresholds (the same for every cell, so every arm of a comparison meets the same task):

    Attributes:
        contact_stable_steps: consecutive control steps of two-finger contact after which the
            grasp counts as stable (``info["grasped"]``).
        align_tolerance: horizontal TCP-object distance that counts as aligned [m].
        yaw_tolerance: jaw yaw error that counts as aligned [rad] (0.05: half the gear's tooth
            half-pitch of about 0.09 rad).
        lift_tolerance: the lift counts as reached this far below the lift height [m].
        place_tolerance: horizontal distance object-target that counts as "at the target" [m].
        rest_tolerance: the object rests on the table when its centre is within this of its
            resting height [m].
        place_speed: the object is at rest below this linear speed [m/s].
        grasp_depth: fraction of the object's height, from its top, down to which the approach
            shaping leads the fingertips (0.5: the equator of round objects); lower is not charged.

    Design-check facts (used only by the design-only reward terms: geometric feasibility and the
    friction constraint; :data:`DESIGN_CHECKS`):

    Attributes:
        clearance: free space left on each side of the object by the open fingers [m]; the
            stroke must be at least ``width + 2 clearance``. 5 mm covers the pose noise of the
            object and the approach tolerance.
        safety_distance: distance to keep between the palm and the object's top [m], in the
            geometric-feasibility check of the finger length (5 mm; the graph states 10 mm).
        grasp_fraction: fraction of the object's height, from its top, that the pads must cover;
            0.5 reaches the equator of round objects (egg, gear rim).
        accel: the design vertical acceleration a of the load [m/s^2].
        safety: the safety factor s (> 1) of the grip-force constraint.
    """

    contact_stable_steps: int = 5
    align_tolerance: float = 0.005
    yaw_tolerance: float = 0.05
    lift_tolerance: float = 0.01
    place_tolerance: float = 0.025
    rest_tolerance: float = 0.01
    place_speed: float = 0.05
    grasp_depth: float = 0.5
    clearance: float = 0.005
    safety_distance: float = 0.005
    grasp_fraction: float = 0.5
    accel: float = 3.0
    safety: float = 2.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not math.isfinite(value):
                raise ValueError(f"task.thresholds.{f.name}={value!r} is not allowed: it must be finite")
        if self.contact_stable_steps < 1:
            raise ValueError(f"task.thresholds.contact_stable_steps={self.contact_stable_steps!r} must be >= 1")
        for name in ("lift_tolerance", "place_tolerance", "rest_tolerance", "place_speed", "align_tolerance",
                     "yaw_tolerance", "safety"):
            if not getattr(self, name) > 0:
                raise ValueError(f"task.thresholds.{name}={getattr(self, name)!r} must be positive")
        for name in ("clearance", "safety_distance", "accel"):
            if getattr(self, name) < 0:
                raise ValueError(f"task.thresholds.{name}={getattr(self, name)!r} must be >= 0")
        for name in ("grasp_fraction", "grasp_depth"):
            if not 0.0 < getattr(self, name) <= 1.0:
                raise ValueError(f"task.thresholds.{name}={getattr(self, name)!r} must be in (0, 1]")


#: The :class:`TaskThresholds` fields that only the design-only reward terms read; a graph's
#: reward profile may set these for the training reward without changing the task's events.
DESIGN_CHECKS: tuple[str, ...] = ("clearance", "safety_distance", "grasp_fraction", "accel", "safety")


@dataclass
class EpisodeState:
    """Everything the task tracks during one episode (reset to this default on every reset)."""

    steps: int = 0
    contact_steps: int = 0  #: consecutive steps with both fingers on the object
    no_contact_steps: int = 0  #: consecutive steps with no finger on the object
    stable: bool = False  #: the grasp is stable now (re-armed when lost before the lift)
    stable_paid: bool = False  #: the stable-grasp bonus was paid this episode
    steps_to_grasp: int = 0  #: the step at which the grasp first became stable (0: never)
    aligned: bool = False
    lifted: bool = False
    moved: bool = False
    placed: bool = False
    success: bool = False
    damaged: bool = False
    touched_down: bool = False
    d0: float = 0.1  #: horizontal object-target distance at reset [m]
    ref: tuple[tuple[float, float, float], tuple[float, float, float, float]] | None = None
    slip: float = 0.0
    rotation: float = 0.0
    impact: float = 0.0
    down_speed: float = 0.0
    tilt: float = 0.0
    peak_force: float = 0.0  #: largest total contact force of the gripper on the object [N]
    peak_pressure: float = 0.0
    deflection_sum: float = 0.0  #: sum of the tip deflection over the grasped steps [m]
    deflection_steps: int = 0
    checks: dict[str, bool] = field(
        default_factory=lambda: dict.fromkeys(("slip_ok", "rotation_ok", "impact_ok", "tilt_ok", "damage_ok"), False)
    )

    @property
    def tip_deflection(self) -> float:
        """Mean tip deflection while the grasp was stable [m] (0 if never)."""
        return self.deflection_sum / self.deflection_steps if self.deflection_steps else 0.0

    @property
    def phase(self) -> str:
        """The furthest stage the episode has reached."""
        for reached, name in (
            (self.damaged, "damaged"), (self.placed, "placed"), (self.moved, "carried"),
            (self.lifted, "lifted"), (self.stable, "grasped"),
        ):
            if reached:
                return name
        return "approach"


@dataclass(frozen=True)
class Events:
    """What happened at one control step (``*_now``: first happened at this step)."""

    aligned_now: bool
    stable_now: bool
    lifted_now: bool
    moved_now: bool
    success_now: bool
    damaged_now: bool
    dropped: bool
    approach: float | None  #: distance to the grasp region (+ weighted yaw error), or None once grasped
    contact_steps: int
    lift_progress: float
    move_progress: float


class GraspTask:
    """The scene (table, object) and the episode logic of grasp, lift, carry and place.

    Args:
        sim: the simulation to build the scene in.
        spec: the object.
        thresholds: the event thresholds (and design-check facts, not used here).
        success: the clean-handling criteria.
        area: initial placement area, offsets (xmin, xmax, ymin, ymax) from :data:`NOMINAL_XY` [m].
        lift_height, move_distance: the lift and the carry along +x [m].
        yaw_range: the object's initial yaw is uniform in [-yaw_range, yaw_range] [rad].
        approach_yaw_weight: metres of approach distance per radian of jaw yaw error.
    """

    def __init__(
        self,
        sim: Sim,
        spec: ObjectSpec,
        thresholds: TaskThresholds,
        success: SuccessConfig,
        area: tuple[float, float, float, float],
        lift_height: float,
        move_distance: float,
        yaw_range: float,
        approach_yaw_weight: float,
    ) -> None:
        if area[0] > area[1] or area[2] > area[3]:
            raise ValueError(f"area={area!r} must be (xmin, xmax, ymin, ymax) with min <= max")
        self.sim = sim
        self.spec = spec
        self.thresholds = thresholds
        self.success = success
        self.area = area
        self.lift_height = float(lift_height)
        self.move_distance = float(move_distance)
        self.yaw_range = float(yaw_range)
        self.approach_yaw_weight = float(approach_yaw_weight)
        from kgad.sim.bodies import SceneObject, add_table

        self.table = add_table(sim)
        self.object = SceneObject(sim, spec)
        #: (period, phase) of the aligned relative yaws, see kgad.sim.objects.jaw_alignment
        self.alignment = jaw_alignment(spec)
        self.centre = (NOMINAL_XY[0] + 0.5 * (area[0] + area[1]), NOMINAL_XY[1] + 0.5 * (area[2] + area[3]))
        self.top = TABLE_TOP + spec.height
        #: the place target: ``move_distance`` in front (+x) of the area centre, on the table
        self.place_target = np.array([self.centre[0] + self.move_distance, self.centre[1], self.object.rest_z])
        #: the fingertip height the approach shaping leads down to: grasp_depth of the height below the top
        self.grasp_tip_z = self.top - thresholds.grasp_depth * spec.height
        self.state = EpisodeState()

    def reset(self, rng: np.random.Generator) -> None:
        """Place the object at a random pose in the area; a fresh episode state."""
        x = NOMINAL_XY[0] + rng.uniform(self.area[0], self.area[1])
        y = NOMINAL_XY[1] + rng.uniform(self.area[2], self.area[3])
        yaw = rng.uniform(-self.yaw_range, self.yaw_range)
        self.object.spawn(x, y, yaw)
        d0 = max(math.hypot(x - self.place_target[0], y - self.place_target[1]), 1e-6)
        self.state = EpisodeState(d0=d0)

    def approach_distance(self, tip: tuple[float, float, float], obj: tuple[float, float, float], yaw_err: float) -> float:
        """Distance of the fingertips' centre ``tip`` to the grasp region: horizontally over the
        object's centre, and vertically down to :attr:`grasp_tip_z` (lower is not charged: the table
        and the object stop the fingers), plus ``approach_yaw_weight * |yaw error|`` [m]."""
        dx, dy = tip[0] - obj[0], tip[1] - obj[1]
        dz = max(tip[2] - (self.grasp_tip_z + obj[2] - self.object.rest_z), 0.0)
        return math.sqrt(dx * dx + dy * dy + dz * dz) + self.approach_yaw_weight * yaw_err

    def update(
        self,
        obs: np.ndarray,
        tcp_pose: Pose,
        obj_pose: Pose,
        forces: tuple[float, float, float],
        tip: tuple[float, float, float],
        tip_deflection: float,
        closing: bool,
    ) -> Events:
        """Advance the episode by one control step.

        Args:
            obs: the observation after the step (see :mod:`kgad.envs.grasp`).
            tcp_pose, obj_pose: world (position, quaternion) of the TCP and the object.
            forces: normal forces of the left finger, the right finger and the palm on the object [N].
            tip: world position of the fingertips' centre [m].
            tip_deflection: the fingers' beam deflection now [m].
            closing: the grip command of this step.
        """
        st = self.state
        st.steps += 1
        left, right = obs[13] > 0.5, obs[14] > 0.5
        both = bool(left and right)
        ox, oy, oz = float(obs[7]), float(obs[8]), float(obs[9])
        height = oz - self.object.rest_z
        st.contact_steps = st.contact_steps + 1 if both else 0
        st.no_contact_steps = 0 if (left or right) else st.no_contact_steps + 1
        fl, fr, palm = forces
        st.peak_force = max(st.peak_force, fl + fr + palm)  # every contact force of the gripper on the object

        yaw_err = abs(yaw_error(float(obs[12]), *self.alignment))
        aligned_now = self._align(float(obs[0]) - ox, float(obs[1]) - oy, yaw_err)
        stable_now, grasped = self._grasp(both, tcp_pose, obj_pose, tip_deflection)
        dist_xy = math.hypot(ox - self.place_target[0], oy - self.place_target[1])
        lifted_now, moved_now, move_progress = self._carry(both, height, dist_xy)
        self._handling(tcp_pose, obj_pose, moved_now)
        damaged_now = self._damage(fl, fr, palm)
        success_now = self._place(bool(left or right), closing, dist_xy, height, obj_pose)
        fell = oz < TABLE_TOP - 0.05 or not on_table(ox, oy)
        dropped = fell or (st.lifted and not st.moved and st.no_contact_steps >= DROP_STEPS)
        approach = None if grasped or st.lifted else self.approach_distance(tip, (ox, oy, oz), yaw_err)
        return Events(
            aligned_now=aligned_now,
            stable_now=stable_now,
            lifted_now=lifted_now,
            moved_now=moved_now,
            success_now=success_now,
            damaged_now=damaged_now,
            dropped=dropped,
            approach=approach,
            contact_steps=st.contact_steps,
            lift_progress=min(max(height / self.lift_height, 0.0), 1.0) if both else 0.0,
            move_progress=move_progress,
        )

    def _align(self, dx: float, dy: float, yaw_err: float) -> bool:
        """The TCP over the object with the jaws aligned (once, before the grasp); True when first now."""
        st, th = self.state, self.thresholds
        if not st.aligned and not st.stable and math.hypot(dx, dy) <= th.align_tolerance and yaw_err <= th.yaw_tolerance:
            st.aligned = True
            return True
        return False

    def _grasp(self, both: bool, tcp_pose: Pose, obj_pose: Pose, tip_deflection: float) -> tuple[bool, bool]:
        """The stable grasp (a grasp lost before the lift re-arms it) and the fingers' deflection while
        grasped: (stable first now, grasped now)."""
        st, th = self.state, self.thresholds
        stable_now = False
        if st.stable and not both and not st.lifted:
            st.stable, st.ref = False, None
        if not st.stable and st.contact_steps >= th.contact_stable_steps:
            st.stable = True
            st.ref = frames.relative_pose(*tcp_pose, *obj_pose)
            if not st.stable_paid:
                st.stable_paid = stable_now = True
                st.steps_to_grasp = st.steps
        grasped = st.contact_steps >= th.contact_stable_steps
        if grasped:
            st.deflection_sum += tip_deflection
            st.deflection_steps += 1
        return stable_now, grasped

    def _carry(self, both: bool, height: float, dist_xy: float) -> tuple[bool, bool, float]:
        """Lifted to ``lift_height`` and moved over the place target while held: (lifted first now,
        moved first now, the move's progress in [0, 1])."""
        st, th = self.state, self.thresholds
        lifted_now = False
        if not st.lifted and both and height >= self.lift_height - th.lift_tolerance:
            st.lifted = lifted_now = True
        move_progress = 0.0
        if st.lifted and both:
            move_progress = min(max(1.0 - dist_xy / st.d0, 0.0), 1.0)
        moved_now = False
        if st.lifted and not st.moved and both and dist_xy <= th.place_tolerance and height >= 0.5 * self.lift_height:
            st.moved = moved_now = True
        return lifted_now, moved_now, move_progress

    def _handling(self, tcp_pose: Pose, obj_pose: Pose, moved_now: bool) -> None:
        """Slip and rotation in the grip (from the stable grasp to the end of the carry) and the
        impact at touch-down after the carry."""
        st = self.state
        if st.ref is not None and (not st.moved or moved_now):
            p_rel, q_rel = frames.relative_pose(*tcp_pose, *obj_pose)
            p0, q0 = st.ref
            st.slip = max(st.slip, math.dist(p_rel, p0))
            st.rotation = max(st.rotation, frames.angle(frames.mul(frames.conj(q0), q_rel)))
        if st.moved and not st.touched_down:
            down = -float(self.object.velocity()[2])
            if self.object.touches(self.table):
                st.touched_down = True
                st.impact = max(st.down_speed, down, 0.0)
            st.down_speed = down

    def _place(self, touching: bool, closing: bool, dist_xy: float, height: float, obj_pose: Pose) -> bool:
        """Placed: released at rest on the target after the carry; then the success checks. True
        when the grasp first succeeds now."""
        st, th = self.state, self.thresholds
        if (
            st.moved
            and not st.placed
            and not touching
            and not closing
            and dist_xy <= th.place_tolerance
            and abs(height) <= th.rest_tolerance
            and self.object.speed() <= th.place_speed
        ):
            st.placed = True
            st.tilt = frames.tilt(obj_pose[1])
            st.checks = self.success.check(
                slip=st.slip, rotation=st.rotation, impact=st.impact, tilt=st.tilt, damage=st.damaged
            )
            st.success = all(st.checks.values())
            return st.success
        return False

    def _damage(self, fl: float, fr: float, palm: float) -> bool:
        """Damage from the measured contact forces: the clamping force of both jaws (or the palm's
        push) above the object's damage force, or the Hertz peak pressure of the stronger jaw above
        its damage pressure. True when the object is first damaged now."""
        st, spec = self.state, self.spec
        contact = spec.contact
        if contact is not None and fl + fr > 0.0:
            st.peak_pressure = max(st.peak_pressure, hertz_peak_pressure(max(fl, fr), contact.radius, contact.e_star))
        if st.damaged:
            return False
        limit = spec.damage_force
        broken = limit is not None and max(fl + fr, palm) > limit
        if contact is not None and contact.damage_pressure is not None and st.peak_pressure > contact.damage_pressure:
            broken = True
        st.damaged = broken
        return broken

    @property
    def terminated(self) -> bool:
        st = self.state
        return bool(st.placed or st.damaged)
