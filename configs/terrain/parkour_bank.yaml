# Parkour curriculum bank (Extreme-Parkour-style terrains): 5 kinds x 10 levels x 4 variants.
# Level l has difficulty l / (num_levels - 1); every unlisted key keeps its default
# (see src/parkoursafe/terrain/config.py).
kinds: [flat, hurdles, gaps, steps, tilted]
num_levels: 10
num_variants: 4
seed: 0
terrain:
  max_boxes: 16
  num_waypoints: 8
  track_half_width: 1.0
  track_length: 12.0
  start_yaw_range: 0.1
  hurdles:
    height_easy: [0.1, 0.15]
    height_hard: [0.4, 0.5]
  gaps:
    gap_easy: [0.1, 0.2]
    gap_hard: [0.7, 0.8]
  steps:
    height_easy: [0.1, 0.15]
    height_hard: [0.4, 0.45]
  tilted:
    tilt_easy: [0.0, 0.05]
    tilt_hard: [0.35, 0.45]
