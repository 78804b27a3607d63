"""The base controller: a scripted grasp that follows the knowledge graph's grasp strategy.

A scripted (non-learned) grasp for :class:`~kgad.envs.grasp.GraspEnv`, following the graph's
:class:`~kgad.design.GraspStrategy` (from :func:`kgad.kg.grasp_strategy`).

It maps the observation to an action with a small phase machine (:data:`kgad.design.GRASP_PHASES`):
align above the object (position and wrist yaw, e.g. a gear tooth facing each pad), descend to the
grasp height, close, wait until both fingers touch plus a few squeeze steps, lift, and (a pick and
place strategy) carry to the place target, lower, release and retreat. It uses only the
observation, the strategy's settings, constants of the environment (step sizes, lift height,
place target, the object's jaw alignment) and the geometry of the object and the fingers, so it
shows what the physics of a design allows independent of learning; it works with both arm modes.
It is the scripted probe (:mod:`kgad.tools.probe`) and the base controller that a policy corrects under
the ``action_prior`` mechanism (:mod:`kgad.envs.residual`).

The grasp height is the strategy's (:func:`grasp_tip_height`), as an engineer would pick it: the
fingertips as deep as the table allows, unless the finger is too short -- then as deep as the
palm, kept clear of the object's top, lets them reach. The descent also stops where the fingers
or the palm meet resistance (the TCP no longer follows its target), so a finger too short for the
object ends up grasping it shallower, which the physics then judges.
"""

from __future__ import annotations

import math

import numpy as np

from kgad.facts import GRASP_PHASES, GraspStrategy
from kgad.sim.frames import Vec
from kgad.sim.objects import yaw_error
from kgad.sim.scene import TABLE_TOP


def grasp_tip_height(object_height: float, finger_length: float, strategy: GraspStrategy) -> float:
    """The fingertip height the strategy aims for: ``min_tip_height`` above the table, or, for a
    finger too short to get there, as low as the palm kept ``palm_clearance`` above the object's
    top allows [m, world z]."""
    top = TABLE_TOP + object_height
    return max(TABLE_TOP + strategy.min_tip_height, top + strategy.palm_clearance - finger_length)


ALIGN, DESCEND, CLOSE, LIFT, CARRY, LOWER, RELEASE, RETREAT = range(len(GRASP_PHASES))
#: Distance above the place height where the lowering slows to the touchdown speed [m].
TOUCHDOWN_ZONE = 0.02


class ScriptedGrasp:
    """Callable policy ``obs -> action``; call :meth:`reset` at the start of each episode.

    Args:
        strategy: the grasp strategy (phases and settings).
        grasp_offset: TCP height at the grasp relative to the object's centre [m].
        hover: height above the grasp height while aligning [m].
        max_delta: the environment's TCP step per unit action [m].
        max_yaw_delta: the environment's wrist yaw step per unit action [rad].
        lift_height: how far to lift [m].
        place_target: (x, y) to carry to, or None to lift and hold.
        yaw_period, yaw_phase: the aligned relative yaws (``obs[12]``), see
            :func:`kgad.sim.objects.jaw_alignment`; period 0 leaves the wrist yaw alone.
    """

    def __init__(
        self,
        strategy: GraspStrategy,
        grasp_offset: float,
        hover: float,
        max_delta: float,
        max_yaw_delta: float,
        lift_height: float,
        place_target: tuple[float, float] | None,
        yaw_period: float = 0.0,
        yaw_phase: float = 0.0,
    ) -> None:
        self.strategy = strategy
        self.grasp_offset = grasp_offset
        self.hover = hover
        self.max_delta = max_delta
        self.max_yaw_delta = max_yaw_delta
        self.lift_height = lift_height
        self.place_target = None if place_target is None else (float(place_target[0]), float(place_target[1]))
        self.yaw_period = yaw_period
        self.yaw_phase = yaw_phase
        self.reset()

    @classmethod
    def for_env(cls, env, strategy: GraspStrategy, place: bool | None = None) -> ScriptedGrasp:
        """The strategy applied to ``env`` (a GraspEnv or a wrapper of one): its constants, its
        object's jaw alignment and the grasp height of :func:`grasp_tip_height` for its object
        and finger length. ``place``: carry and place (default: whether the strategy does)."""
        e = env.unwrapped
        place = strategy.place if place is None else place
        target = (float(e.place_target[0]), float(e.place_target[1])) if place else None
        period, phase = e.alignment
        tip = grasp_tip_height(e.object_spec.height, e.design.length, strategy)
        offset = tip + e.tcp_above_tip - e.object.rest_z
        hover = float(e.pregrasp[2]) - e.object.rest_z - offset
        return cls(strategy, offset, hover, e.max_delta, e.max_yaw_delta, e.lift_height, target, period, phase)

    def reset(self) -> None:
        self.phase = ALIGN
        self._count = 0
        self._goal: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self._lift_z = 0.0
        self._ramp = 0

    @property
    def phase_name(self) -> str:
        return GRASP_PHASES[self.phase]

    def _toward(self, tcp: Vec, goal: Vec, grip: float, limit: float = 1.0) -> tuple[np.ndarray, float]:
        """The action that moves the TCP toward ``goal`` (the strategy's gain, clipped to ``limit``)
        with the grip command ``grip``, and the distance to it [m]. Plain floats: it runs per step."""
        ex, ey, ez = goal[0] - tcp[0], goal[1] - tcp[1], goal[2] - tcp[2]
        gain, step = self.strategy.gain, self.max_delta
        a = np.zeros(5, dtype=np.float32)
        a[0] = min(max(gain * ex / step, -limit), limit)
        a[1] = min(max(gain * ey / step, -limit), limit)
        a[2] = min(max(gain * ez / step, -limit), limit)
        a[4] = grip
        return a, math.sqrt(ex * ex + ey * ey + ez * ez)

    def _slow(self) -> float:
        """Speed limit of the lift / lower phases: ramped up over ``lift_ramp`` steps."""
        self._ramp += 1
        return self.strategy.lift_speed * min(1.0, self._ramp / self.strategy.lift_ramp)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        st = self.strategy
        o = np.asarray(obs, dtype=np.float64).tolist()
        tcp: Vec = (o[0], o[1], o[2])
        obj: Vec = (o[7], o[8], o[9])
        both = o[13] > 0.5 and o[14] > 0.5
        grasp: Vec = (obj[0], obj[1], obj[2] + self.grasp_offset)
        if self.phase == ALIGN:
            a, err = self._toward(tcp, (grasp[0], grasp[1], grasp[2] + self.hover), -1.0)
            yaw_err = yaw_error(o[12], self.yaw_period, self.yaw_phase)
            a[3] = min(max(st.gain * yaw_err / self.max_yaw_delta, -1.0), 1.0)
            if math.hypot(grasp[0] - tcp[0], grasp[1] - tcp[1]) < st.tolerance and abs(yaw_err) < st.yaw_tolerance:
                self.phase, self._count = DESCEND, 0
            return a
        if self.phase == DESCEND:
            a, err = self._toward(tcp, grasp, -1.0)
            # stalled: the palm rests on the object's top (or the tips on the table)
            self._count = self._count + 1 if abs(o[5]) < 0.005 else 0
            if err < st.tolerance or self._count >= 3:
                self.phase, self._count = CLOSE, 0
                self._goal = (grasp[0], grasp[1], min(grasp[2], tcp[2])) if err < st.tolerance else tcp
            return a
        if self.phase == CLOSE:
            a, _ = self._toward(tcp, self._goal, 1.0)
            self._count = self._count + 1 if both else 0
            if self._count >= st.squeeze_steps:
                self.phase, self._ramp = LIFT, 0
                self._goal = (self._goal[0], self._goal[1], self._goal[2] + (self.lift_height + 0.01))
            return a
        if self.phase == LIFT:
            a, err = self._toward(tcp, self._goal, 1.0, self._slow())
            if err < st.tolerance and self.place_target is not None:
                self.phase, self._ramp = CARRY, 0
                # the place target, offset by where the TCP holds the object
                self._goal = (self.place_target[0] + (tcp[0] - obj[0]), self.place_target[1] + (tcp[1] - obj[1]),
                              self._goal[2])
            return a
        if self.phase == CARRY:
            a, err = self._toward(tcp, self._goal, 1.0, self._slow())
            if err < st.tolerance:
                self.phase, self._ramp = LOWER, 0
                self._goal = (self._goal[0], self._goal[1], self._goal[2] - (self.lift_height + 0.01))
            return a
        if self.phase == LOWER:
            limit = self._slow()
            if tcp[2] - self._goal[2] < TOUCHDOWN_ZONE:
                limit = min(limit, st.touchdown_speed)
            a, err = self._toward(tcp, self._goal, 1.0, limit)
            if err < st.tolerance:
                self.phase, self._count = RELEASE, 0
            return a
        if self.phase == RELEASE:
            a, _ = self._toward(tcp, self._goal, -1.0)
            self._count += 1
            if self._count >= st.release_steps:
                self.phase = RETREAT
                self._goal = (self._goal[0], self._goal[1], self._goal[2] + st.retreat_height)
            return a
        a, _ = self._toward(tcp, self._goal, -1.0)
        return a
