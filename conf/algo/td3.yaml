# Twin Delayed DDPG (Fujimoto et al. 2018; TorchRL TD3Loss: twin critics, target smoothing, delayed
# actor). The paper gives no TD3 hyperparameters; these are the TD3 paper's, with its 3e-4 Adam rate
# (of its later reference code). Every field is documented in kgad/config.py:OffPolicyConfig.
defaults:
  - /schema/offpolicy@_here_

name: td3
lr_actor: 3.0e-4          # TD3 reference code
lr_critic: 3.0e-4         # TD3 reference code
gamma: 0.99               # TD3 paper
tau: 0.005                # TD3 paper
batch_size: 256           # TD3 reference code
buffer_size: 100000       # ours (see sac.yaml)
init_random_frames: 1000  # ours
utd_ratio: 1.0            # TD3 paper
exploration_sigma: 0.1    # TD3 paper: N(0, 0.1) on actions in [-1, 1]
policy_noise: 0.2         # TD3 paper
noise_clip: 0.5           # TD3 paper
policy_delay: 2           # TD3 paper
