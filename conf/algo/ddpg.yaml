# Deep Deterministic Policy Gradient (Lillicrap et al. 2016; TorchRL DDPGLoss, one critic, target
# actor and critic). The paper gives no DDPG hyperparameters; OffPolicyConfig's defaults follow the
# TD3 paper's "our DDPG" baseline (Gaussian exploration instead of Ornstein-Uhlenbeck, 3e-4 rates).
# The actor's output is bounded by a tanh (actor_bound: tanh; invert: inverted gradients, see
# experiment=skill_actor_bound). Every field: kgad/algos/hyperparams.py.
defaults:
  - /schema/offpolicy@_here_

name: ddpg
