# One step = one 20 Hz robot command (kgad/Grasp-v0): the learner drives the TCP, the wrist and the grip.
defaults:
  - /schema/env@_here_

name: control
