# @package _global_
# The paper's KG ablation for Task 1 (section 4.2): sweep the finger length over its 10 bins,
# with and without the knowledge graph. Run: python -m kgad.run experiment=egg_length_ablation
defaults:
  - override /task: egg
  - override /parameter: length

tracking:
  experiment: egg_length_ablation

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      parameter.bin: range(0,10)
      kg_prior: on,off
