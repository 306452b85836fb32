# Batched perception (parkoursafe.sensors.config.SensorsConfig). Every key is optional; these are
# the defaults. Every sensor sees the terrain only (ground plane + boxes), never the robot.
depth:
  enabled: true
  backend: warp              # warp | mjw_rays | mjw_render (all exact; warp is the fastest, docs/sensors.md)
  width: 106                 # raw image, pixels
  height: 60
  hfov_deg: 87.0             # horizontal field of view, square pixels (vertical: 56.5 deg)
  crop: [4, 4, 0, 2]         # pixels removed left, right, top, bottom -> 98 x 58
  out_width: 87              # delivered image
  out_height: 58
  resize: bilinear           # bilinear | nearest
  near: 0.0                  # clip range (m); misses read far
  far: 2.0
  pitch_offset_deg: [-5.0, 5.0]  # per-world offset on the model camera's pitch, drawn at each reset
  update_every: 5            # policy steps per refresh: 10 Hz at 50 Hz
  latency: 1                 # refreshes between capture and delivery
  noise_std: 0.0             # Gaussian depth noise (m)
  dropout_prob: 0.0          # pixels reading `near`
  seed: 0
rays:
  enabled: true
  num_rays: 11               # ABS: 11 rays over +-45 deg
  fov_deg: 90.0              # 360: a full circle
  min_range: 0.1
  max_range: 6.0
  origin_offset: [0.0, 0.0, 0.0]  # from the base, yaw frame (m)
scan:
  enabled: true
  x_range: [-0.45, 1.2]      # Extreme Parkour's 12 x 11 grid, yaw frame (m)
  num_x: 12
  y_range: [-0.75, 0.75]
  num_y: 11
  cast_height: 5.0           # rays start this far above the base
  max_drop: 5.0              # heights below -max_drop (and misses) read -max_drop
contacts:
  enabled: true
  foot_force_threshold: 1.0       # N
  collision_force_threshold: 0.1  # N
  side_normal_max_z: 0.5          # |n_z| below this on a box = a side contact
graph_capture: true
