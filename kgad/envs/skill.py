"""The grasp-level env (`GraspSkill`): one step = one whole grasp attempt, the action its planned sequence's free choices.

The paper's formulation (a parameterized-action MDP, as MAPLE's behaviour primitives): from the
pre-grasp pose the arm runs the planned sequence -- align over the observed object, descend,
close, lift, carry, lower, release -- on the control-level :class:`~kgad.envs.grasp.GraspEnv`
(the same robot, task, physics and reward underneath), and the attempt's summed reward is the
step's reward. Every attempt starts from a fresh reset (the object's position and yaw drawn
anew, the yaw over the object's symmetry period), so attempts are independent and an episode is
one attempt (``terminated`` after each step).

The sequence's settings (gains, tolerances, squeeze and release steps) are the gripper's grasp
strategy, the robot's motion controller in both arms of an ablation, as the gripper's hardware
facts are. The action chooses what the strategy leaves free, each in [-1, 1] mapped linearly
over a generic range (:class:`SkillRanges`, ``conf/env/skill.yaml``):

    0  jaw_yaw          the wrist's yaw at the grasp, world frame [rad]
    1  tip_height       the fingertips' height above the table at the grasp [m]
    2  lift_speed       lift, carry and lower speed, a fraction of the full TCP step
    3  touchdown_speed  the speed of the last 2 cm of lowering, a fraction of the full step

With ``prior=True`` (the ``action_prior`` mechanism) the action is a correction to the
strategy's own choice for the observed object (:meth:`GraspSkill.plan`: the jaw yaw from the
object's alignment facts, the grasp height from the strategy's rule, its speeds), so an action of
zero is the scripted probe exactly.

Observation: the control-level env's 15-D observation at the pre-grasp pose. ``info``: the
attempt's last control-level info (success, lifted, damage, slip, peak_force, ...) plus
``steps`` (its control steps), ``reward_terms`` summed over the attempt and ``attempt_end`` (why
it ended, :data:`ATTEMPT_ENDS`: an attempt ends with the task, or once its planned sequence is
over -- the jaws closed without a hold for :attr:`GraspSkill.close_steps`, or the gripper
retreated and the object had :data:`SETTLE_STEPS` to settle -- or at ``env.attempt_steps``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import gymnasium as gym
import numpy as np

from kgad.envs.scripted import CLOSE, RETREAT, ScriptedGrasp, grasp_tip_height
from kgad.facts import GraspStrategy
from kgad.sim.objects import wrap_angle, yaw_error
from kgad.sim.scene import TABLE_TOP

if TYPE_CHECKING:
    from kgad.envs.grasp import GraspEnv

#: The free choices of an attempt, in action order.
CHOICES: tuple[str, ...] = ("jaw_yaw", "tip_height", "lift_speed", "touchdown_speed")
#: Control steps the object gets to come to rest once the gripper retreats: a placed object is
#: detected within 4 (measured), one released off its place never is, so the attempt is over.
SETTLE_STEPS = 10
#: Why an attempt ended (``info["attempt_end"]``): the task's own end (placed, damaged, dropped),
#: the jaws closed without a hold, the sequence done and the object settled, or the step limit.
ATTEMPT_ENDS: tuple[str, ...] = ("task", "closed_without_hold", "retreated", "step_limit")


@dataclass(frozen=True)
class SkillRanges:
    """The generic range [low, high] of each free choice, over which the action's [-1, 1] maps."""

    jaw_yaw: tuple[float, float] = (-0.5 * math.pi, 0.5 * math.pi)  #: the wrist's world yaw [rad] (its limits).
    tip_height: tuple[float, float] = (0.0, 0.06)  #: fingertips above the table [m].
    lift_speed: tuple[float, float] = (0.1, 1.0)  #: fraction of the full TCP step.
    touchdown_speed: tuple[float, float] = (0.05, 1.0)  #: fraction of the full TCP step.

    def __post_init__(self) -> None:
        for name in CHOICES:
            low, high = getattr(self, name)
            if not (math.isfinite(low) and math.isfinite(high) and low < high):
                raise ValueError(f"env.ranges.{name}=[{low}, {high}] is not allowed: it needs low < high, finite")
        for name in ("lift_speed", "touchdown_speed"):
            if getattr(self, name)[0] <= 0.0:
                raise ValueError(f"env.ranges.{name} must stay above 0 (a speed of 0 never ends the phase)")

    def value(self, name: str, a: float) -> float:
        """The choice ``name`` at action component ``a`` (clipped to [-1, 1])."""
        low, high = getattr(self, name)
        return low + 0.5 * (min(max(a, -1.0), 1.0) + 1.0) * (high - low)

    def action(self, name: str, value: float) -> float:
        """The action component that chooses ``value`` (clipped to the range)."""
        low, high = getattr(self, name)
        return min(max(2.0 * (value - low) / (high - low) - 1.0, -1.0), 1.0)


class GraspSkill(gym.Env):
    """One grasp attempt per step on ``make_env()``'s control-level env. See the module docstring.

    Args:
        make_env: a factory of the :class:`~kgad.envs.grasp.GraspEnv` the attempts run on (its
            :meth:`~kgad.envs.grasp.GraspEnv.advance` directly: a wrapper around it is bypassed).
        strategy: the grasp strategy: the sequence's settings, and the prior's choices.
        ranges: the generic ranges of the free choices.
        prior: the action is a correction to the strategy's choice (``action_prior``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}  #: and "human" where the inner env has it

    def __init__(
        self, make_env: Callable[[], gym.Env], strategy: GraspStrategy, ranges: SkillRanges | None = None,
        prior: bool = False,
    ) -> None:
        super().__init__()
        self.env = make_env()
        self.inner = cast("GraspEnv", self.env.unwrapped)
        self.strategy = strategy
        self.ranges = ranges or SkillRanges()
        self.prior = bool(prior)
        self.render_mode = self.inner.render_mode
        self.metadata = {**self.metadata, "render_modes": list(self.inner.metadata["render_modes"])}
        self.inner.task.yaw_range = symmetry_yaw_range(self.inner.alignment[0])
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(len(CHOICES),), dtype=np.float32)
        self.observation_space = self.inner.observation_space
        self._obs: np.ndarray | None = None

    @property
    def task(self) -> Any:
        """The attempts' task (its thresholds and success criteria)."""
        return self.inner.task

    @property
    def physics_time(self) -> float:
        """Cumulative wall time in the physics engine [s] (the control-level env's)."""
        return float(self.inner.physics_time)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        obs, info = self.env.reset(seed=seed, options=options)
        self._obs = obs
        return obs, info

    def plan(self, action: np.ndarray, obs: np.ndarray) -> tuple[ScriptedGrasp, dict[str, float]]:
        """The planned sequence for ``action`` at the pre-grasp observation ``obs``, and its free
        choices (the jaw's world yaw, the fingertips' height above the table, the two speeds).

        Without the prior each component maps over its generic range. With it, each is the
        strategy's choice for the observed object shifted by the component times half its range
        (clipped to the range, or to the strategy's value where that lies outside): the aligned
        yaw of the object's alignment facts nearest the wrist's, the strategy's grasp height
        (:func:`~kgad.envs.scripted.grasp_tip_height`) and its speeds; zero is the strategy itself."""
        e, st, r = self.inner, self.strategy, self.ranges
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(len(CHOICES)), -1.0, 1.0)
        if self.prior:
            prior = self.prior_choices(obs)
            shift = {name: 0.5 * float(a[i]) * (getattr(r, name)[1] - getattr(r, name)[0])
                     for i, name in enumerate(CHOICES)}
            period, phase = e.alignment
            yaw_phase = phase + shift["jaw_yaw"]  # the aligned relative yaws, shifted
            jaw = yaw_error(float(obs[12]), period, yaw_phase)  # the wrist turns from yaw 0 by this much
            lift, touchdown = (_within(prior[name] + shift[name], prior[name], getattr(r, name))
                               for name in ("lift_speed", "touchdown_speed"))
            low, high = r.tip_height
            grasp_z = grasp_tip_height(e.object_spec.height, e.design.length, st)  # world z: the probe's, exactly
            tip_z = _within(grasp_z + shift["tip_height"], grasp_z, (TABLE_TOP + low, TABLE_TOP + high))
        else:
            jaw = r.value("jaw_yaw", float(a[0]))
            # the wrist turns until the relative yaw obs[12] (object yaw - wrist yaw) is object yaw - jaw
            period, yaw_phase = 2.0 * math.pi, wrap_angle(float(obs[12]) - jaw)
            tip_z = TABLE_TOP + r.value("tip_height", float(a[1]))
            lift, touchdown = r.value("lift_speed", float(a[2])), r.value("touchdown_speed", float(a[3]))
        strategy = dataclasses.replace(st, lift_speed=lift, touchdown_speed=touchdown)
        offset = tip_z + e.tcp_above_tip - e.object.rest_z
        hover = float(e.pregrasp[2]) - e.object.rest_z - offset
        target = (float(e.place_target[0]), float(e.place_target[1])) if strategy.place else None
        controller = ScriptedGrasp(strategy, offset, hover, e.max_delta, e.max_yaw_delta, e.lift_height, target,
                                   period, yaw_phase)
        choices = {"jaw_yaw": jaw, "tip_height": tip_z - TABLE_TOP, "lift_speed": lift, "touchdown_speed": touchdown}
        return controller, choices

    def prior_choices(self, obs: np.ndarray) -> dict[str, float]:
        """The strategy's own choices for the object observed at the pre-grasp pose: the aligned
        wrist yaw nearest the current one (yaw 0), its grasp height above the table, its speeds."""
        e, st = self.inner, self.strategy
        period, phase = e.alignment
        return {
            "jaw_yaw": yaw_error(float(obs[12]), period, phase),
            "tip_height": grasp_tip_height(e.object_spec.height, e.design.length, st) - TABLE_TOP,
            "lift_speed": st.lift_speed,
            "touchdown_speed": st.touchdown_speed,
        }

    @property
    def close_steps(self) -> int:
        """Control steps the jaws may close without holding the object before the attempt is over:
        twice the time the screw drive takes over the whole stroke, plus the strategy's squeeze."""
        e = self.inner
        travel = 0.5 * e.design.stroke / e.facts.closing_speed  # each finger's half stroke [s]
        return math.ceil(2.0 * travel / e.control_period) + int(self.strategy.squeeze_steps)

    def action_for(self, choices: dict[str, float]) -> np.ndarray:
        """The action that makes ``choices`` without the prior (each clipped to its range)."""
        return np.array([self.ranges.action(name, choices[name]) for name in CHOICES], dtype=np.float64)

    def step(self, action):
        if self._obs is None:
            raise RuntimeError("GraspSkill.step() called before reset()")
        obs = self._obs
        policy, choices = self.plan(action, obs)
        total, steps = 0.0, 0
        terms: dict[str, float] = {}
        step_terms: dict[str, float] = {}
        dropped = False
        end, phase, in_phase, close_steps = "", policy.phase, 0, self.close_steps
        advance = self.inner.advance  # GraspEnv.step without its info: that is built once, below
        while not end:
            obs, step_terms, terminated, truncated, dropped = advance(policy(obs))
            total += float(sum(step_terms.values()))
            steps += 1
            for k, v in step_terms.items():
                terms[k] = terms.get(k, 0.0) + float(v)
            in_phase, phase = (in_phase + 1 if policy.phase == phase else 1), policy.phase
            # the planned sequence is over when the task ends, the jaws have closed on nothing, or
            # the gripper has retreated and the object settled: idle steps would only cost time
            end = ("task" if terminated else "step_limit" if truncated
                   else "closed_without_hold" if phase == CLOSE and in_phase >= close_steps
                   else "retreated" if phase == RETREAT and in_phase >= SETTLE_STEPS else "")
        self._obs = None  # an attempt per episode: the next one starts from a reset
        info = {**self.inner.info(step_terms, obs, dropped), "steps": steps, "reward_terms": terms, "attempt_end": end,
                **{f"choice_{k}": v for k, v in choices.items()}}
        return obs, total, True, False, info

    def render(self):
        return self.env.render()

    def close(self) -> None:
        self.env.close()


def _within(value: float, prior: float, bounds: tuple[float, float]) -> float:
    """``value`` clipped to ``bounds`` widened to hold ``prior``."""
    return min(max(value, min(bounds[0], prior)), max(bounds[1], prior))


def symmetry_yaw_range(period: float) -> float:
    """Half the object's symmetry period in yaw (any yaw, pi, for a round object): the initial yaw
    is drawn from [-range, range], so every orientation the jaws can meet is drawn."""
    return 0.5 * period if period > 0.0 else math.pi


def skill_env(make_env: Callable[[], gym.Env], strategy: GraspStrategy, ranges: SkillRanges,
              prior: bool) -> GraspSkill:
    """``GraspSkill(make_env, ...)`` (a module-level function: a ``partial`` of it is a picklable
    environment factory for worker processes)."""
    return GraspSkill(make_env, strategy, ranges, prior)
