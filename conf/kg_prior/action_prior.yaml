# One knowledge mechanism alone (action_prior: the graph's grasp strategy is a base controller the policy corrects); the others off. For the
# per-mechanism ablation (experiment=mechanisms).
defaults:
  - /schema/kg_prior@_here_

name: "action_prior"
bounds: false
fixed: false
reward: false
action_prior: true
