# The knowledge graph guides the cell through all four mechanisms (each can be switched alone,
# e.g. kg_prior.action_prior=false).
defaults:
  - /schema/kg_prior@_here_

name: "on"
bounds: true
fixed: true
reward: true
action_prior: true
