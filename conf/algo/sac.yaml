# Soft Actor-Critic (Haarnoja et al. 2018; TorchRL SACLoss, two Q-networks, learned temperature).
# The paper gives no SAC hyperparameters (its section 3.5.1 is PPO's); OffPolicyConfig's defaults
# are the SAC paper's (3e-4 rates, gamma 0.99, tau 0.005, batch 256, one gradient step per frame)
# with TorchRL's initial temperature 1.0 and ours where they fit a CPU budget (a 100,000-frame
# buffer, > 2x the paper budget, and 1000 random frames). Every field: kgad/algos/hyperparams.py.
defaults:
  - /schema/offpolicy@_here_

name: sac
