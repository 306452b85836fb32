# Validation tracks weighted toward the 0.2 m box, for choosing an avoid-first selector's theta in closed loop:
# there the avoid policy runs into a box under its ray fan and the hand-over decides the episode, and in
# mixed_val (one level in six) too few episodes hold one to tell candidates apart. Three levels in eight are
# 0.2 m boxes; the other five span mixed's heights (0.3 to 1.0 m), so handing over in front of a box the
# student cannot climb still costs. Its own terrain seed (44) and schedule (4004): no track of the tables.
name: mixed_val_low
description: >-
  Box 0.4 m long, 0.4-0.8 m wide at x in [3.0, 5.2] m;
  height 0.2 m in three levels of eight, 0.3/0.4 m (climbable) or 0.6/0.8/1.0 m (not) in the others.
seed: 4004
terrain:
  kinds: [obstacle_track]
  num_levels: 8
  difficulties: [0.0, 0.0, 0.0, 0.125, 0.25, 0.5, 0.75, 1.0]
  num_variants: 32
  seed: 44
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
