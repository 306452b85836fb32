# The depth student on one GPU: configs/train_parkour_student.yaml with 2048 worlds, whose iterations hold
# 32 times the samples of a 64-world CPU run, so DAgger's hand-over counts fewer of them; five updates per
# iteration, each through 24 steps (5 frames).
#   parkoursafe-train student --config configs/train_parkour_student_gpu.yaml --teacher assets/policies/parkour_teacher_clip48_cpu
base: train_parkour_student.yaml
env:
  num_envs: 2048
distill:
  gradient_length: 24
  teacher_steps_iterations: 5
  beta_decay_iterations: 40
