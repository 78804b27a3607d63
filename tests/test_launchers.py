"""Launchers for more cores and clusters (Hydra plugins): a sweep under submitit's local launcher
(the same code path as SLURM's) and under a local Ray cluster records every cell once, as a
child of its parent run, and leaves no state in the home folder. The SLURM config composes."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from mlflow.tracking import MlflowClient

from kgad.pipeline.config import compose_dict
from kgad.tracking.contract import RUN

#: these tests run many processes on the machine's cores: `make test` runs them alone, after the rest
pytestmark = pytest.mark.serial

LAUNCHERS = {
    "submitit_local": ["hydra/launcher=submitit_local"],
    # 2 logical CPUs, a cell on each: both cells at once
    "ray_local": ["hydra/launcher=ray_local", "hydra.launcher.ray.init.num_cpus=2",
                  "hydra.launcher.ray.remote.num_cpus=1"],
}


@pytest.mark.slow
@pytest.mark.parametrize("launcher", sorted(LAUNCHERS))
def test_a_sweep_under_a_cluster_launcher_records_every_cell_once_under_its_parent(tmp_path, launcher):
    home = tmp_path / "home"
    home.mkdir()
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    args = [sys.executable, "-m", "kgad.run", "-m", "seed=1,2", "budget=smoke", "sim.gif=false", "quiet=true",
            f"tracking.uri={uri}", "tracking.experiment=launched", f"hydra.sweep.dir={tmp_path}/multirun",
            *LAUNCHERS[launcher]]
    done = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=900,
                          env={**os.environ, "HOME": str(home)})
    assert done.returncode == 0, done.stderr[-3000:]
    client = MlflowClient(uri)
    exp = client.get_experiment_by_name("launched")
    found = client.search_runs([exp.experiment_id])
    (parent,) = [r for r in found if RUN.sweep in r.data.tags]
    cells = [r for r in found if RUN.sweep not in r.data.tags]
    assert sorted(int(r.data.tags["seed"]) for r in cells) == [1, 2]
    assert {r.info.status for r in found} == {"FINISHED"}
    assert {r.data.tags[RUN.parent] for r in cells} == {parent.info.run_id}
    assert parent.data.metrics["sweep/done"] == 2
    assert not (home / ".ray").exists()  # Ray's token went to the sweep's folder


def test_the_slurm_launcher_composes_with_a_core_per_collector_process():
    cfg = compose_dict("hydra/launcher=slurm", "budget=paper", return_hydra_config=True)
    assert cfg.hydra.launcher._target_.endswith("SlurmLauncher")
    assert cfg.hydra.launcher.cpus_per_task == cfg.budget.train_workers == 2


def test_the_default_sweep_launcher_runs_as_many_cells_as_the_cores_hold(monkeypatch):
    from kgad.pipeline.config import parallel_cells

    monkeypatch.setattr("os.sched_getaffinity", lambda pid: set(range(8)))
    assert (parallel_cells(1), parallel_cells(2), parallel_cells(3), parallel_cells(16)) == (8, 4, 2, 1)
    cfg = compose_dict("budget=paper", return_hydra_config=True)
    assert cfg.hydra.launcher._target_.endswith("JoblibLauncher")
    assert cfg.hydra.launcher.n_jobs == 4  # 8 cores, 2 collector processes per paper cell
