"""A scripted (non-learned) grasp policy for :class:`~kgad.envs.grasp.GraspEnv`.

It maps the observation to an action with a small phase machine: align above the object (position
and wrist yaw, e.g. a gear tooth facing each pad), descend to the grasp height, close, wait until
both fingers touch plus a few squeeze steps, lift, and (if asked) carry to the place target,
lower, release and retreat. It uses only the observation and constants of the environment (step
sizes, lift height, place target, the object's jaw alignment) and the geometry of the object and
the fingers, so it shows what the physics of a design allows independent of learning; it works
with both arm modes.

The grasp height is the policy's choice (:func:`grasp_tip_height`), as an engineer would pick
it: the fingertips as deep as the table allows, unless the finger is too short -- then as deep as
the palm, kept clear of the object's top, lets them reach. The descent also stops where the
fingers or the palm meet resistance (the TCP no longer follows its target), so a finger too short
for the object ends up grasping it shallower, which the physics then judges.
"""

from __future__ import annotations

import numpy as np

from kgad.sim.bullet import TABLE_TOP
from kgad.sim.objects import yaw_error

#: Lowest fingertip height above the table the scripted grasp aims for [m].
MIN_TIP_HEIGHT = 0.008
#: Distance the scripted grasp keeps between the palm and the object's top [m].
PALM_CLEARANCE = 0.005


def grasp_tip_height(object_height: float, finger_length: float) -> float:
    """The fingertip height the scripted grasp aims for: as low as :data:`MIN_TIP_HEIGHT` above the
    table, or, for a finger too short to get there, as low as the palm kept :data:`PALM_CLEARANCE`
    above the object's top allows [m, world z]."""
    top = TABLE_TOP + object_height
    return max(TABLE_TOP + MIN_TIP_HEIGHT, top + PALM_CLEARANCE - finger_length)

ALIGN, DESCEND, CLOSE, LIFT, CARRY, LOWER, RELEASE, RETREAT = range(8)
PHASES = ("align", "descend", "close", "lift", "carry", "lower", "release", "retreat")


class ScriptedGrasp:
    """Callable policy ``obs -> action``; call :meth:`reset` at the start of each episode.

    Args:
        grasp_offset: TCP height at the grasp relative to the object's centre [m].
        max_delta: the environment's TCP step per unit action [m].
        lift_height: how far to lift [m].
        place_target: (x, y) to carry to, or None to lift and hold.
        hover: height above the grasp height while aligning [m].
        squeeze_steps: steps to wait with both fingers in contact before lifting.
        gain: proportional gain on the TCP position error (fraction of the error per step).
        tolerance: position tolerance that ends a motion phase [m].
        max_yaw_delta: the environment's wrist yaw step per unit action [rad].
        yaw_period, yaw_phase: the aligned relative yaws (``obs[12]``), see
            :func:`kgad.sim.objects.jaw_alignment`; period 0 leaves the wrist yaw alone.
        yaw_tolerance: yaw error that ends the alignment [rad].
        lift_speed: largest lift / lower speed as a fraction of the full step (1: 0.2 m/s).
        lift_ramp: steps over which the lift, carry and lower speed ramps up from 0 (a gentle
            start: the load stays close to m g, and the object does not swing in the grip).
        touchdown_speed: speed limit (fraction of the full step) of the last 2 cm of the lowering,
            for a gentle placement.
    """

    def __init__(
        self,
        grasp_offset: float,
        max_delta: float = 0.01,
        lift_height: float = 0.10,
        place_target: tuple[float, float] | None = None,
        hover: float = 0.06,
        squeeze_steps: int = 4,
        gain: float = 0.6,
        tolerance: float = 0.003,
        max_yaw_delta: float = 0.1,
        yaw_period: float = 0.0,
        yaw_phase: float = 0.0,
        yaw_tolerance: float = 0.01,
        lift_speed: float = 1.0,
        lift_ramp: int = 8,
        touchdown_speed: float = 0.25,
    ) -> None:
        self.grasp_offset = grasp_offset
        self.max_delta = max_delta
        self.lift_height = lift_height
        self.place_target = None if place_target is None else (float(place_target[0]), float(place_target[1]))
        self.hover = hover
        self.squeeze_steps = squeeze_steps
        self.gain = gain
        self.tolerance = tolerance
        self.max_yaw_delta = max_yaw_delta
        self.yaw_period = yaw_period
        self.yaw_phase = yaw_phase
        self.yaw_tolerance = yaw_tolerance
        self.lift_speed = lift_speed
        self.lift_ramp = max(int(lift_ramp), 1)
        self.touchdown_speed = touchdown_speed
        self.reset()

    @classmethod
    def for_env(cls, env, place: bool = True, **kwargs) -> ScriptedGrasp:
        """A policy with the constants of ``env`` (a GraspEnv or a wrapper of one) and the grasp
        height of :func:`grasp_tip_height` for its object and finger length."""
        e = env.unwrapped
        target = (float(e.place_target[0]), float(e.place_target[1])) if place else None
        period, phase = e.alignment
        kwargs.setdefault("max_yaw_delta", e.max_yaw_delta)
        kwargs.setdefault("yaw_period", period)
        kwargs.setdefault("yaw_phase", phase)
        tip = grasp_tip_height(e.object_spec.height, e.design.length)
        offset = tip + e.tcp_above_tip - e.object.rest_z
        kwargs.setdefault("hover", float(e.pregrasp[2]) - e.object.rest_z - offset)
        return cls(offset, e.max_delta, e.lift_height, target, **kwargs)

    def reset(self) -> None:
        self.phase = ALIGN
        self._count = 0
        self._goal: np.ndarray = np.zeros(3)
        self._lift_z = 0.0
        self._ramp = 0

    @property
    def phase_name(self) -> str:
        return PHASES[self.phase]

    def _toward(
        self, tcp: np.ndarray, goal: np.ndarray, grip: float, limit: float = 1.0
    ) -> tuple[np.ndarray, float]:
        err = goal - tcp
        a = np.zeros(5, dtype=np.float32)
        a[:3] = np.clip(self.gain * err / self.max_delta, -limit, limit)
        a[4] = grip
        return a, float(np.linalg.norm(err))

    def _slow(self) -> float:
        """Speed limit of the lift / lower phases: ramped up over ``lift_ramp`` steps."""
        self._ramp += 1
        return self.lift_speed * min(1.0, self._ramp / self.lift_ramp)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        tcp, obj = obs[0:3], obs[7:10]
        both = obs[13] > 0.5 and obs[14] > 0.5
        grasp = obj + np.array([0.0, 0.0, self.grasp_offset])
        if self.phase == ALIGN:
            a, err = self._toward(tcp, grasp + np.array([0.0, 0.0, self.hover]), -1.0)
            yaw_err = yaw_error(float(obs[12]), self.yaw_period, self.yaw_phase)
            a[3] = np.clip(self.gain * yaw_err / self.max_yaw_delta, -1.0, 1.0)
            if np.hypot(*(grasp[:2] - tcp[:2])) < self.tolerance and abs(yaw_err) < self.yaw_tolerance:
                self.phase, self._count = DESCEND, 0
            return a
        if self.phase == DESCEND:
            a, err = self._toward(tcp, grasp, -1.0)
            # stalled: the palm rests on the object's top (or the tips on the table)
            self._count = self._count + 1 if abs(float(obs[5])) < 0.005 else 0
            if err < self.tolerance or self._count >= 3:
                self.phase, self._count = CLOSE, 0
                self._goal = np.array([grasp[0], grasp[1], min(grasp[2], tcp[2])]) if err < self.tolerance else tcp.copy()
            return a
        if self.phase == CLOSE:
            a, _ = self._toward(tcp, self._goal, 1.0)
            self._count = self._count + 1 if both else 0
            if self._count >= self.squeeze_steps:
                self.phase, self._ramp = LIFT, 0
                self._goal = self._goal + np.array([0.0, 0.0, self.lift_height + 0.01])
            return a
        if self.phase == LIFT:
            a, err = self._toward(tcp, self._goal, 1.0, self._slow())
            if err < self.tolerance and self.place_target is not None:
                self.phase, self._ramp = CARRY, 0
                self._goal = np.array([*self.place_target, self._goal[2]]) + np.array(
                    [tcp[0] - obj[0], tcp[1] - obj[1], 0.0]
                )
            return a
        if self.phase == CARRY:
            a, err = self._toward(tcp, self._goal, 1.0, self._slow())
            if err < self.tolerance:
                self.phase, self._ramp = LOWER, 0
                self._goal = self._goal - np.array([0.0, 0.0, self.lift_height + 0.01])
            return a
        if self.phase == LOWER:
            limit = self._slow()
            if tcp[2] - self._goal[2] < 0.02:
                limit = min(limit, self.touchdown_speed)
            a, err = self._toward(tcp, self._goal, 1.0, limit)
            if err < self.tolerance:
                self.phase, self._count = RELEASE, 0
            return a
        if self.phase == RELEASE:
            a, _ = self._toward(tcp, self._goal, -1.0)
            self._count += 1
            if self._count >= 4:
                self.phase = RETREAT
                self._goal = self._goal + np.array([0.0, 0.0, 0.05])
            return a
        a, _ = self._toward(tcp, self._goal, -1.0)
        return a
