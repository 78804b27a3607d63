# No knowledge graph: generic ranges and defaults from conf/config.yaml `generic`.
defaults:
  - /schema/kg_prior@_here_

name: "off"
bounds: false
fixed: false
reward: false
action_prior: false
