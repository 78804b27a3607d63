# Deep Deterministic Policy Gradient (Lillicrap et al. 2016; TorchRL DDPGLoss, one critic, target
# actor and critic). The paper gives no DDPG hyperparameters; ours follow the TD3 paper's "our DDPG"
# baseline (Gaussian exploration instead of Ornstein-Uhlenbeck, 3e-4 rates). Every field is
# documented in kgad/config.py:OffPolicyConfig.
defaults:
  - /schema/offpolicy@_here_

name: ddpg
lr_actor: 3.0e-4
lr_critic: 3.0e-4
gamma: 0.99
tau: 0.005
batch_size: 256
buffer_size: 100000       # ours (see sac.yaml)
init_random_frames: 1000  # ours
utd_ratio: 1.0
exploration_sigma: 0.1
