# @package _global_
# The tuning of plain PPO (kg_prior=off: no knowledge at all) on the cube, so that the arm without
# knowledge is not a strawman: learning rate (the paper's 5e-3 and the usual 3e-4), entropy bonus,
# observation normalisation and the initial exploration noise, every combination: 16 cells at the
# paper's training budget, training seed 0 (not one of the seeds 1-3 that experiment=ppo_baseline
# then reports the chosen setting with, so the choice is not fitted to those runs). The evaluation
# is cut to 2 x 50 grasps (the paper's is 10 x 200); every cell is scored on the same attempts.
# The best setting is then trained with three seeds at budget=paper and budget=long
# (experiment=ppo_baseline).
# Run: python -m kgad.run experiment=ppo_search
defaults:
  - override /env: control   # archived runs: the control-level formulation, before env=skill was the default
  - override /task: cube
  - override /algo: ppo
  - override /kg_prior: "off"
  - override /budget: paper

seed: 0
budget:
  eval_episodes: 2
  eval_grasps: 50

tracking:
  experiment: ppo_search

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      algo.lr: 0.005,0.0003
      algo.entropy_coef: 0.001,0.01
      algo.obs_norm: false,true
      algo.init_std: 0.3,1.0
