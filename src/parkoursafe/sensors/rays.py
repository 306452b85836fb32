"""2-D ray fan: horizontal rays in the robot's yaw frame (the avoid policy's exteroception, ABS).

Rays leave base + Rz(yaw) origin_offset horizontally at yaw + angle_i and stop at the first
terrain geom (plane + boxes, never the robot). Distances are clipped to [min_range, max_range]
(a miss reads max_range) and also given log-encoded, by ``kernels.ray_encoding`` (log2), once.
"""

from __future__ import annotations

import math

import numpy as np
import torch
import warp as wp

from parkoursafe.config import validate
from parkoursafe.sensors import kernels
from parkoursafe.sensors._common import GraphRunner, terrain_box_count
from parkoursafe.sensors.config import RayFanConfig


def ray_angles(cfg: RayFanConfig) -> np.ndarray:
  """(num_rays,) ray angles (rad) relative to the heading, increasing (right to left).

  fov < 360: evenly over [-fov/2, fov/2], both ends included (one ray: straight ahead);
  fov = 360: a full circle, 360/n apart from -180 deg, the ends not duplicated.
  """
  n, fov = cfg.num_rays, math.radians(cfg.fov_deg)
  if cfg.fov_deg >= 360.0:
    return -math.pi + 2 * math.pi * np.arange(n) / n
  if n == 1:
    return np.zeros(1)
  return np.linspace(-fov / 2, fov / 2, n)


def encode_ray_distances(d: torch.Tensor) -> torch.Tensor:
  """Applies the policy's ray encoding (``kernels.ray_encoding``, log2) to a (N, R) tensor of
  distances: the same Warp function RayFan uses. Allocates; for tests and offline use."""
  d = d.detach().to(torch.float32).contiguous()
  out = torch.empty_like(d)
  device = "cpu" if d.device.type == "cpu" else f"cuda:{d.device.index or 0}"
  with wp.ScopedDevice(device):
    wp.launch(kernels.encode_rays, dim=tuple(d.shape), inputs=[wp.from_torch(d)], outputs=[wp.from_torch(out)])
  return out


class RayFan:
  """Outputs (torch views, (N, num_rays), updated in place by `update()`):
    distances  metres, clipped to [min_range, max_range]; misses read max_range
    encoded    ray_encoding(distances) = log2(distances)
  """

  def __init__(self, sim, cfg: RayFanConfig | None = None, graph_capture: bool = True):
    self.cfg = cfg = cfg or RayFanConfig()
    validate(cfg, "<RayFanConfig>")
    self.sim = sim
    self.num_worlds = n = sim.num_worlds
    self.num_boxes = terrain_box_count(sim)
    self.angles = ray_angles(cfg)
    self._runner = GraphRunner(sim.device, graph_capture)
    with wp.ScopedDevice(sim.device):
      self.angles_wp = wp.array(self.angles.astype(np.float32), dtype=float)
      self.dist_wp = wp.full((n, cfg.num_rays), cfg.max_range, dtype=float)
      self.enc_wp = wp.zeros((n, cfg.num_rays), dtype=float)
    self._offset = wp.vec3(*cfg.origin_offset)
    self.distances = wp.to_torch(self.dist_wp)
    self.encoded = wp.to_torch(self.enc_wp)

  def _body(self) -> None:
    sim, cfg = self.sim, self.cfg
    wp.launch(kernels.ray_fan, dim=(self.num_worlds, cfg.num_rays),
              inputs=[sim.d.qpos, sim.d.geom_xpos, sim.d.geom_xmat, sim.m.geom_size, self.num_boxes, self.angles_wp,
                      self._offset, cfg.min_range, cfg.max_range],
              outputs=[self.dist_wp, self.enc_wp])

  def update(self) -> None:
    """Casts the fan from the current state (call after the simulator's step or reset)."""
    self._runner.run("update", self._body)

  def origins_and_directions(self, w: int) -> tuple[np.ndarray, np.ndarray]:
    """World-frame ray origin (3,) and directions (R, 3) of world w now (synchronises; tests, plots)."""
    q = self.sim.qpos[w].detach().cpu().double().numpy()
    yaw = math.atan2(2 * (q[3] * q[6] + q[4] * q[5]), 1 - 2 * (q[5] ** 2 + q[6] ** 2))
    c, s = math.cos(yaw), math.sin(yaw)
    ox, oy, oz = self.cfg.origin_offset
    origin = q[:3] + np.array([c * ox - s * oy, s * ox + c * oy, oz])
    a = yaw + self.angles
    return origin, np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1)
