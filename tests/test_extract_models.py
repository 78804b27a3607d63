"""The extractors' parts on tiny cases with known answers: strict span scoring, relation micro
scores with NONE left out, the dictionary tagger's longest match, the relation input's markers
and distances, word-piece alignment with the CRF's first step unmasked, save/load round trips."""

from __future__ import annotations

import pytest
import torch

from kgad.extract import ner, relations
from kgad.extract.metrics import entity_scores, relation_scores
from kgad.extract.schema import RELATION_LABELS, TAGS


def test_entity_scores_count_only_exact_spans():
    gold = [["B-MATERIAL", "B-STRUCTURE", "O", "B-OBJECT", "I-OBJECT"]]
    pred = [["B-MATERIAL", "B-STRUCTURE", "O", "B-OBJECT", "O"]]  # the object's span is cut short
    s = entity_scores(gold, pred)
    assert s["micro"]["precision"] == pytest.approx(2 / 3) and s["micro"]["recall"] == pytest.approx(2 / 3)
    assert s["OBJECT"]["f1"] == 0.0 and s["MATERIAL"]["f1"] == 1.0
    strict = entity_scores([["B-PARAMETER", "I-PARAMETER"]], [["I-PARAMETER", "I-PARAMETER"]])
    assert strict["micro"]["f1"] == 0.0  # an I- without its B- starts no span (strict IOB2)


def test_relation_scores_leave_none_out():
    gold = ["MADE_OF", "NONE", "HAS_PART", "NONE"]
    pred = ["MADE_OF", "HAS_PART", "NONE", "NONE"]
    s = relation_scores(gold, pred)["micro"]
    assert (s["precision"], s["recall"]) == (0.5, 0.5)  # one right, one false alarm, one missed
    assert relation_scores(["NONE"] * 3, ["NONE"] * 3)["micro"]["f1"] == 0.0


def test_spans_of_reads_strict_iob2():
    assert ner.spans_of(["B-CONTROL", "I-CONTROL", "O", "B-OBJECT", "I-MATERIAL"]) == [(0, 2, "CONTROL"), (3, 4, "OBJECT")]


def test_the_gazetteer_takes_the_longest_training_string():
    train = [(["PU", "pads", "and", "silicone", "rubber"], ["B-MATERIAL", "B-STRUCTURE", "O", "B-MATERIAL", "I-MATERIAL"]),
             (["rubber"], ["B-MATERIAL"])]
    gaz = ner.GazetteerTagger.fit(train)
    assert gaz.predict([["Silicone", "rubber", "pads"]]) == [["B-MATERIAL", "I-MATERIAL", "B-STRUCTURE"]]


def test_the_relation_input_marks_the_pair_and_its_distances():
    ex = {"tokens": ["PU", "pads", "suit", "the", "egg"], "head": {"start": 1, "end": 2, "type": "STRUCTURE"},
          "tail": {"start": 4, "end": 5, "type": "OBJECT"}, "relation": "SUITABLE_FOR"}
    words, h, t, to_head, to_tail = relations.marked(ex)
    assert words == ["pu", "<h:STRUCTURE>", "pads", "</h>", "suit", "the", "<t:OBJECT>", "egg", "</t>"]
    assert (h, t) == (1, 6)
    assert to_head == [-1, 0, 0, 0, 1, 2, 3, 4, 5] and to_tail[0] == -6 and to_tail[7] == 0


def _examples():
    tokens = ["the", "pads", "are", "made", "of", "PU"]
    pad = {"start": 1, "end": 2, "type": "STRUCTURE"}
    pu = {"start": 5, "end": 6, "type": "MATERIAL"}
    return [{"tokens": tokens, "head": pad, "tail": pu, "relation": "MADE_OF"},
            {"tokens": tokens, "head": pu, "tail": pad, "relation": "NONE"}]


@pytest.mark.parametrize("kind", ["bilstm_att", "bilstm"])
def test_relation_networks_score_the_nine_labels_and_round_trip(kind, tmp_path):
    cfg = relations.RelationConfig(kind=kind, hidden=8, word_dim=8, position_dim=4, relation_dim=4, attention_dim=8)
    model = relations.build(cfg, _examples())
    assert model.net(_examples()).shape == (2, len(RELATION_LABELS))
    model.save(tmp_path / kind)
    again = relations.load(tmp_path / kind)
    assert again.predict(_examples()) == model.predict(_examples())


def test_the_attention_weights_of_each_relation_sum_to_one_over_the_words():
    cfg = relations.RelationConfig(hidden=8, word_dim=8, position_dim=4, relation_dim=4, attention_dim=8)
    short = {"tokens": ["PU", "pads"], "head": {"start": 1, "end": 2, "type": "STRUCTURE"},
             "tail": {"start": 0, "end": 1, "type": "MATERIAL"}, "relation": "MADE_OF"}
    batch = [*_examples(), short]  # 10, 10 and 6 marked words
    net = relations.build(cfg, batch).net
    net.eval()
    with torch.no_grad():
        h, mask, _, _ = net.encoder(batch)
        _, alpha = net.attention(h, mask)
    assert alpha.shape == (3, 8, h.shape[1])  # (batch, relations, words)
    assert torch.allclose(alpha.sum(-1), torch.ones(3, 8))
    assert float(alpha[2, :, 6:].abs().max()) == 0.0  # no weight on the short sentence's padding


def test_word_pieces_take_each_words_first_piece_and_the_crf_sees_every_first_word():
    cfg = ner.TaggerConfig(encoder="tiny", epochs=1)
    tagger = ner.bert_crf(cfg)
    sentences = [["PU", "pads", "suit", "eggs"], ["Impedance", "control"]]
    emissions, mask = tagger.net.emissions(sentences)
    assert emissions.shape == (2, 4, len(TAGS))
    assert mask.tolist() == [[True] * 4, [True, True, False, False]]  # the first word unmasked (pytorch-crf)
    loss = tagger.loss([(sentences[1], ["B-CONTROL", "I-CONTROL"])])
    assert torch.isfinite(loss) and loss.item() > 0


def test_a_neural_tagger_round_trips(tmp_path):
    train = [(["PU", "pads"], ["B-MATERIAL", "B-STRUCTURE"])]
    tagger = ner.bilstm_crf(ner.TaggerConfig(kind="bilstm_crf", hidden=8, word_dim=8, char_dim=4), train)
    tagger.save(tmp_path / "t")
    assert ner.load(tmp_path / "t").predict([["PU", "pads"]]) == tagger.predict([["PU", "pads"]])
    with pytest.raises(SystemExit, match="holds no trained tagger"):
        ner.load(tmp_path / "nothing")


def test_extraction_uses_only_the_graphs_public_api():
    import ast
    from pathlib import Path

    import kgad.kg

    for path in sorted(Path(ner.__file__).parent.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("kgad.kg"):
                assert node.module == "kgad.kg", f"{path.name} imports {node.module}: use kgad.kg's public API"
                for alias in node.names:
                    assert alias.name in kgad.kg.__all__, f"{path.name} imports kgad.kg.{alias.name}, not in __all__"


def test_training_a_subset_keeps_the_manifest_of_the_others(tmp_path):
    from kgad.extract import pipeline

    pipeline.train(tmp_path, only=("gazetteer",), quiet=True)
    manifest = pipeline.train(tmp_path, only=("features",), quiet=True)
    assert set(manifest["models"]) == {"gazetteer", "features"}
    assert set(pipeline.evaluate(tmp_path, pipeline.CORPORA / "ner" / "dev.conll",
                                 pipeline.CORPORA / "re" / "dev.jsonl")["manifest"]["models"]) == {"gazetteer", "features"}


def test_seeds_train_each_into_its_folder_the_default_is_the_median_by_dev_and_evaluate_gives_the_spread(tmp_path):
    from kgad.extract import pipeline

    manifest = pipeline.train_seeds(tmp_path, pipeline.CORPORA, (0, 1, 2), only=("gazetteer", "features"), quiet=True)
    for seed in (0, 1, 2):
        assert (tmp_path / "seeds" / str(seed) / "features" / "relations.json").is_file()
    for name in ("gazetteer", "features"):
        dev = manifest["seeds"][name]["dev_f1"]
        ranked = sorted(dev, key=lambda s: (dev[s], int(s)))
        assert str(manifest["seeds"][name]["chosen"]) == ranked[1] and (tmp_path / name).is_dir()
    result = pipeline.evaluate(tmp_path, pipeline.CORPORA / "ner" / "dev.conll", pipeline.CORPORA / "re" / "dev.jsonl")
    spread = result["seeds"]["models"]["features"]["f1"]
    assert len(spread["values"]) == 3 and min(spread["values"]) <= spread["mean"] <= max(spread["values"])
    assert spread["mean"] == pytest.approx(result["re"]["features"]["micro"]["f1"], abs=0.05)
    from kgad.extract.report import markdown

    head = markdown(result, pipeline.CORPORA / "ner" / "dev.conll", pipeline.CORPORA / "re" / "dev.jsonl").splitlines()[0]
    assert "F1 over 3 seeds (mean ± std)" in head and head.count("|") == 10
    with pytest.raises(SystemExit, match="distinct seeds"):
        pipeline.train_seeds(tmp_path, pipeline.CORPORA, (1, 1), only=("gazetteer",), quiet=True)


def test_training_keeps_the_best_dev_epochs_weights_and_records_every_epochs_dev_f1():
    from kgad.extract.training import Progress, best_of

    net = torch.nn.Linear(1, 1, bias=False)
    scores = iter([0.5, 0.6, 0.55, 0.58])
    ran: list[int] = []

    def epoch() -> float:
        ran.append(len(ran) + 1)
        with torch.no_grad():
            net.weight.fill_(float(len(ran)))  # the weights remember which epoch wrote them
        return 0.0

    result = best_of(net, 4, epoch, lambda: next(scores), Progress("t", 4, quiet=True))
    assert ran == [1, 2, 3, 4] and result["best_epoch"] == 2 and result["dev_f1"] == 0.6
    assert result["dev_curve"] == [0.5, 0.6, 0.55, 0.58] and net.weight.item() == 2.0
