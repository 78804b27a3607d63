# Ten times the paper's training (issue 9: how far plain PPO gets with more frames); the paper's
# evaluation protocol. About an hour of training per cell on 2 cores.
defaults:
  - /schema/budget@_here_

name: long
total_frames: 409600     # 10 x the paper's 40,960 (400 batches of 1024)
frames_per_batch: 1024
eval_episodes: 10
eval_grasps: 200
eval_every: 40960       # a learning-curve point every paper budget
