# @package _global_
# What each knowledge mechanism adds: PPO on each task at its recommended design, with all four
# mechanisms (on), each alone, and none (off), three training seeds each: 3 x 6 x 3 = 54 cells at
# the paper's training budget. The evaluation is cut to 2 x 50 grasps (the paper's is 10 x 200)
# so the ablation fits a 2-core machine; every arm is scored on the same attempts.
# Run: python -m kgad.run experiment=mechanisms
defaults:
  - override /env: control   # archived runs: the control-level formulation, before env=skill was the default
  - override /algo: ppo
  - override /budget: paper

budget:
  eval_episodes: 2
  eval_grasps: 50

tracking:
  experiment: mechanisms

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      task: egg,cube,gear
      kg_prior: "on,off,bounds,fixed,reward,action_prior"
      seed: 1,2,3
