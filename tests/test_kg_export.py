"""Tests of the knowledge-graph exports: networkx view, Cypher, neosemantics Turtle, PNG and HTML drawings."""

from __future__ import annotations

import json
import random
import re
from pathlib import Path

import pytest
import rdflib
from rdflib import RDF, RDFS, XSD, BNode, Literal, URIRef
from rdflib.compare import isomorphic

from kgad.kg import load_graph
from kgad.kg.cypher import SKOLEM_PREFIX, cypher_string, deskolemize, to_cypher, to_neosemantics_turtle
from kgad.kg.diagram import HIGHLIGHT_COLOR, KIND_COLORS, experience_nodes
from kgad.kg.draw import render_html, render_png
from kgad.kg.graph import KGAD, curie
from kgad.kg.identifiers import blank_node_ids
from kgad.kg.networkx_view import to_networkx, triple_count

#: A small stand-alone graph with the shapes the shipped one has: classes, declared properties,
#: instances, blank-node rule inputs, typed and tagged literals.
SAMPLE = """
@prefix kgad: <https://kgad.dev/ontology#> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
@prefix owl:  <http://www.w3.org/2002/07/owl#> .
@prefix xsd:  <http://www.w3.org/2001/XMLSchema#> .
@prefix dcterms: <http://purl.org/dc/terms/> .
@prefix qudt: <http://qudt.org/schema/qudt/> .
@prefix unit: <http://qudt.org/vocab/unit/> .

<https://kgad.dev/ontology> a owl:Ontology ; rdfs:label "sample" .
kgad:Material a owl:Class ; rdfs:label "material" .
kgad:GraspObject a owl:Class ; rdfs:label "graspable object" .
kgad:Rule a owl:Class .
kgad:DesignParameter a owl:Class .
kgad:hasMaterial a owl:ObjectProperty ; rdfs:domain kgad:GraspObject ; rdfs:range kgad:Material .
kgad:mass a owl:DatatypeProperty ; rdfs:range xsd:double ; qudt:hasUnit unit:KiloGM .
kgad:Eggshell a kgad:Material ; rdfs:label "hen's egg (shell)" ; kgad:density "1060.0"^^xsd:double .
kgad:Egg a kgad:GraspObject ;
    rdfs:label "Egg" ;
    rdfs:comment "an egg"@en, "ein Ei"@de ;
    kgad:mass "0.054"^^xsd:double ;
    kgad:teeth 34 ;
    kgad:hasMaterial kgad:Eggshell ;
    dcterms:source "the task" .
kgad:Force a kgad:DesignParameter ; rdfs:label "gripper force" .
kgad:ForceLaw a kgad:Rule ;
    kgad:output kgad:Force ;
    kgad:hasInput [ a kgad:RuleInput ; kgad:argument "mass" ; kgad:quantity kgad:mass ] ,
                  [ a kgad:RuleInput ; kgad:argument "force" ; kgad:quantity kgad:Force ; kgad:scale "0.5"^^xsd:double ] .
"""

EXPERIENCE = KGAD.Experience_Egg_Length_1
EXPERIENCE_LABEL = "Egg finger length, ppo with KG prior"


def _parse(text: str = SAMPLE) -> rdflib.Graph:
    return rdflib.Graph().parse(data=text, format="turtle")


def _copy(graph: rdflib.Graph) -> rdflib.Graph:
    out = rdflib.Graph()
    for prefix, namespace in graph.namespaces():
        out.bind(prefix, namespace)
    for triple in graph:
        out.add(triple)
    return out


def _add_experience(graph: rdflib.Graph, node: URIRef = EXPERIENCE) -> rdflib.Graph:
    """A write-back result node as the experience recorder makes them."""
    graph.add((node, RDF.type, KGAD.DesignExperience))
    graph.add((node, RDFS.label, Literal(EXPERIENCE_LABEL)))
    graph.add((node, KGAD.forTask, KGAD.Egg))
    graph.add((node, KGAD.forParameter, KGAD.Length))
    graph.add((node, KGAD.experienceOf, KGAD.KgadGripper))
    graph.add((node, KGAD.optimalValue, Literal(0.061, datatype=XSD.double)))
    graph.add((node, KGAD.rewardMean, Literal(1.25, datatype=XSD.double)))
    graph.add((node, KGAD.rewardStd, Literal(0.125, datatype=XSD.double)))
    graph.add((node, KGAD.runCount, Literal(3)))
    graph.add((node, KGAD.algorithm, Literal("ppo")))
    graph.add((node, KGAD.kgPrior, Literal(True)))
    graph.add((node, KGAD.budget, Literal("quick")))
    graph.add((node, KGAD.mlflowRun, Literal("run-a")))
    graph.add((node, KGAD.mlflowRun, Literal("run-b")))
    graph.add((node, KGAD.recordedAt, Literal("2025-03-04T05:06:07Z", datatype=XSD.dateTime)))
    return graph


@pytest.fixture(scope="module")
def sample() -> rdflib.Graph:
    return _parse()


@pytest.fixture(scope="module")
def shipped() -> rdflib.Graph:
    """The shipped graph plus one design experience (a copy: load_graph's graph is cached)."""
    return _add_experience(_copy(load_graph()))


@pytest.fixture(params=["sample", "shipped"])
def any_graph(request: pytest.FixtureRequest) -> rdflib.Graph:
    return request.getfixturevalue(request.param)


# --- the networkx view ---------------------------------------------------------------------------


def test_view_holds_every_node_and_triple(any_graph):
    graph = any_graph
    view = to_networkx(graph)
    expected = set(graph.subjects()) | {o for o in graph.objects() if not isinstance(o, Literal)}
    assert set(view.nodes) == expected
    literal_values = 0
    for s, p, o in graph:
        if isinstance(o, Literal):
            literal_values += 1
            value = view.nodes[s]["literals"][curie(graph, p)]
            assert o.toPython() in (value if isinstance(value, list) else [value])
        else:
            assert view.has_edge(s, o, key=curie(graph, p)), (s, p, o)
            assert view.edges[s, o, curie(graph, p)]["predicate"] == p
    assert view.number_of_edges() == len(graph) - literal_values
    assert triple_count(view) == len(graph)


def test_view_node_attributes(sample):
    view = to_networkx(sample)
    egg = view.nodes[KGAD.Egg]
    assert egg["label"] == "Egg"
    assert egg["uri"] == str(KGAD.Egg)
    assert egg["types"] == ["kgad:GraspObject"]
    assert egg["literals"]["kgad:mass"] == pytest.approx(0.054)
    assert egg["literals"]["kgad:teeth"] == 34
    assert sorted(egg["literals"]["rdfs:comment"]) == ["an egg", "ein Ei"]
    assert "kgad:hasMaterial" not in egg["literals"]  # relations are edges, not attributes
    inputs = [n for n in view.nodes if isinstance(n, BNode)]
    assert len(inputs) == 2
    for node in inputs:
        data = view.nodes[node]
        assert re.fullmatch(r"_:b\d", data["uri"]) and data["label"] == data["uri"]
        assert data["types"] == ["kgad:RuleInput"]
    assert view.nodes[KGAD.hasMaterial]["types"] == ["owl:ObjectProperty"]  # declared properties are nodes
    assert KGAD.density not in view  # a predicate only, never subject or object


# --- Cypher --------------------------------------------------------------------------------------


def _node_lines(cypher: str) -> list[str]:
    return [line for line in cypher.splitlines() if line.startswith("MERGE (n:Resource {uri: ")]


def _node_line(cypher: str, node: URIRef) -> str:
    [line] = [
        line for line in _node_lines(cypher) if line.startswith(f'MERGE (n:Resource {{uri: "{node}"}})')
    ]
    return line


def _relationship_lines(cypher: str) -> list[str]:
    return [line for line in cypher.splitlines() if line.startswith("MATCH (a:Resource {uri: ")]


def test_cypher_holds_every_node_and_relationship(shipped):
    cypher = to_cypher(shipped)
    view = to_networkx(shipped)
    nodes = _node_lines(cypher)
    assert len(nodes) == view.number_of_nodes()
    merged = {re.match(r'MERGE \(n:Resource \{uri: "([^"]*)"\}\)', line).group(1) for line in nodes}
    assert len(merged) == len(nodes)
    for node in view.nodes:
        if isinstance(node, URIRef):
            assert str(node) in merged
    assert {uri for uri in merged if uri.startswith("_:")} == {
        f"_:{i}" for i in blank_node_ids(shipped).values()
    }
    relationships = _relationship_lines(cypher)
    assert len(relationships) == sum(1 for _, _, o in shipped if not isinstance(o, Literal))
    assert len(nodes) + len(relationships) + 2 == len(cypher.splitlines())  # plus header and constraint
    egg_material = (
        f'MATCH (a:Resource {{uri: "{KGAD.Egg}"}}), (b:Resource {{uri: "{KGAD.Eggshell}"}}) '
        f'MERGE (a)-[:`hasMaterial` {{uri: "{KGAD.hasMaterial}"}}]->(b);'
    )
    assert egg_material in relationships
    assert (
        f'MATCH (a:Resource {{uri: "{EXPERIENCE}"}}), (b:Resource {{uri: "{KGAD.Egg}"}}) '
        f'MERGE (a)-[:`forTask` {{uri: "{KGAD.forTask}"}}]->(b);'
    ) in relationships


def test_cypher_node_properties_and_labels(shipped):
    lines = {
        re.match(r'MERGE \(n:Resource \{uri: "([^"]*)"\}\)', line).group(1): line
        for line in _node_lines(to_cypher(shipped))
    }
    egg = lines[str(KGAD.Egg)]
    assert " SET n:`GraspObject`, " in egg
    assert "n.`mass` = 0.054" in egg  # numbers unquoted
    assert 'n.`label` = "Egg"' in egg
    experience = lines[str(EXPERIENCE)]
    assert "n:`DesignExperience`" in experience
    assert re.search(r"n\.`runCount` = 3[,;]", experience)
    assert re.search(r"n\.`rewardMean` = 1\.25[,;]", experience)
    assert re.search(r"n\.`kgPrior` = true[,;]", experience)
    assert 'n.`mlflowRun` = ["run-a", "run-b"]' in experience  # several values: a list
    assert 'n.`recordedAt` = datetime("2025-03-04T05:06:07+00:00")' in experience
    assert 'n.`algorithm` = "ppo"' in experience


def test_cypher_escapes_strings_and_writes_numbers():
    tricky = 'say "hi"\n\\path\t\\n end'
    graph = rdflib.Graph()
    graph.add((KGAD.Thing, RDFS.comment, Literal(tricky)))
    graph.add((KGAD.Thing, KGAD.big, Literal(1e20)))
    graph.add((KGAD.Thing, KGAD.small, Literal("1.5e-7", datatype=XSD.double)))
    graph.add((KGAD.Thing, KGAD["count"], Literal(-7)))
    graph.add((KGAD.Thing, KGAD.mixed, Literal(1)))
    graph.add((KGAD.Thing, KGAD.mixed, Literal(2.5)))
    graph.add((KGAD.Thing, KGAD.typedString, Literal("12", datatype=XSD.string)))
    cypher = to_cypher(graph)
    [line] = _node_lines(cypher)  # one node: no triple has an IRI object
    assert 'n.`comment` = "say \\"hi\\"\\n\\\\path\\t\\\\n end"' in line
    assert "\n" not in line and "\t" not in line
    assert json.loads(cypher_string(tricky)) == tricky  # Cypher's escapes are JSON's for these characters
    assert json.loads(cypher_string("\x00\x1f\u2028 é")) == "\x00\x1f\u2028 é"
    assert "n.`big` = 1e20" in line  # no '+' in the exponent: Cypher rejects it
    assert "n.`small` = 1.5e-07" in line
    assert "n.`count` = -7" in line
    assert "n.`mixed` = [1.0, 2.5]" in line  # Neo4j arrays hold one type
    assert 'n.`typedString` = "12"' in line


def test_cypher_property_names_clash_and_backticks():
    graph = rdflib.Graph()
    graph.bind("ex", "http://example.org/")
    graph.add((KGAD.Thing, RDFS.label, Literal("a")))
    graph.add((KGAD.Thing, URIRef("http://example.org/label"), Literal("b")))
    graph.add((KGAD.Thing, RDF.type, URIRef("http://example.org/odd`name")))
    line = _node_line(to_cypher(graph), KGAD.Thing)
    assert 'n.`rdfs_label` = "a"' in line and 'n.`ex_label` = "b"' in line
    assert "n:`odd``name`" in line


def _reversed_blank_ids(graph: rdflib.Graph, seed: int | None = None) -> rdflib.Graph:
    """The same graph with its blank nodes renamed so that their ids sort the other way round
    (or, given a seed, in a shuffled order)."""
    blanks = sorted({t for t in graph.all_nodes() if isinstance(t, BNode)}, key=str)
    names = [f"x{len(blanks) - i:05d}" for i in range(len(blanks))]
    if seed is not None:
        random.Random(seed).shuffle(names)
    rename = {b: BNode(name) for b, name in zip(blanks, names, strict=True)}
    out = rdflib.Graph()
    for s, p, o in graph:
        out.add((rename.get(s, s), p, rename.get(o, o)))
    return out


def test_cypher_is_deterministic_across_parses(shipped):
    first, second = _parse(), _reversed_blank_ids(_parse())
    assert set(first.all_nodes()) != set(second.all_nodes())  # the blank nodes' ids differ...
    assert to_cypher(first) == to_cypher(second)  # ...the export does not
    assert to_cypher(first) == to_cypher(first)
    assert sorted(blank_node_ids(first).values()) == ["b0", "b1"]
    assert to_cypher(shipped) == to_cypher(_reversed_blank_ids(shipped))
    # interchangeable blank nodes still get distinct, stable ids
    twins = "@prefix ex: <http://example.org/> . ex:a ex:p [ ex:q 1 ; ex:r [ ex:s 2 ] ], [ ex:q 1 ; ex:r [ ex:s 2 ] ] ."
    ids = blank_node_ids(_parse(twins))
    assert sorted(ids.values()) == ["b0", "b1", "b2", "b3"]
    expected = to_cypher(_parse(twins))
    assert all(to_cypher(_reversed_blank_ids(_parse(twins), seed)) == expected for seed in range(8))
    assert len(_node_lines(to_cypher(_parse(twins)))) == 5


# --- neosemantics Turtle ----------------------------------------------------------------------------


def test_neosemantics_turtle_round_trip(shipped):
    text = to_neosemantics_turtle(shipped)
    back = rdflib.Graph().parse(data=text, format="turtle")
    assert len(back) == len(shipped)
    assert not any(isinstance(term, BNode) for term in back.all_nodes())
    assert (URIRef(SKOLEM_PREFIX + "b0"), RDF.type, None) in back
    assert isomorphic(deskolemize(back), shipped)
    assert text == to_neosemantics_turtle(shipped)


# --- drawings --------------------------------------------------------------------------------------


def test_experience_nodes(shipped, sample):
    assert experience_nodes(shipped) == {EXPERIENCE}
    assert experience_nodes(sample) == set()


@pytest.fixture(scope="module")
def html_data(shipped, tmp_path_factory) -> tuple[str, dict]:
    path = render_html(shipped, tmp_path_factory.mktemp("html") / "nested" / "kg.html")
    assert path.is_file()
    text = path.read_text(encoding="utf-8")
    found = re.search(r'<script type="application/json" id="kgad-data">(.*?)</script>', text, re.S)
    assert found
    return text, json.loads(found.group(1))


def test_render_png(shipped, tmp_path):
    path = render_png(shipped, tmp_path / "a" / "b" / "kg.png", title="updated results")
    assert path == tmp_path / "a" / "b" / "kg.png"
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(data) > 50_000


def test_the_picture_is_readable_at_2000_px_and_can_show_one_task_or_one_layer(shipped, tmp_path):
    from PIL import Image

    from kgad.kg.diagram import layer_nodes, make_drawing, task_nodes
    from kgad.kg.graph import KGAD

    whole = render_png(shipped, tmp_path / "all.png")
    assert max(Image.open(whole).size) <= 2000
    egg = task_nodes(shipped, "egg")
    assert {KGAD.Egg, KGAD.Eggshell} <= egg and KGAD.Cube not in egg and KGAD.Gear not in egg
    category = layer_nodes(shipped, ["category"])
    assert KGAD.TwoFingerTranslationalGripper in category and KGAD.Egg not in category
    drawn = {n for n in make_drawing(shipped, (), True, egg).nodes}
    assert KGAD.Egg in drawn and KGAD.Cube not in drawn and len(drawn) < len(make_drawing(shipped, (), True).nodes)
    with pytest.raises(ValueError, match="layer 'physics' is not allowed: choose from category, capability"):
        layer_nodes(shipped, ["physics"])


def test_render_png_is_deterministic(tmp_path):
    first = render_png(_add_experience(_parse()), tmp_path / "1.png").read_bytes()
    second = render_png(_add_experience(_reversed_blank_ids(_parse())), tmp_path / "2.png").read_bytes()
    assert first == second


def test_render_html_is_offline(html_data):
    text, _ = html_data
    remote = re.findall(
        r"""<(?:script|link|img|iframe)\b[^>]*\b(?:src|href)\s*=\s*["']?(?:https?:)?//""", text, re.I
    )
    assert remote == []
    assert not re.search(r"<link\b", text, re.I)
    assert not re.search(r"<script\b[^>]*\bsrc\s*=", text, re.I)
    assert "@import" not in text
    assert "vis.Network" in text and len(text) > 300_000  # vis-network is inlined


def test_render_html_highlights_experience(html_data):
    text, data = html_data
    assert EXPERIENCE_LABEL in text
    nodes = {node["uri"]: node for node in data["nodes"]}
    exp = nodes[str(EXPERIENCE)]
    assert exp["highlighted"] and exp["color"] == HIGHLIGHT_COLOR
    assert EXPERIENCE_LABEL in exp["title"]
    egg = nodes[str(KGAD.Egg)]
    assert not egg["highlighted"] and egg["color"] == KIND_COLORS["object"]
    assert exp["size"] > max(n["size"] for n in data["nodes"] if not n["highlighted"])
    assert sum(n["color"] == HIGHLIGHT_COLOR for n in data["nodes"]) == 1
    hot = [e for e in data["edges"] if e["highlighted"]]
    ids = {node["id"]: node["uri"] for node in data["nodes"]}
    assert {(ids[e["to"]], e["label"]) for e in hot} >= {
        (str(KGAD.Egg), "forTask"),
        (str(KGAD.Length), "forParameter"),
        (str(KGAD.KgadGripper), "experienceOf"),
    }
    assert all(e["color"]["color"] == HIGHLIGHT_COLOR for e in hot)
    assert {e["title"] for e in hot} == {"rdf:type", "kgad:forTask", "kgad:forParameter", "kgad:experienceOf"}


def test_render_html_leaves_out_vocabulary_and_collapses_inputs(tmp_path):
    path = render_html(_parse(), tmp_path / "kg.html", highlight={KGAD.Egg})
    text = path.read_text(encoding="utf-8")
    data = json.loads(re.search(r'id="kgad-data">(.*?)</script>', text, re.S).group(1))
    uris = {node["uri"] for node in data["nodes"]}
    assert not any(uri.startswith("http://www.w3.org/") for uri in uris)
    assert "https://kgad.dev/ontology" not in uris  # the ontology header
    assert str(KGAD.hasMaterial) not in uris  # a property declaration nobody points at
    assert str(KGAD.mass) in uris  # a property a rule input names
    assert not any(uri.startswith("_:") for uri in uris)  # rule inputs collapsed into arcs
    ids = {node["uri"]: node["id"] for node in data["nodes"]}
    arcs = {(e["from"], e["to"], e["label"]) for e in data["edges"]}
    assert (ids[str(KGAD.ForceLaw)], ids[str(KGAD.mass)], "mass") in arcs
    assert (ids[str(KGAD.Egg)], ids[str(KGAD.Eggshell)], "hasMaterial") in arcs
    [egg] = [node for node in data["nodes"] if node["uri"] == str(KGAD.Egg)]
    assert egg["highlighted"] and egg["color"] == HIGHLIGHT_COLOR
    kept = render_html(_parse(), tmp_path / "kept.html", highlight=(), collapse=False).read_text(
        encoding="utf-8"
    )
    kept_data = json.loads(re.search(r'id="kgad-data">(.*?)</script>', kept, re.S).group(1))
    assert sum(node["uri"].startswith("_:") for node in kept_data["nodes"]) == 2
    assert not any(node["highlighted"] for node in kept_data["nodes"])


def test_exports_write_paths_as_given(tmp_path: Path, sample):
    assert render_png(sample, str(tmp_path / "x.png")) == tmp_path / "x.png"
    assert render_html(sample, str(tmp_path / "x.html")) == tmp_path / "x.html"
