"""A bundle of logged runs round-trips: exported from one store and imported into a fresh one, the
runs keep their status, tags, params, metric histories, text artifacts and nesting, build the same
table, and importing again adds nothing."""

from __future__ import annotations

import json

import mlflow
import pytest
from mlflow.tracking import MlflowClient

from kgad.reports.tables import markdown, rows
from kgad.tracking.archive import (
    ARCHIVED_ID,
    LEFT_OUT_FILE,
    export_runs,
    import_runs,
    main,
    read_bundle,
    write_bundle,
)
from kgad.tracking.contract import RUN


def cell(client: MlflowClient, exp: str, parent: str, seed: int, status: str = "FINISHED") -> str:
    run = client.create_run(exp, run_name=f"cell-{seed}", tags={
        RUN.task: "egg", RUN.algo: "ppo", RUN.kg_prior: "on", RUN.budget: "paper", RUN.parameter: "length",
        RUN.value: "0.041", RUN.mechanisms: "bounds", RUN.seed: str(seed), RUN.parent: parent,
        RUN.config_hash: f"hash{seed}"})
    rid = run.info.run_id
    client.log_param(rid, "algo.lr", "0.0003")
    for step in (0, 8192, 16384):  # a learning curve: three points of one metric
        client.log_metric(rid, "eval/curve_success_rate", step / 16384 * seed / 3, step=step)
    client.log_metric(rid, RUN.success_rate, seed / 4)
    client.log_text(rid, "task: egg\n", RUN.config_file)
    client.log_text(rid, "\x00binary", "policy.bin")  # not a text artifact: named, not carried
    client.set_terminated(rid, status)
    return rid


@pytest.fixture
def source(tmp_path):
    uri = f"sqlite:///{tmp_path}/a.db"
    client = MlflowClient(tracking_uri=uri)
    exp = client.create_experiment("mechanisms", artifact_location=(tmp_path / "artifacts").as_uri())
    parent = client.create_run(exp, run_name="sweep", tags={RUN.sweep: "1"}).info.run_id
    for seed in (1, 2):
        cell(client, exp, parent, seed)
    cell(client, exp, parent, 3, status="KILLED")
    client.set_terminated(parent, "FINISHED")
    yield uri
    mlflow.set_tracking_uri(None)


def test_a_bundle_recreates_the_runs_and_their_table_in_a_fresh_store(source, tmp_path):
    bundle = tmp_path / "mechanisms.jsonl"
    write_bundle(export_runs(source, "mechanisms"), bundle)
    target = f"sqlite:///{tmp_path}/b.db"
    assert import_runs(read_bundle(bundle), target, "mechanisms") == {"added": 4, "skipped": 0}

    client = MlflowClient(tracking_uri=target)
    exp = client.get_experiment_by_name("mechanisms").experiment_id
    runs = {r.info.run_name: r for r in client.search_runs([exp])}
    assert sorted(runs) == ["cell-1", "cell-2", "cell-3", "sweep"]
    assert runs["cell-3"].info.status == "KILLED" and runs["cell-1"].info.status == "FINISHED"
    for name in ("cell-1", "cell-2", "cell-3"):  # nested under the parent's new id
        assert runs[name].data.tags[RUN.parent] == runs["sweep"].info.run_id
    curve = client.get_metric_history(runs["cell-2"].info.run_id, "eval/curve_success_rate")
    assert [(m.step, round(m.value, 6)) for m in curve] == [(0, 0.0), (8192, round(1 / 3, 6)), (16384, round(2 / 3, 6))]
    assert runs["cell-1"].data.params["algo.lr"] == "0.0003"
    listed = [a.path for a in client.list_artifacts(runs["cell-1"].info.run_id)]
    assert listed == [LEFT_OUT_FILE.split("/")[0], RUN.config_file]  # policy.bin stayed behind, named
    assert markdown(rows(target, "mechanisms")) == markdown(rows(source, "mechanisms"))

    record = read_bundle(bundle)[1]
    assert record["artifacts_left_out"] == ["policy.bin"]


def test_export_import_export_writes_the_same_bundle_byte_for_byte(source, tmp_path):
    first, second = tmp_path / "first.jsonl", tmp_path / "second.jsonl"
    write_bundle(export_runs(source, "mechanisms"), first)
    target = f"sqlite:///{tmp_path}/b.db"
    import_runs(read_bundle(first), target, "mechanisms")
    write_bundle(export_runs(target, "mechanisms"), second)
    assert second.read_bytes() == first.read_bytes()
    assert all(r["artifacts_left_out"] == ["policy.bin"] for r in read_bundle(second) if r["run_name"] != "sweep")


def test_importing_twice_or_into_the_source_store_adds_nothing(source, tmp_path):
    records = export_runs(source, "mechanisms")
    assert import_runs(records, source, "mechanisms") == {"added": 0, "skipped": 4}
    target = f"sqlite:///{tmp_path}/b.db"
    import_runs(records, target, "mechanisms")
    assert import_runs(records, target, "mechanisms") == {"added": 0, "skipped": 4}
    again = export_runs(target, "mechanisms")  # a re-export names the original ids, not the new ones
    assert sorted(r["run_id"] for r in again) == sorted(r["run_id"] for r in records)
    assert all(ARCHIVED_ID not in r["tags"] for r in again)


def test_the_cli_exports_and_imports_and_ends_with_json(source, tmp_path, capsys):
    bundle = tmp_path / "out" / "mechanisms.jsonl"
    assert main(["export", "--tracking-uri", source, "--experiment", "mechanisms", "--out", str(bundle)]) == 0
    assert json.loads(capsys.readouterr().out.splitlines()[-1])["status"] == {"FINISHED": 3, "KILLED": 1}
    target = f"sqlite:///{tmp_path}/c.db"
    assert main(["import", str(bundle), "--tracking-uri", target]) == 0
    assert json.loads(capsys.readouterr().out.splitlines()[-1]) == {"mechanisms": {"added": 4, "skipped": 0}}


def test_runs_still_running_are_left_out_unless_asked_for(source):
    client = MlflowClient(tracking_uri=source)
    client.create_run(client.get_experiment_by_name("mechanisms").experiment_id, run_name="still-running")
    assert "still-running" not in {r["run_name"] for r in export_runs(source, "mechanisms")}
    assert "still-running" in {r["run_name"] for r in export_runs(source, "mechanisms", running=True)}


def test_a_malformed_bundle_or_a_missing_one_is_refused_by_line(tmp_path):
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"run_id": "a", "status": "FINISHED", "tags": {}, "params": {}, "metrics": {}}\n{"run_id": \n')
    with pytest.raises(SystemExit, match=r"bad.jsonl:2 is not JSON"):
        read_bundle(bad)
    bad.write_text('{"run_id": "a"}\n')
    with pytest.raises(SystemExit, match=r"bad.jsonl:1 is no run record \(missing status, tags, params, metrics\)"):
        read_bundle(bad)
    with pytest.raises(SystemExit, match="no bundle file"):
        main(["import", str(tmp_path / "none.jsonl"), "--tracking-uri", f"sqlite:///{tmp_path}/d.db"])


def test_exporting_from_a_store_that_is_not_there_creates_nothing(tmp_path):
    with pytest.raises(SystemExit, match="names no SQLite file"):
        export_runs(f"sqlite:///{tmp_path}/none.db", "mechanisms")
    assert not (tmp_path / "none.db").exists()


def test_a_later_import_nests_new_cells_under_the_parent_imported_before(source, tmp_path):
    records = export_runs(source, "mechanisms")
    parent = next(r for r in records if r["run_name"] == "sweep")
    first = [parent, next(r for r in records if r["run_name"] == "cell-1")]
    target = f"sqlite:///{tmp_path}/b.db"
    import_runs(first, target, "mechanisms")
    assert import_runs(records, target, "mechanisms") == {"added": 2, "skipped": 2}
    client = MlflowClient(tracking_uri=target)
    exp = client.get_experiment_by_name("mechanisms").experiment_id
    runs = {r.info.run_name: r for r in client.search_runs([exp])}
    assert {runs[n].data.tags[RUN.parent] for n in ("cell-1", "cell-2", "cell-3")} == {runs["sweep"].info.run_id}
    again = f"sqlite:///{tmp_path}/c.db"  # a bundle exported from the target nests in a third store too
    import_runs(export_runs(target, "mechanisms"), again, "mechanisms")
    client = MlflowClient(tracking_uri=again)
    exp = client.get_experiment_by_name("mechanisms").experiment_id
    runs = {r.info.run_name: r for r in client.search_runs([exp])}
    assert runs["cell-2"].data.tags[RUN.parent] == runs["sweep"].info.run_id


def test_an_import_is_all_or_nothing_and_names_the_bad_line(source, tmp_path):
    """A bundle whose last record was malformed left the parent and earlier children imported."""
    bundle = tmp_path / "mechanisms.jsonl"
    write_bundle(export_runs(source, "mechanisms"), bundle)
    lines = bundle.read_text().splitlines()
    last = json.loads(lines[-1])
    last["metrics"] = {"eval/success_rate": [[0, "soon", 1.0]]}  # JSON, but no history MLflow can take
    bundle.write_text("\n".join([*lines[:-1], json.dumps(last)]) + "\n")
    target = f"sqlite:///{tmp_path}/b.db"
    with pytest.raises(SystemExit, match=rf"mechanisms.jsonl:{len(lines)} is no run record \(metric "
                                         r"'eval/success_rate'.s history is not a list of \[step, timestamp, value\]"):
        main(["import", str(bundle), "--tracking-uri", target])
    exp = MlflowClient(target).get_experiment_by_name("mechanisms")
    assert exp is None or not MlflowClient(target).search_runs([exp.experiment_id])


def test_a_failure_mid_import_deletes_the_runs_it_made(source, tmp_path, monkeypatch):
    records = export_runs(source, "mechanisms")
    target = f"sqlite:///{tmp_path}/b.db"
    calls = []
    real = MlflowClient.set_terminated

    def fail_on_the_third(self, run_id, *args, **kwargs):
        calls.append(run_id)
        if len(calls) == 3:
            raise RuntimeError("the store went away")
        return real(self, run_id, *args, **kwargs)

    monkeypatch.setattr(MlflowClient, "set_terminated", fail_on_the_third)
    with pytest.raises(RuntimeError, match="went away"):
        import_runs(records, target, "mechanisms")
    exp = MlflowClient(target).get_experiment_by_name("mechanisms")
    assert not MlflowClient(target).search_runs([exp.experiment_id])  # not the two made before the failure


@pytest.mark.parametrize(("content", "message"), [(b"\x89PNG\r\n\x1a\n\x00\xff", "not UTF-8 text"),
                                                  (b"", "holds no run record"), (b"\n\n", "holds no run record")])
def test_a_binary_or_empty_file_is_refused_and_creates_no_experiment(tmp_path, content, message):
    bad = tmp_path / "bad.jsonl"
    bad.write_bytes(content)
    with pytest.raises(SystemExit, match=message):
        main(["import", str(bad), "--tracking-uri", f"sqlite:///{tmp_path}/d.db"])
    assert not (tmp_path / "d.db").exists()
