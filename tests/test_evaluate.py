"""Navigation evaluation pieces by hand: policy time shares and switch counting on a hand-built
trace, outcomes, the summary (completion time, Wilson interval), the episode schedule, the
deterministic-config check, method names, tables, the APNG writer and the bar chart."""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace
from pathlib import Path

import numpy as np
import pytest
import torch

from parkoursafe.envs.parkour import DomainRandConfig, ParkourEnvConfig
from parkoursafe.eval.config import (CheckpointsConfig, EvalConfig, all_grid_cells, check_deterministic, load_eval_config,
                                     load_suite)
from parkoursafe.eval.episodes import PolicyUsageTracker, outcome_of, summarize
from parkoursafe.eval.methods import oracle_lookahead, selector_checkpoint
from parkoursafe.eval.navigation import box_gap_ahead, episode_schedule
from parkoursafe.eval.plots import bar_chart_ci
from parkoursafe.eval.video import apng_frame_count, write_apng
from parkoursafe.sensors.viz import read_png

import testlib

ROOT = Path(__file__).resolve().parents[1]


def test_usage_tracker_on_a_hand_built_trace():
  # world 0: parkour, parkour, avoid, avoid, parkour -> ends after step 5: 2 switches, 3/5 in parkour
  # world 1: avoid x3 -> ends after step 3 (0 switches, all avoid); then parkour, avoid (episode still running)
  trace = [(0, 1), (0, 1), (1, 1), (1, 0), (0, 1)]
  done_at = {2: [False, True], 4: [True, False]}  # step index -> which worlds ended in that step
  tr = PolicyUsageTracker(2, "cpu")
  ended = []
  for t, active in enumerate(trace):
    # base x and planar speed of each world at step t
    tr.record(torch.tensor(active), torch.tensor([0.5 * t, 10.0 + t]), torch.tensor([0.1 * t, 3.0 - t]))
    if t in done_at:
      done = torch.tensor(done_at[t])
      got = tr.take(done)
      ended += [(w, got["parkour_share"][w].item(), got["avoid_share"][w].item(), got["switches"][w].item(),
                 got["policy_steps"][w].item(), got["first_avoid_x"][w].item(), got["first_parkour_x"][w].item(),
                 got["first_parkour_speed"][w].item()) for w in range(2) if done[w]]
  assert ended[0][:6] == (1, 0.0, 1.0, 0, 3, 10.0) and np.isnan(ended[0][6]) and np.isnan(ended[0][7])  # avoid only
  assert ended[1][0] == 0 and ended[1][1:3] == pytest.approx((0.6, 0.4)) and ended[1][3:6] == (2, 5, 1.0)
  assert ended[1][6:] == pytest.approx((0.0, 0.0))  # parkour from its first step, at x = 0 and rest
  # world 1's second episode: parkour first acted at step 3 (x = 13, speed 0), avoid at step 4 (x = 14);
  # world 0's is cleared
  assert tr.first_avoid_x[1].item() == 14.0 and np.isnan(tr.first_avoid_x[0].item())
  assert (tr.first_parkour_x[1].item(), tr.first_parkour_speed[1].item()) == (13.0, 0.0)
  assert np.isnan(tr.first_parkour_x[0].item()) and np.isnan(tr.first_parkour_speed[0].item())
  # world 1's second episode so far: parkour then avoid = one switch (its first decision is not a switch)
  assert tr.switches.tolist()[1] == 1 and tr.steps[1].tolist() == [1, 1]
  assert tr.prev.tolist() == [-1, 1]  # world 0 was cleared by its episode end


def test_box_gap_ahead_by_hand():
  """Track 0: boxes spanning x 3.0-3.4 and 5.0-6.0; track 1: one inactive box. The gap is to the near edge of
  the nearest box whose far edge is ahead; beside a box it is negative; no box ahead or no x: NaN."""
  bank = SimpleNamespace(pos=np.array([[[3.2, 0, 0], [5.5, 0, 0]], [[4.0, 0, 0], [0, 0, 0]]]),
                         half=np.array([[[0.2, 0.3, 0.5], [0.5, 0.3, 0.5]], [[0.2, 0.3, 0.5], [0, 0, 0]]]),
                         active=np.array([[True, True], [False, False]]))
  terrain = np.array([0, 0, 0, 0, 1, 0])
  x = np.array([1.0, 3.1, 3.5, 7.0, 1.0, np.nan])
  gap = box_gap_ahead(bank, terrain, x)
  np.testing.assert_allclose(gap[:3], [2.0, -0.1, 1.5])
  assert np.isnan(gap[3:]).all()


def test_outcomes_and_summary_by_hand():
  success = np.array([True, False, True, True, False])
  fell = np.array([False, True, False, False, False])
  stalled = np.array([False, False, False, False, True])
  out = outcome_of(success, fell, stalled)
  assert out.tolist() == ["success", "fall", "success", "success", "stall"]
  ep = {"success": success, "outcome": out, "episode_time": np.array([10.0, 3.0, 12.0, 14.0, 20.0]),
        "collided": np.array([0, 1, 0, 1, 0]), "cost": np.array([0.0, 5.0, 0.0, 2.0, 1.0]),
        "parkour_share": np.array([1.0, 1.0, 0.5, 0.0, 0.5]), "avoid_share": np.array([0.0, 0.0, 0.5, 1.0, 0.5]),
        "switches": np.array([0, 0, 1, 0, 3])}
  s = summarize(ep)
  assert s["episodes"] == 5 and s["successes"] == 3
  assert s["completion_time_s"][0] == pytest.approx(12.0)  # (10 + 12 + 14) / 3: successful episodes only
  lo, hi = s["completion_time_s"][1:]
  assert 10.0 <= lo <= 12.0 <= hi <= 14.0
  # Wilson 95 % of 3/5 by hand: centre (0.6 + z^2/10) / (1 + z^2/5), half z sqrt(0.24/5 + z^2/100) / (1 + z^2/5)
  z = 1.959963984540054
  centre, half = (0.6 + z * z / 10) / (1 + z * z / 5), z * np.sqrt(0.24 / 5 + z * z / 100) / (1 + z * z / 5)
  assert s["success_rate"] == pytest.approx((0.6, centre - half, centre + half))
  assert s["success_rate"][1:] == pytest.approx((0.2307, 0.8824), abs=1e-3)
  assert s["collision_rate"][0] == pytest.approx(0.4) and s["episode_cost"][0] == pytest.approx(1.6)
  assert s["parkour_share"][0] == pytest.approx(0.6) and s["switches"][0] == pytest.approx(0.8)
  assert s["fall_rate"][0] == pytest.approx(0.2) and s["stall_rate"][0] == pytest.approx(0.2)
  assert s["timeout_rate"][0] == 0.0


def test_schedule_is_seeded_and_independent_of_the_world_count():
  a = episode_schedule(7, 50, num_envs=2, quota=3)  # episodes e = k * N + w
  b = episode_schedule(7, 50, num_envs=3, quota=2)
  flat = lambda s: s.T.reshape(-1)  # noqa: E731  (e order)
  assert np.array_equal(flat(a), flat(b)) and a.shape == (2, 3) and b.shape == (3, 2)
  assert np.array_equal(a, episode_schedule(7, 50, 2, 3)) and not np.array_equal(a, episode_schedule(8, 50, 2, 3))
  assert a.min() >= 0 and a.max() < 50


def test_schedule_meets_every_track_once_before_any_twice():
  """An episode is deterministic: a track drawn twice repeats its outcome, so the schedule is a sequence of
  permutations of the bank, and the first B episodes are B distinct tracks."""
  flat = episode_schedule(3, 20, num_envs=7, quota=7).T.reshape(-1)  # 49 episodes over 20 tracks
  assert sorted(flat[:20]) == list(range(20)) and sorted(flat[20:40]) == list(range(20))
  assert len(set(flat[40:])) == 9
  few = episode_schedule(3, 1000, num_envs=64, quota=2).T.reshape(-1)
  assert len(set(few)) == 128


def test_waypoint_passed_by_hand():
  """Track from (0, 0) to (8, 0); the target waypoint at (7, 0). Robot (a) on the track 0.5 m before it, (b) past
  it, (c) 0.4 m to the side and 0.08 m before it (after a detour: the target is 79 degrees off the track
  direction), (d) 0.4 m to the side and 1 m before it (22 degrees)."""
  from parkoursafe.eval.navigation import waypoint_passed

  base = torch.tensor([[6.5, 0.0], [7.1, 0.0], [6.92, -0.4], [6.0, -0.4]])
  n = base.shape[0]
  start, goal, target = torch.zeros(n, 2), torch.tensor([[8.0, 0.0]]).expand(n, 2), torch.tensor([[7.0, 0.0]]).expand(n, 2)
  assert waypoint_passed(base, start, goal, target).tolist() == [False, True, False, False]  # 90: passed along
  assert waypoint_passed(base, start, goal, target, 45.0).tolist() == [False, True, True, False]
  assert waypoint_passed(base, start, goal, target, 20.0).tolist() == [False, True, True, True]  # atan(0.4/1) = 21.8
  # a diagonal track: robots at (0, 0.5) and (1.2, 0.5) see the target (1, 1) 1.06 ahead and 0.35 beside (18
  # degrees off the track), and 0.21 ahead and 0.49 beside (67 degrees)
  diagonal = waypoint_passed(torch.tensor([[0.0, 0.5], [1.2, 0.5]]), torch.zeros(2, 2),
                             torch.tensor([[4.0, 4.0]]).expand(2, 2), torch.tensor([[1.0, 1.0]]).expand(2, 2), 45.0)
  assert diagonal.tolist() == [False, True]


def test_shipped_suites_hold_a_track_for_every_default_gpu_episode():
  cfg = load_eval_config(ROOT / "configs" / "eval" / "default.yaml")
  for path in cfg.suites:
    t = load_suite(ROOT / path).terrain
    assert len(t.kinds) * t.num_levels * t.num_variants >= cfg.gpu_episodes, path


def test_shipped_eval_config_is_deterministic_and_randomness_is_refused():
  cfg = load_eval_config(ROOT / "configs" / "eval" / "default.yaml")
  check_deterministic(cfg.env)
  with pytest.raises(ValueError, match=r"joint_reset_noise|domain_rand\.added_mass"):
    check_deterministic(ParkourEnvConfig())  # the training defaults randomise everything
  env = dataclasses.replace(cfg.env, domain_rand=dataclasses.replace(cfg.env.domain_rand, push_interval_s=8.0))
  with pytest.raises(ValueError, match="push_interval_s"):
    check_deterministic(env)
  assert isinstance(cfg.env.domain_rand, DomainRandConfig)


def test_method_names_and_checkpoint_paths():
  cells = all_grid_cells()
  assert len(cells) == 18 and cells[0] == "selector/mlp_n50_depth_latent" and "selector/lstm_n10_ray" in cells
  ck = CheckpointsConfig(selector="a/best", selector_grid="sel/{model}_n{n}_{input}")
  assert selector_checkpoint("selector", ck) == "a/best"
  assert selector_checkpoint("selector/lstm_n20_depth_image", ck) == "sel/lstm_n20_depth_image"
  mod = testlib.load_script("evaluate", "evaluate_script")
  methods, grid = mod.method_list("table1,oracle,selector/mlp_n10_ray", EvalConfig())
  assert methods == ["selector", "parkour_only", "avoid_only", "oracle"] and grid == ["selector/mlp_n10_ray"]
  assert mod.method_list("table2", EvalConfig())[1] == cells
  assert oracle_lookahead("oracle") == math.inf and oracle_lookahead("oracle/2.5m") == 2.5
  assert oracle_lookahead("selector") is None and oracle_lookahead("oracle_x") is None
  for bad in ("oracle/2.5", "oracle/-1m", "oracle/0m", "oracle/abcm", "oracle/infm"):
    with pytest.raises(ValueError, match="oracle/<d>m"):
      oracle_lookahead(bad)
  assert oracle_lookahead("oracle_avoid") == math.inf and oracle_lookahead("oracle_avoid/2m") == 2.0
  with pytest.raises(ValueError, match="oracle_avoid/<d>m"):
    oracle_lookahead("oracle_avoid/2")


def test_tables_show_unavailable_methods_and_the_paper(tmp_path):
  from parkoursafe.eval.navigation import SuiteResult
  from parkoursafe.eval.config import SuiteConfig
  from parkoursafe.eval.report import table1_markdown, table2_markdown
  from parkoursafe.terrain.bank import TerrainBank
  from parkoursafe.terrain.config import TerrainBankConfig

  n = 4
  ep = {"slot": np.zeros(n, int), "world": np.arange(n), "terrain": np.arange(n), "level": np.zeros(n, int),
        "success": np.array([1, 1, 0, 1]), "outcome": np.array(["success", "success", "fall", "success"], dtype=object),
        "episode_time": np.array([8.0, 9.0, 2.0, 10.0]), "collided": np.zeros(n), "cost": np.zeros(n),
        "parkour_share": np.ones(n), "avoid_share": np.zeros(n), "switches": np.zeros(n, int)}
  bank = TerrainBank(TerrainBankConfig(kinds=("obstacle_track",), num_levels=1, num_variants=4))
  r = SuiteResult(SuiteConfig(), n, 1, {"parkour_only": ep}, {"avoid_only": "no avoid policy checkpoint at x"}, {}, {},
                  bank, {"parkour_only": 1.0})
  t1 = table1_markdown([r], ["parkour_only", "avoid_only"])
  assert "| Parkour Policy Only | — | 75.0 % [" in t1 and "| 9 [" in t1 and "| 78 % | 87.8 |" in t1
  assert "| Avoid Policy Only | — | not available: no avoid policy checkpoint at x |" in t1 and "| 91 % | 105.6 |" in t1
  # every row says whether its policies read deployable or privileged inputs, from the checkpoint records
  r.checkpoints = {"parkour": {"kind": "teacher export (fallback: no depth latent)"},
                   "avoid": {"sha256": "0" * 64, "rays": "depth2ray (depth_far)"}}
  t1 = table1_markdown([r], ["parkour_only", "avoid_only"], label="a teacher and an avoid policy")
  assert "| Parkour Policy Only | **privileged**: parkour | 75.0 % [" in t1 and "System: a teacher and an avoid" in t1
  assert "| Avoid Policy Only | deployable | not available" in t1 and "- parkour: **privileged**, terrain" in t1
  assert "avoid-first rule" not in t1
  r.checkpoints["selector"] = {"input": "depth_latent", "driver": "avoid"}  # what build_method records for one
  assert "`selector`: the avoid-first rule" in table1_markdown([r], ["parkour_only"])
  del r.checkpoints["selector"]
  r.unavailable = {c: f"no selector predictor checkpoint at sel/{c.split('/')[1]}" for c in all_grid_cells()}
  t2 = table2_markdown(r, "paper_tracks")
  assert "| LSTM | 50 | not available (paper 95 %, 80.5) |" in t2
  assert "no selector predictor checkpoint at sel/<cell>" in t2 and t2.count("<cell>") == 2  # grouped: one reason
  assert "2D Ray is **privileged** (the simulator's ray fan)" in t2
  # selector_rays depth2ray: the ray cells switch on Depth2Ray's rays, and the column says so
  r.checkpoints["selector/lstm_n50_ray"] = {"input": "depth_image", "trained_input": "ray"}
  t2 = table2_markdown(r, "paper_tracks")
  assert "2D Ray is deployable here" in t2 and "2D Ray is **privileged**" not in t2


def first_frame_of_sub_filtered_png(path) -> np.ndarray:
  """Decodes the IDAT (first frame) of an RGB PNG whose rows all use filter 1 (Sub), independently of
  the writer: every byte is the sum mod 256 of itself and the byte one pixel to its left."""
  import struct
  import zlib

  data, pos, idat = Path(path).read_bytes(), 8, b""
  while pos < len(data):
    (n,) = struct.unpack(">I", data[pos:pos + 4])
    kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + n]
    if kind == b"IHDR":
      w, h = struct.unpack(">II", body[:8])
    elif kind == b"IDAT":
      idat += body
    pos += 12 + n
  raw = np.frombuffer(zlib.decompress(idat), dtype=np.uint8).reshape(h, 1 + 3 * w)
  assert (raw[:, 0] == 1).all()
  return (np.cumsum(raw[:, 1:].reshape(h, w, 3).astype(np.int64), axis=1) % 256).astype(np.uint8)


def test_apng_and_bar_chart(tmp_path):
  frames = [np.full((6, 5, 3), v, dtype=np.uint8) for v in (0, 100, 200)]
  frames[0][2, 3], frames[0][4, 0] = (1, 2, 250), (255, 7, 0)  # differences that wrap around mod 256
  p = write_apng(tmp_path / "v.png", frames, fps=10)
  assert apng_frame_count(p) == 3 and np.array_equal(first_frame_of_sub_filtered_png(p), frames[0])  # viewers show it
  with pytest.raises(ValueError):
    write_apng(tmp_path / "bad.png", [frames[0], np.zeros((2, 2, 3), np.uint8)], fps=10)
  nan = float("nan")
  q = bar_chart_ci([("success rate (%)", [("a", 50.0, 40.0, 60.0), ("b", nan, nan, nan)]),
                    ("time (s)", [("a", 9.0, 8.0, 10.0), ("b", 12.0, 11.0, 13.0)])], tmp_path / "bars.png",
                   backend="raster")
  img = read_png(q)
  assert img.shape == (2 * (28 + 2 * 18 + 8), 720, 3)
  assert (img == (70, 130, 200)).all(axis=-1).any()  # bars drawn


def test_evaluation_env_passes_avoid_actions_unclipped():
  # the avoid policy trains without a clip (a quarter of its action components exceed 1.2); the
  # evaluation env hosts it beside the parkour policy, whose runtime clips at 1.2 itself
  from parkoursafe.eval.config import load_suite
  from parkoursafe.eval.navigation import NavigationEvalEnv, suite_env_config

  cfg = load_eval_config(ROOT / "configs" / "eval" / "default.yaml")
  suite = load_suite(ROOT / cfg.suites[0])
  env_cfg = suite_env_config(cfg, suite, 2)
  env = NavigationEvalEnv(env_cfg, episode_schedule(0, 4, 2, 1), cfg.goal_radius, cfg.skip_passed_waypoints,
                          device="cpu")
  actions = torch.full((2, 12), 3.0)
  env.step(actions)
  assert torch.equal(env.actions, actions)


def test_method_inputs_name_the_privileged_parts():
  from parkoursafe.eval.report import method_inputs

  student = {"parkour": {"kind": "student"}, "avoid": {"rays": "depth2ray (depth_far)"},
             "selector": {"input": "depth_latent"}, "selector/mlp_n10_ray": {"input": "ray"}}
  assert method_inputs("selector", student)[0] is True and method_inputs("avoid_only", student)[0] is True
  ok, parts = method_inputs("selector/mlp_n10_ray", student)
  assert ok is False and [c for c, d, _ in parts if not d] == ["selector"]
  assert method_inputs("oracle", student)[0] is False and method_inputs("reach_avoid", student)[0] is True
  teacher = {**student, "parkour": {"kind": "teacher export (fallback: no depth latent)"}, "avoid": {}}
  ok, parts = method_inputs("selector", teacher)
  assert ok is False and [c for c, d, _ in parts if not d] == ["parkour", "avoid"]
  assert method_inputs("parkour_only", {})[0] is None  # nothing loaded: unknown, not guessed


def test_gif_video_loops_with_every_frame(tmp_path):
  pytest.importorskip("PIL")
  from PIL import Image

  from parkoursafe.eval.video import write_gif, write_video

  frames = [np.full((8, 12, 3), 40 * k, np.uint8) for k in range(4)]
  path = write_gif(tmp_path / "v.gif", frames, fps=10)
  im = Image.open(path)
  assert im.size == (12, 8) and im.n_frames == 4 and im.info.get("loop") == 0
  assert write_video(tmp_path / "w", frames, 10, "apng")[1] == "apng"


def test_matplotlib_plots_have_axes(tmp_path):
  pytest.importorskip("matplotlib")
  pytest.importorskip("PIL")
  from parkoursafe.eval.plots import plot_curves

  nan = float("nan")
  q = bar_chart_ci([("paper_tracks: success rate (%)", [("Ours", 99.0, 97.0, 100.0), ("b", nan, nan, nan)]),
                    ("paper_tracks: completion time (s)", [("Ours", 4.5, 4.4, 4.6), ("b", nan, nan, nan)])],
                   tmp_path / "bars.png", backend="matplotlib")
  from PIL import Image

  img = np.asarray(Image.open(q).convert("RGB"))
  assert img.shape[1] > 600 and (img < 80).all(axis=-1).any() and (img == (70, 130, 200)).all(axis=-1).any()
  # an interval that does not hold its mean (a percentile bootstrap can give one) still draws
  r = bar_chart_ci([("mixed: completion time (s)", [("Ours", 4.5, 4.6, 4.7)])], tmp_path / "off.png",
                   backend="matplotlib")
  assert r.is_file()
  c = plot_curves({"Train/mean_reward": (np.arange(5), np.arange(5.0))}, tmp_path / "curve.png", backend="matplotlib")
  assert c.is_file() and (tmp_path / "curve.csv").read_text().startswith("tag,iteration,value")


def test_the_table1_plot_reads_its_committed_gzipped_records(tmp_path):
  """results/README.md's plot command: bar_chart_from_records on the committed evaluation.json.gz records, which
  read_record decompresses to the same record as the plain file it was made from."""
  import gzip
  import json

  from parkoursafe.eval.report import bar_chart_from_records, read_record

  root = Path(__file__).resolve().parents[1] / "results"
  rec = root / "table1" / "mixed" / "evaluation.json.gz"
  plain = tmp_path / "evaluation.json"
  plain.write_bytes(gzip.decompress(rec.read_bytes()))
  assert read_record(rec) == read_record(plain) == json.loads(plain.read_text())
  assert read_record(rec)["suites"]["mixed"]["methods"]["selector"]["summary"]["episodes"] == 1024
  archive = root / "archive" / "cpu_teacher_clip48_1024_distinct"
  sources = [(root / "table1" / s / "evaluation.json.gz", ["selector", "avoid_only"]) for s in ("paper_tracks", "mixed")]
  sources += [(archive / s / "evaluation.json.gz", ["parkour_only", "oracle", "reach_avoid"]) for s in ("paper_tracks", "mixed")]
  out = bar_chart_from_records(sources, tmp_path / "table1.png")
  assert out.is_file() and out.stat().st_size > 0
