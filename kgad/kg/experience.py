"""Design experience: the optima of logged experiments, written back into the graph (paper 3.6).

An experiment's finished MLflow runs are grouped by (task, swept parameter, algorithm, kg_prior,
knowledge mechanisms, budget, frames trained). Within a group the runs are grouped again by the
swept value; the optimum is the value whose runs have the highest mean ``eval/avg_reward``.

Only sound evidence is written: a run counts only if it FINISHED and trained at least
``min_frames`` frames (its logged ``train/frames``; default :data:`MIN_FRAMES`, the paper's
budget), and a group becomes experience only if it compared at least ``min_values`` swept values
(default :data:`MIN_VALUES`). :func:`optima` returns the refused groups with the reason.

Each optimum becomes one ``kgad:DesignExperience`` node with its provenance: the MLflow run ids
at the optimum, the algorithm, kg_prior, the knowledge mechanisms, seeds, budget and its frames,
the graph's hash when the runs were made, experiment, the date, the reward's mean and spread
(standard deviation over those runs), and how many values and runs the sweep compared.

Writing is atomic and idempotent. The node's IRI is a digest of what it was derived from (the
experiment, the group and every run id of the group), so writing the same runs again finds the
node already there and adds nothing; new runs make a new node, and the old one stays as history.
The new triples are appended to ``experience.ttl`` in the graph's folder (or to the graph file
itself) through a temporary file that is parsed and SHACL-validated together with the rest of the
graph before it atomically replaces the target: a crash or an invalid result leaves the graph as
it was. Concurrent writers take turns (an exclusive lock on a lock file beside the target), and
the target keeps its permissions.

:func:`kgad.kg.recommend.recommend` prefers recorded experience (the most recent node per task and
parameter, among those of the asking algorithm with at least the asking budget's frames) and
says so in its sources.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import math
import os
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import rdflib
from rdflib import RDF, XSD, Literal, URIRef
from rdflib.namespace import DCTERMS, PROV

from kgad.design import PARAMETERS
from kgad.kg import store
from kgad.kg.entities import gripper_node, object_node
from kgad.kg.graph import KGAD, GraphError, load_graph, prepare, rows

#: The file experience is appended to when the graph is a folder.
EXPERIENCE_FILE = "experience.ttl"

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
        digest = hashlib.sha256(
            json.dumps([experiment, *map(str, key), [r.run_id for r in group]]).encode()
        ).hexdigest()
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


# --- writing the graph -------------------------------------------------------------------------


def _triples(graph: rdflib.Graph, exp: Experience, source: str) -> rdflib.Graph:
    obj = object_node(graph, exp.task)
    params = {str(row[1]): row[0] for row in rows(graph, _PARAMETER_NODES)}
    if exp.parameter not in params:
        raise GraphError(f"the graph has no kgad:DesignParameter named {exp.parameter!r}")
    node = exp.iri()
    g = rdflib.Graph()
    g.bind("kgad", KGAD)
    g.bind("dcterms", DCTERMS)
    g.add((node, RDF.type, KGAD.DesignExperience))
    g.add((node, rdflib.RDFS.label, Literal(f"optimal {exp.parameter} for {exp.task} ({exp.algorithm}, kg_prior={'on' if exp.kg_prior else 'off'})")))
    g.add((node, KGAD.experienceOf, gripper_node(graph)))
    g.add((node, KGAD.forTask, obj))
    g.add((node, KGAD.forParameter, params[exp.parameter]))
    g.add((node, KGAD.optimalValue, Literal(exp.optimal_value, datatype=XSD.double)))
    g.add((node, KGAD.rewardMean, Literal(exp.reward_mean, datatype=XSD.double)))
    g.add((node, KGAD.rewardStd, Literal(exp.reward_std, datatype=XSD.double)))
    g.add((node, KGAD.runCount, Literal(len(exp.runs), datatype=XSD.integer)))
    g.add((node, KGAD.valuesCompared, Literal(exp.values_compared, datatype=XSD.integer)))
    g.add((node, KGAD.runsCompared, Literal(exp.runs_compared, datatype=XSD.integer)))
    for run_id in exp.runs:
        g.add((node, KGAD.mlflowRun, Literal(run_id)))
    for seed in exp.seeds:
        g.add((node, KGAD.seed, Literal(seed, datatype=XSD.integer)))
    g.add((node, KGAD.algorithm, Literal(exp.algorithm)))
    g.add((node, KGAD.kgPrior, Literal(exp.kg_prior, datatype=XSD.boolean)))
    g.add((node, KGAD.budget, Literal(exp.budget)))
    g.add((node, KGAD.budgetFrames, Literal(exp.frames, datatype=XSD.integer)))
    g.add((node, KGAD.mechanisms, Literal(exp.mechanisms)))
    for digest in exp.graph_hashes:
        g.add((node, KGAD.graphHash, Literal(digest)))
    g.add((node, KGAD.experiment, Literal(exp.experiment)))
    g.add((node, KGAD.recordedAt, Literal(exp.recorded_at.replace(microsecond=0), datatype=XSD.dateTime)))
    g.add((node, DCTERMS.source, Literal(source)))
    # PROV-O: generated by the sweep's activity, which used the runs; derived from the optimum's runs
    g.add((node, RDF.type, PROV.Entity))
    activity = KGAD[f"Sweep_{exp.task}_{exp.parameter}_{exp.digest[:12]}"]
    g.add((activity, RDF.type, KGAD.ExperimentSweep))
    g.add((activity, RDF.type, PROV.Activity))
    g.add((activity, rdflib.RDFS.label, Literal(f"sweep of {exp.parameter} for {exp.task} in MLflow experiment "
                                                f"{exp.experiment!r}")))
    g.add((node, PROV.wasGeneratedBy, activity))
    for run_id in exp.runs:
        run = URIRef(f"urn:kgad:mlflow-run:{run_id}")
        g.add((run, RDF.type, KGAD.MlflowRun))
        g.add((run, RDF.type, PROV.Entity))
        g.add((run, KGAD.runId, Literal(run_id)))
        g.add((activity, PROV.used, run))
        g.add((node, PROV.wasDerivedFrom, run))
    return g


_PARAMETER_NODES = prepare("SELECT ?param ?name WHERE { ?param a kgad:DesignParameter ; kgad:parameterName ?name . }")


@dataclass(frozen=True)
class WriteResult:
    file: Path
    added: list[Experience]
    unchanged: list[Experience]

    def as_dict(self) -> dict[str, Any]:
        return {
            "file": str(self.file),
            "added": [e.as_dict() for e in self.added],
            "unchanged": [e.as_dict() for e in self.unchanged],
        }


def target_file(path: str | os.PathLike[str] | None) -> Path:
    """Where experience is written: ``experience.ttl`` in the graph's folder, or the graph file."""
    return store.target_file(path, EXPERIENCE_FILE)


def write_experience(
    experiences: Sequence[Experience], graph_path: str | os.PathLike[str] | None = None, source: str = ""
) -> WriteResult:
    """Add the experiences not yet in the graph at ``graph_path``; atomic, idempotent, one writer
    at a time (:mod:`kgad.kg.store`)."""
    target = target_file(graph_path)
    with store.locked(target):
        graph = load_graph(graph_path)  # read under the lock: another writer's nodes are seen
        added, unchanged = [], []
        new = rdflib.Graph()
        new.bind("kgad", KGAD)
        new.bind("dcterms", DCTERMS)
        new.bind("prov", PROV)
        for exp in experiences:
            if (exp.iri(), RDF.type, KGAD.DesignExperience) in graph:
                unchanged.append(exp)
                continue
            new += _triples(graph, exp, source or f"MLflow experiment {exp.experiment!r}")
            added.append(exp)
        if added:
            store.append_atomically(target, new, graph_path,
                                    "# Design experience written back from experiments (python -m kgad.reports.writeback).\n")
        return WriteResult(target, added, unchanged)


# --- reading experience back -------------------------------------------------------------------

_EXPERIENCE = prepare(
    """SELECT ?exp ?name ?value ?reward ?when ?algorithm ?frames WHERE {
        ?exp a kgad:DesignExperience ; kgad:forTask ?obj ; kgad:forParameter ?param ;
             kgad:optimalValue ?value ; kgad:rewardMean ?reward ; kgad:recordedAt ?when ;
             kgad:algorithm ?algorithm ; kgad:budgetFrames ?frames .
        ?param kgad:parameterName ?name .
    }"""
)


def recorded(
    graph: rdflib.Graph, task: str, *, algorithm: str | None = None, min_frames: int = 0
) -> dict[str, tuple[URIRef, float, float]]:
    """Per parameter, the most recent experience for ``task``: (node, optimal value, reward mean),
    among the nodes of ``algorithm`` (None: any) whose runs trained at least ``min_frames``.
    The sweep's kg_prior and mechanisms do not filter: an optimum is the physics' answer under the
    one evaluation yardstick, whichever arm found it. Nodes without ``kgad:budgetFrames`` (none
    is shipped) fail the graph's shapes.

    Ties in date go to the higher reward.
    """
    obj = object_node(graph, task)
    best: dict[str, tuple[Any, ...]] = {}
    for exp, name, value, reward, when, algo, frames in rows(graph, _EXPERIENCE, {"obj": obj}):
        if (algorithm is not None and str(algo) != algorithm) or int(frames) < min_frames:
            continue
        key = (when.toPython(), float(reward))
        if str(name) not in best or key > best[str(name)][0]:
            best[str(name)] = (key, exp, float(value), float(reward))
    return {name: (exp, value, reward) for name, (_, exp, value, reward) in best.items()}
