"""SAC, TD3 and DDPG on TorchRL's own losses, one update loop for the three.

The loop, top to bottom: a ``Collector`` steps the environment with the exploration policy
(uniform random actions for the first ``init_random_frames``), every batch goes into a uniform
replay buffer (TorchRL's C++ extension does not load against torch 2.13.0, so there is no
prioritized replay), and ``utd_ratio`` gradient steps per collected frame follow: the critic on
its loss, the actor on its own (TD3: every ``policy_delay`` critic steps), SAC's temperature on
its loss, then the target networks by Polyak averaging (``SoftUpdate``, tau).

The policy interface is the one PPO has: an actor that maps ``"observation"`` to ``"action"`` in
[-1, 1]^act_dim. SAC's actor is the tanh-Gaussian of :func:`kgad.algos.ppo.build_actor` (its
deterministic action is the tanh of its mean); TD3's and DDPG's is a deterministic MLP, explored
with additive Gaussian noise (:class:`kgad.algos.collect.NoisyAction`), its output kept in bounds by
a tanh (``algo.actor_bound=tanh``, the default) or by inverted gradients (``invert``). With a tanh
the actor of a grasp attempt's choices ran onto the bounds within its first updates and stayed
there (``train/actor_saturation``, ``train/actor_action_<k>``); with inverted gradients it moved
between the bounds, at the same reward (docs/results.md, experiment=skill_actor_bound).
Collection, in one or several worker processes, is :mod:`kgad.algos.collect`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.data import LazyTensorStorage, RandomSampler, ReplayBuffer
from torchrl.modules import MLP, ValueOperator
from torchrl.objectives import DDPGLoss, SACLoss, SoftUpdate, TD3Loss

from kgad.algos.collect import NoisyAction, PhysicsClock, collection_policy, make_collector, running
from kgad.algos.hyperparams import ACTOR_BOUNDS, OFF_POLICY, OffPolicyConfig
from kgad.algos.ppo import TrainResult, build_actor, small_output, tanh_sampler, training_bar, training_env

#: |action| above this is at a bound (train/actor_saturation); a tanh's gradient vanishes there
SATURATED = 0.999


class _InvertedGradients(torch.autograd.Function):
    """Forward: ``x`` clamped to [-1, 1]. Backward: the gradient scaled by the room left towards
    the bound the descent step points at, ``(1 - x) / 2`` up and ``(x + 1) / 2`` down, so it
    shrinks near a bound and reverses beyond it (the inverting gradients of Hausknecht & Stone,
    "Deep reinforcement learning in parameterized action space", ICLR 2016)."""

    @staticmethod
    def forward(ctx: Any, x: torch.Tensor) -> torch.Tensor:
        ctx.save_for_backward(x)
        return x.clamp(-1.0, 1.0)

    @staticmethod
    def backward(ctx: Any, grad: torch.Tensor) -> torch.Tensor:
        (x,) = ctx.saved_tensors
        up = grad < 0  # a descent step (-grad) raises x
        return grad * torch.where(up, (1.0 - x) / 2.0, (x + 1.0) / 2.0)


class InvertedBound(nn.Module):
    """The actor's output layer of ``actor_bound=invert`` (:class:`_InvertedGradients`)."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return _InvertedGradients.apply(x)


def actor_stats(net: nn.Module, observation: torch.Tensor) -> dict[str, float]:
    """A deterministic actor on ``observation``: ``actor_saturation``, the share of its action
    components at a bound, and ``actor_action_<k>``, each component's mean (which bound, and
    where it settles)."""
    with torch.no_grad():
        action = net(observation)
        action = action.reshape(-1, action.shape[-1])
    out = {"actor_saturation": float((action.abs() > SATURATED).float().mean())}
    out.update({f"actor_action_{k}": float(v) for k, v in enumerate(action.mean(0))})
    return out


def deterministic_actor(obs_dim: int, act_dim: int, hidden: list[int], bound: str = "tanh") -> TensorDictModule:
    """``observation -> action`` in [-1, 1] (TD3, DDPG): an MLP starting near 0
    (:func:`kgad.algos.ppo.small_output`) with the output layer ``bound`` names
    (:data:`kgad.algos.hyperparams.ACTOR_BOUNDS`)."""
    if bound not in ACTOR_BOUNDS:
        raise ValueError(f"algo.actor_bound={bound!r} is not allowed: it must be one of {', '.join(ACTOR_BOUNDS)}")
    net = nn.Sequential(
        small_output(MLP(in_features=obs_dim, out_features=act_dim, num_cells=list(hidden), activation_class=nn.ReLU)),
        InvertedBound() if bound == "invert" else nn.Tanh(),
    )
    return TensorDictModule(net, in_keys=["observation"], out_keys=["action"])


def q_network(obs_dim: int, act_dim: int, hidden: list[int]) -> ValueOperator:
    """``(observation, action) -> state_action_value``."""
    net = MLP(in_features=obs_dim + act_dim, out_features=1, num_cells=list(hidden), activation_class=nn.ReLU)
    return ValueOperator(net, in_keys=["observation", "action"])


def train_offpolicy(
    make_env: Callable[[], gym.Env],
    cfg: OffPolicyConfig,
    *,
    total_frames: int,
    frames_per_batch: int,
    seed: int,
    workers: int = 1,
    progress: bool = True,
    on_batch: Callable[[TrainResult], None] | None = None,
) -> TrainResult:
    """Train ``cfg.name`` (sac, td3 or ddpg) on ``make_env()`` for ``total_frames`` steps collected
    by ``workers`` processes (call it through :func:`kgad.algos.train`, which also sets the torch
    threads)."""
    if cfg.name not in OFF_POLICY:
        raise ValueError(f"algo.name={cfg.name!r} is not an off-policy algorithm; allowed: {', '.join(OFF_POLICY)}")
    start = time.perf_counter()  # the training's wall time includes building envs and workers
    factory, env = training_env(make_env, seed)
    obs_dim = env.observation_spec["observation"].shape[-1]
    act_dim = env.action_spec.shape[-1]
    hidden = list(cfg.hidden_sizes)
    qvalue = q_network(obs_dim, act_dim, hidden)

    # -- the actor, the exploration (collection) policy and the loss of each algorithm ---------
    loss: SACLoss | TD3Loss | DDPGLoss
    if cfg.name == "sac":
        actor = build_actor(obs_dim, act_dim, hidden, env.action_spec)
        sampler: nn.Module = tanh_sampler(actor)  # it explores by sampling
        loss = SACLoss(actor, qvalue, num_qvalue_nets=2, action_spec=env.action_spec, alpha_init=cfg.alpha_init,
                       loss_function="l2", delay_qvalue=True)
    else:
        actor = deterministic_actor(obs_dim, act_dim, hidden, cfg.actor_bound)
        sampler = NoisyAction(actor.module, cfg.exploration_sigma)
        if cfg.name == "td3":
            loss = TD3Loss(actor, qvalue, action_spec=env.action_spec, num_qvalue_nets=2,
                           policy_noise=cfg.policy_noise, noise_clip=cfg.noise_clip, loss_function="l2")
        else:
            loss = DDPGLoss(actor, qvalue, loss_function="l2", delay_actor=True, delay_value=True)
    with torch.no_grad():  # initialise lazy shapes
        loss(env.rollout(3, collection_policy(sampler)))
    loss.make_value_estimator(gamma=cfg.gamma)
    target = SoftUpdate(loss, tau=cfg.tau)
    critic_key = "loss_value" if cfg.name == "ddpg" else "loss_qvalue"
    # the losses keep their own (functional, for twin critics stacked) copies of the parameters:
    # the optimisers must step those, not the modules' originals
    critic_group = loss.value_network_params if cfg.name == "ddpg" else loss.qvalue_network_params
    critic_params = list(critic_group.flatten_keys().values())
    actor_params = list(loss.actor_network_params.flatten_keys().values())
    actor_optim = torch.optim.Adam(actor_params, lr=cfg.lr_actor)
    critic_optim = torch.optim.Adam(critic_params, lr=cfg.lr_critic)
    alpha_optim = torch.optim.Adam([loss.log_alpha], lr=cfg.lr_alpha) if cfg.name == "sac" else None

    buffer = ReplayBuffer(
        storage=LazyTensorStorage(cfg.buffer_size), sampler=RandomSampler(), batch_size=cfg.batch_size
    )
    collector = make_collector(factory, collection_policy(sampler), workers=workers, frames_per_batch=frames_per_batch,
                               total_frames=total_frames, seed=seed, init_random_frames=cfg.init_random_frames, env=env)

    result, clock = TrainResult(actor=actor), PhysicsClock()  # type: ignore[arg-type]
    if on_batch is not None:  # at 0 frames: the untrained policy (a learning curve's first point)
        on_batch(result)
    bar = training_bar(cfg.name, total_frames, progress)
    tic = time.perf_counter()
    with running(collector):  # the workers stop whatever happens
        for data in collector:
            collected = time.perf_counter()
            result.collect_time += collected - tic
            result.record_batch(data, clock)
            buffer.extend(data.reshape(-1))

            # --- updates: utd_ratio gradient steps per collected frame, once the buffer can fill a batch
            stats: dict[str, float] = {}
            if len(buffer) >= max(cfg.batch_size, cfg.init_random_frames):
                for _ in range(max(1, round(cfg.utd_ratio * data.numel()))):
                    sample = buffer.sample()
                    losses = loss(sample)
                    # each loss reaches only its own parameters (the actor's sees detached critics, the
                    # critic's target is computed without gradients), so one backward serves all three
                    total = losses[critic_key] + losses["loss_actor"]
                    if alpha_optim is not None:
                        total = total + losses["loss_alpha"]
                    for optim in (critic_optim, actor_optim, alpha_optim):
                        if optim is not None:
                            optim.zero_grad()
                    total.backward()
                    critic_optim.step()
                    result.gradient_steps += 1
                    if cfg.name != "td3" or result.gradient_steps % cfg.policy_delay == 0:  # TD3 delays the actor
                        actor_optim.step()
                    if alpha_optim is not None:
                        alpha_optim.step()
                        stats["alpha"] = float(loss.log_alpha.exp().item())
                    stats["loss_actor"] = losses["loss_actor"].item()
                    stats["loss_critic"] = losses[critic_key].item()
                    target.step()
                if cfg.name != "sac":
                    stats.update(actor_stats(actor.module, sample["observation"]))
            collector.update_policy_weights_()
            tic = result.end_batch(stats, collected, on_batch, bar)
    bar.close()
    result.wall_time = time.perf_counter() - start
    return result
