# configs/eval/default.yaml (the privileged upper bound) with the fast teacher as its parkour policy,
# commanded at 2.0 m/s. evaluation.json names it configs/eval/tmp_fastteacher.yaml, where it lay, uncommitted,
# next to default.yaml when it ran:
base: default.yaml
env:
  parkour:
    speed_range: [2.0, 2.0]
checkpoints:
  parkour: runs/parkour/teacher_fast_cpu/exported/policy.pt
