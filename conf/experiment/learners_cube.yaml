# @package _global_
# The four learners on the cube at the paper's budget, with the knowledge graph (KGPPO, KGSAC,
# KGTD3, KGDDPG), three training seeds each: 12 cells.
# Run: python -m kgad.run experiment=learners_cube
defaults:
  - override /task: cube
  - override /parameter: force
  - override /kg_prior: "on"
  - override /budget: paper

tracking:
  experiment: learners_cube

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      algo: ppo,sac,td3,ddpg
      seed: 1,2,3
