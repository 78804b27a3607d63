"""What a drawing of the knowledge graph shows (:func:`make_drawing`).

The drawn nodes, their kinds and colours, the arcs between them, the highlighted nodes and their
positions.

Nodes are coloured by kind (:data:`KIND_COLORS`); the ``highlight`` nodes (default: the
``kgad:DesignExperience`` write-back, :func:`experience_nodes`) are drawn larger in
:data:`HIGHLIGHT_COLOR`. :mod:`kgad.kg.draw` renders a :class:`Drawing` as a PNG or an HTML page.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable
from dataclasses import dataclass

import rdflib
from rdflib.namespace import OWL, RDF, RDFS, SH, XSD
from rdflib.term import BNode, Node, URIRef

from kgad.kg.graph import KGAD, local_name
from kgad.kg.identifiers import Split, literal_value, node_label, node_types, split_graph
from kgad.kg.layout import layout_positions

__all__ = [
    "EDGE_COLOR",
    "HIGHLIGHT_COLOR",
    "KIND_COLORS",
    "KIND_NAMES",
    "Arc",
    "Drawing",
    "LAYERS",
    "experience_nodes",
    "layer_nodes",
    "make_drawing",
    "node_hover",
    "node_size",
    "node_text",
    "task_nodes",
]

#: Fill colour of each kind of drawn node (see :func:`kgad.kg.draw.render_png`).
KIND_COLORS: dict[str, str] = {
    "class": "#8e7cc3",
    "parameter": "#e69138",
    "rule": "#3d85c6",
    "object": "#38761d",
    "material": "#93c47d",
    "quantity": "#f1c232",
    "instance": "#76a5af",
    "experience": "#c27ba0",
    "blank": "#b7b7b7",
}

#: Legend text of each kind.
KIND_NAMES: dict[str, str] = {
    "class": "class",
    "parameter": "design parameter",
    "rule": "rule",
    "object": "task object",
    "material": "material",
    "quantity": "quantity",
    "instance": "other instance",
    "experience": "design experience",
    "blank": "rule input / blank node",
}

#: Colour of highlighted nodes and their edges (the "updated results" of the write-back).
HIGHLIGHT_COLOR = "#e6194b"

#: Colour of the other edges.
EDGE_COLOR = "#9a9a9a"

_VOCABULARIES = tuple(str(ns) for ns in (RDF, RDFS, OWL, XSD, SH))
_PROPERTY_TYPES = frozenset(
    {
        RDF.Property,
        OWL.ObjectProperty,
        OWL.DatatypeProperty,
        OWL.AnnotationProperty,
        OWL.FunctionalProperty,
        OWL.TransitiveProperty,
        OWL.SymmetricProperty,
        OWL.InverseFunctionalProperty,
    }
)
_CLASS_TYPES = frozenset({OWL.Class, RDFS.Class})


def experience_nodes(graph: rdflib.Graph) -> set[Node]:
    """The ``kgad:DesignExperience`` nodes (experiment results written back into the graph)."""
    return set(graph.subjects(RDF.type, KGAD.DesignExperience))


@dataclass(frozen=True)
class Arc:
    """A drawn edge: one relation triple, or a collapsed blank node (parent -> value)."""

    source: Node
    target: Node
    name: str  # drawn text
    title: str  # hover text
    predicate: Node


@dataclass
class Drawing:
    """The drawn part of a graph: nodes with kind and position, arcs, highlighted nodes."""

    split: Split
    nodes: list[Node]
    kind: dict[Node, str]
    highlighted: set[Node]
    arcs: list[Arc]
    pos: dict[Node, tuple[float, float]]

    def is_hot(self, arc: Arc) -> bool:
        return arc.source in self.highlighted or arc.target in self.highlighted


def _vocabulary(term: Node) -> bool:
    return isinstance(term, URIRef) and str(term).startswith(_VOCABULARIES)


def _superclasses(graph: rdflib.Graph) -> dict[Node, set[Node]]:
    """Each class with all its (reflexive, transitive) rdfs:subClassOf superclasses."""
    direct: dict[Node, set[Node]] = defaultdict(set)
    for sub, sup in graph.subject_objects(RDFS.subClassOf):
        direct[sub].add(sup)
    closure: dict[Node, set[Node]] = {}
    for start in list(direct):
        seen = {start}
        todo = [start]
        while todo:
            for sup in direct.get(todo.pop(), ()):
                if sup not in seen:
                    seen.add(sup)
                    todo.append(sup)
        closure[start] = seen
    return closure


def _kind_of(split: Split, term: Node, supers: dict[Node, set[Node]]) -> str:
    graph = split.graph
    types = set(graph.objects(term, RDF.type))
    classes: set[Node] = set()
    for t in types:
        classes |= supers.get(t, {t})
    if KGAD.DesignExperience in classes:
        return "experience"
    if (
        types & _CLASS_TYPES
        or (term, RDFS.subClassOf, None) in graph
        or (None, RDFS.subClassOf, term) in graph
    ):
        return "class"
    for cls, kind in (
        (KGAD.DesignParameter, "parameter"),
        (KGAD.Rule, "rule"),
        (KGAD.GraspObject, "object"),
        (KGAD.Material, "material"),
        (KGAD.DerivedQuantity, "quantity"),
    ):
        if cls in classes:
            return kind
    if types & _PROPERTY_TYPES:
        return "quantity"
    if isinstance(term, BNode):
        return "blank"
    return "instance"


def _short(text: str, limit: int = 32) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


def node_text(split: Split, term: Node) -> str:
    """Text drawn on a node: an IRI's local name; a blank node's first short string literal
    (a rule input's ``kgad:argument``, a reward weight's ``kgad:field``)."""
    if isinstance(term, BNode):
        props = split.literals.get(term, {})
        for p in sorted(props, key=split.name):
            value = literal_value(props[p][0])
            if isinstance(value, str) and len(value) <= 40:
                return _short(value, 24)
        return ""
    return _short(local_name(term) or split.name(term))


def node_hover(split: Split, term: Node, max_lines: int = 24) -> str:
    """Hover text of a node: its name, label, types and literal values."""
    lines = [split.name(term)]
    label = node_label(split, term)
    if label != split.name(term):
        lines.append(f"label: {label}")
    types = [split.name(t) for t in node_types(split, term)]
    if types:
        lines.append("a " + ", ".join(types))
    for p, vals in split.literals.get(term, {}).items():
        if p == RDFS.label:
            continue
        shown = ", ".join(_short(str(v), 120) for v in vals)
        lines.append(f"{split.name(p)} = {shown}")
    if len(lines) > max_lines:
        lines = lines[: max_lines - 1] + [f"... ({len(lines) - max_lines + 1} more)"]
    return "\n".join(lines)


#: The model's layers (paper 3.1.1) by the names ``show --layer`` takes.
LAYERS: dict[str, URIRef] = {"category": KGAD.CategoryLayer, "capability": KGAD.CapabilityParameterLayer,
                             "implementation": KGAD.ImplementationLayer}


def layer_nodes(graph: rdflib.Graph, layers: Iterable[str]) -> set[Node]:
    """The nodes in any of ``layers`` (names of :data:`LAYERS`): a node lies in the layer of its
    class (``rdf:type?/rdfs:subClassOf*/kgad:layer``); ValueError naming the allowed names."""
    chosen = list(layers)
    unknown = [name for name in chosen if name not in LAYERS]
    if unknown:
        raise ValueError(f"layer {unknown[0]!r} is not allowed: choose from {', '.join(LAYERS)}")
    query = ("SELECT DISTINCT ?n WHERE { ?n rdf:type?/rdfs:subClassOf*/kgad:layer ?layer . VALUES ?layer { "
             + " ".join(f"<{LAYERS[name]}>" for name in chosen) + " } }")
    return {row[0] for row in graph.query(query, initNs={"rdf": RDF, "rdfs": RDFS, "kgad": KGAD})}  # type: ignore[index]


def task_nodes(graph: rdflib.Graph, task: str, hops: int = 2) -> set[Node]:
    """What the graph says about one task's object: the nodes within ``hops`` arcs of it (either
    direction, not through ``rdf:type`` or ``rdfs:subClassOf``, which would reach everything), and
    their classes. ValueError naming the graph's tasks for an unknown one."""
    from kgad.kg.entities import object_node

    start = object_node(graph, task)
    near: set[Node] = {start}
    frontier: set[Node] = {start}
    skip = (RDF.type, RDFS.subClassOf)
    for _ in range(hops):
        found: set[Node] = set()
        for node in frontier:
            found |= {o for p, o in graph.predicate_objects(node) if p not in skip and not isinstance(o, rdflib.Literal)}
            found |= {s for s, p in graph.subject_predicates(node) if p not in skip}
        frontier = found - near
        near |= found
    return near | {c for n in near for c in graph.objects(n, RDF.type)}


def make_drawing(graph: rdflib.Graph, highlight: Iterable[Node] | None, collapse: bool,
                 only: set[Node] | None = None) -> Drawing:
    """Choose, classify and lay out the drawn nodes (among ``only``, if given: a layer's or a
    task's part of the graph, :func:`layer_nodes`, :func:`task_nodes`; a rule input's blank node
    goes with its rule).

    Left out: RDF/RDFS/OWL/XSD/SHACL vocabulary IRIs, the ontology header, SHACL shapes, property
    declarations that no domain triple uses as a value (``kgad:mass`` stays: rule inputs name it),
    and blank nodes hanging only off left-out nodes. With ``collapse``, a blank node with one parent
    and IRI values (a rule input ``[ kgad:argument "mass" ; kgad:quantity kgad:mass ]``) is drawn as
    arcs parent -> value named by its argument. Classes left with no drawn arc are left out too.
    Highlighted nodes are always drawn as nodes.
    """
    split = split_graph(graph)
    hot = set(experience_nodes(graph) if highlight is None else highlight) & set(split.nodes)
    used_as_value = {o for _, p, o in split.edges if not _vocabulary(p)}
    keep: set[Node] = set()
    for n in split.nodes:
        types = set(graph.objects(n, RDF.type))
        if _vocabulary(n) or OWL.Ontology in types or any(str(t).startswith(str(SH)) for t in types):
            continue
        if types & _PROPERTY_TYPES and n not in used_as_value:
            continue
        keep.add(n)
    parents: dict[Node, set[Node]] = defaultdict(set)
    for s, _, o in split.edges:
        if isinstance(o, BNode):
            parents[o].add(s)
    if only is not None:
        keep = {n for n in keep if n in only or (isinstance(n, BNode) and parents[n] & only)}
    changed = True
    while changed:  # blank nodes hanging only off left-out nodes go too
        changed = False
        for n in sorted(keep, key=split.key):
            if isinstance(n, BNode) and parents[n] and not parents[n] & keep:
                keep.discard(n)
                changed = True
    keep |= hot
    edges = [e for e in split.edges if e[0] in keep and e[2] in keep and e[0] != e[2]]

    collapsed: set[Node] = set()
    if collapse:
        incoming: dict[Node, list[tuple[Node, Node, Node]]] = defaultdict(list)
        outgoing: dict[Node, list[tuple[Node, Node, Node]]] = defaultdict(list)
        for e in edges:
            incoming[e[2]].append(e)
            if e[1] != RDF.type:
                outgoing[e[0]].append(e)
        for n in keep:
            # only a blank node whose values are all IRIs or literals collapses onto its parent: a chain
            # of blank nodes (an owl:unionOf list) keeps its nodes, or an arc would point at nothing
            if isinstance(n, BNode) and n not in hot and len(incoming[n]) == 1 and outgoing[n] \
                    and not any(isinstance(e[2], BNode) for e in outgoing[n]):
                if incoming[n][0][0] not in collapsed:  # never collapse onto a collapsed parent
                    collapsed.add(n)
    outgoing_of: dict[Node, list[tuple[Node, Node, Node]]] = defaultdict(list)
    for e in edges:
        if e[0] in collapsed and e[1] != RDF.type:
            outgoing_of[e[0]].append(e)
    arcs: list[Arc] = []
    for s, p, o in edges:
        if s in collapsed:
            continue
        if o not in collapsed:
            arcs.append(Arc(s, o, local_name(p) or split.name(p), split.name(p), p))
            continue
        facts = "; ".join(
            f"{split.name(q)} {', '.join(str(v) for v in vals)}"
            for q, vals in split.literals.get(o, {}).items()
        )
        children = sorted(outgoing_of[o], key=lambda e: (str(e[1]), split.key(e[2])))
        argument = node_text(split, o) or local_name(p)
        for _, q, value in children:
            name = argument if len(children) == 1 else f"{argument} ({local_name(q)})"
            title = f"{split.name(p)} [ {facts} ] {split.name(q)} {split.name(value)}"
            arcs.append(Arc(s, value, name, title, p))
    supers = _superclasses(graph)
    linked = {a.source for a in arcs} | {a.target for a in arcs}
    nodes, kind = [], {}
    for n in split.nodes:
        if n in keep and n not in collapsed:
            kind[n] = _kind_of(split, n, supers)
            if kind[n] == "class" and n not in linked and n not in hot:
                continue  # a class with nothing drawn around it (e.g. kgad:RuleInput once collapsed)
            nodes.append(n)
    raw = layout_positions(
        [split.uri(n) for n in nodes], [(split.uri(a.source), split.uri(a.target)) for a in arcs]
    )
    pos = {n: raw[split.uri(n)] for n in nodes}
    return Drawing(split=split, nodes=nodes, kind=kind, highlighted=hot, arcs=arcs, pos=pos)


def node_size(drawing: Drawing, term: Node) -> float:
    """Relative node size: 1 for an ordinary node."""
    if term in drawing.highlighted:
        return 2.4 if len(drawing.highlighted) <= 12 else 1.5
    sizes = {"class": 1.2, "parameter": 1.5, "object": 1.5, "rule": 1.1, "blank": 0.35, "quantity": 0.8}
    return sizes.get(drawing.kind[term], 1.0)
