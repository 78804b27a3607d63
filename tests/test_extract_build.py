"""Extracted relations become graph triples under the ontology's classes and relations, each
with PROV-O provenance back to its sentence; triples the shapes refuse are named with the
reason and the rest still lands; a second build of the same sentences adds nothing."""

from __future__ import annotations

import os
import stat

import pytest
import rdflib
from rdflib import RDF, RDFS
from rdflib.namespace import PROV, SKOS

from kgad.extract.predict import Entity, Extracted, Relation
from kgad.extract.schema import ENTITY_TYPES, RELATIONS
from kgad.extract.triples import EXTRACTED_FILE, KGADX, add, schema_map
from kgad.kg import DEFAULT_PATH, KGAD, load_graph

INFO = {"tagger": "bert_crf", "classifier": "bilstm_att", "data": "abc"}


def sentence(text: str, spans: list[tuple[str, str]], rels: list[tuple[str, int, int]]) -> Extracted:
    tokens = text.rstrip(".").split() + ["."]
    entities = []
    for surface, kind in spans:
        words = surface.split()
        start = next(i for i in range(len(tokens)) if tokens[i : i + len(words)] == words)
        entities.append(Entity(start, start + len(words), kind, surface))
    return Extracted(text, tokens, entities, [Relation(r, entities[h], entities[t]) for r, h, t in rels])


PADS = sentence("PU pads suit the egg.", [("PU", "MATERIAL"), ("pads", "STRUCTURE"), ("egg", "OBJECT")],
                [("MADE_OF", 1, 0), ("SUITABLE_FOR", 1, 2)])
WRONG = sentence("The pads hold the egg.", [("pads", "STRUCTURE"), ("egg", "OBJECT")], [("MADE_OF", 0, 1)])
KINDS = sentence("A vacuum gripper is a suction gripper.", [("vacuum gripper", "CATEGORY"), ("suction gripper", "CATEGORY")],
                 [("IS_A", 0, 1)])


def test_the_shipped_graph_maps_every_entity_type_and_relation():
    mapping = schema_map(load_graph())
    assert set(mapping) == {*ENTITY_TYPES, *RELATIONS}
    assert mapping["IS_A"] == SKOS.broader and mapping["MADE_OF"] == KGAD.madeOf


def test_build_adds_typed_triples_with_their_provenance(tmp_path):
    graph = tmp_path / "g.ttl"
    result = add(graph, [("doc.txt", PADS), ("doc.txt", KINDS)], INFO)
    assert sorted(t.relation for t in result.added) == ["IS_A", "MADE_OF", "SUITABLE_FOR"] and not result.refused
    g = rdflib.Graph().parse(graph)
    pads, pu = KGADX["structure-pads"], KGADX["material-pu"]
    assert (pads, KGAD.madeOf, pu) in g and (pu, RDF.type, KGAD.Material) in g
    assert (pads, KGAD.suitableFor, KGAD.Egg) in g  # "egg" is the graph's egg (its label), no new node
    assert (KGADX["category-vacuum-gripper"], SKOS.broader, KGADX["category-suction-gripper"]) in g
    assert (pads, RDFS.label, rdflib.Literal("pads")) in g
    (run,) = g.subjects(RDF.type, KGAD.ExtractionRun)
    statements = list(g.objects(run, KGAD.extractedStatement))
    assert len(statements) == 3
    made = next(s for s in statements if (s, RDF.predicate, KGAD.madeOf) in g)
    (source,) = g.objects(made, PROV.wasDerivedFrom)
    assert str(g.value(source, RDF.value)) == "PU pads suit the egg." and str(g.value(source, rdflib.DCTERMS.source)) == "doc.txt"
    assert (made, PROV.wasGeneratedBy, run) in g and (run, PROV.used, source) in g
    again = add(graph, [("doc.txt", PADS), ("doc.txt", KINDS)], INFO)
    assert again.added == [] and len(again.known) == 3 and again.run is None


def test_a_triple_the_shapes_refuse_is_named_and_the_rest_lands(tmp_path):
    graph = tmp_path / "g.ttl"
    result = add(graph, [("doc.txt", WRONG), ("doc.txt", PADS)], INFO)
    assert len(result.refused) == 1 and "MADE_OF(pads, egg)" in result.refused[0]
    assert "kgad:madeOf links a kgad:Material" in result.refused[0]
    g = rdflib.Graph().parse(graph)
    assert (KGADX["structure-pads"], KGAD.madeOf, KGAD.Egg) not in g
    assert (KGADX["structure-pads"], KGAD.madeOf, KGADX["material-pu"]) in g


def test_an_entity_named_like_an_individual_of_its_class_is_that_individual(tmp_path):
    folder = tmp_path / "graph"
    folder.mkdir()
    for f in sorted(DEFAULT_PATH.glob("*.ttl")):
        (folder / f.name).write_text(f.read_text())
    label = str(load_graph().value(KGAD.GraspFunction, RDFS.label))
    s = sentence(f"Fingers are used for {label}.", [("Fingers", "STRUCTURE"), (label, "FUNCTION")],
                 [("HAS_FUNCTION", 0, 1)])
    result = add(folder, [("doc.txt", s)], INFO)
    assert result.file == folder / EXTRACTED_FILE and len(result.added) == 1
    g = load_graph(folder)  # the whole folder still conforms to the shapes
    assert (KGADX["structure-fingers"], KGAD.hasFunction, KGAD.GraspFunction) in g


def test_build_keeps_the_files_mode(tmp_path):
    graph = tmp_path / "g.ttl"
    graph.write_text("")
    os.chmod(graph, 0o640)
    add(graph, [("doc.txt", PADS)], INFO)
    assert stat.S_IMODE(graph.stat().st_mode) == 0o640
    with pytest.raises(SystemExit, match="no folder"):
        add(tmp_path / "missing" / "g.ttl", [("doc.txt", PADS)], INFO)


def test_a_refused_triple_is_found_whatever_prefixes_the_graph_binds(tmp_path):
    """The graph's files may bind no prefix for the extracted nodes: a domain violation (no path)
    must still be traced to its triple, not taken for a graph that was invalid before."""
    graph = tmp_path / "g.ttl"
    graph.write_text("")  # a new file: the shipped ontology is its base, no kgadx prefix anywhere
    control = sentence("Force control is controlled by impedance control.",
                       [("Force control", "CONTROL"), ("impedance control", "CONTROL")], [("CONTROLLED_BY", 0, 1)])
    result = add(graph, [("doc.txt", control), ("doc.txt", PADS)], INFO)
    assert len(result.refused) == 1 and "kgad:controlledBy is stated on" in result.refused[0]
    assert sorted(t.relation for t in result.added) == ["MADE_OF", "SUITABLE_FOR"]
