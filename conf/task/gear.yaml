# Grasp the gear in its initial area, lift, move along +x, place (paper section 2.1.1); the area,
# lift height and move distance are TaskConfig's defaults (kgad/pipeline/config.py).
defaults:
  - /schema/task@_here_

name: gear
object: Gear          # identifier in the knowledge graph
