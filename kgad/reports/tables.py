"""Tables built from the logged runs: ``python -m kgad.reports.tables [--experiment E] [--readme README.md]``.

Every number comes from the MLflow store: the FINISHED runs of an experiment, grouped by the cell's
tags (task, algo, kg_prior, knowledge mechanisms, budget, swept parameter and value) and by every
logged parameter that differs between cells sharing those tags (a hyperparameter search's
``algo.lr``, say; never the seed), one row per group with the mean and the sample standard
deviation over its seeds. Runs that did not finish (FAILED, KILLED, still RUNNING) are counted
beside, never averaged in; so are later FINISHED runs of a cell already counted (the same
``config_hash``: a cell run twice is one replicate, shown as ``duplicate``). ``--readme`` rewrites the README between the experiment's markers
(:func:`markers`). The last stdout line is JSON.

``--also E`` adds experiment E's runs at the main experiment's tasks and budgets (PPO's
``skill_arms`` cells beside ``skill_learners``' off-policy ones).

``--best`` instead prints one line, the Hydra overrides of the best row's varied parameters
(ranked by :data:`RANKING`), so a search's winner is carried into the next experiment as measured,
not typed: ``python -m kgad.run experiment=ppo_baseline $(python -m kgad.reports.tables --experiment
ppo_search --best)``. The ranking goes to stderr.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from kgad.reports.readme import markers, write_between
from kgad.tracking.contract import LATER_PARAMS, RUN, result_independent
from kgad.tracking.uri import DEFAULT_URI

#: The tags that make a row: cells that differ only in their seed are replicates.
GROUP_TAGS: tuple[str, ...] = (RUN.task, RUN.algo, RUN.kg_prior, RUN.mechanisms, RUN.budget, RUN.parameter, RUN.value)
#: The learner's grasp reward minus the base controller's alone, per run (both are scored on the
#: same attempts, so the difference is paired): what the trained policy adds to what it inherits.
ADDED = "derived/added_grasp_reward"
#: Derived per-run metrics: name -> (minuend, subtrahend), both logged metrics of the run.
DERIVED: dict[str, tuple[str, str]] = {ADDED: (RUN.grasp_reward, RUN.base(RUN.grasp_reward))}
#: Decimals of a metric's cells (default 1); more for the grasp rewards, whose learner-minus-base
#: differences are small.
DECIMALS: dict[str, int] = {RUN.grasp_reward: 2, RUN.base(RUN.grasp_reward): 2, ADDED: 3}
#: The metrics of a row (mean and standard deviation over its seeds), with their column titles.
COLUMNS: dict[str, str] = {
    RUN.success_rate: "success",
    RUN.lift_rate: "lift",
    RUN.objective: "eval reward",
    RUN.grasp_reward: "grasp reward",
    # the base controller alone on the same attempts (action_prior cells): what the learner adds
    RUN.base(RUN.success_rate): "base success",
    RUN.base(RUN.grasp_reward): "base grasp reward",
    ADDED: "learner − base",
    RUN.time_cell: "cell s",
    RUN.time_train: "train s",
    RUN.time_learn: "learn s",
    RUN.time_eval: "eval s",
}


@dataclass
class Row:
    """One group of replicate cells."""

    group: dict[str, str]  #: the group's tags (GROUP_TAGS), then the parameters that split it (split_params)
    seeds: list[str]
    mean: dict[str, float]
    std: dict[str, float]
    unfinished: dict[str, int] = field(default_factory=dict)  #: status -> runs of the group that did not finish


#: How :func:`best` ranks rows: the task's success rate, then the lift rate (what a learner that
#: never places still achieves), then the evaluation reward (the one yardstick, the sweepers' objective).
RANKING: tuple[str, ...] = (RUN.success_rate, RUN.lift_rate, RUN.objective)


def ranked(table: list[Row]) -> list[Row]:
    """The rows best first, their means compared by :data:`RANKING` in order (a row lacking a
    metric ranks last on it)."""
    return sorted(table, key=lambda r: tuple(r.mean.get(m, float("-inf")) for m in RANKING), reverse=True)


def best(table: list[Row]) -> Row:
    """The first row of :func:`ranked`."""
    if not table:
        raise SystemExit("kgad.reports.tables: the experiment has no runs to choose the best setting from")
    return ranked(table)[0]


def overrides(row: Row) -> str:
    """The Hydra overrides that set the parameters varied beyond the tags to the row's values
    (``algo.lr=0.0003 algo.obs_norm=true``); booleans lower-cased as Hydra writes them."""
    varied = [k for k in row.group if k not in GROUP_TAGS]
    if not varied:
        raise SystemExit("kgad.reports.tables: the experiment's cells differ in no logged parameter beyond their tags "
                         "(no search to take a best setting from)")
    fmt = {"True": "true", "False": "false"}
    return " ".join(f"{k}={fmt.get(row.group[k], row.group[k])}" for k in varied)


def cell_runs(uri: str, experiment: str, tool: str = "kgad.reports.tables",
              parent: str | None = None) -> tuple[Any, list]:
    """The MLflow client of ``uri`` and the experiment's cell runs (a sweep's parent run is no
    cell), only the children of the sweep run ``parent`` if given; SystemExit, naming ``tool``,
    for a SQLite file that does not exist (none is created) or an experiment the store lacks."""
    from mlflow.tracking import MlflowClient

    if uri.startswith("sqlite:///") and not Path(uri.removeprefix("sqlite:///")).is_file():
        raise SystemExit(f"{tool}: --tracking-uri {uri} names no SQLite file (nothing to read; "
                         f"the cells write to tracking.uri, default {DEFAULT_URI})")
    from kgad.tracking.uri import StoreError, check_tracking_uri

    try:  # a reader writes nothing: an empty or foreign file is refused, not migrated into a store
        check_tracking_uri(uri, key="--tracking-uri", create=False)
    except StoreError as err:
        raise SystemExit(f"{tool}: {err}") from None
    client = MlflowClient(tracking_uri=uri)
    found = client.get_experiment_by_name(experiment)
    if found is None:
        raise SystemExit(f"{tool}: no experiment {experiment!r} in {uri}")
    only = f"tags.`{RUN.parent}` = '{parent}'" if parent is not None else ""  # asked of the store, not scanned
    return client, [r for r in client.search_runs([found.experiment_id], filter_string=only, max_results=50_000)
                    if RUN.sweep not in r.data.tags]


#: The tags a run of an ``also`` experiment must share with a run of the main one to join its table.
BESIDE_TAGS: tuple[str, ...] = (RUN.task, RUN.budget)


def study_runs(uri: str, experiment: str, tool: str = "kgad.reports.tables", parent: str | None = None,
               also: tuple[str, ...] = ()) -> tuple[Any, list]:
    """:func:`cell_runs` of ``experiment``, and with ``also`` those experiments' cell runs at its
    tasks and budgets (:data:`BESIDE_TAGS`): cells run for another study stand beside this one's
    instead of being run again (a cell in both counts once: the same ``config_hash``)."""
    client, found = cell_runs(uri, experiment, tool, parent=parent)
    wanted = {tuple(r.data.tags.get(t, "") for t in BESIDE_TAGS) for r in found}
    for other in also:
        found += [r for r in cell_runs(uri, other, tool)[1] if tuple(r.data.tags.get(t, "") for t in BESIDE_TAGS) in wanted]
    return client, found


def rows(uri: str, experiment: str, parent: str | None = None, also: tuple[str, ...] = ()) -> list[Row]:
    """The experiment's rows (of the sweep run ``parent``'s cells only, if given; with the runs of
    the ``also`` experiments beside, :func:`study_runs`), sorted by their group tags."""
    _, found_runs = study_runs(uri, experiment, parent=parent, also=also)
    split = split_params(found_runs)
    names = (*GROUP_TAGS, *split)
    groups: dict[tuple[str, ...], list] = {}
    for run in found_runs:
        key = (*(run.data.tags.get(t, "") for t in GROUP_TAGS), *(param(run, p) for p in split))
        groups.setdefault(key, []).append(run)
    out = []
    for key in sorted(groups):
        runs = groups[key]
        done, twins = first_of_each_cell([r for r in runs if r.info.status == "FINISHED"])
        unfinished: dict[str, int] = {"duplicate": len(twins)} if twins else {}
        for r in runs:
            if r.info.status != "FINISHED":
                unfinished[r.info.status] = unfinished.get(r.info.status, 0) + 1
        values = {m: [v for r in done if (v := _metric(r.data.metrics, m)) is not None] for m in COLUMNS}
        out.append(Row(
            group=dict(zip(names, key, strict=True)),
            seeds=sorted((r.data.tags.get(RUN.seed, "?") for r in done), key=lambda x: (len(x), x)),
            mean={m: float(np.mean(v)) for m, v in values.items() if v},
            std={m: float(np.std(v, ddof=1)) if len(v) > 1 else 0.0 for m, v in values.items() if v},
            unfinished=unfinished,
        ))
    return out


def first_of_each_cell(finished: list) -> tuple[list, list]:
    """The FINISHED runs split into the first of each cell (``config_hash``: the same design,
    learner, budget, seed, graph and code) and the later duplicates: a cell run twice is one
    replicate, not two seeds."""
    first: dict[str, Any] = {}
    twins = []
    for run in sorted(finished, key=lambda r: (r.info.end_time or 0, r.info.run_id)):
        cell = run.data.tags.get(RUN.config_hash) or run.info.run_id
        if cell in first:
            twins.append(run)
        else:
            first[cell] = run
    return list(first.values()), twins


def _metric(metrics: dict[str, float], name: str) -> float | None:
    """A run's value of a column: a logged metric, or a derived one (:data:`DERIVED`) when the run
    logged both of its terms; None when it has neither."""
    if name in DERIVED:
        a, b = DERIVED[name]
        return metrics[a] - metrics[b] if a in metrics and b in metrics else None
    return metrics.get(name)


def _replicate(name: str) -> bool:
    """A parameter that never splits a group: the seed makes replicates, and what does not change a
    cell's result (kgad.tracking.contract.RESULT_INDEPENDENT, a key or any key below it)."""
    return name == "seed" or result_independent(name)


def param(run: Any, name: str) -> str:
    """A run's logged parameter; one it lacks, from an older schema: its :data:`LATER_PARAMS`
    value, else ""."""
    return run.data.params.get(name, LATER_PARAMS.get(name, ""))


def split_params(runs: list) -> list[str]:
    """The logged parameters (sorted) that take more than one value among runs sharing their
    GROUP_TAGS (a run's value by :func:`param`): what a sweep varied beyond the tags. A parameter
    that follows the tags (the resolved design follows the task) adds no column; the seed never
    splits."""
    by_tags: dict[tuple[str, ...], list] = {}
    for run in runs:
        by_tags.setdefault(tuple(run.data.tags.get(t, "") for t in GROUP_TAGS), []).append(run)
    split: set[str] = set()
    for group in by_tags.values():
        for name in set().union(*(r.data.params for r in group)):
            if not _replicate(name) and len({param(r, name) for r in group}) > 1:
                split.add(name)
    return sorted(split)


def setting_text(key: str, value: str) -> str:
    """A setting as a label: its last name and value (``normalize_advantage=False``)."""
    return f"{key.rsplit('.', 1)[-1]}={tag_text(value)}"


def tag_text(text: str) -> str:
    """A tag as a cell: a number to 4 significant digits, "-" for a tag the runs lack."""
    try:
        return f"{float(text):.4g}"
    except ValueError:
        return text or "-"


def markdown(table: list[Row]) -> str:
    """The rows as a Markdown table: mean ± sample standard deviation over the seeds."""
    keys = list(table[0].group) if table else list(GROUP_TAGS)
    head = [*keys, "seeds", *COLUMNS.values(), "not finished"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in table:
        cells = [tag_text(r.group[t]) for t in keys] + [",".join(r.seeds) or "-"]
        for m in COLUMNS:
            if m not in r.mean:
                cells.append("-")
            elif m.endswith("_rate"):
                cells.append(f"{r.mean[m]:.1%} ± {r.std[m]:.1%}")
            else:
                d = DECIMALS.get(m, 1)
                cells.append(f"{r.mean[m]:.{d}f} ± {r.std[m]:.{d}f}")
        cells.append(", ".join(f"{n} {s}" for s, n in sorted(r.unfinished.items())) or "-")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m kgad.reports.tables", description=__doc__.split("\n\n")[0])
    parser.add_argument("--tracking-uri", default=DEFAULT_URI)
    parser.add_argument("--experiment", default="learners_cube")
    parser.add_argument("--readme", type=Path)
    parser.add_argument("--figure", type=Path, help="also draw the arms' final success and reward as bars (PNG); "
                        "with --readme the table's section shows it")
    parser.add_argument("--missing-ok", action="store_true",
                        help="an experiment the store lacks leaves its table as it is (exit 0) instead of failing")
    parser.add_argument("--also", action="append", default=[], metavar="EXPERIMENT",
                        help="add that experiment's runs at this one's tasks and budgets (repeatable): PPO's "
                             "skill_arms cells beside skill_learners'")
    parser.add_argument("--best", action="store_true",
                        help="print only the Hydra overrides of the best row's varied parameters (ranked by "
                             "success, lift, then evaluation reward); the ranking goes to stderr")
    args = parser.parse_args(argv)
    if args.best:
        table = rows(args.tracking_uri, args.experiment)
        winner = best(table)
        print(markdown(ranked(table)), file=sys.stderr)
        print(f"kgad.reports.tables: best of {len(table)} rows of {args.experiment!r} by {', '.join(RANKING)}: "
              f"{overrides(winner)} (seeds {','.join(winner.seeds)})", file=sys.stderr)
        print(overrides(winner))
        return 0
    try:
        table = rows(args.tracking_uri, args.experiment, also=tuple(args.also))
    except SystemExit as err:
        if not args.missing_ok:
            raise
        print(f"{err} (its table is left as it is)", file=sys.stderr)
        print(json.dumps({"experiment": args.experiment, "missing": True}))
        return 0
    text = markdown(table)
    if args.figure:
        from kgad.reports.figures import ablation_bars

        ablation_bars(table, args.figure, args.experiment)
        if args.readme:
            link = os.path.relpath(args.figure, args.readme.parent)
            text += f"\n\n![{args.experiment}: final success and grasp reward per arm, 95% CI over seeds]({link})"
    if args.readme:
        write_between(args.readme, *markers(args.experiment), text, "kgad.reports.tables")
    print(text)
    print(json.dumps([asdict(r) for r in table], allow_nan=False))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
