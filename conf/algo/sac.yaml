# Soft Actor-Critic (Haarnoja et al. 2018; TorchRL SACLoss, two Q-networks, learned temperature).
# The paper gives no SAC hyperparameters (its section 3.5.1 is PPO's); these are ours, the SAC
# paper's defaults where they fit a CPU budget. Every field is documented in
# kgad/config.py:OffPolicyConfig.
defaults:
  - /schema/offpolicy@_here_

name: sac
lr_actor: 3.0e-4          # SAC paper
lr_critic: 3.0e-4         # SAC paper
lr_alpha: 3.0e-4          # SAC paper
alpha_init: 1.0           # TorchRL's default; the target entropy is -act_dim ("auto")
gamma: 0.99               # SAC paper
tau: 0.005                # SAC paper
batch_size: 256           # SAC paper; also the paper's PPO minibatch
buffer_size: 100000       # ours: > 2x the paper budget's 40,960 frames, so nothing is evicted
init_random_frames: 1000  # ours: one batch of uniform random actions
utd_ratio: 1.0            # SAC paper: one gradient step per environment step
