"""One job = one cell: resolve the design, train, evaluate, log it all in one MLflow run."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from kgad.algos import EvalResult, TrainResult, evaluate, train
from kgad.algos.evaluation import ZeroAction, policy_module
from kgad.envs.grasp import OBS_DIM
from kgad.pipeline.config import Config, as_yaml
from kgad.pipeline.envs import CellEnvs, action_dim
from kgad.pipeline.identity import cell_identity, result_params, run_name, tags_of
from kgad.pipeline.resolve import Resolution, resolve_cell
from kgad.pipeline.summary import print_summary, verdict
from kgad.reports import figures
from kgad.tracking import store
from kgad.tracking.contract import RUN


@dataclass
class CellOutcome:
    """What a finished cell hands back: its design, training, evaluation and run."""

    resolution: Resolution
    train: TrainResult
    eval: EvalResult
    run_id: str
    wall_time: float
    logging_time: float
    base: EvalResult | None = None  #: the base controller alone (action_prior), on the same attempts
    graph_time: float = 0.0  #: resolving the design [s]
    startup_time: float | None = None  #: the process's imports and config before the cell [s]
    media_time: float = 0.0  #: the reward-curve figure and the grasp GIF [s]


#: The evaluation figures a learning-curve point records (independent of the attempts per episode).
CURVE_METRICS: tuple[str, ...] = (RUN.success_rate, RUN.lift_rate, RUN.damage_rate, RUN.grasp_reward)


def curve_evaluator(cfg: Config, make_eval_env: Callable[[], gym.Env]) -> Callable[[TrainResult], None] | None:
    """The learners' ``on_batch`` hook that evaluates the policy every ``budget.eval_every`` frames
    on the same ``budget.curve_grasps`` attempts each time (the evaluation yardstick, a fixed set of
    seeds apart from the final evaluation's, so the points differ by the policy alone) and adds
    :data:`CURVE_METRICS` to the training curves at those frames; None if ``eval_every`` is 0. The
    last point is the final evaluation's, so none is taken at the end of training; the first is
    the untrained policy's, at 0 frames (the learners call ``on_batch`` once before training)."""
    every, total = int(cfg.budget.eval_every), int(cfg.budget.total_frames)  # checked: kgad.pipeline.config.check
    if every == 0:
        return None
    next_at = [every]

    def on_batch(result: TrainResult) -> None:
        if result.frames >= total or 0 < result.frames < next_at[0]:
            return
        next_at[0] = (result.frames // every + 1) * every
        ev = evaluate(make_eval_env, result.actor, episodes=1, grasps=int(cfg.budget.curve_grasps),
                      seed=cfg.seed + CURVE_SEED_OFFSET, workers=1,
                      progress=None if cfg.quiet else f"curve point at {result.frames}")
        metrics = ev.metrics()
        for name in CURVE_METRICS:
            result.add(name, result.frames, metrics[name])

    return on_batch


#: Learning-curve evaluations take their seeds from here on, apart from the final evaluation's.
CURVE_SEED_OFFSET = 500_000


def gif_view(camera: Any) -> dict[str, Any]:
    """record_gif's keywords for ``sim.camera``: follow or not, and only the values it sets (a
    null one stays the view's own)."""
    return {"follow": bool(camera.follow),
            "camera": {k: v for k in ("distance", "yaw", "pitch") if (v := getattr(camera, k)) is not None}}


def record_grasp(make_env: Callable[[], gym.Env], actor: Any, path: Path, seed: int, progress: bool = False,
                 camera: Any = None) -> Path:
    """One evaluation grasp of the trained policy, rendered to a GIF (a skill's attempt drawn
    control step by control step: its planned sequence for the policy's action)."""
    from kgad.algos.evaluation import EVAL_SEED_OFFSET, numpy_policy
    from kgad.envs.media import record_gif
    from kgad.envs.skill import GraspSkill

    env, policy, first = make_env(), numpy_policy(actor), seed + EVAL_SEED_OFFSET
    view = {} if camera is None else gif_view(camera)
    try:
        if isinstance(env, GraspSkill):
            obs, _ = env.reset(seed=first)
            controller, _ = env.plan(policy(obs), obs)
            record_gif(env.env, controller, path, seed=first, progress=progress, **view)  # same seed, same state
        else:
            record_gif(env, policy, path, seed=first, progress=progress, **view)
    finally:
        env.close()
    return path


def log_policy(run: store.CellRun, actor: Any) -> str | None:
    """The trained policy's deterministic action (:func:`policy_module`) as the run's MLflow
    logged model, with its signature (observation float32 (-1, 15) -> action); returns its id, or
    None (named on stderr) for a policy with no plain module: its state dict is logged anyway."""
    import sys

    import mlflow.pytorch
    from mlflow.models import infer_signature

    try:
        module = policy_module(actor)
    except TypeError as err:
        print(f"kgad: the policy is not logged as an MLflow model: {err}", file=sys.stderr)
        return None
    example = np.zeros((1, OBS_DIM), dtype=np.float32)
    with torch.no_grad():
        action = module(torch.as_tensor(example)).numpy()
    local = run.artifact_dir / RUN.policy_model_name
    # pickled (not a traced pt2 graph, fixed to the example's batch shape): loading needs kgad
    # installed; requirements named, not inferred (inference imports every package: seconds)
    tic = time.perf_counter()
    mlflow.pytorch.save_model(module, str(local), signature=infer_signature(example, action), input_example=example,
                              serialization_format="pickle", pip_requirements=[f"torch=={torch.__version__}", "kgad"])
    run.logging_time += time.perf_counter() - tic  # writing the model is logging too
    return run.log_model_folder(local)


def run_cell(cfg: Config, identity: dict[str, str] | None = None, startup_s: float | None = None) -> CellOutcome:
    """Run one cell end to end inside one MLflow run (FAILED, with the error, if anything raises;
    KILLED by SIGTERM or SIGINT), its training curves streamed to the run batch by batch.
    ``identity``: :func:`cell_identity`'s tags, computed here if not given; ``startup_s``: the
    process's imports and config before the cell (:mod:`kgad.run`), logged beside the cell's time."""
    start, started_at = time.perf_counter(), int(time.time() * 1000)  # the run's duration starts here too
    resolved_yaml = as_yaml(cfg)
    tags = {**tags_of(cfg), **(identity or cell_identity(cfg))}
    if cfg.tracking.parent_run:
        tags[RUN.parent] = cfg.tracking.parent_run
    name = run_name(cfg)
    with store.cell_run(cfg.tracking.uri, cfg.tracking.experiment, name, start_time=started_at,
                        spool_root=Path(cfg.tracking.spool),
                        claim=str(tags[RUN.config_hash]) if cfg.resume else None) as run:
        run.set_tags(tags)
        run.log_params(result_params(cfg))
        run.log_text(resolved_yaml, RUN.config_file)

        tic = time.perf_counter()
        res = resolve_cell(cfg)
        graph_s = time.perf_counter() - tic
        run.log_json(res.as_dict(), RUN.design_file)
        run.log_params({f"design.resolved.{k}": repr(v) for k, v in res.design.as_dict().items()})
        run.set_tags({RUN.value: getattr(res.design, res.swept)})  # the swept parameter's value, as resolved

        np.random.seed(cfg.seed)
        envs = CellEnvs.build(cfg, res)
        run.set_tags({RUN.train_reward: envs.train_setup.source, RUN.eval_reward: envs.eval_setup.source})
        run.log_json(envs.train_setup.as_dict(), RUN.train_reward_file)
        run.log_json(envs.eval_setup.as_dict(), RUN.eval_reward_file)
        make_eval_env = envs.make_eval
        stream, curve_points = store.CurveStream(run), curve_evaluator(cfg, make_eval_env)

        def on_batch(result: TrainResult) -> None:
            if curve_points is not None:
                curve_points(result)
            stream(result)

        logged_before = run.logging_time
        trained = train(
            envs.make_train,
            cfg.algo,
            total_frames=cfg.budget.total_frames,
            frames_per_batch=cfg.budget.frames_per_batch,
            seed=cfg.seed,
            workers=cfg.budget.train_workers,
            progress=not cfg.quiet,
            on_batch=on_batch,
        )
        stream.flush(trained.curves)
        streamed = run.logging_time - logged_before  # the curves, streamed inside the training's time

        # the evaluation protocol: the same attempts for the policy and, under action_prior, for
        # the base controller alone (what the learner adds to the knowledge)
        protocol = dict(episodes=cfg.budget.eval_episodes, grasps=cfg.budget.eval_grasps, seed=cfg.seed,
                        workers=cfg.budget.eval_workers)
        shown = not cfg.quiet
        result = evaluate(make_eval_env, trained.actor, **protocol, progress="evaluate policy" if shown else None)
        base = evaluate(make_eval_env, ZeroAction(action_dim(cfg)), **protocol,
                        progress="evaluate prior alone" if shown else None) if cfg.kg_prior.action_prior else None
        run.log_metrics(
            {
                **result.metrics(RUN.eval_prefix),
                **(base.metrics(RUN.base_prefix) if base is not None else {}),
                **({RUN.time_base_eval: base.wall_time} if base is not None else {}),
                RUN.time_train: trained.wall_time,
                RUN.time_physics_train: trained.physics_time,
                RUN.time_learn: trained.learn_time,
                RUN.gradient_steps: trained.gradient_steps,
                RUN.frames: trained.frames,
                RUN.time_collect: trained.collect_time,
                RUN.time_eval: result.wall_time,
                RUN.time_graph: graph_s,
                **({RUN.time_startup: startup_s} if startup_s is not None else {}),
            },
            step=trained.frames,  # the end of the learning curves
        )
        tic, logged = time.perf_counter(), run.logging_time
        png = figures.reward_curve(trained.curves, run.artifact_dir / RUN.curve_figure, name)
        run.log_file(png)
        if cfg.sim.gif:
            run.log_file(record_grasp(make_eval_env, trained.actor, run.artifact_dir / RUN.grasp_gif, cfg.seed,
                                      progress=not cfg.quiet, camera=cfg.sim.camera))
        media_s = time.perf_counter() - tic - (run.logging_time - logged)
        torch.save(trained.actor.state_dict(), run.artifact_dir / RUN.policy_file)
        run.log_file(run.artifact_dir / RUN.policy_file)
        log_policy(run, trained.actor)
        run.describe(verdict(result, cfg.kg_prior.action_prior, cfg.env.name == "skill", cfg.budget.max_episode_steps))
        wall = time.perf_counter() - start  # one duration: the summary's, time/cell_s and the run's in MLflow
        logging_s = run.logging_time - streamed  # the rest of the logging, outside the training
        run.log_metrics({RUN.time_cell: wall, RUN.time_logging: logging_s, RUN.time_media: media_s},
                        step=trained.frames)
        outcome = CellOutcome(res, trained, result, run.run_id, wall, logging_s, base, graph_s, startup_s, media_s)
    print_summary(cfg, outcome)
    return outcome
