"""The cell's environments: the reward of each purpose, set up once, and picklable env factories."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any

import gymnasium as gym

from kgad import kg
from kgad.design import Bound
from kgad.envs import GraspEnv, RewardConfig
from kgad.envs.grasp import ACTION_DIM
from kgad.envs.residual import residual_env
from kgad.envs.skill import CHOICES, SkillRanges, skill_env
from kgad.envs.task import DESIGN_CHECKS, TaskThresholds
from kgad.facts import GraspStrategy
from kgad.pipeline.config import Config
from kgad.pipeline.resolve import Resolution, generic_bounds

#: Which reward an environment is built with: the one yardstick that evaluates every cell, or the
#: reward that trains it.
EVAL, TRAIN = "eval", "train"


@dataclass(frozen=True)
class RewardSetup:
    """A reward as the environment takes it: weights, task thresholds, the design cost's ranges."""

    source: str  #: "config" (conf/reward, generic ranges) or "graph" (the graph's reward profile and bounds)
    reward: RewardConfig
    thresholds: TaskThresholds
    cost_ranges: dict[str, Bound]

    def as_dict(self) -> dict[str, object]:
        return {
            "source": self.source,
            "reward": dataclasses.asdict(self.reward),
            "thresholds": dataclasses.asdict(self.thresholds),
            "cost_ranges": {k: b.as_dict() for k, b in self.cost_ranges.items()},
        }


def reward_setup(cfg: Config, res: Resolution, purpose: str) -> RewardSetup:
    """The reward of the cell's environment for ``purpose`` (:data:`EVAL` or :data:`TRAIN`).

    The evaluation reward never depends on ``kg_prior``: the config's weights (``conf/reward``),
    the task's thresholds, and the design cost normalised by the generic range of each parameter,
    so the same design scores the same number in either arm. With the ``reward`` mechanism
    (``kg_prior.reward``) the training reward takes the graph's reward profile (weights, and the
    design-check facts of the thresholds) and normalises the design cost by the feasible ranges.
    """
    if purpose not in (EVAL, TRAIN):
        raise ValueError(f"purpose={purpose!r}; allowed: {EVAL}, {TRAIN}")
    reward: RewardConfig = cfg.reward
    thresholds: TaskThresholds = cfg.task.thresholds
    generic = generic_bounds(dataclasses.asdict(cfg.generic), res.design)
    if purpose == TRAIN and cfg.kg_prior.reward:
        weights = kg.reward_weights(kg.load_graph(cfg.kg_prior.graph), cfg.task.object)
        reward, thresholds = graph_reward(reward, thresholds, weights)
        return RewardSetup("graph", reward, thresholds, dict(res.bounds))
    return RewardSetup("config", reward, thresholds, generic)


def graph_reward(
    reward: RewardConfig, thresholds: TaskThresholds, weights: dict[str, float]
) -> tuple[RewardConfig, TaskThresholds]:
    """The reward weights and design-check facts with the graph's profile in place of the config's:
    a profile may set reward weights and the thresholds' :data:`DESIGN_CHECKS` (which only the
    design-only terms read), never an event threshold, so the task stays the same."""
    reward_fields = {f.name for f in dataclasses.fields(reward)}
    allowed = reward_fields | set(DESIGN_CHECKS)
    unknown = sorted(set(weights) - allowed)
    if unknown:
        raise kg.GraphError(
            f"the graph's reward profile names {', '.join(unknown)}, which the training reward may not set; "
            f"allowed: {', '.join(sorted(allowed))}"
        )

    def typed(obj: Any, keys: set[str]) -> dict[str, Any]:
        return {k: int(v) if isinstance(getattr(obj, k), int) else float(v) for k, v in weights.items() if k in keys}

    return (
        dataclasses.replace(reward, **typed(reward, reward_fields)),
        dataclasses.replace(thresholds, **typed(thresholds, set(DESIGN_CHECKS))),
    )


def grasp_strategy_of(cfg: Config) -> GraspStrategy:
    """The graph's grasp strategy for the cell's task (the base controller's, the probe's)."""
    return kg.grasp_strategy(kg.load_graph(cfg.kg_prior.graph), cfg.task.object)


def grasp_env_factory(
    cfg: Config, res: Resolution, purpose: str = EVAL, setup: RewardSetup | None = None,
    render_mode: str | None = None,
) -> partial[GraspEnv]:
    """A factory of the cell's bare :class:`GraspEnv` (no base controller), with the reward
    ``setup`` (by default :func:`reward_setup`'s for ``purpose``) and ``render_mode``."""
    setup = setup or reward_setup(cfg, res, purpose)
    skill = cfg.env.name == "skill"
    return partial(
        GraspEnv,
        task=cfg.task.name,
        design=res.design,
        object_spec=res.spec,
        facts=res.facts,
        cost_ranges=setup.cost_ranges,
        reward=setup.reward,
        thresholds=setup.thresholds,
        success=cfg.success,
        area=tuple(cfg.task.area),
        lift_height=cfg.task.lift_height,
        move_distance=cfg.task.move_distance,
        max_episode_steps=cfg.env.attempt_steps if skill else cfg.budget.max_episode_steps,
        arm=cfg.sim.arm.value,
        render_mode=render_mode,
    )


def make_env_factory(
    cfg: Config, res: Resolution, purpose: str = EVAL, setup: RewardSetup | None = None,
    strategy: GraspStrategy | None = None, render_mode: str | None = None,
) -> Callable[[], gym.Env]:
    """A picklable factory of the cell's environment with the reward ``setup`` (by default
    :func:`reward_setup`'s for ``purpose``), in training and evaluation alike.

    ``env=skill``: one grasp attempt per step (:mod:`kgad.envs.skill`), its planned sequence the
    graph's grasp ``strategy``; with the ``action_prior`` mechanism the action corrects the
    strategy's own choices. ``env=control``: with ``action_prior`` the env is driven by the
    strategy's base controller plus the policy's correction (:mod:`kgad.envs.residual`)."""
    make_grasp_env = grasp_env_factory(cfg, res, purpose, setup, render_mode)
    if cfg.env.name == "skill":
        ranges = SkillRanges(**{k: tuple(v) for k, v in dataclasses.asdict(cfg.env.ranges).items()})
        return partial(skill_env, make_grasp_env, strategy or grasp_strategy_of(cfg), ranges,
                       bool(cfg.kg_prior.action_prior))
    if not cfg.kg_prior.action_prior:
        return make_grasp_env
    strategy = strategy or grasp_strategy_of(cfg)
    return partial(residual_env, make_grasp_env, strategy, float(cfg.kg_prior.residual_scale))


def action_dim(cfg: Config) -> int:
    """The size of the cell's action: the skill's free choices, or the control-level command."""
    return len(CHOICES) if cfg.env.name == "skill" else ACTION_DIM


@dataclass(frozen=True)
class CellEnvs:
    """A cell's two environments and their rewards, each set up once."""

    train_setup: RewardSetup
    eval_setup: RewardSetup
    make_train: Callable[[], gym.Env]
    make_eval: Callable[[], gym.Env]

    @classmethod
    def build(cls, cfg: Config, res: Resolution) -> CellEnvs:
        train, evaluation = reward_setup(cfg, res, TRAIN), reward_setup(cfg, res, EVAL)
        strategy = grasp_strategy_of(cfg) if cfg.kg_prior.action_prior or cfg.env.name == "skill" else None
        return cls(train, evaluation, make_env_factory(cfg, res, TRAIN, train, strategy),
                   make_env_factory(cfg, res, EVAL, evaluation, strategy))
