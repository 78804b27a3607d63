# @package _global_
# The four learners on the grasp-level env, without knowledge (kg_prior=off) and with it (on: the
# graph's design and the action prior), one seed each at the screening budget (10,240 attempts, the
# paper's evaluation of 10 x 200): 8 cells, PPO's beside the off-policy learners'. On the egg, not
# the gear: both start from 0% without knowledge (the ranges' centres put the fingertips 3 cm up)
# and PPO learns both to ~99%, but an egg attempt costs a third of a gear's physics (0.095 s
# against 0.29 s, make bench), so a cell is ~25 min here instead of ~60.
# Run: python -m kgad.run experiment=skill_learners
defaults:
  - override /task: egg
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
