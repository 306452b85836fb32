# Depth2Ray (paper Sec. III-D): a ResNet-18-style CNN from depth to the avoid policy's 11-ray fan,
# trained on (frame, privileged rays) pairs collected on avoid tracks (the avoid env of
# configs/train_avoid.yaml plus the depth camera). Unlisted keys keep their defaults (rl/models/depth2ray.py).
env:
  num_envs: 2048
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
  reward:
    only_positive_rewards: true
  task:
    episode_length_s: 9.0
    timer_randomization_s: 2.0
    terminate_on_trunk_contact: true
  rays:
    num_rays: 11
    fov_deg: 90.0
    min_range: 0.1
    max_range: 6.0
  depth:                          # the student's camera (Extreme Parkour's): 87 x 58, 0-2 m, 10 Hz, 1 refresh late ...
    out_width: 87
    out_height: 58
    far: 2.0
    # ... with a 6 m view of the same render for this net (obs "depth_far"; the 2 m image is unchanged).
    # At 2 m a box 2-6 m ahead is invisible while its rays already read it: a net on 2 m frames had a
    # ray error no better than always predicting the mean rays (0.307 vs 0.301 m), on 6 m 0.183 vs 0.310 m
    far_view: 6.0
    update_every: 5
    latency: 1
  obs:
    use_depth: true
    ray_source: privileged        # labels: the privileged fan
model:
  depth_height: 58
  depth_width: 87
  frames: 1                       # one frame: the selector's window already holds the history (K > 1: frames as channels)
  depth_far: 6.0                  # trained on the far view (rl/models/depth2ray.py camera_view picks it)
  widths: [16, 32, 64, 128]       # BasicBlocks [2, 2, 2, 2]
  num_rays: 11
  min_range: 0.1
  max_range: 6.0
data:
  num_samples: 200000             # 2048 worlds x ~98 refreshes (~490 env steps)
  val_fraction: 0.2               # held-out worlds
  random_action_scale: 0.3        # used without --avoid-policy
  policy_action_noise: 0.5        # with it: smooth noise on its actions, so detours vary (a deterministic policy takes one per track)
train:
  epochs: 30
  batch_size: 512
  learning_rate: 1.0e-3
  seed: 0
