# The default: a real but short cell (about a minute on 2 cores; PPO starts to improve here).
defaults:
  - /schema/budget@_here_

name: quick
total_frames: 16384
frames_per_batch: 1024
eval_episodes: 2
eval_grasps: 5
eval_every: 4096        # a learning-curve point every 4096 frames (budget.curve_grasps attempts)
