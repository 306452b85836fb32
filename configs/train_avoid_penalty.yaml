# Avoid policy, unclipped Eq. 10 plus a one-off failure penalty (not in the paper): otherwise
# configs/train_avoid.yaml. PPO-Lagrangian on the paper's obstacle tracks (Sec. III-A, IV-A).
base: train_avoid.yaml
env:
  reward:
    only_positive_rewards: false
    termination_penalty: 50.0     # > what standing still costs in the stall term over most of an episode
