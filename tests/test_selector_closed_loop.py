"""theta in closed loop (eval/closed_loop.py): candidates, the choice rule by hand, and a CPU run of the
shipped teacher ray selector that writes the chosen theta into a cell's predictor and result."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest
import torch

from parkoursafe.config import ConfigError, from_dict
from parkoursafe.eval.closed_loop import apply_closed_loop_theta, best_row, candidate_thetas, closed_loop_theta
from parkoursafe.selector.config import ClosedLoopThetaConfig

import testlib

ROOT = Path(__file__).resolve().parents[1]
CELL = ROOT / "assets" / "policies" / "selector_teacher_clip48_h200" / "lstm_n50_ray"  # a shipped ray cell

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_candidates_are_the_offline_theta_and_prediction_quantiles():
  grid = [0.01 * i for i in range(101)]  # r_hat = q: the quantile q of the validation steps is q itself
  cfg = ClosedLoopThetaConfig(quantiles=(0.25, 0.5, 0.505))
  assert candidate_thetas(cfg, {"theta": 0.7, "val_prediction_quantiles": grid}) == pytest.approx([0.25, 0.5, 0.505, 0.7])
  assert candidate_thetas(ClosedLoopThetaConfig(thetas=(0.3, 0.1, 0.3)), {"theta": 9.0}) == [0.1, 0.3]
  with pytest.raises(ValueError, match="val_prediction_quantiles"):
    candidate_thetas(cfg, {"name": "old", "theta": 0.7})
  with pytest.raises(ValueError, match="non-finite"):
    candidate_thetas(ClosedLoopThetaConfig(thetas=(math.nan,)), {})


def test_best_row_prefers_successes_then_time_then_the_lower_theta():
  row = lambda theta, k, t: {"theta": theta, "successes": k, "completion_time_s": (t, t, t)}  # noqa: E731
  assert best_row([row(0.1, 5, 2.0), row(0.2, 7, 3.0), row(0.3, 6, 1.0)])["theta"] == 0.2
  assert best_row([row(0.1, 7, 3.0), row(0.2, 7, 2.5), row(0.3, 7, 2.9)])["theta"] == 0.2
  assert best_row([row(0.4, 7, 2.5), row(0.2, 7, 2.5)])["theta"] == 0.2
  assert best_row([row(0.1, 0, math.nan), row(0.2, 1, 9.0)])["theta"] == 0.2  # no success: no time


def test_config_keys_are_checked():
  with pytest.raises(ConfigError, match="quantiles"):
    from_dict(ClosedLoopThetaConfig, {"quantiles": [0.5, 1.5]}, "x.yaml")
  with pytest.raises(ConfigError, match="episodes"):
    from_dict(ClosedLoopThetaConfig, {"episodes": 0}, "x.yaml")
  with pytest.raises(ValueError, match="thetas or quantiles"):
    ClosedLoopThetaConfig(enabled=True, quantiles=())


def test_closed_loop_runs_each_theta_on_the_same_episodes_and_rewrites_the_cell(tmp_path):
  """theta -1e6 hands every step to parkour, 1e6 every step to avoid; the chosen theta is one of them and
  lands in predictor.pt (what the runtime loads) and result.json, the offline one beside it."""
  from parkoursafe.selector.train import load_predictor

  cfg = ClosedLoopThetaConfig(enabled=True, eval_config=str(testlib.short_eval_config(tmp_path)), episodes=3,
                              thetas=(-1e6, 1e6))
  sweep = closed_loop_theta(cfg, CELL / "predictor.pt", [-1e6, 1e6], "cpu", log=lambda s: None)
  rows = {r["theta"]: r for r in sweep["rows"]}
  assert rows[-1e6]["parkour_share"][0] == 1.0 and rows[1e6]["parkour_share"][0] == 0.0
  assert all(r["episodes"] == 3 for r in rows.values())
  assert sweep["theta"] == best_row(sweep["rows"])["theta"] and sweep["suite"] == "mixed_val"
  assert sweep["handover_max_speed"] == 1.2 and sweep["checkpoints"]["selector"]["path"].endswith("predictor.pt")

  cell = tmp_path / "cell"
  shutil.copytree(CELL, cell)
  # the shipped cell as its training left it, before its own closed loop: the offline theta, no sweep
  offline = json.loads((cell / "result.json").read_text())
  offline = {k: v for k, v in offline.items() if k not in ("closed_loop", "theta_offline")} | {"theta": offline["theta_offline"]}
  result = apply_closed_loop_theta(cfg, offline, cell, "cpu", log=lambda s: None)
  assert result["theta_offline"] == offline["theta"] and result["theta"] in (-1e6, 1e6)
  _, theta, record = load_predictor(cell / "predictor.pt")
  assert theta == result["theta"] and record["metrics"]["closed_loop"]["rows"][0]["episodes"] == 3
  assert json.loads((cell / "result.json").read_text())["theta"] == theta
  assert apply_closed_loop_theta(cfg, result, cell, "cpu") is result, "a cell with its closed-loop theta is kept"


def test_low_box_validation_suite_holds_three_eighths_low_boxes_and_no_table_track():
  """mixed_val_low (theta of the avoid-first selectors): 3 of 8 levels are 0.2 m boxes, the rest mixed's other
  heights, and none of its boxes (x, width, height) is one of mixed's or mixed_val's."""
  from parkoursafe.eval.config import load_suite
  from parkoursafe.terrain.ahead import box_tops
  from parkoursafe.terrain.bank import TerrainBank

  def boxes(name):
    bank = TerrainBank(load_suite(ROOT / "configs" / "eval" / "suites" / f"{name}.yaml").terrain).to_torch()
    tops = box_tops(bank["quat"], bank["pos"], bank["half"]) - bank["start_height"][:, None]
    act = bank["active"]
    rows = torch.stack([bank["pos"][..., 0][act], bank["half"][..., 1][act], tops[act]], dim=1)
    return {tuple(round(float(v), 4) for v in r) for r in rows}, tops[act]

  low, tops = boxes("mixed_val_low")
  assert len(tops) == 8 * 32
  assert int((tops.sub(0.2).abs() < 1e-3).sum()) == 3 * 32
  assert {round(float(t), 2) for t in tops} == {0.2, 0.3, 0.4, 0.6, 0.8, 1.0}
  for other in ("mixed", "mixed_val"):
    assert not low & boxes(other)[0], other
