# As configs/train_avoid_penalty_curriculum.yaml with half the initial action noise (init_std 0.5):
# fewer knee/thigh contacts while exploring.
base: train_avoid_penalty_curriculum.yaml
train:
  actor:
    distribution_cfg: {init_std: 0.5}
