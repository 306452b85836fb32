# configs/train_selector_teacher_clip48_ray.yaml with its bases merged in
# base chain: configs/train_selector_teacher_clip48_ray.yaml -> configs/train_selector_teacher_ray.yaml -> configs/train_selector.yaml
seed: 0
dataset: ''
cell: model=lstm,n=50,input=ray
collect:
  parkour_policy: assets/policies/parkour_teacher_clip48_cpu/policy.pt
  teacher_groups: [proprio, scan, priv, history]
  depth2ray: ''
  inputs: [ray]
  steps: 1500
  chunk_steps: 100
  refresh_every: 5
  val_fraction: 0.2
  shard_episodes: 4096
  env:
    num_envs: 256
    seed: 0
    sim:
      pd: {kp: 40.0, kd: 1.0, action_scale: 0.25}
      reset: {base_height: 0.42}
    terrain:
      kinds: [obstacle_track]
      num_levels: 9
      num_variants: 32
      seed: 1
      terrain:
        max_boxes: 4
        num_waypoints: 8
        track_half_width: 1.0
        track_length: 12.0
        start_yaw_range: 0.1
        obstacle_track:
          num_obstacles: 1
          length: 0.4
          width: [0.4, 0.8]
          height: [0.2, 1.0]
          height_mode: difficulty
          x_range: [3.0, 5.2]
          y_offset: [0.0, 0.0]
          goal_x: 8.0
    task: {episode_length_s: 20.0, timer_randomization_s: 0.0, max_roll: 1.5, max_pitch: 1.5,
      terminate_on_trunk_contact: false, stall_terminate_s: 5.0, stall_speed: 0.1}
    curriculum: {enabled: false}
    obs: {use_depth: false, use_rays: true}
    avoid_obs: {time_horizon_s: 9.0}
    depth: {far_view: 6.0}
samples: {horizon: 100, failure_reward: 0.0, pad_start: true}
predictor:
  mlp_hidden: [128, 64]
  lstm_hidden: 64
  dropout: 0.2
train: {lr: 0.001, weight_decay: 0.0001, batch_size: 1024, epochs: 20, max_samples_per_epoch: 200000,
  threshold_criterion: balanced_accuracy}
grid:
  models: [mlp, lstm]
  histories: [50, 20, 10]
  inputs: [ray]
closed_loop:
  enabled: true
  eval_config: configs/eval/teacher_clip48_as_parkour.yaml
  suite: configs/eval/suites/mixed_val.yaml
  episodes: 64
  quantiles: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95]
