# The default: a real but short cell (about 3 minutes on 2 cores with the KUKA arm): 1,024 grasp
# attempts of training (env=skill; PPO's success starts to rise), a learning-curve point halfway,
# 2 x 25 evaluation attempts. With env=control a step is a 20 Hz command: 1,024 learn nothing.
defaults:
  - /schema/budget@_here_

name: quick
total_frames: 1024
frames_per_batch: 256
eval_episodes: 2
eval_grasps: 25
eval_every: 512
curve_grasps: 20
