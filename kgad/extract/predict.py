"""Entities and relations of new text with the trained models.

The text's sentences, their tokens, the tagger's spans, and the relation classifier over every
ordered pair of a sentence's entities.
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

    def as_dict(self) -> dict[str, Any]:
        return {"relation": self.relation, "head": self.head.as_dict(), "tail": self.tail.as_dict()}


@dataclass
class Extracted:
    """What was found in one sentence."""

    text: str
    tokens: list[str]
    entities: list[Entity] = field(default_factory=list)
    relations: list[Relation] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return {"text": self.text, "entities": [e.as_dict() for e in self.entities],
                "relations": [r.as_dict() for r in self.relations]}


def split(text: str) -> list[str]:
    """A text's sentences: each non-empty line cut at its sentence ends."""
    return [s for line in text.splitlines() if line.strip() for s in sentences(line.strip())]


class Extractor:
    """A trained tagger and relation classifier, applied sentence by sentence."""

    def __init__(self, tagger: Any, classifier: Any, info: dict[str, str] | None = None):
        self.tagger, self.classifier = tagger, classifier
        self.info = info or {"tagger": tagger.kind, "classifier": classifier.kind}  #: what a graph's provenance names

    @classmethod
    def load(cls, models: Path, tagger: str = "bert_crf", classifier: str = "bilstm_att") -> Extractor:
        manifest = models / "manifest.json"
        data = json.loads(manifest.read_text()).get("data", "") if manifest.is_file() else ""
        return cls(ner.load(models / tagger), relations.load(models / classifier),
                   {"tagger": tagger, "classifier": classifier, "data": data, "models": str(models)})

    def extract(self, text: str) -> list[Extracted]:
        found, offsets = [], []
        for sentence in split(text):
            pieces = tokenize(sentence)
            found.append(Extracted(sentence, [t for t, _, _ in pieces]))
            offsets.append([(a, b) for _, a, b in pieces])
        if not found:
            return []
        for item, where, tags in zip(found, offsets, self.tagger.predict([f.tokens for f in found]), strict=True):
            item.entities = [Entity(s, e, k, item.text[where[s][0]:where[e - 1][1]]) for s, e, k in ner.spans_of(tags)]
        pairs, owners = [], []
        for item in found:
            for head in item.entities:
                for tail in item.entities:
                    if head is not tail:
                        pairs.append({"tokens": item.tokens,
                                      "head": {"start": head.start, "end": head.end, "type": head.type},
                                      "tail": {"start": tail.start, "end": tail.end, "type": tail.type}})
                        owners.append((item, head, tail))
        labels = self.classifier.predict(pairs) if pairs else []
        for (item, head, tail), label in zip(owners, labels, strict=True):
            if label != NONE:
                item.relations.append(Relation(label, head, tail))
        return found
