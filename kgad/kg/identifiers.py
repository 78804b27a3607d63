"""Stable names of the knowledge graph's nodes, shared by its exports.

Blank nodes get stable ids ``b0``, ``b1``, ... (:func:`blank_node_ids`) that depend on the graph's
content, not on the random ids rdflib gave them when parsing, so two parses of the same Turtle export
to the same text and the same picture. :func:`split_graph` sorts a graph into its nodes, their literal
values and its relation triples (:class:`Split`, which also names each node by IRI or curie);
:func:`literal_value`, :func:`node_label` and :func:`node_types` read a node's values, label and types.
"""

from __future__ import annotations

import hashlib
from collections import defaultdict
from dataclasses import dataclass, field
from typing import Any

import rdflib
from rdflib.namespace import RDF, RDFS
from rdflib.term import BNode, Literal, Node

from kgad.kg.graph import curie

__all__ = ["Split", "blank_node_ids", "literal_value", "node_label", "node_types", "split_graph"]


def _digest(*parts: object) -> str:
    return hashlib.sha1(repr(parts).encode("utf-8")).hexdigest()


def blank_node_ids(graph: rdflib.Graph) -> dict[BNode, str]:
    """Stable ids ``"b0"``, ``"b1"``, ... of the graph's blank nodes.

    Blank nodes are ordered by what they state (their triples' N3 with other blank nodes written
    ``_``), ties broken by colour refinement (Weisfeiler-Leman over the graph's triples, individualising
    one member of a tied class until every blank node has its own colour). The ids therefore follow
    from the graph's content: two parses of the same Turtle get the same ids, and ids move little
    when unrelated triples change. Exact (up to automorphism) for tree-shaped blank nodes, which is
    all Turtle's ``[ ... ]`` syntax makes.
    """
    outgoing: dict[BNode, list[tuple[Node, Node]]] = defaultdict(list)
    incoming: dict[BNode, list[tuple[Node, Node]]] = defaultdict(list)
    for s, p, o in graph:
        if isinstance(s, BNode):
            outgoing[s].append((p, o))
        if isinstance(o, BNode):
            incoming[o].append((s, p))
    blanks = sorted(set(outgoing) | set(incoming), key=str)
    if not blanks:
        return {}

    def ground(term: Node) -> str:
        return "_" if isinstance(term, BNode) else term.n3()

    readable = {
        b: (
            tuple(sorted((ground(s), ground(p)) for s, p in incoming[b])),
            tuple(sorted((ground(p), ground(o)) for p, o in outgoing[b])),
        )
        for b in blanks
    }
    colour = _refine({b: _digest(readable[b]) for b in blanks}, incoming, outgoing)
    while True:
        members: dict[str, list[BNode]] = defaultdict(list)
        for b in blanks:
            members[colour[b]].append(b)
        tied = [(len(group), c) for c, group in members.items() if len(group) > 1]
        if not tied:
            break
        _, chosen_colour = min(tied)
        chosen = members[chosen_colour][0]  # members of a tied class are interchangeable
        colour[chosen] = _digest(chosen_colour, "individualised")
        colour = _refine(colour, incoming, outgoing)
    order = sorted(blanks, key=lambda b: (readable[b], colour[b]))
    return {b: f"b{i}" for i, b in enumerate(order)}


def _refine(
    colour: dict[BNode, str],
    incoming: dict[BNode, list[tuple[Node, Node]]],
    outgoing: dict[BNode, list[tuple[Node, Node]]],
) -> dict[BNode, str]:
    """Refine a colouring of blank nodes by their neighbours' colours until the partition is stable."""
    classes = len(set(colour.values()))
    while True:

        def term(t: Node, current: dict[BNode, str] = colour) -> str:
            return current[t] if isinstance(t, BNode) else t.n3()

        new = {
            b: _digest(
                c,
                sorted((term(s), term(p)) for s, p in incoming.get(b, ())),
                sorted((term(p), term(o)) for p, o in outgoing.get(b, ())),
            )
            for b, c in colour.items()
        }
        count = len(set(new.values()))
        if count == classes:
            return colour
        colour, classes = new, count


# ---------------------------------------------------------------------------------------------
# The graph split into nodes, literal properties and relations
# ---------------------------------------------------------------------------------------------


@dataclass
class Split:
    """A graph's nodes (sorted), literal values per node and predicate, and relation triples."""

    graph: rdflib.Graph
    ids: dict[BNode, str]
    nodes: list[Node] = field(default_factory=list)
    literals: dict[Node, dict[Node, list[Literal]]] = field(default_factory=dict)
    edges: list[tuple[Node, Node, Node]] = field(default_factory=list)

    def uri(self, term: Node) -> str:
        """The IRI of a node, or ``_:b<n>`` for a blank node."""
        if isinstance(term, BNode):
            return f"_:{self.ids[term]}"
        return str(term)

    def name(self, term: Node) -> str:
        """The curie of an IRI (``kgad:Egg``), or ``_:b<n>`` for a blank node."""
        if isinstance(term, BNode):
            return f"_:{self.ids[term]}"
        return curie(self.graph, term)

    def key(self, term: Node) -> tuple[int, int, str]:
        """Sort key: IRIs (by IRI) before blank nodes (by number)."""
        if isinstance(term, BNode):
            return (1, int(self.ids[term][1:]), "")
        return (0, 0, str(term))


def split_graph(graph: rdflib.Graph) -> Split:
    split = Split(graph=graph, ids=blank_node_ids(graph))
    nodes: set[Node] = set()
    literals: dict[Node, dict[Node, list[Literal]]] = defaultdict(lambda: defaultdict(list))
    for s, p, o in graph:
        nodes.add(s)
        if isinstance(o, Literal):
            literals[s][p].append(o)
        else:
            nodes.add(o)
            split.edges.append((s, p, o))
    split.nodes = sorted(nodes, key=split.key)
    split.literals = {
        n: {
            p: sorted(vals, key=lambda lit: lit.n3())
            for p, vals in sorted(props.items(), key=lambda i: str(i[0]))
        }
        for n, props in literals.items()
    }
    split.edges.sort(key=lambda t: (split.key(t[0]), str(t[1]), split.key(t[2])))
    return split


def literal_value(literal: Literal) -> Any:
    """The Python value of a literal (its lexical form where rdflib has no conversion)."""
    value = literal.toPython()
    return str(literal) if isinstance(value, Literal) else value


def node_label(split: Split, term: Node) -> str:
    labels = split.literals.get(term, {}).get(RDFS.label, [])
    if labels:
        best = min(labels, key=lambda lit: (lit.language not in (None, "en"), str(lit)))
        return str(best)
    return split.name(term)


def node_types(split: Split, term: Node) -> list[Node]:
    return sorted(split.graph.objects(term, RDF.type), key=split.key)
