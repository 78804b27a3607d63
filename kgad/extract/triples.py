"""Extracted entities and relations into the graph, SHACL-checked, with PROV-O provenance.

The graph says how the extraction schema maps onto it (``kgad/kg/data/extraction.ttl``): each
entity type's class (``kgad:entityClass``) and each relation's property
(``kgad:relationProperty``). An entity whose label matches (case aside) an individual of its
class in the graph is that individual; any other gets a node of its own. Each added triple is
also an ``rdf:Statement`` that ``prov:wasGeneratedBy`` the build (a ``kgad:ExtractionRun``) and
``prov:wasDerivedFrom`` its sentence (a ``kgad:SourceSentence``).

The graph with the new triples is validated against the shapes; a triple whose subject a
violation names, for that triple's property, is refused with the violation's message, and the
rest is validated again. What remains is appended to ``extracted.ttl`` in the graph's folder (or
to the graph file) atomically, under the graph's lock (:mod:`kgad.kg.store`).
"""

from __future__ import annotations

import datetime as dt
import hashlib
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import rdflib
from rdflib import RDF, RDFS, XSD, Literal, Namespace, URIRef
from rdflib.namespace import DCTERMS, PROV, SKOS

from kgad.extract.predict import Entity, Extracted
from kgad.extract.schema import ENTITY_TYPES, RELATIONS
from kgad.kg import DEFAULT_PATH, KGAD, ShapeError, curie, store, validate

#: Where extracted nodes live.
KGADX = Namespace("https://kgad.dev/extracted#")
#: The file extracted triples are appended to when the graph is a folder.
EXTRACTED_FILE = "extracted.ttl"
_MAX_ROUNDS = 6

_SCHEMA = """SELECT ?name ?target WHERE {
    { ?t a kgad:EntityType ; kgad:schemaName ?name ; kgad:entityClass ?target }
    UNION { ?r a kgad:RelationType ; kgad:schemaName ?name ; kgad:relationProperty ?target } }"""
_INDIVIDUALS = """SELECT ?node ?label WHERE { ?node rdf:type/rdfs:subClassOf* ?class ; rdfs:label ?label .
    FILTER isIRI(?node) }"""


@dataclass(frozen=True)
class Triple:
    """One extracted relation as a graph triple, with the sentence it came from."""

    subject: URIRef
    predicate: URIRef
    object: URIRef
    relation: str
    head: str
    tail: str
    sentence: str

    def __str__(self) -> str:
        return f"{self.relation}({self.head}, {self.tail}) from {self.sentence!r}"


@dataclass
class BuildResult:
    file: Path
    run: URIRef | None
    added: list[Triple] = field(default_factory=list)
    known: list[Triple] = field(default_factory=list)  #: already in the graph
    refused: list[str] = field(default_factory=list)  #: each with the shape's reason
    entities: int = 0  #: new entity nodes
    sentences: int = 0

    def as_dict(self) -> dict[str, Any]:
        return {"file": str(self.file), "run": str(self.run) if self.run else None, "added": len(self.added),
                "known": len(self.known), "refused": len(self.refused), "entities": self.entities,
                "sentences": self.sentences, "triples": [str(t) for t in self.added]}


def schema_map(graph: rdflib.Graph) -> dict[str, URIRef]:
    """Entity type or relation name -> its class or property in the graph; a graph that lacks
    one of the schema's names is refused."""
    found = {str(name): URIRef(str(target)) for name, target in graph.query(_SCHEMA, initNs={"kgad": KGAD})}  # type: ignore[misc]
    missing = [n for n in (*ENTITY_TYPES, *RELATIONS) if n not in found]
    if missing:
        raise SystemExit(f"kgad.extract build: the graph does not map {', '.join(missing)} "
                         f"(kgad:schemaName in kgad/kg/data/extraction.ttl)")
    return found


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "x"


def _digest(*parts: str) -> str:
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()[:16]


def _base(path: Path) -> list[Path]:
    """What a lone graph file builds on: the shipped ontology (its classes and mappings)."""
    return [] if path.is_dir() else sorted(DEFAULT_PATH.glob("*.ttl"))


class _Nodes:
    """Entity nodes: an existing individual of the class with the label, or a new node."""

    def __init__(self, graph: rdflib.Graph, schema: dict[str, URIRef]):
        self.graph, self.schema = graph, schema
        self.known: dict[tuple[str, str], URIRef] = {}
        for kind in ENTITY_TYPES:
            rows = graph.query(_INDIVIDUALS, initNs={"rdf": RDF, "rdfs": RDFS}, initBindings={"class": schema[kind]})
            for node, label in rows:  # type: ignore[misc]
                self.known.setdefault((kind, str(label).lower()), URIRef(str(node)))
        self.new: dict[URIRef, Entity] = {}

    def node(self, entity: Entity) -> URIRef:
        key = (entity.type, entity.text.lower())
        if key not in self.known:
            iri = KGADX[f"{entity.type.lower()}-{_slug(entity.text)}"]  # "finger-length" is "finger length"
            if iri not in self.new and (iri, RDF.type, None) not in self.graph:
                self.new[iri] = entity
            self.known[key] = iri
        return self.known[key]


def add(graph_path: str | os.PathLike[str], found: Sequence[tuple[str, Extracted]], run_info: dict[str, str],
        ) -> BuildResult:
    """Add the relations of ``found`` ((source, sentence) pairs) to the graph at ``graph_path``."""
    path = Path(graph_path).resolve()
    if not path.exists() and not path.parent.is_dir():
        raise SystemExit(f"kgad.extract build: --graph {graph_path}: no folder {path.parent}")
    target = store.target_file(path, EXTRACTED_FILE)
    base = _base(path)
    with store.locked(target):
        graph = rdflib.Graph()
        for file in [*store.graph_files(path, target, base), *([target] if target.exists() else [])]:
            graph.parse(file, format="turtle")
        schema = schema_map(graph)
        nodes = _Nodes(graph, schema)
        now = dt.datetime.now(dt.UTC).replace(microsecond=0)
        run = KGADX[f"run-{_digest(now.isoformat(), *run_info.values())}"]
        result = BuildResult(target, None, sentences=len(found))
        candidates: list[Triple] = []
        for _source, sentence in found:
            for r in sentence.relations:
                triple = Triple(nodes.node(r.head), schema[r.relation], nodes.node(r.tail), r.relation,
                                r.head.text, r.tail.text, sentence.text)
                (result.known if (triple.subject, triple.predicate, triple.object) in graph else candidates).append(triple)
        accepted = _check(graph, nodes, candidates, result)
        if not accepted:
            return result
        new = _triples(run, now, run_info, nodes, accepted, dict(found_sources(found)))
        store.append_atomically(target, new, path, "# Knowledge extracted from text (python -m kgad.extract build).\n",
                                base)
        result.run, result.added = run, accepted
        result.entities = sum(1 for iri in nodes.new if any(iri in (t.subject, t.object) for t in accepted))
        return result


def found_sources(found: Sequence[tuple[str, Extracted]]) -> list[tuple[str, str]]:
    """Sentence text -> where it was read (the first place, if it was read twice)."""
    seen: dict[str, str] = {}
    for source, sentence in found:
        seen.setdefault(sentence.text, source)
    return list(seen.items())


def _entity_triples(g: rdflib.Graph, nodes: _Nodes, iri: URIRef, run: URIRef) -> None:
    entity = nodes.new[iri]
    g.add((iri, RDF.type, nodes.schema[entity.type]))
    g.add((iri, RDFS.label, Literal(entity.text)))
    g.add((iri, KGAD.entityType, Literal(entity.type)))
    g.add((iri, PROV.wasGeneratedBy, run))
    g.add((iri, DCTERMS.source, Literal("extracted from text (python -m kgad.extract build)")))


def _check(graph: rdflib.Graph, nodes: _Nodes, candidates: list[Triple], result: BuildResult) -> list[Triple]:
    """The candidates that the shapes accept; the others go to ``result.refused`` with the reason."""
    accepted = list(candidates)
    for _ in range(_MAX_ROUNDS):
        trial = rdflib.Graph()
        trial += graph
        for prefix, ns in [*graph.namespaces(), ("kgad", KGAD), ("kgadx", KGADX), ("skos", SKOS)]:
            trial.bind(prefix, ns, override=False)  # names in violations read as the shapes' messages do
        for iri in nodes.new:
            _entity_triples(trial, nodes, iri, KGADX["run-check"])
        for t in accepted:
            trial.add((t.subject, t.predicate, t.object))
        violations = validate(trial)
        if not violations:
            return accepted
        refused = set()
        for v in violations:
            for t in accepted:
                prop = curie(trial, t.predicate)
                same_value = not v.value or v.value == curie(trial, t.object)
                if v.focus == curie(trial, t.subject) and ((v.path == prop and same_value)
                                                           or (not v.path and prop in v.message)):
                    refused.add(t)
                    result.refused.append(f"{t}: {v.message}")
        if not refused:  # a violation no new triple causes: the graph was invalid before
            raise ShapeError(f"the graph at {result.file.parent}", violations)
        accepted = [t for t in accepted if t not in refused]
    raise SystemExit(f"kgad.extract build: the shapes still refuse triples after {_MAX_ROUNDS} rounds")


def _triples(run: URIRef, now: dt.datetime, run_info: dict[str, str], nodes: _Nodes, accepted: list[Triple],
             sources: dict[str, str]) -> rdflib.Graph:
    g = rdflib.Graph()
    for prefix, ns in (("kgad", KGAD), ("kgadx", KGADX), ("prov", PROV), ("dcterms", DCTERMS)):
        g.bind(prefix, ns)
    g.add((run, RDF.type, KGAD.ExtractionRun))
    g.add((run, RDF.type, PROV.Activity))
    g.add((run, RDFS.label, Literal(f"knowledge extraction {now.isoformat()}")))
    g.add((run, PROV.startedAtTime, Literal(now, datatype=XSD.dateTime)))
    g.add((run, KGAD.tagger, Literal(run_info.get("tagger", ""))))
    g.add((run, KGAD.classifier, Literal(run_info.get("classifier", ""))))
    if run_info.get("data"):
        g.add((run, KGAD.modelData, Literal(run_info["data"])))
    if run_info.get("threshold"):
        g.add((run, KGAD.confidenceThreshold, Literal(float(run_info["threshold"]), datatype=XSD.double)))
    for iri in nodes.new:
        if any(iri in (t.subject, t.object) for t in accepted):
            _entity_triples(g, nodes, iri, run)
    for t in accepted:
        sentence = KGADX[f"sentence-{_digest(t.sentence)}"]
        g.add((sentence, RDF.type, KGAD.SourceSentence))
        g.add((sentence, RDF.type, PROV.Entity))
        g.add((sentence, RDF.value, Literal(t.sentence)))
        g.add((sentence, DCTERMS.source, Literal(sources.get(t.sentence, "text"))))
        g.add((run, PROV.used, sentence))
        g.add((t.subject, t.predicate, t.object))
        statement = KGADX[f"statement-{_digest(str(t.subject), str(t.predicate), str(t.object), t.sentence)}"]
        g.add((run, KGAD.extractedStatement, statement))
        g.add((statement, RDF.type, RDF.Statement))
        g.add((statement, RDF.subject, t.subject))
        g.add((statement, RDF.predicate, t.predicate))
        g.add((statement, RDF.object, t.object))
        g.add((statement, PROV.wasGeneratedBy, run))
        g.add((statement, PROV.wasDerivedFrom, sentence))
        g.add((statement, KGAD.relation, Literal(t.relation)))
    return g
