"""The tracking server for several machines: MLflow over PostgreSQL (kgad.tracking.server). Writers that
start together and a 2-worker sweep record every run and every artifact on it.

The slow tests need PostgreSQL's server programs (Debian: ``apt-get install postgresql``); they
are skipped without them, except where ``KGAD_REQUIRE_POSTGRES=1`` (CI installs PostgreSQL and
sets it), where a missing PostgreSQL fails them."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient
from test_sweeps import WRITER, free_port

from kgad.tracking.contract import RUN
from kgad.tracking.server import Server, ServerError, mlflow_command, pg_bindir, running

#: these tests run many processes on the machine's cores: `make test` runs them alone, after the rest
pytestmark = pytest.mark.serial


def test_the_server_listens_on_this_machine_only_and_keeps_the_password_off_its_command_line(tmp_path):
    server = Server(root=tmp_path)
    cmd = mlflow_command(server)
    assert cmd[cmd.index("--host") + 1] == "127.0.0.1"
    backend = cmd[cmd.index("--backend-store-uri") + 1]
    assert backend.startswith("postgresql+psycopg2://kgad@127.0.0.1:")  # a role, no ':password'
    assert cmd[cmd.index("--artifacts-destination") + 1] == (tmp_path / "artifacts").as_uri()


@pytest.fixture(scope="module")
def server(tmp_path_factory) -> Iterator[Server]:
    try:
        pg_bindir()
    except ServerError as err:
        if os.environ.get("KGAD_REQUIRE_POSTGRES") == "1":
            raise
        pytest.skip(str(err))
    # started by root, PostgreSQL runs as another account, which cannot enter pytest's root-only folders
    state = Path(tempfile.mkdtemp(prefix="kgad-server-")) if os.geteuid() == 0 else tmp_path_factory.mktemp("server")
    state.chmod(0o755)
    srv = Server(root=state / "state", port=free_port(), pg_port=free_port(), workers=1)
    try:
        with running(srv):
            yield srv
    finally:
        shutil.rmtree(state, ignore_errors=True)


def test_a_server_folder_postgres_cannot_reach_is_refused_with_what_to_do(tmp_path):
    if os.geteuid() != 0:
        pytest.skip("only root hands the cluster to another account")
    try:
        pg_bindir()
    except ServerError as err:
        pytest.skip(str(err))
    with pytest.raises(ServerError, match=r"cannot reach .*: a folder above it is closed to other accounts"):
        with running(Server(root=tmp_path / "state", port=free_port(), pg_port=free_port())):
            pass


@pytest.mark.slow
def test_four_writers_starting_together_on_the_server_all_record_their_runs(server):
    start = f"{time.time() + 8:.3f}"
    procs = [subprocess.Popen([sys.executable, "-c", WRITER, server.uri, start], stderr=subprocess.PIPE, text=True,
                              env={**os.environ, "PYTHONWARNINGS": "ignore"}) for _ in range(4)]
    errors = [p.communicate(timeout=180)[1] for p in procs]
    assert [p.returncode for p in procs] == [0] * 4, "\n".join(e[-1500:] for e in errors)
    client = MlflowClient(server.uri)
    exp = client.get_experiment_by_name("together")
    runs = client.search_runs([exp.experiment_id])
    assert len(runs) == 4 and {r.info.status for r in runs} == {"FINISHED"}


@pytest.mark.slow
def test_a_two_worker_sweep_on_the_server_records_every_run_and_artifact(server, tmp_path):
    args = [sys.executable, "-m", "kgad.run", "-m", "seed=1,2", "budget=smoke", "sim.gif=false", "quiet=true",
            "tracking=server", f"tracking.uri={server.uri}", "tracking.experiment=on_server",
            "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", f"hydra.sweep.dir={tmp_path}/multirun"]
    done = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    client = MlflowClient(server.uri)
    exp = client.get_experiment_by_name("on_server")
    found = client.search_runs([exp.experiment_id])
    cells = [r for r in found if RUN.sweep not in r.data.tags]
    assert sorted(int(r.data.tags["seed"]) for r in cells) == [1, 2]
    assert {r.info.status for r in found} == {"FINISHED"}  # the cells and their sweep's parent run
    for run in cells:
        names = {a.path for a in client.list_artifacts(run.info.run_id)}
        assert {"config.yaml", "design.json", "policy.pt", "eval_reward.json"} <= names
        assert "eval/avg_reward" in run.data.metrics
        # the artifacts lie in the server's artifact root, not in the folder the cell ran in
        assert list(Path(server.artifacts).rglob(f"{run.info.run_id}/artifacts/policy.pt"))
    assert not (tmp_path / "mlruns").exists() and not (tmp_path / "mlflow.db").exists()
