"""A tracking server for several machines: ``mlflow server`` over a PostgreSQL backend store.

``python -m kgad.tracking.server`` (or ``make server``) keeps a PostgreSQL cluster and the artifacts in one
folder (``.kgad-server/`` by default: ``pgdata/``, ``artifacts/``, the logs), creates the cluster
and its ``mlflow`` database the first time, starts PostgreSQL on 127.0.0.1 only (no Unix socket,
password authentication; the password lives in ``pgpass``, mode 0600, never on a command line) and
then ``mlflow server`` with that backend store, serving the artifacts itself. It runs until
SIGINT or SIGTERM, then stops both. Cells reach it with ``tracking=server`` (or
``tracking.uri=http://<host>:<port>``).

The MLflow server binds to 127.0.0.1 by default; ``--host 0.0.0.0 --allowed-hosts <name>:<port>``
serves other machines (put it behind your network's access control: MLflow has no login here).
PostgreSQL itself always listens on 127.0.0.1: only the MLflow server talks to it.
"""

from __future__ import annotations

import argparse
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from kgad.tracking.uri import healthy

#: The database role and the database of the backend store.
ROLE, DATABASE = "kgad", "mlflow"
#: The system account PostgreSQL runs as when the server is started by root (initdb refuses root).
DB_ACCOUNT = "postgres"


class ServerError(RuntimeError):
    """The tracking server cannot start; the message says what to do."""


@dataclass(frozen=True)
class Server:
    """Where the server keeps its state and where it listens."""

    root: Path  #: the folder of the cluster, the artifacts and the logs
    host: str = "127.0.0.1"  #: the MLflow server's address (127.0.0.1: this machine only)
    port: int = 5000  #: the MLflow server's port
    pg_port: int = 5433  #: PostgreSQL's port on 127.0.0.1 (not 5432: a system cluster may hold it)
    allowed_hosts: str | None = None  #: MLflow's --allowed-hosts (needed when host is not local)
    workers: int = 2  #: MLflow server worker processes

    @property
    def uri(self) -> str:
        """The tracking URI cells use (``tracking.uri``)."""
        host = "127.0.0.1" if self.host in ("0.0.0.0", "::") else self.host
        return f"http://{host}:{self.port}"

    @property
    def pgdata(self) -> Path:
        return self.root / "pgdata"

    @property
    def artifacts(self) -> Path:
        return self.root / "artifacts"

    @property
    def pgpass(self) -> Path:
        return self.root / "pgpass"

    @property
    def backend_store_uri(self) -> str:
        return f"postgresql+psycopg2://{ROLE}@127.0.0.1:{self.pg_port}/{DATABASE}"


def pg_bindir() -> Path:
    """The folder of PostgreSQL's server programs (Debian keeps them in /usr/lib/postgresql/<v>/bin)."""
    found = shutil.which("initdb")
    if found:
        return Path(found).resolve().parent
    versions = sorted(Path("/usr/lib/postgresql").glob("*/bin/initdb"), key=lambda p: int(p.parts[-3]))
    if versions:
        return versions[-1].parent
    raise ServerError("PostgreSQL's server programs (initdb, pg_ctl) are not installed: "
                      "install them with `apt-get install postgresql` (Debian, Ubuntu)")


def _as_db_account(cmd: Sequence[str]) -> list[str]:
    """Run PostgreSQL's programs as :data:`DB_ACCOUNT` when we are root (they refuse root)."""
    if os.geteuid() != 0:
        return list(cmd)
    if shutil.which("runuser") is None:
        raise ServerError("started as root, PostgreSQL must run as another account, and `runuser` is missing")
    return ["runuser", "-u", DB_ACCOUNT, "--", *cmd]


def _env(server: Server) -> dict[str, str]:
    return {**os.environ, "PGPASSFILE": str(server.pgpass)}


def _run(cmd: Sequence[str], server: Server, what: str) -> None:
    done = subprocess.run(cmd, capture_output=True, text=True, env=_env(server), check=False)
    if done.returncode:
        raise ServerError(f"{what} failed (exit {done.returncode}): {(done.stderr or done.stdout).strip()[-2000:]}")


def _port_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def _write_private(path: Path, text: str) -> None:
    """Write ``text`` to a file only its owner can read, from its creation on."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as fh:
        fh.write(text)


def init_cluster(server: Server) -> bool:
    """Create the cluster (once): a superuser role :data:`ROLE` with a random password, password
    authentication for every connection. Returns whether it was created now."""
    if (server.pgdata / "PG_VERSION").is_file():
        return False
    bindir = pg_bindir()
    server.root.mkdir(mode=0o755 if os.geteuid() == 0 else 0o700, parents=True, exist_ok=True)
    password = secrets.token_urlsafe(24)
    pwfile = server.root / "initdb.pw"
    _write_private(pwfile, password + "\n")
    _write_private(server.pgpass, f"127.0.0.1:{server.pg_port}:*:{ROLE}:{password}\n")
    if os.geteuid() == 0:  # PostgreSQL runs as DB_ACCOUNT: it owns its files
        shutil.chown(server.root, DB_ACCOUNT)
        for path in (pwfile, server.pgpass):
            shutil.chown(path, DB_ACCOUNT)
        if subprocess.run(_as_db_account(["test", "-w", str(server.root)]), check=False).returncode:
            pwfile.unlink()
            raise ServerError(f"PostgreSQL runs as '{DB_ACCOUNT}' (started by root), which cannot reach "
                              f"{server.root}: a folder above it is closed to other accounts; choose a --dir "
                              f"it can reach (e.g. under /srv or /tmp), or start the server as another user")
    try:
        _run(_as_db_account([str(bindir / "initdb"), "-D", str(server.pgdata), "-U", ROLE, "--pwfile", str(pwfile),
                             "--auth", "scram-sha-256", "-E", "UTF8", "--no-instructions"]),
             server, "initdb (creating the PostgreSQL cluster)")
    finally:
        pwfile.unlink(missing_ok=True)
    return True


def start_postgres(server: Server) -> None:
    """Start PostgreSQL on 127.0.0.1:``pg_port`` (TCP only) and create the database once."""
    if not _port_free(server.pg_port):
        raise ServerError(f"port {server.pg_port} on 127.0.0.1 is taken: stop what holds it or choose "
                          f"another with --pg-port")
    bindir = pg_bindir()
    options = f"-c listen_addresses=127.0.0.1 -c unix_socket_directories='' -p {server.pg_port}"
    _run(_as_db_account([str(bindir / "pg_ctl"), "-D", str(server.pgdata), "-l", str(server.root / "postgres.log"),
                         "-w", "-t", "60", "-o", options, "start"]), server, "starting PostgreSQL")
    probe = subprocess.run([str(bindir / "psql"), "-h", "127.0.0.1", "-p", str(server.pg_port), "-U", ROLE,
                            "-d", "postgres", "-tAc", f"SELECT 1 FROM pg_database WHERE datname = '{DATABASE}'"],
                           capture_output=True, text=True, env=_env(server), check=False)
    if probe.returncode:
        raise ServerError(f"PostgreSQL does not answer on 127.0.0.1:{server.pg_port}: {probe.stderr.strip()}")
    if probe.stdout.strip() != "1":
        _run([str(bindir / "createdb"), "-h", "127.0.0.1", "-p", str(server.pg_port), "-U", ROLE, DATABASE],
             server, f"creating the database {DATABASE!r}")


def stop_postgres(server: Server) -> None:
    """Stop the cluster (fast shutdown: open sessions are rolled back)."""
    subprocess.run(_as_db_account([str(pg_bindir() / "pg_ctl"), "-D", str(server.pgdata), "-m", "fast", "-w",
                                   "stop"]), capture_output=True, env=_env(server), check=False)


def mlflow_command(server: Server) -> list[str]:
    """The ``mlflow server`` command line (the backend store's password comes from PGPASSFILE)."""
    cmd = [sys.executable, "-m", "mlflow", "server", "--backend-store-uri", server.backend_store_uri,
           "--artifacts-destination", server.artifacts.resolve().as_uri(), "--serve-artifacts",
           "--host", server.host, "--port", str(server.port), "--workers", str(server.workers)]
    if server.allowed_hosts:
        cmd += ["--allowed-hosts", server.allowed_hosts]
    return cmd


@contextmanager
def running(server: Server, ready_timeout: float = 120.0) -> Iterator[subprocess.Popen[bytes]]:
    """PostgreSQL and the MLflow server, up (``/health`` answers) while inside, both stopped after."""
    if not _port_free(server.port):  # else another server's /health would answer for this one
        raise ServerError(f"port {server.port} is taken: stop what holds it or choose another with --port")
    init_cluster(server)
    server.artifacts.mkdir(parents=True, exist_ok=True)
    proc: subprocess.Popen[bytes] | None = None
    try:
        start_postgres(server)
        with open(server.root / "mlflow.log", "ab") as log:
            proc = subprocess.Popen(mlflow_command(server), stdout=log, stderr=subprocess.STDOUT, env=_env(server),
                                    start_new_session=True)
        deadline = time.monotonic() + ready_timeout
        while not healthy(server.uri):
            if proc.poll() is not None:
                raise ServerError(f"mlflow server exited with {proc.returncode}; see {server.root / 'mlflow.log'}")
            if time.monotonic() > deadline:
                raise ServerError(f"mlflow server did not answer at {server.uri} within {ready_timeout:.0f} s; "
                                  f"see {server.root / 'mlflow.log'}")
            time.sleep(0.5)
        yield proc
    finally:
        if proc is not None and proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        stop_postgres(server)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m kgad.tracking.server", description=__doc__.split("\n\n")[0])
    parser.add_argument("--dir", type=Path, default=Path(".kgad-server"),
                        help="the folder of the PostgreSQL cluster, the artifacts and the logs (default: .kgad-server)")
    parser.add_argument("--host", default="127.0.0.1", help="the MLflow server's address (default: 127.0.0.1)")
    parser.add_argument("--port", type=int, default=5000, help="the MLflow server's port (default: 5000)")
    parser.add_argument("--pg-port", type=int, default=5433, help="PostgreSQL's port on 127.0.0.1 (default: 5433)")
    parser.add_argument("--allowed-hosts", default=None,
                        help="MLflow's --allowed-hosts, e.g. 'myhost:5000' when --host is not 127.0.0.1")
    args = parser.parse_args(argv)
    for key, port in (("--port", args.port), ("--pg-port", args.pg_port)):
        if not 1 <= port <= 65535:
            parser.error(f"{key}={port} is not allowed: it must be a TCP port in [1, 65535]")
    server = Server(root=args.dir.resolve(), host=args.host, port=args.port, pg_port=args.pg_port,
                    allowed_hosts=args.allowed_hosts)
    stop = {"signal": 0}

    def interrupt(signum: int, frame: object) -> None:  # while starting: unwind, stopping what started
        raise KeyboardInterrupt

    def on_signal(signum: int, frame: object) -> None:  # once up: leave the wait loop
        stop["signal"] = signum

    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, interrupt)
    try:
        with running(server) as proc:
            for sig in (signal.SIGTERM, signal.SIGINT):
                signal.signal(sig, on_signal)
            print(f"kgad.tracking.server: ready: tracking.uri={server.uri} (use tracking=server); PostgreSQL "
                  f"{server.backend_store_uri}, artifacts in {server.artifacts}; Ctrl-C stops both", flush=True)
            while proc.poll() is None and not stop["signal"]:
                time.sleep(0.5)
            if not stop["signal"]:
                print(f"kgad.tracking.server: mlflow server exited with {proc.returncode}; see {server.root / 'mlflow.log'}",
                      file=sys.stderr)
                return 1
    except ServerError as err:
        print(f"kgad.tracking.server: error: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("kgad.tracking.server: stopped while starting", file=sys.stderr)
        return 130
    print("kgad.tracking.server: stopped (MLflow server and PostgreSQL)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
