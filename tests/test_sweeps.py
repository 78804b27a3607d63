"""Sweeps that lose nothing: a signal ends the cell's run KILLED with its streamed curves and no
worker left behind; a rerun skips the FINISHED cells; writers starting together on a new store all
record their runs."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import psutil
import pytest
from mlflow.tracking import MlflowClient

from kgad.tracking.contract import RUN
from kgad.tracking.store import store_lock

#: these tests run many processes on the machine's cores: `make test` runs them alone, after the rest
pytestmark = pytest.mark.serial

SEEDS = (1, 2, 3, 4)


#: The launchers a sweep is stopped and resumed under: Hydra's basic one (the cells in this
#: process, one after the other) and joblib's (two cells at a time in worker processes).
#: Under basic each cell's frames are collected by 2 worker processes; under joblib by the
#: cell's own process (2 cells at a time on 2 cores, one process each).
LAUNCHERS = {"basic": ["hydra/launcher=basic", "budget.train_workers=2"],
             "joblib": ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "budget.train_workers=1"]}


def sweep(tmp_path: Path, launcher: str = "basic") -> subprocess.Popen[str]:
    """4 cells of 4 batches each."""
    args = [sys.executable, "-m", "kgad.run", "-m", f"seed={','.join(map(str, SEEDS))}", "budget=smoke",
            "budget.total_frames=64", "sim.arm=floating", "sim.gif=false", "quiet=true",
            f"tracking.uri=sqlite:///{tmp_path}/mlflow.db", "tracking.experiment=sweep",
            f"hydra.sweep.dir={tmp_path}/multirun", *LAUNCHERS[launcher]]
    return subprocess.Popen(args, cwd=tmp_path, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def all_runs(tmp_path: Path, parents: bool = False) -> list:
    """The cells' runs (``parents``: the sweeps' parent runs instead)."""
    if not (tmp_path / "mlflow.db").exists():
        return []
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    with store_lock(uri):  # a reader's first access would race the cell's creation of the schema
        client = MlflowClient(uri)
        exp = client.get_experiment_by_name("sweep")
        found = [] if exp is None else client.search_runs([exp.experiment_id])
    return [r for r in found if (RUN.sweep in r.data.tags) == parents]


# The basic launcher's case (100 s, the cells in the sweep's own process) runs in `make test-full`:
# the suite's budget; joblib's, where the signal must reach worker processes, runs in `make test`.
@pytest.mark.slow
@pytest.mark.parametrize("launcher", [pytest.param("basic", marks=pytest.mark.full), "joblib"])
def test_a_sweep_stopped_by_sigterm_mid_cell_resumes_without_repeating_its_finished_cells(tmp_path, launcher):
    proc = sweep(tmp_path, launcher)
    deadline = time.monotonic() + 300
    while True:  # wait for a cell begun after one FINISHED to be training, its curve points in the store
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()[1][-3000:]
        found = all_runs(tmp_path)
        ended = [r.info.end_time for r in found if r.info.status == "FINISHED"]
        # a cell that began with the finished one (joblib's second) may be at its own end: not that one
        later = [r for r in found if r.info.status == "RUNNING" and ended and r.info.start_time >= min(ended)]
        if any(m.startswith("train/") for r in later for m in r.data.metrics):
            break
        time.sleep(0.3)
    workers = psutil.Process(proc.pid).children(recursive=True)
    assert len(workers) >= 2  # the collector's worker processes (and the launcher's)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, err[-3000:]
    assert "stopped by SIGTERM" in err
    _, alive = psutil.wait_procs(workers, timeout=30)
    assert not alive, f"worker processes left running: {alive}"
    first = {r.info.run_id: r for r in all_runs(tmp_path)}
    assert not [r for r in first.values() if r.info.status == "RUNNING"]
    killed = [r for r in first.values() if r.info.status == "KILLED"]
    assert 1 <= len(killed) <= (1 if launcher == "basic" else 2)  # the cells in progress
    assert all("SIGTERM" in r.data.tags["error"] for r in killed)
    assert any(m.startswith("train/") for r in killed for m in r.data.metrics)  # streamed before the signal
    finished = {r.info.run_id for r in first.values() if r.info.status == "FINISHED"}

    proc = sweep(tmp_path, launcher)
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err[-3000:]
    assert err.count("skipped: run") == len(finished)
    final = all_runs(tmp_path)
    assert not [r for r in final if r.info.status == "RUNNING"]
    done = [r for r in final if r.info.status == "FINISHED"]
    assert sorted(int(r.data.tags["seed"]) for r in done) == list(SEEDS)  # every cell FINISHED once
    assert finished <= {r.info.run_id for r in done}  # the finished ones were kept, not redone
    # each sweep has its parent run: the stopped one KILLED, the resumed one FINISHED, holding
    # the cells it ran as children and counting the skipped ones as done
    stopped, resumed = sorted(all_runs(tmp_path, parents=True), key=lambda r: r.info.start_time)
    assert (stopped.info.status, resumed.info.status) == ("KILLED", "FINISHED")
    assert resumed.data.tags["cells"] == str(len(SEEDS)) and resumed.data.metrics["sweep/done"] == len(SEEDS)
    children = [r for r in final if r.data.tags.get(RUN.parent) == resumed.info.run_id]
    assert len(children) == len(SEEDS) - len(finished)
    assert f"sweep ended: {len(SEEDS)}/{len(SEEDS)} cells done" in err
    # the resumed sweep's comparison of the cells it ran, on its parent run, for the UI
    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    assert {"ablation.png", "comparison.md"} <= {a.path for a in client.list_artifacts(resumed.info.run_id)}


WRITER = textwrap.dedent("""
    import sys, time
    from kgad.tracking.store import cell_run
    time.sleep(max(0.0, float(sys.argv[2]) - time.time()))  # start together
    with cell_run(sys.argv[1], "together", "writer") as run:
        run.log_metrics({"x": 1.0})
""")


def test_four_writers_starting_together_on_a_new_store_all_record_their_runs(tmp_path):
    uri = f"sqlite:///{tmp_path}/new.db"
    start = f"{time.time() + 8:.3f}"  # after the four interpreters have imported mlflow
    procs = [subprocess.Popen([sys.executable, "-c", WRITER, uri, start], stderr=subprocess.PIPE, text=True,
                              env={**os.environ, "PYTHONWARNINGS": "ignore"}) for _ in range(4)]
    errors = [p.communicate(timeout=120)[1] for p in procs]
    assert [p.returncode for p in procs] == [0] * 4, "\n".join(e[-1500:] for e in errors)
    client = MlflowClient(uri)
    (exp,) = [e for e in client.search_experiments() if e.name == "together"]
    runs = client.search_runs([exp.experiment_id])
    assert len(runs) == 4 and {r.info.status for r in runs} == {"FINISHED"}


@pytest.mark.slow
@pytest.mark.parametrize("launcher", [pytest.param("basic", marks=pytest.mark.full), "joblib"])
def test_a_sweep_with_a_failing_cell_runs_the_rest_and_ends_its_parent_failed_naming_it(tmp_path, launcher):
    """The parent stayed RUNNING and the sweep exited 1 with Hydra's traceback (the basic launcher's
    cells take the same path in the sweep's process: `make test-full` runs it)."""
    args = [sys.executable, "-m", "kgad.run", "-m", "parameter.value=5,0.05", "budget=smoke", "sim.arm=floating",
            "sim.gif=false", "quiet=true", f"tracking.uri=sqlite:///{tmp_path}/mlflow.db", "tracking.experiment=sweep",
            f"hydra.sweep.dir={tmp_path}/multirun", *LAUNCHERS[launcher]]
    proc = subprocess.run(args, cwd=tmp_path, text=True, capture_output=True, timeout=300)
    assert proc.returncode == 1, proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr and "cell #0 FAILED: DesignError" in proc.stderr
    cells = {r.data.tags[RUN.value] if RUN.value in r.data.tags else "none": r for r in all_runs(tmp_path)}
    assert sorted(r.info.status for r in cells.values()) == ["FAILED", "FINISHED"]  # the good cell still ran
    (parent,) = all_runs(tmp_path, parents=True)
    assert parent.info.status == "FAILED"
    failed = next(r for r in cells.values() if r.info.status == "FAILED")
    note = parent.data.tags["mlflow.note.content"]
    assert failed.info.run_name in note and "above the feasible range" in note


def _wait_for(predicate, proc: subprocess.Popen[str], timeout: float = 300.0):
    """Poll ``predicate()`` until it returns something truthy (the process must stay alive)."""
    deadline = time.monotonic() + timeout
    while not (found := predicate()):
        assert proc.poll() is None and time.monotonic() < deadline, (proc.communicate()[1] or "")[-3000:]
        time.sleep(0.3)
    return found


def _training(tmp_path: Path) -> list:
    """The cells' RUNNING runs that have streamed a training curve point."""
    return [r for r in all_runs(tmp_path) if r.info.status == "RUNNING" and any(m.startswith("train/")
                                                                                for m in r.data.metrics)]


@pytest.mark.slow
def test_a_killed_joblib_worker_leaves_no_run_running(tmp_path):
    """kill -9 of one worker ended the sweep with TerminatedWorkerError and left the parent and both
    in-flight cells RUNNING for ever."""
    args = [sys.executable, "-m", "kgad.run", "-m", "seed=1,2", "budget=smoke", "budget.total_frames=1600",
            "sim.arm=floating", "sim.gif=false", "quiet=true", f"tracking.uri=sqlite:///{tmp_path}/mlflow.db",
            "tracking.experiment=sweep", f"hydra.sweep.dir={tmp_path}/multirun", *LAUNCHERS["joblib"]]
    proc = subprocess.Popen(args, cwd=tmp_path, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    (victim, *_) = _wait_for(lambda: _training(tmp_path), proc)
    os.kill(int(victim.data.tags[RUN.pid]), signal.SIGKILL)
    _, err = proc.communicate(timeout=180)
    assert proc.returncode != 0
    runs = {r.info.run_id: r for r in all_runs(tmp_path)}
    assert not [r for r in runs.values() if r.info.status == "RUNNING"], err[-3000:]
    assert runs[victim.info.run_id].info.status == "KILLED"
    (parent,) = all_runs(tmp_path, parents=True)
    assert parent.info.status == "FAILED" and "did not finish" in parent.data.tags["mlflow.note.content"]


@pytest.mark.slow
def test_a_killed_cell_is_told_from_a_live_one_and_reaped(tmp_path):
    """A kill -9'd cell stayed RUNNING with no way to tell it from a live one."""
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    args = [sys.executable, "-m", "kgad.run", "budget=smoke", "budget.total_frames=1600", "sim.arm=floating",
            "sim.gif=false", "quiet=true", f"tracking.uri={uri}", "tracking.experiment=sweep"]
    live = subprocess.Popen(args, cwd=tmp_path, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    _wait_for(lambda: _training(tmp_path), live)
    doomed = subprocess.Popen(args + ["seed=1"], cwd=tmp_path, text=True, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE)
    (victim,) = _wait_for(lambda: [r for r in _training(tmp_path) if r.data.tags[RUN.seed] == "1"], doomed)
    doomed.kill()
    doomed.wait()
    reaper = subprocess.run([sys.executable, "-m", "kgad.tracking", "reap", "--tracking-uri", uri], text=True,
                            capture_output=True, timeout=120)
    assert reaper.returncode == 0, reaper.stderr
    assert '"reaped": 1' in reaper.stdout and victim.info.run_id in reaper.stderr  # the live cell is left alone
    runs = {r.info.run_id: r for r in all_runs(tmp_path)}
    assert runs[victim.info.run_id].info.status == "KILLED"
    assert "is gone" in runs[victim.info.run_id].data.tags[RUN.reaped]
    from kgad.tracking.store import artifact_scratch

    assert not artifact_scratch(victim.info.run_id).exists()  # the killed cell's scratch folder is removed
    assert [r.info.status for r in runs.values() if r.info.run_id != victim.info.run_id] == ["RUNNING"]
    live.kill()
    live.wait()


@pytest.mark.slow
def test_a_cell_stopped_by_sigterm_in_its_first_batch_exits_and_ends_its_run_killed(tmp_path):
    """Stopped before its first batch came back (no weights sent to the workers yet), the cell
    printed that its run ends KILLED, then hung for ever at the interpreter's exit: the signal's
    traceback kept the collector alive, and its weight-sync scheme's ``__del__`` waited on a queue
    thread that could not start any more. With its progress bars, as a user runs it: quiet=true did
    not hang."""
    args = [sys.executable, "-m", "kgad.run", "budget=smoke", "budget.total_frames=1600",
            "budget.frames_per_batch=1600", "budget.train_workers=2", "sim.arm=floating", "sim.gif=false",
            f"tracking.uri=sqlite:///{tmp_path}/mlflow.db", "tracking.experiment=sweep"]
    log = tmp_path / "stderr.txt"  # read as it comes: the training bar says the collector is built
    with log.open("w") as stderr:
        cell = subprocess.Popen(args, cwd=tmp_path, text=True, stdout=subprocess.DEVNULL, stderr=stderr)
    _wait_for(lambda: "train ppo" in log.read_text(), cell)
    workers = [p for p in psutil.Process(cell.pid).children() if "spawn_main" in " ".join(p.cmdline())]
    assert len(workers) == 2
    time.sleep(1)  # the workers are stepping their envs: the first batch (1,600 attempts) is far off
    assert not _training(tmp_path)
    cell.send_signal(signal.SIGTERM)
    try:
        cell.wait(timeout=90)
    except subprocess.TimeoutExpired:
        for proc in [cell, *workers]:
            proc.kill()
        pytest.fail(f"the stopped cell did not exit within 90 s: {log.read_text()[-2000:]}")
    err = log.read_text()
    assert cell.returncode == 128 + signal.SIGTERM, err[-3000:]
    _, alive = psutil.wait_procs(workers, timeout=30)
    assert not alive, f"worker processes left running: {alive}"
    (run,) = all_runs(tmp_path)
    assert run.info.status == "KILLED" and "SIGTERM" in run.data.tags["error"]


@pytest.mark.slow
def test_a_tracking_server_that_dies_mid_cell_fails_the_cell_within_a_minute_and_its_spool_replays(tmp_path):
    """The cell hung ~12 minutes in MLflow's retries, exited 1 with a traceback, and lost its records."""
    port = free_port()
    server_cmd = [sys.executable, "-m", "mlflow", "server", "--backend-store-uri", f"sqlite:///{tmp_path}/s.db",
                  "--default-artifact-root", str(tmp_path / "art"), "--host", "127.0.0.1", "--port", str(port),
                  "--workers", "1"]
    uri = f"http://127.0.0.1:{port}"
    server = subprocess.Popen(server_cmd, cwd=tmp_path, start_new_session=True, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    try:
        from kgad.tracking.uri import healthy

        deadline = time.monotonic() + 120
        while not healthy(uri):
            assert time.monotonic() < deadline and server.poll() is None
            time.sleep(0.5)
        cell = subprocess.Popen([sys.executable, "-m", "kgad.run", "budget=smoke", "budget.total_frames=3200",
                                 "sim.arm=floating", "sim.gif=false", "quiet=true", f"tracking.uri={uri}"],
                                cwd=tmp_path, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        client = MlflowClient(uri)

        def training() -> list:
            exp = client.get_experiment_by_name("kgad")
            return [] if exp is None else [r for r in client.search_runs([exp.experiment_id])
                                           if any(m.startswith("train/") for m in r.data.metrics)]

        (run,) = _wait_for(training, cell)
        os.killpg(server.pid, signal.SIGKILL)
        server.wait()
        killed = time.monotonic()
        _, err = cell.communicate(timeout=90)
        assert time.monotonic() - killed < 60, "the cell outlived a dead server by a minute"
        assert cell.returncode == 1 and "Traceback" not in err, err[-3000:]
        assert err.count("stopped answering") == 1 and "Retrying" not in err, err[-3000:]
        spool = tmp_path / "kgad-spool" / run.info.run_id
        assert (spool / "records.jsonl").is_file()
        server = subprocess.Popen(server_cmd, cwd=tmp_path, start_new_session=True, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 120
        while not healthy(uri):
            assert time.monotonic() < deadline and server.poll() is None
            time.sleep(0.5)
        replay = subprocess.run([sys.executable, "-m", "kgad.tracking", "replay", str(spool)], text=True,
                                capture_output=True, timeout=120)
        assert replay.returncode == 0, replay.stderr
        after = client.get_run(run.info.run_id)
        assert after.info.status == "FAILED" and "stopped answering" in after.data.tags[RUN.error]
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(server.pid, signal.SIGKILL)


def free_port() -> int:
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@pytest.mark.slow
def test_two_identical_sweeps_at_once_split_the_cells_and_the_table_counts_each_once(tmp_path):
    """The same sweep started twice at once ran every cell twice, and the tables averaged the
    duplicates as if they were seeds."""
    def start(name: str) -> subprocess.Popen[str]:
        args = [sys.executable, "-m", "kgad.run", "-m", "seed=1,2", "budget=smoke", "sim.arm=floating",
                "sim.gif=false", "quiet=true", f"tracking.uri=sqlite:///{tmp_path}/mlflow.db",
                "tracking.experiment=sweep", f"hydra.sweep.dir={tmp_path}/{name}", *LAUNCHERS["basic"]]
        return subprocess.Popen(args, cwd=tmp_path, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)

    sweeps = [start("a"), start("b")]
    errs = [p.communicate(timeout=600)[1] for p in sweeps]
    assert [p.returncode for p in sweeps] == [0, 0], errs[0][-2000:] + errs[1][-2000:]
    finished = [r for r in all_runs(tmp_path) if r.info.status == "FINISHED"]
    hashes = [r.data.tags[RUN.config_hash] for r in finished]
    assert len(hashes) == len(set(hashes)) == 2  # one FINISHED run per cell
    assert all(p.info.status == "FINISHED" for p in all_runs(tmp_path, parents=True))
    from kgad.reports.tables import first_of_each_cell

    twin = finished[0]
    done, twins = first_of_each_cell([*finished, twin])  # a duplicate, as two stores merged would give
    assert len(done) == len(finished) and twins == [twin]
