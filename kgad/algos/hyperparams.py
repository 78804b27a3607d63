"""The learners' hyperparameters: one dataclass per learner family (the schemas of ``conf/algo/``).

Registered by :mod:`kgad.pipeline.config`. Pure Python: importing this imports neither torch nor
pybullet. Every field is documented where it is declared.
"""

from __future__ import annotations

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
    minibatch_size: int = 256  #: transitions per gradient step (the paper's 256).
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
    #: MLP widths of actor and critics (PPO's, so the learners compare on one network size).
    hidden_sizes: list[int] = field(default_factory=lambda: [64, 64])
    torch_threads: int = 1  #: intra-op torch threads while training (kgad.algos.runtime.torch_threads).


def check_workers(frames_per_batch: int, workers: int) -> None:
    """Refuse a collection that cannot split a batch evenly among its worker processes."""
    if workers < 1:
        raise ValueError(f"budget.train_workers={workers!r} is not allowed: it must be an integer >= 1")
    if frames_per_batch % workers:
        raise ValueError(f"budget.frames_per_batch={frames_per_batch!r} is not allowed: it must be a multiple of "
                         f"budget.train_workers={workers} (each collects an equal share)")
