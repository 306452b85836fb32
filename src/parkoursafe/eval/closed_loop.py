"""theta in closed loop: "ours" (Table I's selector) run on validation tracks with each candidate theta.

The offline choice (selector/train.py) scores every validation step's "parkour iff r_hat > theta" against
that step's label alone. In closed loop one decision changes the next states: a switch that comes a
second late hands the avoid policy a robot standing in front of the box, which it often cannot get
around (results/archive/cpu_teacher_gate/README.md). So the theta that is best step by step can be the
worst in closed loop. :func:`closed_loop_theta` tries the candidates on the same episodes (one env,
one schedule) and keeps the one with the most successes, then the shortest mean completion time, then
the lowest theta (the faster policy more often).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import torch

from parkoursafe.eval.config import load_eval_config, load_suite
from parkoursafe.eval.episodes import summarize
from parkoursafe.eval.methods import build_method
from parkoursafe.eval.navigation import run_method, suite_worlds
from parkoursafe.rl.checkpoint import atomic_save
from parkoursafe.selector.config import ClosedLoopThetaConfig


def candidate_thetas(cfg: ClosedLoopThetaConfig, result: dict) -> list[float]:
  """cfg.thetas, or the cell's offline theta plus r_hat at cfg.quantiles of its validation steps
  (result["val_prediction_quantiles"], r_hat at the quantiles 0, 0.01, ..., 1); sorted, no duplicates."""
  if cfg.thetas:
    thetas = list(cfg.thetas)
  else:
    grid = result.get("val_prediction_quantiles")
    if not grid:
      raise ValueError(f"cell {result.get('name')}: no val_prediction_quantiles in its result (retrain the cell)")
    q = np.linspace(0.0, 1.0, len(grid))
    thetas = [float(result["theta"])] + [float(np.interp(x, q, grid)) for x in cfg.quantiles]
  if not all(math.isfinite(t) for t in thetas):
    raise ValueError(f"closed_loop: non-finite theta among {thetas}")
  return sorted(set(thetas))


def best_row(rows: list[dict]) -> dict:
  """Most successes, then the shortest mean completion time (successful episodes), then the lowest theta."""
  def key(r):
    t = r["completion_time_s"][0]
    return (-r["successes"], t if math.isfinite(t) else math.inf, r["theta"])
  return min(rows, key=key)


def closed_loop_theta(cfg: ClosedLoopThetaConfig, predictor: Path, thetas: list[float], device: str,
                      log=print, parkour_policy: str | None = None) -> dict:
  """Runs "ours" with the predictor file `predictor` at every theta on cfg.suite (cfg.episodes episodes,
  the same ones for each theta) with the policies, env and gate of cfg.eval_config; `parkour_policy` (the
  one whose rollouts the predictor learnt, when given) replaces the config's parkour checkpoint, since the
  predictor forecasts that policy's rewards. Returns {"theta", "rows" (one summary per theta), "suite",
  "episodes", "eval_config", "checkpoints"}."""
  ecfg = load_eval_config(cfg.eval_config)
  ckpts = dataclasses.replace(ecfg.checkpoints, selector=str(predictor))
  if parkour_policy:
    ckpts = dataclasses.replace(ckpts, parkour=str(parkour_policy))
  ecfg = dataclasses.replace(ecfg, checkpoints=ckpts)
  suite = load_suite(cfg.suite)
  worlds = suite_worlds(ecfg, suite, cfg.episodes, device)
  rows = []
  for theta in thetas:
    method = build_method("selector", worlds.policies, ecfg.checkpoints, worlds.env, ecfg.handover_max_speed, theta,
                          ecfg.handover_blend_steps, ecfg.selector_rays)
    ep = run_method(worlds.env, method, worlds.quota, worlds.max_steps, episodes=worlds.episodes)
    s = summarize(ep)
    rows.append({"theta": float(theta), "episodes": s["episodes"], "successes": s["successes"],
                 "success_rate": s["success_rate"], "completion_time_s": s["completion_time_s"],
                 "parkour_share": s["parkour_share"], "switches": s["switches"],
                 "fall_rate": s["fall_rate"], "stall_rate": s["stall_rate"]})
    log(f"closed loop theta {theta:.4g}: success {s['success_rate'][0]:.1%} of {s['episodes']}, "
        f"parkour share {s['parkour_share'][0]:.2f}")
  best = best_row(rows)
  return {"theta": best["theta"], "rows": rows, "suite": suite.name, "suite_seed": suite.seed,
          "episodes": cfg.episodes, "eval_config": str(cfg.eval_config),
          "handover_max_speed": ecfg.handover_max_speed, "checkpoints": dict(worlds.policies.records)}


def apply_closed_loop_theta(cfg: ClosedLoopThetaConfig, result: dict, cell_dir: Path, device: str, log=print,
                            parkour_policy: str | None = None) -> dict:
  """After a cell is trained: chooses theta in closed loop (with `parkour_policy`, the policy that drove
  the collection, as the parkour policy) and writes it into the cell's predictor.pt and result.json
  ("theta"; the offline one stays as "theta_offline", the sweep as "closed_loop"). A cell that already
  has its closed-loop theta is left as it is. Returns the updated result."""
  if result.get("status") != "done" or "closed_loop" in result:
    return result
  path = cell_dir / "predictor.pt"
  sweep = closed_loop_theta(cfg, path, candidate_thetas(cfg, result), device, log=log, parkour_policy=parkour_policy)
  record = torch.load(path, map_location="cpu", weights_only=True)
  result = {**result, "theta_offline": result["theta"], "theta": sweep["theta"], "closed_loop": sweep}
  save_cell(record, result, cell_dir)
  log(f"[{result['name']}] theta {result['theta_offline']:.4g} (offline) -> {sweep['theta']:.4g} (closed loop)")
  return result


def save_cell(record: dict, result: dict, cell_dir: Path) -> None:
  """A cell's predictor.pt (`record`, a predictor file's contents) with result["theta"] and the result as its
  metrics, and its result.json, into `cell_dir`."""
  record = {**record, "theta": float(result["theta"]), "metrics": result}
  atomic_save(record, cell_dir / "predictor.pt")
  (cell_dir / "result.json").write_text(json.dumps(result, indent=2, default=float))
