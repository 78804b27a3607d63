# The knowledge graph sets the swept parameter's feasible range and the other parameters' values.
defaults:
  - /schema/kg_prior@_here_

name: "on"
bounds: true     # every parameter's feasible range from the graph's rules (the swept one's bins; the others checked)
fixed: true      # the other parameters from the graph's recommendation
reward: true     # the graph's reward profile shapes the training reward
graph: null      # null: the shipped graph (kgad/kg/data); or a Turtle file / folder
