"""Policy selector (paper Sec. III-C, Table II): collect the rollout dataset and train the reward predictors.

  python scripts/train_selector.py --config configs/train_selector.yaml --collect [--dataset DIR] \\
      [--cell model=lstm,n=50,input=depth_latent | --grid] [--device cuda] [--max-minutes M] [--resume RUN]

--collect rolls the parkour policy out first and writes the dataset (to --dataset, else the config's
``dataset``, else RUN/dataset); without it the dataset must exist. Then one cell (``--cell``, default the
config's ``cell``) or the whole grid (``--grid``: models x histories x inputs of the config) is trained.
Each cell writes RUN/cells/<name>/ (checkpoint.pt, predictor.pt with theta, result.json); the run writes
results.json / results.md (validation MSE and theta per cell), TensorBoard logs and run.json. --resume RUN
continues unfinished cells from their checkpoints; --max-minutes stops cleanly (finished cells are kept).
With ``closed_loop.enabled`` each trained cell's theta is then chosen in closed loop on validation tracks
(eval/closed_loop.py): the offline theta stays in result.json as theta_offline.

Under ``torchrun --nproc-per-node=G`` (pass --name or --resume; --device cpu runs the ranks over gloo): the
collection splits collect.env.num_envs worlds across the ranks (each on its own GPU, its own seeds, its own
shards; rank 0 merges metadata.json), training averages the gradients of rank-sharded batches, and rank 0
alone writes run.json, TensorBoard, the cells' files and results.json / results.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

from parkoursafe.config import load
from parkoursafe.eval.closed_loop import apply_closed_loop_theta
from parkoursafe.rl.runners import distributed
from parkoursafe.rl.runners.stop import StopOnSignal
from parkoursafe.selector.collector import collect_to_folder, collected_parkour_record, load_dataset
from parkoursafe.selector.config import TrainSelectorConfig, grid_cells, parse_cell
from parkoursafe.selector.train import train_cell, write_results
from parkoursafe.train_common import (check_world_memory, distributed_rank, minutes, positive_int, prepare_run_folder,
                                      rank_device, resolve_config, run_cli, write_run_folder)


def parse_args(argv=None):
  ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  ap.add_argument("--config", default=None,
                  help="YAML config (default: on --resume the run's own config.yaml, else configs/train_selector.yaml)")
  ap.add_argument("--dataset", default=None, help="dataset folder (read, or written with --collect)")
  ap.add_argument("--collect", action="store_true", help="collect the dataset first")
  ap.add_argument("--device", default="auto", help="cpu | cuda | cuda:N | auto")
  ap.add_argument("--max-minutes", type=minutes, default=None, help="wall-clock budget of the whole run")
  ap.add_argument("--resume", default=None, help="run folder to continue")
  ap.add_argument("--run-root", default=str(Path("runs") / "selector"))
  ap.add_argument("--name", default=None, help="run folder name (default: a timestamp)")
  ap.add_argument("--num-envs", type=positive_int, default=None, help="override collect.env.num_envs")
  ap.add_argument("--steps", type=positive_int, default=None, help="override collect.steps (policy steps per world)")
  ap.add_argument("--parkour-policy", default=None, help="override collect.parkour_policy")
  ap.add_argument("--depth2ray", default=None, help="override collect.depth2ray")
  ap.add_argument("--debug", action="store_true", help="on an error, print the traceback too")
  group = ap.add_mutually_exclusive_group()
  group.add_argument("--cell", default=None, help="model=<mlp|lstm>,n=<int>,input=<depth_latent|ray|depth_image>")
  group.add_argument("--grid", action="store_true", help="train every cell of the config's grid (Table II)")
  return ap.parse_args(argv)


def apply_overrides(cfg: TrainSelectorConfig, args) -> TrainSelectorConfig:
  c = cfg.collect
  if args.num_envs is not None:
    c = dataclasses.replace(c, env=dataclasses.replace(c.env, num_envs=args.num_envs))
  for key, value in (("steps", args.steps), ("parkour_policy", args.parkour_policy), ("depth2ray", args.depth2ray)):
    if value is not None:
      c = dataclasses.replace(c, **{key: value})
  return dataclasses.replace(cfg, collect=c)


def collected_parkour_policy(meta: dict) -> str | None:
  """The parkour policy that drove the dataset's rollouts (its metadata), for the closed loop: the predictor
  forecasts that policy's rewards. Raises ValueError when the file has changed since the collection."""
  from parkoursafe.rl.checkpoint import file_sha256

  rec = collected_parkour_record(meta)
  path = rec.get("path")
  if not path:
    return None  # a dataset from before the metadata named it: the eval config's parkour policy
  if not Path(path).is_file():
    raise FileNotFoundError(f"the dataset was collected with the parkour policy {path}, which is missing: the closed "
                            "loop must run the policy whose rewards the predictor learnt")
  now = file_sha256(path) if rec.get("sha256") else None
  if now is not None and now != rec["sha256"]:
    raise ValueError(f"the dataset was collected with {path} of sha256 {rec['sha256'][:12]}..., the file now has "
                     f"{now[:12]}...: collect again (--collect) or restore that file")
  return str(path)


def torch_device(device: str) -> str:
  import torch

  if device == "auto":
    return "cuda" if torch.cuda.is_available() else "cpu"
  return device


def all_results(run_dir: Path) -> list[dict]:
  """Every cell's result.json in the run folder (cells trained by earlier, resumed invocations included)."""
  return [json.loads(p.read_text()) for p in sorted((run_dir / "cells").glob("*/result.json"))]


def main(argv=None) -> dict:
  args = parse_args(argv)
  try:
    return run(args)
  finally:
    distributed.shutdown()


def run(args) -> dict:
  # a bare --resume takes the run's config.yaml; an explicit --config may differ, for a selector run is a
  # set of cells on one dataset and a later cell may train another way (e.g. with its theta in closed loop)
  resolve_config(args, "configs/train_selector.yaml", allow_other=True)
  cfg = apply_overrides(load(TrainSelectorConfig, args.config), args)
  rank, _, world = distributed_rank()
  args.device = rank_device(args.device)  # torchrun: cuda:LOCAL_RANK per rank
  if args.collect:
    check_world_memory(cfg.collect.env.num_envs, torch_device(args.device), what="collect.env.num_envs")
  if args.cell is not None:
    parse_cell(args.cell)  # a bad --cell fails before the run folder is written
  run_dir = prepare_run_folder(args, "selector", cfg, allow_other=True)  # its phase; other settings allowed
  distributed.init(torch_device(args.device))
  say = print if rank == 0 else (lambda *a, **k: None)
  overrides = {"collect.env.num_envs": args.num_envs, "collect.steps": args.steps,
               "collect.parkour_policy": args.parkour_policy, "collect.depth2ray": args.depth2ray}
  write_run_folder(run_dir, "selector", args.config, cfg, overrides, replace_config=True)
  t0 = time.monotonic()
  deadline = t0 + 60 * args.max_minutes if args.max_minutes else None
  record_path = run_dir / "run.json"
  record = json.loads(record_path.read_text()) if record_path.is_file() else {}
  distributed.barrier()  # every rank has read run.json before rank 0 rewrites it
  dataset = Path(args.dataset or record.get("dataset") or cfg.dataset or run_dir / "dataset")
  if args.collect and not (args.resume and (dataset / "metadata.json").is_file()):
    meta = collect_to_folder(cfg.collect, dataset, device=args.device, seed=cfg.seed, log=say)
    say(f"dataset: {meta['counts']} -> {dataset}", flush=True)
  data = load_dataset(dataset)
  # explicit --cell / --grid win; a bare --resume continues what the run was started with
  use_grid = args.grid or (args.cell is None and bool(record.get("grid")))
  cell_text = args.cell or (None if args.grid else record.get("cell")) or cfg.cell
  cells = grid_cells(cfg.grid) if use_grid else [parse_cell(cell_text)]
  record.update(dataset=str(dataset), grid=use_grid, cell=None if use_grid else cell_text,
                cells=[c.name for c in cells])
  if rank == 0:
    record_path.write_text(json.dumps(record, indent=2))

  from torch.utils.tensorboard import SummaryWriter

  device = torch_device(args.device)
  writer = SummaryWriter(str(run_dir / "tensorboard")) if rank == 0 else None
  meta = {"path": str(dataset), "episodes": data.meta["counts"]["episodes"],
          "val_episodes": data.meta["counts"]["val_episodes"], "horizon": cfg.samples.horizon,
          "policies": data.meta.get("policies")}
  results = []
  driver = collected_parkour_policy(meta) if cfg.closed_loop.enabled else None
  stop = StopOnSignal().__enter__()  # Ctrl-C / SIGTERM: the cell in training stops after its epoch
  try:
    for i, cell in enumerate(cells):
      if stop.requested is not None:
        break
      say(f"cell {i + 1}/{len(cells)}: {cell.name}", flush=True)
      result = train_cell(cell, data, cfg, run_dir / "cells" / cell.name, device=device, deadline=deadline,
                          writer=writer, log=lambda s: say(s, flush=True))
      if cfg.closed_loop.enabled and rank == 0 and not (deadline is not None and time.monotonic() > deadline) \
          and stop.requested is None:
        result = apply_closed_loop_theta(cfg.closed_loop, result, run_dir / "cells" / cell.name, device,
                                         log=lambda s: say(s, flush=True), parkour_policy=driver)
      results.append(result)
      if rank == 0:
        write_results(all_results(run_dir), run_dir, meta)  # the table covers every cell of the run folder
  finally:
    stop.__exit__()
    if writer is not None:
      writer.close()
  done = sum(r["status"] == "done" for r in results)
  say(f"{done}/{len(cells)} cells done in {time.monotonic() - t0:.0f} s; table: {run_dir / 'results.md'}", flush=True)
  return {"run_dir": str(run_dir), "dataset": str(dataset), "results": results, "world_size": world, "rank": rank,
          "stopped_by_signal": stop.name}


def cli(argv=None) -> int:
  """The exit status of `main` (parkoursafe-train selector, scripts/train_selector.py)."""
  return run_cli(main, argv)


if __name__ == "__main__":
  sys.exit(cli())
