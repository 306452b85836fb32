#!/usr/bin/env python
"""Table I and Table II of the paper from one command: every navigation method on the same tracks.

  python scripts/evaluate.py        # the best system we have (configs/eval/default.yaml); on a CPU a
                                    # short run of Table I, on a GPU 1024 episodes per method and suite
  python scripts/evaluate.py --config configs/eval/paper_deployable.yaml   # the paper's deployable system
  python scripts/evaluate.py --suite mixed --methods parkour_only,avoid_only --episodes 64 --out /tmp/ev

Writes to --out (default runs/eval/<config name>/): table1.md, table2.md, episodes.csv, evaluation.json,
success_time.png and videos/ (GIF with Pillow, else animated PNG). Every table says for each method
whether its policies read deployable inputs (depth, proprioception) or privileged ones (simulator
state). A method whose checkpoint or component is missing is reported as "not available: <why>" and
costs no time.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time
from pathlib import Path

from parkoursafe.config import validate
from parkoursafe.eval.config import AVOID_RAY_SOURCES, EvalConfig, all_grid_cells, load_eval_config, load_suite, resolve
from parkoursafe.fileio import check_writable_dir
from parkoursafe.train_common import finite_float, positive_int, run_cli

METHOD_SETS = {"table1": ("selector", "parkour_only", "avoid_only"), "baselines": ("oracle", "reach_avoid")}


def parse_args(argv=None):
  ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  ap.add_argument("--config", default="configs/eval/default.yaml", help="evaluation config (YAML)")
  ap.add_argument("--suite", default=None,
                  help="comma-separated suite names (configs/eval/suites/<name>.yaml) or paths")
  ap.add_argument("--methods", default=None,
                  help="comma-separated: parkour_only, avoid_only, selector, oracle, oracle/<d>m (sees d m ahead), "
                       "oracle_avoid, oracle_avoid/<d>m (avoid first, parkour only for low boxes), reach_avoid, selector/<cell>, "
                       "or the sets table1, baselines, table2 (default: the config's methods, plus the grid if table2)")
  ap.add_argument("--episodes", type=positive_int, default=None, help="episodes per method and suite (default: by device)")
  ap.add_argument("--device", default=None, help="cpu | cuda | cuda:N | auto (default: the config's)")
  ap.add_argument("--out", default=None, help="output folder (default: runs/eval/<config name>/)")
  ap.add_argument("--no-progress", action="store_true", help="no progress bars")
  ap.add_argument("--no-videos", action="store_true", help="skip the rollout videos")
  ap.add_argument("--avoid-rays", choices=AVOID_RAY_SOURCES, default=None,
                  help="the avoid policy's rays: the privileged fan or Depth2Ray's from depth (default: the config's)")
  ap.add_argument("--selector-rays", choices=AVOID_RAY_SOURCES, default=None,
                  help="the rays a ray-trained selector reads: the privileged fan or Depth2Ray's from depth "
                       "(default: the config's)")
  ap.add_argument("--handover-max-speed", type=finite_float, default=None,
                  help="m/s: hand a world from avoid back to parkour only at or below this base speed "
                       "(default: the config's handover_max_speed; none: the paper's ungated switch)")
  ap.add_argument("--handover-blend-steps", type=int, default=None,
                  help="policy steps over which a switching method's action moves from one policy's to the other's "
                       "after a switch (default: the config's handover_blend_steps; 0: the paper's instant switch)")
  ap.add_argument("--selector-theta", type=finite_float, default=None,
                  help="act on this theta for \"selector\" instead of its trained one (a closed-loop sweep; "
                       "default: the config's selector_theta, null: the trained theta)")
  ap.add_argument("--max-num-envs", type=positive_int, default=None,
                  help="worlds stepped at once; each runs its share of the episodes one after another (default: "
                       "the config's max_num_envs). On a CPU a few dozen worlds step faster per world than 1024")
  ap.add_argument("--debug", action="store_true", help="on an error, print the traceback too")
  return ap.parse_args(argv)


def resolve_device(device: str) -> str:
  if device != "auto":
    return "cuda:0" if device == "cuda" else device
  import warp as wp

  return "cuda:0" if wp.get_cuda_device_count() > 0 else "cpu"


def suite_paths(arg: str | None, cfg: EvalConfig) -> list[Path]:
  if arg is None:
    return [resolve(p) for p in cfg.suites]
  out = []
  for item in arg.split(","):
    p = Path(item)
    out.append(resolve(p if p.suffix in (".yaml", ".yml") else Path("configs") / "eval" / "suites" / f"{item}.yaml"))
  return out


def method_list(arg: str | None, cfg: EvalConfig, device: str = "cuda:0") -> tuple[list[str], list[str]]:
  """(methods for every suite, Table II cells for the table2 suite). Without `arg`, the config's: on a
  CPU its cpu_methods (if set) and the grid only with table2_on_cpu."""
  if arg is None:
    cpu = device == "cpu"
    methods = cfg.cpu_methods if cpu and cfg.cpu_methods is not None else cfg.methods
    grid = cfg.table2 and (cfg.table2_on_cpu or not cpu)
    return list(methods), (all_grid_cells() if grid else [])
  methods, cells = [], []
  for item in arg.split(","):
    if item == "table2":
      cells += all_grid_cells()
    elif item in METHOD_SETS:
      methods += METHOD_SETS[item]
    elif item.startswith("selector/"):
      cells.append(item)
    else:
      methods.append(item)
  return list(dict.fromkeys(methods)), list(dict.fromkeys(cells))


def main(argv=None) -> dict:
  args = parse_args(argv)
  cfg = load_eval_config(args.config)
  import dataclasses

  if args.no_videos:
    cfg = dataclasses.replace(cfg, videos=dataclasses.replace(cfg.videos, enabled=False))
  if args.avoid_rays:
    cfg = dataclasses.replace(cfg, avoid_rays=args.avoid_rays)
  if args.selector_rays:
    cfg = dataclasses.replace(cfg, selector_rays=args.selector_rays)
  if args.handover_max_speed is not None:
    cfg = dataclasses.replace(cfg, handover_max_speed=args.handover_max_speed)
    validate(cfg, "--handover-max-speed")
  if args.handover_blend_steps is not None:
    cfg = dataclasses.replace(cfg, handover_blend_steps=args.handover_blend_steps)
    validate(cfg, "--handover-blend-steps")
  if args.selector_theta is not None:
    cfg = dataclasses.replace(cfg, selector_theta=args.selector_theta)
  if args.max_num_envs is not None:
    cfg = dataclasses.replace(cfg, max_num_envs=args.max_num_envs)
  device = resolve_device(args.device or cfg.device)
  episodes = args.episodes or (cfg.cpu_episodes if device == "cpu" else cfg.gpu_episodes)
  methods, cells = method_list(args.methods, cfg, device)
  suites = [load_suite(p) for p in suite_paths(args.suite, cfg)]
  if args.out is None:
    args.out = str(Path("runs") / "eval" / Path(args.config).stem)
  check_writable_dir(args.out)  # a read-only or full disk fails now, not after every rollout

  from parkoursafe.eval.navigation import evaluate_suite
  from parkoursafe.eval.report import write_outputs

  t0 = time.perf_counter()
  if cfg.label:
    print(f"system: {cfg.label}", flush=True)
  missing = [m for m in ("PIL", "matplotlib") if importlib.util.find_spec(m) is None]
  if missing:
    print(f"without {' and '.join(missing)} (pip install -e \".[viz]\"): "
          + ", ".join(w for m, w in (("PIL", "videos as animated PNG, not GIF"),
                                    ("matplotlib", "plots as a plain raster, no axes")) if m in missing), flush=True)
  if args.methods is None and device == "cpu":
    skipped = [m for m in cfg.methods if m not in methods]
    if cfg.table2 and not cells:
      skipped.append(f"Table II ({len(all_grid_cells())} cells)")
    if skipped:
      print(f"CPU run: skipped {', '.join(skipped)} (a GPU runs them; or name them with --methods)", flush=True)
  print(f"evaluating {len(methods)} method(s) (+{len(cells)} Table II cells on {cfg.table2_suite}) on "
        f"{[s.name for s in suites]}, {episodes} episodes each, device {device}", flush=True)
  results = []
  no_videos = dataclasses.replace(cfg, videos=dataclasses.replace(cfg.videos, enabled=False))
  for i, suite in enumerate(suites):
    names = methods + (cells if suite.name == cfg.table2_suite else [])
    results.append(evaluate_suite(cfg, suite, names, episodes, device, progress=not args.no_progress))
    if i + 1 < len(suites):  # a partial write: a run cut short by a time limit keeps the suites it finished
      write_outputs(no_videos, results, methods + cells, device, episodes, args.out,
                    pending=tuple(s.name for s in suites[i + 1:]))
      print(f"[{suite.name}] done after {time.perf_counter() - t0:.0f} s; partial outputs in {args.out}", flush=True)
  paths = write_outputs(cfg, results, methods + cells, device, episodes, args.out)
  for r in results:
    grouped: dict[str, list[str]] = {}
    for name, why in r.unavailable.items():
      cell = name.split("/", 1)[1] if name.startswith("selector/") else None
      grouped.setdefault(why.replace(cell, "<cell>") if cell else why, []).append(name)
    for why, names in grouped.items():
      print(f"NOT AVAILABLE [{r.suite.name}] {', '.join(names)}: {why}")
  print(f"done in {time.perf_counter() - t0:.0f} s; wrote " + ", ".join(str(p) for p in paths.values()), flush=True)
  return {"paths": paths, "results": results, "device": device, "episodes": episodes}


def cli(argv=None) -> int:
  """The exit status of `main` (parkoursafe-evaluate, scripts/evaluate.py)."""
  if "OMP_NUM_THREADS" not in os.environ:
    import torch

    # on a CPU the policies run a few worlds at a time: torch's intra-op threads only fight the physics'
    # own thread pool for the cores (on 2 shared cores one thread took the default run from over 5 min to 2)
    torch.set_num_threads(1)
  return run_cli(main, argv)


if __name__ == "__main__":
  sys.exit(cli())
