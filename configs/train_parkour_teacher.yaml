# Parkour teacher (paper Sec. III-B, phase 1; Extreme Parkour, Cheng et al. 2023): PPO + ROA with
# scan dots and privileged physics on the terrain curriculum. Unlisted keys keep their defaults
# (src/parkoursafe/envs/parkour.py, envs/curriculum.py, envs/parkour_rewards.py, rl/algorithms/roa.py).
iterations: 15000                 # EP: 10-15k iterations (~8-10 h on an RTX 3090 at 6144 envs)
env:
  num_envs: 6144
  seed: 0
  sim:
    # robot.collision_geoms stays "urdf": EP's a1.urdf (HEAD d2ffe27) has the same hip (r 0.046 m) and
    # thigh-shoulder (r 0.041 m) collision cylinders as ours (example-robot-data), so there is nothing to remove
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
      track_length: 16.0          # 6 hurdles 1.2-2.2 m apart need up to 15 m (EP's terrains are 18 m long)
      start_yaw_range: 0.1
      # Extreme Parkour's ranges (utils/terrain.py make_terrain, difficulty d = level / 9). Box terrains
      # carry no height-field roughness (EP adds +-2-6 cm to every parkour terrain): every bump would be a
      # box slot of its own, and collision work grows with the slots per world; the tops stay flat.
      hurdles:                    # EP: 6 hurdles, height U[0.1 + 0.1 d, 0.15 + 0.25 d), thickness 0.1 + 0.3 d,
        num_hurdles: 6            # 1.2-2.2 m apart
        spacing: [1.2, 2.2]
        thickness: [0.1, 0.1]
        thickness_hard: [0.4, 0.4]
        height_easy: [0.1, 0.15]
        height_hard: [0.2, 0.4]
      gaps:                       # EP: gap 0.1 + 0.7 d, pit depth U(0.2, 1.0); 4 gaps (EP 6) fit our 16 m tracks
        gap_easy: [0.1, 0.1]
        gap_hard: [0.8, 0.8]
        pit_depth_range: [0.2, 1.0]
      steps: {height_easy: [0.1, 0.1], height_hard: [0.45, 0.45]}   # EP: step height 0.1 + 0.35 d
      tilted: {tilt_easy: [0.0, 0.05], tilt_hard: [0.35, 0.45], pit_depth_range: [0.2, 1.0]}  # EP pit: U(0.2, 1.0)
      obstacle_track:             # the paper's boxes, at climbable heights growing with the level
        num_obstacles: 1
        width: [0.4, 0.8]
        height: [0.1, 0.45]
        height_mode: difficulty
        x_range: [3.0, 5.2]
        y_offset: [0.0, 0.0]
        goal_x: 8.0
        waypoint_on_box: true     # else in ~55 % of the variants no waypoint lies on the box: going round scores as climbing
  task:
    episode_length_s: 20.0        # EP
    timer_randomization_s: 0.0
    max_roll: 1.5                 # EP's roll/pitch cut-offs (rad)
    max_pitch: 1.5
    min_base_height: 0.0          # EP has no base-height termination; the pits' floor: parkour.min_base_z
    terminate_on_trunk_contact: false
  parkour:
    reach_radius: 0.2             # EP: next goal within 0.2 m ...
    reach_delay_s: 0.1            # ... after 0.1 s there
    # EP: U(0.3, 0.8) m/s, resampled every 6 s. The selector needs a parkour policy that is fast where it
    # climbs (the avoid policy runs ~3 m/s), but EP's range stays until the curriculum climbs on it; it is
    # widened then, with a measurement (and 0.8 x speed x 20 s is capped at the track by the curriculum)
    speed_range: [0.3, 0.8]
    speed_resample_s: 6.0
    joint_reset_noise: [0.0, 0.9] # EP: default + U(0, 0.9) rad per joint, clipped to the A1's joint ranges
    random_initial_episode_length: true   # EP: init_at_random_ep_len
    min_base_z: -0.25             # base below the start surface by this: fell (EP: z < -0.25)
    success_bootstraps: true
    # EP clips at 1.2 rad of joint offset: clip_actions / action_scale = 1.2 / 0.25 = 4.8 action units
    # (legged_robot.py step). A clip of 1.2 units (0.3 rad) lets a foot rise 5-6 cm at most
    # (tests/test_parkour_env.py::test_parkour_action_clip_lets_a_foot_clear_ep_obstacles)
    clip_actions: 4.8
  curriculum:                     # EP: up above 0.8 x v_cmd x 20 s covered, down below 0.4 x; start at 0-5
    enabled: true
    rule: command
    max_init_level: 5
    promote_fraction: 0.8
    demote_fraction: 0.4
    cap_at_track: true            # our tracks are shorter than EP's 0.8 x 0.8 m/s x 20 s = 12.8 m (envs/curriculum.py)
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
    feet_edge_source: boxes       # EP's x-edge band (12.5 cm short of a riser, 2.5 cm onto it) from the box geometry
    lin_vel_z_off_flat: 0.5       # EP's gating off flat ground
    orientation_off_flat: 0.0
  obs:                            # EP: heading and scan dots refreshed every 5th step, no heading in the history
    heading_update_every: 5
    scan_update_every: 5
    history_zero_heading: true
train:
  seed: 0
  num_steps_per_env: 24
  save_interval: 100
  obs_groups:                     # lin_vel last: the actor's velocity slot (EP's priv_explicit), estimated in rollouts
    actor: [proprio, scan, priv, history, lin_vel]
    critic: [proprio, scan, priv, lin_vel, history]   # EP's critic sees the whole observation, the history too
  actor:
    class_name: parkoursafe.rl.algorithms.roa:ROAActor
    scan_encoder_dims: [128, 64, 32]
    priv_encoder_dims: [64, 20]   # DESIGN: 29 -> 64 -> 20
    history_encoder: conv         # EP's 1-D conv encoder over the 10-step history -> 20
    velocity_group: lin_vel       # EP's estimator: proprio -> base velocity (128, 64), fed to the backbone
    estimator_dims: [128, 64]
    hidden_dims: [512, 256, 128]
    activation: elu
    # Not in EP: the bound loss (rl/algorithms/roa.py action_bound_loss) keeps the action means inside the clip. A run of
    # 1564 iterations (19 H100-min) without it ended with |mu| ~ 30 (99.5 % past a clip of 1.2 units) and a
    # std of 10-17: bang-bang, 28 % of waypoints. With EP's clip (4.8 units) it should rarely bind; it costs
    # nothing where it does not. The std is EP's: 1.0 at the start, unclamped (rsl-rl clamps to 1e-6..1e6 only).
    action_bound: 4.8             # = env.parkour.clip_actions (checked)
    action_bound_coef: 1.0
    distribution_cfg: {class_name: GaussianDistribution, init_std: 1.0}
  critic:
    class_name: MLPModel
    hidden_dims: [512, 256, 128]
    activation: elu
  algorithm:
    class_name: parkoursafe.rl.algorithms.roa:ROAPPO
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
      adaptation_interval: 20       # EP: the history encoder's update every 20th iteration, 5 epochs x 4 mini-batches
      adaptation_epochs: 5
      adaptation_mini_batches: 4
      history_rollout_interval: 20  # EP: every 20th rollout acts on the history latent
      estimator_lr: 1.0e-4          # EP: estimator.learning_rate
