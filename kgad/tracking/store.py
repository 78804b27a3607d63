"""MLflow tracking of one cell: a run per job, batched logging, FAILED on error.

Uses an explicit ``MlflowClient`` (no global active run), so several jobs of a multirun in one
process never share state, and nothing is printed on stdout.

Why ours stays, on MLflow's own client: MLflow's fluent API (``mlflow.start_run``, autolog) keeps
one process-global active run and prints a run URL on stdout at ``end_run`` (MLflow 3).
"""

from __future__ import annotations

import fcntl
import json
import shutil
import signal
import sys
import tempfile
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from kgad.tracking.contract import RUN

if TYPE_CHECKING:  # MLflow is imported where it is used: importing this module stays cheap
    from mlflow.entities import Run
    from mlflow.tracking import MlflowClient

_BATCH = 1000  # MLflow accepts at most 1000 metrics (100 params) per log_batch call.
_PARAM_BATCH = 100


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, str]:
    """Flatten a nested mapping to dotted keys with string values (MLflow params)."""
    out: dict[str, str] = {}
    for key, val in tree.items():
        name = f"{prefix}{key}"
        if isinstance(val, Mapping):
            out.update(flatten(val, name + "."))
        else:
            out[name] = json.dumps(val) if isinstance(val, list | tuple) else str(val)
    return out


def artifact_scratch(run_id: str) -> Path:
    """The temporary folder where the cell of run ``run_id`` writes its artifacts before logging
    them (removed at the run's end; by :func:`kgad.tracking.liveness.reap` after a kill -9)."""
    return Path(tempfile.gettempdir()) / f"kgad-artifacts-{run_id}"


class StoreGone(RuntimeError):
    """The tracking store stopped answering mid-cell (a server that died, after MLflow's bounded
    retries: kgad.tracking.uri.bound_http_retries). What the cell could not write is in its spool
    folder, replayable with ``python -m kgad.tracking replay DIR``."""

    def __init__(self, uri: str, spool: Path, cause: BaseException) -> None:
        self.uri, self.spool = uri, spool
        first = str(cause).strip().splitlines()[0][:300] if str(cause).strip() else type(cause).__name__
        super().__init__(f"the tracking store {uri} stopped answering ({first}); the cell ends FAILED. What it "
                         f"could not write is spooled in {spool}: replay it once the store is back with "
                         f"`python -m kgad.tracking replay {spool}`")


def unreachable(err: BaseException) -> bool:
    """Whether ``err`` (or its cause) says the store cannot be reached: a connection refused or
    reset, a timeout, MLflow's retries exhausted."""
    seen: BaseException | None = err
    while seen is not None:
        name, text = type(seen).__name__, str(seen)
        if name in ("ConnectionError", "ConnectTimeout", "ReadTimeout", "MaxRetryError", "NewConnectionError",
                    "ConnectionRefusedError", "ConnectionResetError") or "Max retries exceeded" in text \
                or "Connection refused" in text or "Connection aborted" in text:
            return True
        seen = seen.__cause__ or seen.__context__
    return False


#: The file of a spool folder that holds its records, one JSON object a line.
SPOOL_RECORDS = "records.jsonl"


@dataclass
class CellRun:
    """An open MLflow run of one cell, with logging time accounted. Every write goes through
    :meth:`_write`: once the store stops answering, that write and every later one go to a spool
    folder (``spool_root/<run id>``) instead, and :class:`StoreGone` ends the cell."""

    client: MlflowClient
    run_id: str
    experiment_id: str
    _artifact_dir: Path  #: the run's scratch folder (kgad-artifacts-<run id>), removed at its end
    logging_time: float = 0.0
    uri: str = ""  #: the store's URI (named in the spool)
    spool_root: Path | None = None  #: where a spool folder is made if the store stops answering
    spool: Path | None = None  #: the spool folder, once the store stopped answering

    def _write(self, record: dict[str, Any], call: Callable[[], object]) -> None:
        """Do ``call`` (a write to the store), or spool ``record`` if the store is gone."""
        if self.spool is None:
            try:
                call()
                return
            except Exception as err:
                if not unreachable(err):
                    raise
                self._open_spool()
                self._spool(record)
                raise StoreGone(self.uri, self.spool, err) from err  # type: ignore[arg-type]
        self._spool(record)

    def _open_spool(self) -> None:
        from kgad.tracking.uri import DEFAULT_SPOOL

        root = self.spool_root if self.spool_root is not None else Path(DEFAULT_SPOOL)
        self.spool = (root / self.run_id).resolve()
        (self.spool / "files").mkdir(parents=True, exist_ok=True)
        (self.spool / "store.json").write_text(json.dumps({"uri": self.uri, "run_id": self.run_id}) + "\n")

    def _spool(self, record: dict[str, Any]) -> None:
        assert self.spool is not None
        if "file" in record:  # the artifact itself: the temporary artifact folder is removed at the end
            src = Path(record["file"])
            dst = self.spool / "files" / f"{len(list((self.spool / 'files').iterdir()))}-{src.name}"
            (shutil.copytree if src.is_dir() else shutil.copy2)(src, dst)
            record = {**record, "file": str(dst.relative_to(self.spool))}
        with open(self.spool / SPOOL_RECORDS, "a") as fh:
            fh.write(json.dumps(record) + "\n")

    def log_params(self, params: Mapping[str, str]) -> None:
        from mlflow.entities import Param

        tic = time.perf_counter()
        items = [Param(k[:250], str(v)[:6000]) for k, v in params.items()]
        for i in range(0, len(items), _PARAM_BATCH):
            part = items[i : i + _PARAM_BATCH]
            self._write({"op": "params", "items": [[p.key, p.value] for p in part]},
                        lambda part=part: self.client.log_batch(self.run_id, params=part))  # type: ignore[misc]
        self.logging_time += time.perf_counter() - tic

    def set_tags(self, tags: Mapping[str, object]) -> None:
        from mlflow.entities import RunTag

        tic = time.perf_counter()
        items = [RunTag(k, str(v)) for k, v in tags.items()]
        self._write({"op": "tags", "items": [[t.key, t.value] for t in items]},
                    lambda: self.client.log_batch(self.run_id, tags=items))
        self.logging_time += time.perf_counter() - tic

    def log_metrics(self, metrics: Mapping[str, float], step: int = 0) -> None:
        self.log_series((name, value, step) for name, value in metrics.items())

    def log_series(self, points: Iterable[tuple[str, float, int]]) -> None:
        """Log many (name, value, step) points in as few calls as MLflow allows."""
        from mlflow.entities import Metric

        tic = time.perf_counter()
        stamp = int(time.time() * 1000)
        items = [Metric(name, float(value), stamp, int(step)) for name, value, step in points]
        for i in range(0, len(items), _BATCH):
            part = items[i : i + _BATCH]
            self._write({"op": "metrics", "items": [[m.key, m.value, m.timestamp, m.step] for m in part]},
                        lambda part=part: self.client.log_batch(self.run_id, metrics=part))  # type: ignore[misc]
        self.logging_time += time.perf_counter() - tic

    def log_text(self, text: str, name: str) -> None:
        path = self._artifact_dir / name
        path.write_text(text)
        self.log_file(path)

    def log_json(self, obj: object, name: str) -> None:
        self.log_text(json.dumps(obj, indent=2, sort_keys=True, default=str), name)

    def log_file(self, path: Path) -> None:
        tic = time.perf_counter()
        self._write({"op": "artifact", "file": str(path)}, lambda: self.client.log_artifact(self.run_id, str(path)))
        self.logging_time += time.perf_counter() - tic

    def terminate(self, status: str) -> None:
        """End the run ``status`` (spooled, with its end time, if the store is gone)."""
        end = int(time.time() * 1000)
        self._write({"op": "end", "status": status, "end_time": end},
                    lambda: self.client.set_terminated(self.run_id, status, end_time=end))

    def describe(self, text: str) -> None:
        """The run's description in the MLflow UI (MLflow's tag ``mlflow.note.content``)."""
        self.set_tags({"mlflow.note.content": text})

    def log_model_folder(self, local: Path, name: str = RUN.policy_model_name, model_type: str = "policy") -> str:
        """Log a saved MLflow model folder (``mlflow.<flavor>.save_model``) as a logged model of
        this run, so ``models:/<id>`` loads it and the UI lists it under the run; its id becomes
        the tag :attr:`RUN.policy_model`. Returns the id."""
        tic = time.perf_counter()
        if self.spool is not None:  # the store is gone: the model's files wait in the spool as an artifact
            self._spool({"op": "artifact", "file": str(local)})
            return ""
        model = self.client.create_logged_model(self.experiment_id, name=name, source_run_id=self.run_id,
                                                model_type=model_type)
        try:
            self.client.log_model_artifacts(model.model_id, str(local))
        except BaseException:
            self.client.finalize_logged_model(model.model_id, "FAILED")  # not left PENDING
            raise
        self.client.finalize_logged_model(model.model_id, "READY")
        from mlflow.entities import LoggedModelOutput

        self.client.log_outputs(self.run_id, [LoggedModelOutput(model.model_id, step=0)])  # the run page lists it
        self.client.set_tag(self.run_id, RUN.policy_model, model.model_id)
        self.logging_time += time.perf_counter() - tic
        return str(model.model_id)

    @property
    def artifact_dir(self) -> Path:
        return self._artifact_dir


class CurveStream:
    """A learner's ``on_batch`` hook that logs the training-curve points added since its last
    call, so a cell's curves reach the store while it runs (a signal or a crash loses at most
    one batch of them); :meth:`flush` logs the rest at the end."""

    def __init__(self, run: CellRun) -> None:
        self.run = run
        self.sent: dict[str, int] = {}

    def __call__(self, result: Any) -> None:
        self.flush(result.curves)

    def flush(self, curves: Mapping[str, list[tuple[int, float]]]) -> None:
        points = []
        for name, series in curves.items():
            done = self.sent.get(name, 0)
            points += [(name, value, step) for step, value in series[done:]]
            self.sent[name] = len(series)
        if points:
            self.run.log_series(points)


class Interrupted(KeyboardInterrupt):
    """SIGTERM or SIGINT reached a cell: its run ends KILLED, what it logged kept."""

    def __init__(self, signum: int) -> None:
        self.signal = signal.Signals(signum).name
        super().__init__(f"stopped by {self.signal}")


@contextmanager
def signals_interrupt() -> Iterator[Callable[[], None]]:
    """While inside, the first SIGTERM or SIGINT raises :class:`Interrupted` in the main thread,
    so the code's ``finally`` blocks run (the run is ended, the collector's workers are shut down)
    instead of the process dying where it stands; later ones are ignored until the context ends,
    so the cleanup finishes. Calling the yielded ``hold()`` ignores them from then on (the
    cleanup of a normal end). Elsewhere than the main thread: no change."""
    stopping: list[bool] = []

    def hold() -> None:
        stopping.append(True)

    if threading.current_thread() is not threading.main_thread():
        yield hold
        return

    def interrupt(signum: int, frame: object) -> None:
        if not stopping:
            stopping.append(True)
            raise Interrupted(signum)

    previous = {sig: signal.signal(sig, interrupt) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        yield hold
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def sqlite_path(uri: str) -> Path | None:
    """The file of a ``sqlite:///`` tracking URI, else None (a server)."""
    return Path(uri.removeprefix("sqlite:///")) if uri.startswith("sqlite:///") else None


@contextmanager
def store_lock(uri: str) -> Iterator[None]:
    """An exclusive lock on a SQLite store (a ``.lock`` file beside it) for creating its schema
    and its experiments: MLflow's own creation races (two new writers fail with
    ``duplicate column name``; two creators of one experiment with a UNIQUE constraint). A
    server serialises its writers itself: no lock."""
    path = sqlite_path(uri)
    if path is None:
        yield
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_name(path.name + ".lock"), "a") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def artifact_root(uri: str, experiment: str) -> str | None:
    """Where a new experiment of a SQLite store keeps its artifacts: beside the store
    (``<store>-artifacts/<experiment>``), not in ``./mlruns`` of whatever folder the cell ran
    in; None for a server (its own artifact root)."""
    path = sqlite_path(uri)
    if path is None:
        return None
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in experiment)
    return (path.resolve().parent / f"{path.stem}-artifacts" / safe).as_uri()


#: Seconds a SQLite writer waits for another writer's lock before "database is locked" (Python's
#: sqlite3 waits 5 s): a store busy with another sweep's writes for a while delays a cell, not fails it.
SQLITE_BUSY_TIMEOUT_S = 120.0


def wait_for_sqlite_locks() -> None:
    """Every SQLite connection SQLAlchemy opens in this process waits up to
    :data:`SQLITE_BUSY_TIMEOUT_S` for a lock (``PRAGMA busy_timeout``); idempotent. MLflow's engine
    takes no connect arguments, so this is an engine-connect listener."""
    from sqlalchemy import event
    from sqlalchemy.engine import Engine

    if event.contains(Engine, "connect", _busy_timeout):
        return
    event.listen(Engine, "connect", _busy_timeout)


def _busy_timeout(dbapi_connection: Any, connection_record: Any) -> None:
    import sqlite3

    if isinstance(dbapi_connection, sqlite3.Connection):
        dbapi_connection.execute(f"PRAGMA busy_timeout = {int(SQLITE_BUSY_TIMEOUT_S * 1000)}")


def open_experiment(uri: str, experiment: str) -> tuple[MlflowClient, str]:
    """A client of the store and the id of ``experiment``, creating both if need be, race-free
    among the processes of one machine (:func:`store_lock`) and, on a server, among machines."""
    from mlflow.exceptions import MlflowException
    from mlflow.tracking import MlflowClient

    wait_for_sqlite_locks()
    with store_lock(uri):
        client = MlflowClient(tracking_uri=uri)
        found = client.get_experiment_by_name(experiment)  # the first access creates the schema
        if found is not None:
            return client, found.experiment_id
        try:
            return client, client.create_experiment(experiment, artifact_location=artifact_root(uri, experiment))
        except MlflowException as err:  # a server: another machine's cell created it in between
            if err.error_code != "RESOURCE_ALREADY_EXISTS" or (found := client.get_experiment_by_name(experiment)) is None:
                raise
            return client, found.experiment_id


def finished_run(uri: str, experiment: str, config_hash: str) -> Run | None:
    """A FINISHED run of ``experiment`` whose ``config_hash`` tag is ``config_hash``, or None."""
    client, exp_id = open_experiment(uri, experiment)
    found = client.search_runs([exp_id], filter_string=f"tags.{RUN.config_hash} = '{config_hash}' and "
                               "attributes.status = 'FINISHED'", max_results=1)
    return found[0] if found else None


class Claimed(RuntimeError):
    """Another live cell already runs this cell (the same config_hash): this one yields to it."""

    def __init__(self, twin: Run) -> None:
        self.twin = twin
        super().__init__(f"run {twin.info.run_id} ({twin.info.run_name}) is running this cell already "
                         f"(the same {RUN.config_hash}, claimed first)")


#: Seconds a claim waits before it looks for rivals: a rival that took its claim time first but had
#: not yet reached the store is seen then.
CLAIM_SETTLE_S = 1.0
#: a run of the cell that FINISHED this many seconds before a claim, or after it, holds the cell
#: too: the other sweep's cell ended while this one was starting (an older one is a rerun's
#: business: resume=false redoes it).
CLAIM_RECENT_S = 10.0


def _claim(client: MlflowClient, exp_id: str, run: Run, config_hash: str) -> None:
    """Keep ``run``'s claim on its cell, or delete it and raise :class:`Claimed` if a live run of
    the same ``config_hash`` claimed it first (its claim time, then its run id, is smaller): two
    sweeps of one grid on one store split the cells instead of running each twice."""
    from kgad.tracking.liveness import stale_reason

    time.sleep(CLAIM_SETTLE_S)
    mine = (int(run.data.tags[RUN.claim]), run.info.run_id)
    found = client.search_runs([exp_id], filter_string=f"tags.{RUN.config_hash} = '{config_hash}'",
                               max_results=1000)

    def rival(r: Run) -> bool:  # a live run of the cell, or one that finished it since this claim began
        if r.info.run_id == run.info.run_id:
            return False
        if r.info.status == "FINISHED":  # a short cell can end between this one's resume check and now
            return (r.info.end_time or 0) >= mine[0] - 1000 * CLAIM_RECENT_S
        return r.info.status == "RUNNING" and stale_reason(r) is None

    rivals = sorted(((int(r.data.tags.get(RUN.claim, r.info.start_time)), r.info.run_id), r) for r in found
                    if rival(r))
    if rivals and rivals[0][0] < mine:
        client.delete_run(run.info.run_id)
        raise Claimed(rivals[0][1])


@contextmanager
def cell_run(uri: str, experiment: str, run_name: str, start_time: int | None = None,
             spool_root: Path | None = None, claim: str | None = None) -> Iterator[CellRun]:
    """Open one MLflow run (its start ``start_time``, ms since the epoch, if given: when the cell
    began, before the store was opened); end it FINISHED, KILLED on SIGTERM or SIGINT
    (:class:`Interrupted`, re-raised), or FAILED with the error recorded (re-raised). Its temporary
    artifact folder is removed at the end. A store that stops answering (:class:`StoreGone`): the
    rest, its end included, goes to a spool folder under ``spool_root`` (default ``./kgad-spool``).
    ``claim``: the cell's config_hash, claimed on the store (:func:`_claim`; :class:`Claimed` if
    another live run holds it)."""
    from mlflow.tracking.context.registry import resolve_tags

    client, exp_id = open_experiment(uri, experiment)
    if not uri.startswith("sqlite:"):  # a dead server's retries print a warning each: StoreGone says it once
        import logging

        logging.getLogger("urllib3.connectionpool").setLevel(logging.ERROR)
        logging.getLogger("mlflow.system_metrics").setLevel(logging.ERROR)
    # MLflow's own context tags (mlflow.user, mlflow.source.*, mlflow.source.git.commit), as a
    # fluent mlflow.start_run would set them
    from kgad.tracking.liveness import Heartbeat, identity_tags

    claim_tags = {} if claim is None else {RUN.config_hash: claim, RUN.claim: str(int(time.time() * 1000))}
    run = client.create_run(exp_id, run_name=run_name, start_time=start_time, tags={**resolve_tags(),
                                                                                      **identity_tags(), **claim_tags})
    if claim is not None:
        _claim(client, exp_id, run, claim)
    scratch = artifact_scratch(run.info.run_id)  # named by the run: the reaper removes it if the cell is killed
    scratch.mkdir(parents=True, exist_ok=True)
    cell = CellRun(client=client, run_id=run.info.run_id, experiment_id=exp_id, _artifact_dir=scratch, uri=uri,
                   spool_root=spool_root)
    monitor = heart = None
    status = "FAILED"
    with signals_interrupt() as hold:
        try:
            heart = Heartbeat(client, run.info.run_id)  # a dead cell's run is told from a live one (liveness.reap)
            monitor = system_metrics(run.info.run_id, uri)
            yield cell
            status = "FINISHED"
        except KeyboardInterrupt as err:
            status = "KILLED"
            _record_error(cell, err if isinstance(err, Interrupted) else Interrupted(signal.SIGINT))
            raise
        except BaseException as err:
            _record_error(cell, err)
            raise
        finally:
            hold()  # a signal now must not leave the run open
            if heart is not None:
                heart.stop()
            if monitor is not None:
                stop_system_metrics(monitor)
            try:
                cell.terminate(status)
            except StoreGone as gone:
                if status == "FINISHED":  # the end was the first write that failed: the store's is the error
                    raise
                print(f"kgad: {gone}", file=sys.stderr, flush=True)  # the cell's own error goes on up
            finally:
                shutil.rmtree(cell.artifact_dir, ignore_errors=True)


def replay_spool(spool: Path, uri: str | None = None) -> dict[str, Any]:
    """Write a spool folder's records (:meth:`CellRun._write`) to its run in the store (``uri``, or
    the one it names), in order, then rename the records ``replayed.jsonl`` so they are not written
    twice. Returns what was written."""
    from mlflow.entities import Metric, Param, RunTag

    header = json.loads((spool / "store.json").read_text())
    uri = uri or header["uri"]
    records_file = spool / SPOOL_RECORDS
    if not records_file.is_file():
        raise FileNotFoundError(f"{spool} holds no {SPOOL_RECORDS} (replayed already, or no spool folder)")
    from mlflow.tracking import MlflowClient

    client, run_id = MlflowClient(tracking_uri=uri), header["run_id"]
    client.get_run(run_id)  # the run must be there: its start reached the store
    counts: dict[str, int] = {}
    for line in records_file.read_text().splitlines():
        rec = json.loads(line)
        op = rec["op"]
        if op == "metrics":
            client.log_batch(run_id, metrics=[Metric(k, float(v), int(t), int(st)) for k, v, t, st in rec["items"]])
        elif op == "params":
            client.log_batch(run_id, params=[Param(k, v) for k, v in rec["items"]])
        elif op == "tags":
            client.log_batch(run_id, tags=[RunTag(k, v) for k, v in rec["items"]])
        elif op == "artifact":
            path = spool / rec["file"]
            name = path.name.split("-", 1)[1]
            if path.is_dir():
                client.log_artifacts(run_id, str(path), artifact_path=name)
            else:
                staged = path.with_name(name)
                shutil.copy2(path, staged)
                try:
                    client.log_artifact(run_id, str(staged))
                finally:
                    staged.unlink()
        elif op == "end":
            client.set_terminated(run_id, rec["status"], end_time=rec["end_time"])
        else:
            raise ValueError(f"{records_file}: unknown record {op!r}")
        counts[op] = counts.get(op, 0) + 1
    records_file.rename(spool / "replayed.jsonl")
    return {"run_id": run_id, "uri": uri, "records": counts}


#: Seconds between two samples of a run's system metrics (CPU, memory, disk, network: system/*).
SYSTEM_METRICS_INTERVAL = 10.0


def system_metrics(run_id: str, uri: str) -> Any:
    """MLflow's system-metrics monitor on the run (``system/*`` every
    :data:`SYSTEM_METRICS_INTERVAL` s, as ``mlflow.enable_system_metrics_logging`` gives a fluent
    run), started; None where psutil is missing."""
    import logging

    try:
        from mlflow.system_metrics.system_metrics_monitor import SystemMetricsMonitor
    except ImportError:
        return None
    logging.getLogger("mlflow.system_metrics").setLevel(logging.WARNING)  # its start and stop lines
    monitor = SystemMetricsMonitor(run_id, sampling_interval=SYSTEM_METRICS_INTERVAL, tracking_uri=uri)
    monitor.start()
    return monitor


def stop_system_metrics(monitor: Any) -> None:
    """Stop the monitor, and log its first sample if it has logged none: MLflow's monitor logs only
    after a whole :data:`SYSTEM_METRICS_INTERVAL`, so a cell that ends sooner (a smoke cell) would
    otherwise have no ``system/*`` at all."""
    monitor.finish()  # its thread has stopped: what it collected and did not log stays in its monitors
    if getattr(monitor, "_logging_step", 1) == 0:
        try:
            if not monitor.aggregate_metrics():
                monitor.collect_metrics()
            monitor.publish_metrics(monitor.aggregate_metrics())
            monitor.mlflow_logger.flush()
        except Exception:  # noqa: BLE001 - best effort, as MLflow's own: a store that is gone says so elsewhere
            pass


def _record_error(cell: CellRun, err: BaseException) -> None:
    """Keep the error on the run: a tag with its one-line message and the traceback as an artifact."""
    message = f"{type(err).__name__}: {err}"
    try:
        cell.set_tags({RUN.error: message[:5000], RUN.error_type: type(err).__name__})
        cell.log_text("".join(traceback.format_exception(err)), RUN.error_file)
    except Exception:  # noqa: BLE001 - never mask the original error
        pass
