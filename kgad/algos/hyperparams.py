"""The learners' hyperparameters: one dataclass per learner family (the schemas of ``conf/algo/``).

Registered by :mod:`kgad.pipeline.config`. Pure Python: importing this imports neither torch nor
pybullet. Every field is documented where it is declared.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from omegaconf import MISSING

#: The off-policy algorithms (kgad.algos.offpolicy).
OFF_POLICY: tuple[str, ...] = ("sac", "td3", "ddpg")
#: Every learner ``algo=`` names.
LEARNERS: tuple[str, ...] = ("ppo", *OFF_POLICY)


@dataclass
class PPOConfig:
    """Proximal Policy Optimization (clipped objective, GAE). Defaults per paper section 3.5.1."""

    name: str = "ppo"  #: algorithm name (tag `algo`).
    lr: float = 0.005  #: Adam learning rate (the paper's 0.5%).
    #: anneal the learning rate linearly from ``lr`` at the first update to ``lr / updates`` at the
    #: last (cleanrl's and the PPO paper's Atari schedule; the paper gives a constant rate): late
    #: updates then take smaller steps. experiment=skill_anneal_lr tries it where a constant rate
    #: lost a learned grasp in the last updates (the egg's off arm, seed 3).
    anneal_lr: bool = False
    #: stop an update's epochs early once an epoch's mean approximate KL from the behaviour policy
    #: exceeds this (cleanrl's and Stable-Baselines3's ``target_kl``; e.g. 0.02), or null to run
    #: every epoch (the paper's PPO). Where one update moved the policy by whole regions (the
    #: egg's off arm: KL 0.16 in the first updates, 2.5-8.6 in some later ones at budget=paper,
    #: each followed by a dip in success) it bounds how far one batch can move it.
    target_kl: float | None = None
    minibatch_size: int = 256  #: transitions per gradient step (the paper's 256; one larger than the batch takes the whole batch).
    num_epochs: int = 4  #: passes over each collected batch.
    gamma: float = 0.99  #: discount factor.
    gae_lambda: float = 0.95  #: GAE lambda.
    #: normalise each batch's advantages to zero mean and unit variance (TorchRL's GAE
    #: ``average_gae``; common PPO practice, not the paper's). Off by default: where nearly every
    #: attempt succeeds it blows the cost terms' small spread up to unit scale, and the cube's
    #: `kg_prior=off` arm collapsed from 100% to 0% in one update with it; without it the same cell
    #: learned and held (docs/results.md, experiment skill_arms).
    normalize_advantage: bool = False
    clip_epsilon: float = 0.2  #: PPO ratio clipping range.
    entropy_coef: float = 1.0e-3  #: entropy bonus coefficient.
    critic_coef: float = 0.5  #: value-loss coefficient.
    max_grad_norm: float = 0.5  #: gradient-norm clip.
    hidden_sizes: list[int] = field(default_factory=lambda: [64, 64])  #: MLP widths of actor and critic.
    #: normalise the observations by their running mean and variance (kgad.algos.normalize;
    #: SB3's VecNormalize); not in the paper.
    obs_norm: bool = False
    #: the policy's initial standard deviation before the tanh squashing (its mean starts at 0).
    #: Ours, not the paper's: small, so a base controller's corrections (action_prior) start gentle
    #: and exploration does not shake a held object loose. Plain PPO's baseline search varies it.
    init_std: float = 0.3
    #: intra-op torch threads while training (1: small networks are fastest on one thread, see
    #: kgad.algos.runtime.torch_threads; not a paper hyperparameter).
    torch_threads: int = 1


@dataclass
class OffPolicyConfig:
    """SAC, TD3 and DDPG (TorchRL SACLoss, TD3Loss, DDPGLoss; kgad.algos.offpolicy). The paper gives
    PPO's hyperparameters only (its section 3.5.1: learning rate 0.5%, batch 256); these defaults
    are ours, from the algorithms' original papers, and are documented per option in conf/algo/."""

    name: str = MISSING  #: sac, td3 or ddpg (tag `algo`).
    lr_actor: float = 3.0e-4  #: Adam learning rate of the actor.
    lr_critic: float = 3.0e-4  #: Adam learning rate of the critic(s).
    lr_alpha: float = 3.0e-4  #: Adam learning rate of SAC's temperature (SAC only).
    alpha_init: float = 1.0  #: SAC's initial temperature (target entropy: -act_dim).
    gamma: float = 0.99  #: discount factor.
    tau: float = 0.005  #: Polyak factor of the target networks (per gradient step).
    batch_size: int = 256  #: transitions per gradient step (the paper's 256).
    buffer_size: int = 100_000  #: replay capacity (uniform sampling; no prioritized replay on torch 2.13.0).
    init_random_frames: int = 1000  #: frames of uniform random actions before learning starts.
    utd_ratio: float = 1.0  #: gradient steps per collected frame (update-to-data ratio).
    exploration_sigma: float = 0.1  #: std of the additive Gaussian exploration noise (TD3, DDPG).
    policy_noise: float = 0.2  #: TD3's target-policy smoothing noise std.
    noise_clip: float = 0.5  #: TD3's clip of that noise.
    policy_delay: int = 2  #: TD3's critic steps per actor step.
    #: how TD3's and DDPG's deterministic actor keeps its action in [-1, 1] (SAC: its tanh-Gaussian):
    #: ``tanh``, a tanh output (the algorithms' reference code), whose gradient vanishes at the
    #: bounds, so an actor there can stay for good (train/actor_saturation); ``invert``, a linear
    #: output clamped to the bounds whose gradient is scaled by the room left towards the bound it
    #: points at and reversed beyond it (Hausknecht & Stone 2016's inverting gradients, for
    #: bounded parameterized actions). experiment=skill_actor_bound compares them.
    actor_bound: str = "tanh"
    #: MLP widths of actor and critics (PPO's, so the learners compare on one network size).
    hidden_sizes: list[int] = field(default_factory=lambda: [64, 64])
    torch_threads: int = 1  #: intra-op torch threads while training (kgad.algos.runtime.torch_threads).


#: The ways a deterministic actor keeps its action in bounds (OffPolicyConfig.actor_bound).
ACTOR_BOUNDS = ("invert", "tanh")


def check_workers(frames_per_batch: int, workers: int) -> None:
    """Refuse a collection that cannot split a batch evenly among its worker processes."""
    if workers < 1:
        raise ValueError(f"budget.train_workers={workers!r} is not allowed: it must be an integer >= 1")
    if frames_per_batch % workers:
        raise ValueError(f"budget.frames_per_batch={frames_per_batch!r} is not allowed: it must be a multiple of "
                         f"budget.train_workers={workers} (each collects an equal share)")


def _bad(key: str, value: object, allowed: str) -> ValueError:
    return ValueError(f"algo.{key}={value!r} is not allowed: {allowed}")


def _number(value: object) -> float:
    """``value`` as a float; NaN for what is not a number (so every range check refuses it)."""
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return float("nan")


#: Each learner's numeric hyperparameters and their allowed ranges: (low, high, low open, high open).
_RANGES: dict[str, tuple[float, float, bool, bool]] = {
    "lr": (0.0, 1.0, True, False), "lr_actor": (0.0, 1.0, True, False), "lr_critic": (0.0, 1.0, True, False),
    "lr_alpha": (0.0, 1.0, True, False), "alpha_init": (0.0, math.inf, True, True),
    "gamma": (0.0, 1.0, True, False), "gae_lambda": (0.0, 1.0, False, False), "tau": (0.0, 1.0, True, False),
    "clip_epsilon": (0.0, 1.0, True, False), "entropy_coef": (0.0, math.inf, False, True),
    "critic_coef": (0.0, math.inf, True, True), "max_grad_norm": (0.0, math.inf, True, True),
    "init_std": (0.0, math.inf, True, True), "utd_ratio": (0.0, math.inf, True, True),
    "exploration_sigma": (0.0, math.inf, False, True), "policy_noise": (0.0, math.inf, False, True),
    "noise_clip": (0.0, math.inf, False, True),
}
#: Integer hyperparameters and their least value.
_LEAST: dict[str, int] = {"minibatch_size": 1, "num_epochs": 1, "batch_size": 1, "buffer_size": 1,
                          "init_random_frames": 0, "policy_delay": 1, "torch_threads": 1}


def _interval(low: float, high: float, low_open: bool, high_open: bool) -> str:
    return f"{'(' if low_open else '['}{low:g}, {'inf' if math.isinf(high) else f'{high:g}'}{')' if high_open else ']'}"


def check_hyperparams(algo: PPOConfig | OffPolicyConfig, total_frames: int) -> None:
    """Refuse a learner setting that cannot train (a ValueError naming ``algo.<key>``, the value
    and the allowed range) before any work starts: a learning rate <= 0, a discount above 1, no
    hidden layer, an off-policy learner that would never leave its random warm-up within
    ``total_frames`` (a PPO minibatch larger than the batch is the whole batch)."""
    if isinstance(algo, OffPolicyConfig) and algo.name not in OFF_POLICY:
        raise _bad("name", algo.name, f"an off-policy learner is one of {', '.join(OFF_POLICY)}")
    for key, (low, high, low_open, high_open) in _RANGES.items():
        if not hasattr(algo, key):
            continue
        value = _number(getattr(algo, key))
        below = value <= low if low_open else value < low
        above = value >= high if high_open else value > high
        if math.isnan(value) or below or above:
            raise _bad(key, getattr(algo, key), f"it must be in {_interval(low, high, low_open, high_open)}")
    for key, least in _LEAST.items():
        if hasattr(algo, key) and getattr(algo, key) < least:
            raise _bad(key, getattr(algo, key), f"it must be an integer >= {least}")
    if not algo.hidden_sizes or any(int(w) < 1 for w in algo.hidden_sizes):
        raise _bad("hidden_sizes", list(algo.hidden_sizes), "it must list one or more layer widths, each >= 1")
    if isinstance(algo, OffPolicyConfig):
        if algo.actor_bound not in ACTOR_BOUNDS:
            raise _bad("actor_bound", algo.actor_bound, f"it must be one of {', '.join(ACTOR_BOUNDS)}")
        if algo.init_random_frames >= total_frames:
            raise _bad("init_random_frames", algo.init_random_frames,
                       f"it must be below budget.total_frames={total_frames}, or the learner never takes a "
                       "gradient step")
        if algo.buffer_size < algo.batch_size:
            raise _bad("buffer_size", algo.buffer_size, f"it must hold at least algo.batch_size={algo.batch_size} "
                                                        "transitions")
