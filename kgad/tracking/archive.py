"""Logged runs as a file in the repository: ``python -m kgad.tracking.archive export | import``.

Why ours stays beside ``mlflow-export-import``: that tool writes a folder tree per run with its
binary artifacts (not one reviewable text line per run to commit), keeps no record of what it
left out, and pins ``pytest`` among its runtime dependencies.

A tracking store lives on one machine (``mlflow.db``) and is not committed; the runs behind the
README's tables must outlive it. ``export`` writes an experiment's runs to a JSON-lines bundle
(``experiments/runs/<experiment>.jsonl``, one run a line: its name, status, times, tags, params,
every metric's full history and its small text artifacts); ``import`` recreates them in any store,
so ``mlflow ui`` shows them and :mod:`kgad.reports.tables` reads them as it reads runs made there.

- **Nothing is duplicated.** An imported run carries its original id (tag :data:`ARCHIVED_ID`);
  a run whose id, or original id, is already in the target experiment is skipped, so importing
  twice, or into the store the runs came from, adds nothing. A sweep's parent run keeps its
  children (``mlflow.parentRunId`` is mapped to the parent's new id).
- **What is left out:** runs still RUNNING (``--include-running`` keeps them), binary and large
  artifacts (policies, images, videos); each run's line names them (``artifacts_left_out``), and
  an imported run keeps those names (:data:`LEFT_OUT_FILE`), so export -> import -> export writes
  the same bundle byte for byte. Text artifacts up to :data:`MAX_TEXT_ARTIFACT` bytes travel.
- A resumed sweep skips a cell whose ``config_hash`` has a FINISHED run, imported or not: import
  the bundle, then run the sweep from the commit the runs name (tag ``git_commit``).

The last stdout line is JSON (what was written or imported).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from kgad.tracking.contract import RUN
from kgad.tracking.store import open_experiment, sqlite_path
from kgad.tracking.uri import DEFAULT_URI

if TYPE_CHECKING:
    from mlflow.tracking import MlflowClient

#: The tag of an imported run that holds the id it had in the store it was exported from.
ARCHIVED_ID = RUN.archived_id
#: The artifact of an imported run that names the artifacts its bundle left out (a JSON list), so
#: that a re-export names them again: export -> import -> export gives the same bundle.
LEFT_OUT_FILE = "archive/left_out.json"
#: The largest text artifact a bundle carries (bytes); larger ones are named, not carried.
MAX_TEXT_ARTIFACT = 256 * 1024
#: Where the bundles of the README's experiments live.
BUNDLE_DIR = Path(__file__).resolve().parents[2] / "experiments" / "runs"
_TEXT_SUFFIXES = (".yaml", ".yml", ".json", ".txt", ".csv", ".md")
_BATCH = 1000  # MLflow's most metrics per log_batch call (and 100 params)


def _artifacts(client: MlflowClient, run_id: str, path: str | None = None) -> Iterator[tuple[str, int]]:
    for item in client.list_artifacts(run_id, path):
        if item.is_dir:
            yield from _artifacts(client, run_id, item.path)
        else:
            yield item.path, int(item.file_size or 0)


def export_runs(uri: str, experiment: str, running: bool = False) -> list[dict[str, Any]]:
    """Every run of ``experiment`` in the store ``uri`` as a JSON-ready record, oldest first;
    runs still RUNNING only with ``running`` (a result not yet made, or a process that died: a
    bundle that outlives the store would keep them RUNNING for ever)."""
    from mlflow.tracking import MlflowClient

    store = sqlite_path(uri)
    if store is not None and not store.is_file():
        raise SystemExit(f"kgad.tracking.archive: --tracking-uri {uri} names no SQLite file (nothing to export)")
    from kgad.tracking.uri import StoreError, check_tracking_uri

    try:  # an export writes nothing to the store: an empty or foreign file is refused, not migrated
        check_tracking_uri(uri, key="--tracking-uri", create=False)
    except StoreError as err:
        raise SystemExit(f"kgad.tracking.archive: {err}") from None
    client = MlflowClient(tracking_uri=uri)
    found = client.get_experiment_by_name(experiment)
    if found is None:
        raise SystemExit(f"kgad.tracking.archive: no experiment {experiment!r} in {uri}")
    runs = client.search_runs([found.experiment_id], max_results=50_000, order_by=["attributes.start_time ASC"])
    original = {r.info.run_id: r.data.tags.get(ARCHIVED_ID, r.info.run_id) for r in runs}
    records = []
    with tempfile.TemporaryDirectory(prefix="kgad-archive-") as tmp:
        for run in runs:
            if run.info.status == "RUNNING" and not running:
                continue
            run_id = run.info.run_id
            metrics = {key: [[m.step, m.timestamp, m.value] for m in client.get_metric_history(run_id, key)]
                       for key in sorted(run.data.metrics)}
            texts, left_out = {}, []
            for path, size in _artifacts(client, run_id):
                if path == LEFT_OUT_FILE:  # an imported run: what its bundle had left out
                    left_out += json.loads(Path(client.download_artifacts(run_id, path, tmp)).read_text())
                elif path.endswith(_TEXT_SUFFIXES) and size <= MAX_TEXT_ARTIFACT:
                    local = client.download_artifacts(run_id, path, tmp)
                    texts[path] = Path(local).read_text(errors="replace")
                else:
                    left_out.append(path)
            tags = {k: v for k, v in sorted(run.data.tags.items()) if k != ARCHIVED_ID}
            if RUN.parent in tags:  # a re-export names the parent by its original id too
                tags[RUN.parent] = original.get(tags[RUN.parent], tags[RUN.parent])
            records.append({
                "run_id": run.data.tags.get(ARCHIVED_ID, run_id),
                "run_name": run.info.run_name,
                "status": run.info.status,
                "start_time": run.info.start_time,
                "end_time": run.info.end_time,
                "tags": tags,
                "params": dict(sorted(run.data.params.items())),
                "metrics": metrics,
                "artifacts": texts,
                "artifacts_left_out": sorted(left_out),
            })
    return sorted(records, key=lambda r: (r["start_time"] or 0, r["run_id"]))  # one order, whatever the store


def write_bundle(records: list[dict[str, Any]], path: Path) -> None:
    """Write the records, one JSON object a line, atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_text("".join(json.dumps(r, sort_keys=True) + "\n" for r in records))
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)


#: The run statuses a record may hold.
STATUSES = ("RUNNING", "SCHEDULED", "FINISHED", "FAILED", "KILLED")


def record_problem(record: object) -> str | None:
    """What makes ``record`` no run record an import can recreate whole, or None: every field
    checked before the first run is written, so a bad line fails the import, not half of it."""
    if not isinstance(record, dict):
        return "not a JSON object"
    missing = [k for k in ("run_id", "status", "tags", "params", "metrics") if k not in record]
    if missing:
        return f"missing {', '.join(missing)}"
    if not isinstance(record["run_id"], str) or not record["run_id"]:
        return "run_id is not a run id"
    if record["status"] not in STATUSES:
        return f"status {record['status']!r} is none of {', '.join(STATUSES)}"
    for key in ("tags", "params", "artifacts"):
        value = record.get(key, {})
        if not isinstance(value, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in value.items()):
            return f"{key} is not a mapping of text to text"
    metrics = record["metrics"]
    if not isinstance(metrics, dict):
        return "metrics is not a mapping of a name to its history"
    for name, history in metrics.items():
        if not isinstance(history, list) or not all(
                isinstance(p, list) and len(p) == 3 and all(isinstance(x, int | float) and not isinstance(x, bool)
                                                            for x in p) for p in history):
            return f"metric {name!r}'s history is not a list of [step, timestamp, value]"
    for key in ("start_time", "end_time"):
        if record.get(key) is not None and not isinstance(record[key], int):
            return f"{key} is not a time in ms"
    return None


def read_bundle(path: Path) -> list[dict[str, Any]]:
    """The records of a bundle; a file that is not a text bundle, holds no record, or a line that
    is no whole run record (:func:`record_problem`) is refused with its line number."""
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise SystemExit(f"kgad.tracking.archive: {path} is not a bundle (not UTF-8 text: one JSON run record "
                         "a line, as `export` writes)") from None
    records = []
    for number, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError as err:
            raise SystemExit(f"kgad.tracking.archive: {path}:{number} is not JSON ({err}); nothing was imported") \
                from None
        if (problem := record_problem(record)) is not None:
            raise SystemExit(f"kgad.tracking.archive: {path}:{number} is no run record ({problem}); nothing was "
                             "imported")
        records.append(record)
    if not records:
        raise SystemExit(f"kgad.tracking.archive: {path} holds no run record; nothing was imported")
    return records


def import_runs(records: list[dict[str, Any]], uri: str, experiment: str) -> dict[str, int]:
    """Recreate the records as runs of ``experiment`` in ``uri``; those already there are skipped.
    Parents are created before their children, so a sweep's cells nest under it again."""

    client, exp_id = open_experiment(uri, experiment)
    new_id: dict[str, str] = {}  # an original run id -> the id of that run in this store
    for r in client.search_runs([exp_id], max_results=50_000):
        new_id[r.info.run_id] = r.info.run_id
        if ARCHIVED_ID in r.data.tags:
            new_id[r.data.tags[ARCHIVED_ID]] = r.info.run_id
    ordered = sorted(records, key=lambda r: RUN.parent in r["tags"])  # parents (no parent tag) first
    added = skipped = 0
    made: list[str] = []  # all or nothing: a failure deletes the runs this import made
    try:
        for record in ordered:
            added, skipped = _import_one(client, exp_id, record, new_id, made, added, skipped)
    except BaseException:
        for run_id in made:
            with contextlib.suppress(Exception):
                client.delete_run(run_id)
        raise
    return {"added": added, "skipped": skipped}


def _import_one(client: Any, exp_id: str, record: dict[str, Any], new_id: dict[str, str], made: list[str],
                added: int, skipped: int) -> tuple[int, int]:
    """Recreate one record as a run (or skip it if already there); its id joins ``made``. Returns
    the counts of runs added and skipped so far."""
    from mlflow.entities import Metric, Param

    if record["run_id"] in new_id:
        return added, skipped + 1
    tags = dict(record["tags"])
    if RUN.parent in tags:
        tags[RUN.parent] = new_id.get(tags[RUN.parent], tags[RUN.parent])
    tags.pop("mlflow.runName", None)
    run = client.create_run(exp_id, start_time=record.get("start_time"), tags=tags,
                            run_name=record.get("run_name"))
    run_id = run.info.run_id
    made.append(run_id)
    try:
        params = [Param(k, v) for k, v in record["params"].items()]
        for i in range(0, len(params), 100):
            client.log_batch(run_id, params=params[i : i + 100])
        points = [Metric(key, value, timestamp, step)
                  for key, history in record["metrics"].items() for step, timestamp, value in history]
        for i in range(0, len(points), _BATCH):
            client.log_batch(run_id, metrics=points[i : i + _BATCH])
        for path, text in record.get("artifacts", {}).items():
            client.log_text(run_id, text, path)
        if record.get("artifacts_left_out"):
            client.log_text(run_id, json.dumps(sorted(record["artifacts_left_out"])), LEFT_OUT_FILE)
        client.set_tag(run_id, ARCHIVED_ID, record["run_id"])  # last: a half-made run is no copy
        client.set_terminated(run_id, record["status"], end_time=record.get("end_time"))
    except BaseException:
        client.delete_run(run_id)
        raise
    new_id[record["run_id"]] = run_id
    return added + 1, skipped


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m kgad.tracking.archive", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    exp = sub.add_parser("export", help="write an experiment's runs to a bundle")
    exp.add_argument("--tracking-uri", default=DEFAULT_URI)
    exp.add_argument("--experiment", required=True)
    exp.add_argument("--out", type=Path, help="the bundle (default experiments/runs/<experiment>.jsonl)")
    exp.add_argument("--missing-ok", action="store_true", help="an experiment not in the store writes nothing (exit 0)")
    exp.add_argument("--include-running", action="store_true", help="also the runs still RUNNING (left out by default)")
    imp = sub.add_parser("import", help="recreate a bundle's runs in a store (those already there are skipped)")
    imp.add_argument("bundle", type=Path, nargs="+")
    imp.add_argument("--tracking-uri", default=DEFAULT_URI)
    imp.add_argument("--experiment", help="the experiment to import into (default: the bundle's file name)")
    args = parser.parse_args(argv)

    if args.command == "export":
        try:
            records = export_runs(args.tracking_uri, args.experiment, running=args.include_running)
        except SystemExit as err:
            if not (args.missing_ok and str(err).startswith("kgad.tracking.archive: no experiment")):
                raise
            print(f"{err} (nothing written)", file=sys.stderr)
            print(json.dumps({"bundle": None, "runs": 0}))
            return 0
        out = args.out or BUNDLE_DIR / f"{args.experiment}.jsonl"
        write_bundle(records, out)
        counts: dict[str, int] = {}
        for r in records:
            counts[r["status"]] = counts.get(r["status"], 0) + 1
        print(json.dumps({"bundle": str(out), "runs": len(records), "status": counts}))
        return 0
    missing = [str(b) for b in args.bundle if not b.is_file()]
    if missing:
        raise SystemExit(f"kgad.tracking.archive: no bundle file {', '.join(missing)}")
    result = {}
    bundles = {bundle: read_bundle(bundle) for bundle in args.bundle}  # every line checked before any run is made
    for bundle, records in bundles.items():
        experiment = args.experiment or bundle.stem
        result[experiment] = import_runs(records, args.tracking_uri, experiment)
        print(f"{bundle}: {result[experiment]['added']} runs added, {result[experiment]['skipped']} already there",
              file=sys.stderr)
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
