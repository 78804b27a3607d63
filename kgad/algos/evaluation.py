"""Evaluation of a trained policy on fresh seeded episodes (paper section 3.4).

Why ours stays beside TorchRL's ``ParallelEnv``: an attempt is one env step here, so workers that
each run a contiguous block of seeded attempts with a plain ``obs -> action`` callable need no
per-step TensorDict exchange between processes, and give the same figures as one process.

An evaluation *episode* is ``grasps`` grasp attempts (environment episodes) whose rewards are
summed; the result averages over ``episodes`` of them. The policy acts deterministically (the mode).
The reward is split by its groups (:data:`kgad.envs.reward.TASK_TERMS`, ``DESIGN_TERMS``,
``EFFORT_TERMS``) so an optimum can be attributed to the physics or to the design cost.

Every grasp attempt has its own seed, so the attempts are independent: with ``workers > 1`` they
are split into contiguous blocks run by that many processes (each with its own environment), and
the result is the same as in one process. A tanh-Gaussian actor acts through :class:`TanhMode`,
its mode computed straight from its network (no distribution or TensorDict built per step).
"""

from __future__ import annotations

import multiprocessing
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, wait
from contextlib import ExitStack
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import TanhNormal

from kgad.algos.runtime import torch_threads
from kgad.envs.reward import DESIGN_TERMS, EFFORT_TERMS, TASK_TERMS


def physics_time(env: gym.Env) -> float:
    """Seconds the environment has spent inside the physics engine (0 if it does not say)."""
    return float(getattr(env.unwrapped, "physics_time", 0.0))


def as_numpy_policy(policy: Callable[[TensorDict], TensorDict]) -> Callable[[np.ndarray], np.ndarray]:
    """``obs -> action`` with the policy's deterministic action (its mode), for plain gym loops."""

    def act(obs: np.ndarray) -> np.ndarray:
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            td = TensorDict({"observation": torch.as_tensor(obs, dtype=torch.float32)}, batch_size=[])
            return policy(td)["action"].numpy()

    return act


class TanhMode:
    """The deterministic action of a tanh-squashed Gaussian actor (:func:`kgad.algos.ppo.build_actor`):
    the distribution's own transforms (tanh, then the affine map onto [low, high]) applied to
    ``loc``, the first output of its network -- the same operations as TorchRL's
    ``TanhNormal.deterministic_sample``, without building a distribution and a TensorDict per step.
    A plain, picklable ``obs -> action`` callable (evaluation workers receive it)."""

    def __init__(self, net: torch.nn.Module, distribution: type, kwargs: dict) -> None:
        self.net = net
        n = next(m for m in net.modules() if isinstance(m, torch.nn.Linear)).out_features // 2
        self.transforms = distribution(loc=torch.zeros(n), scale=torch.ones(n), **kwargs).transforms

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            m = self.net(torch.as_tensor(obs, dtype=torch.float32))[0]
            for t in self.transforms:
                m = t(m)
            return m.numpy()


class NetAction:
    """The action of a deterministic actor (TD3, DDPG: a network from ``observation`` straight to
    ``action``) as a plain, picklable ``obs -> action`` callable."""

    def __init__(self, net: torch.nn.Module) -> None:
        self.net = net

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return self.net(torch.as_tensor(obs, dtype=torch.float32)).numpy()


class ZeroAction:
    """The action 0 whatever the observation, as a plain, picklable ``obs -> action`` callable:
    under the action_prior mechanism, the base controller alone."""

    def __init__(self, act_dim: int) -> None:
        self.act_dim = int(act_dim)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return np.zeros(self.act_dim, dtype=np.float32)


#: The plain callables :func:`numpy_policy` builds or passes through; evaluation workers can receive them.
FAST_POLICIES = (TanhMode, NetAction, ZeroAction)


class PolicyModule(torch.nn.Module):
    """A policy's deterministic action as a plain module, ``observation`` (batch, obs_dim) float32
    to ``action`` (batch, act_dim) in [-1, 1]: what is logged as the run's MLflow model
    (``mlflow.pytorch``; ``mlflow.pyfunc`` loads it too). The same operations as
    :class:`TanhMode` / :class:`NetAction`, so its actions are the evaluation's, bit for bit."""

    def __init__(self, net: torch.nn.Module, transforms: Sequence[Any] = ()) -> None:
        super().__init__()
        self.net = net
        self.transforms = list(transforms)

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        out = self.net(observation)
        if self.transforms:  # a tanh-Gaussian actor: its distribution's transforms of loc
            out = out[0]
            for t in self.transforms:
                out = t(out)
        return out


def policy_module(policy: Callable[[TensorDict], TensorDict]) -> PolicyModule:
    """The deterministic action of a trained actor as a :class:`PolicyModule` (see
    :func:`numpy_policy`); refused for a policy that has no such plain form."""
    act = numpy_policy(policy)
    if isinstance(act, TanhMode):
        return PolicyModule(act.net, act.transforms)
    if isinstance(act, NetAction):
        return PolicyModule(act.net)
    raise TypeError(f"{type(policy).__name__} has no plain observation -> action module")


def numpy_policy(policy: Callable[[TensorDict], TensorDict]) -> Callable[[np.ndarray], np.ndarray]:
    """The cheapest ``obs -> action`` equal to the policy's deterministic action: :class:`NetAction`
    for a deterministic actor (``observation -> action`` straight through its network),
    :class:`TanhMode` for a tanh-Gaussian one, each used only if it gives bitwise the same actions
    as the TensorDict path on random observations; else :func:`as_numpy_policy`. A policy that is
    already one of :data:`FAST_POLICIES` is returned as it is."""
    if isinstance(policy, FAST_POLICIES):
        return policy
    slow = as_numpy_policy(policy)
    for candidate in (_net_action, _tanh_mode):
        try:
            fast, net = candidate(policy)
            obs_dim = next(m for m in net.modules() if isinstance(m, torch.nn.Linear)).in_features
            probes = np.random.default_rng(0).normal(scale=3.0, size=(8, obs_dim)).astype(np.float32)
            if all(np.array_equal(fast(o), slow(o)) for o in probes):
                return fast
        except (AttributeError, IndexError, KeyError, TypeError, StopIteration, RuntimeError, ValueError):
            pass
    return slow


def _net_action(policy: object) -> tuple[NetAction, torch.nn.Module]:
    if list(getattr(policy, "in_keys", [])) != ["observation"] or list(getattr(policy, "out_keys", [])) != ["action"]:
        raise ValueError("not an observation -> action module")
    net = policy.module  # type: ignore[attr-defined]
    return NetAction(net), net


def _tanh_mode(policy: object) -> tuple[TanhMode, torch.nn.Module]:
    head = policy.module[1]  # type: ignore[attr-defined,index]
    if not issubclass(head.distribution_class, TanhNormal):
        raise ValueError("not a tanh-Gaussian actor")
    net = policy.module[0].module  # type: ignore[attr-defined,index]
    return TanhMode(net, head.distribution_class, dict(head.distribution_kwargs)), net


#: Evaluation seeds start here, far from any training seed.
EVAL_SEED_OFFSET = 1_000_003
#: Evaluation runs in worker processes only with at least this many grasp attempts per worker
#: (a worker takes a few seconds to start: it imports torch and builds its environment).
MIN_GRASPS_PER_WORKER = 100


@dataclass(frozen=True)
class Attempt:
    """One grasp attempt's outcome."""

    reward: float
    task: float  #: sum of its task terms
    design: float  #: sum of its design-only terms
    action: float  #: sum of its action cost
    success: bool
    lifted: bool
    damaged: bool
    grasped: bool  #: the grasp became stable at some step
    slipped: bool  #: grasped, then slipped beyond max_slip or dropped
    peak_force: float
    steps: int


@dataclass
class EvalResult:
    """Evaluation figures of one cell."""

    avg_reward: float  #: mean over episodes of the summed reward of their grasps.
    std_reward: float  #: standard deviation of that sum across episodes.
    success_rate: float  #: fraction of grasp attempts that succeeded.
    lift_rate: float  #: fraction of grasp attempts that lifted the object to height.
    task_reward: float = 0.0  #: mean over episodes of the summed task terms (what the grasps achieved).
    design_cost: float = 0.0  #: mean over episodes of the summed design-only terms.
    action_cost: float = 0.0  #: mean over episodes of the summed action cost.
    damage_rate: float = 0.0  #: fraction of grasp attempts that damaged the object.
    slip_rate: float = 0.0  #: fraction of grasped attempts that slipped beyond max_slip or dropped the object.
    peak_force: float = 0.0  #: mean over attempts of the episode's peak contact force on the object [N].
    episode_rewards: list[float] = field(default_factory=list)
    steps: int = 0  #: control steps taken.
    wall_time: float = 0.0
    physics_time: float = 0.0  #: seconds in the physics engine, summed over the workers
    workers: int = 1  #: processes that ran the attempts
    grasps: int = 1  #: grasp attempts per evaluation episode

    def metrics(self, prefix: str = "eval") -> dict[str, float]:
        """The run contract's evaluation metrics, ``<prefix>/<name>`` (``eval``: the policy's;
        ``base``: the base controller's alone, under the action_prior mechanism)."""
        values = {
            "avg_reward": self.avg_reward,
            "grasp_reward": self.avg_reward / max(1, self.grasps),
            "std_reward": self.std_reward,
            "task_reward": self.task_reward,
            "design_cost": self.design_cost,
            "action_cost": self.action_cost,
            "success_rate": self.success_rate,
            "lift_rate": self.lift_rate,
            "damage_rate": self.damage_rate,
            "slip_rate": self.slip_rate,
            "peak_force": self.peak_force,
        }
        return {f"{prefix}/{k}": v for k, v in values.items()}


def eval_seeds(seed: int, n: int) -> list[int]:
    """The seeds of an evaluation's ``n`` attempts from the run's ``seed``, in order."""
    return [seed + EVAL_SEED_OFFSET + i for i in range(n)]


def run_attempts(
    make_env: Callable[[], gym.Env], act: Callable[[np.ndarray], np.ndarray], seeds: Sequence[int],
    reset: Callable[[], None] | None = None, on_attempt: Callable[[int], Any] | None = None,
    record: list[tuple[np.ndarray, dict]] | None = None,
) -> tuple[list[Attempt], float]:
    """One grasp attempt per seed, in order: (their outcomes, seconds in the physics engine);
    ``on_attempt(1)`` after each (progress); ``record`` gets each attempt's first observation and
    last info. Run with one torch thread (:func:`kgad.algos.runtime.torch_threads`): one small
    MLP call per step."""
    env = make_env()
    physics0 = physics_time(env)
    max_slip = float(env.unwrapped.task.success.max_slip)  # type: ignore[attr-defined]
    out: list[Attempt] = []
    for s in seeds:
        obs, _ = env.reset(seed=int(s))
        first = obs.copy()
        if reset is not None:
            reset()
        sums = dict.fromkeys(("reward", "task", "design", "action"), 0.0)
        steps = 0
        done = False
        info: dict = {}
        while not done:
            obs, reward, terminated, truncated, info = env.step(act(obs))
            terms = info["reward_terms"]
            sums["reward"] += float(reward)
            sums["task"] += sum(terms[n] for n in TASK_TERMS)
            sums["design"] += sum(terms[n] for n in DESIGN_TERMS)
            sums["action"] += sum(terms[n] for n in EFFORT_TERMS)
            steps += 1
            done = terminated or truncated
        grasped = info["steps_to_grasp"] > 0
        out.append(
            Attempt(
                **sums,
                success=bool(info["success"]),
                lifted=bool(info["lifted"]),
                damaged=bool(info["damaged"]),
                grasped=grasped,
                slipped=grasped and bool(info["dropped"] or info["slip"] > max_slip),
                peak_force=float(info["peak_force"]),
                steps=steps,
            )
        )
        if record is not None:
            record.append((first, info))
        if on_attempt is not None:
            on_attempt(1)
    physics = physics_time(env) - physics0
    env.close()
    return out, physics


def attempt_rows(make_env: Callable[[], gym.Env], policy: Callable[[TensorDict], TensorDict],
                 seeds: Sequence[int]) -> list[dict[str, Any]]:
    """Each attempt of ``seeds`` as a row: its seed, what the policy observed before it (the
    named components of :data:`kgad.envs.grasp.OBSERVATION`), the choices it made (the skill
    env's ``choice_*``) and its outcome (:class:`Attempt`'s fields): where a policy fails."""
    from dataclasses import asdict

    from kgad.envs.grasp import OBSERVATION

    record: list[tuple[np.ndarray, dict]] = []
    reset = getattr(policy, "reset", None)
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC), torch_threads(1):
        attempts, _ = run_attempts(make_env, numpy_policy(policy), seeds, reset if callable(reset) else None,
                                   record=record)
    return [{"seed": int(s), **{k: float(v) for k, v in zip(OBSERVATION, obs, strict=True)},
             **{k: float(v) for k, v in info.items() if k.startswith("choice_")}, **asdict(a)}
            for s, a, (obs, info) in zip(seeds, attempts, record, strict=True)]


def _run_attempts_one_thread(
    make_env: Callable[[], gym.Env], act: Callable[[np.ndarray], np.ndarray], seeds: Sequence[int],
    ticks: Any = None,
) -> tuple[list[Attempt], float]:
    """A worker's block of attempts; each finished attempt puts a 1 on ``ticks`` (a manager's
    queue: the parent's progress bar), if given."""
    with torch_threads(1):
        return run_attempts(make_env, act, seeds, on_attempt=ticks.put if ticks is not None else None)


def progress_bar(label: str | None, total: int, unit: str = "attempt", leave: bool = False) -> Any:
    """A tqdm bar on stderr (rate and ETA, redrawn at most once a second) labelled ``label``;
    silent where ``label`` is None."""
    from tqdm import tqdm

    return tqdm(total=total, desc=label, unit=unit, file=sys.stderr, disable=label is None, dynamic_ncols=True,
                mininterval=1.0, leave=leave)


def evaluate(
    make_env: Callable[[], gym.Env],
    policy: Callable[[TensorDict], TensorDict],
    *,
    episodes: int,
    grasps: int,
    seed: int,
    workers: int = 1,
    min_grasps_per_worker: int = MIN_GRASPS_PER_WORKER,
    progress: str | None = None,
) -> EvalResult:
    """Run the policy on ``episodes x grasps`` fresh grasp attempts seeded from ``seed``; a
    progress bar labelled ``progress`` (None: silent) counts them.

    ``policy`` maps a TensorDict with ``"observation"`` to one with ``"action"``; if it has a
    ``reset()`` (a stateful controller) it is called before every attempt, and the attempts run in
    this process. Otherwise, with ``workers > 1`` and at least ``min_grasps_per_worker`` attempts
    per worker, they run in ``workers`` processes.
    """
    start = time.perf_counter()
    seeds = eval_seeds(seed, episodes * grasps)
    reset = getattr(policy, "reset", None)
    act = numpy_policy(policy)
    parallel = (
        workers > 1 and not callable(reset) and isinstance(act, FAST_POLICIES)
        and len(seeds) >= workers * min_grasps_per_worker
    )
    with progress_bar(progress, len(seeds)) as bar, ExitStack() as stack:
        if parallel:
            blocks = [list(b) for b in np.array_split(seeds, workers)]
            context = multiprocessing.get_context("spawn")  # no forked pybullet or torch state
            # the progress queue's manager outlives the pool; none is started when nothing is shown
            ticks = stack.enter_context(context.Manager()).Queue() if progress is not None else None
            pool = stack.enter_context(ProcessPoolExecutor(workers, mp_context=context))
            futures = [pool.submit(_run_attempts_one_thread, make_env, act, block, ticks) for block in blocks]
            while wait(futures, timeout=0.5).not_done or (ticks is not None and not ticks.empty()):
                while ticks is not None and not ticks.empty():
                    bar.update(ticks.get())
            results = [f.result() for f in futures]  # in block order: the attempts' order
            attempts = [a for part, _ in results for a in part]
            physics = sum(p for _, p in results)
        else:
            with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC), torch_threads(1):
                attempts, physics = run_attempts(make_env, act, seeds, reset if callable(reset) else None,
                                                 on_attempt=bar.update)
    return summarise(attempts, episodes, grasps, wall_time=time.perf_counter() - start, physics_time=physics,
                     workers=workers if parallel else 1)


def summarise(
    attempts: Sequence[Attempt], episodes: int, grasps: int, *, wall_time: float, physics_time: float, workers: int
) -> EvalResult:
    """The evaluation figures of ``episodes`` consecutive blocks of ``grasps`` attempts."""
    n = max(1, len(attempts))
    blocks = [attempts[e * grasps : (e + 1) * grasps] for e in range(episodes)]

    def per_episode(key: str) -> list[float]:
        return [sum(getattr(a, key) for a in block) for block in blocks]

    sums = per_episode("reward")
    grasped = sum(a.grasped for a in attempts)
    return EvalResult(
        avg_reward=float(np.mean(sums)),
        std_reward=float(np.std(sums)),
        success_rate=sum(a.success for a in attempts) / n,
        lift_rate=sum(a.lifted for a in attempts) / n,
        task_reward=float(np.mean(per_episode("task"))),
        design_cost=float(np.mean(per_episode("design"))),
        action_cost=float(np.mean(per_episode("action"))),
        damage_rate=sum(a.damaged for a in attempts) / n,
        slip_rate=sum(a.slipped for a in attempts) / max(1, grasped),
        peak_force=sum(a.peak_force for a in attempts) / n,
        episode_rewards=sums,
        steps=sum(a.steps for a in attempts),
        wall_time=wall_time,
        physics_time=physics_time,
        workers=workers,
        grasps=grasps,
    )
