"""Writing to the graph: new triples appended to one Turtle file, atomically and SHACL-checked.

The append is atomic, one writer at a time, and only if the whole graph still conforms to the
shapes.

Used by the write-back of design experience (:mod:`kgad.kg.experience`) and by the triples that
knowledge extraction adds (:mod:`kgad.extract`). A crash or an invalid result leaves the file as
it was; concurrent writers take turns (an exclusive lock on ``.<stem>.lock`` beside the target);
the target keeps its permissions (a new file gets 0666 less the umask).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path

import rdflib

from kgad.kg.graph import DEFAULT_PATH, check


def resolve(path: str | os.PathLike[str] | None) -> Path:
    """The graph's path: a Turtle file or a folder of them (None: the shipped graph)."""
    return DEFAULT_PATH if path is None else Path(path).resolve()


def target_file(path: str | os.PathLike[str] | None, file_name: str) -> Path:
    """Where new triples go: ``file_name`` in the graph's folder, or the graph file itself."""
    resolved = resolve(path)
    return resolved / file_name if resolved.is_dir() else resolved


@contextlib.contextmanager
def locked(target: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``.<target stem>.lock`` beside the target (writers wait for each other)."""
    lock = target.parent / f".{target.stem}.lock"
    with open(lock, "a+") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def graph_files(path: str | os.PathLike[str] | None, target: Path, base: Sequence[Path] = ()) -> list[Path]:
    """The Turtle files that make the graph the target belongs to, without the target: the
    graph's folder's files (or none for a graph file), then ``base`` (files a lone graph file
    builds on, e.g. the shipped ontology)."""
    resolved = resolve(path)
    files = sorted(resolved.glob("*.ttl")) if resolved.is_dir() else []
    return [f for f in [*files, *base] if f.resolve() != target.resolve()]


def candidate_graph(path: str | os.PathLike[str] | None, target: Path, candidate: Path,
                    base: Sequence[Path] = ()) -> rdflib.Graph:
    """The graph as it would be with ``candidate`` in place of ``target``."""
    graph = rdflib.Graph()
    for file in [*graph_files(path, target, base), candidate]:
        graph.parse(file, format="turtle")
    return graph


def append_atomically(target: Path, new: rdflib.Graph, path: str | os.PathLike[str] | None, header: str,
                      base: Sequence[Path] = ()) -> None:
    """Append ``new`` to ``target`` (``header`` starts a new file) through a temporary file that
    is parsed and SHACL-checked with the rest of the graph before it replaces the target; raises
    :class:`kgad.kg.ShapeError` (the target untouched) if the result would not conform. Call it
    under :func:`locked`."""
    old = target.read_text(encoding="utf-8") if target.exists() else ""
    head = "" if old else header
    text = old + ("\n" if old and not old.endswith("\n") else "") + head + new.serialize(format="turtle")
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    tmp = Path(tmp_name)
    try:
        umask = os.umask(0)  # mkstemp makes the file 0600: give it the target's mode
        os.umask(umask)
        os.chmod(tmp, (target.stat().st_mode & 0o7777) if target.exists() else (0o666 & ~umask))
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        check(candidate_graph(path, target, tmp, base))
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
