# /tmp/cpuft/clip4.8.yaml with its bases merged in
# base chain: /tmp/cpuft/clip4.8.yaml -> /work/main/configs/train_parkour_teacher.yaml
iterations: 15000
env:
  num_envs: 96
  seed: 0
  sim:
    pd: {kp: 40.0, kd: 1.0, action_scale: 0.25}
    reset: {base_height: 0.42}
  terrain:
    kinds: [hurdles, steps, obstacle_track]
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
      gaps:
        gap_easy: [0.05, 0.15]
        gap_hard: [0.7, 0.8]
      steps:
        height_easy: [0.05, 0.1]
        height_hard: [0.4, 0.45]
      tilted:
        tilt_easy: [0.0, 0.05]
        tilt_hard: [0.35, 0.45]
      obstacle_track:
        num_obstacles: 1
        width: [0.4, 0.8]
        height: [0.1, 0.45]
        height_mode: difficulty
        x_range: [3.0, 5.2]
        y_offset: [0.0, 0.0]
        goal_x: 8.0
  task: {episode_length_s: 20.0, timer_randomization_s: 0.0, max_roll: 1.5, max_pitch: 1.5,
    min_base_height: 0.12, terminate_on_trunk_contact: false}
  parkour:
    reach_radius: 0.2
    reach_delay_s: 0.1
    speed_range: [0.4, 1.2]
    speed_resample_s: 0.0
    min_base_z: -0.25
    success_bootstraps: true
    clip_actions: 4.8
  curriculum: {enabled: true, max_init_level: 3, promote_fraction: 0.8, demote_fraction: 0.5,
    top_level: random}
  domain_rand:
    added_mass: [0.0, 3.0]
    com_offset: [-0.2, 0.2]
    friction: [0.6, 2.0]
    kp_factor: [0.8, 1.2]
    kd_factor: [0.8, 1.2]
    push_interval_s: 8.0
    push_max_vel_xy: 0.5
  reward: {w_tracking_goal_vel: 1.5, w_tracking_yaw: 0.5, w_lin_vel_z: -1.0, w_ang_vel_xy: -0.05,
    w_orientation: -1.0, w_dof_acc: -2.5e-07, w_collision: -10.0, w_action_rate: -0.1,
    w_delta_torques: -1.0e-07, w_torques: -1.0e-05, w_hip_pos: -0.5, w_dof_error: -0.04,
    w_feet_stumble: -1.0, w_feet_edge: -1.0, only_positive_rewards: true}
train:
  seed: 0
  num_steps_per_env: 24
  save_interval: 50
  obs_groups:
    actor: [proprio, scan, priv, history]
    critic: [proprio, scan, priv, lin_vel]
  actor:
    class_name: parkoursafe.rl.roa:ROAActor
    scan_encoder_dims: [128, 64, 32]
    priv_encoder_dims: [64, 20]
    history_encoder: conv
    hidden_dims: [512, 256, 128]
    activation: elu
    action_bound: 4.8
    action_bound_coef: 1.0
    distribution_cfg:
      class_name: GaussianDistribution
      init_std: 0.5
      std_range: [0.05, 1.0]
  critic:
    class_name: MLPModel
    hidden_dims: [512, 256, 128]
    activation: elu
  algorithm:
    class_name: parkoursafe.rl.roa:ROAPPO
    learning_rate: 0.0002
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
      regularization: {start_value: 0.0, end_value: 0.1, start_iteration: 2000, ramp_iterations: 3000}
      adaptation_lr: 0.0002
      adaptation_interval: 1
      adaptation_epochs: 1
      adaptation_mini_batches: 4
      history_rollout_interval: 20
