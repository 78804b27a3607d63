"""Loading the kgad knowledge graph (Turtle) and reading single facts from it with SPARQL.

Every query is a constant string, prepared once, and parameterised with ``initBindings`` only.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import rdflib
from rdflib.plugins.sparql import prepareQuery
from rdflib.plugins.sparql.sparql import Query
from rdflib.term import BNode, Identifier, Literal, Node, URIRef

#: Our ontology namespace.
KGAD = rdflib.Namespace("https://kgad.dev/ontology#")

#: Prefixes available to every query.
NAMESPACES: dict[str, rdflib.Namespace] = {
    "kgad": KGAD,
    "rdf": rdflib.Namespace(str(rdflib.RDF)),
    "rdfs": rdflib.Namespace(str(rdflib.RDFS)),
    "owl": rdflib.Namespace(str(rdflib.OWL)),
    "sh": rdflib.Namespace("http://www.w3.org/ns/shacl#"),
    "xsd": rdflib.Namespace(str(rdflib.XSD)),
    "dcterms": rdflib.Namespace("http://purl.org/dc/terms/"),
}

#: The shipped graph: a folder of Turtle files.
DEFAULT_PATH = Path(__file__).resolve().parent / "data"

#: The SHACL shapes every graph is validated against on load.
SHAPES_PATH = Path(__file__).resolve().parent / "shapes" / "kgad-shapes.ttl"

SH = rdflib.Namespace("http://www.w3.org/ns/shacl#")


class GraphError(ValueError):
    """The knowledge graph is malformed or lacks a fact; the message names the file, node and fact."""


@dataclass(frozen=True)
class Violation:
    """One SHACL validation result: the node, the property path and what is wrong."""

    focus: str
    path: str
    message: str
    severity: str = "Violation"
    value: str = ""  #: the offending value (sh:value), where the shape names one

    def __str__(self) -> str:
        return f"{self.focus} {self.path}: {self.message}"

    def as_dict(self) -> dict[str, str]:
        return {"focus": self.focus, "path": self.path, "message": self.message, "severity": self.severity}


class ShapeError(GraphError):
    """The graph does not conform to the SHACL shapes; ``violations`` lists every result."""

    def __init__(self, where_: str, violations: list[Violation]) -> None:
        self.violations = violations
        lines = "\n".join(f"  - {v}" for v in violations)
        super().__init__(f"{where_}: the graph violates {len(violations)} SHACL constraint(s):\n{lines}")


class KnowledgeGraph(rdflib.Graph):
    """An rdflib graph that remembers the files it was parsed from (for error messages)."""

    sources: tuple[str, ...] = ()


def prepare(text: str) -> Query:
    """Prepare a constant SPARQL query with the kgad prefixes."""
    return prepareQuery(text, initNs=NAMESPACES)


_VALUES = prepare("SELECT ?v (isNumeric(?v) AS ?numeric) WHERE { ?s ?p ?v }")


def where(graph: rdflib.Graph) -> str:
    """The file(s) a graph came from, for error messages."""
    sources = getattr(graph, "sources", ())
    return ", ".join(sources) if sources else "<in-memory graph>"


def curie(graph: rdflib.Graph, node: Node) -> str:
    """A short human-readable name of a node (``kgad:Egg``)."""
    if isinstance(node, URIRef):
        try:
            return graph.namespace_manager.curie(node, generate=False)
        except (KeyError, ValueError):
            return f"<{node}>"
    if isinstance(node, BNode):
        return f"_:{node}"
    return str(node)


def local_name(node: Node) -> str:
    """The part of an IRI after its last ``#`` or ``/``."""
    text = str(node)
    return text.rsplit("#", 1)[-1].rsplit("/", 1)[-1]


def rows(
    graph: rdflib.Graph, query: Query, bindings: Mapping[str, Node] | None = None
) -> list[tuple[Any, ...]]:
    """The result rows of a prepared SELECT query, parameterised only through ``initBindings``."""
    return [tuple(row) for row in graph.query(query, initBindings=dict(bindings or {}))]  # type: ignore[arg-type]


def values(graph: rdflib.Graph, subject: Node, prop: URIRef) -> list[tuple[Node, bool]]:
    """All objects of ``subject prop ?v``, each with whether it is a typed numeric literal."""
    found = rows(graph, _VALUES, {"s": subject, "p": prop})
    return [(value, bool(numeric is not None and numeric.toPython())) for value, numeric in found]


def _single(graph: rdflib.Graph, subject: Node, prop: URIRef) -> tuple[Node, bool] | None:
    found = values(graph, subject, prop)
    if len(found) > 1:
        raise GraphError(
            f"{where(graph)}: {curie(graph, subject)} states {len(found)} values of {curie(graph, prop)}; expected one"
        )
    return found[0] if found else None


def number(graph: rdflib.Graph, subject: Node, prop: URIRef, *, required: bool = True) -> float | None:
    """The single typed numeric value of ``subject prop``; GraphError if missing (when required) or untyped."""
    found = _single(graph, subject, prop)
    if found is None:
        if required:
            raise GraphError(f"{where(graph)}: {curie(graph, subject)} has no {curie(graph, prop)}")
        return None
    value, numeric = found
    if not numeric:
        raise GraphError(
            f"{where(graph)}: {curie(graph, subject)} {curie(graph, prop)} is {value.n3()}, "
            'not a typed numeric literal (write e.g. "1.0"^^xsd:double)'
        )
    assert isinstance(value, Literal)
    return float(value.toPython())


def text(graph: rdflib.Graph, subject: Node, prop: URIRef, *, required: bool = True) -> str | None:
    """The single literal value of ``subject prop`` as a string."""
    found = _single(graph, subject, prop)
    if found is None or not isinstance(found[0], Literal):
        if required:
            raise GraphError(f"{where(graph)}: {curie(graph, subject)} has no literal {curie(graph, prop)}")
        return None
    return str(found[0])


def node(graph: rdflib.Graph, subject: Node, prop: URIRef, *, required: bool = True) -> Identifier | None:
    """The single IRI or blank-node value of ``subject prop``."""
    found = _single(graph, subject, prop)
    if found is None or isinstance(found[0], Literal):
        if required:
            raise GraphError(f"{where(graph)}: {curie(graph, subject)} has no {curie(graph, prop)} link")
        return None
    return found[0]  # type: ignore[return-value]


def _parse(files: list[Path]) -> KnowledgeGraph:
    graph = KnowledgeGraph()
    for file in files:
        try:
            graph.parse(file, format="turtle")
        except OSError as exc:
            raise GraphError(f"{file}: the knowledge-graph file cannot be read ({exc.strerror})") from None
        except SyntaxError as exc:  # rdflib's BadSyntax is a SyntaxError
            line = getattr(exc, "lines", None)
            why = getattr(exc, "_why", None) or str(exc)
            at = f" line {line + 1}" if isinstance(line, int) else ""
            raise GraphError(f"{file}:{at} Turtle syntax error: {why}") from exc
        except Exception as exc:  # rdflib raises assorted errors on malformed terms
            raise GraphError(f"{file}: cannot parse Turtle: {exc}") from exc
    graph.sources = tuple(str(f) for f in files)
    graph.namespace_manager.bind("kgad", KGAD, override=True, replace=True)
    return graph


_RESULTS = prepare(
    """SELECT ?focus ?path ?message ?severity ?value WHERE {
        ?report sh:result ?r . ?r sh:focusNode ?focus ; sh:resultSeverity ?severity .
        OPTIONAL { ?r sh:resultPath ?path } OPTIONAL { ?r sh:resultMessage ?message }
        OPTIONAL { ?r sh:value ?value }
    }"""
)


@functools.lru_cache(maxsize=1)
def _shapes() -> rdflib.Graph:
    return rdflib.Graph().parse(SHAPES_PATH, format="turtle")


def validate(graph: rdflib.Graph) -> list[Violation]:
    """SHACL-validate ``graph`` against :data:`SHAPES_PATH`; the violations, sorted (empty: conforms)."""
    import pyshacl  # slow to import; only needed here

    _, results, _ = pyshacl.validate(graph, shacl_graph=_shapes(), inference="none", advanced=True)
    assert isinstance(results, rdflib.Graph)
    found = set()
    for focus, path, message, severity, value in rows(results, _RESULTS):
        found.add(
            Violation(
                focus=curie(graph, focus),
                path=curie(graph, path) if path is not None else "",
                message=str(message) if message is not None else "",
                severity=local_name(severity),
                value=(curie(graph, value) if isinstance(value, URIRef) else str(value)) if value is not None else "",
            )
        )
    return sorted(found, key=lambda v: (v.focus, v.path, v.message))


def check(graph: rdflib.Graph) -> None:
    """Raise :class:`ShapeError` listing every violation unless ``graph`` conforms to the shapes."""
    violations = validate(graph)
    if violations:
        raise ShapeError(where(graph), violations)


def _turtle_files(path: Path) -> list[Path]:
    if path.is_dir():
        if not os.access(path, os.R_OK | os.X_OK):
            raise GraphError(f"{path}: the knowledge-graph folder cannot be read (permission denied)")
        files = sorted(path.glob("*.ttl"))
        if not files:
            raise GraphError(f"{path}: folder holds no *.ttl file")
        return files
    if not path.is_file():
        raise GraphError(f"{path}: no such knowledge-graph file or folder")
    return [path]


def _load(path: Path, shacl: bool) -> KnowledgeGraph:
    graph = _parse(_turtle_files(path))
    if shacl:
        check(graph)
    return graph


@functools.lru_cache(maxsize=4)
def _load_cached(path: Path, mtime: float) -> KnowledgeGraph:
    return _load(path, True)


def _mtime(path: Path) -> float:
    files = _turtle_files(path)
    return max(f.stat().st_mtime for f in files) + len(files)


def graph_digest(path: str | os.PathLike[str] | None = None) -> str:
    """A short digest of the graph's Turtle files (names and bytes): what a run's design came from."""
    import hashlib

    resolved = DEFAULT_PATH if path is None else Path(path).resolve()
    h = hashlib.sha256()
    for file in _turtle_files(resolved):
        try:
            h.update(file.name.encode() + b"\0" + file.read_bytes() + b"\0")
        except OSError as exc:
            raise GraphError(f"{file}: the knowledge-graph file cannot be read ({exc.strerror})") from None
    return h.hexdigest()[:16]


def load_graph(path: str | os.PathLike[str] | None = None, *, shacl: bool = True) -> rdflib.Graph:
    """Parse a Turtle file or a folder of ``*.ttl`` files (default: the shipped graph), and
    validate it against the SHACL shapes (``shacl=False`` skips that, e.g. to report violations).

    A Turtle syntax error raises :class:`GraphError` naming the file and line; a graph that
    violates the shapes raises :class:`ShapeError` listing every violation. The shipped graph's
    parse is cached (until one of its files changes): treat the returned graph as read-only.
    """
    resolved = DEFAULT_PATH if path is None else Path(path).resolve()
    if resolved == DEFAULT_PATH and shacl:
        return _load_cached(resolved, _mtime(resolved))
    return _load(resolved, shacl)
