# Grasp the egg in its initial area, lift 0.10 m, move 0.10 m along +x, place (paper section 2.1.1).
defaults:
  - /schema/task@_here_

name: egg
object: Egg          # identifier in the knowledge graph
area: [-0.03, 0.03, -0.03, 0.03]
lift_height: 0.10
move_distance: 0.10
