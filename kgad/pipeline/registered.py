"""The entry points of the registered gymnasium ids: ``gymnasium.make(ID, task="cube")`` just works.

The env classes stay graph-free (they take a design, an object and facts); these entry points
resolve what a cell would -- the graph's recommended design for the task (design values given
as keywords pin those parameters, checked against the graph's feasible bounds), its object, its
gripper facts and grasp strategy, the evaluation reward -- through the cell's own config
(:func:`~kgad.pipeline.config.compose_config`) and :func:`~kgad.pipeline.envs.make_env_factory`.
"""

from __future__ import annotations

import gymnasium as gym

from kgad.pipeline.config import compose_config
from kgad.pipeline.envs import EVAL, make_env_factory
from kgad.pipeline.resolve import resolve_cell


def registered_env(
    env: str, *, task: str = "cube", arm: str = "kuka", render_mode: str | None = None, action_prior: bool = False,
    length: float | None = None, force: float | None = None, friction: float | None = None,
    stroke: float | None = None,
) -> gym.Env:
    """The ``env`` (``control`` or ``skill``) of ``task`` (egg, cube, gear) on ``arm`` (kuka,
    floating) at the graph's recommended design, the design values given pinned (a value outside
    the graph's feasible bounds is refused); ``action_prior``: the action corrects the graph's
    grasp strategy (the ``kg_prior=on`` arm), else it spans the generic ranges (``kg_prior=design``)."""
    design = {"length": length, "force": force, "friction": friction, "stroke": stroke}
    overrides = [f"task={task}", f"env={env}", f"sim.arm={arm}", f"kg_prior={'on' if action_prior else 'design'}",
                 *(f"design.{name}={float(value)!r}" for name, value in design.items() if value is not None)]
    cfg = compose_config(*overrides)
    return make_env_factory(cfg, resolve_cell(cfg), EVAL, render_mode=render_mode)()


def grasp(*, task: str = "cube", arm: str = "kuka", render_mode: str | None = None, action_prior: bool = False,
          length: float | None = None, force: float | None = None, friction: float | None = None,
          stroke: float | None = None) -> gym.Env:
    """``kgad/Grasp-v0``: one step = one 20 Hz robot command (see :func:`registered_env`)."""
    return registered_env("control", task=task, arm=arm, render_mode=render_mode, action_prior=action_prior,
                          length=length, force=force, friction=friction, stroke=stroke)


def grasp_skill(*, task: str = "cube", arm: str = "kuka", render_mode: str | None = None, action_prior: bool = False,
                length: float | None = None, force: float | None = None, friction: float | None = None,
                stroke: float | None = None) -> gym.Env:
    """``kgad/GraspSkill-v0``: one step = one whole grasp attempt (see :func:`registered_env`)."""
    return registered_env("skill", task=task, arm=arm, render_mode=render_mode, action_prior=action_prior,
                          length=length, force=force, friction=friction, stroke=stroke)
