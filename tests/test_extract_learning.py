"""Trained on our corpus's train split, reduced (few epochs), the paper's extractors beat the
dictionary baselines on the test split; the CLI evaluates (triples from text included), predicts
and builds with them, and a triple below the calibrated threshold is not written."""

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


@pytest.fixture(scope="module")
def evaluated(trained):
    root, models = trained
    return pipeline.evaluate(models, root / "ner" / "test.conll", root / "re" / "test.jsonl")


def _type_pair_baseline(train: list[dict], test: list[dict]) -> list[str]:
    """The relations' dictionary baseline: the commonest relation of each (head type, tail type,
    order) in the training split."""
    key = lambda e: (e["head"]["type"], e["tail"]["type"], e["head"]["start"] < e["tail"]["start"])  # noqa: E731
    counts: dict = {}
    for e in train:
        counts.setdefault(key(e), Counter())[e["relation"]] += 1
    return [counts[key(e)].most_common(1)[0][0] if key(e) in counts else "NONE" for e in test]


def test_the_reduced_models_beat_the_dictionary_baselines_on_the_test_split(trained, evaluated):
    root, _ = trained
    result = evaluated
    ours, gazetteer = result["ner"]["bert_crf"]["micro"]["f1"], result["ner"]["gazetteer"]["micro"]["f1"]
    assert ours > gazetteer + 0.03, (ours, gazetteer)
    train, test = read_relations(root / "re" / "train.jsonl"), read_relations(root / "re" / "test.jsonl")
    baseline = relation_scores([e["relation"] for e in test], _type_pair_baseline(train, test))["micro"]["f1"]
    assert result["re"]["bilstm_att"]["micro"]["f1"] > baseline + 0.05, (result["re"]["bilstm_att"]["micro"], baseline)


def test_the_chains_triples_score_no_better_than_relations_on_gold_pairs_and_calibration_keeps_fewer(trained, evaluated):
    root, _ = trained
    result = evaluated
    chain = result["triples"]["bilstm_att"]
    # predicted entities can only lose pairs the gold ones give (a small margin: the chain is scored on triples)
    assert 0.0 < chain["all"]["f1"] <= result["re"]["bilstm_att"]["micro"]["f1"] + 0.05, chain
    assert chain["gold"] == sum(e["relation"] != "NONE" for e in read_relations(root / "re" / "test.jsonl"))
    assert chain["calibrated"]["kept"] <= chain["all"]["kept"]
    assert chain["calibrated"]["precision"] >= chain["all"]["precision"]


def test_the_cli_evaluates_predicts_and_builds(trained, tmp_path, capsys):
    root, models = trained
    readme = tmp_path / "README.md"
    from kgad.extract.report import BEGIN, END

    readme.write_text(f"x\n{BEGIN}\nOLD-TABLE\n{END}\ny\n")
    assert main(["evaluate", "--models", str(models), "--root", str(root), "--table", str(readme)]) == 0
    out = capsys.readouterr().out
    last = json.loads(out.strip().splitlines()[-1])
    assert set(last["ner"]) == {"precision", "recall", "f1"} and set(last["re"]) == {"precision", "recall", "f1"}
    assert set(last["triples"]) == {"precision", "recall", "f1"} and set(last["baselines"]) == {"ner", "re"}
    assert "| triples from text (exact match) |" in readme.read_text()
    assert "seeds (mean ± std)" not in readme.read_text()  # one seed: no empty spread column
    assert "PARAMETER" in out and "micro" in out
    assert "| entities | BERT + CRF (ours, the paper's) |" in readme.read_text() and "OLD-TABLE" not in readme.read_text()

    assert main(["predict", "--models", str(models), "PU pads suit the egg because their friction coefficient is high."]) == 0
    found = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert {e["type"] for e in found[0]["entities"]} >= {"MATERIAL", "OBJECT"}

    graph = tmp_path / "extracted.ttl"
    sentences = root / "cleaned" / "handbook-gripper-control.txt"
    assert main(["build", "--models", str(models), "--graph", str(graph), str(sentences)]) == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert report["added"] >= 1 and report["added"] + report["below_threshold"] > 10 and report["sentences"] > 20
    g = rdflib.Graph().parse(graph)
    assert len(list(g.subjects(rdflib.RDF.type, rdflib.URIRef("https://kgad.dev/ontology#ExtractionRun")))) == 1


def test_a_triple_below_the_calibrated_threshold_is_not_written_by_build(trained, tmp_path, capsys):
    """The same sentences built at the calibrated threshold and at one no relation reaches: the
    second writes no triple and counts every relation as below it."""
    from kgad.extract.endtoend import CALIBRATION, Calibration, load_calibration

    root, models = trained
    strict = tmp_path / "models"
    shutil.copytree(models, strict)
    cal = load_calibration(strict, "bert_crf", pipeline.RE_MODEL)
    assert cal is not None and 0.0 < cal.threshold <= 1.0 and cal.dev_kept <= cal.dev_predicted
    (strict / CALIBRATION).unlink()
    Calibration(1.01, 1.0, 0.0, 0.0, 0, cal.dev_predicted, False, "bert_crf", pipeline.RE_MODEL).save(strict)
    sentences = root / "cleaned" / "handbook-gripper-control.txt"
    builds = {}
    for name, folder in (("calibrated", models), ("strict", strict)):
        assert main(["build", "--models", str(folder), "--graph", str(tmp_path / f"{name}.ttl"), str(sentences)]) == 0
        builds[name] = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert builds["calibrated"]["added"] > 0 and builds["calibrated"]["threshold"] == cal.threshold
    assert builds["strict"]["added"] == 0 and builds["strict"]["known"] == 0
    # every relation the calibrated build kept is below the strict threshold, beside those it refused too
    assert builds["strict"]["below_threshold"] >= builds["calibrated"]["below_threshold"] + builds["calibrated"]["added"]
