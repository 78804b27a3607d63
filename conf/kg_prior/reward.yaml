# One knowledge mechanism alone (reward: the graph's reward profile shapes the training reward); the others off. For the
# per-mechanism ablation (experiment=mechanisms).
defaults:
  - /schema/kg_prior@_here_

name: "reward"
bounds: false
fixed: false
reward: true
action_prior: false
