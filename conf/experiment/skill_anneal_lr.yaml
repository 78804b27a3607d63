# @package _global_
# PPO's learning rate annealed linearly to lr / updates (algo.anneal_lr, cleanrl's schedule) where
# the constant rate lost a learned grasp late: the egg without knowledge, whose seed 3 reached 100%
# of the curve attempts at 8,192 attempts and fell to 78% in the last two updates (skill_arms).
# Its table and figure show skill_arms' egg cells beside (the constant rate, the same seeds).
# budget=screen, the floating gripper: ~25 min a cell here; seed 3 first.
# Run: python -m kgad.run experiment=skill_anneal_lr
defaults:
  - override /algo: ppo
  - override /task: egg
  - override /kg_prior: "off"
  - override /budget: screen

algo:
  anneal_lr: true
sim:
  arm: floating

tracking:
  experiment: skill_anneal_lr

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      seed: 3,1,2
