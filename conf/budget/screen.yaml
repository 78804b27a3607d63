# The paper's knowledge-guided screening budget: 10,000 steps (grasp attempts with env=skill), the
# paper's evaluation protocol; a learning-curve point every 2048 steps.
defaults:
  - /schema/budget@_here_

name: screen
total_frames: 10240      # 10 batches of 1024 (the first multiple of the batch at or above 10,000)
frames_per_batch: 1024
eval_episodes: 10
eval_grasps: 200
eval_every: 2048
