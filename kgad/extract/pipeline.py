"""Training and evaluating the extractors and their baselines on the corpus's split files.

``train`` fits, on ``corpora/ner/train.conll`` and ``corpora/re/train.jsonl`` (the dev files
choose each neural model's best epoch): the entity taggers ``bert_crf`` (ours), ``bilstm_crf``
and ``gazetteer``; the relation classifiers ``bilstm_att`` (ours), ``bilstm`` and ``features``.
Each is saved in ``<models>/<name>/`` with ``manifest.json`` beside them (the configs, the data's
hash, the dev scores, the times). Relations are classified on the gold entity pairs.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from kgad.extract import ner, relations
from kgad.extract.corpus import CORPORA, read_conll, read_relations
from kgad.extract.metrics import entity_scores, relation_scores
from kgad.extract.training import Progress

MODELS = Path(__file__).resolve().parent.parent.parent / "models" / "extract"
TAGGERS = ("bert_crf", "bilstm_crf", "gazetteer")  #: ours first
CLASSIFIERS = ("bilstm_att", "bilstm", "features")  #: ours first


@dataclass
class Plan:
    """What ``train`` fits, and how long."""

    tagger: ner.TaggerConfig
    bilstm_crf: ner.TaggerConfig
    classifier: relations.RelationConfig
    plain: relations.RelationConfig

    @classmethod
    def full(cls, encoder: str = "minilm", seed: int = 0) -> Plan:
        return cls(ner.TaggerConfig(kind="bert_crf", encoder=encoder, epochs=10, seed=seed),
                   ner.TaggerConfig(kind="bilstm_crf", epochs=30, head_lr=3e-3, seed=seed),
                   relations.RelationConfig(kind="bilstm_att", seed=seed),
                   relations.RelationConfig(kind="bilstm", seed=seed))

    @classmethod
    def reduced(cls, encoder: str = "minilm", seed: int = 0) -> Plan:
        """The test suite's: fewer epochs, the same models."""
        plan = cls.full(encoder, seed)
        return cls(replace(plan.tagger, epochs=4, lr=1e-4), replace(plan.bilstm_crf, epochs=10),
                   replace(plan.classifier, epochs=6), replace(plan.plain, epochs=6))


def data_hash(*files: Path) -> str:
    digest = hashlib.sha256()
    for f in files:
        digest.update(f.name.encode() + b"\0" + f.read_bytes())
    return digest.hexdigest()[:16]


def _ner_f1(dev: list, pred: list[list[str]]) -> float:
    return entity_scores([g for _, g in dev], pred)["micro"]["f1"]


def _re_f1(dev: list, pred: list[str]) -> float:
    return relation_scores([e["relation"] for e in dev], pred)["micro"]["f1"]


def split_files(root: Path, split: str) -> tuple[Path, Path]:
    ner_file, re_file = root / "ner" / f"{split}.conll", root / "re" / f"{split}.jsonl"
    for f in (ner_file, re_file):
        if not f.is_file():
            raise SystemExit(f"kgad.extract: no {f} (write the split files: python -m kgad.extract corpus)")
    return ner_file, re_file


def train(models: Path = MODELS, root: Path = CORPORA, plan: Plan | None = None,
          only: tuple[str, ...] = (*TAGGERS, *CLASSIFIERS), quiet: bool = False) -> dict[str, Any]:
    """Fit the models named in ``only`` and save them under ``models``; returns the manifest."""
    plan = plan or Plan.full()
    unknown = set(only) - set(TAGGERS) - set(CLASSIFIERS)
    if unknown:
        raise SystemExit(f"kgad.extract: unknown model {sorted(unknown)} (allowed: {', '.join(TAGGERS + CLASSIFIERS)})")
    train_ner, train_re = split_files(root, "train")
    dev_ner, dev_re = split_files(root, "dev")
    tagged, tagged_dev = read_conll(train_ner), read_conll(dev_ner)
    pairs, pairs_dev = read_relations(train_re), read_relations(dev_re)
    manifest: dict[str, Any] = {"data": data_hash(train_ner, train_re, dev_ner, dev_re),
                                "train_sentences": len(tagged), "train_pairs": len(pairs), "models": {}}
    models.mkdir(parents=True, exist_ok=True)
    before = models / "manifest.json"
    if before.is_file():  # a subset (--only) keeps the others' entries if they learnt from the same data
        old = json.loads(before.read_text())
        if old.get("data") == manifest["data"]:
            manifest["models"] = old.get("models", {})
        else:  # models trained on other data would be scored beside these: remove them
            for name in old.get("models", {}):
                if name not in only:
                    shutil.rmtree(models / name, ignore_errors=True)

    def record(name: str, model: Any, tic: float, result: dict[str, float], config: Any = None) -> None:
        model.save(models / name)
        manifest["models"][name] = {**result, "train_s": round(time.perf_counter() - tic, 1),
                                    "config": asdict(config) if config is not None else None}

    batches = lambda n, cfg: cfg.epochs * ((n + cfg.batch - 1) // cfg.batch)  # noqa: E731
    if "gazetteer" in only:
        tic = time.perf_counter()
        gaz = ner.GazetteerTagger.fit(tagged)
        record("gazetteer", gaz, tic, {"dev_f1": _ner_f1(tagged_dev, gaz.predict([t for t, _ in tagged_dev]))})
    for name, cfg in (("bilstm_crf", plan.bilstm_crf), ("bert_crf", plan.tagger)):
        if name in only:
            tic = time.perf_counter()
            tagger = ner.bert_crf(cfg) if name == "bert_crf" else ner.bilstm_crf(cfg, tagged)
            result = tagger.fit(tagged, tagged_dev, _ner_f1, Progress(f"train {name}", batches(len(tagged), cfg), quiet))
            record(name, tagger, tic, result, cfg)
    for name, rcfg in (("features", relations.RelationConfig(kind="features")), ("bilstm", plan.plain),
                       ("bilstm_att", plan.classifier)):
        if name in only:
            tic = time.perf_counter()
            classifier = relations.build(rcfg, pairs)
            total = classifier.steps(pairs) if isinstance(classifier, relations.NeuralRelations) else 1
            result = classifier.fit(pairs, pairs_dev, _re_f1, Progress(f"train {name}", total, quiet))
            record(name, classifier, tic, result, rcfg if name != "features" else None)
    (models / "manifest.json").write_text(json.dumps(manifest, indent=1))
    return manifest


def evaluate(models: Path, ner_data: Path, re_data: Path) -> dict[str, Any]:
    """Every saved model's scores on the given files: per type and micro for the taggers, per
    relation and micro for the classifiers."""
    for f in (ner_data, re_data):
        if not f.is_file():
            raise SystemExit(f"kgad.extract: no data file {f}")
    tagged, pairs = read_conll(ner_data), read_relations(re_data)
    out: dict[str, Any] = {"ner": {}, "re": {}, "sentences": len(tagged), "pairs": len(pairs)}
    for name in TAGGERS:
        if (models / name).is_dir():
            pred = ner.load(models / name).predict([t for t, _ in tagged])
            out["ner"][name] = entity_scores([g for _, g in tagged], pred)
    for name in CLASSIFIERS:
        if (models / name).is_dir():
            out["re"][name] = relation_scores([e["relation"] for e in pairs], relations.load(models / name).predict(pairs))
    if (models / "manifest.json").is_file():
        out["manifest"] = json.loads((models / "manifest.json").read_text())
    if not out["ner"] and not out["re"]:
        raise SystemExit(f"kgad.extract: {models} holds no trained model (run: python -m kgad.extract train)")
    return out
