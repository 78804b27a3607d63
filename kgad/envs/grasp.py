"""``kgad/Grasp-v0``: grasp, lift 0.10 m, carry 0.10 m along +x and place, in PyBullet.

The design's two-finger translational gripper points down, carried either by a KUKA LBR iiwa
(``arm="kuka"``, fixed base at the origin, forward = +x) or floating (``arm="floating"``: the
gripper alone, driven by a world constraint; same contacts, no arm dynamics, faster). At wrist
yaw 0 the jaws close along world y. The object (from the :class:`~kgad.design.ObjectSpec`, any
of the shapes of :mod:`kgad.sim.objects`) rests on a table whose top is at
:data:`kgad.sim.scene.TABLE_TOP`, at a random position inside ``area`` around the nominal
position ``(0.55, 0.0)`` and a random yaw in ``[-yaw_range, yaw_range]``. At reset the robot is
put (by state resets, no simulation) in the pre-grasp pose: TCP above the centre of the area
with the fingertips :data:`PREGRASP_MARGIN` above the object's top, wrist yaw 0, fingers open;
the env checks that no part of the gripper touches the object then (else it raises).

Nothing here depends on the design except the gripper itself: where the TCP goes (the grasp
height included) is the policy's choice. The palm collides with the object's top and the
fingertips with the table; each finger is compliant (:mod:`kgad.sim.robots`) and closes at the
gripper's closing speed.

The env is composed the panda-gym way: the robot (:func:`kgad.sim.robots.make_robot`, the
gripper on the KUKA or floating), the task (:class:`kgad.envs.task.GraspTask`: scene, episode
state, events, success, damage) and the reward (:mod:`kgad.envs.reward`).

Control at 20 Hz: one ``step`` = one robot command (one differential-IK step for the KUKA) + 12 physics
steps of 1/240 s, the command interpolated linearly over the 12 substeps.

Action, ``Box(-1, 1, (5,), float32)``:
    0-2  dx, dy, dz of the TCP target, times ``max_delta`` (0.01 m per step); the target is clipped
         to a workspace box.
    3    dyaw of the wrist (jaw axis about world z), times ``max_yaw_delta`` (0.1 rad per step);
         the target yaw is clipped to [-pi/2, pi/2].
    4    grip: > 0 closes (velocity control, each finger's motor limited to ``design.force / 2``,
         the fingers coupled), <= 0 opens.

Observation, ``Box(float32, (15,))``:
    0-2   TCP position, world [m]
    3-5   TCP linear velocity, world [m/s]
    6     finger opening: distance between the two pads' inner faces [m], 0 .. stroke
    7-9   object position (centre), world [m]
    10-11 object roll, pitch, world [rad]
    12    object yaw relative to the wrist (jaw) yaw, wrapped to [-pi, pi) [rad]: what the agent
          needs to align the jaws (e.g. with the gear's teeth, see
          :func:`kgad.sim.objects.jaw_alignment`); equals the object's world yaw at reset
    13    left finger touches the object (0/1)
    14    right finger touches the object (0/1)

Task target: the place target is the fixed point ``move_distance`` in front (+x) of the area
centre, on the table; it is the same in every episode so a memoryless policy can learn it from the
absolute positions it observes.

Episode events (thresholds: :class:`kgad.envs.task.TaskThresholds`), in order: *aligned* (TCP
over the object, jaws aligned), *grasped* (both fingers on the object for
``contact_stable_steps``), *lifted* (held at ``lift_height`` within ``lift_tolerance``), *moved*
(held within ``place_tolerance`` of the target at height:
the end of the carry), *placed* (resting on the table within ``place_tolerance`` of the target,
both fingers off it, the grip command open, slower than ``place_speed``). The episode
terminates when placed, when the object is damaged, when it falls off the table, or when it is
dropped after the lift (no finger contact for 3 steps before the end of the carry); it truncates
after ``max_episode_steps``. ``info["success"]`` is placed *and* the
:class:`~kgad.envs.success.SuccessConfig` criteria (slip, rotation, impact, tilt, no damage).

``info`` (every value a plain float, int or bool, plus ``phase`` and ``reward_terms``): success,
lifted, moved, placed, grasped, aligned, dropped, damage (alias damaged), feasible,
contact_at_reset (always False: a reset with contact raises), object_height, grip_force (total
normal force of both jaws now), peak_force (episode maximum of the total contact force of the
gripper, palm included, on the object), peak_pressure (Hertz peak pressure of the stronger jaw,
episode maximum; 0 without a contact model), tip_deflection (the fingers' mean beam deflection
while grasped [m]; 0 before), steps_to_grasp (the step at which the grasp first became stable;
0: not yet), slip, rotation, impact, tilt, slip_ok, rotation_ok, impact_ok, tilt_ok, damage_ok,
phase (approach, grasped, lifted, carried, placed or damaged) and reward_terms (every term of
:data:`kgad.envs.reward.TERM_NAMES`; the reward is their sum).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from kgad.design import Bound, Design
from kgad.envs.reward import (
    RewardConfig,
    constraint_penalty,
    design_cost,
    feasibility_term,
    geometric_feasibility,
    shaping_potential,
    step_terms,
    zero_terms,
)
from kgad.envs.success import SuccessConfig
from kgad.envs.task import (
    AREA,
    LIFT_HEIGHT,
    MAX_EPISODE_STEPS,
    MOVE_DISTANCE,
    Events,
    GraspTask,
    TaskThresholds,
)
from kgad.facts import GripperFacts, ObjectSpec
from kgad.sim import frames
from kgad.sim.client import TIMESTEP, Sim, has_display
from kgad.sim.objects import wrap_angle
from kgad.sim.robots import make_robot
from kgad.sim.scene import TABLE_TOP

#: Fingertips above the object's top in the pre-grasp pose [m].
PREGRASP_MARGIN = 0.03
#: Largest TCP target displacement per control step [m].
MAX_DELTA = 0.01
#: Largest wrist yaw change per control step [rad].
MAX_YAW_DELTA = 0.1
#: Wrist yaw limit [rad].
YAW_LIMIT = 0.5 * math.pi
#: Physics steps per control step (20 Hz at 1/240 s).
SUBSTEPS = 12

#: The observation's components, in order (the paper's 15-D): the TCP's position and velocity, the
#: fingers' opening, the object's position, roll and pitch, its yaw relative to the jaws, contacts.
OBSERVATION = ("tcp_x", "tcp_y", "tcp_z", "tcp_vx", "tcp_vy", "tcp_vz", "finger_opening", "object_x", "object_y",
               "object_z", "object_roll", "object_pitch", "object_yaw_to_jaws", "contact_left", "contact_right")
OBS_DIM = len(OBSERVATION)
ACTION_DIM = 5


class GraspEnv(gym.Env):
    """Grasp-lift-move-place with a parameterised two-finger gripper. See the module docstring.

    Args:
        task: the task's name (for messages and tags).
        design: the gripper design.
        object_spec: the object.
        facts: the gripper's hardware facts (compliance, closing speed, deflection tolerance).
        cost_ranges: the reference range of each design parameter that the design cost
            normalises by (:func:`kgad.envs.reward.design_cost`); a parameter without one is not
            charged (the tip-deflection term always is).
        reward: the reward's weights.
        thresholds: the task's event thresholds and design-check facts.
        success: the clean-handling criteria.
        area, lift_height, move_distance, yaw_range: the task geometry (:class:`GraspTask`).
        max_episode_steps: control steps before truncation.
        render_mode: None, "rgb_array" or "human" (the PyBullet GUI: only where a display is).
        arm: "kuka" or "floating".
    """

    #: the render modes this machine can open: "human" needs a display (gymnasium's check_env
    #: makes every declared mode, so a headless machine must not declare it)
    metadata = {"render_modes": ["rgb_array", *(["human"] if has_display() else [])], "render_fps": 20}

    def __init__(
        self,
        task: str = "cube",
        *,
        design: Design,
        object_spec: ObjectSpec,
        facts: GripperFacts,
        cost_ranges: Mapping[str, Bound] | None = None,
        reward: RewardConfig | None = None,
        thresholds: TaskThresholds | None = None,
        success: SuccessConfig | None = None,
        area: tuple[float, float, float, float] = AREA,
        lift_height: float = LIFT_HEIGHT,
        move_distance: float = MOVE_DISTANCE,
        max_episode_steps: int = MAX_EPISODE_STEPS,
        render_mode: str | None = None,
        yaw_range: float = 0.15,
        arm: str = "kuka",
    ) -> None:
        super().__init__()
        if render_mode not in (None, "rgb_array", "human"):  # human without a display: Sim says why
            raise ValueError(f"render_mode={render_mode!r} is not supported; supported: rgb_array, human or None")
        self.task_name = task
        self.design = design
        self.object_spec = object_spec
        self.facts = facts
        self.cost_ranges: dict[str, Bound] = dict(cost_ranges or {})
        self.reward_config = reward or RewardConfig()
        self.thresholds = thresholds or TaskThresholds()
        self.max_episode_steps = int(max_episode_steps)
        self.render_mode = render_mode
        self.arm = arm
        self.max_delta = MAX_DELTA
        self.max_yaw_delta = MAX_YAW_DELTA
        self.control_period = SUBSTEPS * TIMESTEP  #: seconds per control step (1/20 s)

        # -- world: the robot and the task ----------------------------------------------------
        self.sim = Sim(substeps=SUBSTEPS, gui=render_mode == "human")
        self.robot = make_robot(self.sim, design, facts, arm)
        self.task = GraspTask(
            self.sim,
            object_spec,
            self.thresholds,
            success or SuccessConfig(),
            tuple(float(v) for v in area),  # type: ignore[arg-type]
            lift_height,
            move_distance,
            yaw_range,
            self.reward_config.approach_yaw_weight,
        )
        self.object = self.task.object
        self.lift_height = self.task.lift_height
        self.place_target = self.task.place_target
        self.alignment = self.task.alignment

        # -- geometry: the pre-grasp pose follows from the design and the object --------------
        self.tcp_above_tip = self.robot.geometry["tcp_above_tip"]
        cx, cy = self.task.centre
        self.pregrasp = np.array([cx, cy, self.task.top + PREGRASP_MARGIN + self.tcp_above_tip])
        z_min = TABLE_TOP + self.tcp_above_tip + 0.003
        self._ws_low = np.array([cx - 0.15, cy - 0.15, z_min])
        self._ws_high = np.array([cx + self.task.move_distance + 0.15, cy + 0.15, TABLE_TOP + 0.45])
        self.robot.reset_pose(self.pregrasp.tolist(), 0.0)

        # -- spaces ---------------------------------------------------------------------------
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(ACTION_DIM,), dtype=np.float32)
        pi = np.float32(math.pi)
        low = np.array([-2, -2, -2, -5, -5, -5, 0, -2, -2, -2, -pi, -pi, -pi, 0, 0], dtype=np.float32)
        high = np.array([2, 2, 2, 5, 5, 5, design.stroke, 2, 2, 2, pi, pi, pi, 1, 1], dtype=np.float32)
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float32)
        self._obs_low, self._obs_high = low, high

        # -- the design-only reward terms, paid on the first step of each episode -------------
        cfg, th = self.reward_config, self.thresholds
        self.feasible = geometric_feasibility(design, object_spec, th)[0]
        self.episode_terms = (
            feasibility_term(self.feasible, cfg),
            design_cost(design, facts, self.cost_ranges, cfg),
            constraint_penalty(design, object_spec, th, cfg),
        )
        self._target = self.pregrasp.copy()
        self._yaw_target = 0.0
        self._closing = False
        self._potential = (0.0, 0.0, 0.0)
        self._forces = (0.0, 0.0, 0.0)
        self._has_reset = False

    @property
    def physics_time(self) -> float:
        """Cumulative wall time spent in the physics engine's stepSimulation calls [s]; never reset."""
        return self.sim.physics_time

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.robot.reset_pose(self.pregrasp.tolist(), 0.0)
        self.task.reset(self.np_random)
        if self.robot.touches(self.object.uid):
            raise RuntimeError(
                f"the gripper touches the {self.task_name} object right after reset (seed={seed}, "
                f"design={self.design}): the pre-grasp pose must leave it free"
            )
        self._target = self.pregrasp.copy()
        self._yaw_target = 0.0
        self._closing = False
        self._potential = (0.0, 0.0, 0.0)
        self._has_reset = True
        obs = self._observe()
        return obs, self.info(zero_terms(), obs, False)

    def step(self, action):
        obs, terms, terminated, truncated, dropped = self.advance(action)
        return obs, float(sum(terms.values())), terminated, truncated, self.info(terms, obs, dropped)

    def advance(self, action) -> tuple[np.ndarray, dict[str, float], bool, bool, bool]:
        """:meth:`step` without its ``info``: (observation, reward terms, terminated, truncated,
        dropped). The grasp-level env runs an attempt's control steps on it and asks for the info
        (:meth:`info`) once, at the attempt's end."""
        if not self._has_reset:
            raise RuntimeError("GraspEnv.step() called before reset()")
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(ACTION_DIM), -1.0, 1.0)
        self._command(a)
        self.sim.step(hook=self.robot.substep)
        obs = self._observe()
        events = self.task.update(
            obs, self._tcp_pose, self._obj_pose, self._forces, self._tip(obs), self.robot.tip_deflection, self._closing
        )
        terms = self._reward(events, a)
        terminated = bool(self.task.terminated or events.dropped)
        truncated = bool(not terminated and self.task.state.steps >= self.max_episode_steps)
        return obs, terms, terminated, truncated, bool(events.dropped)

    # -- the parts of a step -----------------------------------------------------------------------
    def _command(self, a: np.ndarray) -> None:
        """The TCP target moves by the action (clipped to the workspace); the grip closes on a[4] > 0."""
        target = self._target
        target += a[:3] * self.max_delta
        np.clip(target, self._ws_low, self._ws_high, out=target)
        self._yaw_target = min(max(self._yaw_target + float(a[3]) * self.max_yaw_delta, -YAW_LIMIT), YAW_LIMIT)
        self.robot.command(target.tolist(), self._yaw_target)
        self._closing = bool(a[4] > 0.0)
        self.robot.grip(self._closing)

    def _tip(self, obs: np.ndarray) -> tuple[float, float, float]:
        """The fingertips' centre: straight below the TCP (the gripper points down)."""
        return (float(obs[0]), float(obs[1]), float(obs[2]) - self.tcp_above_tip)

    def _reward(self, events: Events, a: np.ndarray) -> dict[str, float]:
        cfg = self.reward_config
        potential = shaping_potential(
            cfg,
            contact_steps=events.contact_steps,
            stable_steps=self.thresholds.contact_stable_steps,
            lift_progress=events.lift_progress,
            move_progress=events.move_progress,
        )
        terms = step_terms(
            cfg,
            approach_distance=events.approach,
            potential=potential,
            previous_potential=self._potential,
            stable_now=events.stable_now,
            lifted_now=events.lifted_now,
            moved_now=events.moved_now,
            success_now=events.success_now,
            action=a,
            damaged_now=events.damaged_now,
            dropped_now=events.dropped,
            aligned_now=events.aligned_now,
            episode_terms=self.episode_terms if self.task.state.steps == 1 else None,
        )
        self._potential = potential
        return terms

    def _observe(self) -> np.ndarray:
        robot = self.robot
        tcp, tcp_q, vel = robot.tcp_pose()
        ql, qr, _, _ = robot.finger_state()
        pos, orn = self.object.pose_quat()
        roll, pitch, yaw = self.object._euler(orn)
        uid = self.object.uid
        cl, cr, fl, fr = robot.contacts(uid)
        self._tcp_pose = (tcp, tcp_q)
        self._obj_pose = (pos, orn)
        self._forces = (fl, fr, robot.palm_force)
        rel_yaw = wrap_angle(yaw - frames.jaw_yaw(tcp_q))
        obs = np.array(
            (*tcp, *vel, ql + qr, *pos, roll, pitch, rel_yaw, float(cl), float(cr)), dtype=np.float32
        )
        np.clip(obs, self._obs_low, self._obs_high, out=obs)
        return obs

    def info(self, terms: dict[str, float], obs: np.ndarray, dropped: bool) -> dict[str, Any]:
        """The step's ``info``: the episode's events so far, after the step that observed ``obs``
        with the reward ``terms`` (``dropped``: the object fell or was let go this step)."""
        st = self.task.state
        fl, fr, _ = self._forces
        return {
            "success": bool(st.success),
            "is_success": bool(st.success),  # gymnasium's and Stable-Baselines3's name for it
            "lifted": bool(st.lifted),
            "moved": bool(st.moved),
            "placed": bool(st.placed),
            "grasped": bool(st.contact_steps >= self.thresholds.contact_stable_steps),
            "aligned": bool(st.aligned),
            "dropped": bool(dropped),
            "damage": bool(st.damaged),
            "damaged": bool(st.damaged),
            "feasible": bool(self.feasible),
            "contact_at_reset": False,
            "object_height": float(obs[9]) - self.object.rest_z,
            "grip_force": float(fl + fr),
            "peak_force": float(st.peak_force),
            "peak_pressure": float(st.peak_pressure),
            "tip_deflection": float(st.tip_deflection),
            "steps_to_grasp": int(st.steps_to_grasp),
            "slip": float(st.slip),
            "rotation": float(st.rotation),
            "impact": float(st.impact),
            "tilt": float(st.tilt),
            **{k: bool(v) for k, v in st.checks.items()},
            "phase": st.phase,
            "reward_terms": terms,
        }

    def render(self):
        if self.render_mode == "rgb_array":
            return self.sim.render()
        return None

    def close(self) -> None:
        sim = getattr(self, "sim", None)
        if sim is not None:
            sim.close()
        super().close()
