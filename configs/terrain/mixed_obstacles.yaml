# Obstacle track mixing climbable and unclimbable boxes for the policy selector: heights span
# 0.2-1.0 m and scale with difficulty (height_mode: difficulty), 2 obstacles, small y offsets.
kinds: [obstacle_track]
num_levels: 9
num_variants: 32
seed: 1
terrain:
  obstacle_track:
    num_obstacles: 2
    height: [0.2, 1.0]
    height_mode: difficulty
    y_offset: [-0.3, 0.3]
