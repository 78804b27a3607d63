# @package _global_
# Where the grasp strategy falls short: the cube on the floating gripper at 19.3 N (the generic
# design otherwise), where the strategy's full lift speed drops it (0/6 at 1.0) and a lift at
# 0.85 or slower places it (6/6 at 0.5, 0.7, 0.85; below ~19 N nothing holds it, at 20 N every
# speed does). kg_prior=action_prior alone (the strategy as the policy's start, the design not the
# graph's): does PPO correct its prior? The evaluation scores the prior alone on the same attempts
# (metrics base/*), so the margin is paired. One seed at budget=short (~25 min here).
# Run: python -m kgad.run experiment=skill_short_prior
defaults:
  - override /task: cube
  - override /algo: ppo
  - override /kg_prior: action_prior
  - override /budget: short

seed: 1
design:
  force: 19.3
sim:
  arm: floating

tracking:
  experiment: skill_short_prior
