# The knowledge graph guides the cell through all four mechanisms (each can be switched alone,
# e.g. kg_prior.action_prior=false).
defaults:
  - /schema/kg_prior@_here_

name: "on"
bounds: true     # every parameter's feasible range from the graph's rules (the swept one's bins; the others checked)
fixed: true      # the other parameters from the graph's recommendation
reward: true     # the graph's reward profile shapes the training reward
action_prior: true   # the graph's grasp strategy is a base controller the policy corrects (residual)
graph: null      # null: the shipped graph (kgad/kg/data); or a Turtle file / folder
