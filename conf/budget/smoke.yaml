# A cell in well under a minute, for tests: proves the loop, learns nothing.
defaults:
  - /schema/budget@_here_

name: smoke
total_frames: 32
frames_per_batch: 16
eval_episodes: 1
eval_grasps: 2
max_episode_steps: 40
train_workers: 1         # starting worker processes would cost more than the 32 steps
