# Twin Delayed DDPG (Fujimoto et al. 2018; TorchRL TD3Loss: twin critics, target smoothing, delayed
# actor). The paper gives no TD3 hyperparameters; OffPolicyConfig's defaults are the TD3 paper's
# (exploration N(0, 0.1), policy noise 0.2 clipped at 0.5, policy delay 2, tau 0.005) with its
# reference code's 3e-4 Adam rates and batch 256; buffer and random frames are ours (see sac.yaml).
# The actor's output is bounded by a tanh (actor_bound: tanh; invert: inverted gradients, see
# experiment=skill_actor_bound). Every field: kgad/algos/hyperparams.py.
defaults:
  - /schema/offpolicy@_here_

name: td3
