"""Trains the parkour policy (paper Sec. III-B). Phase 1, the teacher: PPO + ROA with scan dots and
privileged physics on the terrain curriculum (Extreme Parkour).

  python scripts/train_parkour.py --phase teacher --config configs/train_parkour_teacher.yaml
      [--device cuda|cpu|auto] [--max-minutes M] [--resume RUN] [--iterations N] [--num-envs N]
      [--eval-episodes N] [--eval-only]

Writes into the run folder: TensorBoard logs, atomic checkpoints model_<k>.pt, the config as
given and as resolved, and the exported actor (exported/policy.pt, TorchScript, history latent:
the deployable teacher). A long training is a chain of short runs: `--resume RUN` continues
exactly where RUN stopped. Under torchrun every rank simulates its own worlds; rank 0 logs and
checkpoints. `--eval-episodes N` then rolls the exported policy out on fresh worlds without the
curriculum (every kind and level equally likely) and writes eval.json / eval.md: waypoints
reached, fall and success rates per terrain kind and level, with episode counts and 95 % CIs.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path
from typing import Any

from parkoursafe.config import bounded, load
from parkoursafe.envs.parkour import ParkourEnv, ParkourEnvConfig, evaluate_teacher
from parkoursafe.rl.parkour_runner import ROARunner
from parkoursafe.sim.simulator import resolve_device
from parkoursafe.train_common import (add_common_args, distributed_rank, override_num_envs, rank_device,
                                     resume_and_learn, run_folder, snapshot_config)

EVAL_SEED = 12345  # evaluation worlds never share the training seed


@dataclasses.dataclass(frozen=True)
class TrainParkourTeacherConfig:
  env: ParkourEnvConfig = dataclasses.field(default_factory=ParkourEnvConfig)
  iterations: int = bounded(15000, 1, None)
  # rsl-rl 5.5.1 train cfg (num_steps_per_env, obs_groups, actor, critic, algorithm with roa_cfg, ...):
  # checked by rsl-rl, ROAActor/ROAPPO and ROARunner when the runner is built
  train: dict[str, Any] = dataclasses.field(default_factory=dict)


def train_teacher(args) -> dict:
  cfg = override_num_envs(load(TrainParkourTeacherConfig, args.config), args.num_envs)
  rank, _, world = distributed_rank()
  device = resolve_device(rank_device(args.device))
  run_dir = run_folder(args)
  if args.eval_only:
    if not args.resume:
      raise ValueError("--eval-only needs --resume RUN")
    return evaluate(run_dir, cfg, device, args.eval_episodes or 600)
  if rank == 0:
    snapshot_config(run_dir, args.config, cfg)

  env = ParkourEnv(dataclasses.replace(cfg.env, seed=cfg.env.seed + 1000 * rank), device=device)
  runner = ROARunner(env, dict(cfg.train), log_dir=str(run_dir) if rank == 0 else None, device=str(env.device))
  summary = resume_and_learn(runner, args, run_dir, args.iterations or cfg.iterations)
  if rank != 0:
    return {"rank": rank, "iterations_done": summary.iterations_done}
  result = {
    "phase": "teacher", "world_size": world, "run_dir": str(run_dir), "device": device,
    "iterations_done": summary.iterations_done, "total_iterations": summary.total_iterations,
    "stopped_by_time_limit": summary.stopped_by_time_limit, "elapsed_s": round(summary.elapsed_s, 1),
    "checkpoint": str(summary.checkpoint), "exported_policy": str(summary.exported_policy),
    "env_steps": summary.iterations_done * env.num_envs * int(cfg.train.get("num_steps_per_env", 0)),
    "roa_lambda_next": runner.alg.regularization_coef,
  }
  (run_dir / "last_run.json").write_text(json.dumps(result, indent=2))
  print(json.dumps(result), flush=True)
  if args.eval_episodes:
    result["eval"] = evaluate(run_dir, cfg, device, args.eval_episodes)
  return result


def evaluate(run_dir: Path, cfg: TrainParkourTeacherConfig, device: str, episodes: int) -> dict:
  """The exported (history-latent) teacher on fresh worlds, no curriculum -> eval.json / eval.md."""
  import hashlib

  import torch

  policy_path = run_dir / "exported" / "policy.pt"
  if not policy_path.is_file():
    raise FileNotFoundError(f"no exported policy at {policy_path}: train first")
  policy = torch.jit.load(str(policy_path), map_location=device)
  groups = list(cfg.train.get("obs_groups", {}).get("actor", ["proprio", "scan", "priv", "history"]))
  env_cfg = dataclasses.replace(cfg.env, seed=EVAL_SEED, num_envs=min(cfg.env.num_envs, episodes),
                                curriculum=dataclasses.replace(cfg.env.curriculum, enabled=False))
  env = ParkourEnv(env_cfg, device=device)
  res = evaluate_teacher(env, lambda obs: policy(torch.cat([obs[g] for g in groups], dim=1)), episodes)
  res.update(policy=str(policy_path), policy_sha256=hashlib.sha256(policy_path.read_bytes()).hexdigest(),
             seed=EVAL_SEED, device=device, num_envs=env.num_envs)
  (run_dir / "eval.json").write_text(json.dumps(res, indent=2))
  md = format_markdown(res, f"parkour teacher, {run_dir.name}")
  (run_dir / "eval.md").write_text(md)
  print(md, flush=True)
  return res


def format_markdown(res: dict, title: str) -> str:
  pct = lambda v: "n/a" if v != v else f"{100 * v:.1f}"  # noqa: E731
  ci = lambda r, k: f"{pct(r[k])} [{pct(r[k + '_ci95'][0])}, {pct(r[k + '_ci95'][1])}]" if k + "_ci95" in r else pct(r[k])  # noqa: E731
  lines = [f"# {title}", "", f"{res['episodes']} episodes ({res['episodes_per_world']} per world), seed {res.get('seed')}, "
           f"policy sha256 {res.get('policy_sha256', '')[:12]}", "",
           "| terrain | level | episodes | waypoints reached % | fall % | success % |", "|---|---|---|---|---|---|",
           f"| all | all | {res['episodes']} | {ci(res, 'waypoint_fraction')} | {ci(res, 'fall_rate')} | "
           f"{ci(res, 'success_rate')} |"]
  for kind, levels in res["by_terrain"].items():
    for level, r in sorted(levels.items()):
      lines.append(f"| {kind} | {level} | {r['episodes']} | {ci(r, 'waypoint_fraction')} | {ci(r, 'fall_rate')} | "
                   f"{ci(r, 'success_rate')} |")
  return "\n".join(lines) + "\n"


def main(argv=None) -> dict:
  ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  ap.add_argument("--phase", choices=["teacher"], default="teacher",
                  help="training phase (phase 2, the depth student, is a later issue)")
  add_common_args(ap, "configs/train_parkour_teacher.yaml", "runs/parkour_teacher")
  ap.add_argument("--eval-episodes", type=int, default=0, help="evaluate the exported policy on this many episodes")
  ap.add_argument("--eval-only", action="store_true", help="with --resume: only evaluate the run's exported policy")
  args = ap.parse_args(argv)
  return train_teacher(args)


if __name__ == "__main__":
  sys.exit(0 if main() else 1)
