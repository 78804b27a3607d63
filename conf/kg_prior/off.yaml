# No knowledge graph: generic ranges and defaults from conf/config.yaml `generic`.
defaults:
  - /schema/kg_prior@_here_

name: "off"
bounds: false     # the swept parameter's range from the graph's rules
fixed: false      # the other parameters from the graph's recommendation
reward: false     # the graph's reward profile shapes the training reward
graph: null
