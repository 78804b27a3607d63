"""Structured config schemas: every YAML option in ``conf/`` extends one of these dataclasses.

They are registered in Hydra's ConfigStore under ``schema/<group>`` and each option file lists its
schema first in its defaults, so a typo in a key or a wrong type fails at compose time with a message
naming the key and the type expected. Every field is documented where it is declared.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from kgad.algos.hyperparams import OffPolicyConfig, PPOConfig, check_hyperparams, check_workers
from kgad.design import PARAMETERS, check_bin, check_value
from kgad.envs.reward import RewardConfig
from kgad.envs.skill import SkillRanges
from kgad.envs.success import SuccessConfig
from kgad.envs.task import AREA, LIFT_HEIGHT, MAX_EPISODE_STEPS, MOVE_DISTANCE, TaskThresholds
from kgad.tracking.uri import DEFAULT_SPOOL, DEFAULT_URI, check_tracking_uri

#: The repository's ``conf/`` folder, found from the package so ``python -m kgad.run`` works anywhere.
CONF_DIR = Path(__file__).resolve().parents[2] / "conf"


@dataclass
class TaskConfig:
    """A grasp-lift-move-place task (paper section 2.1.1)."""

    name: str = MISSING  #: task name, as typed on the command line (egg, cube, gear).
    object: str = MISSING  #: the object's identifier in the knowledge graph (local name, e.g. Cube).
    #: initial placement area of the object, offsets from the nominal spot [m]: [x_min, x_max, y_min, y_max].
    area: list[float] = field(default_factory=lambda: list(AREA))
    lift_height: float = LIFT_HEIGHT  #: vertical lift before the move [m].
    move_distance: float = MOVE_DISTANCE  #: horizontal move along the robot's forward (+x) direction [m].
    #: event thresholds and design-check facts (schema: kgad.envs.task.TaskThresholds).
    thresholds: Any = MISSING


@dataclass
class ParameterConfig:
    """Which design parameter this cell varies, and where in its range."""

    name: str = MISSING  #: length, force, friction or stroke.
    n_bins: int = 10  #: the parameter's range is split into this many equal bins.
    bin: int | None = None  #: evaluate the centre of this bin (0-based), or null.
    value: float | None = None  #: evaluate exactly this value (wins over `bin`), or null for the recommended value.


@dataclass
class GenericParameter:
    """A design parameter's range and default without the knowledge graph (kg_prior=off)."""

    lower: float = MISSING  #: generic lower end, SI units.
    upper: float = MISSING  #: generic upper end, SI units.
    default: float = MISSING  #: value used when the parameter is neither swept nor pinned.


@dataclass
class GenericConfig:
    """Textbook-wide generic ranges of the four design parameters (used when kg_prior=off)."""

    length: GenericParameter = field(default_factory=GenericParameter)  #: finger length [m].
    force: GenericParameter = field(default_factory=GenericParameter)  #: total clamping force [N].
    friction: GenericParameter = field(default_factory=GenericParameter)  #: pad-object friction [-].
    stroke: GenericParameter = field(default_factory=GenericParameter)  #: max opening [m].


@dataclass
class DesignConfig:
    """Pinned design values; null means: from the graph (kg_prior=on) or the generic default (off)."""

    length: float | None = None  #: finger length L [m].
    force: float | None = None  #: total clamping force F, sum of both jaws' normal forces [N].
    friction: float | None = None  #: effective pad-object friction coefficient mu [-].
    stroke: float | None = None  #: stroke S, maximum opening between the fingers [m].


#: The knowledge mechanisms a cell can switch (``kg_prior.<name>``), in their tag order.
MECHANISMS: tuple[str, ...] = ("bounds", "fixed", "reward", "action_prior")


@dataclass
class KGPriorConfig:
    """Whether the knowledge graph guides the cell (the paper's KGPPO vs PPO ablation)."""

    name: str = MISSING  #: "on" or "off" (tag `kg_prior`; a mechanism set alone keeps the option's name).
    #: mechanism `bounds`: every parameter's feasible range from the graph's rules, given the
    #: others (the swept one's bins lie in it, the others are checked against it); else the
    #: generic ranges of conf `generic`. Alone (without `fixed`), a generic default outside its
    #: graph range is moved to the range's nearest end (kgad.pipeline.resolve.project_defaults).
    bounds: bool = MISSING
    #: mechanism `fixed`: the other parameters from the graph's recommendation (else the generic defaults).
    fixed: bool = MISSING
    #: mechanism `reward`: the graph's reward profile shapes the training reward (evaluation always
    #: uses the one yardstick).
    reward: bool = MISSING
    #: mechanism `action_prior`: the graph's grasp strategy (kgad.kg.grasp_strategy) is a base
    #: controller that the policy corrects (kgad.envs.residual), in training and evaluation.
    action_prior: bool = MISSING
    #: the policy's correction is this fraction of the full action, added to the base
    #: controller's (in (0, 1]; below 1 the correction cannot reverse the grip command). Ours, not
    #: the paper's: small (1 mm and 0.01 rad per step at most) so exploration keeps a gentle grasp.
    residual_scale: float = 0.1
    graph: str | None = None  #: a Turtle file or folder; null for the shipped graph.
    #: use the graph's recorded design experience (only that of the cell's algorithm whose runs
    #: trained at least the cell's frames); false: resolve as if none were recorded, so a rerun
    #: of an old sweep resolves the same design after its optima were written back.
    experience: bool = True


@dataclass
class BudgetConfig:
    """How much a cell trains and evaluates."""

    name: str = MISSING  #: smoke, quick, screen, paper or long.
    total_frames: int = MISSING  #: environment steps of training (grasp attempts with env=skill).
    frames_per_batch: int = MISSING  #: environment steps per PPO update.
    eval_episodes: int = MISSING  #: evaluation episodes (the paper's 10).
    eval_grasps: int = MISSING  #: grasps per evaluation episode, summed into its reward (the paper's 200).
    max_episode_steps: int = MAX_EPISODE_STEPS  #: control steps (20 Hz) before a grasp attempt is truncated.
    #: processes that run the evaluation's grasp attempts (each attempt has its own seed, so the
    #: result does not depend on it); used only with >= 100 attempts per worker, else 1.
    eval_workers: int = 2
    #: processes that collect training frames, each with its own env and a copy of the policy
    #: (kgad.algos.collect); frames_per_batch must be a multiple of it. The envs of different
    #: workers are seeded differently, so the result depends on it (unlike eval_workers).
    train_workers: int = 2
    #: a learning-curve evaluation every this many training frames (0: none): eval/success_rate,
    #: lift_rate, damage_rate and grasp_reward at those frames, on the same curve_grasps attempts
    #: each time (a fixed set, apart from the final evaluation's; that is the series' last point).
    eval_every: int = 0
    curve_grasps: int = 50  #: grasp attempts of each learning-curve evaluation.


class Arm(enum.Enum):
    """What carries the gripper in the simulation."""

    kuka = "kuka"  #: the KUKA LBR iiwa 7 R800 of the paper, one differential-IK step per control step.
    floating = "floating"  #: the gripper alone, driven by a constraint (faster; same task).


#: The environments a cell can run on (``env=<name>``).
ENVS: tuple[str, ...] = ("control", "skill")


@dataclass
class EnvConfig:
    """Which environment a cell trains and evaluates on: what one step of the learner is."""

    #: control: one step = one 20 Hz robot command (kgad/Grasp-v0); skill: one step = one whole
    #: grasp attempt, the action its planned sequence's free choices (kgad.envs.skill.GraspSkill).
    name: str = MISSING
    #: skill: the generic ranges the action maps over (schema: kgad.envs.skill.SkillRanges); control: null.
    ranges: Any = None
    #: skill: control steps an attempt may take before it is cut off (the slowest lift included).
    attempt_steps: int = 400


@dataclass
class CameraConfig:
    """The grasp GIF's camera (keywords of kgad.sim.client.Sim.render); a value left null is the
    view's own (kgad.envs.media.TASK_VIEW for the fixed view, DEFAULT_VIEW for follow)."""

    #: false: a fixed side view of the whole task (the object's area, the lift and carry, the place
    #: target, marked); true: a close-up that follows the fingers and the object.
    follow: bool = False
    distance: float | None = None  #: from the camera to its target [m].
    yaw: float | None = None  #: about the vertical [deg]; 0 looks across the carry direction (+x).
    pitch: float | None = None  #: [deg], negative looks down.


@dataclass
class SimConfig:
    """Simulation options of a cell."""

    arm: Arm = Arm.kuka  #: kuka (default, as in the paper) or floating.
    gif: bool = True  #: record one evaluation grasp of the trained policy as a GIF artifact.
    camera: CameraConfig = field(default_factory=CameraConfig)  #: the GIF's view (sim.camera.*).


@dataclass
class TrackingConfig:
    """Where MLflow records the cell."""

    uri: str = DEFAULT_URI  #: MLflow tracking URI (SQLite file by default; a server URL for several machines).
    experiment: str = "kgad"  #: MLflow experiment name.
    #: the parent run of the sweep this cell belongs to (set by kgad.run from the sweep's folder;
    #: kgad.pipeline.sweep), or null.
    parent_run: str | None = None
    #: where a cell spools what it could not write if the store stops answering mid-cell (a
    #: folder per run, replayable: python -m kgad.tracking replay DIR); relative to the working folder.
    spool: str = DEFAULT_SPOOL


@dataclass
class Config:
    """The root config of one cell."""

    task: TaskConfig = field(default_factory=TaskConfig)
    algo: Any = MISSING  #: the learner (schemas: PPOConfig, OffPolicyConfig; options in conf/algo/).
    parameter: ParameterConfig = field(default_factory=ParameterConfig)
    design: DesignConfig = field(default_factory=DesignConfig)
    generic: GenericConfig = field(default_factory=GenericConfig)
    kg_prior: KGPriorConfig = field(default_factory=KGPriorConfig)
    budget: BudgetConfig = field(default_factory=BudgetConfig)
    reward: Any = MISSING  #: reward weights (schema: kgad.envs.reward.RewardConfig); the evaluation yardstick.
    success: Any = MISSING  #: success thresholds (schema: kgad.envs.success.SuccessConfig).
    tracking: TrackingConfig = field(default_factory=TrackingConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    env: EnvConfig = field(default_factory=EnvConfig)
    seed: int = 0  #: seeds torch, numpy and the environments (0 <= seed < 2**32).
    quiet: bool = False  #: suppress the progress bar (the summary still prints).
    #: skip the cell if its experiment holds a FINISHED run with its config_hash (the same design,
    #: task, learner, mechanisms, budget, seed, graph and code: kgad.pipeline.identity.cell_identity) and redo
    #: it if that run FAILED, was KILLED or is missing; null: true in a sweep (-m), false for one cell.
    resume: bool | None = None

    def __post_init__(self) -> None:
        check(self)


#: The exit code of a refused command line (argparse's), of one cell or a sweep.
USAGE_ERROR = 2


class ConfigError(ValueError):
    """A config value that is not allowed; the message names the key, the value and what is
    allowed. ``python -m kgad.run`` refuses it before any work starts (exit code 2)."""


#: The largest seed numpy's generators take, plus one.
SEED_LIMIT = 2**32


def _refuse(key: str, value: object, allowed: str) -> ConfigError:
    return ConfigError(f"{key}={value!r} is not allowed: {allowed}")


def _positive_ints(prefix: str, obj: object, names: tuple[str, ...], least: int = 1) -> None:
    for name in names:
        value = getattr(obj, name)
        if value < least:
            raise _refuse(f"{prefix}.{name}", value, f"it must be an integer >= {least}")


@contextmanager
def _keyed() -> Iterator[None]:
    """A lower layer's own check (its message names the config key) as a :class:`ConfigError`."""
    try:
        yield
    except ValueError as err:
        raise ConfigError(str(err)) from None


def check(cfg: Config) -> None:
    """Refuse a config value that cannot work, naming its key (:class:`ConfigError`); what needs
    the graph (a value outside its feasible range) is checked when the cell's design is resolved."""
    b = cfg.budget
    _positive_ints("budget", b, ("total_frames", "frames_per_batch", "eval_episodes", "eval_grasps",
                                 "max_episode_steps", "eval_workers", "train_workers", "curve_grasps"))
    _positive_ints("budget", b, ("eval_every",), least=0)
    if b.total_frames < b.frames_per_batch:
        raise _refuse("budget.total_frames", b.total_frames,
                      f"it must be at least budget.frames_per_batch={b.frames_per_batch} (one batch, one update)")
    with _keyed():
        check_workers(b.frames_per_batch, b.train_workers)
    if b.total_frames % b.frames_per_batch:
        raise _refuse("budget.total_frames", b.total_frames,
                      f"it must be a multiple of budget.frames_per_batch={b.frames_per_batch} (training runs whole "
                      f"batches: {b.total_frames // b.frames_per_batch * b.frames_per_batch} or "
                      f"{(b.total_frames // b.frames_per_batch + 1) * b.frames_per_batch})")
    with _keyed():
        check_hyperparams(cfg.algo, b.total_frames)
    if not 0 <= cfg.seed < SEED_LIMIT:
        raise _refuse("seed", cfg.seed, f"it must be an integer in [0, {SEED_LIMIT})")
    prm = cfg.parameter
    with _keyed():
        check_bin(prm.n_bins, prm.bin)
        for name in PARAMETERS:
            if (value := getattr(cfg.design, name)) is not None:
                check_value(name, value)
    if prm.value is not None and not math.isfinite(prm.value):  # a range check needs the graph: resolve_design
        raise _refuse(f"parameter.value (design.{prm.name})", prm.value, "it must be a finite number in SI units")
    if cfg.env.name not in ENVS:
        raise _refuse("env.name", cfg.env.name, f"allowed: {', '.join(ENVS)}")
    _positive_ints("env", cfg.env, ("attempt_steps",))
    if not 0.0 < cfg.kg_prior.residual_scale <= 1.0:
        raise _refuse("kg_prior.residual_scale", cfg.kg_prior.residual_scale, "it must be in (0, 1]")
    if cfg.kg_prior.graph is not None and not Path(cfg.kg_prior.graph).exists():
        raise _refuse("kg_prior.graph", cfg.kg_prior.graph,
                      "it names no file or folder (a Turtle file, a folder of them, or null for the shipped graph)")
    with _keyed():
        check_tracking_uri(cfg.tracking.uri)


def typed(cfg: DictConfig) -> Config:
    """The composed config as the typed :class:`Config`, every group its schema's dataclass (the
    learner a PPOConfig or OffPolicyConfig, the reward a RewardConfig, ...): the one conversion,
    at the boundary (:mod:`kgad.run`); nothing below it reads the raw DictConfig. A value type
    that refuses its values (a skill range with low >= high, say) is a :class:`ConfigError`."""
    try:
        obj = OmegaConf.to_object(cfg)
    except ConfigError:
        raise
    except ValueError as err:
        if isinstance(err, OmegaConfBaseException):
            raise
        raise ConfigError(str(err)) from None
    if not isinstance(obj, Config):
        raise TypeError(f"expected the root config (schema Config), got {type(obj).__name__}")
    if unknown := unknown_keys(cfg, obj):
        key, allowed = unknown[0]
        raise ConfigError(f"{key} is not a key of the config (a `+` override adds it, and nothing reads it); "
                          f"allowed there: {', '.join(allowed)}")
    return obj


def unknown_keys(node: DictConfig, obj: object, prefix: str = "") -> list[tuple[str, list[str]]]:
    """The keys of the composed ``node`` that its typed counterpart ``obj`` has no field for (a
    ``+group.key=value`` override adds one; converting to the schema drops it silently), each with
    the keys allowed there."""
    if not dataclasses.is_dataclass(obj):
        return []
    fields = [f.name for f in dataclasses.fields(obj)]
    found: list[tuple[str, list[str]]] = []
    for key in map(str, node.keys()):
        name = f"{prefix}{key}"
        if key == "hydra" and not prefix:
            continue
        if key not in fields:
            found.append((name, fields))
        elif isinstance(child := node._get_node(key), DictConfig):
            found += unknown_keys(child, getattr(obj, key), name + ".")
    return found


def compose_dict(*overrides: str, conf_dir: Path = CONF_DIR, return_hydra_config: bool = False) -> DictConfig:
    """The root config composed from ``conf_dir`` with ``overrides``, outside a Hydra app (tools,
    tests); with ``return_hydra_config`` its ``hydra`` node too (the launcher's settings)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    register_configs()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(conf_dir), version_base="1.3"):
            return compose(config_name="config", overrides=list(overrides), return_hydra_config=return_hydra_config)
    finally:
        GlobalHydra.instance().clear()


def composition_error(err: Exception) -> str:
    """Hydra's message of a command line that does not compose (an unknown option, a typo in a
    key), without its config search path: what a user needs to fix it, in a few lines."""
    text = str(err).split("\nConfig search path:")[0].strip()
    cause = err.__cause__
    if isinstance(cause, OmegaConfBaseException) and str(cause):  # "Error merging override k=v" alone says no why
        text += ": " + str(cause).split("\n")[0]
    return text


def compose_config(*overrides: str) -> Config:
    """The typed root config of ``overrides`` (:func:`compose_dict`, then :func:`typed`)."""
    return typed(compose_dict(*overrides))


def as_container(cfg: Config) -> dict[str, Any]:
    """The typed config as plain nested dicts (enums as their names): for logging its values."""
    return OmegaConf.to_container(OmegaConf.structured(cfg), resolve=True, enum_to_str=True)  # type: ignore[return-value]


def as_yaml(cfg: Config) -> str:
    """The typed config as YAML (the run's ``config.yaml`` and its hash)."""
    return OmegaConf.to_yaml(OmegaConf.structured(cfg), resolve=True)


def parallel_cells(per_cell: int | str) -> int:
    """How many cells of a sweep run at once on this machine: its usable cores over the cores a
    cell takes (``per_cell``: its budget.train_workers collector processes), at least 1. The
    ``kgad_jobs`` resolver of ``hydra.launcher.n_jobs`` (conf/hydra/launcher/cores.yaml)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(1, cores // max(1, int(per_cell)))


def config_groups() -> str:
    """The config groups a user picks from and their options, one line each: the option files
    under ``conf/`` (``--help``'s list, the ``kgad_groups`` resolver; Hydra's own list would also
    show the schemas' internal ``schema`` group)."""
    folders = sorted(d for d in CONF_DIR.iterdir() if d.is_dir() and d.name != "hydra")
    return "\n".join(f"{d.name}: {', '.join(sorted(p.stem for p in d.glob('*.yaml')))}" for d in folders)


def register_configs() -> None:
    """Register the schemas in Hydra's ConfigStore and the ``kgad_jobs`` and ``kgad_groups``
    resolvers (idempotent)."""
    if not OmegaConf.has_resolver("kgad_jobs"):
        OmegaConf.register_new_resolver("kgad_jobs", parallel_cells)
    if not OmegaConf.has_resolver("kgad_groups"):
        OmegaConf.register_new_resolver("kgad_groups", config_groups)
    cs = ConfigStore.instance()
    cs.store(name="config_schema", node=Config)
    cs.store(group="schema", name="task", node=TaskConfig)
    cs.store(group="schema", name="ppo", node=PPOConfig)
    cs.store(group="schema", name="offpolicy", node=OffPolicyConfig)
    cs.store(group="schema", name="parameter", node=ParameterConfig)
    cs.store(group="schema", name="design", node=DesignConfig)
    cs.store(group="schema", name="kg_prior", node=KGPriorConfig)
    cs.store(group="schema", name="budget", node=BudgetConfig)
    cs.store(group="schema", name="tracking", node=TrackingConfig)
    # The env's configs are frozen dataclasses (values); their schema nodes must stay writable.
    cs.store(group="schema", name="env", node=EnvConfig)
    for name, schema in (("reward", RewardConfig), ("success", SuccessConfig), ("thresholds", TaskThresholds),
                         ("skill_ranges", SkillRanges)):
        node = OmegaConf.structured(schema)
        OmegaConf.set_readonly(node, False)
        cs.store(group="schema", name=name, node=node)
