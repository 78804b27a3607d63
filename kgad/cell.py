"""One job = one cell: resolve the design, train, evaluate, log. Called by ``kgad.run``."""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from mlflow.entities import Run

from kgad import figures, kg, tracking
from kgad.algos import EvalResult, TrainResult, evaluate, train
from kgad.algos.evaluation import ZeroAction
from kgad.config import MECHANISMS, RESULT_INDEPENDENT, Config, as_container, as_yaml
from kgad.design import Bound, GraspStrategy
from kgad.envs import GraspEnv, RewardConfig
from kgad.envs.grasp import ACTION_DIM
from kgad.envs.residual import residual_env
from kgad.envs.task import DESIGN_CHECKS, TaskThresholds
from kgad.kg.graph import graph_digest
from kgad.resolve import Resolution, generic_bounds, resolve_design
from kgad.tracking import RUN

REPO_ROOT = Path(__file__).resolve().parent.parent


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
    (``kg_prior.reward``, on with kg_prior=on) the training reward takes the graph's reward
    profile (weights, and the design-check facts of the thresholds) and normalises the design
    cost by the cell's feasible ranges.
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


def make_env_factory(cfg: Config, res: Resolution, purpose: str = EVAL) -> Callable[[], gym.Env]:
    """A picklable factory of the cell's environment, built from the resolved cell only, with the
    reward for ``purpose`` (:func:`reward_setup`); with the ``action_prior`` mechanism the
    environment is driven by the graph's grasp strategy plus the policy's correction
    (:mod:`kgad.envs.residual`), in training and evaluation alike."""
    make_grasp_env = grasp_env_factory(cfg, res, purpose)
    if not cfg.kg_prior.action_prior:
        return make_grasp_env
    return partial(residual_env, make_grasp_env, grasp_strategy_of(cfg), float(cfg.kg_prior.residual_scale))


def grasp_strategy_of(cfg: Config) -> GraspStrategy:
    """The graph's grasp strategy for the cell's task (the base controller's, the probe's)."""
    return kg.grasp_strategy(kg.load_graph(cfg.kg_prior.graph), cfg.task.object)


def grasp_env_factory(cfg: Config, res: Resolution, purpose: str = EVAL) -> partial[GraspEnv]:
    """A factory of the cell's bare :class:`GraspEnv` (no base controller), with the reward for
    ``purpose``."""
    setup = reward_setup(cfg, res, purpose)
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
        max_episode_steps=cfg.budget.max_episode_steps,
        arm=cfg.sim.arm.value,
    )


def graph_reward(
    reward: RewardConfig, thresholds: TaskThresholds, weights: dict[str, float]
) -> tuple[RewardConfig, TaskThresholds]:
    """The reward weights and design-check facts with the graph's profile (kg_prior=on) in place
    of the config's. A profile may set reward weights and the thresholds' :data:`DESIGN_CHECKS`
    (which only the design-only terms read), never an event threshold: the task stays the same."""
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


def record_grasp(make_env: Callable[[], gym.Env], actor: Any, path: Path, seed: int) -> Path:
    """One evaluation grasp of the trained policy, rendered to a GIF."""
    from kgad.algos.evaluation import EVAL_SEED_OFFSET, numpy_policy
    from kgad.envs.media import record_gif

    env = make_env()
    try:
        record_gif(env, numpy_policy(actor), path, seed=seed + EVAL_SEED_OFFSET)
    finally:
        env.close()
    return path


@dataclass
class CellOutcome:
    resolution: Resolution
    train: TrainResult
    eval: EvalResult
    run_id: str
    wall_time: float
    logging_time: float
    base: EvalResult | None = None  #: the base controller alone (action_prior), on the same attempts


def resolve_cell(cfg: Config, strict: bool = True) -> Resolution:
    """The design of the cell ``cfg`` describes (see :func:`kgad.resolve.resolve_design`)."""
    return resolve_design(
        task=cfg.task.object,
        swept=cfg.parameter.name,
        n_bins=cfg.parameter.n_bins,
        bin=cfg.parameter.bin,
        value=cfg.parameter.value,
        pinned=dataclasses.asdict(cfg.design),
        kg_bounds=cfg.kg_prior.bounds,
        kg_fixed=cfg.kg_prior.fixed,
        generic=dataclasses.asdict(cfg.generic),
        graph_path=cfg.kg_prior.graph,
        strict=strict,
        use_experience=cfg.kg_prior.experience,
        algorithm=cfg.algo.name,
        min_frames=cfg.budget.total_frames,
    )


#: The evaluation figures a learning-curve point records (independent of the attempts per episode).
CURVE_METRICS: tuple[str, ...] = (RUN.success_rate, RUN.lift_rate, "eval/damage_rate", RUN.grasp_reward)


def curve_evaluator(cfg: Config, make_eval_env: Callable[[], gym.Env]) -> Callable[[TrainResult], None] | None:
    """The learners' ``on_batch`` hook that evaluates the policy every ``budget.eval_every`` frames
    on ``budget.curve_grasps`` fresh attempts (the evaluation yardstick, its own seeds) and adds
    :data:`CURVE_METRICS` to the training curves at those frames; None if ``eval_every`` is 0. The
    last point is the final evaluation's, so none is taken at the end of training."""
    every, total = int(cfg.budget.eval_every), int(cfg.budget.total_frames)  # checked: kgad.config.check
    if every == 0:
        return None
    next_at = [every]

    def on_batch(result: TrainResult) -> None:
        if result.frames < next_at[0] or result.frames >= total:
            return
        next_at[0] = (result.frames // every + 1) * every
        ev = evaluate(make_eval_env, result.actor, episodes=1, grasps=int(cfg.budget.curve_grasps),
                      seed=cfg.seed + CURVE_SEED_OFFSET + result.frames, workers=1)
        metrics = ev.metrics()
        for name in CURVE_METRICS:
            result.add(name, result.frames, metrics[name])

    return on_batch


#: Learning-curve evaluations take their seeds here (then + frames), apart from the final evaluation's.
CURVE_SEED_OFFSET = 500_000


def mechanisms_of(cfg: Config) -> str:
    """The knowledge mechanisms that are on, comma-separated in :data:`MECHANISMS` order ("none")."""
    return ",".join(m for m in MECHANISMS if getattr(cfg.kg_prior, m)) or "none"


def tags_of(cfg: Config) -> dict[str, object]:
    return {
        RUN.task: cfg.task.name,
        RUN.algo: cfg.algo.name,
        RUN.parameter: cfg.parameter.name,
        RUN.kg_prior: cfg.kg_prior.name,
        RUN.bin: cfg.parameter.bin,
        RUN.value: cfg.parameter.value,
        RUN.seed: cfg.seed,
        RUN.budget: cfg.budget.name,
        # the knowledge that reached the cell (write-back records it with its experience)
        RUN.mechanisms: mechanisms_of(cfg),
        **{f"kg_prior.{m}": bool(getattr(cfg.kg_prior, m)) for m in MECHANISMS},
        "experience": bool(cfg.kg_prior.fixed and cfg.kg_prior.experience),
    }


def cell_identity(cfg: Config) -> dict[str, str]:
    """What makes a cell's result, as tags: ``git_commit`` (the code), ``graph_hash`` (the graph's
    state: recorded experience changes what a kg_prior=on cell resolves) and ``config_hash``, a
    hash of both and of the config without :data:`RESULT_INDEPENDENT` (design, task, learner,
    mechanisms, budget, seed, ...). Two runs with one config_hash are the same cell: a sweep that
    resumes skips a cell whose hash has a FINISHED run."""
    tree = as_container(cfg)
    for key in RESULT_INDEPENDENT:
        *parents, leaf = key.split(".")
        node = tree
        for part in parents:
            node = node.get(part, {})
        node.pop(leaf, None)
    identity = {RUN.git_commit: tracking.git_commit(REPO_ROOT), RUN.graph_hash: graph_digest(cfg.kg_prior.graph)}
    text = json.dumps({"config": tree, **identity}, sort_keys=True, default=str)
    return {**identity, RUN.config_hash: tracking.config_hash(text)}


def finished_twin(cfg: Config, identity: dict[str, str] | None = None) -> Run | None:
    """A FINISHED run of this cell (same config_hash; ``identity`` is :func:`cell_identity`'s,
    computed here if not given) in its experiment, or None."""
    identity = identity or cell_identity(cfg)
    return tracking.finished_run(cfg.tracking.uri, cfg.tracking.experiment, identity[RUN.config_hash])


def run_cell(cfg: Config, identity: dict[str, str] | None = None) -> CellOutcome:
    """Run one cell end to end inside one MLflow run (FAILED, with the error, if anything raises;
    KILLED by SIGTERM or SIGINT), its training curves streamed to the run batch by batch.
    ``identity``: :func:`cell_identity`'s tags, computed here if not given."""
    start = time.perf_counter()
    resolved_yaml = as_yaml(cfg)
    tags = {**tags_of(cfg), **(identity or cell_identity(cfg))}
    if cfg.tracking.parent_run:
        tags[RUN.parent] = cfg.tracking.parent_run
    run_name = f"{cfg.task.name}-{cfg.algo.name}-{cfg.parameter.name}-kg{cfg.kg_prior.name}-s{cfg.seed}"
    with tracking.cell_run(cfg.tracking.uri, cfg.tracking.experiment, run_name) as run:
        run.set_tags(tags)
        run.log_params(tracking.flatten(as_container(cfg)))
        run.log_text(resolved_yaml, RUN.config_file)

        res = resolve_cell(cfg)
        run.log_json(res.as_dict(), RUN.design_file)
        run.log_params({f"design.resolved.{k}": repr(v) for k, v in res.design.as_dict().items()})
        swept_value = getattr(res.design, res.swept)
        run.set_tags({RUN.value: swept_value, "swept_value": swept_value})

        np.random.seed(cfg.seed)
        train_setup, eval_setup = reward_setup(cfg, res, TRAIN), reward_setup(cfg, res, EVAL)
        run.set_tags({"train_reward": train_setup.source, "eval_reward": eval_setup.source})
        run.log_json(train_setup.as_dict(), "train_reward.json")
        run.log_json(eval_setup.as_dict(), "eval_reward.json")
        make_env = make_env_factory(cfg, res, TRAIN)
        make_eval_env = make_env_factory(cfg, res, EVAL)
        stream, curve_points = tracking.CurveStream(run), curve_evaluator(cfg, make_eval_env)

        def on_batch(result: TrainResult) -> None:
            if curve_points is not None:
                curve_points(result)
            stream(result)

        trained = train(
            make_env,
            cfg.algo,
            total_frames=cfg.budget.total_frames,
            frames_per_batch=cfg.budget.frames_per_batch,
            seed=cfg.seed,
            workers=cfg.budget.train_workers,
            progress=not cfg.quiet,
            on_batch=on_batch,
        )
        stream.flush(trained.curves)

        # the evaluation protocol: the same attempts for the policy and, under action_prior, for
        # the base controller alone (what the learner adds to the knowledge)
        protocol = dict(episodes=cfg.budget.eval_episodes, grasps=cfg.budget.eval_grasps, seed=cfg.seed,
                        workers=cfg.budget.eval_workers)
        result = evaluate(make_eval_env, trained.actor, **protocol)
        base = evaluate(make_eval_env, ZeroAction(ACTION_DIM), **protocol) if cfg.kg_prior.action_prior else None
        wall = time.perf_counter() - start
        run.log_metrics(
            {
                **result.metrics(RUN.eval_prefix),
                **(base.metrics(RUN.base_prefix) if base is not None else {}),
                **({"time/base_eval_s": base.wall_time} if base is not None else {}),
                "time/train_s": trained.wall_time,
                "time/physics_train_s": trained.physics_time,
                "time/learn_s": trained.learn_time,
                "train/gradient_steps": trained.gradient_steps,
                RUN.frames: trained.frames,
                "time/collect_s": trained.collect_time,
                "time/eval_s": result.wall_time,
                "time/cell_s": wall,
            },
            step=trained.frames,  # the end of the learning curves
        )
        png = figures.reward_curve(trained.curves, run.artifact_dir / "reward_curve.png", run_name)
        run.log_file(png)
        if cfg.sim.gif:
            run.log_file(record_grasp(make_eval_env, trained.actor, run.artifact_dir / "grasp.gif", cfg.seed))
        torch.save(trained.actor.state_dict(), run.artifact_dir / RUN.policy_file)
        run.log_file(run.artifact_dir / RUN.policy_file)
        outcome = CellOutcome(res, trained, result, run.run_id, time.perf_counter() - start, run.logging_time, base)
    print_summary(cfg, outcome)
    return outcome


#: The success rate from which the summary calls a trained policy one that grasps.
SUCCEEDS_AT = 0.8


def verdict(ev: EvalResult, action_prior: bool) -> str:
    """One line saying whether the trained policy does the task (success rate >= :data:`SUCCEEDS_AT`)."""
    attempts = f"{round(ev.success_rate * ev.grasps * max(1, len(ev.episode_rewards)))} of " \
               f"{ev.grasps * max(1, len(ev.episode_rewards))} evaluation attempts"
    who = "the trained policy (base controller + learned correction)" if action_prior else "the trained policy"
    if ev.success_rate >= SUCCEEDS_AT:
        return f"result: {who} SUCCEEDS: grasp, lift, move and place in {attempts}"
    return f"result: {who} does NOT do the task: it succeeds in {attempts} (below {SUCCEEDS_AT:.0%})"


def ui_command(uri: str) -> str:
    """How to open the MLflow UI on the store ``uri`` (``make ui`` reads ``TRACKING_URI``)."""
    if uri.startswith(("http://", "https://")):
        return f"open {uri} in a browser"
    return f"make ui TRACKING_URI={uri}   (or: mlflow ui --backend-store-uri {uri})"


def print_summary(cfg: Config, out: CellOutcome) -> None:
    """The short human summary of a cell, on stdout."""
    res, tr, ev = out.resolution, out.train, out.eval
    lines = [
        f"kgad cell: task={cfg.task.name} algo={cfg.algo.name} parameter={res.swept} "
        f"kg_prior={cfg.kg_prior.name} budget={cfg.budget.name} seed={cfg.seed}",
        "design (value, source, feasible range, binding constraints):",
    ]
    for name, value in res.design.as_dict().items():
        if name not in res.bounds:
            continue
        b = res.bounds[name]
        mark = "*" if name == res.swept else " "
        lines.append(
            f" {mark} {name:<9}{value:10.4g}  {res.sources[name]:<9} [{b.lower:.4g}, {b.upper:.4g}]  "
            f"lower: {b.lower_constraint}; upper: {b.upper_constraint}"
        )
    other = max(0.0, tr.wall_time - tr.physics_time - tr.learn_time)
    lines += [
        f"evaluation: avg reward {ev.avg_reward:.3f} (std {ev.std_reward:.3f}) over {cfg.budget.eval_episodes} "
        f"episodes x {cfg.budget.eval_grasps} grasps (the config's reward, generic design-cost ranges) = "
        f"task {ev.task_reward:.3f} + design {ev.design_cost:.3f} + action {ev.action_cost:.3f}; "
        f"success rate {ev.success_rate:.2%}; lift rate {ev.lift_rate:.2%}; damage rate {ev.damage_rate:.2%}; "
        f"slip rate {ev.slip_rate:.2%}; mean peak force {ev.peak_force:.1f} N",
        *([f"base controller alone (action_prior; the same attempts): avg reward {out.base.avg_reward:.3f}, "
           f"success rate {out.base.success_rate:.2%}, lift rate {out.base.lift_rate:.2%}; the policy "
           f"{'adds' if ev.avg_reward >= out.base.avg_reward else 'loses'} "
           f"{ev.avg_reward - out.base.avg_reward:+.3f} reward"] if out.base is not None else []),
        f"wall time {out.wall_time:.1f} s: training {tr.wall_time:.1f} s ({tr.frames} frames = simulation "
        f"{tr.physics_time:.1f} s + learning {tr.learn_time:.1f} s + env/policy/TorchRL overhead {other:.1f} s), "
        f"evaluation {ev.wall_time:.1f} s ({ev.steps} steps on {ev.workers} process(es), simulation "
        f"{ev.physics_time:.1f} s summed over them), logging {out.logging_time:.1f} s",
        verdict(ev, cfg.kg_prior.action_prior),
        f"MLflow run {out.run_id} in {cfg.tracking.uri} (experiment '{cfg.tracking.experiment}'); "
        f"open the UI with: {ui_command(cfg.tracking.uri)}",
    ]
    print("\n".join(lines), flush=True)
    sys.stdout.flush()

