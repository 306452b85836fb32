# Parkour depth student (paper Sec. III-B, phase 2; Extreme Parkour's distillation): DAgger from the
# teacher (--teacher RUN) into depth + proprio -> GRU -> actions and own yaw. The env block is the
# teacher's (configs/train_parkour_teacher.yaml: the teacher's observations must keep their shapes)
# plus the depth camera. Unlisted keys keep their defaults (envs/parkour.py, rl/distill.py, rl/student.py).
iterations: 2000                  # EP distills for a few thousand iterations
env:
  num_envs: 4096
  seed: 0
  sim:
    pd: {kp: 40.0, kd: 1.0, action_scale: 0.25}
    reset: {base_height: 0.42}
  terrain:
    kinds: [flat, hurdles, gaps, steps, tilted, obstacle_track]
    num_levels: 10
    num_variants: 4
    seed: 0
    terrain:
      max_boxes: 8                # tilted needs 8 (start tile, 6 stones, end tile); fewer slots = cheaper collisions
      num_waypoints: 8            # EP: 8 waypoints per track
      track_half_width: 1.0
      track_length: 12.0
      start_yaw_range: 0.1
      hurdles: {height_easy: [0.1, 0.15], height_hard: [0.4, 0.5]}
      gaps: {gap_easy: [0.1, 0.2], gap_hard: [0.7, 0.8]}
      steps: {height_easy: [0.1, 0.15], height_hard: [0.4, 0.45]}
      tilted: {tilt_easy: [0.0, 0.05], tilt_hard: [0.35, 0.45]}
      obstacle_track:             # the paper's boxes, at climbable heights growing with the level
        num_obstacles: 1
        width: [0.4, 0.8]
        height: [0.1, 0.45]
        height_mode: difficulty
        x_range: [3.0, 5.2]
        y_offset: [0.0, 0.0]
        goal_x: 8.0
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
    min_base_z: -0.25             # base below the start surface by this: fell (EP: z < -0.25)
    success_bootstraps: true
    clip_actions: 1.2             # EP
  curriculum:
    enabled: true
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
distill:
  seed: 0
  num_steps_per_env: 24
  gradient_length: 0              # truncated BPTT over the whole 24-step rollout
  learning_rate: 5.0e-4
  max_grad_norm: 1.0
  yaw_weight: 1.0
  teacher_latent: history         # the teacher as deployed (EP labels with the history latent)
  save_interval: 100
  print_progress: true
  student:
    depth_height: 58
    depth_width: 87
    proprio_dim: 53
    yaw_slots: [6, 8]
    conv_channels: [16, 32, 64]
    latent_dim: 32                # the depth latent the selector uses (EP: 32)
    gru_hidden: 256
    mlp_dims: [512, 256, 128]
    activation: elu
