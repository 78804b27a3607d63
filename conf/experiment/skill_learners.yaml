# @package _global_
# The four learners on the grasp-level env (the gear), without knowledge (kg_prior=off) and with it
# (on: the graph's design and the action prior), one seed each at the screening budget (10,240
# attempts, the paper's evaluation of 10 x 200): 8 cells, PPO's beside the off-policy learners'.
# Run: python -m kgad.run experiment=skill_learners
defaults:
  - override /task: gear
  - override /budget: screen

seed: 1

tracking:
  experiment: skill_learners

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      algo: ppo,sac,td3,ddpg
      kg_prior: "off,on"
