# The selector of the fully deployable system: the Eq. 19 dataset collected with the depth student
# (assets/policies/parkour_student/) driving, predictors on its depth latent (Table II's depth-latent
# column) and on the other inputs, the reward horizon of the teacher's selector (the student walks at the
# teacher's ~1 m/s: m = 200 steps, assets/policies/selector_teacher_clip48/README.md "Reward horizon"),
# and theta chosen in closed loop on the mixed_val validation tracks with the deployable system:
#   python scripts/train_selector.py --config configs/train_selector_student.yaml --collect --device cpu
base: train_selector.yaml
cell: "model=lstm,n=50,input=depth_latent"
collect:
  parkour_policy: assets/policies/parkour_student/student.pt
  depth2ray: assets/policies/depth2ray/depth2ray.pt
  inputs: [depth_latent]          # the deployable column (Table II's other inputs: add ray, depth_image)
  steps: 1050                     # 21 s per world: every world ends its first 20 s episode
  env:
    num_envs: 512
    depth: {far_view: 0.0}        # the student's 2 m image only (the 6 m view feeds the depth_image input)
samples:
  horizon: 200
closed_loop:
  enabled: true
  eval_config: configs/eval/paper_deployable.yaml
  suite: configs/eval/suites/mixed_val.yaml
  episodes: 48
  quantiles: [0.2, 0.4, 0.6, 0.8]
train:
  epochs: 6                       # a CPU budget (the shipped GPU cells: 20 epochs of 200 k samples)
  max_samples_per_epoch: 100000
