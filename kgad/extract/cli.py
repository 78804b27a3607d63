"""``python -m kgad.extract corpus | train | evaluate | predict | build``."""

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
            docs = corpus.documents(args.root)
            print(json.dumps({"documents": len(docs), "sentences": sum(len(d.sentences) for d in docs)}))
            return 0
        table = corpus.build(args.root)
    except corpus.CorpusError as err:
        print(f"kgad.extract corpus: {err}", file=sys.stderr)
        return 2
    print(json.dumps(table))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m kgad.extract", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    cp = sub.add_parser("corpus", help="clean a raw document, check the annotations, or write the split files")
    cp.add_argument("--root", type=Path, default=corpus.CORPORA, help="the corpus folder (default corpora/)")
    mode = cp.add_mutually_exclusive_group()
    mode.add_argument("--clean", type=Path, metavar="RAW", help="print a raw document's cleaned sentences")
    mode.add_argument("--check", action="store_true", help="check every annotation file against the guideline")
    args = parser.parse_args(argv)
    return {"corpus": _corpus}[args.command](args)
