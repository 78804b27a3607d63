"""Reward terms of the grasp task (paper section 3.4), pure numpy: no pybullet, no torch.

Every term is a float; :func:`step_terms` returns all of them, keyed by :data:`TERM_NAMES` in a
fixed order, and the step reward is their sum.

Fixed rewards (paper 3.4.1): geometric feasibility (+/-, once per episode), alignment (once, TCP
over the object with the jaw axis aligned), contact (shaping while both fingers touch the
object; a bonus once when the contact has lasted ``contact_stable_steps``), lifting (shaping + a
bonus once at the lift height), carrying (shaping + a bonus once at the target) and placement (on
success). The contact, lift and carry shaping pays the change of a potential of the state, so it
cannot be farmed by holding the object (:func:`shaping_potential`). Variable rewards (3.4.2): the
action cost (per step), the design cost and the friction/force constraint penalty. The
design-only terms -- feasibility, design cost, constraint penalty -- depend on the design and the
object alone, so the environment computes them once (:func:`geometric_feasibility`,
:func:`design_cost`, :func:`constraint_penalty`) and adds them on the first step of every
episode. Damage and drop penalties end the episode.

The terms fall in three groups, reported apart so that every optimum of a sweep can be
attributed: :data:`TASK_TERMS` (what the grasp achieved in the simulation), :data:`DESIGN_TERMS`
(what the design costs, whatever happens) and :data:`EFFORT_TERMS` (the action cost).

:class:`RewardConfig` holds weights only; the thresholds of the task's events and the facts of
the design checks are the task's (:class:`kgad.envs.task.TaskThresholds`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields

import numpy as np

from kgad.design import PARAMETERS, Bound, Design
from kgad.envs.task import TaskThresholds
from kgad.facts import GripperFacts, ObjectSpec
from kgad.mechanics import (
    G,
    friction_capacity,
    min_finger_length,
    min_stroke,
    required_capacity,
    tip_deflection,
)

#: Names of the reward terms, in the order they are reported in ``info["reward_terms"]``.
TERM_NAMES: tuple[str, ...] = (
    "feasibility",
    "approach",
    "alignment",
    "contact",
    "contact_stable",
    "lift",
    "move",
    "place",
    "action",
    "design",
    "constraint",
    "damage",
    "drop",
)
#: Terms caused by what happened in the simulated episode.
TASK_TERMS: tuple[str, ...] = (
    "approach", "alignment", "contact", "contact_stable", "lift", "move", "place", "damage", "drop",
)
#: Terms of the design alone (computed once per episode from the design and the object).
DESIGN_TERMS: tuple[str, ...] = ("feasibility", "design", "constraint")
#: The per-step cost of the actions.
EFFORT_TERMS: tuple[str, ...] = ("action",)


@dataclass(frozen=True)
class RewardConfig:
    """Weights of the grasp reward (no thresholds: those are the task's).

    The paper's table of reward values is not available; the defaults below follow its ordering
    ("the reward value for completing a certain action based on its importance") with the
    following scale: a completed task earns 15.5 in bonuses (alignment 0.5 + stable contact 1 +
    lift 2 + carry 2 + place 10), the final placement dominating so that a policy cannot settle
    for lifting. The contact, lift and carry shaping is potential-based (:func:`shaping_potential`):
    it guides the agent, but holding the object, however long, earns nothing per step. Penalties
    of failures that end the episode (drop, damage) are 5, larger than any single intermediate
    bonus, so ending an episode early never pays. The design-only terms are O(1) per episode:
    they tilt the comparison of designs without drowning the task reward, and the constraint and
    infeasibility penalties (5) are as large as a drop, which is what an under-dimensioned design
    leads to. The per-step action cost (0.01 |a|^2, at most 0.05 per step) only breaks ties
    between equally successful motions.

    Attributes:
        feasibility_reward: paid once per episode (first step) when the design is geometrically
            feasible for the object (:func:`geometric_feasibility`).
        infeasibility_penalty: paid once per episode (as ``-infeasibility_penalty``) when not.
        approach_weight: approach shaping, ``-approach_weight * d`` per step while the object is
            not (yet) grasped and not lifted [1/m], with ``d`` the fingertips' distance to the
            task's grasp region (:meth:`kgad.envs.task.GraspTask.approach_distance`) plus
            ``approach_yaw_weight * |jaw yaw error|``.
        approach_yaw_weight: metres of approach distance per radian of jaw yaw error [m/rad]
            (0.02: the arc of a 2 cm radius, the gear's size).
        alignment_bonus: paid once per episode when, before the grasp, the TCP is aligned with the
            object (the task's ``align_tolerance`` and ``yaw_tolerance``).
        contact_reward: shaping potential per consecutive step of two-finger contact, up to the
            task's ``contact_stable_steps`` (see :func:`shaping_potential`).
        contact_stable_bonus: paid once per episode, when the grasp first becomes stable.
        lift_weight: shaping potential ``lift_weight * p`` while both fingers touch the object,
            ``p = clip(object_height / lift_height, 0, 1)``; the step reward pays its change.
        lift_bonus: paid once, when the held object first reaches the lift height.
        move_weight: shaping potential after the lift while both fingers touch the object,
            ``move_weight * clip(1 - d / d0, 0, 1)``, d the horizontal object-target distance and
            d0 that distance at the start of the episode; the step reward pays its change.
        move_bonus: paid once, when the lifted object first reaches the target at height.
        place_bonus: paid once, on success (placed at the target, released, and the
            :class:`~kgad.envs.success.SuccessConfig` criteria met).
        action_weight: action cost ``-action_weight * |a|^2`` per step (a in [-1, 1]^5).
        design_weight: scale of the design cost (:func:`design_cost`), applied once per episode.
        length_weight: weight of the finger's material (volume and mass, linear in L).
        force_weight: weight of the actuator's force rating (motor and screw size, holding power:
            linear in F).
        friction_weight: weight of the pad's friction grade (softer, grippier elastomers wear
            faster and mark the workpiece, the paper's section 3.4.2: linear in mu).
        stroke_weight: weight of the stroke (screw length, housing size and closing travel:
            linear in S).
        deflection_weight: weight of the finger's tip deflection beyond its tolerance, per
            tolerance exceeded (``max(0, delta / tolerance - 1)``).
        bounds_penalty: per design parameter outside its reference range (or whose range is
            empty): ``-bounds_penalty * (1 + relative violation)``. Applied once per episode.
        constraint_penalty: when the friction capacity mu*F is below the load m (g + a) s:
            ``-constraint_penalty * (1 + (1 - mu F / (m (g + a) s)))``. Applied once per episode.
        damage_penalty: paid when the object is damaged; the episode ends, failed.
        drop_penalty: paid when the episode ends because the object was dropped after the lift or
            fell off the table.
    """

    feasibility_reward: float = 1.0
    infeasibility_penalty: float = 5.0
    approach_weight: float = 1.0
    approach_yaw_weight: float = 0.02
    alignment_bonus: float = 0.5
    contact_reward: float = 0.1
    contact_stable_bonus: float = 1.0
    lift_weight: float = 0.5
    lift_bonus: float = 2.0
    move_weight: float = 0.5
    move_bonus: float = 2.0
    place_bonus: float = 10.0
    action_weight: float = 0.01
    design_weight: float = 1.0
    length_weight: float = 1.0
    force_weight: float = 1.0
    friction_weight: float = 1.0
    stroke_weight: float = 1.0
    deflection_weight: float = 1.0
    bounds_penalty: float = 2.0
    constraint_penalty: float = 5.0
    damage_penalty: float = 5.0
    drop_penalty: float = 5.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not math.isfinite(value) or value < 0:
                raise ValueError(f"reward.{f.name}={value!r} is not allowed: it must be a finite number >= 0")

    def parameter_weight(self, parameter: str) -> float:
        return float(getattr(self, f"{parameter}_weight"))


def zero_terms() -> dict[str, float]:
    """All terms, zero."""
    return dict.fromkeys(TERM_NAMES, 0.0)


def design_cost(
    design: Design, facts: GripperFacts, ranges: Mapping[str, Bound], cfg: RewardConfig
) -> float:
    """Design cost (<= 0): what the design costs as hardware, whatever the grasp does.

    ``-design_weight * (mean_i(w_i z_i) + deflection_weight * max(0, delta / tol - 1))`` minus
    a bounds penalty, with:

    * ``z_i`` the clipped position of parameter i in its reference range ``ranges[i]`` (0 at the
      lower end, 1 at the upper): each is a quantity linear in its parameter -- finger material
      (mass rho L b h), actuator force rating, pad friction grade, stroke (see the weights of
      :class:`RewardConfig`) -- normalised by one fixed range, so the same design costs the same
      whatever arm evaluates it when the ranges are the same;
    * ``delta`` the finger's tip deflection under the clamping force, (F/2) L^3 / (3 E I)
      (:func:`kgad.mechanics.tip_deflection`), against the gripper's tolerance;
    * a value outside its range (or an empty range) also pays ``bounds_penalty * (1 + violation / width)``.

    Parameters without a range are not charged.
    """
    weighted: list[float] = []
    penalty = 0.0
    for name in PARAMETERS:
        bound = ranges.get(name)
        if bound is None:
            continue
        value = float(getattr(design, name))
        w = cfg.parameter_weight(name)
        if bound.empty:
            weighted.append(w)
            penalty += cfg.bounds_penalty
            continue
        width = bound.upper - bound.lower
        scale = width if width > 0 else max(abs(bound.upper), 1e-9)
        z = (value - bound.lower) / scale if width > 0 else (1.0 if value >= bound.upper else 0.0)
        weighted.append(w * float(np.clip(z, 0.0, 1.0)))
        violation = max(bound.lower - value, 0.0) + max(value - bound.upper, 0.0)
        if violation > 0:
            penalty += cfg.bounds_penalty * (1.0 + violation / scale)
    mean = float(np.mean(weighted)) if weighted else 0.0
    delta = tip_deflection(
        0.5 * design.force, design.length, facts.finger_modulus, design.finger_width, design.finger_thickness
    )
    excess = max(delta / facts.deflection_tolerance - 1.0, 0.0)
    return -cfg.design_weight * (mean + cfg.deflection_weight * excess) - penalty


def geometric_feasibility(design: Design, spec: ObjectSpec, cfg: TaskThresholds) -> tuple[bool, float, float]:
    """Whether the gripper can wrap the object: ``(feasible, least stroke, least length)`` [m].

    Our form of the paper's relation between finger length L, stroke S, finger width X and a
    safety distance s (its equation 19 is not in our copy):

        S >= w + 2 c          (the open fingers pass the object with clearance c per side)
        L >= s + f h          (with the palm s above the object's top, the pads reach down a
                               fraction f of the object's height h)

    w is the object's extent across the jaws and c, s, f are the task's ``clearance``,
    ``safety_distance`` and ``grasp_fraction``. The finger width X does not enter: it
    lies along the third axis, perpendicular to both the opening and the reach, and every pad
    width is pressed against the object's flank; its effect (pad area, finger mass) is in the
    simulation itself.
    """
    need_stroke = min_stroke(spec.grasp_width, cfg.clearance)
    need_length = min_finger_length(spec.height, cfg.safety_distance, cfg.grasp_fraction)
    ok = design.stroke >= need_stroke and design.length >= need_length
    return bool(ok), float(need_stroke), float(need_length)


def feasibility_term(feasible: bool, cfg: RewardConfig) -> float:
    """The fixed geometric-feasibility reward of one episode."""
    return cfg.feasibility_reward if feasible else -cfg.infeasibility_penalty


def constraint_penalty(
    design: Design, spec: ObjectSpec, checks: TaskThresholds, cfg: RewardConfig, g: float = G
) -> float:
    """Penalty (<= 0) when the friction capacity mu*F falls short of m (g + a) s."""
    need = required_capacity(spec.mass, checks.accel, checks.safety, g)
    have = friction_capacity(design.friction, design.force)
    if have >= need:
        return 0.0
    shortfall = 1.0 - have / need
    return -cfg.constraint_penalty * (1.0 + shortfall)


def shaping_potential(
    cfg: RewardConfig, *, contact_steps: int, stable_steps: int, lift_progress: float, move_progress: float
) -> tuple[float, float, float]:
    """The shaping potentials (contact, lift, move) of a state; the step reward pays their change.

    ``contact_steps`` consecutive steps of two-finger contact, counted up to
    ``stable_steps`` (the task's ``contact_stable_steps``); ``lift_progress`` = clip(object_height / lift_height, 0, 1) while
    both fingers touch the object (else 0); ``move_progress`` = the carry's clipped progress toward
    the target after the lift while both touch (else 0). Paying ``phi_t - phi_(t-1)`` (potential-based
    shaping, Ng et al. 1999) guides the agent without changing which policy is best: the shaping
    of a whole episode sums to the last state's potential, so holding the object at the target
    earns nothing per step and only placing it (``place_bonus``) pays for finishing.
    """
    steps = min(max(int(contact_steps), 0), int(stable_steps))
    return (
        cfg.contact_reward * steps,
        cfg.lift_weight * float(lift_progress),
        cfg.move_weight * float(move_progress),
    )


def step_terms(
    cfg: RewardConfig,
    *,
    approach_distance: float | None,
    potential: tuple[float, float, float],
    previous_potential: tuple[float, float, float],
    stable_now: bool,
    lifted_now: bool,
    moved_now: bool,
    success_now: bool,
    action: np.ndarray,
    damaged_now: bool,
    dropped_now: bool,
    aligned_now: bool = False,
    episode_terms: tuple[float, float, float] | None = None,
) -> dict[str, float]:
    """The reward terms of one control step.

    Args:
        approach_distance: |TCP - grasp point| (+ the weighted yaw error) [m], or None once
            grasped / lifted (no shaping).
        potential: :func:`shaping_potential` of this step's state (contact, lift, move).
        previous_potential: that of the previous step's state (zeros after a reset); the
            contact, lift and move terms pay the change.
        stable_now: the grasp became stable this step (bonus once).
        lifted_now: the lift height was first reached this step.
        moved_now: the target was first reached (at height) this step.
        success_now: the task succeeded this step.
        action: the (clipped) action.
        damaged_now: the object was first damaged this step.
        dropped_now: the episode ends this step by a drop / fall.
        aligned_now: the TCP first became aligned with the object this step (bonus once).
        episode_terms: ``(feasibility, design_cost, constraint_penalty)`` on the first step of an
            episode.
    """
    terms = zero_terms()
    if approach_distance is not None:
        terms["approach"] = -cfg.approach_weight * float(approach_distance)
    if aligned_now:
        terms["alignment"] = cfg.alignment_bonus
    terms["contact"] = potential[0] - previous_potential[0]
    terms["lift"] = potential[1] - previous_potential[1]
    terms["move"] = potential[2] - previous_potential[2]
    if stable_now:
        terms["contact_stable"] = cfg.contact_stable_bonus
    if lifted_now:
        terms["lift"] += cfg.lift_bonus
    if moved_now:
        terms["move"] += cfg.move_bonus
    if success_now:
        terms["place"] = cfg.place_bonus
    a = np.asarray(action, dtype=np.float64)
    terms["action"] = -cfg.action_weight * float(np.dot(a, a))
    if damaged_now:
        terms["damage"] = -cfg.damage_penalty
    if dropped_now:
        terms["drop"] = -cfg.drop_penalty
    if episode_terms is not None:
        terms["feasibility"] = float(episode_terms[0])
        terms["design"] = float(episode_terms[1])
        terms["constraint"] = float(episode_terms[2])
    return terms
