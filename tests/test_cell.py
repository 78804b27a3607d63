"""End to end: a smoke cell from the command line to a FINISHED MLflow run; failures are FAILED runs."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from kgad.tracking.contract import RUN

#: multiruns that use the machine's cores: `make test` runs them alone, after the rest
pytestmark = [pytest.mark.slow, pytest.mark.serial]


def run_cli(tmp_path: Path, *overrides: str, multirun: bool = False) -> subprocess.CompletedProcess[str]:
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    args = [sys.executable, "-m", "kgad.run", *(["-m"] if multirun else [])]
    args += [
        "budget=smoke",
        "quiet=true",
        f"tracking.uri={uri}",
        "tracking.experiment=test",
        f"hydra.run.dir={tmp_path}/run",
        f"hydra.sweep.dir={tmp_path}/multirun",
        *overrides,
    ]
    (tmp_path / "tmp").mkdir(exist_ok=True)  # the cell's temporary files, to check they are removed
    env = {**os.environ, "TMPDIR": str(tmp_path / "tmp")}
    return subprocess.run(args, capture_output=True, text=True, timeout=600, cwd=tmp_path, env=env)


def runs(tmp_path: Path) -> list:
    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    exp = client.get_experiment_by_name("test")
    assert exp is not None, "no experiment was created"
    cells = [r for r in client.search_runs([exp.experiment_id]) if RUN.sweep not in r.data.tags]  # no parents
    return sorted(cells, key=lambda r: r.info.start_time)


def test_smoke_cell_leaves_a_finished_run_with_eval_reward(tmp_path):
    proc = run_cli(tmp_path, "task=cube", "parameter=force", "parameter.bin=4", "budget.eval_every=16",
                   "budget.curve_grasps=2")
    assert proc.returncode == 0, proc.stderr[-3000:]
    (run,) = runs(tmp_path)
    assert run.info.status == "FINISHED"
    assert "eval/avg_reward" in run.data.metrics and "eval/success_rate" in run.data.metrics
    # learning curves: the untrained policy (0), a curve evaluation at 16 attempts, the final
    # evaluation at the end (32)
    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    for name in ("eval/success_rate", "eval/grasp_reward"):
        assert [m.step for m in client.get_metric_history(run.info.run_id, name)] == [0, 16, 32]
    assert [m.step for m in client.get_metric_history(run.info.run_id, "train/frames")] == [32]
    assert run.data.metrics["train/frames"] == 32 and run.data.tags["env"] == "skill"
    tags = run.data.tags
    assert (tags["task"], tags["algo"], tags["parameter"], tags["kg_prior"], tags["bin"]) == (
        "cube", "ppo", "force", "on", "4",
    )
    assert len(tags["config_hash"]) == 16 and tags["git_commit"]
    from kgad.kg.graph import graph_digest

    assert tags["graph_hash"] == graph_digest()
    assert run.data.params["algo.lr"] == "0.005"
    artifacts = {a.path for a in client.list_artifacts(run.info.run_id)}
    assert {"config.yaml", "design.json", "reward_curve.png"} <= artifacts
    assert "MLflow run" in proc.stdout and run.info.run_id in proc.stdout
    assert "force law" in proc.stdout  # the binding constraint is reported
    # the artifacts live beside the store (not in ./mlruns of the working folder), and the
    # run's temporary artifact folder is gone
    assert run.info.artifact_uri.startswith((tmp_path / "mlflow-artifacts" / "test").as_uri())
    assert not (tmp_path / "mlruns").exists()
    assert not list((tmp_path / "tmp").glob("kgad-artifacts-*"))
    # one duration: the run's in MLflow is time/cell_s (and the summary's), itemised below it
    m = run.data.metrics
    assert abs((run.info.end_time - run.info.start_time) / 1000 - m["time/cell_s"]) < 1.0
    assert f"wall time {m['time/cell_s']:.1f} s (the run's duration in MLflow" in proc.stdout
    parts = sum(m[k] for k in ("time/graph_s", "time/train_s", "time/eval_s", "time/base_eval_s", "time/logging_s",
                               "time/media_s"))
    assert 0 < parts <= m["time/cell_s"] and m["time/startup_s"] > 0
    # MLflow the way its users expect: its own context tags, the verdict as the description, a
    # name that starts with what sweeps vary, no "None" tags, result params only, system metrics
    assert tags["mlflow.user"] and tags["git_commit"].startswith(tags["mlflow.source.git.commit"])  # ours: +dirty
    assert tags["mlflow.note.content"].startswith("result: the trained policy") and tags["mlflow.note.content"] in proc.stdout
    assert run.info.run_name.startswith("kgon-cube-force-bin4-s0")
    assert "None" not in tags.values() and "swept_value" not in tags
    assert not [k for k in run.data.params if k.split(".")[0] in ("tracking", "quiet", "resume")]
    assert "system/cpu_utilization_percentage" in run.data.metrics
    # the summary is in the job's log file too
    assert "result: the trained policy" in (tmp_path / "run" / "run.log").read_text()


def test_refused_value_exits_nonzero_and_leaves_a_failed_run_with_the_error(tmp_path):
    proc = run_cli(tmp_path, "task=egg", "parameter=force", "parameter.value=30")
    assert proc.returncode != 0
    assert "force=30" in proc.stderr and "damage" in proc.stderr.lower()
    (run,) = runs(tmp_path)
    assert run.info.status == "FAILED"
    assert "force=30" in run.data.tags["error"]


def test_multirun_goes_on_after_a_failed_job(tmp_path):
    # one cell after the other (the default launcher may run both at once)
    proc = run_cli(tmp_path, "task=egg", "parameter=force", "parameter.value=30,5", "hydra/launcher=basic",
                   multirun=True)
    assert proc.returncode != 0  # the sweep reports its failed job ...
    first, second = runs(tmp_path)
    assert first.info.status == "FAILED"
    assert second.info.status == "FINISHED"  # ... but the next job still ran
    assert float(second.data.tags["value"]) == 5.0


def test_sweep_written_back_guides_the_next_cell(tmp_path, compose_cfg):
    """Closed loop of the paper's section 3.6: a force sweep's optimum goes into the graph and the
    next kg_prior=on cell starts from it."""
    import json
    import shutil

    from kgad.kg.graph import DEFAULT_PATH

    graph = tmp_path / "graph"
    shutil.copytree(DEFAULT_PATH, graph)
    proc = run_cli(tmp_path, "task=gear", "parameter=force", "parameter.bin=1,5,8", f"kg_prior.graph={graph}",
                   multirun=True)
    assert proc.returncode == 0, proc.stderr[-3000:]
    sweep = runs(tmp_path)
    assert [r.info.status for r in sweep] == ["FINISHED"] * 3
    assert {r.data.metrics["train/frames"] for r in sweep} == {32.0}
    best = max(sweep, key=lambda r: r.data.metrics["eval/avg_reward"])
    update = subprocess.run(
        [sys.executable, "-m", "kgad.reports.writeback", "--from-mlflow", "test",
         "--tracking-uri", f"sqlite:///{tmp_path}/mlflow.db", "--graph", str(graph)],
        capture_output=True, text=True, timeout=300,
    )
    # smoke cells are no evidence at the default threshold (the paper's budget) ...
    assert update.returncode == 1 and "trained 32..32 frames, fewer than the 40960 required" in update.stderr
    update = subprocess.run(  # ... but are when the threshold is lowered to them
        [sys.executable, "-m", "kgad.reports.writeback", "--from-mlflow", "test", "--min-frames", "32",
         "--tracking-uri", f"sqlite:///{tmp_path}/mlflow.db", "--graph", str(graph)],
        capture_output=True, text=True, timeout=300,
    )
    assert update.returncode == 0, update.stderr[-3000:]
    (added,) = json.loads(update.stdout.strip().splitlines()[-1])["added"]
    assert added["runs"] == [best.info.run_id] and added["optimal_value"] == float(best.data.tags["value"])
    proc = run_cli(tmp_path, "task=gear", "parameter=length", f"kg_prior.graph={graph}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    last = runs(tmp_path)[-1]
    design = json.loads(
        (Path(MlflowClient(f"sqlite:///{tmp_path}/mlflow.db").download_artifacts(last.info.run_id, "design.json", str(tmp_path)))).read_text()
    )
    assert design["sources"]["force"].startswith("graph experience kgad:Experience_Gear_force_")
    assert last.data.tags["graph_hash"] != sweep[0].data.tags["graph_hash"]  # the graph has learnt
    assert design["design"]["force"] == pytest.approx(added["optimal_value"])
    # an ablation turns experience off: the cell resolves what the sweep's cells resolved (the
    # resolution alone, in this process: the cell above already ran the loop end to end)
    from kgad.kg import load_graph, recommendation
    from kgad.pipeline.config import typed
    from kgad.pipeline.identity import tags_of
    from kgad.pipeline.resolve import resolve_cell

    cfg = typed(compose_cfg("task=gear", "parameter=length", f"kg_prior.graph={graph}", "kg_prior.experience=false"))
    assert tags_of(cfg)["experience"] is False
    rules = recommendation(load_graph(graph), "Gear", use_experience=False).design.force
    assert rules != pytest.approx(added["optimal_value"])
    assert resolve_cell(cfg).design.force == pytest.approx(rules)


# TD3's and DDPG's cells run the same off-policy path as SAC's (their losses are checked on the
# point mass in test_learners): only `make test-full` runs them, to keep `make test` short.
@pytest.mark.parametrize("algo", ["sac", pytest.param("td3", marks=pytest.mark.full),
                                  pytest.param("ddpg", marks=pytest.mark.full)])
def test_a_smoke_cell_of_each_off_policy_learner_finishes(tmp_path, algo):
    proc = run_cli(tmp_path, "task=gear", f"algo={algo}", "algo.init_random_frames=16", "algo.batch_size=16",
                   "sim.arm=floating", "sim.gif=false")
    assert proc.returncode == 0, proc.stderr[-3000:]
    (run,) = runs(tmp_path)
    assert run.info.status == "FINISHED" and run.data.tags["algo"] == algo
    assert "eval/success_rate" in run.data.metrics and "train/loss_critic" in run.data.metrics
