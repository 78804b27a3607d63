# The graph's design alone (bounds and fixed: the design kg_prior=on resolves), learned without the
# action prior or the graph's reward: separates what the design gives from what the prior gives
# (experiment=skill_arms).
defaults:
  - /schema/kg_prior@_here_

name: "design"
bounds: true
fixed: true
reward: false
action_prior: false
