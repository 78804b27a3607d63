"""The run contract: every tag, metric and artifact name by which a cell's MLflow run is written and read."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RunContract:
    """The names by which a cell's MLflow run is written and read: its tags, metrics and
    artifacts. The cell (:mod:`kgad.pipeline.cell`) and the learners' curves (:mod:`kgad.algos`) write them; the resume check, the sweep's parent
    run (:mod:`kgad.pipeline.sweep`), the write-back (:mod:`kgad.kg.experience`) and the tables
    (:mod:`kgad.reports.tables`) read them. Each name is spelled here only (use :data:`RUN`)."""

    # tags: what the cell is
    task: str = "task"
    algo: str = "algo"
    parameter: str = "parameter"
    kg_prior: str = "kg_prior"
    mechanisms: str = "mechanisms"
    budget: str = "budget"
    env: str = "env"  #: what one step of the learner is: control (a 20 Hz command) or skill (a grasp attempt)
    seed: str = "seed"
    bin: str = "bin"
    value: str = "value"  #: the swept parameter's value in the cell (SI units)
    experience: str = "experience"  #: whether recorded design experience could reach the cell
    train_reward: str = "train_reward"  #: the training reward's source: config or graph
    eval_reward: str = "eval_reward"  #: the evaluation reward's source (always config: the one yardstick)
    # tags: what makes its result (kgad.pipeline.identity.cell_identity); resume matches config_hash
    config_hash: str = "config_hash"
    git_commit: str = "git_commit"
    graph_hash: str = "graph_hash"
    # tags: how it ended, and where it belongs
    error: str = "error"
    error_type: str = "error_type"
    parent: str = "mlflow.parentRunId"  #: MLflow's own: the UI nests a sweep's cells under it
    sweep: str = "kgad.sweep"  #: marks a sweep's parent run (no cell: tables and write-back skip it)
    sweep_cells: str = "cells"  #: a sweep's parent run: how many cells the sweep has
    sweep_dir: str = "sweep_dir"  #: a sweep's parent run: the sweep's folder
    sweep_overrides: str = "overrides"  #: a sweep's parent run: its command line's overrides
    archived_id: str = "kgad.archived_id"  #: an imported run: its id in the store it was archived from
    policy_model: str = "kgad.policy_model"  #: the id of the run's policy as an MLflow logged model
    # tags: liveness (kgad.tracking.liveness)
    host: str = "kgad.host"  #: the host the cell runs on
    pid: str = "kgad.pid"  #: the cell's process id there
    heartbeat: str = "kgad.heartbeat"  #: epoch seconds of the cell's last heartbeat (renewed while it runs)
    reaped: str = "kgad.reaped"  #: why the reaper ended the run KILLED (its cell was dead)
    claim: str = "kgad.claim"  #: ms since the epoch when the run claimed its cell (the earlier claim runs it)
    # metrics
    objective: str = "eval/avg_reward"  #: the evaluation reward per episode, its grasps summed (the sweepers' objective)
    success_rate: str = "eval/success_rate"
    lift_rate: str = "eval/lift_rate"
    grasp_reward: str = "eval/grasp_reward"  #: the evaluation reward per grasp
    damage_rate: str = "eval/damage_rate"
    train_prefix: str = "train"  #: the learners' curves, ``train/<name>`` (loss statistics among them)
    frames: str = "train/frames"  #: the frames the learner really trained on
    step_reward: str = "train/step_reward"  #: mean training reward per step of a batch
    episode_return: str = "train/episode_return"  #: mean return of the training episodes ended in a batch
    train_success_rate: str = "train/success_rate"  #: success rate of those training episodes
    gradient_steps: str = "train/gradient_steps"
    #: wall time of the whole cell, from opening its run to its last log: the run's MLflow duration [s]
    time_cell: str = "time/cell_s"
    time_startup: str = "time/startup_s"  #: the process's imports and config before the run opened [s]
    time_graph: str = "time/graph_s"  #: resolving the design from the graph (loading, SHACL, rules) [s]
    time_logging: str = "time/logging_s"  #: MLflow calls outside the training (params, metrics, artifacts, the model) [s]
    time_media: str = "time/media_s"  #: drawing the reward curve and recording the grasp GIF [s]
    time_train: str = "time/train_s"  #: training, collection and learning together [s]
    time_collect: str = "time/collect_s"  #: collecting frames [s]
    time_physics_train: str = "time/physics_train_s"  #: the physics engine's share of training [s]
    time_learn: str = "time/learn_s"  #: gradient updates [s]
    time_eval: str = "time/eval_s"  #: the final evaluation [s]
    time_base_eval: str = "time/base_eval_s"  #: the base controller's evaluation (action_prior cells) [s]
    sweep_done: str = "sweep/done"  #: a sweep's parent run: cells ended so far (so are the next three)
    sweep_finished: str = "sweep/finished"
    sweep_failed: str = "sweep/failed"
    sweep_total: str = "sweep/total"
    sweep_skipped: str = "sweep/skipped_cell"  #: a point per cell that resume skipped (its step: the job number)
    eval_prefix: str = "eval"  #: the policy's evaluation metrics, ``eval/<name>``
    base_prefix: str = "base"  #: the base controller's alone on the same attempts (action_prior cells)
    # artifacts
    config_file: str = "config.yaml"
    design_file: str = "design.json"
    policy_file: str = "policy.pt"  #: the actor's state dict
    policy_model_name: str = "policy"  #: the logged model's name (mlflow.pytorch: observation -> action)
    error_file: str = "error.txt"
    train_reward_file: str = "train_reward.json"
    eval_reward_file: str = "eval_reward.json"
    curve_figure: str = "reward_curve.png"
    grasp_gif: str = "grasp.gif"
    sweep_cells_file: str = "cells.txt"  #: a sweep's parent run: every cell's overrides, a line each
    sweeper_file: str = "sweeper.yaml"  #: a sweep's parent run: its sweeper's config

    def mechanism(self, name: str) -> str:
        """The tag that says whether knowledge mechanism ``name`` was on (``kg_prior.<name>``)."""
        return f"{self.kg_prior}.{name}"

    def train(self, name: str) -> str:
        """A learner's curve ``name`` as logged (``train/<name>``)."""
        return f"{self.train_prefix}/{name}"

    def base(self, metric: str) -> str:
        """The base controller's counterpart of a policy evaluation metric (``eval/x`` -> ``base/x``)."""
        head, _, name = metric.partition("/")
        if head != self.eval_prefix:
            raise ValueError(f"{metric!r} is no evaluation metric ({self.eval_prefix}/<name>)")
        return f"{self.base_prefix}/{name}"


#: The run contract of every cell.
RUN = RunContract()


#: Config keys (params) that do not change a cell's result: left out of its config_hash
#: (:func:`kgad.pipeline.identity.cell_identity`) and never splitting a table's rows
#: (:mod:`kgad.reports.tables`): where it is logged, whether it prints progress or skips a
#: finished twin, the evaluation's processes (the same figures with any number), whether a GIF is recorded.
RESULT_INDEPENDENT: tuple[str, ...] = ("tracking", "quiet", "resume", "budget.eval_workers", "sim.gif", "sim.camera")


#: Config keys (params) added after runs were archived, and the value the older runs (which lack
#: them) ran with: the behaviour before the option existed, so the tables group them with the new
#: runs at that value (:func:`kgad.reports.tables.param`). A record of the past, not the schema's
#: current default (which may change later).
LATER_PARAMS: dict[str, str] = {"algo.anneal_lr": "False", "algo.actor_bound": "tanh", "algo.target_kl": "None"}


def result_independent(key: str) -> bool:
    """Whether the config key ``key`` (dotted) is, or lies below, one of :data:`RESULT_INDEPENDENT`."""
    return any(key == k or key.startswith(k + ".") for k in RESULT_INDEPENDENT)
