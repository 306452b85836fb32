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
# theta in closed loop (selector/closed_loop.py): each trained cell drives the teacher and the avoid policy
# (1.2 m/s gate) on the validation tracks of mixed_val, at its offline theta and at r_hat's quantiles of
# the validation steps; the most successful theta is kept. Offline, the LSTM n=50 cell's theta of 0.0043
# switched too late (7.8 % on paper_tracks); a hand sweep found 0.03 (99.2 %).
closed_loop:
  enabled: true
  eval_config: configs/eval/teacher_selector_gated.yaml
  suite: configs/eval/suites/mixed_val.yaml
  episodes: 64
  quantiles: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95]
