"""Optimal designs back into the graph: ``python -m kgad.reports.writeback --from-mlflow EXPERIMENT``.

Reads the experiment's FINISHED runs from MLflow (the run contract's tags and metrics) and writes
the optima of its sound sweeps as design experience (:mod:`kgad.kg.experience`): only runs that
trained >= ``--min-frames`` frames count, and a sweep needs >= ``--min-values`` values of them
(defaults 40960 and 3); what is left out is listed with why. The last stdout line is JSON.

Exit status: 0 done, 1 the graph is malformed or nothing sound to write, 2 a bad command line.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any

from kgad.kg import experience, optima
from kgad.kg.cli import UsageError, run_command
from kgad.kg.optima import RunRecord
from kgad.tracking.contract import RUN
from kgad.tracking.uri import DEFAULT_URI, StoreError, check_tracking_uri

PROG = "python -m kgad.reports.writeback"


def runs_from_mlflow(tracking_uri: str, experiment: str) -> list[RunRecord]:
    """The FINISHED runs of ``experiment`` that hold an ``eval/avg_reward``, as :class:`RunRecord`."""
    from mlflow.tracking import MlflowClient  # heavy; only the write-back needs it

    client = MlflowClient(tracking_uri=tracking_uri)
    exp = client.get_experiment_by_name(experiment)
    if exp is None:
        names = sorted(e.name for e in client.search_experiments())
        raise ValueError(f"no MLflow experiment {experiment!r} at {tracking_uri}; found: {', '.join(names) or 'none'}")
    out: list[RunRecord] = []
    token = None
    while True:
        page = client.search_runs(
            [exp.experiment_id], filter_string="attributes.status = 'FINISHED'", max_results=1000, page_token=token
        )
        for run in page:
            rec = _record(run)
            if rec is not None:
                out.append(rec)
        token = page.token
        if not token:
            return out


def _record(run: Any) -> RunRecord | None:
    tags, params, metrics = run.data.tags, run.data.params, run.data.metrics
    needed = (RUN.parameter, RUN.algo, RUN.kg_prior, RUN.seed, RUN.value)
    if RUN.objective not in metrics or any(k not in tags for k in needed):
        return None
    try:
        value = float(tags[RUN.value])
    except ValueError:
        return None
    return RunRecord(
        run_id=tags.get(RUN.archived_id, run.info.run_id),  # an imported copy is named by its original run
        task=params.get("task.object") or tags.get(RUN.task, ""),
        parameter=tags[RUN.parameter],
        algorithm=tags[RUN.algo],
        kg_prior=tags[RUN.kg_prior] in ("on", "True", "true", "1"),
        budget=tags.get(RUN.budget) or params.get("budget.name", "unknown"),
        seed=int(tags[RUN.seed]),
        value=value,
        reward=float(metrics[RUN.objective]),
        frames=int(metrics.get(RUN.frames, 0)),
        mechanisms=tags.get(RUN.mechanisms, "none"),
        graph_hash=tags.get(RUN.graph_hash, ""),
    )


def write_back(args: argparse.Namespace) -> dict[str, Any]:
    """Write the optima of the experiment's sound sweeps into the graph; the report as a dict."""
    args.min_frames = optima.MIN_FRAMES if args.min_frames is None else args.min_frames
    args.min_values = optima.MIN_VALUES if args.min_values is None else args.min_values
    if args.min_frames < 1 or args.min_values < 2:
        raise UsageError(f"--min-frames {args.min_frames} / --min-values {args.min_values}: allowed are >= 1 / >= 2")
    try:
        check_tracking_uri(args.tracking_uri, key="--tracking-uri", create=False)
    except StoreError as err:
        raise UsageError(str(err)) from None
    records = runs_from_mlflow(args.tracking_uri, args.from_mlflow)
    found, refused = optima.optima(records, args.from_mlflow, min_frames=args.min_frames,
                                   min_values=args.min_values)
    for r in refused:
        print(f"refused {r.task} {r.parameter} ({r.algorithm}): {r.reason}", file=sys.stderr)
    if not found:
        why = "; ".join(f"{r.task} {r.parameter} ({r.algorithm}): {r.reason}" for r in refused)
        raise LookupError(
            f"MLflow experiment {args.from_mlflow!r} at {args.tracking_uri} holds no sound sweep to write back: "
            + (why or f"no FINISHED run with {RUN.objective} and the cell tags "
               "(task, parameter, algo, kg_prior, seed, value)")
        )
    result = experience.write_experience(
        found, args.graph, source=f"MLflow experiment {args.from_mlflow!r} at {args.tracking_uri}"
    )
    for exp in result.added:
        print(f"added {exp.iri()}: {exp.parameter}={exp.optimal_value:.6g} for {exp.task}", file=sys.stderr)
    return {"runs_read": len(records), "refused": [r.as_dict() for r in refused], **result.as_dict()}


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--from-mlflow", required=True, metavar="EXPERIMENT")
    p.add_argument("--tracking-uri", default=DEFAULT_URI)
    p.add_argument("--graph", default=None, help="a Turtle file or a folder of *.ttl (default: the shipped graph)")
    p.add_argument("--min-frames", type=int, default=None,
                   help="least frames a run must have trained to count (default: the paper budget's 40960)")
    p.add_argument("--min-values", type=int, default=None,
                   help="least distinct swept values a sweep must compare (default 3)")
    p.set_defaults(func=write_back)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    return run_command(parser(), argv, lambda args: PROG)[0]


if __name__ == "__main__":
    sys.exit(main())
