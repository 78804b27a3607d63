# @package _global_
# One step, one grasp (env=skill): PPO without knowledge (kg_prior=off) and with it (on: the graph's
# design and the action prior) on each task at that arm's design, three training seeds, at the
# paper's budget of 40,960 attempts and its evaluation (10 x 200 attempts): 18 cells. Measured on
# 2 cores alone (floating gripper): an egg paper cell 22-35 min (on arm seed 1; off arm seeds 1, 3),
# a gear one 43-70 min (on arm seeds 1, 2; off arm seed 1, ~84% of it in PyBullet's stepSimulation).
# Most archived runs are at budget=screen. The evaluation also scores the prior alone on the same
# attempts in the on arm (metrics base/*). kg_prior=design: the graph's design without the prior.
# Run: python -m kgad.run experiment=skill_arms (one cell: add task=..., kg_prior=..., seed=... and hydra.mode=RUN)
defaults:
  - override /algo: ppo
  - override /budget: paper

tracking:
  experiment: skill_arms

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      task: egg,cube,gear
      kg_prior: "off,on"
      seed: 1,2,3
