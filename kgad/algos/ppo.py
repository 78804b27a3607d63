"""PPO with TorchRL: ClipPPOLoss, GAE and a Collector, in one update loop readable top to bottom."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import torch
from tensordict import TensorDict
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.data.replay_buffers.samplers import SamplerWithoutReplacement
from torchrl.envs import EnvBase
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from kgad.algos.collect import (
    SUCCESS_KEY,
    PhysicsClock,
    TanhSample,
    TorchRLEnv,
    collection_policy,
    make_collector,
    running,
)
from kgad.algos.hyperparams import PPOConfig
from kgad.algos.normalize import ObsNorm
from kgad.tracking.contract import RUN


@dataclass
class TrainResult:
    """What training hands back: the policy, its learning curves and where the time went."""

    actor: ProbabilisticActor
    curves: dict[str, list[tuple[int, float]]] = field(default_factory=dict)  #: name -> [(frames, value)].
    frames: int = 0  #: environment steps collected.
    gradient_steps: int = 0  #: optimiser steps taken.
    wall_time: float = 0.0  #: seconds, the whole training.
    collect_time: float = 0.0  #: seconds spent collecting (env + policy inference + TorchRL glue).
    learn_time: float = 0.0  #: seconds spent in advantage estimation and gradient steps.
    physics_time: float = 0.0  #: seconds inside PyBullet's stepSimulation during training, summed over workers.

    def add(self, name: str, frames: int, value: float) -> None:
        self.curves.setdefault(name, []).append((frames, float(value)))

    def record_batch(self, data: TensorDict, clock: PhysicsClock) -> None:
        """Count a collected batch, its physics time, and add its learning curves (mean step
        reward; the mean return and the success rate of the episodes that ended in it)."""
        self.frames += data.numel()
        self.physics_time += clock.batch(data)
        self.add(RUN.step_reward, self.frames, data["next", "reward"].mean().item())
        done = data["next", "done"].squeeze(-1)
        if done.any():
            self.add(RUN.episode_return, self.frames, data["next", "episode_reward"][done].mean().item())
            if SUCCESS_KEY in data["next"].keys():
                self.add(RUN.train_success_rate, self.frames, data["next", SUCCESS_KEY][done].float().mean().item())

    def record_stats(self, stats: dict[str, float]) -> None:
        """Add a batch's loss statistics as ``train/<name>`` curves."""
        for key, value in stats.items():
            self.add(RUN.train(key), self.frames, value)

    def end_batch(
        self, stats: dict[str, float], collected: float, on_batch: Callable[[TrainResult], None] | None,
        bar: Any,
    ) -> float:
        """Close a batch: its loss curves, the learning time since ``collected``, the ``on_batch``
        hook (not counted as learning), the progress ``bar`` (:func:`training_bar`) moved on;
        returns the time the next collection starts."""
        self.record_stats(stats)
        self.learn_time += time.perf_counter() - collected
        if on_batch is not None:  # e.g. an evaluation every N frames
            on_batch(self)
        ret = self.curves.get(RUN.episode_return, [(0, float("nan"))])[-1][1]
        bar.set_postfix_str(f"episode return {ret:.2f}", refresh=False)
        bar.update(self.frames - bar.n)
        return time.perf_counter()


def training_bar(label: str, total_frames: int, progress: bool) -> Any:
    """The training's progress bar (:func:`kgad.algos.evaluation.progress_bar`): steps (grasp
    attempts with env=skill) collected, their rate and the ETA, the last episode return; silent
    unless ``progress``."""
    from kgad.algos.evaluation import progress_bar

    return progress_bar(f"train {label}" if progress else None, total_frames, unit="step", leave=True)


def training_env(make_env: Callable[[], gym.Env], seed: int) -> tuple[TorchRLEnv, EnvBase]:
    """``(the picklable factory of the TorchRL env, one such env here for the specs)``; torch
    seeded."""
    torch.manual_seed(seed)
    factory = TorchRLEnv(make_env)
    return factory, factory()


def tanh_sampler(actor: ProbabilisticActor) -> TanhSample:
    """The collection sampler of a :func:`build_actor` actor: its network, its distribution's
    transforms."""
    head = actor.module[1]  # type: ignore[index]
    probe = head.distribution_class(loc=torch.zeros(1), scale=torch.ones(1), **head.distribution_kwargs)
    return TanhSample(actor.module[0].module, list(probe.transforms))  # type: ignore[index]


#: The actors' output layers start with their weights scaled by this and zero biases: the
#: initial action is near zero (a correction of zero under the action_prior mechanism, where the
#: policy starts as the base controller), as in common PPO practice (a 0.01-gain policy head).
OUTPUT_INIT_SCALE = 0.01


def small_output(mlp: nn.Module) -> nn.Module:
    """``mlp`` with its last linear layer scaled by :data:`OUTPUT_INIT_SCALE` (biases zero)."""
    last = [m for m in mlp.modules() if isinstance(m, nn.Linear)][-1]
    with torch.no_grad():
        last.weight.mul_(OUTPUT_INIT_SCALE)
        last.bias.zero_()
    return mlp


def build_actor(
    obs_dim: int, act_dim: int, hidden: list[int], action_spec: object, norm: ObsNorm | None = None,
    init_std: float = 1.0,
) -> ProbabilisticActor:
    """A tanh-squashed Gaussian policy over the bounded actions [-1, 1]; it starts with mean
    action near 0 (:func:`small_output`) and a pre-tanh standard deviation near ``init_std``.
    ``norm``: an observation normalisation applied first."""
    if not init_std > 0:
        raise ValueError(f"algo.init_std={init_std!r} is not allowed: it must be positive")
    mlp = small_output(
        MLP(in_features=obs_dim, out_features=2 * act_dim, num_cells=list(hidden), activation_class=nn.Tanh)
    )
    extractor = NormalParamExtractor()  # scale = softplus(x + b), b such that x = 0 gives 1
    with torch.no_grad():  # the scale half's bias: softplus(bias + b) = init_std
        b = math.log(math.expm1(1.0))
        [m for m in mlp.modules() if isinstance(m, nn.Linear)][-1].bias[act_dim:] = math.log(math.expm1(init_std)) - b
    net = nn.Sequential(*([norm] if norm is not None else []), mlp, extractor)
    module = TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"])
    return ProbabilisticActor(
        module,
        spec=action_spec,
        in_keys=["loc", "scale"],
        distribution_class=TanhNormal,
        distribution_kwargs={"low": -1.0, "high": 1.0},
        return_log_prob=True,
    )


#: ClipPPOLoss's outputs logged per batch as ``train/<name>``, each the mean over the batch's
#: gradient steps: the losses, the share of ratios clipped, the approximate KL from the behaviour
#: policy, the policy's entropy and the critic's explained variance (an update that moves the
#: policy too far shows as a jump in clip_fraction and kl_approx).
DIAGNOSTICS: tuple[str, ...] = ("loss_objective", "loss_critic", "loss_entropy", "clip_fraction", "kl_approx",
                                "entropy", "explained_variance")


def annealed_lr(cfg: PPOConfig, update: int, updates: int) -> float:
    """The learning rate of update ``update`` (0-based) of ``updates``: ``cfg.lr``, or with
    ``cfg.anneal_lr`` the linear schedule from ``cfg.lr`` down to ``cfg.lr / updates``."""
    return cfg.lr * (1.0 - update / updates) if cfg.anneal_lr else cfg.lr


def train_ppo(
    make_env: Callable[[], gym.Env],
    cfg: PPOConfig,
    *,
    total_frames: int,
    frames_per_batch: int,
    seed: int,
    workers: int = 1,
    progress: bool = True,
    on_batch: Callable[[TrainResult], None] | None = None,
) -> TrainResult:
    """Train a PPO policy on ``make_env()`` for ``total_frames`` environment steps, collected by
    ``workers`` processes (call it through :func:`kgad.algos.train`, which also sets the torch
    threads)."""
    start = time.perf_counter()  # the training's wall time includes building envs and workers
    factory, env = training_env(make_env, seed)
    obs_dim = env.observation_spec["observation"].shape[-1]
    act_dim = env.action_spec.shape[-1]

    norm = ObsNorm(obs_dim) if cfg.obs_norm else None  # one set of statistics for actor and critic
    actor = build_actor(obs_dim, act_dim, list(cfg.hidden_sizes), env.action_spec, norm, cfg.init_std)
    critic = ValueOperator(
        nn.Sequential(
            *([norm] if norm is not None else []),
            MLP(in_features=obs_dim, out_features=1, num_cells=list(cfg.hidden_sizes), activation_class=nn.Tanh),
        ),
        in_keys=["observation"],
    )
    with torch.no_grad():  # initialise lazy shapes
        actor(env.reset())
    advantage = GAE(gamma=cfg.gamma, lmbda=cfg.gae_lambda, value_network=critic,
                    average_gae=cfg.normalize_advantage)
    loss_module = ClipPPOLoss(
        actor_network=actor,
        critic_network=critic,
        clip_epsilon=cfg.clip_epsilon,
        entropy_bonus=cfg.entropy_coef > 0,
        entropy_coeff=cfg.entropy_coef,
        critic_coeff=cfg.critic_coef,
        loss_critic_type="smooth_l1",
    )
    optim = torch.optim.Adam(loss_module.parameters(), lr=cfg.lr)
    buffer = ReplayBuffer(
        storage=LazyTensorStorage(frames_per_batch),
        sampler=SamplerWithoutReplacement(),
        batch_size=cfg.minibatch_size,
    )
    collector = make_collector(factory, collection_policy(tanh_sampler(actor)), workers=workers,
                               frames_per_batch=frames_per_batch, total_frames=total_frames, seed=seed, env=env)
    log_prob_key = loss_module.tensor_keys.sample_log_prob

    result, clock = TrainResult(actor=actor), PhysicsClock()
    if on_batch is not None:  # at 0 frames: the untrained policy (a learning curve's first point)
        on_batch(result)
    bar = training_bar("ppo", total_frames, progress)
    tic = time.perf_counter()
    n_minibatches = max(1, frames_per_batch // cfg.minibatch_size)
    updates = -(-total_frames // frames_per_batch)  # the collector's batches, the last one included
    with running(collector):  # the workers stop whatever happens
        for update, data in enumerate(collector):
            collected = time.perf_counter()
            result.collect_time += collected - tic
            result.record_batch(data, clock)
            if norm is not None:  # the batch's observations join the statistics, frozen until the next batch
                norm.update(data["observation"])

            # --- PPO update: the behaviour policy's log-probabilities of the collected actions (one
            # batched call), advantages recomputed each epoch, minibatches without replacement
            stats: dict[str, float] = {"lr": annealed_lr(cfg, update, updates)}
            sums: dict[str, float] = {}  # DIAGNOSTICS summed over the batch's gradient steps
            for group in optim.param_groups:
                group["lr"] = stats["lr"]
            with torch.no_grad():
                data[log_prob_key] = actor.get_dist(data).log_prob(data["action"])
            steps = epochs = 0
            for _ in range(cfg.num_epochs):
                with torch.no_grad():
                    advantage(data)
                buffer.extend(data.reshape(-1))
                epoch_kl = 0.0
                for _ in range(n_minibatches):
                    batch = buffer.sample()
                    losses = loss_module(batch)
                    loss = losses["loss_objective"] + losses["loss_critic"] + losses.get("loss_entropy", 0.0)
                    optim.zero_grad()
                    loss.backward()
                    nn.utils.clip_grad_norm_(loss_module.parameters(), cfg.max_grad_norm)
                    optim.step()
                    result.gradient_steps += 1
                    steps += 1
                    epoch_kl += losses["kl_approx"].item()
                    for key in DIAGNOSTICS:
                        if key in losses.keys():
                            sums[key] = sums.get(key, 0.0) + losses[key].item()
                epochs += 1
                if cfg.target_kl is not None and epoch_kl / n_minibatches > cfg.target_kl:
                    break  # this batch moved the policy far enough: the next batch goes on from here
            stats |= {key: total / steps for key, total in sums.items()}
            stats["epochs"] = float(epochs)
            collector.update_policy_weights_()
            tic = result.end_batch(stats, collected, on_batch, bar)
    bar.close()
    result.wall_time = time.perf_counter() - start
    return result

