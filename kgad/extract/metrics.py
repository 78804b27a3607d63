"""Precision, recall and F1 as the field reports them.

- Entities: seqeval in strict IOB2 mode (a predicted span counts only if its start, end and
  type all match a gold span), per type and micro-averaged.
- Relations: micro over the 8 relations, NONE excluded (a pair predicted NONE is no
  prediction; a gold NONE pair predicted as a relation is a false positive), and per relation.
"""

from __future__ import annotations

from kgad.extract.schema import ENTITY_TYPES, NONE, RELATIONS

Scores = dict[str, float]


def prf(tp: int, fp: int, fn: int) -> Scores:
    p = tp / (tp + fp) if tp + fp else 0.0
    r = tp / (tp + fn) if tp + fn else 0.0
    return {"precision": p, "recall": r, "f1": 2 * p * r / (p + r) if p + r else 0.0, "support": float(tp + fn)}


def entity_scores(gold: list[list[str]], pred: list[list[str]]) -> dict[str, Scores]:
    """Per entity type and ``micro``: precision, recall, F1, support (gold spans)."""
    from seqeval.metrics import classification_report
    from seqeval.scheme import IOB2

    if len(gold) != len(pred) or any(len(g) != len(p) for g, p in zip(gold, pred, strict=False)):
        raise ValueError("gold and predicted tag sequences differ in number or length")
    report = classification_report(gold, pred, mode="strict", scheme=IOB2, output_dict=True, zero_division=0)
    out = {t: {k: float(report[t][k if k != "f1" else "f1-score"]) for k in ("precision", "recall", "f1", "support")}
           for t in ENTITY_TYPES if t in report}
    micro = report["micro avg"]
    out["micro"] = {"precision": float(micro["precision"]), "recall": float(micro["recall"]),
                    "f1": float(micro["f1-score"]), "support": float(micro["support"])}
    return out


def relation_scores(gold: list[str], pred: list[str]) -> dict[str, Scores]:
    """Per relation and ``micro`` over the 8 relations (NONE excluded)."""
    if len(gold) != len(pred):
        raise ValueError(f"{len(gold)} gold labels but {len(pred)} predictions")
    out = {}
    for rel in RELATIONS:
        tp = sum(g == p == rel for g, p in zip(gold, pred, strict=True))
        fp = sum(p == rel and g != rel for g, p in zip(gold, pred, strict=True))
        fn = sum(g == rel and p != rel for g, p in zip(gold, pred, strict=True))
        out[rel] = prf(tp, fp, fn)
    tp = sum(g == p != NONE for g, p in zip(gold, pred, strict=True))
    fp = sum(p != NONE and p != g for g, p in zip(gold, pred, strict=True))
    fn = sum(g != NONE and p != g for g, p in zip(gold, pred, strict=True))
    out["micro"] = prf(tp, fp, fn)
    return out
