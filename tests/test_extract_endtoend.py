"""The text-to-triple chain's scores and its calibrated threshold, on cases with known answers;
the transformer relation classifier's input and round trip."""

from __future__ import annotations

from collections import Counter

import pytest

from kgad.extract import endtoend, relations
from kgad.extract.schema import RELATION_LABELS

TOKENS = ("PU", "pads", "suit", "the", "egg")
PADS, PU, EGG = (1, 2, "STRUCTURE"), (0, 1, "MATERIAL"), (4, 5, "OBJECT")


def _gold() -> Counter:
    pairs = [{"tokens": list(TOKENS), "head": {"start": a[0], "end": a[1], "type": a[2]},
              "tail": {"start": b[0], "end": b[1], "type": b[2]}, "relation": rel}
             for a, b, rel in ((PADS, EGG, "SUITABLE_FOR"), (PADS, PU, "MADE_OF"), (PU, EGG, "NONE"))]
    return endtoend.gold_triples(pairs)


def test_a_triple_counts_only_with_both_spans_both_types_and_the_relation_exact():
    gold = _gold()
    assert sum(gold.values()) == 2  # NONE pairs are no triples
    predicted = [
        ((TOKENS, PADS, "SUITABLE_FOR", EGG), 0.9),  # right
        ((TOKENS, PADS, "HAS_PART", PU), 0.8),  # wrong relation
        ((TOKENS, (0, 2, "STRUCTURE"), "SUITABLE_FOR", EGG), 0.7),  # the head's span too long
    ]
    s = endtoend.score(predicted, gold)
    assert (s["precision"], s["recall"]) == pytest.approx((1 / 3, 1 / 2))
    assert endtoend.score(predicted, gold, threshold=0.85)["precision"] == 1.0  # only the right one is kept


def test_calibration_takes_the_lowest_threshold_that_reaches_the_target_precision():
    gold = _gold()
    right, wrong = (TOKENS, PADS, "SUITABLE_FOR", EGG), (TOKENS, PADS, "HAS_PART", PU)
    right2 = (TOKENS, PADS, "MADE_OF", PU)
    predicted = [(right, 0.95), (right2, 0.6), (wrong, 0.7)]
    cal = endtoend.calibrate(predicted, gold, target=0.9)
    # at 0.6 precision 2/3, at 0.7 1/2, at 0.95 1/1: the lowest reaching 0.9 is 0.95
    assert cal.reached and cal.threshold == 0.95 and cal.dev_precision == 1.0 and cal.dev_kept == 1
    low = endtoend.calibrate(predicted, gold, target=0.6)
    assert low.threshold == 0.6 and low.dev_recall == 1.0 and low.dev_kept == 3
    never = endtoend.calibrate([(wrong, 0.9)], gold, target=0.9)
    assert not never.reached and never.dev_precision == 0.0
    with pytest.raises(ValueError, match="target precision 1.5"):
        endtoend.calibrate(predicted, gold, target=1.5)


def test_a_calibration_is_saved_per_tagger_and_classifier(tmp_path):
    a = endtoend.Calibration(0.7, 0.9, 0.91, 0.5, 10, 30, True, "bert_crf", "bert")
    b = endtoend.Calibration(0.4, 0.9, 0.92, 0.4, 12, 30, True, "bert_crf", "bilstm_att")
    a.save(tmp_path)
    b.save(tmp_path)
    assert endtoend.load_calibration(tmp_path, "bert_crf", "bert") == a
    assert endtoend.load_calibration(tmp_path, "bert_crf", "bilstm_att") == b
    assert endtoend.load_calibration(tmp_path, "gazetteer", "bert") is None


def test_the_typed_punctuation_markers_surround_head_and_tail():
    ex = {"tokens": list(TOKENS), "head": {"start": 1, "end": 2, "type": "STRUCTURE"},
          "tail": {"start": 4, "end": 5, "type": "OBJECT"}, "relation": "SUITABLE_FOR"}
    words, h, t = relations.punct_marked(ex)
    assert words == ["PU", "@", "*", "structure", "*", "pads", "@", "suit", "the", "#", "^", "object", "^", "egg", "#"]
    assert (words[h], words[t]) == ("@", "#") and (h, t) == (1, 9)
    back = {**ex, "head": ex["tail"], "tail": ex["head"]}  # the direction is in the markers
    assert relations.punct_marked(back)[0][1:4] == ["#", "^", "structure"]


def test_the_bert_relation_classifier_scores_nine_labels_with_probabilities_and_round_trips(tmp_path):
    examples = [{"tokens": list(TOKENS), "head": {"start": 1, "end": 2, "type": "STRUCTURE"},
                 "tail": {"start": t[0], "end": t[1], "type": t[2]}, "relation": r}
                for t, r in ((EGG, "SUITABLE_FOR"), (PU, "MADE_OF"))]
    model = relations.build(relations.RelationConfig(kind="bert", encoder="tiny", dropout=0.0), examples)
    assert model.net(examples).shape == (2, len(RELATION_LABELS))
    confident = model.confidences(examples)
    assert all(label in RELATION_LABELS and 1 / len(RELATION_LABELS) <= p <= 1.0 for label, p in confident)
    model.save(tmp_path / "bert")
    again = relations.load(tmp_path / "bert")
    assert [(a, pytest.approx(p, abs=1e-5)) for a, p in again.confidences(examples)] == confident


def test_one_pass_marks_every_entity_once_and_scores_a_pair_the_same_whatever_the_batch():
    """bert_onepass: the sentence is encoded once with all its entities marked; a pair's scores do
    not depend on which other pairs share its batch, or on their order."""
    import random

    import torch

    spans = [PU, PADS, EGG]
    words, at = relations.all_marked(list(TOKENS), spans)
    assert words == ["@", "*", "material", "*", "PU", "@", "@", "*", "structure", "*", "pads", "@", "suit", "the",
                     "@", "*", "object", "*", "egg", "@"]
    assert at == {PU: 0, PADS: 6, EGG: 14}
    other = ("A", "vacuum", "gripper", "lifts", "glass")
    pairs = [{"tokens": list(TOKENS), "head": {"start": a[0], "end": a[1], "type": a[2]},
              "tail": {"start": b[0], "end": b[1], "type": b[2]}, "relation": "NONE"}
             for a in spans for b in spans if a != b]
    pairs += [{"tokens": list(other), "head": {"start": 1, "end": 3, "type": "CATEGORY"},
               "tail": {"start": 4, "end": 5, "type": "OBJECT"}, "relation": "SUITABLE_FOR"}]
    model = relations.build(relations.RelationConfig(kind="bert_onepass", encoder="tiny", dropout=0.0), pairs)
    batches = model.batches(pairs, 1)
    assert batches == [[0, 1, 2, 3, 4, 5], [6]]  # a sentence's pairs together
    torch.manual_seed(0)
    first = model.confidences(pairs)
    shuffled = list(range(len(pairs)))
    random.Random(1).shuffle(shuffled)
    again = model.confidences([pairs[i] for i in shuffled])
    for j, i in enumerate(shuffled):
        assert again[j][0] == first[i][0] and again[j][1] == pytest.approx(first[i][1], abs=1e-5)
