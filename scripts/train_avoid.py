"""Trains the avoid policy (paper Sec. III-A) with PPO-Lagrangian.

  python scripts/train_avoid.py --config configs/train_avoid.yaml [--device cuda|cpu|auto]
      [--max-minutes M] [--resume RUN] [--iterations N] [--num-envs N]

Writes into the run folder: TensorBoard logs, atomic checkpoints model_<k>.pt, the config as
given and as resolved, and the exported actor (exported/policy.pt, TorchScript). A long
training is a chain of short runs: `--resume RUN` continues exactly where RUN stopped.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path
from typing import Any

from parkoursafe.config import load
from parkoursafe.config import bounded
from parkoursafe.envs.avoid import AvoidEnv, AvoidEnvConfig
from parkoursafe.rl import PPOLagrangianRunner, find_latest_checkpoint
from parkoursafe.sim.simulator import resolve_device
from parkoursafe.train_common import add_common_args, override_num_envs, run_folder, snapshot_config


@dataclasses.dataclass(frozen=True)
class TrainAvoidConfig:
  env: AvoidEnvConfig = dataclasses.field(default_factory=AvoidEnvConfig)
  iterations: int = bounded(1500, 1, None)
  # rsl-rl 5.5.1 train cfg (num_steps_per_env, actor, critic, cost_critic, algorithm, ...):
  # checked by rsl-rl and by PPOLagrangianRunner when the runner is built
  train: dict[str, Any] = dataclasses.field(default_factory=dict)


def main(argv=None) -> dict:
  ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  add_common_args(ap, "configs/train_avoid.yaml", "runs/avoid")
  args = ap.parse_args(argv)
  cfg = override_num_envs(load(TrainAvoidConfig, args.config), args.num_envs)
  device = resolve_device(args.device)
  run_dir = run_folder(args)
  snapshot_config(run_dir, args.config, cfg)

  env = AvoidEnv(cfg.env, device=device)
  runner = PPOLagrangianRunner(env, dict(cfg.train), log_dir=str(run_dir), device=str(env.device))
  if args.resume:
    ckpt = Path(args.resume) if Path(args.resume).is_file() else find_latest_checkpoint(run_dir)
    if ckpt is None:
      raise FileNotFoundError(f"--resume {args.resume}: no model_*.pt checkpoint in {run_dir}")
    runner.load(str(ckpt))
    print(f"resumed from {ckpt} (iteration {runner.current_learning_iteration})", flush=True)
  total = args.iterations or cfg.iterations
  remaining = max(0, total - runner.current_learning_iteration)
  summary = runner.learn(remaining, max_minutes=args.max_minutes)
  result = {
    "run_dir": str(run_dir), "device": device, "iterations_done": summary.iterations_done,
    "total_iterations": summary.total_iterations, "stopped_by_time_limit": summary.stopped_by_time_limit,
    "elapsed_s": round(summary.elapsed_s, 1), "checkpoint": str(summary.checkpoint),
    "exported_policy": str(summary.exported_policy), "env_steps": summary.iterations_done * env.num_envs
    * int(cfg.train.get("num_steps_per_env", 0)),
  }
  (run_dir / "last_run.json").write_text(json.dumps(result, indent=2))
  print(json.dumps(result), flush=True)
  return result


if __name__ == "__main__":
  sys.exit(0 if main() else 1)
