"""Training and evaluating the extractors and their baselines on the corpus's split files.

``train`` fits, on ``corpora/ner/train.conll`` and ``corpora/re/train.jsonl`` (the dev files
choose each neural model's best epoch): the entity taggers ``bert_crf`` (ours), ``bilstm_crf``
and ``gazetteer``; the relation classifiers ``bilstm_att`` (the paper's), ``bert`` (a transformer
with typed entity markers, one pass per pair), ``bert_onepass`` (the same, every entity marked,
one pass per sentence), ``bilstm`` and ``features``. Each is saved in ``<models>/<name>/``
with ``manifest.json`` beside them (the configs, the data's hash, the dev scores, the times).
Relations are trained and scored on the gold entity pairs; then, for ``bert_crf`` with each
relation model of :data:`RE_MODELS`, the whole text-to-triple chain is run on the dev sentences
and a confidence threshold calibrated for :data:`kgad.extract.endtoend.TARGET_PRECISION`
(``calibration.json``). ``evaluate`` scores the same chain's triples on the test split.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from kgad.extract import endtoend, ner, relations
from kgad.extract.corpus import CORPORA, read_conll, read_relations
from kgad.extract.metrics import entity_scores, relation_scores
from kgad.extract.training import Progress

MODELS = Path(__file__).resolve().parent.parent.parent / "models" / "extract"
TAGGERS = ("bert_crf", "bilstm_crf", "gazetteer")  #: ours first
CLASSIFIERS = ("bilstm_att", "bert", "bert_onepass", "bilstm", "features")  #: the relation models, then the baselines
#: The relation models a user chooses between (``--re-model``); the others are baselines.
RE_MODELS = ("bilstm_att", "bert", "bert_onepass")
#: The relation model of ``predict``, ``build`` and the evaluation's headline (``--re-model``'s default).
RE_MODEL = "bilstm_att"


@dataclass
class Plan:
    """What ``train`` fits, and how long."""

    tagger: ner.TaggerConfig
    bilstm_crf: ner.TaggerConfig
    classifier: relations.RelationConfig
    plain: relations.RelationConfig
    bert: relations.RelationConfig
    onepass: relations.RelationConfig

    @classmethod
    def full(cls, encoder: str = "minilm", seed: int = 0) -> Plan:
        # bert: one pass of the encoder per pair, so fewer epochs and NONE pairs than the BiLSTMs'
        return cls(ner.TaggerConfig(kind="bert_crf", encoder=encoder, epochs=10, seed=seed),
                   ner.TaggerConfig(kind="bilstm_crf", epochs=30, head_lr=3e-3, seed=seed),
                   relations.RelationConfig(kind="bilstm_att", seed=seed),
                   relations.RelationConfig(kind="bilstm", seed=seed),
                   relations.RelationConfig(kind="bert", encoder=encoder, epochs=3, batch=16, lr=5e-4, dropout=0.1,
                                            none_ratio=3.0, seed=seed),
                   # one pass per sentence: every pair seen for a sentence's cost, so more epochs
                   relations.RelationConfig(kind="bert_onepass", encoder=encoder, epochs=6, batch=8, lr=5e-4,
                                            dropout=0.1, seed=seed))

    @classmethod
    def reduced(cls, encoder: str = "minilm", seed: int = 0) -> Plan:
        """The test suite's: fewer epochs, the same models."""
        plan = cls.full(encoder, seed)
        return cls(replace(plan.tagger, epochs=3, lr=1e-4), replace(plan.bilstm_crf, epochs=10),
                   replace(plan.classifier, epochs=4), replace(plan.plain, epochs=4),
                   replace(plan.bert, epochs=1, none_ratio=1.0), replace(plan.onepass, epochs=2))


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
                       ("bilstm_att", plan.classifier), ("bert", plan.bert), ("bert_onepass", plan.onepass)):
        if name in only:
            tic = time.perf_counter()
            classifier = relations.build(rcfg, pairs)
            total = classifier.steps(pairs) if isinstance(classifier, relations.NeuralRelations) else 1
            result = classifier.fit(pairs, pairs_dev, _re_f1, Progress(f"train {name}", total, quiet))
            record(name, classifier, tic, result, rcfg if name != "features" else None)
    (models / "manifest.json").write_text(json.dumps(manifest, indent=1))  # saved before the chain runs
    calibrate_saved(models, manifest, tagged_dev, pairs_dev,
                    lambda re_model: bool({TAGGERS[0], re_model} & set(only)))
    return manifest


def calibrate_saved(models: Path, manifest: dict[str, Any], tagged_dev: list, pairs_dev: list,
                    wanted: Callable[[str], bool]) -> None:
    """For each relation model of :data:`RE_MODELS` saved beside ``bert_crf`` for which
    ``wanted(name)`` holds: the text-to-triple chain's threshold on the dev sentences, recorded
    in the manifest (written to ``models/manifest.json``)."""
    for re_model in RE_MODELS:
        if (models / TAGGERS[0]).is_dir() and (models / re_model).is_dir() and wanted(re_model):
            manifest["models"][re_model]["calibration"] = asdict(
                calibrate_chain(models, tagged_dev, pairs_dev, TAGGERS[0], re_model))
    (models / "manifest.json").write_text(json.dumps(manifest, indent=1))


SEEDS_DIR = "seeds"  #: ``<models>/seeds/<seed>/``: each training seed's models (train_seeds)


def train_seeds(models: Path, root: Path, seeds: tuple[int, ...], only: tuple[str, ...], encoder: str = "minilm",
                quiet: bool = False, reduced: bool = False) -> dict[str, Any]:
    """Train the models of ``only`` once per seed into ``<models>/seeds/<seed>/``; the default
    models (``<models>/<name>/``) become each model's median seed by dev F1 (chosen on dev, never
    on test), recorded in the manifest's ``seeds`` with every seed's dev F1; then the chain's
    thresholds are calibrated for the defaults. ``evaluate`` reports the test spread over seeds."""
    if len(seeds) < 1 or len(set(seeds)) != len(seeds):
        raise SystemExit(f"kgad.extract: --seeds {','.join(map(str, seeds))} is not allowed: distinct seeds, at least one")
    runs = {}
    for seed in seeds:
        plan = (Plan.reduced if reduced else Plan.full)(encoder, seed)
        runs[seed] = train(models / SEEDS_DIR / str(seed), root, plan, only=only, quiet=quiet)
    first = runs[seeds[0]]
    manifest: dict[str, Any] = {k: first[k] for k in ("data", "train_sentences", "train_pairs")}
    manifest["models"], manifest["seeds"] = {}, {}
    for name in only:
        by_dev = sorted(seeds, key=lambda s: (runs[s]["models"][name]["dev_f1"], s))
        median = by_dev[(len(by_dev) - 1) // 2]
        shutil.rmtree(models / name, ignore_errors=True)
        shutil.copytree(models / SEEDS_DIR / str(median) / name, models / name)
        manifest["models"][name] = {**runs[median]["models"][name], "seed": median}
        manifest["models"][name].pop("calibration", None)
        manifest["seeds"][name] = {"chosen": median, "dev_f1": {str(s): runs[s]["models"][name]["dev_f1"] for s in seeds},
                                   "train_s": {str(s): runs[s]["models"][name]["train_s"] for s in seeds}}
    (models / endtoend.CALIBRATION).unlink(missing_ok=True)
    tagged_dev, pairs_dev = read_conll(split_files(root, "dev")[0]), read_relations(split_files(root, "dev")[1])
    calibrate_saved(models, manifest, tagged_dev, pairs_dev, lambda re_model: re_model in manifest["models"])
    return manifest


def calibrate_chain(models: Path, tagged_dev: list, pairs_dev: list, tagger: str, classifier: str,
                    target: float = endtoend.TARGET_PRECISION) -> endtoend.Calibration:
    """The threshold of the saved ``tagger`` + ``classifier`` for ``target`` precision of the
    triples they extract from the dev sentences; saved in ``models/calibration.json``."""
    from kgad.extract.predict import Extractor

    extractor = Extractor.load(models, tagger, classifier, calibrated=False)
    found = endtoend.predicted_triples(extractor, [t for t, _ in tagged_dev])
    cal = replace(endtoend.calibrate(found, endtoend.gold_triples(pairs_dev), target), tagger=tagger,
                  classifier=classifier)
    cal.save(models)
    return cal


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
    out["triples"] = triple_scores(models, tagged, pairs)
    seeds = sorted((models / SEEDS_DIR).glob("*/manifest.json")) if (models / SEEDS_DIR).is_dir() else []
    if seeds:
        out["seeds"] = seed_spread([p.parent for p in seeds], tagged, pairs)
    if (models / "manifest.json").is_file():
        out["manifest"] = json.loads((models / "manifest.json").read_text())
    if not out["ner"] and not out["re"]:
        raise SystemExit(f"kgad.extract: {models} holds no trained model (run: python -m kgad.extract train)")
    return out


def triple_scores(models: Path, tagged: list, pairs: list) -> dict[str, Any]:
    """Per relation model of :data:`RE_MODELS` saved beside ``bert_crf``: the exact-match P/R/F1
    of the triples the chain extracts from the sentences of ``tagged``, against the related
    pairs of ``pairs``, at no threshold (``all``) and at the calibrated one (``calibrated``, with
    the threshold), and how many triples each keeps."""
    from kgad.extract.predict import Extractor

    gold = endtoend.gold_triples(pairs)
    out: dict[str, Any] = {}
    for classifier in RE_MODELS:
        if not ((models / TAGGERS[0]).is_dir() and (models / classifier).is_dir()):
            continue
        extractor = Extractor.load(models, TAGGERS[0], classifier)
        found = endtoend.predicted_triples(extractor, [t for t, _ in tagged])
        cal = endtoend.load_calibration(models, TAGGERS[0], classifier)
        entry: dict[str, Any] = {"all": {**endtoend.score(found, gold), "kept": len(found)}, "gold": sum(gold.values())}
        if cal is not None:
            entry["calibrated"] = {**endtoend.score(found, gold, cal.threshold), "threshold": cal.threshold,
                                   "kept": sum(c >= cal.threshold for _, c in found),
                                   "target_precision": cal.target_precision}
        out[classifier] = entry
    return out


def seed_spread(folders: list[Path], tagged: list, pairs: list) -> dict[str, Any]:
    """Per model trained in every seed folder: the test micro P/R/F1 of each seed, their mean and
    sample standard deviation (the spread a single seed's number hides)."""
    import numpy as np

    per: dict[str, dict[str, list[float]]] = {}
    seeds = []
    for folder in folders:
        seeds.append(folder.name)
        for name in TAGGERS:
            if (folder / name).is_dir():
                micro = entity_scores([g for _, g in tagged], ner.load(folder / name).predict([t for t, _ in tagged]))["micro"]
                for k in ("precision", "recall", "f1"):
                    per.setdefault(name, {}).setdefault(k, []).append(micro[k])
        for name in CLASSIFIERS:
            if (folder / name).is_dir():
                labels = relations.load(folder / name).predict(pairs)
                micro = relation_scores([e["relation"] for e in pairs], labels)["micro"]
                for k in ("precision", "recall", "f1"):
                    per.setdefault(name, {}).setdefault(k, []).append(micro[k])
    out: dict[str, Any] = {"seeds": seeds, "models": {}}
    for name, values in per.items():
        if len(values["f1"]) == len(folders):
            out["models"][name] = {k: {"values": v, "mean": float(np.mean(v)),
                                       "std": float(np.std(v, ddof=1)) if len(v) > 1 else 0.0}
                                   for k, v in values.items()}
    return out
