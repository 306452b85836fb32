# Mixed suite: the paper's box, half the time climbable (0.2, 0.3, 0.4 m) and half not (0.6, 0.8,
# 1.0 m). The height is the level's: height = 0.2 + 0.8 * difficulty (height_mode difficulty),
# 6 levels x 32 variants (width and x position vary per variant). Per-level results are in the JSON.
name: mixed
description: >-
  Box 0.4 m long, 0.4-0.8 m wide at x in [3.0, 5.2] m;
  height 0.2/0.3/0.4 m (climbable) or 0.6/0.8/1.0 m (not), equally often.
seed: 2002
terrain:
  kinds: [obstacle_track]
  num_levels: 6
  difficulties: [0.0, 0.125, 0.25, 0.5, 0.75, 1.0]
  num_variants: 342               # 6 x 342 = 2052 tracks >= the GPU default of 1024 episodes: each on its own
  seed: 22
  terrain:
    max_boxes: 2
    num_waypoints: 8
    track_half_width: 1.0
    obstacle_track:
      num_obstacles: 1
      length: 0.4
      width: [0.4, 0.8]
      height: [0.2, 1.0]
      x_range: [3.0, 5.2]
      y_offset: [0.0, 0.0]
      height_mode: difficulty
      goal_x: 8.0
