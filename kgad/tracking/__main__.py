"""``python -m kgad.tracking reap|replay``: end the runs of dead cells; write a spooled cell to its store.

- ``reap [--tracking-uri URI] [--experiment NAME ...] [--stale-after S] [--dry-run]``: end KILLED the
  RUNNING runs whose cell is dead (kgad.tracking.liveness); a line per stale run, then JSON ``{"reaped": N}``.
- ``replay DIR [--tracking-uri URI]``: a cell whose store stopped answering spooled what it could not
  write in ``DIR`` (kgad.tracking.store.StoreGone); write it to the run, once the store is back.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from kgad.tracking.liveness import STALE_AFTER_S, reap
from kgad.tracking.store import replay_spool
from kgad.tracking.uri import DEFAULT_URI, StoreError, check_tracking_uri


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m kgad.tracking", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    rp = sub.add_parser("reap", help="end KILLED the stale RUNNING runs (their process gone, or no heartbeat)")
    rp.add_argument("--tracking-uri", default=DEFAULT_URI)
    rp.add_argument("--experiment", action="append", help="only this experiment's runs (repeatable; default all)")
    rp.add_argument("--stale-after", type=float, default=STALE_AFTER_S,
                    help=f"seconds without a heartbeat after which a RUNNING run is stale (default {STALE_AFTER_S:g})")
    rp.add_argument("--dry-run", action="store_true", help="list the stale runs, change nothing")
    rl = sub.add_parser("replay", help="write a spool folder (a cell whose store stopped answering) to its run")
    rl.add_argument("spool", type=Path, help="the spool folder the cell named (kgad-spool/<run id>)")
    rl.add_argument("--tracking-uri", help="the store (default: the one the spool names)")
    args = parser.parse_args(argv)
    if args.command == "replay":
        if not (args.spool / "store.json").is_file():
            parser.exit(2, f"python -m kgad.tracking: error: {args.spool} is no spool folder (no store.json)\n")
        try:
            print(json.dumps(replay_spool(args.spool, args.tracking_uri)))
        except FileNotFoundError as err:
            parser.exit(2, f"python -m kgad.tracking: error: {err}\n")
        return 0
    if args.stale_after <= 0:
        parser.error(f"--stale-after={args.stale_after!r} is not allowed: it must be a positive number of seconds")
    try:
        check_tracking_uri(args.tracking_uri, key="--tracking-uri", create=False)
    except StoreError as err:
        parser.exit(2, f"python -m kgad.tracking: error: {err}\n")
    found = reap(args.tracking_uri, args.experiment, args.stale_after, dry_run=args.dry_run)
    for run, why in found:
        print(f"{'stale' if args.dry_run else 'ended KILLED'}: run {run.info.run_id} ({run.info.run_name}): {why}",
              file=sys.stderr)
    print(json.dumps({"reaped": 0 if args.dry_run else len(found), "stale": len(found)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
