# Reward weights (paper section 3.4), graph-free: every cell is evaluated with this reward (the
# one yardstick of an ablation), with the design cost normalised by the generic ranges of
# conf/config.yaml. With kg_prior=on the graph's reward profile shapes the training reward only.
# Every field is documented in kgad/envs/reward.py:RewardConfig.
defaults:
  - /schema/reward@_here_
