"""Use a trained policy: ``python -m kgad.replay RUN_ID [key=value ...] [--attempts N] [--gif PATH] [--per-attempt CSV]``.

Loads a cell's run from the tracking store: its config (``config.yaml``) and its policy (the run's
MLflow logged model, tag ``kgad.policy_model``: ``observation -> action``), resolves the design
again (``key=value`` overrides of the run's config values first, e.g. ``design.force=30`` for
another design or ``sim.arm=floating``), builds the cell's evaluation environment and scores the
policy with the one yardstick. By default it repeats the run's own evaluation protocol (its
``budget.eval_episodes x eval_grasps`` attempts from its seed), so on the run's own design it
reproduces the run's ``eval/*`` figures; ``--attempts N`` scores N attempts from the same seed
instead. ``--gif PATH`` records one evaluation attempt; ``--per-attempt CSV`` runs the same
attempts again in one process and writes a row per attempt (its seed, the observation's named
components, the skill env's choices, the outcome: where the policy fails). Progress goes to stderr; the last stdout
line is JSON (the evaluation's metrics, the design and where it came from).

Exit codes: 0 done, 2 a run, model or override that cannot be used (named in the message).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

from kgad.pipeline.config import USAGE_ERROR, Config
from kgad.tracking.uri import DEFAULT_URI


class ReplayError(Exception):
    """A run, model or override that cannot be replayed; the message says which and why."""


def load_config(client: Any, run_id: str, overrides: list[str]) -> Config:
    """The run's logged config with ``overrides`` (``key=value`` of its values) applied, typed."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    from kgad.pipeline.config import ConfigError, check, compose_dict, typed
    from kgad.tracking.contract import RUN

    with tempfile.TemporaryDirectory(prefix="kgad-replay-") as tmp:
        try:
            logged = OmegaConf.load(client.download_artifacts(run_id, RUN.config_file, tmp))
        except Exception as err:  # noqa: BLE001 - MLflow raises several kinds for a missing artifact
            raise ReplayError(f"run {run_id} has no readable config.yaml ({err})") from None
    # the schema of the run's own groups (a learner's hyperparameters differ by family), then its values
    base = compose_dict(f"algo={logged.algo.name}", f"env={logged.env.name}")
    try:
        merged = OmegaConf.merge(base, logged, OmegaConf.from_dotlist(overrides))
        cfg = typed(merged)  # type: ignore[arg-type]
        check(cfg)
    except (OmegaConfBaseException, ConfigError) as err:
        raise ReplayError(f"the overrides {' '.join(overrides) or '(none)'} do not apply to run {run_id}: {err}") \
            from None
    return cfg


def load_policy(client: Any, run: Any) -> Any:
    """The run's logged policy model (``mlflow.pytorch``), as a plain ``obs -> action`` callable."""
    import mlflow.pytorch

    from kgad.algos.evaluation import NetAction
    from kgad.tracking.contract import RUN

    model_id = run.data.tags.get(RUN.policy_model)
    if not model_id:
        raise ReplayError(f"run {run.info.run_id} has no logged policy model (tag {RUN.policy_model}): it was "
                          f"logged before cells logged their policies as MLflow models, or it was imported from "
                          f"an archive, which carries no policies")
    from mlflow.exceptions import MlflowException

    try:
        return NetAction(mlflow.pytorch.load_model(f"models:/{model_id}"))
    except (MlflowException, OSError) as err:
        raise ReplayError(f"run {run.info.run_id}'s policy model {model_id} cannot be loaded: {err}") from None


def replay(run_id: str, overrides: list[str], uri: str = DEFAULT_URI, attempts: int | None = None,
           gif: Path | None = None, per_attempt: Path | None = None) -> dict[str, Any]:
    """Evaluate the run's policy (see the module's text); returns its metrics and design."""
    import mlflow
    from mlflow.tracking import MlflowClient

    from kgad.tracking.uri import check_tracking_uri

    check_tracking_uri(uri)
    previous = mlflow.get_tracking_uri()
    mlflow.set_tracking_uri(uri)  # models:/ URIs resolve against the current store
    try:
        return _replay(MlflowClient(uri), run_id, overrides, attempts, gif, per_attempt)
    finally:
        mlflow.set_tracking_uri(previous)


def _replay(client: Any, run_id: str, overrides: list[str], attempts: int | None, gif: Path | None,
            per_attempt: Path | None) -> dict[str, Any]:
    """:func:`replay` once the store is the current one."""
    from mlflow.exceptions import MlflowException

    from kgad.algos import evaluate
    from kgad.algos.evaluation import attempt_rows, eval_seeds
    from kgad.pipeline.cell import record_grasp
    from kgad.pipeline.envs import CellEnvs
    from kgad.pipeline.resolve import resolve_cell
    from kgad.tracking.contract import RUN

    try:
        run = client.get_run(run_id)
    except MlflowException:
        raise ReplayError(f"no run {run_id!r} in {client.tracking_uri}") from None
    cfg = load_config(client, run_id, overrides)
    policy = load_policy(client, run)
    res = resolve_cell(cfg)
    envs = CellEnvs.build(cfg, res)
    episodes, grasps = (1, attempts) if attempts else (cfg.budget.eval_episodes, cfg.budget.eval_grasps)
    print(f"kgad.replay: run {run_id} ({run.info.run_name}) on {cfg.task.name}: {episodes} x {grasps} attempts",
          file=sys.stderr, flush=True)
    result = evaluate(envs.make_eval, policy, episodes=episodes, grasps=grasps, seed=cfg.seed,
                      workers=cfg.budget.eval_workers)
    report: dict[str, Any] = {"run_id": run_id, "attempts": episodes * grasps, **result.metrics(RUN.eval_prefix),
                              "design": res.design.as_dict(), "sources": dict(res.sources)}
    if per_attempt is not None:  # the same attempts again, one process, a row each
        report["per_attempt"] = str(write_rows(
            attempt_rows(envs.make_eval, policy, eval_seeds(cfg.seed, episodes * grasps)), per_attempt))
    if gif is not None:
        report["gif"] = str(record_grasp(envs.make_eval, policy, gif, cfg.seed, progress=True, camera=cfg.sim.camera))
    print(f"kgad.replay: success {result.success_rate:.1%}, grasp reward {report[RUN.grasp_reward]:.3f}, "
          f"design {res.design.as_dict()}", file=sys.stderr, flush=True)
    return report


def write_rows(rows: list[dict[str, Any]], path: Path) -> Path:
    """``rows`` as a CSV file at ``path`` (its folder made), a column per key of the first row."""
    import csv

    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]) if rows else ["seed"])
        writer.writeheader()
        writer.writerows(rows)
    return path


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m kgad.replay", description=__doc__.split("\n\n")[1],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_id", help="the MLflow run of a cell (its summary prints it)")
    parser.add_argument("overrides", nargs="*", help="key=value of the run's config, e.g. design.force=30")
    parser.add_argument("--attempts", type=int, help="score this many attempts (default: the run's protocol)")
    parser.add_argument("--gif", type=Path, help="record one evaluation attempt as a GIF here")
    parser.add_argument("--per-attempt", type=Path, metavar="CSV",
                        help="also write each attempt's observation, choices and outcome here (a row each)")
    parser.add_argument("--tracking-uri", default=DEFAULT_URI, help=f"the tracking store (default {DEFAULT_URI})")
    args = parser.parse_args(argv)
    if args.attempts is not None and args.attempts < 1:
        parser.error(f"--attempts={args.attempts} is not allowed: it must be an integer >= 1")
    from kgad.design import DesignError
    from kgad.tracking.uri import StoreError

    try:
        report = replay(args.run_id, args.overrides, args.tracking_uri, args.attempts, args.gif, args.per_attempt)
    except (ReplayError, DesignError, StoreError) as err:
        print(f"kgad.replay: error: {err}", file=sys.stderr)
        return USAGE_ERROR
    print(json.dumps(report, sort_keys=True, default=str, allow_nan=False), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
