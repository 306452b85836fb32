"""Shared plumbing of the sensors: the terrain layout check; CUDA graphs come from the simulator."""

from __future__ import annotations

import numpy as np

from parkoursafe.sim.graphs import GraphRunner  # noqa: F401  (re-exported for the sensors)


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
