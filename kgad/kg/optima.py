"""The optima of logged sweeps: which swept value did best, from sound evidence only (paper 3.6).

An experiment's finished runs (:class:`RunRecord`, read from MLflow by
:mod:`kgad.reports.writeback`) are grouped by (task, swept parameter, algorithm, kg_prior,
knowledge mechanisms, budget, frames trained). Within a group the runs are grouped again by the
swept value; the optimum is the value whose runs have the highest mean evaluation reward.

Only sound evidence counts: a run only if it FINISHED and trained at least ``min_frames`` frames
(default :data:`MIN_FRAMES`, the paper's budget), and a group becomes experience only if it
compared at least ``min_values`` swept values (default :data:`MIN_VALUES`). :func:`optima`
returns the refused groups with the reason.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import math
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from rdflib import URIRef

from kgad.design import PARAMETERS
from kgad.kg.graph import KGAD

#: Default least frames a run must have trained to count as evidence: the paper's budget
#: (40,000 steps, 40,960 in batches of 1,024).
MIN_FRAMES = 40_960
#: Default least distinct swept values a sweep must compare before its optimum is experience.
MIN_VALUES = 3


@dataclass(frozen=True)
class RunRecord:
    """What write-back needs of one finished MLflow run."""

    run_id: str
    task: str  #: the object's name in the graph (param ``task.object``, else tag ``task``)
    parameter: str
    algorithm: str
    kg_prior: bool
    budget: str
    seed: int
    value: float  #: the swept parameter's value
    reward: float  #: ``eval/avg_reward``
    frames: int = 0  #: frames trained (metric ``train/frames``)
    mechanisms: str = "none"  #: the knowledge mechanisms that were on (tag ``mechanisms``)
    graph_hash: str = ""  #: the graph's hash when the run was made (tag ``graph_hash``)


@dataclass(frozen=True)
class Experience:
    """One optimum of one sweep: a ``kgad:DesignExperience`` node."""

    task: str
    parameter: str
    optimal_value: float
    reward_mean: float
    reward_std: float
    runs: tuple[str, ...]  #: run ids at the optimum
    seeds: tuple[int, ...]
    algorithm: str
    kg_prior: bool
    budget: str
    experiment: str
    values_compared: int  #: distinct swept values in the sweep
    runs_compared: int  #: runs in the sweep
    digest: str  #: of the experiment, the group and all of its run ids
    frames: int = 0  #: frames every run of the sweep trained
    mechanisms: str = "none"  #: the knowledge mechanisms that were on
    graph_hashes: tuple[str, ...] = ()  #: the graph's hashes when the runs were made
    recorded_at: dt.datetime = field(compare=False, default_factory=lambda: dt.datetime.now(dt.UTC))

    def iri(self) -> URIRef:
        return KGAD[f"Experience_{self.task}_{self.parameter}_{self.digest[:12]}"]

    def as_dict(self) -> dict[str, Any]:
        return {
            "node": f"kgad:{self.iri().rsplit('#', 1)[-1]}",
            "task": self.task,
            "parameter": self.parameter,
            "optimal_value": self.optimal_value,
            "reward_mean": self.reward_mean,
            "reward_std": self.reward_std,
            "runs": list(self.runs),
            "seeds": list(self.seeds),
            "algorithm": self.algorithm,
            "kg_prior": self.kg_prior,
            "budget": self.budget,
            "experiment": self.experiment,
            "values_compared": self.values_compared,
            "runs_compared": self.runs_compared,
            "frames": self.frames,
            "mechanisms": self.mechanisms,
            "graph_hashes": list(self.graph_hashes),
        }


@dataclass(frozen=True)
class Refused:
    """A sweep that did not become experience, and why."""

    task: str
    parameter: str
    algorithm: str
    reason: str

    def as_dict(self) -> dict[str, str]:
        return {"task": self.task, "parameter": self.parameter, "algorithm": self.algorithm, "reason": self.reason}


def optima(
    records: Iterable[RunRecord], experiment: str, *, min_frames: int = MIN_FRAMES, min_values: int = MIN_VALUES
) -> tuple[list[Experience], list[Refused]]:
    """The optimum of every sound (task, parameter, algorithm, kg_prior, mechanisms, budget,
    frames) group of ``records``, and the groups refused with their reason."""
    groups: dict[tuple[str, str, str, bool, str, str, int], list[RunRecord]] = defaultdict(list)
    short: dict[tuple[str, str, str], list[RunRecord]] = defaultdict(list)
    for rec in records:
        if rec.parameter not in PARAMETERS:
            raise ValueError(f"run {rec.run_id}: parameter {rec.parameter!r} is not one of {', '.join(PARAMETERS)}")
        if not (math.isfinite(rec.value) and math.isfinite(rec.reward)):
            continue  # a run without a finite value or reward tells nothing about the optimum
        if rec.frames < min_frames:
            short[(rec.task, rec.parameter, rec.algorithm)].append(rec)
            continue
        groups[(rec.task, rec.parameter, rec.algorithm, rec.kg_prior, rec.mechanisms, rec.budget, rec.frames)].append(rec)
    out, refused = [], []
    for (task, parameter, algorithm), recs in sorted(short.items()):
        refused.append(Refused(task, parameter, algorithm, (
            f"{len(recs)} run(s) trained {min(r.frames for r in recs)}..{max(r.frames for r in recs)} frames, "
            f"fewer than the {min_frames} required (--min-frames)")))
    for key in sorted(groups):
        group = sorted(groups[key], key=lambda r: r.run_id)
        task, parameter, algorithm, kg_prior, mechanisms, budget, frames = key
        by_value: dict[float, list[RunRecord]] = defaultdict(list)
        for rec in group:
            by_value[round(rec.value, 12)].append(rec)
        if len(by_value) < min_values:
            refused.append(Refused(task, parameter, algorithm, (
                f"the sweep compared {len(by_value)} value(s) of {parameter}, fewer than the {min_values} required "
                f"(--min-values)")))
            continue
        best_value = max(by_value, key=lambda v: (_mean([r.reward for r in by_value[v]]), -v))
        best = by_value[best_value]
        rewards = [r.reward for r in best]
        # what the node derives from: the group and its (original) runs, not the experiment's name, so
        # the same runs imported under another name find their node already there
        digest = hashlib.sha256(json.dumps([*map(str, key), [r.run_id for r in group]]).encode()).hexdigest()
        out.append(
            Experience(
                task=task,
                parameter=parameter,
                optimal_value=float(best_value),
                reward_mean=_mean(rewards),
                reward_std=_std(rewards),
                runs=tuple(r.run_id for r in best),
                seeds=tuple(sorted({r.seed for r in best})),
                algorithm=algorithm,
                kg_prior=kg_prior,
                budget=budget,
                experiment=experiment,
                values_compared=len(by_value),
                runs_compared=len(group),
                digest=digest,
                frames=frames,
                mechanisms=mechanisms,
                graph_hashes=tuple(sorted({r.graph_hash for r in group if r.graph_hash})),
            )
        )
    return out, refused


def _mean(xs: Sequence[float]) -> float:
    return sum(xs) / len(xs)


def _std(xs: Sequence[float]) -> float:
    m = _mean(xs)
    return math.sqrt(sum((x - m) ** 2 for x in xs) / len(xs))
