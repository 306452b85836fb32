"""Box-world terrains: K boxes per world + a ground plane, from pure (seed, difficulty) generators."""

from parkoursafe.terrain.bank import TerrainBank, variant_seed
from parkoursafe.terrain.boxes import (
  IDENTITY_QUAT,
  PARK_HALF,
  PARK_Z,
  BoxTerrain,
  box_corners,
  make_terrain,
  park_unused,
  quat_to_mat,
  rpy_quat,
  surface_height,
  yaw_quat,
)
from parkoursafe.terrain.config import (
  KINDS,
  FlatConfig,
  GapsConfig,
  HurdlesConfig,
  ObstacleTrackConfig,
  StepsConfig,
  TerrainBankConfig,
  TerrainConfig,
  TiltedConfig,
)
from parkoursafe.terrain.generators import (
  GENERATORS,
  fit_waypoints,
  flat,
  gaps,
  generate,
  hurdles,
  obstacle_track,
  scaled_range,
  steps,
  tilted,
)

__all__ = [
  "BoxTerrain", "PARK_Z", "PARK_HALF", "IDENTITY_QUAT", "park_unused", "make_terrain", "yaw_quat", "rpy_quat",
  "quat_to_mat", "box_corners", "surface_height",
  "KINDS", "TerrainConfig", "TerrainBankConfig", "FlatConfig", "ObstacleTrackConfig", "HurdlesConfig",
  "GapsConfig", "StepsConfig", "TiltedConfig",
  "GENERATORS", "generate", "flat", "obstacle_track", "hurdles", "gaps", "steps", "tilted", "scaled_range",
  "fit_waypoints",
  "TerrainBank", "variant_seed",
]
