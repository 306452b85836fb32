# Avoid policy, PID-Lagrangian variant (Stooke et al. 2020): PPO-Lagrangian on the paper's obstacle
# tracks (Sec. III-A, IV-A). As configs/train_avoid.yaml with lambda set by a PID controller instead
# of gradient ascent.
base: train_avoid.yaml
train:
  algorithm:
    safety_cfg:
      lagrangian:
        method: pid
        lr: !delete                   # the step size of gradient ascent: PID has none
        pid: {kp: 1.0, ki: 0.05, kd: 0.5}
