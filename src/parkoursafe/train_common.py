"""What every training script shares: run folders, resume, config snapshots, device choice."""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import os
import time
from pathlib import Path

import yaml

from parkoursafe.config import read_merged_yaml, to_dict


def add_common_args(ap: argparse.ArgumentParser, default_config: str | None, default_root: str | None) -> None:
  """The arguments every training script takes. --config stays None when not given, so that
  :func:`resolve_config` can tell a bare --resume (the run's own config) from an explicit one."""
  ap.add_argument("--config", default=None,
                  help=f"YAML training config (default: on --resume the run's own config.yaml, else {default_config})")
  ap.add_argument("--device", default="auto", help="cpu | cuda | cuda:N | auto (GPU when there is one)")
  ap.add_argument("--max-minutes", type=float, default=None, help="stop cleanly after this wall-clock budget")
  ap.add_argument("--resume", default=None, help="run folder (or checkpoint file) to continue")
  ap.add_argument("--iterations", type=int, default=None, help="total iterations of the run (overrides the config)")
  ap.add_argument("--num-envs", type=int, default=None, help="override the number of parallel worlds")
  ap.add_argument("--run-root", default=default_root, help="where new run folders are created")
  ap.add_argument("--name", default=None, help="run folder name (default: a timestamp)")


def distributed_rank() -> tuple[int, int, int]:
  """(rank, local_rank, world_size) under torchrun, (0, 0, 1) otherwise."""
  return int(os.getenv("RANK", "0")), int(os.getenv("LOCAL_RANK", "0")), int(os.getenv("WORLD_SIZE", "1"))


def rank_device(device: str) -> str:
  """Under torchrun every process simulates and learns on its own GPU (cuda:LOCAL_RANK)."""
  rank, local, world = distributed_rank()
  if world > 1 and device in ("auto", "cuda"):
    import warp as wp

    return f"cuda:{local}" if wp.get_cuda_device_count() > 0 else "cpu"
  return device


def resumed_run_dir(resume: str | Path) -> Path:
  """The run folder --resume names: the folder itself, or the folder of the checkpoint file given."""
  p = Path(resume)
  if not p.exists():
    raise FileNotFoundError(f"--resume: no such run folder or checkpoint: {p}")
  return p.parent if p.is_file() else p


def run_folder(args) -> Path:
  """The folder of this run: the resumed one, or a new one under --run-root."""
  if args.resume:
    return resumed_run_dir(args.resume)
  if distributed_rank()[2] > 1 and not args.name:
    raise ValueError("under torchrun pass --name (or --resume) so every rank agrees on the run folder")
  name = args.name or datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
  p = Path(args.run_root) / name
  if p.exists() and any(p.glob("model_*.pt")):
    raise FileExistsError(f"{p} already holds checkpoints: pass --resume {p} or another --name")
  if distributed_rank()[0] == 0:
    p.mkdir(parents=True, exist_ok=True)
  return p


RUN_CONFIG_NAME = "config.yaml"
# an evaluation runs one episode per world up to this many worlds (more episodes cycle through them)
MAX_EVAL_WORLDS = 8192


def eval_world_count(episodes: int) -> int:
  """Worlds for an evaluation of `episodes` episodes: one episode each. A world's first episode is
  fixed by the seed, but its later ones draw their terrains at reset times that depend on the policy,
  so only first episodes let two policies meet the same worlds episode for episode."""
  return max(1, min(int(episodes), MAX_EVAL_WORLDS))


def resolve_config(args, default_config: str, *, allow_other: bool = False) -> str:
  """Sets and returns ``args.config``: the given file; on --resume without one, the run folder's own
  config.yaml, so a chain of runs keeps the config it started with; else ``default_config``.

  A training resume with a --config whose settings differ from the run's is refused: the run folder
  would record one config and train on another. ``allow_other`` (evaluation of a run on other worlds)
  lifts that check."""
  run_config = resumed_run_dir(args.resume) / RUN_CONFIG_NAME if args.resume else None
  if args.config is None:
    if run_config is not None:
      if not run_config.is_file():
        raise FileNotFoundError(f"--resume {args.resume}: the run has no {RUN_CONFIG_NAME} ({run_config}); "
                                "pass the run's training config with --config")
      args.config = str(run_config)
    else:
      args.config = default_config
  elif run_config is not None and run_config.is_file() and not allow_other:
    given, run = read_merged_yaml(args.config)[0], read_merged_yaml(run_config)[0]
    if given != run:
      keys = ", ".join(differing_keys(given, run)[:6])
      raise ValueError(f"--config {args.config} differs from the resumed run's {run_config} (at {keys}): "
                       "leave --config out to continue the run as it started, or start a new run "
                       "(--init-from an export) with the new config")
  return args.config


def differing_keys(a, b, prefix: str = "") -> list[str]:
  """The dotted keys at which two nested mappings differ."""
  if not (isinstance(a, dict) and isinstance(b, dict)):
    return [prefix or "(top level)"] if a != b else []
  out = []
  for k in list(a) + [k for k in b if k not in a]:
    key = f"{prefix}.{k}" if prefix else str(k)
    if k not in a or k not in b:
      out.append(key)
    else:
      out += differing_keys(a[k], b[k], key)
  return out


def snapshot_config(run_dir: Path, config_path: str, cfg) -> None:
  """Keeps the YAML as given, its bases merged in (a run folder must not depend on files
  elsewhere), and the fully resolved config beside the checkpoints."""
  target = run_dir / RUN_CONFIG_NAME
  if not target.exists():
    target.write_text(merged_config_text(config_path))
  (run_dir / "config_resolved.json").write_text(json.dumps(to_dict(cfg), indent=2, default=str))


def merged_config_text(config_path: str | Path) -> str:
  """The config file as YAML with its bases merged in, under a comment naming where it came from."""
  data, bases = read_merged_yaml(config_path)  # one read of the file and its bases
  header = f"# {config_path}"
  if bases:
    header += " with its bases merged in\n# base chain: " + " -> ".join(map(str, [config_path, *bases]))
  return header + "\n" + yaml.safe_dump(data, sort_keys=False, default_flow_style=None)


def override_num_envs(cfg, num_envs: int | None):
  """--num-envs: worlds per process (under torchrun, per GPU)."""
  if num_envs is None:
    return cfg
  return dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, num_envs=num_envs))


def resume_and_learn(runner, args, run_dir: Path, total_iterations: int, max_minutes: float | None):
  """Loads the latest checkpoint of a resumed run, then trains up to `total_iterations` in all,
  within `max_minutes` (None: no limit). Returns the runner's LearnSummary."""
  from parkoursafe.rl import find_latest_checkpoint

  if args.resume:
    ckpt = Path(args.resume) if Path(args.resume).is_file() else find_latest_checkpoint(run_dir)
    if ckpt is None:
      raise FileNotFoundError(f"--resume {args.resume}: no model_*.pt checkpoint in {run_dir}")
    runner.load(str(ckpt))
    print(f"resumed from {ckpt} (iteration {runner.current_learning_iteration})", flush=True)
  remaining = max(0, total_iterations - runner.current_learning_iteration)
  return runner.learn(remaining, max_minutes=max_minutes)


def warm_start_from_export(runner, export: Path, load_actor, freeze_actor, critic_iterations: int, run_dir: Path,
                           max_minutes: float | None, **info) -> dict:
  """--init-from: `load_actor()` copies the export's actor into the runner, then `critic_iterations` PPO
  updates run inside `freeze_actor()` (the fresh critics alone; they are the run's first iterations).
  Returns what was loaded and how long it took, written to warm_start.json (`info` joins it)."""
  from parkoursafe.rl.checkpoint import file_sha256

  t0 = time.monotonic()
  load_actor()
  if runner.is_distributed:
    runner.alg.broadcast_parameters()
  print(f"warm start: actor from {export}; {critic_iterations} critic-only iterations", flush=True)
  if critic_iterations:
    with freeze_actor():
      runner.learn(critic_iterations, max_minutes=max_minutes)
  record = {"export": str(export), "export_sha256": file_sha256(export), **info,
            "critic_iterations": int(critic_iterations), "elapsed_s": round(time.monotonic() - t0, 1)}
  if distributed_rank()[0] == 0:
    (run_dir / "warm_start.json").write_text(json.dumps(record, indent=2))
  return record


def minutes_left(max_minutes: float | None, warm: dict | None) -> float | None:
  """The wall-clock budget left for training after a warm start took its share (None: no limit)."""
  if max_minutes is None or warm is None:
    return max_minutes
  return max(0.0, max_minutes - warm["elapsed_s"] / 60.0)
