# No knowledge graph: generic ranges and defaults from conf/config.yaml `generic`.
defaults:
  - /schema/kg_prior@_here_

name: "off"
bounds: false     # every parameter's feasible range from the graph's rules (the swept one's bins; the others checked)
fixed: false      # the other parameters from the graph's recommendation
reward: false     # the graph's reward profile shapes the training reward
action_prior: false  # the graph's grasp strategy is a base controller the policy corrects (residual)
graph: null
