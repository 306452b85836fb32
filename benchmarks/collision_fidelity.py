"""Contact fidelity of the collision variants of sim_throughput.py, against exact CPU MuJoCo.

Robots are dropped with random roll/pitch/yaw from 0.25-0.45 m onto random box terrains
(hurdles, steps, tilted stones, the paper's obstacles), legs at random angles, and held by the
PD law for `--steps` policy steps. Each variant is simulated by the batched Warp simulator
and compared with CPU MuJoCo (float64) of the exact model: the URDF's collision primitives,
native CCD on, MuJoCo's default ccd_iterations (35). Reported per variant: base-position
error (median / 90th percentile / max over worlds) and the share of worlds whose set of robot
bodies touching the terrain agrees with the exact model's at the end.

  python benchmarks/collision_fidelity.py --worlds 24 --out benchmarks/results/collision_fidelity_cpu.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from parkoursafe.robot.a1 import RobotConfig
from parkoursafe.sim.config import PhysicsConfig, SimConfig
from parkoursafe.sim.reference import ReferenceWorld
from parkoursafe.sim.simulator import BatchedSim, TerrainArrays
from parkoursafe.terrain.bank import TerrainBank
from parkoursafe.terrain.config import TerrainBankConfig

VARIANTS = {
  "urdf_ccd": dict(collision_geoms="urdf", native_ccd=True, ccd_iterations=12),
  "urdf_ccd35": dict(collision_geoms="urdf", native_ccd=True, ccd_iterations=35),
  "urdf_boxprim": dict(collision_geoms="urdf", native_ccd=False, ccd_iterations=12),
  "spheres_boxprim": dict(collision_geoms="spheres_for_cylinders", native_ccd=False, ccd_iterations=12),
}


def config(v: dict) -> SimConfig:
  return SimConfig(robot=RobotConfig(collision_geoms=v["collision_geoms"]),
                   physics=PhysicsConfig(native_ccd=v["native_ccd"], ccd_iterations=v["ccd_iterations"]))


def drop_states(n: int, terrain: TerrainArrays, ids: np.ndarray, rng: np.random.Generator) -> np.ndarray:
  """Random initial qpos per world: above the terrain's start, tilted, legs bent at random."""
  from parkoursafe.robot.a1 import default_joint_pos

  q = np.zeros((n, 19))
  for w in range(n):  # set-up only, not a step path
    # drop onto the first obstacle of the track: the centre of the first active box, else the start
    x, y = terrain.start[ids[w], :2] + rng.uniform(-0.2, 0.2, 2)
    tops = terrain.pos[ids[w], :, 2] + terrain.half[ids[w], :, 2]
    active = terrain.pos[ids[w], :, 2] > -10
    if active.any():
      k = np.flatnonzero(active)[rng.integers(active.sum())]
      x, y = terrain.pos[ids[w], k, :2] + rng.uniform(-0.3, 0.3, 2)
      base = tops[k]
    else:
      base = terrain.start_height[ids[w]]
    roll, pitch, yaw = rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-np.pi, np.pi)
    cr, sr, cp, sp, cy, sy = (np.cos(roll / 2), np.sin(roll / 2), np.cos(pitch / 2), np.sin(pitch / 2),
                              np.cos(yaw / 2), np.sin(yaw / 2))
    q[w, :3] = x, y, base + rng.uniform(0.25, 0.45)
    q[w, 3:7] = (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                 cr * cp * sy - sr * sp * cy)
    q[w, 7:] = default_joint_pos(RobotConfig()) + rng.uniform(-0.4, 0.4, 12)
  return q


def main() -> None:
  ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  ap.add_argument("--worlds", type=int, default=24)
  ap.add_argument("--steps", type=int, default=40)
  ap.add_argument("--device", default="cpu")
  ap.add_argument("--out", default="benchmarks/results/collision_fidelity_cpu.json")
  args = ap.parse_args()

  bank = TerrainBank(TerrainBankConfig(kinds=("hurdles", "steps", "tilted", "obstacle_track"), num_levels=3,
                                       num_variants=2, seed=5))
  terrain = TerrainArrays.from_bank(bank)
  rng = np.random.default_rng(0)
  ids = rng.integers(0, len(bank), args.worlds)
  q0 = drop_states(args.worlds, terrain, ids, rng)

  exact = VARIANTS["urdf_ccd35"]
  refs = []
  for w in range(args.worlds):
    r = ReferenceWorld(config(exact), terrain, int(ids[w]))
    r.data.qpos[:] = q0[w]
    r.data.qvel[:] = 0
    refs.append(r)
  for _ in range(args.steps):
    for r in refs:
      r.step()
  ref_pos = np.array([r.data.qpos[:3] for r in refs])
  ref_touch = [r.touching_bodies() for r in refs]

  out = {"device": args.device, "worlds": args.worlds, "policy_steps": args.steps, "reference": "urdf_ccd35 (CPU MuJoCo)",
         "variants": []}
  for name, v in VARIANTS.items():
    sim = BatchedSim(config(v), terrain, args.worlds, device=args.device)
    dev = sim.torch_device
    sim.reset(torch.ones(args.worlds, dtype=torch.bool, device=dev), terrain_ids=torch.tensor(ids, device=dev))
    sim.qpos.copy_(torch.tensor(q0, dtype=torch.float32, device=dev))
    sim.qvel.zero_()
    for _ in range(args.steps):
      sim.step(torch.zeros(args.worlds, 12, device=dev))
    err = np.linalg.norm(sim.base_pos.cpu().numpy() - ref_pos, axis=1)
    counts = sim.contact_count.cpu().numpy()
    agree = [{sim.contact_bodies[i] for i in np.flatnonzero(counts[w])} == ref_touch[w] for w in range(args.worlds)]
    row = {"variant": name, **v, "base_pos_err_median": float(np.median(err)),
           "base_pos_err_p90": float(np.percentile(err, 90)), "base_pos_err_max": float(err.max()),
           "contact_set_agreement": float(np.mean(agree)), "bad_worlds": sum(sim.health_summary().values())}
    out["variants"].append(row)
    print(json.dumps(row), flush=True)
  Path(args.out).parent.mkdir(parents=True, exist_ok=True)
  Path(args.out).write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
  main()
