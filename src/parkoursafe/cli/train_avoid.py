"""Trains the avoid policy (paper Sec. III-A) with PPO-Lagrangian.

  python scripts/train_avoid.py --config configs/train_avoid.yaml [--device cuda|cpu|auto]
      [--max-minutes M] [--resume RUN | --init-from EXPORT] [--iterations N] [--num-envs N]

Writes into the run folder: TensorBoard logs, atomic checkpoints model_<k>.pt, the config as
given and as resolved, and the exported actor (exported/policy.pt, TorchScript). A long
training is a chain of short runs: `--resume RUN` continues exactly where RUN stopped, with the
run's own config.yaml (a --config whose settings differ from what the run's checkpoint, config.yaml or
config_resolved.json record is refused, naming the keys; so is a restart into a folder of another run
or phase). Ctrl-C or SIGTERM stop after the iteration in flight with a checkpoint and the export
written (exit status 128 + the signal), so a killed run resumes where it stopped.
`--init-from` starts a new run from an exported actor (assets/policies/avoid, a policy.pt or a run
folder): fresh critics, fitted alone for the config's warm_start_critic_iterations (rl/export/avoid_export.py).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path
from typing import Any

from parkoursafe.config import bounded, load
from parkoursafe.envs.avoid import AvoidEnv, AvoidEnvConfig
from parkoursafe.eval.avoid_eval import collect_episodes, format_markdown, summarize, write_episodes_csv
from parkoursafe.eval.plots import plot_curves, read_scalars
from parkoursafe.rl import PPOLagrangianRunner
from parkoursafe.rl.checkpoint import file_sha256
from parkoursafe.rl.train_config import train_field
from parkoursafe.sim.simulator import resolve_device
from parkoursafe.train_common import (add_common_args, check_world_memory, distributed_rank, eval_world_count,
                                      minutes_left, override_num_envs, plain_config, positive_int, prepare_run_folder,
                                      rank_device,
                                      resolve_config, resume_and_learn, run_cli, warm_start_from_export,
                                      write_run_folder)

PHASE = "avoid"  # what phase.txt of its run folders says
CURVE_TAGS = ("Train/mean_reward", "Safety/episode_cost", "Safety/lambda", "/episode/reached_goal", "/episode/collided")


@dataclasses.dataclass(frozen=True)
class TrainAvoidConfig:
  env: AvoidEnvConfig = dataclasses.field(default_factory=AvoidEnvConfig)
  iterations: int = bounded(1500, 1, None)
  warm_start_critic_iterations: int = bounded(50, 0, None)  # --init-from: PPO updates of the critics alone first
  # rsl-rl 5.5.1 train cfg (num_steps_per_env, actor, critic, cost_critic, algorithm, ...): passed to
  # PPOLagrangianRunner as given, its keys checked on load (rl/train_config.py)
  train: dict[str, Any] = train_field()


def main(argv=None) -> dict:
  try:
    return _main(argv)
  finally:
    # torchrun: leave the gloo/NCCL process group before exit; without it a rank sometimes died at
    # interpreter shutdown with "terminate called without an active exception" (SIGABRT)
    from parkoursafe.rl.runners.distributed import shutdown

    shutdown()


def _main(argv=None) -> dict:
  ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  add_common_args(ap, "configs/train_avoid.yaml", "runs/avoid")
  ap.add_argument("--eval-only", action="store_true", help="with --resume: only evaluate the run's exported policy")
  ap.add_argument("--init-from", default=None,
                  help="start a new run from an exported avoid actor (policy.pt, or a folder with it or exported/policy.pt)")
  ap.add_argument("--eval-episodes", type=positive_int, default=None,
                  help="evaluate the exported policy on this many episodes (--eval-only: default 100)")
  args = ap.parse_args(argv)
  if args.init_from and args.resume:
    raise ValueError("--init-from starts a new run from an export; --resume continues a run: pass one")
  if args.eval_only and not args.resume:
    raise ValueError("--eval-only needs --resume RUN")
  resolve_config(args, "configs/train_avoid.yaml")
  load_cfg = lambda path: override_num_envs(load(TrainAvoidConfig, path), args.num_envs)  # noqa: E731
  cfg = load_cfg(args.config)
  rank, _, world = distributed_rank()
  device = resolve_device(rank_device(args.device))
  check_world_memory(cfg.env.num_envs, device, int(cfg.train.get("num_steps_per_env", 0)))
  # every check before anything is written: a failed start leaves no folder, and an existing one untouched
  run_dir = prepare_run_folder(args, PHASE, cfg, load_cfg, allow_other=args.eval_only)  # eval-only: other tracks
  if args.eval_only:
    return evaluate(run_dir, cfg, device, args.eval_episodes or 100, tracks_config=args.config)
  export = find_export(args.init_from) if args.init_from else None

  # every rank simulates its own worlds (its own seed); rank 0 alone logs and checkpoints
  env = AvoidEnv(dataclasses.replace(cfg.env, seed=cfg.env.seed + 1000 * rank), device=device)
  runner = PPOLagrangianRunner(env, dict(cfg.train), log_dir=str(run_dir) if rank == 0 else None,
                               device=str(env.device))
  runner.run_config = plain_config(cfg)  # saved in each checkpoint: a resume is checked against it
  write_run_folder(run_dir, PHASE, args.config, cfg, {"env.num_envs": args.num_envs})
  total = args.iterations or cfg.iterations
  warm = warm_start(runner, export, run_dir, min(cfg.warm_start_critic_iterations, total), args.max_minutes) \
    if export else None
  summary = resume_and_learn(runner, args, run_dir, total, minutes_left(args.max_minutes, warm), warm)
  if rank != 0:
    return {"rank": rank, "iterations_done": summary.iterations_done}
  result = {"world_size": world,
    "run_dir": str(run_dir), "device": device, "iterations_done": summary.iterations_done,
    "total_iterations": summary.total_iterations, "stopped_by_time_limit": summary.stopped_by_time_limit,
    "elapsed_s": round(summary.elapsed_s, 1), "checkpoint": str(summary.checkpoint),
    "exported_policy": str(summary.exported_policy), "env_steps": summary.iterations_done * env.num_envs
    * int(cfg.train.get("num_steps_per_env", 0)), "stopped_by_signal": summary.stopped_by_signal,
  }
  if warm is not None:
    result["warm_start"] = warm
  curves = read_scalars(run_dir, list(CURVE_TAGS))
  if curves:
    result["training_curve"] = str(plot_curves(curves, run_dir / "training_curve.png"))
  (run_dir / "last_run.json").write_text(json.dumps(result, indent=2))
  print(json.dumps(result), flush=True)
  if args.eval_episodes and not summary.stopped_by_signal:
    result["eval"] = evaluate(run_dir, cfg, device, args.eval_episodes)
  return result


EVAL_SEED = 12345  # evaluation worlds never share the training seed


def find_export(init_from: str) -> Path:
  """The avoid export --init-from names (checked before the run folder is written)."""
  from parkoursafe.rl.export.avoid_export import find_avoid_export

  return find_avoid_export(init_from)


def warm_start(runner, export: Path, run_dir: Path, critic_iterations: int, max_minutes: float | None) -> dict:
  """--init-from: the actor of an avoid export, then `critic_iterations` PPO updates of the fresh reward
  and cost critics alone (they are the run's first iterations, capped by its total). Writes warm_start.json."""
  from parkoursafe.rl.export.avoid_export import load_avoid_actor_from_export
  from parkoursafe.rl.export.teacher_export import frozen_actor

  return warm_start_from_export(runner, export, lambda: load_avoid_actor_from_export(runner.alg.actor, export),
                                lambda: frozen_actor(runner.alg, runner.alg.actor.parameters()), critic_iterations,
                                run_dir, max_minutes)


def evaluate(run_dir: Path, cfg: TrainAvoidConfig, device: str, episodes: int, tracks_config: str | None = None) -> dict:
  """Deterministic rollouts of the exported actor on fresh avoid tracks of `cfg` (with --eval-only: the
  tracks of --config, so runs trained on different tracks can be compared on the same ones) -> eval.json / eval.md."""
  import torch

  policy_path = run_dir / "exported" / "policy.pt"
  if not policy_path.is_file():
    raise FileNotFoundError(f"no exported policy at {policy_path}: train first")
  policy = torch.jit.load(str(policy_path), map_location=device)
  env_cfg = dataclasses.replace(cfg.env, seed=EVAL_SEED, num_envs=eval_world_count(episodes))
  env = AvoidEnv(env_cfg, device=device)
  episodes_data = collect_episodes(env, policy, episodes)
  write_episodes_csv(episodes_data, run_dir / "eval.csv")
  summary = summarize(episodes_data)
  summary.update({"policy": str(policy_path), "policy_sha256": file_sha256(policy_path), "seed": EVAL_SEED,
                  "device": device, "num_envs": env.num_envs, "tracks_config": tracks_config or "the run's own", "cost_limit": cfg.train.get("algorithm", {})
                  .get("safety_cfg", {}).get("lagrangian", {}).get("cost_limit")})
  (run_dir / "eval.json").write_text(json.dumps(summary, indent=2))
  (run_dir / "eval.md").write_text(format_markdown(summary, f"avoid policy, {run_dir.name}"))
  print(format_markdown(summary, f"avoid policy, {run_dir.name}"), flush=True)
  return summary


def cli(argv=None) -> int:
  """The exit status of `main` (parkoursafe-train avoid, scripts/train_avoid.py)."""
  return run_cli(main, argv)


if __name__ == "__main__":
  sys.exit(cli())
