"""Shared plumbing of the sensors: the terrain layout check and CUDA-graph recording."""

from __future__ import annotations

import gc

import numpy as np
import warp as wp


def terrain_box_count(sim) -> int:
  """K, the number of box slots, after checking the layout every sensor kernel relies on:
  the ground plane is geom 0 and the box slots are geoms 1..K (all of the world body)."""
  info = sim.info
  k = len(info.box_geoms)
  if info.plane_geom != 0 or not np.array_equal(info.box_geoms, np.arange(1, k + 1)):
    raise RuntimeError("sensors expect the terrain geoms (plane, boxes) to be geoms 0..K")
  body = sim.mj_model.geom_bodyid[: k + 1]
  if np.any(body != 0):
    raise RuntimeError("sensors expect the terrain geoms to belong to the world body")
  return k


class GraphRunner:
  """Runs a launch sequence directly, or on CUDA records it once into a graph and replays it.

  The first call of each sequence runs it eagerly (compiling and loading the kernels, which a
  capture may not do) and records it without running it again, so every call has exactly one
  effect. Sequences must read changing values (counters, masks) from device arrays.
  """

  def __init__(self, device: str, enabled: bool):
    self.device = device
    self.enabled = bool(enabled) and device.startswith("cuda")
    self.graphs: dict[str, wp.Graph] = {}

  def run(self, name: str, body) -> None:
    with wp.ScopedDevice(self.device):
      if not self.enabled:
        body()
        return
      graph = self.graphs.get(name)
      if graph is not None:
        wp.capture_launch(graph)
        return
      body()
      wp.synchronize_device()
      gc_enabled = gc.isenabled()
      gc.disable()  # stale finalisers during capture corrupt graphs (seen in mjlab)
      try:
        with wp.ScopedCapture() as cap:
          body()
      finally:
        if gc_enabled:
          gc.enable()
      self.graphs[name] = cap.graph
