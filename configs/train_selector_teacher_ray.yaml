# The selector for the parkour teacher (the shipped export, privileged scan dots) on the 2-D ray fan: the
# Table I "ours" row that can run while the depth student does not walk. No depth camera, so the whole
# collection runs on a laptop CPU in minutes:
#   python scripts/train_selector.py --config configs/train_selector_teacher_ray.yaml --collect --grid --device cpu
base: train_selector.yaml
cell: "model=lstm,n=50,input=ray"
collect:
  parkour_policy: assets/policies/parkour_teacher/policy.pt
  inputs: [ray]
  env:
    num_envs: 256
    obs:
      use_depth: false
grid:
  models: [mlp, lstm]
  histories: [50, 20, 10]
  inputs: [ray]
