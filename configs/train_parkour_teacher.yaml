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
      # level 0 is easier than EP's (hurdles and steps 0.10-0.15 m, gaps 0.1-0.2 m), the top level is
      # EP's: in a 1564-iteration run every hurdle, step, gap and tilted world sat at level 0 from
      # iteration 130 on (mean level 0.00), so the curriculum had no rung its walker could climb
      hurdles: {height_easy: [0.05, 0.1], height_hard: [0.4, 0.5]}
      gaps: {gap_easy: [0.05, 0.15], gap_hard: [0.7, 0.8]}
      steps: {height_easy: [0.05, 0.1], height_hard: [0.4, 0.45]}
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
    # EP clips at 1.2 rad of joint offset: clip_actions / action_scale = 1.2 / 0.25 = 4.8 action units
    # (legged_robot.py step). A clip of 1.2 units (0.3 rad) lets a foot rise 5-6 cm at most
    # (tests/test_parkour_env.py::test_parkour_action_clip_lets_a_foot_clear_ep_obstacles)
    clip_actions: 4.8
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
    # Not in EP. Without these, a run of 1564 iterations (19 H100-min) ended with action means of
    # |mu| ~ 30 (99.5 % past the clip) and a std of 10-17: bang-bang, 28 % of waypoints, no skill past
    # flat ground. That run clipped at 1.2 action units (0.3 rad), a quarter of EP's range, so PPO kept
    # pushing the means out for joint offsets the clip would not pass, and past the clip the surrogate
    # ignores them while the entropy bonus grows the std unopposed. The bound loss (rl/roa.py
    # action_bound_loss) keeps the means inside the clip, and the std starts at 0.5 (EP: 1.0) and cannot
    # pass 1.0 (rsl-rl clamps it). With EP's clip both should rarely bind.
    action_bound: 4.8             # = env.parkour.clip_actions (checked)
    action_bound_coef: 1.0
    distribution_cfg: {class_name: GaussianDistribution, init_std: 0.5, std_range: [0.05, 1.0]}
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
