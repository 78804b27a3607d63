# One knowledge mechanism alone (bounds: every parameter's feasible range from the graph's rules); the others off. For the
# per-mechanism ablation (experiment=mechanisms).
defaults:
  - /schema/kg_prior@_here_

name: "bounds"
bounds: true
fixed: false
reward: false
action_prior: false
