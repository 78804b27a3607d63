# @package _global_
# PPO with the knowledge graph (all four mechanisms, the base controller included) at the
# recommended design of each task, at the paper's budget and evaluation protocol, three training
# seeds each: 9 cells. The evaluation also scores the base controller alone on the same attempts
# (metrics base/*), so what the learner adds is measured.
# Run: python -m kgad.run experiment=ppo_tasks
defaults:
  - override /env: control   # archived runs: the control-level formulation, before env=skill was the default
  - override /algo: ppo
  - override /kg_prior: "on"
  - override /budget: paper

tracking:
  experiment: ppo_tasks

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      task: egg,cube,gear
      seed: 1,2,3
