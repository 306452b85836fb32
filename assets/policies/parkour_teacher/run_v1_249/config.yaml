# Parkour teacher (paper Sec. III-B, phase 1; Extreme Parkour, Cheng et al. 2023): PPO + ROA with
# scan dots and privileged physics on the terrain curriculum. Unlisted keys keep their defaults
# (src/parkoursafe/envs/parkour.py, envs/curriculum.py, envs/parkour_rewards.py, rl/roa.py).
iterations: 15000                 # EP: 10-15k iterations (~8-10 h on an RTX 3090 at 6144 envs)
env:
  num_envs: 6144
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
train:
  seed: 0
  num_steps_per_env: 24
  save_interval: 100
  obs_groups:
    actor: [proprio, scan, priv, history]
    critic: [proprio, scan, priv, lin_vel]
  actor:
    class_name: parkoursafe.rl.roa:ROAActor
    scan_encoder_dims: [128, 64, 32]
    priv_encoder_dims: [64, 20]   # DESIGN: 29 -> 64 -> 20
    history_encoder: conv         # EP's 1-D conv encoder over the 10-step history -> 20
    hidden_dims: [512, 256, 128]
    activation: elu
    distribution_cfg: {class_name: GaussianDistribution, init_std: 1.0}
  critic:
    class_name: MLPModel
    hidden_dims: [512, 256, 128]
    activation: elu
  algorithm:
    class_name: parkoursafe.rl.roa:ROAPPO
    learning_rate: 2.0e-4
    schedule: adaptive
    desired_kl: 0.01
    gamma: 0.99
    lam: 0.95
    num_learning_epochs: 5
    num_mini_batches: 4
    clip_param: 0.2
    entropy_coef: 0.01
    value_loss_coef: 1.0
    max_grad_norm: 1.0
    roa_cfg:
      regularization: {start_value: 0.0, end_value: 0.1, start_iteration: 2000, ramp_iterations: 3000}  # EP
      adaptation_lr: 2.0e-4
      adaptation_interval: 1
      adaptation_epochs: 1
      adaptation_mini_batches: 4
      history_rollout_interval: 20  # EP: every 20th rollout acts on the history latent
