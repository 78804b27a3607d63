"""Adding an object is facts in the graph plus a task file: no code change."""

from __future__ import annotations

import shutil

from kgad import kg
from kgad.kg.graph import DEFAULT_PATH
from kgad.tools.probe import probe

BLOCK_TTL = """
@prefix kgad: <https://kgad.dev/ontology#> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
@prefix xsd: <http://www.w3.org/2001/XMLSchema#> .
@prefix dcterms: <http://purl.org/dc/terms/> .

kgad:Block a kgad:GraspObject ;
    rdfs:label "Block" ;
    kgad:shape "box" ;
    kgad:sizeX "0.05"^^xsd:double ; kgad:sizeY "0.04"^^xsd:double ; kgad:sizeZ "0.03"^^xsd:double ;
    kgad:mass "0.3"^^xsd:double ;
    kgad:hasMaterial kgad:AluminiumAlloy ;
    dcterms:source "test fixture" .
"""

BLOCK_TASK = """
defaults:
  - /schema/task@_here_

name: block
object: Block
area: [-0.01, 0.01, -0.01, 0.01]
"""


def test_a_new_object_from_graph_facts_and_a_task_file_is_grasped(tmp_path):
    graph_dir = tmp_path / "graph"
    shutil.copytree(DEFAULT_PATH, graph_dir)
    (graph_dir / "block.ttl").write_text(BLOCK_TTL)
    conf = tmp_path / "conf"
    (conf / "task").mkdir(parents=True)
    (conf / "task" / "block.yaml").write_text(BLOCK_TASK)

    graph = kg.load_graph(graph_dir)
    assert "block" in kg.task_names(graph)
    assert kg.object_spec(graph, "block").mass == 0.3

    report = probe([f"hydra.searchpath=[file://{conf}]", "task=block", f"kg_prior.graph={graph_dir}", "seed=1"])
    assert report["task"] == "block"
    assert report["feasible"] is True
    assert report["lifted"] is True
