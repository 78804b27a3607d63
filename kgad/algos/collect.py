"""How every learner collects experience: a TorchRL collector over one or several worker processes.

With ``workers == 1`` a ``Collector`` steps the environment in this process. With ``workers > 1`` a
``MultiSyncCollector`` runs that many processes, each with its own environment and its own copy
of the collection policy, each collecting ``frames_per_batch / workers`` frames of every batch;
the learner updates between batches, and the new weights reach the workers before the next one
(``update_policy_weights_``). The per-step cost of the TorchRL glue (GymWrapper, TensorDict
steps, the policy call) is then paid on several cores at once.

The *collection policy* only samples actions, from the same network as the learner's actor, with
a single module call per step (no distribution object, no log-probability): :class:`TanhSample` for a
tanh-Gaussian actor (PPO, SAC), :class:`NoisyAction` for a deterministic one (TD3, DDPG). PPO
computes the log-probabilities of the collected actions once per batch with its actor.

The physics time of the collected frames comes from the workers' environments: the training env's
cumulative seconds inside stepSimulation, added to its info by :class:`PhysicsInfo` and read into
the TensorDict: :class:`PhysicsClock` turns it into seconds per batch. The training env's
``info["success"]`` is read too (episode success rates while training).
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import gymnasium as gym
import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.collectors import Collector, MultiSyncCollector
from torchrl.data import Composite, Unbounded
from torchrl.envs import EnvBase, GymWrapper, RewardSum, TransformedEnv
from torchrl.envs.gym_like import BaseInfoDictReader

from kgad.algos.hyperparams import check_workers

#: The training env's info keys read into the collected data: cumulative physics seconds, success.
PHYSICS_KEY, SUCCESS_KEY = "physics_time", "success"


class InfoReader(BaseInfoDictReader):
    """Reads ``info["physics_time"]`` (float64 seconds) and ``info["success"]`` (bool) into the
    step's TensorDict; a key the env does not report reads as 0 / False."""

    def __init__(self) -> None:
        self._spec = Composite({PHYSICS_KEY: Unbounded((), dtype=torch.float64),
                                SUCCESS_KEY: Unbounded((), dtype=torch.bool)}, shape=[])

    def __call__(self, info_dict: dict[str, Any], tensordict: TensorDictBase) -> TensorDictBase:
        tensordict.set(PHYSICS_KEY, torch.tensor(float(info_dict.get(PHYSICS_KEY, 0.0)), dtype=torch.float64))
        tensordict.set(SUCCESS_KEY, torch.tensor(bool(info_dict.get(SUCCESS_KEY, False))))
        return tensordict

    @property
    def info_spec(self) -> Composite:
        return self._spec


class PhysicsInfo(gym.Wrapper):
    """Adds the env's cumulative physics seconds (``env.unwrapped.physics_time``, 0 if it has none)
    to every step's and reset's info as ``physics_time``. Only the training path adds it: a
    wall-clock reading in the env's own info would make equal seeds give unequal infos."""

    def reset(self, **kwargs: Any):
        obs, info = self.env.reset(**kwargs)
        return obs, {**info, PHYSICS_KEY: self._clock()}

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, terminated, truncated, {**info, PHYSICS_KEY: self._clock()}

    def _clock(self) -> float:
        return float(getattr(self.env.unwrapped, "physics_time", 0.0))


class TorchRLEnv:
    """A picklable factory of the TorchRL view of ``make_env()`` (workers build their own): a
    GymWrapper of :class:`PhysicsInfo` reading ``info["physics_time"]`` and ``info["success"]``,
    with episode returns summed (``episode_reward``)."""

    def __init__(self, make_env: Callable[[], gym.Env]) -> None:
        self.make_env = make_env

    def __call__(self) -> TransformedEnv:
        env = GymWrapper(PhysicsInfo(self.make_env()), device="cpu")
        env.set_info_dict_reader(InfoReader())
        return TransformedEnv(env, RewardSum())


class TanhSample(nn.Module):
    """``observation -> action``: a sample of the tanh-Gaussian actor whose ``net`` outputs
    ``(loc, scale)`` (:func:`kgad.algos.ppo.build_actor`), squashed by the distribution's own
    transforms (TorchRL's safe tanh), the same operations as the actor's sampling."""

    def __init__(self, net: nn.Module, transforms: list) -> None:
        super().__init__()
        self.net = net
        self.transforms = transforms

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        loc, scale = self.net(observation)
        action = loc + scale * torch.randn_like(loc)
        for t in self.transforms:
            action = t(action)
        return action


class NoisyAction(nn.Module):
    """``observation -> clamp(actor(observation) + N(0, sigma^2), -1, 1)``: a deterministic actor
    explored by additive Gaussian noise of constant ``sigma`` (TD3, DDPG)."""

    def __init__(self, net: nn.Module, sigma: float) -> None:
        super().__init__()
        self.net = net
        self.sigma = sigma

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        action = self.net(observation)
        return (action + self.sigma * torch.randn_like(action)).clamp(-1.0, 1.0)


def collection_policy(sampler: nn.Module) -> TensorDictModule:
    """The collector's policy: ``sampler`` between the ``observation`` and ``action`` keys."""
    return TensorDictModule(sampler, in_keys=["observation"], out_keys=["action"])


#: Start methods of the standard library's multiprocessing (TorchRL's workers need one of them).
STANDARD_START_METHODS = ("spawn", "fork", "forkserver")


def standard_start_method() -> None:
    """Inside a worker of joblib's loky launcher, multiprocessing's default start method is
    loky's own, whose process class TorchRL's worker processes are not: they fail to start
    (``'_ProcessNoWarn' object has no attribute 'env'``). Set it back to spawn there; elsewhere
    leave it."""
    if multiprocessing.get_start_method(allow_none=True) not in (None, *STANDARD_START_METHODS):
        multiprocessing.set_start_method("spawn", force=True)


def make_collector(
    env_factory: TorchRLEnv,
    policy: TensorDictModule,
    *,
    workers: int,
    frames_per_batch: int,
    total_frames: int,
    seed: int,
    init_random_frames: int = 0,
    env: EnvBase | None = None,
) -> Collector | MultiSyncCollector:
    """A collector of ``total_frames`` in batches of ``frames_per_batch``, in this process or in
    ``workers`` processes, its envs seeded from ``seed`` (TorchRL's seed chain: each worker's env
    from the one before) and reset after seeding, so the same seed replays the same frames; every
    worker runs one torch thread, this process keeps its own. ``env``, one env the caller already
    built from ``env_factory``, is stepped by a one-worker collector and closed otherwise."""
    check_workers(frames_per_batch, workers)
    common = dict(frames_per_batch=frames_per_batch, total_frames=total_frames, device="cpu",
                  init_random_frames=init_random_frames or None, trust_policy=True,
                  auto_register_policy_transforms=False)
    collector: Collector | MultiSyncCollector
    if workers == 1:
        collector = Collector(env if env is not None else env_factory, policy, track_traj_ids=False, **common)
    else:
        if env is not None:
            env.close()
        standard_start_method()
        collector = MultiSyncCollector([env_factory] * workers, policy, cat_results="stack",
                                       num_threads=torch.get_num_threads(), num_sub_threads=1, **common)
    collector.set_seed(seed)
    collector.reset()  # the collector reset its env when it was built, before the seed: start over
    return collector


@contextmanager
def running(collector: Collector | MultiSyncCollector) -> Iterator[None]:
    """Shut the collector (and its worker processes) down when the block ends, also on an error,
    and its weight-sync schemes with it: ``MultiSyncCollector.shutdown`` leaves them to their
    ``__del__``, which starts a queue's feeder thread; when a signal's traceback keeps the
    collector alive until the interpreter exits, that thread never starts and the process hangs."""
    try:
        yield
    finally:
        collector.shutdown()
        for scheme in (getattr(collector, "_weight_sync_schemes", None) or {}).values():
            scheme.shutdown()  # idempotent: the scheme's own __del__ then does nothing


class PhysicsClock:
    """Seconds of physics in each collected batch, from the workers' cumulative ``physics_time``:
    per worker (a row of the batch), its last value minus its last value of the batch before (for
    the first batch, its value at the first observation)."""

    def __init__(self) -> None:
        self.last: torch.Tensor | None = None

    def batch(self, data: TensorDict) -> float:
        if PHYSICS_KEY not in data.keys():
            return 0.0
        rows = data.reshape(-1, data.shape[-1]) if data.ndim > 1 else data.unsqueeze(0)
        end = rows["next", PHYSICS_KEY][:, -1]
        start = rows[PHYSICS_KEY][:, 0] if self.last is None else self.last
        self.last = end.clone()
        return float((end - start).sum())
