"""The extraction CLI: ``python -m kgad.extract corpus | train | evaluate | predict | build``.

- ``corpus``: clean a raw document (``--clean``), check the annotations (``--check``), or write the
  cleaned sentences and the split files (no flag).
- ``train``: fit the entity taggers and relation classifiers (ours and the baselines) on the train
  split, choosing epochs on dev; saved under ``--models`` (default ``models/extract``).
- ``evaluate``: per type P/R/F1 and micro averages of every saved model on ``--ner-data`` and
  ``--re-data`` (default: the test split), and the triples of the whole chain (predicted entities,
  then relations on the predicted pairs, exact match); ``--table`` writes the README's table.
- ``predict "text"``: the entities and relations of each sentence of the text.
- ``build``: predicted triples of sentences (default: the cleaned corpus) into a graph, SHACL-checked;
  a relation below the calibrated confidence threshold (chosen on dev for a stated precision) is
  not written, and counted.

``--re-model`` picks the relation model (``bilstm_att``, the paper's, ``bert`` or ``bert_onepass``).

The last stdout line of each command is JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from kgad.extract import corpus


def _corpus(args: argparse.Namespace) -> int:
    if args.clean:
        for sentence in corpus.clean(args.clean.read_text()):
            print(sentence)
        return 0
    try:
        if args.check:
            docs = corpus.documents(args.root, args.doc or None)
            print(json.dumps({"documents": len(docs), "sentences": sum(len(d.sentences) for d in docs)}))
            return 0
        table = corpus.build(args.root)
    except corpus.CorpusError as err:
        print(f"kgad.extract corpus: {err}", file=sys.stderr)
        return 2
    print(json.dumps(table))
    return 0


def _train(args: argparse.Namespace) -> int:
    from kgad.extract import pipeline

    only = tuple(args.only.split(",")) if args.only else (*pipeline.TAGGERS, *pipeline.CLASSIFIERS)
    if args.seeds:
        try:
            seeds = tuple(int(x) for x in args.seeds.split(","))
        except ValueError:
            raise SystemExit(f"kgad.extract: --seeds {args.seeds!r} is not allowed: comma-separated integers") from None
        manifest = pipeline.train_seeds(args.models, args.root, seeds, only, args.encoder, args.quiet, args.reduced)
    else:
        plan = (pipeline.Plan.reduced if args.reduced else pipeline.Plan.full)(args.encoder, args.seed)
        manifest = pipeline.train(args.models, args.root, plan, only=only, quiet=args.quiet)
    for name, info in manifest["models"].items():
        print(f"{name:11s} dev F1 {info['dev_f1']:.3f}  trained in {info['train_s']:.0f} s", file=sys.stderr)
    print(json.dumps({"models": str(args.models), "data": manifest["data"],
                      "dev_f1": {k: v["dev_f1"] for k, v in manifest["models"].items()},
                      "train_s": {k: v["train_s"] for k, v in manifest["models"].items()}}))
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from kgad.extract import pipeline, report

    ner_data = args.ner_data or args.root / "ner" / "test.conll"
    re_data = args.re_data or args.root / "re" / "test.jsonl"
    result = pipeline.evaluate(args.models, ner_data, re_data)
    print(report.text(result))
    if args.table:
        report.write_readme(result, args.table, ner_data, re_data)
    ours_ner = result["ner"].get(pipeline.TAGGERS[0], {}).get("micro")
    ours_re = result["re"].get(args.re_model, {}).get("micro")
    pick = lambda s: None if s is None else {k: s[k] for k in ("precision", "recall", "f1")}  # noqa: E731
    chain = result["triples"].get(args.re_model, {})
    print(json.dumps({"ner": pick(ours_ner), "re": pick(ours_re), "re_model": args.re_model,
                      "triples": pick(chain.get("all")), "triples_calibrated": chain.get("calibrated"),
                      "re_models": {k: pick(result["re"][k]["micro"]) for k in pipeline.RE_MODELS if k in result["re"]},
                      "baselines": {"ner": {k: pick(v["micro"]) for k, v in result["ner"].items()
                                            if k != pipeline.TAGGERS[0]},
                                    "re": {k: pick(v["micro"]) for k, v in result["re"].items()
                                           if k not in pipeline.RE_MODELS}}}))
    return 0


def _predict(args: argparse.Namespace) -> int:
    from kgad.extract import predict

    extractor = predict.Extractor.load(args.models, tagger=args.tagger, classifier=args.re_model)
    found = extractor.extract(args.text)
    for sentence in found:
        print(sentence.text)
        for e in sentence.entities:
            print(f"  entity   {e.type:10s} {e.text}")
        for r in sentence.relations:
            print(f"  relation {r.relation}({r.head.text}, {r.tail.text})  p={r.confidence:.2f}")
        for r in sentence.uncertain:
            print(f"  below the threshold {extractor.threshold:.2f}: {r.relation}({r.head.text}, {r.tail.text})  "
                  f"p={r.confidence:.2f}")
    print(json.dumps([s.as_dict() for s in found]))
    return 0


def _build(args: argparse.Namespace) -> int:
    from kgad.extract import predict, triples

    extractor = predict.Extractor.load(args.models, classifier=args.re_model)
    if args.text:
        sources = [("command line", args.text)]
    else:
        files = args.files or sorted((args.root / "cleaned").glob("*.txt"))
        if not files:
            raise SystemExit("kgad.extract build: no sentences (give --text or files, or write corpora/cleaned)")
        sources = [(str(f), f.read_text()) for f in files]
    found = [(src, s) for src, text in sources for s in extractor.extract(text)]
    uncertain = sum(len(s.uncertain) for _, s in found)
    if extractor.threshold <= 0.0:
        print(f"kgad.extract build: no calibrated threshold for {extractor.info['tagger']} + "
              f"{extractor.info['classifier']} in {args.models} (train writes one); every relation is kept",
              file=sys.stderr)
    else:
        print(f"kgad.extract build: {sum(len(s.relations) for _, s in found)} relations at or above the calibrated "
              f"threshold {extractor.threshold:.3f} kept, {uncertain} below it not written", file=sys.stderr)
    result = triples.add(args.graph, found, extractor.info)
    for refused in result.refused:
        print(f"refused: {refused}", file=sys.stderr)
    print(json.dumps({**result.as_dict(), "threshold": extractor.threshold, "below_threshold": uncertain}))
    return 0


def main(argv: list[str] | None = None) -> int:
    from kgad.extract.pipeline import MODELS, RE_MODEL, RE_MODELS

    parser = argparse.ArgumentParser(prog="python -m kgad.extract", description=__doc__.split("\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    parser.add_argument("--threads", type=int, default=1,
                        help="torch threads (1: small models on 2 cores run fastest with one)")
    sub = parser.add_subparsers(dest="command", required=True)
    cp = sub.add_parser("corpus", help="clean a raw document, check the annotations, or write the split files")
    cp.add_argument("--root", type=Path, default=corpus.CORPORA, help="the corpus folder (default corpora/)")
    mode = cp.add_mutually_exclusive_group()
    mode.add_argument("--clean", type=Path, metavar="RAW", help="print a raw document's cleaned sentences")
    mode.add_argument("--check", action="store_true", help="check every annotation file against the guideline")
    cp.add_argument("--doc", action="append", help="with --check: only this document (repeatable)")

    tr = sub.add_parser("train", help="train the entity taggers and relation classifiers")
    tr.add_argument("--models", type=Path, default=MODELS, help="where to save them (default models/extract)")
    tr.add_argument("--root", type=Path, default=corpus.CORPORA)
    tr.add_argument("--encoder", default="minilm", help="minilm (the packaged BERT) | tiny (random, for tests)")
    tr.add_argument("--reduced", action="store_true", help="fewer epochs (the test suite's)")
    tr.add_argument("--only", help="a comma-separated subset of: bert_crf,bilstm_crf,gazetteer,bilstm_att,bert,bert_onepass,bilstm,features")
    tr.add_argument("--seed", type=int, default=0)
    tr.add_argument("--seeds", help="train once per seed (e.g. 0,1,2) into MODELS/seeds/<seed>/; the defaults are "
                    "each model's median seed by dev F1, and evaluate reports the seeds' spread")
    tr.add_argument("--quiet", action="store_true", help="no progress bars")

    ev = sub.add_parser("evaluate", help="P/R/F1 of the trained models on a split")
    ev.add_argument("--models", type=Path, default=MODELS)
    ev.add_argument("--root", type=Path, default=corpus.CORPORA)
    ev.add_argument("--ner-data", type=Path, help="a CoNLL file (default corpora/ner/test.conll)")
    ev.add_argument("--re-data", type=Path, help="a relation JSONL file (default corpora/re/test.jsonl)")
    ev.add_argument("--table", type=Path, metavar="README", help="write the results table into this README")
    re_model = {"default": RE_MODEL, "choices": RE_MODELS,
                "help": f"the relation model (default {RE_MODEL}: the better on our test split)"}
    ev.add_argument("--re-model", **re_model)  # type: ignore[arg-type]

    pr = sub.add_parser("predict", help="entities and relations of a text")
    pr.add_argument("text")
    pr.add_argument("--models", type=Path, default=MODELS)
    pr.add_argument("--tagger", default="bert_crf")
    pr.add_argument("--re-model", **re_model)  # type: ignore[arg-type]

    bd = sub.add_parser("build", help="predicted triples into a graph, SHACL-checked, with provenance")
    bd.add_argument("--graph", type=Path, required=True, help="the Turtle file to add the triples to (created if new)")
    bd.add_argument("--models", type=Path, default=MODELS)
    bd.add_argument("--root", type=Path, default=corpus.CORPORA)
    bd.add_argument("--text", help="a text to extract from (default: the files, else corpora/cleaned/*.txt)")
    bd.add_argument("files", type=Path, nargs="*")
    bd.add_argument("--re-model", **re_model)  # type: ignore[arg-type]
    args = parser.parse_args(argv)
    if args.threads < 1:
        parser.error(f"--threads {args.threads} is not allowed: it must be >= 1")
    if args.command != "corpus":
        import torch

        torch.set_num_threads(args.threads)
    commands = {"corpus": _corpus, "train": _train, "evaluate": _evaluate, "predict": _predict, "build": _build}
    return commands[args.command](args)
