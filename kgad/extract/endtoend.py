"""Text to triples, scored: predicted entities, then relations on the predicted pairs.

What ``build`` adds from new text is a triple (head span and type, relation, tail span and type
in one sentence); one counts as correct only if all of it matches a gold triple exactly. Each
predicted triple carries the classifier's probability of its relation, so the same predictions
give the scores at any confidence threshold, and :func:`calibrate` picks, on the dev split, the
lowest threshold whose precision reaches a stated target: a wrong triple in the graph costs more
than a missing one.
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from kgad.extract.metrics import prf
from kgad.extract.schema import NONE

#: A triple: the sentence's tokens, head (start, end, type), relation, tail (start, end, type).
Key = tuple[tuple[str, ...], tuple[int, int, str], str, tuple[int, int, str]]
#: The file a calibrated threshold is saved in, beside the models.
CALIBRATION = "calibration.json"
#: The precision a calibrated build aims at, unless told otherwise.
TARGET_PRECISION = 0.9


def gold_triples(pairs: list[dict[str, Any]]) -> Counter[Key]:
    """The related pairs of a relation file as triples (a sentence repeated counts twice)."""
    out: Counter[Key] = Counter()
    for e in pairs:
        if e["relation"] != NONE:
            h, t = e["head"], e["tail"]
            out[(tuple(e["tokens"]), (h["start"], h["end"], h["type"]), e["relation"],
                 (t["start"], t["end"], t["type"]))] += 1
    return out


def predicted_triples(extractor: Any, sentences: list[list[str]]) -> list[tuple[Key, float]]:
    """Every triple the extractor (:class:`kgad.extract.predict.Extractor`) finds in the
    tokenized sentences, at no threshold, with its relation's probability."""
    out = []
    for item in extractor.from_tokens(sentences, threshold=0.0):
        for r in item.relations:
            out.append(((tuple(item.tokens), (r.head.start, r.head.end, r.head.type), r.relation,
                         (r.tail.start, r.tail.end, r.tail.type)), r.confidence))
    return out


def score(predicted: list[tuple[Key, float]], gold: Counter[Key], threshold: float = 0.0) -> dict[str, float]:
    """Exact-match precision, recall and F1 of the triples at or above ``threshold``."""
    kept = Counter(k for k, c in predicted if c >= threshold)
    tp = sum((kept & gold).values())
    return prf(tp, sum(kept.values()) - tp, sum(gold.values()) - tp)


@dataclass
class Calibration:
    """A confidence threshold chosen on the dev split for a target precision."""

    threshold: float
    target_precision: float
    dev_precision: float
    dev_recall: float
    dev_kept: int  #: dev triples at or above the threshold
    dev_predicted: int  #: dev triples at no threshold
    reached: bool  #: whether any threshold reaches the target (else: the most precise one)
    tagger: str = ""
    classifier: str = ""

    def save(self, folder: Path) -> Path:
        """Into ``folder``'s calibration file, beside the thresholds of other model pairs."""
        path = folder / CALIBRATION
        table = json.loads(path.read_text()) if path.is_file() else {}
        table[f"{self.tagger}+{self.classifier}"] = asdict(self)
        path.write_text(json.dumps(table, indent=1))
        return path


def calibrate(predicted: list[tuple[Key, float]], gold: Counter[Key],
              target: float = TARGET_PRECISION) -> Calibration:
    """The lowest threshold (one of the predictions' confidences) whose dev precision is at least
    ``target`` (the most triples kept at that precision); if none reaches it, the threshold of the
    highest precision (ties: the lower threshold)."""
    if not 0.0 < target <= 1.0:
        raise ValueError(f"target precision {target} is not allowed: it must be in (0, 1]")
    best: tuple[float, float] | None = None  # (precision, -threshold) of the most precise
    chosen: float | None = None
    for t in sorted({c for _, c in predicted}):
        p = score(predicted, gold, t)["precision"]
        if p >= target and chosen is None:
            chosen = t
        if best is None or (p, -t) > best:
            best = (p, -t)
    reached = chosen is not None
    threshold = chosen if chosen is not None else (-best[1] if best is not None else 1.0)
    s = score(predicted, gold, threshold)
    return Calibration(threshold=threshold, target_precision=target, dev_precision=s["precision"],
                       dev_recall=s["recall"], dev_kept=sum(c >= threshold for _, c in predicted),
                       dev_predicted=len(predicted), reached=reached)


def load_calibration(folder: Path, tagger: str, classifier: str) -> Calibration | None:
    """The calibration saved in ``folder`` for this tagger and classifier, if any."""
    path = folder / CALIBRATION
    entry = json.loads(path.read_text()).get(f"{tagger}+{classifier}") if path.is_file() else None
    return Calibration(**entry) if entry else None
