"""CUDA-graph recording of fixed launch sequences (the simulator's and the sensors')."""

from __future__ import annotations

import gc
import time

import warp as wp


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
    self.first_call_seconds = 0.0  # eager first calls: kernel compilation and loading

  def run(self, name: str, body) -> None:
    with wp.ScopedDevice(self.device):
      if not self.enabled:
        body()
        return
      graph = self.graphs.get(name)
      if graph is not None:
        wp.capture_launch(graph)
        return
      t0 = time.perf_counter()
      body()
      wp.synchronize_device()
      self.first_call_seconds += time.perf_counter() - t0
      gc_enabled = gc.isenabled()
      gc.disable()  # stale finalisers during capture corrupt graphs (seen in mjlab)
      try:
        with wp.ScopedCapture() as cap:
          body()
      finally:
        if gc_enabled:
          gc.enable()
      self.graphs[name] = cap.graph
