# The avoid-first selector of the deployable system: where the avoid policy (~3 m/s) is the fast one and the
# depth student (~1 m/s) the only one that crosses a box under the avoid policy's ray fan, the switch runs
# the avoid policy and hands the robot to the student only when the avoid policy's future looks short.
# The Eq. 19 dataset is collected with the AVOID policy driving (on the simulator's ray fan, as it trained;
# Depth2Ray's rays at deployment) while the student acts alongside for its depth latent; the target is the
# share of the next m steps the avoid policy survives (samples.target survival); the rule is avoid iff
# r_hat > theta, latched on parkour once handed over (selector.runtime.PolicySelector, prefer avoid), and
# theta is chosen in closed loop on mixed_val in configs/eval/paper_deployable_avoid_first.yaml.
# Why: results/archive/avoid_first_oracle/README.md.
#   python scripts/train_selector.py --config configs/train_selector_avoid_first.yaml --collect --device cpu
base: train_selector_student.yaml
cell: "model=lstm,n=10,input=depth_latent"   # the shipped cell (assets/policies/selector_avoid_first/)
collect:
  driver: avoid
  avoid_policy: assets/policies/avoid/policy.pt
  inputs: [depth_latent]          # the student's 2 m depth image is the input that sees a box under the ray fan
  env:
    num_envs: 256
    # the evaluation's robot and sensors (configs/eval/default.yaml), which the avoid policy will meet: its
    # actions unclipped, no heading offset to its goal, no randomisation or pushes, clean depth
    task:
      stall_terminate_s: 1.0      # the avoid policy stopping at a low box is a failure within the horizon
      heading_target_range: 0.0
    domain_rand:
      added_mass: [0.0, 0.0]
      com_offset: [0.0, 0.0]
      friction: [1.0, 1.0]
      kp_factor: [1.0, 1.0]
      kd_factor: [1.0, 1.0]
      push_interval_s: 0.0
    depth:
      pitch_offset_deg: [0.0, 0.0]
      noise_std: 0.0
      dropout_prob: 0.0
    parkour:
      clip_actions: 100.0         # the student clips its own (rl/models/student.py); the avoid policy never did
      # success as the evaluation counts it (goal_radius 0.5, passed waypoints skipped): the avoid policy
      # goes around the boxes and never comes within the student's 0.2 m of the track's waypoints, and a
      # robot standing at a goal it cannot "reach" stalls into a failure label
      waypoint_pass: true
      reach_radius: 0.5
samples:
  horizon: 100                    # 2 s: at ~3 m/s the 2 m image sees a box ~0.7 s before the avoid policy hits it
  target: survival
closed_loop:
  enabled: true
  eval_config: configs/eval/paper_deployable_avoid_first.yaml
  suite: configs/eval/suites/mixed_val.yaml
  episodes: 64
  # theta at quantile q hands a share q of the validation steps to the student; the avoid policy needs it
  # only before the 0.2 m boxes (a ninth of the tracks)
  quantiles: [0.08, 0.11, 0.14, 0.17, 0.2]
grid:                             # the depth-latent column: the only input that sees a box under the ray fan
  models: [mlp, lstm]
  histories: [50, 20, 10]
  inputs: [depth_latent]
