# The paper's budget (section 4.2 and 3.4): 40,000 timesteps (grasp attempts with env=skill);
# evaluation 10 episodes x 200 grasps; a learning-curve point every 4,096 attempts on 50 fixed ones.
defaults:
  - /schema/budget@_here_

name: paper
total_frames: 40960      # 40 batches of 1024 (the first multiple of the batch at or above 40,000)
frames_per_batch: 1024
eval_episodes: 10
eval_grasps: 200
eval_every: 4096
