"""Correctness of the simulator on CUDA (the unit tests run on Warp's CPU backend).

Checks, on the GPU: graph-captured vs plain-launch stepping agree; a masked reset leaves the
other worlds as they would have been; a NaN injected into one world under graph replay is
caught, counted and reset; standing on three box heights matches CPU MuJoCo (float64).

  python benchmarks/sim_gpu_check.py --out benchmarks/results/sim_gpu_check.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from parkoursafe.sim.config import ResetConfig, SimConfig
from parkoursafe.sim.reference import ReferenceWorld
from parkoursafe.sim.simulator import BatchedSim, TerrainArrays
from parkoursafe.terrain.bank import TerrainBank
from parkoursafe.terrain.config import TerrainBankConfig


def main() -> None:
  ap = argparse.ArgumentParser()
  ap.add_argument("--device", default="cuda")
  ap.add_argument("--out", default="benchmarks/results/sim_gpu_check.json")
  args = ap.parse_args()
  dev = torch.device(args.device if args.device != "cuda" else "cuda:0")
  out: dict = {"card": torch.cuda.get_device_name(0) if dev.type == "cuda" else "cpu"}

  bank = TerrainBank(TerrainBankConfig(num_levels=3, num_variants=2, seed=0))
  terrain = TerrainArrays.from_bank(bank)
  n = 64
  ids = torch.arange(n, device=dev) % len(bank)
  gen = torch.Generator(device=dev).manual_seed(0)
  actions = [0.4 * torch.randn(n, 12, device=dev, generator=gen) for _ in range(50)]

  def rollout(graph: bool, reset_at: int | None = None):
    cfg = SimConfig(reset=ResetConfig(joint_noise=0.1), graph_capture=graph)
    sim = BatchedSim(cfg, terrain, n, device=args.device)
    sim.reset(torch.ones(n, dtype=torch.bool, device=dev), terrain_ids=ids)
    for t, a in enumerate(actions):
      sim.step(a)
      if t == reset_at:
        mask = torch.zeros(n, dtype=torch.bool, device=dev)
        mask[1] = True
        sim.reset(mask)
    return sim

  g, l = rollout(True), rollout(False)
  out["graph_vs_launch_max_abs_qpos"] = float((g.qpos - l.qpos).abs().max())
  out["graph_vs_launch_median_abs_qpos"] = float((g.qpos - l.qpos).abs().median())
  g2 = rollout(True)
  out["graph_rerun_max_abs_qpos"] = float((g.qpos - g2.qpos).abs().max())
  r = rollout(True, reset_at=25)
  others = torch.ones(n, dtype=torch.bool, device=dev)
  others[1] = False
  out["masked_reset_other_worlds_max_abs_qpos"] = float((r.qpos[others] - g.qpos[others]).abs().max())
  out["masked_reset_world_changed"] = bool((r.qpos[1] - g.qpos[1]).abs().max() > 1e-3)

  # NaN under graph replay
  before = g.health_summary()["nonfinite"]
  g.qvel[3, 8] = float("nan")
  g.step(actions[0])
  out["nan_world_flagged"] = bool(g.bad[3]) and int(g.bad.sum()) == 1
  out["nan_counted"] = g.health_summary()["nonfinite"] - before
  out["all_finite_after"] = bool(torch.isfinite(g.qpos).all())

  # standing on three boxes vs CPU MuJoCo
  pos = np.zeros((3, 1, 3))
  half = np.zeros((3, 1, 3))
  for i, h in enumerate((0.1, 0.25, 0.4)):
    pos[i, 0], half[i, 0] = (0, 0, h), (0.6, 0.5, h)
  quat = np.zeros((3, 1, 4))
  quat[..., 0] = 1
  boxes = TerrainArrays(pos, half, quat, np.zeros(3), np.zeros((3, 3)), np.array([0.2, 0.5, 0.8]))
  sim = BatchedSim(SimConfig(), boxes, 3, device=args.device)
  sim.reset(torch.ones(3, dtype=torch.bool, device=dev), terrain_ids=torch.arange(3, device=dev))
  refs = [ReferenceWorld(SimConfig(), boxes, i) for i in range(3)]
  for _ in range(100):
    sim.step(torch.zeros(3, 12, device=dev))
    for ref in refs:
      ref.step()
  z = sim.base_pos[:, 2].cpu().numpy()
  ref_z = np.array([ref.data.qpos[2] for ref in refs])
  out["stand_on_boxes_base_z"] = z.tolist()
  out["stand_on_boxes_mujoco_z"] = ref_z.tolist()
  out["stand_on_boxes_max_abs_err"] = float(np.abs(z - ref_z).max())
  Path(args.out).parent.mkdir(parents=True, exist_ok=True)
  Path(args.out).write_text(json.dumps(out, indent=2))
  print(json.dumps(out, indent=2))


if __name__ == "__main__":
  main()
