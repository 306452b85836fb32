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
  inputs: [depth_latent, ray]     # the depth latent, and the privileged ray fan the ray cells train on: they switch on
                                  # Depth2Ray's rays from depth (paper_deployable.yaml selector_rays), deployable
                                  # as the avoid policy is; depth_image (Depth2Ray's rays in training too) needs the
                                  # 6 m view: configs/train_selector_student_grid_gpu.yaml
  steps: 1050                     # 21 s per world: every world ends its first 20 s episode
  env:
    num_envs: 512
    depth: {far_view: 0.0}        # the student's 2 m image only (the 6 m view feeds the depth_image input)
    task:
      # the student stops in front of a box it cannot climb where the teacher fell: with the evaluation's 5 s
      # stall rule that failure lands beyond the 200-step (4 s) horizon of the robot's arrival, and the
      # predictor learnt to hand over only 0.4-0.7 m before the box, where the avoid policy stalls. A 1.5 s
      # stall ends the episode as a failure within the horizon of the approach.
      stall_terminate_s: 1.5
samples:
  horizon: 200
closed_loop:
  enabled: true
  eval_config: configs/eval/paper_deployable.yaml
  suite: configs/eval/suites/mixed_val.yaml
  episodes: 48
  quantiles: [0.3, 0.6]           # with the offline theta: three candidates (a CPU budget)
train:
  epochs: 6                       # a CPU budget (the shipped GPU cells: 20 epochs of 200 k samples)
  max_samples_per_epoch: 100000
