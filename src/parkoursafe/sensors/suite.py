"""All sensors of a SensorsConfig on one simulator, updated together."""

from __future__ import annotations

import torch

from parkoursafe.sensors.config import SensorsConfig
from parkoursafe.sensors.contacts import ContactSensor
from parkoursafe.sensors.depth import DepthCamera
from parkoursafe.sensors.rays import RayFan
from parkoursafe.sensors.scan import ScanDots


class Sensors:
  """`depth`, `rays`, `scan`, `contacts`: the enabled sensors (None where disabled).

  Per policy step: ``sim.step(a)``, ``sim.reset(done)``, then ``sensors.reset(done | sim.bad)``
  (worlds the simulator reset: fresh depth buffers) and ``sensors.update()``.
  """

  def __init__(self, sim, cfg: SensorsConfig | None = None):
    self.cfg = cfg = cfg or SensorsConfig()
    g = cfg.graph_capture
    self.depth = DepthCamera(sim, cfg.depth, g) if cfg.depth.enabled else None
    self.rays = RayFan(sim, cfg.rays, g) if cfg.rays.enabled else None
    self.scan = ScanDots(sim, cfg.scan, g) if cfg.scan.enabled else None
    self.contacts = ContactSensor(sim, cfg.contacts, g) if cfg.contacts.enabled else None

  def reset(self, mask: torch.Tensor) -> None:
    if self.depth is not None:
      self.depth.reset(mask)

  def update(self) -> None:
    for s in (self.contacts, self.rays, self.scan, self.depth):
      if s is not None:
        s.update()
