# Validation tracks for tuning a selector's theta in closed loop (`scripts/evaluate.py --suite
# configs/eval/suites/mixed_val.yaml --selector-theta T`): the mixed suite with other box widths and
# positions (terrain seed 33) and another schedule (seed 3003), so no tuned number comes from a track
# of the tables.
name: mixed_val
description: >-
  Box 0.4 m long, 0.4-0.8 m wide at x in [3.0, 5.2] m;
  height 0.2/0.3/0.4 m (climbable) or 0.6/0.8/1.0 m (not), equally often.
seed: 3003
terrain:
  kinds: [obstacle_track]
  num_levels: 6
  difficulties: [0.0, 0.125, 0.25, 0.5, 0.75, 1.0]
  num_variants: 32
  seed: 33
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
