# As configs/train_avoid_progress_wide.yaml (box y offset +-1 m) with the action std clamped at 0.3.
# Exploration noise, not the policy, set the cost: the 650-iteration policy's learned std grew to
# 0.43-0.80 and its exploring episodes cost 1.1-1.5 (calves touching the ground, on flat tracks too),
# while the deterministic actor's cost 0.03-0.06; the 0.5 limit then drove lambda from 4 to 23 in CPU
# continuations and the policy turned timid. With the std clamped at 0.3 the exploring cost is 0.05.
base: train_avoid_progress_wide.yaml
train:
  actor:
    distribution_cfg: {std_range: [0.05, 0.3]}
