"""Exports of the knowledge graph for Neo4j: a Cypher script and neosemantics (n10s) Turtle.

* :func:`to_cypher`: a Cypher script (``cypher-shell -f kgad.cypher``) of ``MERGE`` statements.
* :func:`to_neosemantics_turtle`: Turtle with skolemised blank nodes for neosemantics (n10s);
  :func:`deskolemize` undoes the skolemisation.

Both are pure and deterministic: blank nodes get the stable ids of
:func:`kgad.kg.identifiers.blank_node_ids`.
"""

from __future__ import annotations

import datetime as dt
import decimal
import math
from collections import defaultdict

import rdflib
from rdflib.namespace import XSD
from rdflib.term import BNode, Literal, Node, URIRef

from kgad.kg.graph import local_name
from kgad.kg.identifiers import Split, blank_node_ids, node_types, split_graph

__all__ = [
    "SKOLEM_PREFIX",
    "cypher_name",
    "cypher_string",
    "deskolemize",
    "to_cypher",
    "to_neosemantics_turtle",
]

#: Skolem IRIs of blank nodes (RDF 1.1 section 3.5): ``SKOLEM_PREFIX + "b<n>"``.
SKOLEM_PREFIX = "https://kgad.dev/.well-known/genid/"

_CYPHER_ESCAPES = {
    "\\": "\\\\",
    '"': '\\"',
    "\n": "\\n",
    "\r": "\\r",
    "\t": "\\t",
    "\b": "\\b",
    "\f": "\\f",
}


def cypher_string(text: str) -> str:
    """A double-quoted Cypher string literal of ``text`` (backslash, quote and control characters escaped)."""
    out = []
    for ch in text:
        if ch in _CYPHER_ESCAPES:
            out.append(_CYPHER_ESCAPES[ch])
        elif ord(ch) < 0x20 or ch in "\x7f\u2028\u2029":
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def cypher_name(name: str) -> str:
    """A backtick-quoted Cypher name (label, relationship type or property key)."""
    return "`" + name.replace("`", "``") + "`"


def _cypher_float(value: float) -> str:
    if math.isnan(value):
        return "0.0/0.0"
    if math.isinf(value):
        return "1.0/0.0" if value > 0 else "-1.0/0.0"
    text = repr(float(value))
    return text.replace("e+", "e")  # Cypher exponents take no '+'


def _cypher_value(literal: Literal) -> tuple[str, str]:
    """(kind, Cypher expression) of a literal; kinds tell which values may share a list."""
    value = literal.toPython()
    if isinstance(value, Literal) or isinstance(value, str):
        return "string", cypher_string(str(literal))
    if isinstance(value, bool):
        return "boolean", "true" if value else "false"
    if isinstance(value, int):
        if -(2**63) <= value < 2**63:
            return "integer", str(value)
        return "string", cypher_string(str(literal))
    if isinstance(value, float):
        return "float", _cypher_float(value)
    if isinstance(value, decimal.Decimal):
        return "float", _cypher_float(float(value))
    if isinstance(value, dt.datetime):
        fn = "localdatetime" if value.tzinfo is None else "datetime"
        return fn, f"{fn}({cypher_string(value.isoformat())})"
    if isinstance(value, dt.date):
        return "date", f"date({cypher_string(value.isoformat())})"
    if isinstance(value, dt.time):
        fn = "localtime" if value.tzinfo is None else "time"
        return fn, f"{fn}({cypher_string(value.isoformat())})"
    if literal.datatype in (XSD.duration, XSD.dayTimeDuration, XSD.yearMonthDuration):
        return "duration", f"duration({cypher_string(str(literal))})"
    return "string", cypher_string(str(literal))


def _cypher_values(literals: list[Literal]) -> str:
    """One value, or a homogeneous list (Neo4j arrays hold one type): ints widen to floats, else strings."""
    typed = [_cypher_value(lit) for lit in literals]
    if len(typed) == 1:
        return typed[0][1]
    kinds = {kind for kind, _ in typed}
    if len(kinds) == 1:
        items = [text for _, text in typed]
    elif kinds == {"integer", "float"}:
        items = [_cypher_float(float(lit.toPython())) for lit in literals]
    else:
        items = [cypher_string(str(lit)) for lit in literals]
    return "[" + ", ".join(items) + "]"


def _property_names(split: Split) -> dict[Node, str]:
    """Property key of each literal predicate: its local name, or ``prefix_local`` where two
    predicates share a local name (or the local name is the reserved ``uri``)."""
    predicates = sorted({p for props in split.literals.values() for p in props}, key=str)
    by_local: dict[str, list[Node]] = defaultdict(list)
    for p in predicates:
        by_local[local_name(p) or str(p)].append(p)
    names: dict[Node, str] = {}
    for local, group in by_local.items():
        for p in group:
            if len(group) == 1 and local != "uri":
                names[p] = local
            else:
                short = split.name(p)
                names[p] = short.replace(":", "_", 1) if not short.startswith("<") else str(p)
    return names


def to_cypher(graph: rdflib.Graph) -> str:
    """A Cypher script that builds the graph in Neo4j (``cypher-shell -f kgad.cypher``).

    The layout follows neosemantics: every node (as in :func:`~kgad.kg.networkx_view.to_networkx`)
    is one ``MERGE (n:Resource {uri: "..."}) SET ...;`` line that adds its ``rdf:type`` local names
    as labels and its literals as properties (key: the predicate's local name, ``prefix_local`` on a
    clash; numbers, booleans and dates typed; several values a list). Blank nodes get
    ``uri: "_:b<n>"`` (:func:`blank_node_ids`). Every non-literal triple (``rdf:type`` included) is
    one ``MATCH (a:Resource {uri: ...}), (b:Resource {uri: ...}) MERGE (a)-[:`local` {uri: "<predicate
    IRI>"}]->(b);`` line. Lines are sorted, so the output is deterministic and diffs are meaningful.
    """
    split = split_graph(graph)
    names = _property_names(split)
    lines = [
        f"// kgad knowledge graph: {len(split.nodes)} nodes, {len(split.edges)} relationships,"
        f" from {len(graph)} triples (kgad.kg.cypher.to_cypher).",
        "CREATE CONSTRAINT n10s_unique_uri IF NOT EXISTS FOR (r:Resource) REQUIRE r.uri IS UNIQUE;",
    ]
    for n in split.nodes:
        sets = []
        labels = sorted({local_name(t) or str(t) for t in node_types(split, n) if isinstance(t, URIRef)})
        if labels:
            sets.append("n:" + ":".join(cypher_name(label) for label in labels))
        props = split.literals.get(n, {})
        for p in sorted(props, key=lambda p: names[p]):
            sets.append(f"n.{cypher_name(names[p])} = {_cypher_values(props[p])}")
        statement = f"MERGE (n:Resource {{uri: {cypher_string(split.uri(n))}}})"
        if sets:
            statement += " SET " + ", ".join(sets)
        lines.append(statement + ";")
    for s, p, o in split.edges:
        lines.append(
            f"MATCH (a:Resource {{uri: {cypher_string(split.uri(s))}}}), "
            f"(b:Resource {{uri: {cypher_string(split.uri(o))}}}) "
            f"MERGE (a)-[:{cypher_name(local_name(p) or str(p))} {{uri: {cypher_string(str(p))}}}]->(b);"
        )
    return "\n".join(lines) + "\n"


def _skolemised(graph: rdflib.Graph) -> rdflib.Graph:
    ids = blank_node_ids(graph)

    def sk(term: Node) -> Node:
        return URIRef(SKOLEM_PREFIX + ids[term]) if isinstance(term, BNode) else term

    out = rdflib.Graph()
    for prefix, namespace in graph.namespaces():
        out.bind(prefix, namespace, override=True, replace=True)
    out.bind("genid", rdflib.Namespace(SKOLEM_PREFIX), override=True, replace=True)
    for s, p, o in graph:
        out.add((sk(s), sk(p), sk(o)))
    return out


def to_neosemantics_turtle(graph: rdflib.Graph) -> str:
    """Turtle of the graph with blank nodes skolemised to ``SKOLEM_PREFIX + "b<n>"``; import with
    ``CALL n10s.graphconfig.init(); CALL n10s.rdf.import.inline($turtle, "Turtle");`` (after the
    ``n10s_unique_uri`` constraint on ``:Resource(uri)``)."""
    return _skolemised(graph).serialize(format="turtle")


def deskolemize(graph: rdflib.Graph) -> rdflib.Graph:
    """A copy of ``graph`` with the ``SKOLEM_PREFIX`` IRIs of :func:`to_neosemantics_turtle` back as blank nodes."""
    blanks: dict[str, BNode] = {}

    def de(term: Node) -> Node:
        if isinstance(term, URIRef) and str(term).startswith(SKOLEM_PREFIX):
            return blanks.setdefault(str(term), BNode())
        return term

    out = rdflib.Graph()
    for prefix, namespace in graph.namespaces():
        out.bind(prefix, namespace, override=True, replace=True)
    for s, p, o in graph:
        out.add((de(s), de(p), de(o)))
    return out
