"""theta of trained selector cells, chosen again in closed loop for another system (scripts/choose_selector_theta.py).

  python scripts/choose_selector_theta.py --eval-config configs/eval/paper_deployable.yaml \\
      --cells "assets/policies/selector_teacher_clip48_h200/{model}_n{n}_{input}" --out runs/selector/paper_deployable_thetas

A cell's theta is chosen in closed loop for the system it was trained in (`eval/closed_loop.py`: its
collection's parkour policy). Deployed in another one (the depth student instead of the teacher, the
selector and the avoid policy on Depth2Ray's rays), the same theta can switch too late or too early: the
parkour policy walks another way, and the rays come from depth. This copies each cell to --out with theta
chosen by the same rule (most successes on the validation tracks, then the shortest completion time,
then the lowest theta) in the evaluation config's system; the source cells stay as they are. Each copy's
copy is theta-only: its result.json alone, with the sweep ("closed_loop") and the source's folder (relative to
the copy), theta and sha256 ("theta_source"); the runtime loads the source's weights and checks that sha256
(`selector.train.load_predictor`), so no weights are duplicated. A cell already in --out with
its sweep is skipped, so a stopped run continues where it left off; --max-minutes starts no new cell
after its budget (a cell is written whole or not at all).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import time
from pathlib import Path

from parkoursafe import resources
from parkoursafe.train_common import run_cli

SWEEP_FILE = "theta_sweep.json"


def parse_args(argv=None):
  ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n", 1)[1],
                               formatter_class=argparse.RawDescriptionHelpFormatter)
  ap.add_argument("--cells", nargs="+", required=True,
                  help="cell folders (predictor.pt, and result.json where training wrote one; or theta-only cells), or one pattern "
                       "with {model}, {n}, {input}: every existing cell of MLP/LSTM x n 10/20/50 x the three inputs")
  ap.add_argument("--out", required=True, help="folder of the copies (one sub-folder per cell)")
  ap.add_argument("--eval-config", default="configs/eval/paper_deployable.yaml",
                  help="the system the cells will run in: its parkour and avoid policies, env, gate, selector_rays")
  ap.add_argument("--suite", default="configs/eval/suites/mixed_val.yaml", help="validation tracks (never a table's)")
  ap.add_argument("--episodes", type=int, default=48)
  group = ap.add_mutually_exclusive_group()
  group.add_argument("--thetas", type=float, nargs="+", help="candidate thetas, the same for every cell")
  group.add_argument("--theta-factors", type=float, nargs="+", default=[0.6, 0.8, 1.0, 1.25, 1.5],
                     help="candidates as multiples of each cell's own theta (default: 0.6 0.8 1 1.25 1.5)")
  ap.add_argument("--device", default="cpu")
  ap.add_argument("--max-minutes", type=float, default=None, help="no new cell is started after this budget")
  ap.add_argument("--debug", action="store_true")
  args = ap.parse_args(argv)
  if args.episodes < 1:
    ap.error("--episodes must be >= 1")
  if args.theta_factors and not args.thetas and any(not f > 0 for f in args.theta_factors):
    ap.error("--theta-factors must be > 0")
  return args


def cell_folders(specs: list[str]) -> list[Path]:
  """The cell folders named by `specs`: the folders themselves, or one pattern's existing cells."""
  from parkoursafe.selector.config import GridConfig, grid_cells
  from parkoursafe.selector.train import is_selector_cell

  if len(specs) == 1 and "{" in specs[0]:
    found = [resources.resolve(specs[0].format(model=c.model, n=c.n, input=c.input)) for c in grid_cells(GridConfig())]
    found = [p for p in found if is_selector_cell(p)]
    if not found:
      raise FileNotFoundError(f"no cell (predictor.pt, or a theta-only cell) matches {specs[0]}")
    return found
  folders = [resources.resolve(s) for s in specs]
  for p in folders:
    if not is_selector_cell(p):
      raise FileNotFoundError(f"{p} is not a selector cell folder (no predictor.pt, not a theta-only cell)")
  return folders


def candidates(args, theta: float) -> list[float]:
  values = args.thetas if args.thetas else [theta * f for f in args.theta_factors]
  return sorted({float(v) for v in values})


def choose_for_cell(src: Path, dst: Path, args, log=print) -> dict:
  """Copies cell `src` to `dst` with theta chosen in closed loop in args.eval_config's system; returns its result."""
  from parkoursafe.eval.closed_loop import closed_loop_theta
  from parkoursafe.rl.checkpoint import file_sha256
  from parkoursafe.selector.config import ClosedLoopThetaConfig
  from parkoursafe.selector.train import load_predictor, predictor_weights

  # the file's contents, checked (a foreign file fails before any episode runs)
  _, theta, saved = load_predictor(src)
  # the training's result: result.json beside it, else the copy the predictor file carries
  source = json.loads((src / "result.json").read_text()) if (src / "result.json").is_file() else dict(saved["metrics"])
  source.pop("theta_source", None)  # a theta-only source: the copy names the weights' own cell
  weights = predictor_weights(src)
  thetas = candidates(args, theta)
  cfg = ClosedLoopThetaConfig(enabled=True, eval_config=args.eval_config, suite=args.suite, episodes=args.episodes,
                              thetas=tuple(thetas))
  sweep = closed_loop_theta(cfg, src, thetas, args.device, log=log)
  tmp = dst.with_name(dst.name + ".tmp")
  shutil.rmtree(tmp, ignore_errors=True)
  tmp.mkdir(parents=True)
  # the weights' cell relative to the copy, so the pair moves together (a repository clone, the installed package)
  result = {**source, "theta": sweep["theta"], "closed_loop": sweep,
            "theta_source": {"cell": os.path.relpath(weights.parent.resolve(), dst.resolve()), "theta": theta,
                             "predictor_sha256": file_sha256(weights)}}
  (tmp / "result.json").write_text(json.dumps(result, indent=2, default=float))
  shutil.rmtree(dst, ignore_errors=True)
  tmp.rename(dst)  # the cell appears whole or not at all
  log(f"[{dst.name}] theta {theta:.4g} -> {sweep['theta']:.4g} (closed loop, {args.episodes} episodes of {sweep['suite']})")
  return result


def chosen_cells(out: Path) -> dict[str, dict]:
  """result.json of every cell in `out` whose theta was chosen here (name -> result), by name."""
  found = {}
  for path in sorted(out.glob("*/result.json")):
    result = json.loads(path.read_text())
    if "theta_source" in result:
      found[path.parent.name] = result
  return found


def summary_markdown(results: dict[str, dict]) -> str:
  lines = ["# theta chosen in closed loop", "",
           "Each theta ran on the same validation episodes; the rule: most successes, then the shortest mean completion "
           "time, then the lowest theta. Successes in brackets.", "",
           "| cell | system (eval config) | tracks | source theta | thetas tried | chosen | successes | "
           "completion time (s) | time in parkour |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
  for name, r in results.items():
    sweep = r["closed_loop"]
    best = next(row for row in sweep["rows"] if row["theta"] == sweep["theta"])
    tried = ", ".join(f"{row['theta']:.4g} ({row['successes']})" for row in sweep["rows"])
    lines.append(f"| {name} | `{sweep['eval_config']}` | {sweep['episodes']} of `{sweep['suite']}` | "
                 f"{r['theta_source']['theta']:.4g} | {tried} | {sweep['theta']:.4g} | "
                 f"{best['successes']}/{best['episodes']} | {best['completion_time_s'][0]:.2f} | "
                 f"{best['parkour_share'][0]:.0%} |")
  return "\n".join(lines) + "\n"


def main(argv=None) -> dict:
  args = parse_args(argv)
  folders = cell_folders(args.cells)
  out = Path(args.out)
  out.mkdir(parents=True, exist_ok=True)
  deadline = time.monotonic() + 60 * args.max_minutes if args.max_minutes else None
  results, skipped, done = {}, [], chosen_cells(out)
  for i, src in enumerate(folders):
    dst = out / src.name
    if src.name in done:
      results[src.name] = done[src.name]
      print(f"cell {i + 1}/{len(folders)}: {src.name} already chosen, kept", flush=True)
      continue
    if deadline is not None and time.monotonic() > deadline:
      skipped.append(src.name)
      continue
    print(f"cell {i + 1}/{len(folders)}: {src.name}", flush=True)
    results[src.name] = choose_for_cell(src, dst, args, log=lambda s: print(s, flush=True))
  every = chosen_cells(out)  # the summary covers the cells of earlier invocations into --out too
  sweep = {"cells": {k: {"theta": v["theta"], "source": v["theta_source"], "eval_config": v["closed_loop"]["eval_config"],
                     "suite": v["closed_loop"]["suite"], "episodes": v["closed_loop"]["episodes"],
                     "rows": v["closed_loop"]["rows"]} for k, v in every.items()}, "not_done": skipped}
  (out / SWEEP_FILE).write_text(json.dumps(sweep, indent=2, default=float))
  (out / "theta_sweep.md").write_text(summary_markdown(every))
  if skipped:
    print(f"stopped by --max-minutes before {', '.join(skipped)}; run again to continue", flush=True)
  return {"out": str(out), "cells": list(results), "not_done": skipped}


def cli(argv=None) -> int:
  return run_cli(main, argv)
