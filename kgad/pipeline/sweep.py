"""The parent MLflow run of a sweep (``python -m kgad.run -m ...``), as a Hydra callback.

:class:`SweepRun` opens one run per multirun in the cells' experiment before any cell starts. It
holds the sweep's overrides and its cell count, and the cells' runs link to it
(``mlflow.parentRunId``, so the MLflow UI nests them under it). After each cell it counts the
sweep's cells that ended (FINISHED, FAILED, KILLED, or skipped because an earlier run FINISHED
them), prints ``sweep: done/total cells, ETA``, and logs the progress on the parent run. At the
end the parent run ends FINISHED if every cell finished, else FAILED (its description naming the
failed cells; the sweep exits 1); a signal that stops the sweep ends it KILLED (:func:`end_parent`).

The progress is read from the tracking store, not from the callback's memory, so it is right
whichever launcher runs the cells and in whatever process.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from kgad.tracking import store
from kgad.tracking.contract import RUN

#: The file in a sweep's folder that names its parent run (read by the cells: :func:`parent_of`).
PARENT_FILE = "kgad_sweep_run.txt"
#: The file in a sweep's folder that says a signal is stopping it (:func:`stopping`).
STOP_FILE = "kgad_sweep_stopping.txt"


def sweep_cells(config: DictConfig) -> list[list[str]]:
    """The overrides of every cell of the multirun, as Hydra's basic sweeper expands them (the
    sweeper's params first, then the command line's, which win)."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    params = OmegaConf.select(config, "hydra.sweeper.params", default=None) or {}
    texts = [f"{k}={v}" for k, v in params.items()] + list(config.hydra.overrides.task)
    overrides = OverridesParser.create().parse_overrides(texts)
    return [cell for batch in BasicSweeper.split_arguments(overrides, None) for cell in batch]




def refuse_bad_cells(cells: list[list[str]], config_name: str, uri: str) -> None:
    """Check the sweep's tracking store ``uri`` once, then type every cell's config before the first
    starts (:func:`kgad.pipeline.config.typed`: the checks of a single cell's command line); if any is refused, print each refused cell with its
    message and exit with :data:`USAGE_ERROR`: no cell runs, no run is created. What needs the
    graph (a design value outside its feasible range) is refused when its cell resolves."""
    from hydra import compose
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from kgad.pipeline.config import USAGE_ERROR, ConfigError, composition_error, typed
    from kgad.tracking.uri import StoreError, check_tracking_uri

    try:  # once: a server that does not answer would be asked again for every cell
        check_tracking_uri(uri)
    except StoreError as err:
        print(f"kgad.run: error: {err}; no cell of the sweep was started", file=sys.stderr, flush=True)
        sys.exit(USAGE_ERROR)
    if len(cells) > 10:
        print(f"sweep: checking the configs of its {len(cells)} cells before the first starts", file=sys.stderr,
              flush=True)
    refused = []
    for cell in cells:
        try:
            typed(compose(config_name=config_name, overrides=cell))
        except ConfigError as err:
            refused.append(f"  {' '.join(cell)}: {err}")
        except (HydraException, OmegaConfBaseException) as err:  # an unknown option, a typo in a key
            refused.append(f"  {' '.join(cell)}: {composition_error(err)}")
    if refused:
        print(f"kgad.run: error: {len(refused)} of {len(cells)} cells of the sweep are refused; none was "
              f"started:\n" + "\n".join(refused), file=sys.stderr, flush=True)
        sys.exit(USAGE_ERROR)


def parent_of(sweep_dir: str | Path) -> str | None:
    """The parent run id of the sweep whose folder is ``sweep_dir``, or None."""
    path = Path(sweep_dir) / PARENT_FILE
    return path.read_text().strip() if path.is_file() else None


class SweepRun(Callback):
    """See the module docstring. Registered in ``conf/config.yaml`` (``hydra.callbacks``)."""

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        uri, experiment = config.tracking.uri, config.tracking.experiment
        cells = sweep_cells(config)
        refuse_bad_cells(cells, config.hydra.job.config_name, uri)
        client, exp_id = store.open_experiment(uri, experiment)
        from mlflow.tracking.context.registry import resolve_tags

        from kgad.tracking.liveness import Heartbeat, identity_tags, reap

        if dead := reap(uri, [experiment]):  # runs of dead cells (kill -9, a lost machine) are no longer RUNNING
            print(f"sweep: {len(dead)} stale RUNNING run(s) of experiment '{experiment}' ended KILLED "
                  f"({dead[0][1]}{', ...' if len(dead) > 1 else ''})", file=sys.stderr, flush=True)
        run = client.create_run(exp_id, run_name=f"sweep {Path(config.hydra.sweep.dir).name}", tags={
            **resolve_tags(), **identity_tags(), RUN.sweep: "true",
            RUN.sweep_dir: str(Path(config.hydra.sweep.dir).resolve()),
            RUN.sweep_overrides: " ".join(config.hydra.overrides.task), RUN.sweep_cells: str(len(cells)),
        })
        self.heartbeat = Heartbeat(client, run.info.run_id)
        client.log_text(run.info.run_id, "\n".join(" ".join(c) for c in cells) + "\n", RUN.sweep_cells_file)
        client.log_text(run.info.run_id, OmegaConf.to_yaml(config.hydra.sweeper), RUN.sweeper_file)
        sweep_dir = Path(config.hydra.sweep.dir)
        sweep_dir.mkdir(parents=True, exist_ok=True)
        (sweep_dir / PARENT_FILE).write_text(run.info.run_id + "\n")
        (sweep_dir / STOP_FILE).unlink(missing_ok=True)  # a rerun in the folder of a stopped sweep
        print(f"sweep: {len(cells)} cells; parent run {run.info.run_id} in {uri} (experiment '{experiment}')",
              file=sys.stderr, flush=True)
        os.environ[SWEEP_PID_ENV] = str(os.getpid())  # the launcher's workers inherit it: in_worker()
        os.environ[SWEEP_DIR_ENV], os.environ[SWEEP_URI_ENV] = str(sweep_dir), uri  # for abandoned()
        if "RayLauncher" in str(OmegaConf.select(config, "hydra.launcher._target_", default="")):
            start_ray(sweep_dir, OmegaConf.select(config, "hydra.launcher.ray.init", default=None) or {})
        forward_signals(sweep_dir, uri)  # after Ray's start: ray.init replaces the SIGTERM handler

    def __getstate__(self) -> dict[str, Any]:
        """What a launcher pickles for its workers (joblib's, Ray's): not the parent's heartbeat thread."""
        return {k: v for k, v in self.__dict__.items() if k != "heartbeat"}

    def on_job_end(self, config: DictConfig, job_return: Any, **kwargs: Any) -> None:
        progress(config.hydra.sweep.dir, config.tracking.uri, final=False)

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        if getattr(self, "heartbeat", None) is not None:
            self.heartbeat.stop()
        progress(config.hydra.sweep.dir, config.tracking.uri, final=True)


#: The file in a sweep's folder holding the token of the local Ray cluster it starts.
RAY_TOKEN_FILE = "ray_auth_token"


def start_ray(sweep_dir: Path, init: DictConfig | dict[str, Any]) -> None:
    """Start Ray (``ray.init`` with the Ray launcher's ``ray.init`` settings) before the launcher
    does, so that :func:`forward_signals` can install its handler after Ray's own (ray.init
    replaces SIGTERM's: a stopped sweep would leave its runs RUNNING); the launcher then finds Ray
    running. Ray's fatal-signal handler stays out (``RAY_DISABLE_FAILURE_SIGNAL_HANDLER``; the
    task workers inherit it, so the cells' own handlers hold). The local cluster a sweep starts
    (``address`` null) gets token authentication with a fresh token in the sweep's folder (mode
    0600, named by ``RAY_AUTH_TOKEN_PATH``), where Ray would otherwise write ``~/.ray/auth_token``
    in the home folder; a token the user set (``RAY_AUTH_TOKEN``, ``RAY_AUTH_TOKEN_PATH``) or a
    cluster joined by address keeps its own."""
    import secrets

    import ray

    raw = OmegaConf.to_container(init, resolve=True) if isinstance(init, DictConfig) else init
    settings: dict[str, Any] = {str(key): value for key, value in dict(raw).items()}  # type: ignore[arg-type,misc]
    os.environ.setdefault("RAY_DISABLE_FAILURE_SIGNAL_HANDLER", "1")
    if settings.get("address") is None and not (os.environ.get("RAY_AUTH_TOKEN")
                                                or os.environ.get("RAY_AUTH_TOKEN_PATH")):
        path = sweep_dir / RAY_TOKEN_FILE
        path.touch(mode=0o600)
        path.chmod(0o600)
        path.write_text(secrets.token_hex(32))
        os.environ["RAY_AUTH_TOKEN_PATH"] = str(path.resolve())
    settings.setdefault("object_store_memory", 78_643_200)  # the launcher's own default (small machines)
    if not ray.is_initialized():
        ray.init(**settings)


#: The environment variable naming the sweep's main process (set by :class:`SweepRun`).
SWEEP_PID_ENV = "KGAD_SWEEP_PID"
#: The environment variables naming the sweep's folder and store in its main process (:func:`abandoned`).
SWEEP_DIR_ENV, SWEEP_URI_ENV = "KGAD_SWEEP_DIR", "KGAD_SWEEP_URI"


def abandoned() -> None:
    """In the sweep's main process, after Hydra's multirun returned or raised: if the sweep's
    parent run is still RUNNING, its end never came (a launcher's worker was killed: joblib's
    TerminatedWorkerError ends the launcher). Stop the cells still running (SIGTERM: they end
    their runs KILLED), end KILLED those whose worker is gone (the error tag says so), and end the
    parent FAILED naming them. Nothing is left RUNNING."""
    sweep_dir, uri = os.environ.get(SWEEP_DIR_ENV), os.environ.get(SWEEP_URI_ENV)
    if sweep_dir is None or uri is None or os.environ.get(SWEEP_PID_ENV) != str(os.getpid()):
        return
    try:
        found = _parent(sweep_dir, uri)
        if found is None or found[2].info.status != "RUNNING":
            return
        client, parent, run = found
        _stop_cells(sweep_dir, uri, signal.SIGTERM, "its worker died or the launcher stopped (the sweep's main "
                                                     "process ended the run)")
        children = _children(client, run)
        total = int(run.data.tags.get(RUN.sweep_cells, "0"))
        done = sum(c.info.status == "FINISHED" for c in children)
        report = failure_report(children, total - done)
        _fail_parent(client, parent, "The sweep's launcher stopped before its end. " + report)
        print(f"sweep: the launcher stopped before the sweep's end (a worker process died?); its parent run ends "
              f"FAILED. {report}", file=sys.stderr, flush=True)
    except Exception as err:  # noqa: BLE001 - the launcher's own error is the one to exit with
        print(f"sweep: could not end the sweep's runs ({type(err).__name__}: {err}); "
              "`python -m kgad.tracking reap` ends them", file=sys.stderr, flush=True)


def in_worker() -> bool:
    """Whether this process runs a sweep's cell for a launcher (joblib's, submitit's, Ray's
    workers), not the sweep's main process, which stops the sweep on a signal."""
    main = os.environ.get(SWEEP_PID_ENV)
    return main is not None and main != str(os.getpid())


#: Seconds the sweep's main process waits for its launcher's workers to end their cells' runs.
WORKER_GRACE_S = 60.0


def forward_signals(sweep_dir: str | Path, uri: str) -> None:
    """In the sweep's main process: on SIGTERM or SIGINT, stop the sweep without losing a run.

    With the basic launcher the cell in progress handles the signal itself (its handler replaces
    this one meanwhile: kgad.tracking.cell_run). With joblib's the cells run in worker processes,
    out of reach of a signal sent here: this handler marks the sweep as stopping (a file in its
    folder, so no further cell starts: :func:`stopping`), passes the signal on to the workers,
    whose cells end their runs KILLED, waits until none of the sweep's runs is RUNNING (at most
    :data:`WORKER_GRACE_S`), ends the parent run KILLED, ends what is left of the workers and
    exits with 128 + the signal's number."""

    def stop(signum: int, frame: object) -> None:
        for sig in (signal.SIGTERM, signal.SIGINT):
            signal.signal(sig, signal.SIG_IGN)  # once
        (Path(sweep_dir) / STOP_FILE).write_text(f"{signal.Signals(signum).name}\n")
        _stop_cells(sweep_dir, uri, signum, f"stopped by {signal.Signals(signum).name} (the sweep ended the run: "
                                            "its worker did not)")
        end_parent(sweep_dir, uri, "KILLED")
        print(f"sweep: stopped by {signal.Signals(signum).name}; its parent run ends KILLED", file=sys.stderr,
              flush=True)
        os._exit(128 + signum)  # the launcher's pool is gone: nothing left to unwind

    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGTERM, signal.SIGINT):
            signal.signal(sig, stop)


def _stop_cells(sweep_dir: str | Path, uri: str, signum: int, why: str) -> None:
    """Pass ``signum`` on to the processes running the sweep's cells, wait until none of its runs
    is RUNNING (at most :data:`WORKER_GRACE_S`), end KILLED those still RUNNING (``why`` in their
    error tag), then end what is left of the workers."""
    import psutil

    workers = [c for c in psutil.Process().children() if not _is_tracker(c)]
    for proc in _cell_processes(workers):
        with contextlib.suppress(psutil.Error):
            proc.send_signal(signum)
    deadline = time.monotonic() + WORKER_GRACE_S
    while time.monotonic() < deadline and _running_cells(sweep_dir, uri):
        if not any(p.is_running() for p in _cell_processes(workers)):
            break  # no worker left to end its run
        time.sleep(0.5)
    _end_running_cells(sweep_dir, uri, why)
    for proc in [d for w in workers for d in _descendants(w)] + workers:
        with contextlib.suppress(psutil.Error):
            proc.kill()


def stopping(sweep_dir: str | Path) -> bool:
    """Whether the sweep in ``sweep_dir`` is being stopped by a signal (no cell may start)."""
    return (Path(sweep_dir) / STOP_FILE).is_file()


def _running_cells(sweep_dir: str | Path, uri: str) -> list[Any]:
    """The sweep's cell runs that are RUNNING (with their client), or [] without a parent run."""
    found = _parent(sweep_dir, uri)
    if found is None:
        return []
    client, parent, run = found
    return [(client, child) for child in client.search_runs(
        [run.info.experiment_id], filter_string=f"tags.`{RUN.parent}` = '{parent}' and attributes.status = 'RUNNING'")]


#: The process name of a Ray worker running a cell (the Ray launcher's task, ``_run_job``).
RAY_CELL_TASK = "ray::_run_job"


def _cell_processes(workers: list[Any]) -> list[Any]:
    """The processes that run the sweep's cells, to pass a signal on to: the launcher's workers
    (joblib's, submitit's; the resource trackers are left out: they ignore signals, and clean up
    shared memory once the workers are gone), or under Ray the task workers running cells
    (:data:`RAY_CELL_TASK`, below the raylet), not Ray's own services and agents, whose end
    would kill the tasks before they end their runs."""
    ray = sys.modules.get("ray")
    if ray is not None and ray.is_initialized():
        return [d for w in workers for d in _descendants(w) if _name(d) == RAY_CELL_TASK]
    return workers


def _name(proc: Any) -> str:
    import psutil

    try:
        return str(proc.name())
    except psutil.Error:
        return ""


def _end_running_cells(sweep_dir: str | Path, uri: str, why: str) -> None:
    """End KILLED the sweep's cell runs still RUNNING after the grace (a worker that died
    before it could end its run), ``why`` in their error tag: no run is left RUNNING by a stopped sweep."""
    for client, child in _running_cells(sweep_dir, uri):
        with contextlib.suppress(Exception):
            client.set_tag(child.info.run_id, RUN.error, f"Interrupted: {why}")
            client.set_terminated(child.info.run_id, "KILLED")


def _descendants(proc: Any) -> list[Any]:
    import psutil

    try:
        return list(proc.children(recursive=True))
    except psutil.Error:
        return []


def _is_tracker(proc: Any) -> bool:
    import psutil

    try:
        return any("resource_tracker" in part for part in proc.cmdline())
    except psutil.Error:
        return False


def _parent(sweep_dir: str | Path, uri: str) -> tuple[Any, str, Any] | None:
    """(client, parent run id, parent run) of the sweep in ``sweep_dir``, or None."""
    from mlflow.tracking import MlflowClient

    parent = parent_of(sweep_dir)
    if parent is None:
        return None
    client = MlflowClient(tracking_uri=uri)
    return client, parent, client.get_run(parent)


def progress(sweep_dir: str | Path, uri: str, final: bool) -> None:
    """Count the sweep's ended cells in the store; print and log done/total and the ETA; at the
    end (``final``), end the parent run FINISHED or FAILED."""
    found = _parent(sweep_dir, uri)
    if found is None:
        return
    client, parent, run = found
    total = int(run.data.tags.get(RUN.sweep_cells, "0"))
    children = _children(client, run)
    status = [c.info.status for c in children]
    ended = sum(s in ("FINISHED", "FAILED", "KILLED") for s in status)
    skipped = len({m.step for m in client.get_metric_history(parent, RUN.sweep_skipped)})
    done = min(total, ended + skipped)
    elapsed = time.time() - run.info.start_time / 1000
    eta = elapsed / done * (total - done) if done else float("nan")
    client.log_batch(parent, metrics=[
        _metric(RUN.sweep_done, done), _metric(RUN.sweep_finished, status.count("FINISHED")),
        _metric(RUN.sweep_failed, status.count("FAILED") + status.count("KILLED")), _metric(RUN.sweep_total, total),
    ])
    eta_text = f", ETA {eta / 60:.1f} min" if done and done < total else ""
    print(f"sweep{' ended' if final else ''}: {done}/{total} cells done ({status.count('FINISHED')} finished now, {skipped} skipped as "
          f"finished before, {status.count('FAILED') + status.count('KILLED')} failed){eta_text}",
          file=sys.stderr, flush=True)
    if final:
        if status.count("FINISHED"):
            log_figures(client, parent, uri, run.info.experiment_id)
        if status.count("FINISHED") + skipped >= total:
            client.set_terminated(parent, "FINISHED")
            return
        failed = failure_report(children, total - status.count("FINISHED") - skipped)
        _fail_parent(client, parent, failed)
        print(f"sweep: {failed}", file=sys.stderr, flush=True)
        sys.exit(1)  # a sweep with a failed cell fails; its parent says which, its cells' runs say why


def _children(client: Any, run: Any) -> list[Any]:
    """The cell runs of the sweep whose parent run is ``run``."""
    return client.search_runs([run.info.experiment_id], filter_string=f"tags.`{RUN.parent}` = '{run.info.run_id}'",
                              max_results=50_000)


def _fail_parent(client: Any, parent: str, report: str) -> None:
    """End the sweep's parent run FAILED, its description ``report`` (what did not finish, and why)."""
    client.set_tag(parent, "mlflow.note.content", report)
    client.set_terminated(parent, "FAILED")


def failure_report(children: list[Any], missing: int) -> str:
    """The parent run's description of a sweep that did not finish every cell: each failed or
    killed cell's run name and error, and how many cells left no run."""
    bad = [c for c in children if c.info.status in ("FAILED", "KILLED")]
    lines = [f"{missing} of the sweep's cells did not finish:"]
    lines += [f"- {c.info.run_name} ({c.info.status}, run {c.info.run_id}): "
              f"{c.data.tags.get(RUN.error, 'no error recorded')[:300]}" for c in bad]
    if (without := missing - len(bad)) > 0:
        lines.append(f"- {without} cell(s) left no run (failed before their run opened, or did not start)")
    return "\n".join(lines)


def cell_failed(job: int, err: BaseException) -> float:
    """A sweep's cell that failed: one line on stderr (its run, if it opened, ended FAILED with the
    traceback), and NaN as its objective, so the launcher goes on to the next cell and the sweep's
    end (:func:`progress`) fails the parent run."""
    print(f"kgad.run: cell #{job} FAILED: {type(err).__name__}: {err}", file=sys.stderr, flush=True)
    return float("nan")


def log_figures(client: Any, parent: str, uri: str, experiment_id: str) -> None:
    """The sweep's comparison on its parent run: the arms' final success and reward as bars
    (95% CI over seeds), their learning curves where the cells drew them, and the table as text,
    of the cells this parent ran (a resumed sweep's skipped cells belong to the earlier parent).
    A figure that cannot be drawn is named on stderr; the sweep's end is not stopped by it."""
    import tempfile

    from kgad.reports import curves, figures, tables

    experiment = client.get_experiment(experiment_id).name
    with tempfile.TemporaryDirectory(prefix="kgad-sweep-") as tmp:
        try:
            table = tables.rows(uri, experiment, parent=parent)
            client.log_text(parent, tables.markdown(table) + "\n", "comparison.md")
            client.log_artifact(parent, str(figures.ablation_bars(table, Path(tmp) / "ablation.png", experiment)))
            arms = curves.arms(uri, experiment, parent=parent)
            if arms:
                client.log_artifact(parent, str(curves.figure(arms, Path(tmp) / "learning_curves.png", experiment)))
        except Exception as err:  # noqa: BLE001 - pictures are a courtesy at the sweep's end
            print(f"sweep: its figures were not drawn ({type(err).__name__}: {err})", file=sys.stderr, flush=True)


def count_skipped(sweep_dir: str | Path, uri: str, job: int) -> None:
    """A cell skipped by resume counts as done on the parent run (it has no run of its own here):
    one point of ``sweep/skipped_cell`` at the cell's job number (append-only: race-free under
    parallel launchers)."""
    found = _parent(sweep_dir, uri)
    if found is not None:
        client, parent, _ = found
        client.log_batch(parent, metrics=[_metric(RUN.sweep_skipped, 1.0, step=job)])


def end_parent(sweep_dir: str | Path, uri: str, status: str) -> None:
    """End the parent run of the sweep in ``sweep_dir`` with ``status`` (KILLED on a signal)."""
    from mlflow.tracking import MlflowClient

    parent = parent_of(sweep_dir)
    if parent is not None:
        MlflowClient(tracking_uri=uri).set_terminated(parent, status)


def _metric(name: str, value: float, step: int = 0) -> Any:
    from mlflow.entities import Metric

    return Metric(name, float(value), int(time.time() * 1000), step)
