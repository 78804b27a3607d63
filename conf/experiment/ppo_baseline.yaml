# @package _global_
# Plain PPO (kg_prior=off: no knowledge at all) on the cube with the setting that experiment=ppo_search
# found best, three training seeds, at the paper's training budget and at ten times it
# (budget=long), each with the paper's evaluation (10 x 200 grasps): 6 cells. This is the honest
# baseline of the arm without knowledge. The setting is not typed here: it is read from the
# search's runs and passed as overrides (the cells log it as their algo.* parameters):
# Run: make ppo-baseline
#   (= python -m kgad.run experiment=ppo_baseline $(python -m kgad.reports.tables --experiment ppo_search --best))
defaults:
  - override /env: control   # archived runs: the control-level formulation, before env=skill was the default
  - override /task: cube
  - override /algo: ppo
  - override /kg_prior: "off"

tracking:
  experiment: ppo_baseline

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      budget: paper,long
      seed: 1,2,3
