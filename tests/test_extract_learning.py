"""Trained on our corpus's train split, reduced (few epochs), the paper's extractors beat the
dictionary baselines on the test split; the CLI evaluates, predicts and builds with them."""

from __future__ import annotations

import json
import shutil
from collections import Counter

import pytest
import rdflib

from kgad.extract import corpus, pipeline
from kgad.extract.cli import main
from kgad.extract.corpus import read_relations
from kgad.extract.metrics import relation_scores

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    root = tmp_path_factory.mktemp("corpus") / "corpora"
    shutil.copytree(corpus.CORPORA, root, ignore=shutil.ignore_patterns("ner", "re", "cleaned"))
    corpus.build(root)
    models = root.parent / "models"
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # small models on 2 cores train fastest with one thread
    try:
        pipeline.train(models, root, pipeline.Plan.reduced(), only=("bert_crf", "gazetteer", "bilstm_att"), quiet=True)
    finally:
        torch.set_num_threads(threads)
    return root, models


def _type_pair_baseline(train: list[dict], test: list[dict]) -> list[str]:
    """The relations' dictionary baseline: the commonest relation of each (head type, tail type,
    order) in the training split."""
    key = lambda e: (e["head"]["type"], e["tail"]["type"], e["head"]["start"] < e["tail"]["start"])  # noqa: E731
    counts: dict = {}
    for e in train:
        counts.setdefault(key(e), Counter())[e["relation"]] += 1
    return [counts[key(e)].most_common(1)[0][0] if key(e) in counts else "NONE" for e in test]


def test_the_reduced_models_beat_the_dictionary_baselines_on_the_test_split(trained):
    root, models = trained
    result = pipeline.evaluate(models, root / "ner" / "test.conll", root / "re" / "test.jsonl")
    ours, gazetteer = result["ner"]["bert_crf"]["micro"]["f1"], result["ner"]["gazetteer"]["micro"]["f1"]
    assert ours > gazetteer + 0.03, (ours, gazetteer)
    train, test = read_relations(root / "re" / "train.jsonl"), read_relations(root / "re" / "test.jsonl")
    baseline = relation_scores([e["relation"] for e in test], _type_pair_baseline(train, test))["micro"]["f1"]
    assert result["re"]["bilstm_att"]["micro"]["f1"] > baseline + 0.05, (result["re"]["bilstm_att"]["micro"], baseline)


def test_the_cli_evaluates_predicts_and_builds(trained, tmp_path, capsys):
    root, models = trained
    readme = tmp_path / "README.md"
    from kgad.extract.report import BEGIN, END

    readme.write_text(f"x\n{BEGIN}\nOLD-TABLE\n{END}\ny\n")
    assert main(["evaluate", "--models", str(models), "--root", str(root), "--table", str(readme)]) == 0
    out = capsys.readouterr().out
    last = json.loads(out.strip().splitlines()[-1])
    assert set(last["ner"]) == {"precision", "recall", "f1"} and set(last["re"]) == {"precision", "recall", "f1"}
    assert "PARAMETER" in out and "micro" in out
    assert "| entities | BERT + CRF (ours, the paper's) |" in readme.read_text() and "OLD-TABLE" not in readme.read_text()

    assert main(["predict", "--models", str(models), "PU pads suit the egg because their friction coefficient is high."]) == 0
    found = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert {e["type"] for e in found[0]["entities"]} >= {"MATERIAL", "OBJECT"}

    graph = tmp_path / "extracted.ttl"
    sentences = root / "cleaned" / "handbook-gripper-control.txt"
    assert main(["build", "--models", str(models), "--graph", str(graph), str(sentences)]) == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert report["added"] > 10 and report["sentences"] > 20
    g = rdflib.Graph().parse(graph)
    assert len(list(g.subjects(rdflib.RDF.type, rdflib.URIRef("https://kgad.dev/ontology#ExtractionRun")))) == 1
