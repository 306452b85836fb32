"""Scan dots: terrain heights on a grid around the robot, in its yaw frame, relative to the base.

Grid point (x_i, y_j) of the yaw frame maps to world xy = base_xy + Rz(yaw) (x_i, y_j); a ray
from cast_height above the base goes straight down to the first terrain geom (plane + boxes,
never the robot). Output: hit_z - base_z, clipped to [-max_drop, cast_height]; a miss (nothing
within cast_height + max_drop) reads -max_drop. Order: x-major (index i * num_y + j), as
legged_gym's measured_points (meshgrid 'ij').
"""

from __future__ import annotations

import math

import numpy as np
import warp as wp

from parkoursafe.config import validate
from parkoursafe.sensors import kernels
from parkoursafe.sensors._common import GraphRunner, terrain_box_count
from parkoursafe.sensors.config import ScanDotsConfig


def grid_points(cfg: ScanDotsConfig) -> np.ndarray:
  """(num_x * num_y, 2) yaw-frame grid points, x-major."""
  x = np.linspace(*cfg.x_range, cfg.num_x)
  y = np.linspace(*cfg.y_range, cfg.num_y)
  gx, gy = np.meshgrid(x, y, indexing="ij")
  return np.stack([gx.ravel(), gy.ravel()], axis=1)


class ScanDots:
  """Outputs (torch views, updated in place by `update()`):
    heights       (N, num_x * num_y) hit_z - base_z (m)
    heights_grid  (N, num_x, num_y) the same memory
  """

  def __init__(self, sim, cfg: ScanDotsConfig | None = None, graph_capture: bool = True):
    self.cfg = cfg = cfg or ScanDotsConfig()
    validate(cfg, "<ScanDotsConfig>")
    self.sim = sim
    self.num_worlds = n = sim.num_worlds
    self.num_boxes = terrain_box_count(sim)
    self.points = grid_points(cfg)
    self.num_points = len(self.points)
    self._runner = GraphRunner(sim.device, graph_capture)
    with wp.ScopedDevice(sim.device):
      self.points_wp = wp.array(self.points.astype(np.float32), dtype=wp.vec2)
      self.heights_wp = wp.zeros((n, self.num_points), dtype=float)
    self.heights = wp.to_torch(self.heights_wp)
    self.heights_grid = self.heights.view(n, cfg.num_x, cfg.num_y)

  def _body(self) -> None:
    sim, cfg = self.sim, self.cfg
    wp.launch(kernels.scan_dots, dim=(self.num_worlds, self.num_points),
              inputs=[sim.d.qpos, sim.d.geom_xpos, sim.d.geom_xmat, sim.m.geom_size, self.num_boxes, self.points_wp,
                      cfg.cast_height, cfg.max_drop],
              outputs=[self.heights_wp])

  def update(self) -> None:
    """Samples the heights at the current state (call after the simulator's step or reset)."""
    self._runner.run("update", self._body)

  def ray_origins(self, w: int) -> np.ndarray:
    """World-frame origins (P, 3) of world w's vertical rays now (synchronises; tests, plots)."""
    q = self.sim.qpos[w].detach().cpu().double().numpy()
    yaw = math.atan2(2 * (q[3] * q[6] + q[4] * q[5]), 1 - 2 * (q[5] ** 2 + q[6] ** 2))
    c, s = math.cos(yaw), math.sin(yaw)
    p = self.points
    xy = q[:2] + np.stack([c * p[:, 0] - s * p[:, 1], s * p[:, 0] + c * p[:, 1]], axis=1)
    return np.concatenate([xy, np.full((len(p), 1), q[2] + self.cfg.cast_height)], axis=1)
