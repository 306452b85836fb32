# Avoid policy, Eq. 10 exactly as in the paper (unclipped, no extra penalty) with the cost-limit
# curriculum (5 -> 0.5 over 400 lambda updates): otherwise configs/train_avoid.yaml.
base: train_avoid.yaml
env:
  reward:
    only_positive_rewards: false
train:
  algorithm:
    safety_cfg:
      # with the limit binding from the start (0.5), a CPU run's lambda reached 9 while the exploring
      # policy still stumbled (episode cost 1.3-3) and it learned to stand still; a loose limit first:
      lagrangian: {cost_limit_start: 5.0, cost_limit_anneal_updates: 400}
