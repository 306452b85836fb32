# configs/train_parkour_student_handover_uniform.yaml with its bases merged in
# base chain: configs/train_parkour_student_handover_uniform.yaml -> configs/train_parkour_student_handover.yaml -> configs/train_parkour_student_gpu.yaml -> configs/train_parkour_student.yaml
iterations: 3000
env:
  num_envs: 2048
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
      steps:
        height_easy: [0.05, 0.1]
        height_hard: [0.4, 0.45]
      obstacle_track:
        num_obstacles: 1
        width: [0.4, 0.8]
        height: [0.1, 0.45]
        height_mode: difficulty
        x_range: [3.0, 5.2]
        y_offset: [0.0, 0.0]
        goal_x: 8.0
        waypoint_on_box: false
  task: {episode_length_s: 20.0, timer_randomization_s: 0.0, max_roll: 1.5, max_pitch: 1.5,
    min_base_height: 0.12, terminate_on_trunk_contact: false, heading_target_range: 0.0}
  parkour:
    reach_radius: 0.2
    reach_delay_s: 0.1
    speed_range: [0.4, 1.2]
    speed_resample_s: 0.0
    joint_reset_noise: [0.0, 0.0]
    random_initial_episode_length: false
    min_base_z: -0.25
    success_bootstraps: true
    waypoint_pass: true
  curriculum: {enabled: false, rule: track, max_init_level: 3, promote_fraction: 0.8,
    demote_fraction: 0.5, top_level: random}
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
    w_feet_stumble: -1.0, w_feet_edge: -1.0, only_positive_rewards: true, feet_edge_source: scan,
    lin_vel_z_off_flat: 1.0, orientation_off_flat: 1.0}
  depth:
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
  obs: {use_depth: true, use_rays: true}
distill:
  seed: 0
  num_steps_per_env: 120
  gradient_length: 24
  learning_rate: 0.001
  max_grad_norm: 1.0
  yaw_weight: 1.0
  teacher_latent: history
  init_from_teacher: true
  teacher_steps_iterations: 5
  beta_decay_iterations: 40
  latent_weight: 1.0
  save_interval: 50
  print_progress: true
  student:
    depth_height: 58
    depth_width: 87
    proprio_dim: 53
    yaw_slots: [6, 8]
    terrain_class_slots: [11, 13]
    hide_terrain_class: true
    conv_channels: [16, 32, 64]
    depth_feature_dim: 32
    combine_hidden: 128
    latent_dim: 32
    gru_hidden: 512
    yaw_scale: 1.5
    yaw_source: goal_corrected
    activation: elu
  lead_in:
    avoid_policy: assets/policies/avoid/policy.pt
    kinds: [obstacle_track]
    fraction: 0.75
    handover_distance: [1.0, 3.0]
