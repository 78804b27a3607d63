"""Liveness of RUNNING runs: a cell's heartbeat, and the reaper that ends the runs of dead cells.

A run that a ``kill -9``, a dead worker or a lost machine left RUNNING looks like a live one for
ever. So every cell's run carries its host and process id and a heartbeat tag (epoch seconds)
that the cell renews every :data:`HEARTBEAT_S` seconds from a thread (:class:`Heartbeat`). A
RUNNING run is *stale* (:func:`stale_reason`) when its process is gone on this host, or its
heartbeat is older than ``stale_after`` seconds (default :data:`STALE_AFTER_S`), or it never had
one and started that long ago. :func:`reap` ends stale runs KILLED with a tag saying why (and
removes their cells' scratch folders on this host); every
sweep start reaps its experiment, and ``python -m kgad.tracking reap`` reaps on demand. Tables
count FINISHED runs only, so a stale run is never a result.
"""

from __future__ import annotations

import contextlib
import os
import socket
import threading
import time
from typing import Any

from kgad.tracking.contract import RUN

#: Seconds between two heartbeats of a live cell.
HEARTBEAT_S = 30.0
#: A RUNNING run whose heartbeat is older than this is stale (several missed beats: a cell busy in
#: one long physics call still beats, from its own thread).
STALE_AFTER_S = 180.0


def identity_tags() -> dict[str, str]:
    """The tags that say where a run's cell lives: host, process id, and a first heartbeat."""
    return {RUN.host: socket.gethostname(), RUN.pid: str(os.getpid()), RUN.heartbeat: str(int(time.time()))}


class Heartbeat:
    """Renews a run's heartbeat tag every :data:`HEARTBEAT_S` s from a daemon thread until
    :meth:`stop`. A failed renewal (a store busy for a moment) is tried again at the next beat."""

    def __init__(self, client: Any, run_id: str, interval: float = HEARTBEAT_S) -> None:
        self.client, self.run_id, self.interval = client, run_id, interval
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._beat, name=f"kgad-heartbeat-{run_id[:8]}", daemon=True)
        self._thread.start()

    def _beat(self) -> None:
        while not self._stop.wait(self.interval):
            with contextlib.suppress(Exception):
                self.client.set_tag(self.run_id, RUN.heartbeat, str(int(time.time())))

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)


def _process_gone(pid: int, started_s: float) -> bool:
    """Whether process ``pid`` of this host no longer runs the cell that started at ``started_s``
    (gone, or its id reused by a process created after the run)."""
    import psutil

    try:
        return bool(psutil.Process(pid).create_time() > started_s + 1.0)
    except psutil.NoSuchProcess:
        return True
    except psutil.Error:
        return False


def stale_reason(run: Any, stale_after: float = STALE_AFTER_S, now: float | None = None) -> str | None:
    """Why the RUNNING ``run`` is stale, or None if it may be alive (see the module docstring)."""
    if run.info.status != "RUNNING":
        return None
    now = time.time() if now is None else now
    tags = run.data.tags
    started = run.info.start_time / 1000
    if tags.get(RUN.host) == socket.gethostname() and tags.get(RUN.pid, "").isdigit():
        if _process_gone(int(tags[RUN.pid]), started):
            return f"its process {tags[RUN.pid]} on {tags[RUN.host]} is gone"
    beat = tags.get(RUN.heartbeat)
    if beat is None:
        age = now - started
        return f"it has no heartbeat and started {age:.0f} s ago" if age > stale_after else None
    age = now - float(beat)
    return f"its last heartbeat is {age:.0f} s old (stale after {stale_after:.0f} s)" if age > stale_after else None


def reap(uri: str, experiments: list[str] | None = None, stale_after: float = STALE_AFTER_S,
         dry_run: bool = False) -> list[tuple[Any, str]]:
    """End KILLED every stale RUNNING run of ``experiments`` (all of the store's if None), each with
    the tags :attr:`RUN.error` and :attr:`RUN.reaped` saying why; returns (run, reason) of each
    (nothing is changed with ``dry_run``)."""
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=uri)
    if experiments is None:
        ids = [e.experiment_id for e in client.search_experiments()]
    else:
        ids = [e.experiment_id for name in experiments if (e := client.get_experiment_by_name(name)) is not None]
    if not ids:
        return []
    found = client.search_runs(ids, filter_string="attributes.status = 'RUNNING'", max_results=50_000)
    reaped = [(run, why) for run in found if (why := stale_reason(run, stale_after)) is not None]
    import shutil

    from kgad.tracking.store import artifact_scratch

    for run, why in reaped if not dry_run else []:
        message = f"Stale: ended KILLED by the reaper at {time.strftime('%Y-%m-%d %H:%M:%S')}: {why}"
        with contextlib.suppress(Exception):  # one run that cannot be ended does not stop the others
            client.set_tag(run.info.run_id, RUN.reaped, why)
            client.set_tag(run.info.run_id, RUN.error, message)
            client.set_terminated(run.info.run_id, "KILLED")
        if run.data.tags.get(RUN.host) == socket.gethostname():  # the dead cell's scratch folder
            shutil.rmtree(artifact_scratch(run.info.run_id), ignore_errors=True)
    return reaped
