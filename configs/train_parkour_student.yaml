# Parkour depth student (paper Sec. III-B, phase 2; Extreme Parkour's distillation, rsl_rl's
# learn_vision): DAgger from the teacher (--teacher) into EP's student -- the teacher's history encoder
# and backbone, copied at the start, with a recurrent depth encoder's latent in the scan latent's place
# and its own yaw. The env block is the shipped teacher's (assets/policies/parkour_teacher_clip48_cpu/
# config.yaml: its three kinds, ranges and track length, and the recipe it trained on, from before
# issue 28) plus the depth camera: the teacher's observations keep their shapes and the student meets
# the teacher's worlds. Unlisted keys keep their defaults (envs/parkour.py, rl/runners/distill.py,
# rl/models/student.py).
#   parkoursafe-train student --teacher assets/policies/parkour_teacher_clip48_cpu [--num-envs N]
iterations: 3000                  # EP distills for a few thousand iterations
env:
  num_envs: 4096
  seed: 0
  sim:
    pd: {kp: 40.0, kd: 1.0, action_scale: 0.25}
    reset: {base_height: 0.42}
  terrain:
    kinds: [hurdles, steps, obstacle_track]   # the teacher's
    num_levels: 10
    num_variants: 4
    seed: 0
    terrain:
      max_boxes: 8
      num_waypoints: 8
      track_half_width: 1.0
      track_length: 12.0
      start_yaw_range: 0.1
      hurdles:
        height_easy: [0.05, 0.1]
        height_hard: [0.4, 0.5]
      steps:
        height_easy: [0.05, 0.1]
        height_hard: [0.4, 0.45]
      obstacle_track:             # the paper's boxes, at climbable heights growing with the level
        num_obstacles: 1
        width: [0.4, 0.8]
        height: [0.1, 0.45]
        height_mode: difficulty
        x_range: [3.0, 5.2]
        y_offset: [0.0, 0.0]
        goal_x: 8.0
        waypoint_on_box: false    # as the teacher trained
  task:
    episode_length_s: 20.0        # EP
    timer_randomization_s: 0.0
    max_roll: 1.5                 # EP's roll/pitch cut-offs (rad)
    max_pitch: 1.5
    min_base_height: 0.12         # above the ground plane (the pit floor on gaps/tilted)
    terminate_on_trunk_contact: false
  parkour:
    reach_radius: 0.2             # EP: next goal within 0.2 m ...
    reach_delay_s: 0.1            # ... after 0.1 s there
    speed_range: [0.4, 1.2]       # commanded speed (m/s)
    speed_resample_s: 0.0
    joint_reset_noise: [0.0, 0.0] # the recipe the shipped teachers and student trained on (before issue 28)
    random_initial_episode_length: false
    min_base_z: -0.25             # base below the start surface by this: fell (EP: z < -0.25)
    success_bootstraps: true
    waypoint_pass: true           # a waypoint the student missed by more than 0.2 m still counts once passed: else
                                  # the teacher's labels turn it back to one it cannot see
    # clip_actions: left out, so the student takes its teacher's (train_parkour.py with_teacher_clip)
  curriculum:
    enabled: true
    rule: track                   # the pre-issue-28 rule, as the shipped student trained
    max_init_level: 3
    promote_fraction: 0.8
    demote_fraction: 0.5
    top_level: random
  domain_rand:                    # EP's ranges, redrawn at every reset
    added_mass: [0.0, 3.0]
    com_offset: [-0.2, 0.2]
    friction: [0.6, 2.0]
    kp_factor: [0.8, 1.2]
    kd_factor: [0.8, 1.2]
    push_interval_s: 8.0
    push_max_vel_xy: 0.5
  reward:                         # EP's rewards.scales; total * dt, clipped at 0
    w_tracking_goal_vel: 1.5
    w_tracking_yaw: 0.5
    w_lin_vel_z: -1.0
    w_ang_vel_xy: -0.05
    w_orientation: -1.0
    w_dof_acc: -2.5e-7
    w_collision: -10.0
    w_action_rate: -0.1
    w_delta_torques: -1.0e-7
    w_torques: -1.0e-5
    w_hip_pos: -0.5
    w_dof_error: -0.04
    w_feet_stumble: -1.0
    w_feet_edge: -1.0
    only_positive_rewards: true
    feet_edge_source: scan        # pre-issue-28 reward (the student learns from the teacher's labels, not from it)
    lin_vel_z_off_flat: 1.0
    orientation_off_flat: 1.0
  depth:                          # Extreme Parkour's camera: 106 x 60 -> crop -> 87 x 58, 0-2 m, 10 Hz, 1 refresh late
    width: 106
    height: 60
    hfov_deg: 87.0
    crop: [4, 4, 0, 2]
    out_width: 87
    out_height: 58
    far: 2.0
    pitch_offset_deg: [-5.0, 5.0]
    update_every: 5
    latency: 1
    noise_std: 0.0
    dropout_prob: 0.0
  obs:
    use_depth: true
distill:                          # Extreme Parkour's learn_vision
  seed: 0
  num_steps_per_env: 120          # EP: 24 frames at the camera's 5-step interval per iteration
  gradient_length: 24             # five updates per iteration, each through 5 frames (EP: one through all 24,
                                  # at 192 worlds): at 64 worlds the action error fell faster (0.72 against 0.84
                                  # at iteration 47)
  learning_rate: 1.0e-3           # EP's depth_encoder.learning_rate
  max_grad_norm: 1.0
  yaw_weight: 1.0
  teacher_latent: history         # the teacher as deployed (EP labels with the history latent)
  init_from_teacher: true         # EP: the student's actor starts as deepcopy(teacher's actor)
  teacher_steps_iterations: 15    # DAgger's beta: 1 for 15 iterations (the depth encoder alone learns; EP's
  beta_decay_iterations: 100      # num_pretrain_iter, 0 there), then down to 0 over 100: a student stepping its
                                  # own actions from the start (or after 10 iterations) fell in nearly every world
  latent_weight: 1.0              # EP's update_depth_encoder term (off in EP): the depth latent regresses to the
                                  # teacher's scan latent, which the copied backbone was trained to read
  save_interval: 50
  print_progress: true
  student:                        # the history encoder and backbone take the teacher's shapes
    depth_height: 58
    depth_width: 87
    proprio_dim: 53
    yaw_slots: [6, 8]
    terrain_class_slots: [11, 13]
    hide_terrain_class: true      # a robot does not know whether its terrain is flat
    conv_channels: [16, 32, 64]
    depth_feature_dim: 32
    combine_hidden: 128           # EP's combination MLP
    latent_dim: 32                # the depth latent in the scan latent's place; the selector's (EP: 32)
    gru_hidden: 512               # EP
    yaw_scale: 1.5                # EP
    yaw_source: goal_corrected    # the yaw: the goal's direction + the head's correction. EP's, from depth alone,
                                  # has nothing to go by on our open tracks (they lack EP's pit edges); the goal's
                                  # direction alone costs the teacher a fifth of its waypoints (39.6 % against
                                  # 49.5 % fed it in place of the waypoint yaw, 192 episodes, seed 12345)
    activation: elu
