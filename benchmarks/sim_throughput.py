"""Physics throughput of the batched simulator beside raw `mjw.step` of the same model.

Physics steps/s = worlds x physics steps per second. For each world count N it measures, in
one process and on one model/data:
  raw_graph     mjw.step recorded in a CUDA graph (GPU only)
  raw_launch    mjw.step with plain kernel launches
  full_graph    BatchedSim.step (decimation x (PD + physics), health check, bad-world
                resets, contact flags) + BatchedSim.reset of ~1/250 of the worlds per
                policy step (5-s episodes), graph-captured
  full_launch   the same with plain launches
(raw_* run `decimation` mjw.step calls per launch/graph, like the full step.)
The robots act randomly on terrains drawn from the parkour bank, so box contacts occur.
The first step's time (kernel compilation from a cold Warp cache when --cache-dir is empty)
is reported apart from steady-state throughput.

  python benchmarks/sim_throughput.py --device cuda --worlds 1024 4096 8192 16384 --out r.json
  python benchmarks/sim_throughput.py --variant all --parallel-compile ...   (one process per
      collision variant, each with its own cold cache; timing phases take turns on the GPU)
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

VARIANTS = {
  # URDF collision primitives, MuJoCo's default native CCD (box-box through GJK/EPA)
  "urdf_ccd": dict(collision_geoms="urdf", native_ccd=True),
  # MuJoCo's default ccd_iterations (35) instead of ours (12): compile time of the CCD kernels
  "urdf_ccd35": dict(collision_geoms="urdf", native_ccd=True, ccd_iterations=35),
  # same geoms, native CCD off: box-box uses the primitive box_box routine
  "urdf_boxprim": dict(collision_geoms="urdf", native_ccd=False),
  # native CCD off and the hip cylinders as spheres: every pair is a primitive, no CCD at all
  "spheres_boxprim": dict(collision_geoms="spheres_for_cylinders", native_ccd=False),
}


def _configs(variant: str, graph: bool):
  from parkoursafe.robot.a1 import RobotConfig
  from parkoursafe.sim.config import PhysicsConfig, ResetConfig, SimConfig

  v = VARIANTS[variant]
  return SimConfig(
    robot=RobotConfig(collision_geoms=v["collision_geoms"]),
    physics=PhysicsConfig(native_ccd=v["native_ccd"], ccd_iterations=v.get("ccd_iterations", 12)),
    reset=ResetConfig(joint_noise=0.1, yaw_noise=0.3),
    graph_capture=graph,
  )


@contextlib.contextmanager
def _gpu_turn(lock_path: str | None):
  """Serialises the timing phases of parallel processes (compilation may overlap)."""
  if not lock_path:
    yield
    return
  with open(lock_path, "a") as f:
    fcntl.flock(f, fcntl.LOCK_EX)
    try:
      yield
    finally:
      fcntl.flock(f, fcntl.LOCK_UN)


def _sync():
  import warp as wp

  wp.synchronize()


def _time(fn, iters: int) -> float:
  _sync()
  t0 = time.perf_counter()
  for _ in range(iters):
    fn()
  _sync()
  return time.perf_counter() - t0


def measure_variant(variant: str, device: str, worlds: list[int], policy_steps: int, lock: str | None) -> dict:
  import mujoco_warp as mjw
  import torch
  import warp as wp

  from parkoursafe.sim.simulator import BatchedSim, TerrainArrays
  from parkoursafe.terrain.bank import TerrainBank
  from parkoursafe.terrain.config import TerrainBankConfig

  bank = TerrainBank(TerrainBankConfig(num_levels=5, num_variants=4, seed=0))
  terrain = TerrainArrays.from_bank(bank)
  out = {"variant": variant, **VARIANTS[variant], "device": device, "terrains": len(bank),
         "max_boxes": bank.max_boxes, "results": []}
  if device.startswith("cuda"):
    out["card"] = torch.cuda.get_device_name(0)
  use_graph = device.startswith("cuda")

  # compile: the first construction + step + reset from whatever cache is there (cold in CI runs)
  t0 = time.perf_counter()
  sim = BatchedSim(_configs(variant, use_graph), terrain, num_worlds=worlds[0], device=device)
  sim.step(torch.zeros(worlds[0], 12, device=sim.torch_device))
  _sync()
  out["first_step_s"] = time.perf_counter() - t0
  del sim

  for n in worlds:
    with _gpu_turn(lock):
      out["results"].append(_measure_n(variant, device, n, policy_steps, terrain, use_graph, mjw, torch, wp))
      print(json.dumps(out["results"][-1]), flush=True)
  return out


def _measure_n(variant, device, n, policy_steps, terrain, use_graph, mjw, torch, wp) -> dict:
  from parkoursafe.sim.simulator import BatchedSim

  res = {"worlds": n}
  gen = torch.Generator(device=device).manual_seed(0)
  for graph in ([True, False] if use_graph else [False]):
    sim = BatchedSim(_configs(variant, graph), terrain, num_worlds=n, device=device)
    dev = sim.torch_device
    sim.reset(torch.ones(n, dtype=torch.bool, device=dev),
              terrain_ids=torch.randint(0, terrain.num_terrains, (n,), device=dev, generator=gen))
    actions = 0.5 * torch.randn(n, 12, device=dev, generator=gen)
    period = 250  # one reset per world every 250 policy steps (5-s episodes)
    masks = (torch.arange(n, device=dev)[None, :] + torch.arange(period, device=dev)[:, None]) % period == 0
    state = {"t": 0}

    def full_step():
      sim.step(actions)
      sim.reset(masks[state["t"] % period])
      state["t"] += 1

    for _ in range(20):  # warm-up: graphs recorded, robots moving, contacts present
      full_step()
    tag = "graph" if graph else "launch"
    dt = _time(full_step, policy_steps)
    res[f"full_{tag}"] = n * policy_steps * sim.cfg.physics.decimation / dt
    res["contacts_per_world"] = float(sim.d.nacon.numpy()[0]) / n
    res["bad_worlds"] = sum(sim.health_summary().values())

    # raw physics of the same model and data, no PD, no health, no resets; `decimation` steps
    # per graph, as in the full step, so both pay the same launch overhead
    decimation = sim.cfg.physics.decimation

    def raw_policy_step():
      for _ in range(decimation):
        mjw.step(sim.m, sim.d)

    with wp.ScopedDevice(sim.device):
      if graph:
        raw_policy_step()
        with wp.ScopedCapture() as cap:
          raw_policy_step()
        dt = _time(lambda: wp.capture_launch(cap.graph), policy_steps)
      else:
        dt = _time(raw_policy_step, policy_steps)
    res[f"raw_{tag}"] = n * policy_steps * decimation / dt
    del sim
  key = "graph" if use_graph else "launch"
  res["full_over_raw"] = res[f"full_{key}"] / res[f"raw_{key}"]
  return res


_MODULE_LINE = re.compile(r"Module (\S+) \S+ load on device '[^']+' took ([\d.]+) ms\s+\(compiled\)")


def slowest_modules(log: str, top: int = 6) -> list[dict]:
  """Warp's per-module compile times, parsed from its (non-quiet) log."""
  mods = [(m.group(1), float(m.group(2)) / 1000) for m in _MODULE_LINE.finditer(log)]
  mods.sort(key=lambda x: -x[1])
  return [{"module": name, "compile_s": round(s, 2)} for name, s in mods[:top]]


def main() -> None:
  ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  ap.add_argument("--device", default="auto")
  ap.add_argument("--variant", default="urdf_ccd", choices=[*VARIANTS, "all"])
  ap.add_argument("--worlds", type=int, nargs="+", default=None)
  ap.add_argument("--policy-steps", type=int, default=50)
  ap.add_argument("--out", default="benchmarks/results/sim_throughput.json")
  ap.add_argument("--parallel-compile", action="store_true", help="with --variant all: one process per variant")
  ap.add_argument("--lock", default=None, help=argparse.SUPPRESS)
  ap.add_argument("--cache-root", default=None, help="per-variant cold Warp caches under this folder")
  args = ap.parse_args()

  if args.variant == "all":
    return run_all(args)
  import warp as wp

  from parkoursafe.sim.simulator import resolve_device

  device = resolve_device(args.device)
  worlds = args.worlds or ([1024, 4096, 8192, 16384] if device.startswith("cuda") else [64, 256])
  result = measure_variant(args.variant, device, worlds, args.policy_steps, args.lock)
  result["warp"] = wp.__version__
  Path(args.out).parent.mkdir(parents=True, exist_ok=True)
  Path(args.out).write_text(json.dumps(result, indent=2))


def run_all(args) -> None:
  """Runs each variant in its own process (own cold cache), then merges the JSON."""
  outdir = Path(args.out).with_suffix("")
  outdir.mkdir(parents=True, exist_ok=True)
  lock = str(outdir / "gpu.lock")
  procs = []
  for v in VARIANTS:
    env = dict(os.environ)
    if args.cache_root:
      env["WARP_CACHE_PATH"] = str(Path(args.cache_root) / v)
    cmd = [sys.executable, __file__, "--device", args.device, "--variant", v, "--policy-steps", str(args.policy_steps),
           "--out", str(outdir / f"{v}.json")]
    if args.worlds:
      cmd += ["--worlds", *map(str, args.worlds)]
    if args.parallel_compile:
      cmd += ["--lock", lock]
    log = open(outdir / f"{v}.log", "w")
    p = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)
    procs.append((v, p, log))
    if not args.parallel_compile:
      p.wait()
  merged = {"variants": []}
  for v, p, log in procs:
    p.wait()
    log.close()
    text = (outdir / f"{v}.log").read_text()
    path = outdir / f"{v}.json"
    if p.returncode != 0 or not path.exists():
      merged["variants"].append({"variant": v, "error": text[-3000:]})
      continue
    r = json.loads(path.read_text())
    r["slowest_modules"] = slowest_modules(text)
    r["compiled_modules_s"] = round(sum(float(m.group(2)) for m in _MODULE_LINE.finditer(text)) / 1000, 1)
    merged["variants"].append(r)
  Path(args.out).write_text(json.dumps(merged, indent=2))
  print(json.dumps(merged, indent=2))


if __name__ == "__main__":
  main()
