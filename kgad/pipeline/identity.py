"""A cell's identity: the tags that say what it is, and the hashes that make two runs the same cell."""

from __future__ import annotations

import hashlib
import json
import subprocess
from pathlib import Path
from typing import TYPE_CHECKING

from kgad.kg.graph import graph_digest
from kgad.pipeline.config import MECHANISMS, Config, as_container
from kgad.tracking import store
from kgad.tracking.contract import RESULT_INDEPENDENT, RUN, result_independent

if TYPE_CHECKING:
    from mlflow.entities import Run

REPO_ROOT = Path(__file__).resolve().parents[2]


def mechanisms_of(cfg: Config) -> str:
    """The knowledge mechanisms that are on, comma-separated in :data:`MECHANISMS` order ("none")."""
    return ",".join(m for m in MECHANISMS if getattr(cfg.kg_prior, m)) or "none"


def run_name(cfg: Config) -> str:
    """The run's name, what sweeps vary first (so the UI's truncated names still tell cells
    apart): the knowledge arm, the task, the swept parameter with its bin or value, the seed, then
    the learner and budget."""
    where = (f"-bin{cfg.parameter.bin}" if cfg.parameter.bin is not None
             else f"={cfg.parameter.value:g}" if cfg.parameter.value is not None else "")
    return f"kg{cfg.kg_prior.name}-{cfg.task.name}-{cfg.parameter.name}{where}-s{cfg.seed}-{cfg.algo.name}-{cfg.budget.name}"


def tags_of(cfg: Config) -> dict[str, object]:
    """The tags that say which cell a run is (task, learner, parameter, knowledge, budget, env,
    seed); a bin or value that is not set is no tag (never the text "None")."""
    tags = {
        RUN.task: cfg.task.name,
        RUN.algo: cfg.algo.name,
        RUN.parameter: cfg.parameter.name,
        RUN.kg_prior: cfg.kg_prior.name,
        RUN.bin: cfg.parameter.bin,
        RUN.value: cfg.parameter.value,
        RUN.seed: cfg.seed,
        RUN.budget: cfg.budget.name,
        RUN.env: cfg.env.name,
        # the knowledge that reached the cell (write-back records it with its experience)
        RUN.mechanisms: mechanisms_of(cfg),
        **{RUN.mechanism(m): bool(getattr(cfg.kg_prior, m)) for m in MECHANISMS},
        RUN.experience: bool(cfg.kg_prior.fixed and cfg.kg_prior.experience),
    }
    return {k: v for k, v in tags.items() if v is not None}


def result_params(cfg: Config) -> dict[str, str]:
    """The config as the run's params: every value that makes its result, flattened
    (``algo.lr``), without :data:`RESULT_INDEPENDENT` (where it logs, quiet, resume, ...)."""
    from kgad.tracking.store import flatten

    return {k: v for k, v in flatten(as_container(cfg)).items() if not result_independent(k)}


def cell_identity(cfg: Config) -> dict[str, str]:
    """What makes a cell's result, as tags: ``git_commit`` (the code), ``graph_hash`` (the graph's
    state: recorded experience changes what a kg_prior=on cell resolves) and ``config_hash``, a
    hash of both and of the config without :data:`RESULT_INDEPENDENT` (design, task, learner,
    mechanisms, budget, seed, ...). Two runs with one config_hash are the same cell: a sweep that
    resumes skips a cell whose hash has a FINISHED run."""
    tree = as_container(cfg)
    for key in RESULT_INDEPENDENT:
        *parents, leaf = key.split(".")
        node = tree
        for part in parents:
            node = node.get(part, {})
        node.pop(leaf, None)
    identity = {RUN.git_commit: git_commit(REPO_ROOT), RUN.graph_hash: graph_digest(cfg.kg_prior.graph)}
    text = json.dumps({"config": tree, **identity}, sort_keys=True, default=str)
    return {**identity, RUN.config_hash: config_hash(text)}


def finished_twin(cfg: Config, identity: dict[str, str] | None = None) -> Run | None:
    """A FINISHED run of this cell (same config_hash; ``identity`` is :func:`cell_identity`'s,
    computed here if not given) in its experiment, or None."""
    identity = identity or cell_identity(cfg)
    return store.finished_run(cfg.tracking.uri, cfg.tracking.experiment, identity[RUN.config_hash])


def config_hash(resolved_yaml: str) -> str:
    """A short, stable hash of the resolved config text."""
    return hashlib.sha256(resolved_yaml.encode()).hexdigest()[:16]


def git_commit(repo: Path) -> str:
    """HEAD of the repository holding the code, with ``+dirty`` for uncommitted changes."""
    try:
        sha = subprocess.run(
            ["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True, text=True, check=True, timeout=10
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(repo), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True, text=True, check=True, timeout=10,
        ).stdout.strip()
        return sha + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"

