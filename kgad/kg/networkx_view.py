"""The knowledge graph as a :class:`networkx.MultiDiGraph` for graph algorithms.

Literal triples become node attributes, every other triple one edge (:func:`triple_count` adds them
back up). Deterministic: blank nodes carry the ids of :func:`kgad.kg.identifiers.blank_node_ids`.
"""

from __future__ import annotations

import networkx as nx
import rdflib

from kgad.kg.identifiers import literal_value, node_label, node_types, split_graph

__all__ = ["to_networkx", "triple_count"]


def to_networkx(graph: rdflib.Graph) -> nx.MultiDiGraph:
    """A networkx view of the graph for graph algorithms and drawing.

    Nodes are every IRI or blank node that is the subject of a triple or its non-literal object
    (predicates are nodes only where they also occur as subjects or objects, e.g. declared
    properties); the node key is the rdflib term. Node attributes:

    * ``uri``: the IRI, or ``_:b<n>`` for a blank node (the ids of :func:`~kgad.kg.identifiers.blank_node_ids`,
      the same as in :func:`~kgad.kg.cypher.to_cypher`);
    * ``label``: the ``rdfs:label`` (English or untagged first) or else the curie (``_:b<n>``);
    * ``types``: the curies of the node's ``rdf:type`` values, sorted;
    * ``literals``: curie of predicate -> Python value of the literal (``Literal.toPython()``; the
      lexical form where rdflib has no conversion), or a list of values (sorted by N3) where the node
      states several.

    Each triple whose object is an IRI or blank node is one edge subject -> object with key the
    predicate's curie and attribute ``predicate`` (the IRI); ``rdf:type`` triples are edges too.
    Literal triples are node attributes only, so the graph's triple count is the number of edges
    plus the number of literal values: :func:`triple_count` (``== len(graph)``).
    """
    split = split_graph(graph)
    view = nx.MultiDiGraph()
    for n in split.nodes:
        props = split.literals.get(n, {})
        view.add_node(
            n,
            uri=split.uri(n),
            label=node_label(split, n),
            types=[split.name(t) for t in node_types(split, n)],
            literals={
                split.name(p): (
                    literal_value(vals[0]) if len(vals) == 1 else [literal_value(v) for v in vals]
                )
                for p, vals in props.items()
            },
        )
    for s, p, o in split.edges:
        view.add_edge(s, o, key=split.name(p), predicate=p)
    return view


def triple_count(view: nx.MultiDiGraph) -> int:
    """The number of triples a :func:`to_networkx` view stands for: edges plus literal values."""
    values = 0
    for _, literals in view.nodes(data="literals", default={}):
        values += sum(len(v) if isinstance(v, list) else 1 for v in literals.values())
    return int(view.number_of_edges()) + values
