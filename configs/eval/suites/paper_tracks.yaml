# Paper Sec. IV-A tracks: flat ground, one raised box 0.4 m long (x), 0.4-0.8 m wide (y),
# 0.6-1.0 m high, centre x in [3.0, 5.2] m; the goal 8 m ahead. Every episode slot (world w,
# its k-th episode) gets the bank terrain the schedule seed picks, the same for every method.
name: paper_tracks
description: >-
  Paper Sec. IV-A: one box 0.4 m long, 0.4-0.8 m wide, 0.6-1.0 m high at x in [3.0, 5.2] m;
  goal at x = 8 m.
seed: 1001
terrain:
  kinds: [obstacle_track]
  num_levels: 1
  num_variants: 2048              # >= the GPU default of 1024 episodes: each one on a track of its own
  seed: 11
  terrain:
    max_boxes: 2
    num_waypoints: 8
    track_half_width: 1.0
    obstacle_track:
      num_obstacles: 1
      length: 0.4
      width: [0.4, 0.8]
      height: [0.6, 1.0]
      x_range: [3.0, 5.2]
      y_offset: [0.0, 0.0]
      height_mode: uniform
      goal_x: 8.0
