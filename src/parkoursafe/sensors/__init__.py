"""Batched perception on the simulator: depth camera, 2-D ray fan, scan dots, contacts.

Every sensor sees the TERRAIN only: the ground plane and the box slots (geom group 0, the
world body's geoms 0..K), never the robot's own geoms (group 1). A real camera on the A1's head
sees no part of the robot at our mount and field of view; rays and scan dots describe the
terrain by definition; excluding the robot also keeps the kernels O(boxes) and independent of
the robot's collision model. Contacts are robot-vs-terrain pairs.

All outputs are zero-copy torch views of preallocated Warp arrays; updates are kernel launches
only (no host copies, no allocations, no synchronisation), recorded into CUDA graphs on GPU.
Sensors read the current state from ``sim.qpos`` (and the terrain from the simulator's per-world
geom arrays), so call them after ``sim.step`` / ``sim.reset``.
"""

from parkoursafe.sensors.config import (
  DEPTH_BACKENDS,
  ContactSensorConfig,
  DepthCameraConfig,
  RayFanConfig,
  ScanDotsConfig,
  SensorsConfig,
)
from parkoursafe.sensors.contacts import COLLISION_GROUPS, ContactSensor, collision_group
from parkoursafe.sensors.depth import DepthCamera, pixel_directions, vertical_fov_deg
from parkoursafe.sensors.rays import RayFan, encode_ray_distances, ray_angles
from parkoursafe.sensors.scan import ScanDots, grid_points
from parkoursafe.sensors.suite import Sensors

__all__ = [
  "DEPTH_BACKENDS", "SensorsConfig", "DepthCameraConfig", "RayFanConfig", "ScanDotsConfig", "ContactSensorConfig",
  "DepthCamera", "pixel_directions", "vertical_fov_deg",
  "RayFan", "ray_angles", "encode_ray_distances",
  "ScanDots", "grid_points",
  "ContactSensor", "COLLISION_GROUPS", "collision_group",
  "Sensors",
]
