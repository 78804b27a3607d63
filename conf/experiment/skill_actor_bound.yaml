# @package _global_
# How TD3's and DDPG's deterministic actor keeps the grasp choices in bounds: a tanh output, whose
# gradient vanishes at the bounds (the default), or inverted gradients (Hausknecht & Stone 2016).
# The egg with knowledge (the prior alone places every attempt), so a learner that keeps its prior
# scores the prior's reward: with a tanh, TD3 ran onto the bounds within 1,024 attempts and stayed
# there (train/actor_saturation, train/actor_action_<k>), 1.3 per grasp below the prior. One seed
# at budget=short, the floating gripper: 4 cells of ~10-15 min here.
# Run: python -m kgad.run experiment=skill_actor_bound
defaults:
  - override /task: egg
  - override /kg_prior: "on"
  - override /budget: short

seed: 1
sim:
  arm: floating

tracking:
  experiment: skill_actor_bound

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      algo: td3,ddpg
      algo.actor_bound: invert,tanh
