"""Sensor configuration: depth camera, 2-D ray fan, scan dots, contacts (``configs/sensors.yaml``).

Every sensor sees the terrain only (geom group 0: the ground plane and the box slots), never
the robot's own geoms; see ``parkoursafe.sensors``.
"""

from __future__ import annotations

import dataclasses

from parkoursafe.config import bounded, choice

DEPTH_BACKENDS = ("warp", "mjw_rays", "mjw_render")


def _in_range(obj, *names: str) -> bool:
  """Whether these fields hold values inside their declared ranges. Cross-field checks run only
  then, so an out-of-range value is reported by the loader under its own key."""
  fields = {f.name: f for f in dataclasses.fields(obj)}
  for name in names:
    lo, hi = fields[name].metadata.get("range", (None, None))
    value = getattr(obj, name)
    for v in value if isinstance(value, (tuple, list)) else (value,):
      if not isinstance(v, (int, float)) or (lo is not None and v < lo) or (hi is not None and v > hi):
        return False
  return True


@dataclasses.dataclass(frozen=True)
class DepthCameraConfig:
  """Pinhole planar depth from the trunk camera, processed like Extreme Parkour.

  Raw image: width x height pixels, square pixels, `hfov_deg` horizontal field of view, planar
  depth (distance along the optical axis, metres). Processing, per delivered frame: crop
  (left, right, top, bottom pixels removed from the raw image) -> resize to out_width x
  out_height -> optional noise / dropout -> clip to [near, far] -> normalise to [-0.5, 0.5]
  by (depth - near) / (far - near) - 0.5 (= depth / far - 0.5 for near = 0). Misses read `far`.
  """

  enabled: bool = True
  backend: str = choice("warp", DEPTH_BACKENDS)
  width: int = bounded(106, 1, 4096)
  height: int = bounded(60, 1, 4096)
  hfov_deg: float = bounded(87.0, 1.0, 170.0)
  crop: tuple[int, int, int, int] = bounded((4, 4, 0, 2), 0, 4096)  # left, right, top, bottom
  out_width: int = bounded(87, 1, 4096)
  out_height: int = bounded(58, 1, 4096)
  resize: str = choice("bilinear", ("bilinear", "nearest"))
  near: float = bounded(0.0, 0.0, 100.0)
  far: float = bounded(2.0, 0.01, 100.0)
  # > far: a second delivered image of the same render normalised to [near, far_view] (`image_far`,
  # obs group "depth_far"), e.g. 6 m for Depth2Ray beside the student's 2 m. The render then reaches
  # far_view, and the main image clips each raw sample at `far` before resizing, so it is the same
  # as without the far view. 0 = none.
  far_view: float = bounded(0.0, 0.0, 100.0)
  # per-world pitch offset (deg, positive looks down) added to the model camera's nominal pitch
  # (RobotConfig.camera_pitch_deg); resampled uniformly in this range at every reset
  pitch_offset_deg: tuple[float, float] = bounded((-5.0, 5.0), -45.0, 45.0)
  update_every: int = bounded(5, 1, 10000)  # policy steps per refresh (5 -> 10 Hz at 50 Hz)
  latency: int = bounded(1, 0, 64)  # refreshes between capture and delivery
  noise_std: float = bounded(0.0, 0.0, 10.0)  # Gaussian depth noise (m), per output pixel
  dropout_prob: float = bounded(0.0, 0.0, 1.0)  # pixels that read `near` (a sensor hole)
  seed: int = bounded(0, 0, 2**31 - 1)

  def __post_init__(self):
    if not _in_range(self, "crop", "width", "height", "near", "far", "far_view", "pitch_offset_deg") or len(self.crop) != 4:
      return
    left, right, top, bottom = self.crop
    if left + right >= self.width:
      raise ValueError(f"crop: left + right = {left + right} leaves no column of width = {self.width}")
    if top + bottom >= self.height:
      raise ValueError(f"crop: top + bottom = {top + bottom} leaves no row of height = {self.height}")
    if self.near >= self.far:
      raise ValueError(f"near = {self.near} must be < far = {self.far}")
    if self.far_view and self.far_view <= self.far:
      raise ValueError(f"far_view = {self.far_view} must be 0 (none) or > far = {self.far}")
    lo, hi = self.pitch_offset_deg
    if lo > hi:
      raise ValueError(f"pitch_offset_deg: low {lo} > high {hi}")

  @property
  def render_far(self) -> float:
    """How far the render reaches: the farthest delivered range."""
    return max(self.far, self.far_view)

  @property
  def crop_width(self) -> int:
    return self.width - self.crop[0] - self.crop[1]

  @property
  def crop_height(self) -> int:
    return self.height - self.crop[2] - self.crop[3]


@dataclasses.dataclass(frozen=True)
class RayFanConfig:
  """Horizontal rays in the robot's yaw frame (ABS: 11 rays over +-45 deg, 0.1-6 m, log2)."""

  enabled: bool = True
  num_rays: int = bounded(11, 1, 4096)
  # rays spread evenly over [-fov/2, +fov/2] (both ends included); 360 = a full circle
  # (n rays 360/n apart starting at -180 deg, the ends not duplicated)
  fov_deg: float = bounded(90.0, 0.0, 360.0)
  min_range: float = bounded(0.1, 0.0, 1000.0)
  max_range: float = bounded(6.0, 0.001, 1000.0)
  # ray origin relative to the base, in the yaw frame (x forward, y left, z up), metres
  origin_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)

  def __post_init__(self):
    if not _in_range(self, "min_range", "max_range"):
      return
    if self.min_range >= self.max_range:
      raise ValueError(f"min_range = {self.min_range} must be < max_range = {self.max_range}")
    if self.min_range <= 0.0:
      raise ValueError(f"min_range = {self.min_range} must be > 0 (the log encoding needs d > 0)")


@dataclasses.dataclass(frozen=True)
class ScanDotsConfig:
  """Terrain heights on an nx x ny grid in the yaw frame, relative to the base (hit_z - base_z)."""

  enabled: bool = True
  x_range: tuple[float, float] = (-0.45, 1.2)  # forward, metres (Extreme Parkour: 12 points)
  num_x: int = bounded(12, 1, 1024)
  y_range: tuple[float, float] = (-0.75, 0.75)  # left, metres (11 points)
  num_y: int = bounded(11, 1, 1024)
  # vertical rays start cast_height above the base and look max_drop + cast_height down;
  # heights are clipped to [-max_drop, cast_height] and misses read -max_drop
  cast_height: float = bounded(5.0, 0.01, 1000.0)
  max_drop: float = bounded(5.0, 0.01, 1000.0)

  def __post_init__(self):
    for name in ("x_range", "y_range"):
      lo, hi = getattr(self, name)
      if lo > hi:
        raise ValueError(f"{name}: low {lo} > high {hi}")


@dataclasses.dataclass(frozen=True)
class ContactSensorConfig:
  """Per-foot contact flags/forces, foot side contacts, body-group collision flags (vs terrain)."""

  enabled: bool = True
  foot_force_threshold: float = bounded(1.0, 0.0, 1e6)  # N of normal force for a foot contact
  collision_force_threshold: float = bounded(0.1, 0.0, 1e6)  # N of net force for a body collision
  # a foot contact with a box counts as a side contact when |normal_z| < this (0.5: the contact
  # normal is within 30 deg of horizontal)
  side_normal_max_z: float = bounded(0.5, 0.0, 1.0)


@dataclasses.dataclass(frozen=True)
class SensorsConfig:
  depth: DepthCameraConfig = dataclasses.field(default_factory=DepthCameraConfig)
  rays: RayFanConfig = dataclasses.field(default_factory=RayFanConfig)
  scan: ScanDotsConfig = dataclasses.field(default_factory=ScanDotsConfig)
  contacts: ContactSensorConfig = dataclasses.field(default_factory=ContactSensorConfig)
  graph_capture: bool = True  # CUDA only: each sensor records its update into CUDA graphs
