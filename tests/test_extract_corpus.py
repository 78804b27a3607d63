"""The corpus: cleaning removes what is not main text, annotations follow the guideline or are
refused by file and line, the split files are what the annotations make, split by document."""

from __future__ import annotations

import json
import shutil

import pytest

from kgad.extract import corpus
from kgad.extract.schema import ENTITY_TYPES, RELATIONS, SPLITS

RAW = """KG GRIPPER NOTES
Prepared by A. Example

Contents
1 Fingers ........ 3

1 Fingers

The finger length is limited by the bending stress [4]. A long fin-
ger deflects more (see Fig. 2).

Figure 2 Finger deflection under load.

Gripper Notes
Page 3

- Each pad is moulded in PU.

Gripper Notes

References
[4] Example, B. Fingers. 2020.

Gripper Notes
"""


def test_cleaning_keeps_the_main_text_only():
    assert corpus.clean(RAW) == [
        "The finger length is limited by the bending stress.",
        "A long finger deflects more.",
        "Each pad is moulded in PU.",
    ]


def test_sentences_are_not_cut_after_abbreviations_decimals_or_initials():
    text = ("Use e.g. PU pads with a friction coefficient of 0.8 on the egg. The cube weighs 2.5 kg. "
            "As A. Example shows, the egg needs 2 N. The gear needs more.")
    assert corpus.sentences(text) == ["Use e.g. PU pads with a friction coefficient of 0.8 on the egg.",
                                      "The cube weighs 2.5 kg.", "As A. Example shows, the egg needs 2 N.",
                                      "The gear needs more."]


def test_a_revision_history_section_is_dropped():
    text = "1 Scope\n\nThe gripper holds eggs.\n\nRevision history\n\nRevised the stroke table in May.\n"
    assert corpus.clean(text) == ["The gripper holds eggs."]


def test_a_span_becomes_iob2_tags_on_token_boundaries():
    s = corpus.parse_sentence("[PU|MATERIAL] [pads|STRUCTURE] of 0.5 mm suit the [glass bottle|OBJECT].", "x:1")
    assert s.tokens == ["PU", "pads", "of", "0.5", "mm", "suit", "the", "glass", "bottle", "."]
    assert s.tags() == ["B-MATERIAL", "B-STRUCTURE", "O", "O", "O", "O", "O", "B-OBJECT", "I-OBJECT", "O"]


@pytest.mark.parametrize(("line", "message"), [
    ("The [glass bottle|OBJECT]s tip over.", "does not fall on token boundaries"),
    ("The [egg|FOOD] breaks.", "unknown entity type 'FOOD'"),
    ("The egg [breaks.", "a bracket that is no"),
])
def test_a_bad_span_is_refused_by_line(line, message):
    with pytest.raises(corpus.CorpusError, match=message):
        corpus.parse_sentence(line, "doc.ann:7")


def _ann(tmp_path, body: str):
    path = tmp_path / "d.ann"
    path.write_text("# doc: d\n# style: manual\n" + body)
    return path


@pytest.mark.parametrize(("body", "message"), [
    ("The [pads|STRUCTURE] suit the [egg|OBJECT].\n@ MADE_FROM | pads | egg\n", "unknown relation 'MADE_FROM'"),
    ("The [pads|STRUCTURE] suit the [egg|OBJECT].\n@ SUITABLE_FOR | pad | egg\n", "'pad' names no entity"),
    ("[PU|MATERIAL] and [PU|MATERIAL] [pads|STRUCTURE].\n@ MADE_OF | pads | PU\n", "write PU#1, PU#2"),
    ("The [pads|STRUCTURE] suit the [egg|OBJECT].\n@ SUITABLE_FOR | pads | egg\n@ NONE | egg | pads\n",
     "already has a relation"),
    ("@ IS_A | a | b\n", "before any sentence"),
    ("[PU|MATERIAL] and [PU|MATERIAL] [pads|STRUCTURE].\n@ MADE_OF | pads | PU#0\n", "a number >= 1"),
])
def test_a_bad_relation_line_is_refused_by_line(tmp_path, body, message):
    with pytest.raises(corpus.CorpusError, match=message):
        corpus.parse_ann(_ann(tmp_path, body))


def test_every_ordered_pair_is_an_example_and_unannotated_pairs_are_none(tmp_path):
    doc = corpus.parse_ann(_ann(tmp_path, "[PU|MATERIAL] [pads|STRUCTURE] suit the [egg|OBJECT].\n"
                                          "@ MADE_OF | pads | PU\n@ SUITABLE_FOR | pads | egg\n"))
    pairs = {(h.text, t.text): r for h, t, r in doc.sentences[0].pairs()}
    assert len(pairs) == 6
    assert pairs[("pads", "PU")] == "MADE_OF" and pairs[("PU", "pads")] == "NONE"
    assert pairs[("pads", "egg")] == "SUITABLE_FOR" and pairs[("egg", "PU")] == "NONE"
    lines = [json.loads(x) for x in corpus.relation_lines(doc.sentences).splitlines()]
    assert {x["relation"] for x in lines} == {"MADE_OF", "SUITABLE_FOR", "NONE"}
    made = next(x for x in lines if x["relation"] == "MADE_OF")
    assert made["head"] == {"start": 1, "end": 2, "type": "STRUCTURE"} and made["tail"]["start"] == 0


def test_an_annotation_that_does_not_match_its_cleaned_raw_document_is_refused(tmp_path):
    root = tmp_path / "c"
    (root / "raw").mkdir(parents=True)
    (root / "annotated").mkdir()
    (root / "raw" / "d.txt").write_text(RAW)
    (root / "annotated" / "d.ann").write_text("# doc: d\n# style: manual\n"
                                              "The [finger length|PARAMETER] is limited by the bending force.\n")
    with pytest.raises(corpus.CorpusError, match="is not the cleaned text of d.txt"):
        corpus.documents(root)


def test_conll_round_trips(tmp_path):
    s = corpus.parse_sentence("[Impedance control|CONTROL] sets the [gripper force|PARAMETER].", "x")
    path = tmp_path / "s.conll"
    path.write_text(corpus.conll([s]))
    assert corpus.read_conll(path) == [(s.tokens, s.tags())]
    path.write_text("Impedance\tB-CONTROLS\n")
    with pytest.raises(corpus.CorpusError, match="s.conll:1: unknown tag 'B-CONTROLS'"):
        corpus.read_conll(path)


# --- the shipped corpus ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def shipped():
    return corpus.documents()


def test_the_shipped_corpus_is_large_varied_and_split_by_document(shipped):
    splits = corpus.load_splits()
    assert sum(len(d.sentences) for d in shipped) >= 600
    assert {d.style for d in shipped} == {"handbook", "paper", "manual", "datasheet"}
    assert set(splits) == {d.name for d in shipped}
    assert set(splits.values()) == set(SPLITS)
    table = corpus.counts(shipped, splits)
    for split in SPLITS:  # every type and relation occurs in every split
        assert set(table[split]["entities"]) == set(ENTITY_TYPES), split
        assert set(RELATIONS) <= set(table[split]["relations"]), split
    thin = {r: n for r in RELATIONS if (n := table["train"]["relations"][r]) < 100}
    assert not thin, f"relations with fewer than 100 training pairs: {thin}"


def test_the_committed_split_files_are_what_the_annotations_make(tmp_path):
    root = tmp_path / "corpora"
    shutil.copytree(corpus.CORPORA, root)
    corpus.build(root)
    for sub in ("ner", "re", "cleaned"):
        for made in sorted((root / sub).iterdir()):
            committed = corpus.CORPORA / sub / made.name
            assert committed.is_file() and committed.read_text() == made.read_text(), \
                f"{committed} is stale: run python -m kgad.extract corpus"
    assert json.loads((root / "counts.json").read_text()) == json.loads((corpus.CORPORA / "counts.json").read_text())
    assert (root / "README.md").read_text() == (corpus.CORPORA / "README.md").read_text(), \
        "corpora/README.md's counts are stale: run python -m kgad.extract corpus"
