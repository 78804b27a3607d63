"""A logged policy can be used: ``python -m kgad.replay`` reproduces its run's evaluation on the
run's own design, scores it on another, and the policy loads as an MLflow model (pyfunc too)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import torch
from mlflow.tracking import MlflowClient

from kgad.replay import ReplayError, replay
from kgad.tracking.contract import RUN

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    """One smoke cell (floating gripper, the cube with the graph), its store and run."""
    tmp = tmp_path_factory.mktemp("replay")
    uri = f"sqlite:///{tmp}/mlflow.db"
    proc = subprocess.run([sys.executable, "-m", "kgad.run", "budget=smoke", "quiet=true", "task=cube",
                           "sim.arm=floating", "sim.gif=false", f"tracking.uri={uri}", "tracking.experiment=replay",
                           f"hydra.run.dir={tmp}/run"], capture_output=True, text=True, timeout=600, cwd=tmp)
    assert proc.returncode == 0, proc.stderr[-3000:]
    client = MlflowClient(uri)
    (run,) = client.search_runs([client.get_experiment_by_name("replay").experiment_id])
    return uri, run


def test_replaying_a_run_on_its_own_design_reproduces_its_evaluation(logged):
    uri, run = logged
    report = replay(run.info.run_id, [], uri)
    evaluated = {k: v for k, v in run.data.metrics.items() if k.startswith(f"{RUN.eval_prefix}/")}
    assert evaluated and {k: report[k] for k in evaluated} == evaluated  # bit for bit: same policy, same attempts


def test_replaying_on_another_design_scores_that_design(logged, tmp_path):
    uri, run = logged
    report = replay(run.info.run_id, ["design.force=70", "design.length=0.08"], uri, attempts=3,
                    gif=tmp_path / "g.gif")
    assert report["attempts"] == 3 and report["design"]["force"] == 70.0 and report["design"]["length"] == 0.08
    assert report["sources"]["force"] == "override" and (tmp_path / "g.gif").stat().st_size > 10_000
    with pytest.raises(Exception, match=r"design.force: force=5 N is below the feasible range"):
        replay(run.info.run_id, ["design.force=5"], uri, attempts=1)
    with pytest.raises(ReplayError, match="design.forse"):
        replay(run.info.run_id, ["design.forse=5"], uri, attempts=1)


def test_the_policy_is_an_mlflow_model_that_pyfunc_loads_with_its_signature(logged):
    import mlflow
    import mlflow.pytorch

    uri, run = logged
    mlflow.set_tracking_uri(uri)
    model_id = run.data.tags[RUN.policy_model]
    model = MlflowClient(uri).get_logged_model(model_id)
    assert model.source_run_id == run.info.run_id and model.name == RUN.policy_model_name
    obs = np.random.default_rng(0).normal(size=(5, 15)).astype(np.float32)
    with torch.no_grad():
        direct = mlflow.pytorch.load_model(f"models:/{model_id}")(torch.as_tensor(obs)).numpy()
    pyfunc = mlflow.pyfunc.load_model(f"models:/{model_id}")
    (spec,) = pyfunc.metadata.get_input_schema().inputs  # one float32 tensor of 15 observations per row
    assert spec.type == np.dtype("float32") and spec.shape == (-1, 15)
    predicted = np.asarray(pyfunc.predict(obs))
    assert predicted.shape == (5, 4) and np.array_equal(predicted, direct) and np.all(np.abs(direct) <= 1)
    mlflow.set_tracking_uri(None)


def test_a_run_without_a_policy_model_is_refused_naming_why(logged):
    uri, run = logged
    client = MlflowClient(uri)
    bare = client.create_run(run.info.experiment_id)
    client.log_artifact(bare.info.run_id, client.download_artifacts(run.info.run_id, RUN.config_file))
    with pytest.raises(ReplayError, match=f"no logged policy model \\(tag {RUN.policy_model}\\)"):
        replay(bare.info.run_id, [], uri)
    proc = subprocess.run([sys.executable, "-m", "kgad.replay", "no-such-run", "--tracking-uri", uri],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "no run 'no-such-run'" in proc.stderr, proc.stderr[-2000:]


def test_the_run_lists_its_policy_among_its_logged_models(logged):
    uri, run = logged
    outputs = MlflowClient(uri).get_run(run.info.run_id).outputs
    assert [m.model_id for m in outputs.model_outputs] == [run.data.tags[RUN.policy_model]]


def test_the_per_attempt_rows_are_the_evaluations_attempts(logged, tmp_path):
    """A row per evaluated attempt: their successes and rewards are the evaluation's, and each
    names what the policy saw and chose (the object's yaw to the jaws, the skill env's choices)."""
    import csv
    import math

    from kgad.envs.skill import CHOICES

    uri, run = logged
    report = replay(run.info.run_id, [], uri, per_attempt=tmp_path / "rows.csv")
    with open(report["per_attempt"]) as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == report["attempts"] and len({r["seed"] for r in rows}) == len(rows)
    successes = sum(r["success"] == "True" for r in rows)
    assert successes == pytest.approx(report[f"{RUN.eval_prefix}/success_rate"] * len(rows))
    assert np.mean([float(r["reward"]) for r in rows]) == pytest.approx(report[RUN.grasp_reward])
    assert all(abs(float(r["object_yaw_to_jaws"])) <= math.pi for r in rows)
    assert {f"choice_{c}" for c in CHOICES} <= set(rows[0])
