"""Entities and relations of new text with the trained models.

The text's sentences, their tokens, the tagger's spans, and the relation classifier over every
ordered pair of a sentence's entities. A relation whose probability is below the extractor's
threshold (the calibrated one of :mod:`kgad.extract.endtoend`, saved beside the models) is kept
apart as uncertain, not among the sentence's relations.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from kgad.extract import ner, relations
from kgad.extract.corpus import sentences, tokenize
from kgad.extract.schema import NONE


@dataclass(frozen=True)
class Entity:
    start: int
    end: int
    type: str
    text: str

    def as_dict(self) -> dict[str, Any]:
        return {"start": self.start, "end": self.end, "type": self.type, "text": self.text}


@dataclass(frozen=True)
class Relation:
    relation: str
    head: Entity
    tail: Entity
    confidence: float = 1.0  #: the classifier's probability of the relation

    def as_dict(self) -> dict[str, Any]:
        return {"relation": self.relation, "head": self.head.as_dict(), "tail": self.tail.as_dict(),
                "confidence": round(self.confidence, 4)}


@dataclass
class Extracted:
    """What was found in one sentence."""

    text: str
    tokens: list[str]
    entities: list[Entity] = field(default_factory=list)
    relations: list[Relation] = field(default_factory=list)
    uncertain: list[Relation] = field(default_factory=list)  #: below the threshold: not kept

    def as_dict(self) -> dict[str, Any]:
        return {"text": self.text, "entities": [e.as_dict() for e in self.entities],
                "relations": [r.as_dict() for r in self.relations], "uncertain": [r.as_dict() for r in self.uncertain]}


def split(text: str) -> list[str]:
    """A text's sentences: each non-empty line cut at its sentence ends."""
    return [s for line in text.splitlines() if line.strip() for s in sentences(line.strip())]


class Extractor:
    """A trained tagger and relation classifier, applied sentence by sentence; relations below
    ``threshold`` are uncertain."""

    def __init__(self, tagger: Any, classifier: Any, info: dict[str, str] | None = None, threshold: float = 0.0):
        self.tagger, self.classifier = tagger, classifier
        self.info = info or {"tagger": tagger.kind, "classifier": classifier.kind}  #: what a graph's provenance names
        self.threshold = threshold

    @classmethod
    def load(cls, models: Path, tagger: str = "bert_crf", classifier: str | None = None,
             calibrated: bool = True) -> Extractor:
        """The saved models (the classifier: the default relation model, ``pipeline.RE_MODEL``);
        with ``calibrated``, the threshold saved for this tagger and classifier (none: 0)."""
        from kgad.extract.endtoend import load_calibration
        from kgad.extract.pipeline import RE_MODEL

        classifier = classifier or RE_MODEL
        manifest = models / "manifest.json"
        data = json.loads(manifest.read_text()).get("data", "") if manifest.is_file() else ""
        info = {"tagger": tagger, "classifier": classifier, "data": data, "models": str(models)}
        cal = load_calibration(models, tagger, classifier) if calibrated else None
        threshold = 0.0
        if cal is not None:
            threshold = cal.threshold
            info["threshold"] = f"{cal.threshold:.6g}"
        return cls(ner.load(models / tagger), relations.load(models / classifier), info, threshold)

    def extract(self, text: str) -> list[Extracted]:
        """The entities and relations of each sentence of ``text``."""
        sentences = split(text)
        pieces = [tokenize(s) for s in sentences]
        return self.from_tokens([[t for t, _, _ in p] for p in pieces], texts=sentences,
                                offsets=[[(a, b) for _, a, b in p] for p in pieces])

    def from_tokens(self, sentences: list[list[str]], threshold: float | None = None, texts: list[str] | None = None,
                    offsets: list[list[tuple[int, int]]] | None = None) -> list[Extracted]:
        """The entities and relations of tokenized sentences (an entity's text: its tokens
        joined, or its characters of ``texts`` at ``offsets``); ``threshold`` overrides the
        extractor's."""
        limit = self.threshold if threshold is None else threshold
        found = [Extracted(texts[i] if texts else " ".join(tokens), tokens) for i, tokens in enumerate(sentences)]
        if not found:
            return []
        for i, (item, tags) in enumerate(zip(found, self.tagger.predict([f.tokens for f in found]), strict=True)):
            for s, e, k in ner.spans_of(tags):
                text = item.text[offsets[i][s][0]:offsets[i][e - 1][1]] if offsets else " ".join(item.tokens[s:e])
                item.entities.append(Entity(s, e, k, text))
        pairs, owners = [], []
        for item in found:
            for head in item.entities:
                for tail in item.entities:
                    if head is not tail:
                        pairs.append({"tokens": item.tokens,
                                      "head": {"start": head.start, "end": head.end, "type": head.type},
                                      "tail": {"start": tail.start, "end": tail.end, "type": tail.type}})
                        owners.append((item, head, tail))
        labels = self.classifier.confidences(pairs) if pairs else []
        for (item, head, tail), (label, confidence) in zip(owners, labels, strict=True):
            if label != NONE:
                found_relation = Relation(label, head, tail, confidence)
                (item.relations if confidence >= limit else item.uncertain).append(found_relation)
        return found
