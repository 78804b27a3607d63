# One knowledge mechanism alone (fixed: the other parameters from the graph's recommendation); the others off. For the
# per-mechanism ablation (experiment=mechanisms).
defaults:
  - /schema/kg_prior@_here_

name: "fixed"
bounds: false
fixed: true
reward: false
action_prior: false
