"""MLflow tracking: a run per cell, FAILED with the error on a raise, batched metrics."""

from __future__ import annotations

import pytest
from mlflow.tracking import MlflowClient

from kgad.pipeline import identity
from kgad.tracking import store
from kgad.tracking.contract import RUN


def test_flatten_dots_nested_keys_and_keeps_lists_readable():
    flat = store.flatten({"a": {"b": 1, "c": {"d": None}}, "e": [1, 2]})
    assert flat == {"a.b": "1", "a.c.d": "None", "e": "[1, 2]"}


def test_config_hash_is_stable_and_sensitive():
    assert identity.config_hash("x: 1\n") == identity.config_hash("x: 1\n")
    assert identity.config_hash("x: 1\n") != identity.config_hash("x: 2\n")


def test_a_run_that_raises_ends_failed_with_the_error(tmp_path):
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    with pytest.raises(RuntimeError, match="boom"), store.cell_run(uri, "exp", "cell") as run:
        run.log_metrics({"m": 1.0})
        run_id = run.run_id
        raise RuntimeError("boom")
    got = MlflowClient(uri).get_run(run_id)
    assert got.info.status == "FAILED"
    assert "RuntimeError: boom" in got.data.tags["error"]
    assert got.data.metrics["m"] == 1.0  # what was logged before the crash is kept


def test_a_run_that_succeeds_ends_finished_with_a_batched_series(tmp_path):
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    with store.cell_run(uri, "exp", "cell") as run:
        run.log_series(("curve", float(i), i) for i in range(1500))  # more than one MLflow batch
        run_id = run.run_id
    client = MlflowClient(uri)
    assert client.get_run(run_id).info.status == "FINISHED"
    history = client.get_metric_history(run_id, "curve")
    assert len(history) == 1500 and history[-1].value == 1499.0


def test_a_run_shorter_than_one_system_metrics_interval_still_has_its_system_metrics(tmp_path):
    """MLflow's monitor logs only after a whole sampling interval (10 s): a cell that ends sooner,
    a smoke cell on a fast machine, must still get its system/* sample."""
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    with store.cell_run(uri, "exp", "cell") as run:
        run_id = run.run_id
    metrics = MlflowClient(uri).get_run(run_id).data.metrics
    assert "system/cpu_utilization_percentage" in metrics and "system/system_memory_usage_megabytes" in metrics


def test_the_run_contract_names_the_metrics_the_evaluation_logs():
    from kgad.algos.evaluation import EvalResult

    logged = EvalResult(avg_reward=1.0, std_reward=0.0, success_rate=1.0, lift_rate=1.0).metrics()
    assert {RUN.objective, RUN.success_rate} <= set(logged)
    # every name of the contract is its own: no two fields share a tag, metric or file name
    names = list(vars(RUN).values())
    assert len(names) == len(set(names))


def test_a_writer_waits_for_a_sqlite_store_locked_by_another_for_longer_than_sqlites_default(tmp_path):
    """A store locked by another writer for a few seconds failed the cell ("database is locked")."""
    import sqlite3
    import threading
    import time

    from kgad.tracking import store

    client, exp = store.open_experiment(f"sqlite:///{tmp_path}/m.db", "x")
    run = client.create_run(exp)
    locked = threading.Event()

    def hold() -> None:
        con = sqlite3.connect(tmp_path / "m.db", isolation_level=None)
        con.execute("BEGIN EXCLUSIVE")
        locked.set()
        time.sleep(6.5)  # Python's sqlite3 gives up after 5 s
        con.execute("COMMIT")
        con.close()

    holder = threading.Thread(target=hold)
    holder.start()
    locked.wait()
    tic = time.monotonic()
    client.set_tag(run.info.run_id, "written", "after the lock")
    assert time.monotonic() - tic > 5.0  # it waited, and did not fail
    holder.join()
    assert client.get_run(run.info.run_id).data.tags["written"] == "after the lock"
