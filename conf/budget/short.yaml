# A study's short budget, for a question answered early in training (does the learner correct a
# prior that falls short?): 4,096 grasp attempts (4 batches of 1024), a learning-curve point every
# 1,024 on the fixed 50-attempt set, 2 x 200 evaluation attempts.
defaults:
  - /schema/budget@_here_

name: short
total_frames: 4096
frames_per_batch: 1024
eval_episodes: 2
eval_grasps: 200
eval_every: 1024
