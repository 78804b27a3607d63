# @package _global_
# The learning rate of PPO with the graph (kg_prior=on, the base controller included) on the cube:
# the paper's "0.5%" (5e-3, our default) against the usual 3e-4, at the paper's training budget,
# three training seeds each: 6 cells. The evaluation is cut to 2 x 50 grasps (the paper's is
# 10 x 200), the base controller alone scored on the same attempts.
# Run: python -m kgad.run experiment=ppo_lr
defaults:
  - override /env: control   # archived runs: the control-level formulation, before env=skill was the default
  - override /task: cube
  - override /algo: ppo
  - override /kg_prior: "on"
  - override /budget: paper

budget:
  eval_episodes: 2
  eval_grasps: 50

tracking:
  experiment: ppo_lr

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      algo.lr: 0.005,0.0003
      seed: 1,2,3
