# configs/train_depth2ray_far_cpu.yaml with its bases merged in
# base chain: configs/train_depth2ray_far_cpu.yaml -> configs/train_depth2ray_far.yaml -> configs/train_depth2ray.yaml
env:
  num_envs: 128
  seed: 7
  terrain:
    kinds: [obstacle_track, flat]
    num_levels: 1
    num_variants: 128
    seed: 0
    terrain:
      max_boxes: 4
      obstacle_track:
        num_obstacles: 1
        width: [0.4, 0.8]
        height: [0.6, 1.0]
        x_range: [3.0, 5.2]
        y_offset: [-0.3, 0.3]
        goal_x: 8.0
  reward: {only_positive_rewards: true}
  task: {episode_length_s: 9.0, timer_randomization_s: 2.0, terminate_on_trunk_contact: true}
  rays: {num_rays: 11, fov_deg: 90.0, min_range: 0.1, max_range: 6.0}
  depth: {out_width: 87, out_height: 58, far: 6.0, update_every: 5, latency: 1}
  obs: {use_depth: true, ray_source: privileged}
model:
  depth_height: 58
  depth_width: 87
  frames: 1
  widths: [16, 32, 64, 128]
  num_rays: 11
  min_range: 0.1
  max_range: 6.0
  depth_far: 6.0
data: {num_samples: 60000, val_fraction: 0.2, random_action_scale: 0.3, policy_action_noise: 0.5}
train: {epochs: 12, batch_size: 512, learning_rate: 0.001, seed: 0}
