# Avoid policy, PPO-Lagrangian with a cost-limit curriculum (3.0 -> 0.5 over 300 lambda updates):
# otherwise configs/train_avoid.yaml.
base: train_avoid.yaml
train:
  algorithm:
    safety_cfg:
      # with the limit binding from the start (0.5), a CPU run's lambda reached 9 while the exploring
      # policy still stumbled (episode cost 1.3-3) and it learned to stand still; a loose limit first:
      lagrangian: {cost_limit_start: 3.0, cost_limit_anneal_updates: 300}
