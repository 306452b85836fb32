# Paper Sec. IV-A obstacle track: one raised box 0.4 m long (x), 0.4-0.8 m wide (y),
# 0.6-1.0 m tall, centre x in [3.0, 5.2] m, on flat ground; goal at x = 8 m.
# Difficulty is ignored (height_mode: uniform); num_levels 1 -> every terrain at difficulty 0.
kinds: [obstacle_track]
num_levels: 1
num_variants: 256
seed: 0
terrain:
  max_boxes: 16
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
