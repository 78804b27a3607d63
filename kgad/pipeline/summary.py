"""The console summary of a finished cell: its design, its evaluation, where the time went, a verdict."""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

from kgad.algos import EvalResult
from kgad.pipeline.config import Config

if TYPE_CHECKING:
    from kgad.pipeline.cell import CellOutcome


#: The success rate from which the summary calls a trained policy one that grasps.
SUCCEEDS_AT = 0.8


def verdict(ev: EvalResult, action_prior: bool, skill: bool = False, step_limit: int | None = None) -> str:
    """One line saying whether the trained policy does the task (success rate >= :data:`SUCCEEDS_AT`);
    where every attempt ran to ``step_limit`` control steps (``env=control``), it says the attempts
    were too short to finish a grasp, whatever the policy."""
    n = ev.grasps * max(1, len(ev.episode_rewards))
    attempts = f"{round(ev.success_rate * n)} of {n} evaluation attempts"
    prior = "the grasp strategy's choices" if skill else "base controller"
    who = f"the trained policy ({prior} + learned correction)" if action_prior else "the trained policy"
    if ev.success_rate >= SUCCEEDS_AT:
        return f"result: {who} SUCCEEDS: grasp, lift, move and place in {attempts}"
    text = f"result: {who} does NOT do the task: it succeeds in {attempts} (below {SUCCEEDS_AT:.0%})"
    if not skill and step_limit is not None and ev.steps >= n * step_limit:
        text += (f"; every attempt was cut off at budget.max_episode_steps={step_limit} control steps, too few "
                 f"for a grasp to finish (budget=smoke proves the loop, not the task)")
    return text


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
    skill = cfg.env.name == "skill"
    unit = "attempts" if skill else "frames"
    base_name = "the prior alone (the strategy's own choices" if skill else "base controller alone (action_prior"
    parts = out.graph_time + tr.wall_time + ev.wall_time + out.logging_time + out.media_time
    rest = out.wall_time - parts - (out.base.wall_time if out.base is not None else 0.0)
    lines += [
        f"evaluation: avg reward {ev.avg_reward:.3f} (std {ev.std_reward:.3f}) over {cfg.budget.eval_episodes} "
        f"episodes x {cfg.budget.eval_grasps} grasps (the config's reward, generic design-cost ranges) = "
        f"task {ev.task_reward:.3f} + design {ev.design_cost:.3f} + action {ev.action_cost:.3f}; "
        f"success rate {ev.success_rate:.2%}; lift rate {ev.lift_rate:.2%}; damage rate {ev.damage_rate:.2%}; "
        f"slip rate {ev.slip_rate:.2%}; mean peak force {ev.peak_force:.1f} N",
        *([f"{base_name}; the same attempts): avg reward {out.base.avg_reward:.3f}, "
           f"success rate {out.base.success_rate:.2%}, lift rate {out.base.lift_rate:.2%}; the policy "
           f"{'adds' if ev.avg_reward >= out.base.avg_reward else 'loses'} "
           f"{abs(ev.avg_reward - out.base.avg_reward):.3f} reward"] if out.base is not None else []),
        f"wall time {out.wall_time:.1f} s (the run's duration in MLflow, time/cell_s"
        f"{'' if out.startup_time is None else f'; imports and config before it {out.startup_time:.1f} s'}): "
        f"graph {out.graph_time:.1f} s, training {tr.wall_time:.1f} s ({tr.frames} {unit}; simulation "
        f"{tr.physics_time:.1f} s summed over {cfg.budget.train_workers} worker(s), learning {tr.learn_time:.1f} s), "
        f"evaluation {ev.wall_time:.1f} s ({ev.steps} {'attempts' if skill else 'steps'} on {ev.workers} "
        f"process(es), simulation {ev.physics_time:.1f} s summed over them)"
        f"{'' if out.base is None else f', the prior alone {out.base.wall_time:.1f} s'}, logging "
        f"{out.logging_time:.1f} s, figure and GIF {out.media_time:.1f} s, the rest {rest:.1f} s (envs, set-up)",
        verdict(ev, cfg.kg_prior.action_prior, skill, cfg.budget.max_episode_steps),
        f"MLflow run {out.run_id} in {cfg.tracking.uri} (experiment '{cfg.tracking.experiment}'); "
        f"open the UI with: {ui_command(cfg.tracking.uri)}",
    ]
    text = "\n".join(lines)
    print(text, flush=True)
    sys.stdout.flush()
    to_log_files(text)


def to_log_files(text: str) -> None:
    """``text`` into the job's log files too (Hydra's ``<job>.log``: the root logger's file
    handlers), not a second time on the console."""
    import logging

    record = logging.LogRecord("kgad.summary", logging.INFO, __file__, 0, text, None, None)
    for handler in logging.getLogger().handlers:
        if isinstance(handler, logging.FileHandler):
            handler.handle(record)
