"""Cost of the sensors per policy step, as a fraction of the simulator's physics policy step.

For each world count N, in one process and on one simulator (A1 on the parkour terrain bank,
robots acting randomly, ~1/250 of the worlds reset per step as in 5-s episodes):

  physics      BatchedSim.step + BatchedSim.reset(rolling mask): the env's physics step
  depth[b]     DepthCamera with backend b: one refresh, and amortised over update_every steps
               (10 Hz at 50 Hz); its reset of one world (a fresh frame for it)
  rays         RayFan.update (11 rays)
  scan         ScanDots.update (132 dots)
  contacts     ContactSensor.update
  all          physics + every sensor (depth: the default backend) stepped together, timed in turns
               with physics alone

Ratios are sensor time / physics time, both measured here on the same device. On CUDA every
sequence is graph-captured (the simulator's and the sensors' own graphs).

  python benchmarks/sensors_throughput.py --device cuda --worlds 1024 4096 --out r.json
  python benchmarks/sensors_throughput.py --device cpu --worlds 16
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import time
from pathlib import Path

TARGETS = {"depth_amortised": 0.20, "rays": 0.05, "scan": 0.05}  # of the physics step, 4096 worlds, H100


def _sync():
  import warp as wp

  wp.synchronize()


def _time(fn, iters: int) -> float:
  """Seconds per call (after the caller's warm-up)."""
  _sync()
  t0 = time.perf_counter()
  for _ in range(iters):
    fn()
  _sync()
  return (time.perf_counter() - t0) / iters


def _measure_depth(sim, cfg, n, depth_iters, ratio) -> dict:
  import torch

  from parkoursafe.sensors import DepthCamera

  t0 = time.perf_counter()
  cam = DepthCamera(sim, cfg)
  cam.refresh()  # compiles (cold cache) and records its graphs
  _sync()
  first = time.perf_counter() - t0
  for _ in range(2):
    cam.refresh()
  t_ref = _time(cam.refresh, depth_iters)
  mask = torch.zeros(n, dtype=torch.bool, device=sim.torch_device)
  mask[0] = True  # one world resets: a fresh frame for it
  cam.reset(mask)
  t_reset = _time(lambda: cam.reset(mask), depth_iters)
  out = {
    "first_call_s": first,
    "refresh_ms": 1e3 * t_ref,
    "refresh_ratio": ratio(t_ref),
    "amortised_ms": 1e3 * t_ref / cfg.update_every,
    "amortised_ratio": ratio(t_ref / cfg.update_every),
    "reset_ms": 1e3 * t_reset,
    "reset_ratio": ratio(t_reset),
    "rays_per_s": n * cam.num_pixels / t_ref,
  }
  del cam
  return out


def measure(device: str, n: int, backends: list[str], iters: int, depth_iters: int, emit=lambda res: None) -> dict:
  """One world count; `emit(res)` is called with the partial result after every sensor."""
  import torch

  from parkoursafe.sensors import ContactSensor, DepthCameraConfig, RayFan, ScanDots, Sensors, SensorsConfig
  from parkoursafe.sim.config import ResetConfig, SimConfig
  from parkoursafe.sim.simulator import BatchedSim, TerrainArrays
  from parkoursafe.terrain.bank import TerrainBank
  from parkoursafe.terrain.config import TerrainBankConfig

  bank = TerrainBank(TerrainBankConfig(num_levels=5, num_variants=4, seed=0))
  terrain = TerrainArrays.from_bank(bank)
  cuda = device.startswith("cuda")
  sim = BatchedSim(SimConfig(reset=ResetConfig(joint_noise=0.1, yaw_noise=0.3), graph_capture=cuda), terrain,
                   num_worlds=n, device=device)
  dev = sim.torch_device
  gen = torch.Generator(device=dev).manual_seed(0)
  sim.reset(torch.ones(n, dtype=torch.bool, device=dev),
            terrain_ids=torch.randint(0, len(bank), (n,), device=dev, generator=gen))
  actions = 0.5 * torch.randn(n, 12, device=dev, generator=gen)
  period = 250
  masks = (torch.arange(n, device=dev)[None, :] + torch.arange(period, device=dev)[:, None]) % period == 0
  state = {"t": 0}

  def physics():
    sim.step(actions)
    sim.reset(masks[state["t"] % period])
    state["t"] += 1

  for _ in range(20):
    physics()
  res = {"worlds": n, "terrains": len(bank), "max_boxes": bank.max_boxes}
  t_phys = _time(physics, iters)
  res["physics_ms"] = 1e3 * t_phys
  res["contacts_per_world"] = float(sim.d.nacon.numpy()[0]) / n

  def ratio(t):
    return t / t_phys

  print(json.dumps({"worlds": n, "physics_ms": res["physics_ms"]}), flush=True)
  emit(res)
  # the cheap sensors first and the project's own depth kernel before MuJoCo-Warp's backends, so a
  # run cut short (cold compile on a fresh machine) still has the numbers the targets are about
  for name, make in (("rays", RayFan), ("scan", ScanDots), ("contacts", ContactSensor)):
    s = make(sim)
    s.update()
    s.update()
    t = _time(s.update, iters)
    res[name] = {"ms": 1e3 * t, "ratio": ratio(t)}
    print(json.dumps({"worlds": n, name: res[name]}), flush=True)
    del s
    emit(res)

  res["depth"] = {}
  default = DepthCameraConfig()
  for b in backends:
    try:
      res["depth"][b] = _measure_depth(sim, dataclasses.replace(default, backend=b), n, depth_iters, ratio)
    except Exception as e:  # one backend failing (e.g. no graph capture of it) must not hide the others
      res["depth"][b] = {"error": f"{type(e).__name__}: {e}"}
    print(json.dumps({"worlds": n, "depth": b, **res["depth"][b]}), flush=True)
    emit(res)
  # the same camera with the 6 m far view Depth2Ray reads (depth.far_view): one render to 6 m, two images
  far = "warp" if "warp" in backends else backends[0]
  try:
    res["depth_far_view_6m"] = {"backend": far, **_measure_depth(sim, dataclasses.replace(default, backend=far, far_view=6.0),
                                                                 n, depth_iters, ratio)}
  except Exception as e:
    res["depth_far_view_6m"] = {"backend": far, "error": f"{type(e).__name__}: {e}"}
  print(json.dumps({"worlds": n, "depth_far_view_6m": res["depth_far_view_6m"]}), flush=True)
  emit(res)

  suite = Sensors(sim, SensorsConfig())

  def env_step():
    m = masks[state["t"] % period]
    physics()
    suite.reset(m)
    suite.update()

  for _ in range(2 * suite.depth.cfg.update_every):
    env_step()
  k = suite.depth.cfg.update_every
  steps = max(k, (iters // (3 * k)) * k)  # whole refresh periods
  t_all = t_bare = 0.0
  for _ in range(3):  # interleaved, so drift of the physics (robots falling, contacts) hits both alike
    t_bare += _time(physics, steps)
    t_all += _time(env_step, steps)
  res["all"] = {"ms": 1e3 * t_all / 3, "physics_ms": 1e3 * t_bare / 3, "ratio_to_physics": t_all / t_bare,
                "depth_backend": suite.depth.cfg.backend}
  ok = [b for b in res["depth"] if "refresh_ms" in res["depth"][b]]
  best = min(ok, key=lambda b: res["depth"][b]["refresh_ms"]) if ok else None
  res["fastest_depth_backend"] = best
  if best is not None:
    res["meets_targets"] = {
      "depth_amortised": res["depth"][best]["amortised_ratio"] <= TARGETS["depth_amortised"],
      "rays": res["rays"]["ratio"] <= TARGETS["rays"],
      "scan": res["scan"]["ratio"] <= TARGETS["scan"],
    }
  del suite, sim
  return res


def main() -> None:
  ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  ap.add_argument("--device", default="auto")
  ap.add_argument("--worlds", type=int, nargs="+", default=None, help="default: 4096 on cuda, 64 on cpu")
  ap.add_argument("--backends", nargs="+", default=None, help="depth backends (default: all)")
  ap.add_argument("--iters", type=int, default=None, help="timed policy steps / sensor updates")
  ap.add_argument("--depth-iters", type=int, default=None, help="timed depth refreshes")
  ap.add_argument("--out", default="benchmarks/results/sensors_throughput.json")
  args = ap.parse_args()

  import torch
  import warp as wp

  from parkoursafe.sensors import DEPTH_BACKENDS
  from parkoursafe.sim.simulator import resolve_device

  device = resolve_device(args.device)
  cuda = device.startswith("cuda")
  worlds = args.worlds or ([4096] if cuda else [64])
  backends = args.backends or sorted(DEPTH_BACKENDS, key=lambda b: b != "warp")  # ours first
  iters = args.iters or (100 if cuda else 30)
  depth_iters = args.depth_iters or (20 if cuda else 5)
  out = {
    "device": device,
    "card": torch.cuda.get_device_name(0) if cuda else platform.processor() or platform.machine(),
    "warp": wp.__version__,
    "targets": TARGETS,
    "results": [],
  }
  if not cuda:
    import os

    out["cpu_threads"] = os.cpu_count()
  Path(args.out).parent.mkdir(parents=True, exist_ok=True)

  def write(partial=None) -> None:  # after every sensor: a run cut off keeps what it measured
    done = out["results"] + ([partial] if partial is not None else [])
    Path(args.out).write_text(json.dumps({**out, "results": done, "complete": partial is None}, indent=2))

  for n in worlds:
    out["results"].append(measure(device, n, backends, iters, depth_iters, emit=write))
  write()
  print(json.dumps(out, indent=2))


if __name__ == "__main__":
  main()
