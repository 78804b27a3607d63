"""What a tracking store's URI must be: a writable SQLite file or a server that answers (standard library only)."""

from __future__ import annotations

import os
import urllib.error
import urllib.request
from pathlib import Path

#: The project's tracking store: a SQLite file in the folder the command runs in.
DEFAULT_URI = "sqlite:///mlflow.db"
#: Where a cell spools what a store that stopped answering could not take (kgad.tracking.store.StoreGone).
DEFAULT_SPOOL = "kgad-spool"


class StoreError(ValueError):
    """A tracking store that cannot work; the message names the key, the URI and what is allowed."""


def _refuse(key: str, value: object, allowed: str) -> StoreError:
    return StoreError(f"{key}={value!r} is not allowed: {allowed}")


def healthy(uri: str, timeout: float = 2.0) -> bool:
    """Whether an MLflow server answers ``/health`` at ``uri``."""
    try:
        with urllib.request.urlopen(f"{uri.rstrip('/')}/health", timeout=timeout) as reply:
            return bool(reply.status == 200)
    except (urllib.error.URLError, OSError, ValueError):
        return False


#: The URI schemes of the stores MLflow opens itself (SQLAlchemy databases; a driver may follow a
#: ``+``, e.g. postgresql+psycopg2://); http and https are servers.
DATABASE_SCHEMES: tuple[str, ...] = ("sqlite", "postgresql", "mysql", "mssql")

#: The first bytes of every SQLite database file.
SQLITE_HEADER = b"SQLite format 3\x00"


def check_tracking_uri(uri: str, key: str = "tracking.uri", create: bool = True) -> None:
    """Refuse a tracking store that cannot work: a SQLite store whose folder does not exist or
    cannot be written, or whose file is not a SQLite database (with ``create=False``, reading a
    store, also a file that does not exist); a server (``http://``, ``https://``) that does not
    answer MLflow's ``/health`` (MLflow itself would retry for minutes); a plain folder (MLflow 3
    refuses its file store). Database URIs MLflow opens itself (``postgresql://``, ...) are left to it."""
    if uri.startswith(("http://", "https://")):
        if not healthy(uri, timeout=5.0):
            raise _refuse(key, uri, "no MLflow tracking server answers there (start one with `make server`, "
                                    "or use a SQLite store: sqlite:///<file>.db)")
        return
    if "://" not in uri or uri.startswith("file:"):
        raise _refuse(key, uri, "MLflow 3 refuses a plain folder (its file store): use sqlite:///<file>.db "
                                "or a tracking server, http://<host>:<port>")
    scheme = uri.split("://", 1)[0].split("+", 1)[0]
    if scheme not in DATABASE_SCHEMES:
        raise _refuse(key, uri, f"MLflow has no store of scheme {scheme!r}: use sqlite:///<file>.db, a tracking "
                                f"server (http://, https://) or a database ({', '.join(DATABASE_SCHEMES[1:])}://)")
    if not uri.startswith("sqlite:///"):
        return
    path = Path(uri.removeprefix("sqlite:///"))
    if path.is_file():
        try:
            with path.open("rb") as fh:
                head = fh.read(len(SQLITE_HEADER))
        except OSError as err:
            raise _refuse(key, uri, f"{path} cannot be read ({err.strerror})") from None
        if head and head != SQLITE_HEADER:
            raise _refuse(key, uri, f"{path} is not a SQLite database (an MLflow store is sqlite:///<file>.db)")
        if not head and not create:
            raise _refuse(key, uri, f"{path} is empty (no store to read; the cells create it)")
        if create and not (os.access(path, os.W_OK) and os.access(path.parent, os.W_OK)):
            raise _refuse(key, uri, f"{path} or its folder cannot be written (a cell writes its runs there, "
                                    "and SQLite its journal beside it)")
        return
    if not create:
        raise _refuse(key, uri, f"{path} does not exist (no store to read)")
    folder = path.parent
    if not folder.is_dir() or not os.access(folder, os.W_OK):
        raise _refuse(key, uri, f"the folder {folder} does not exist or cannot be written "
                                f"(the store is created there)")


#: MLflow's HTTP retry settings for a cell (MLflow's own default retries a dead server for ~12
#: minutes): a dead server costs a few seconds per call, and a cell ends within a minute.
#: A value the user set in the environment is kept.
HTTP_RETRIES: dict[str, str] = {"MLFLOW_HTTP_REQUEST_MAX_RETRIES": "2", "MLFLOW_HTTP_REQUEST_BACKOFF_FACTOR": "1",
                                "MLFLOW_HTTP_REQUEST_BACKOFF_JITTER": "0.5", "MLFLOW_HTTP_REQUEST_TIMEOUT": "15"}


def bound_http_retries() -> None:
    """Set :data:`HTTP_RETRIES` in this process's environment where not set (read by MLflow's
    REST client at each request; the launcher's workers inherit them)."""
    for key, value in HTTP_RETRIES.items():
        os.environ.setdefault(key, value)
