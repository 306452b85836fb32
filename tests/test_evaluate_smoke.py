"""scripts/evaluate.py end to end on CPU with real components: an untrained parkour teacher export
(built here), the shipped avoid export, an untrained MLP selector predictor on 2-D rays (saved with
the selector's own writer), the oracle and reach-avoid switches; 2 worlds, 1 short episode each,
both suites. Every output file is written, every method meets the same tracks, and a method without
a checkpoint is reported as not available."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
import torch
import yaml
from tensordict import TensorDict

from parkoursafe.config import ConfigError

import testlib

ROOT = Path(__file__).resolve().parents[1]
AVOID = ROOT / "assets" / "policies" / "avoid" / "policy.pt"


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def teacher_export(path: Path) -> Path:
  from parkoursafe.rl.algorithms.roa import ROAActor

  torch.manual_seed(0)
  obs = TensorDict({"proprio": torch.zeros(1, 53), "scan": torch.zeros(1, 132), "priv": torch.zeros(1, 29),
                    "history": torch.zeros(1, 530)}, batch_size=[1])
  actor = ROAActor(obs, {"actor": ["proprio", "scan", "priv", "history"]}, "actor", 12, hidden_dims=(32, 32),
                   scan_encoder_dims=(16, 8), distribution_cfg={"class_name": "GaussianDistribution", "init_std": 1.0})
  torch.jit.script(actor.as_jit()).save(str(path))
  # an export sits beside its run's config, which gives its runtime the clip it trained under
  (path.parent / "config.yaml").write_text("env: {parkour: {clip_actions: 4.8}}\n")
  return path


def ray_selector(folder: Path) -> Path:
  from parkoursafe.selector.config import Cell
  from parkoursafe.selector.predictors import PredictorConfig, make_predictor
  from parkoursafe.selector.train import save_predictor

  torch.manual_seed(0)
  cell, pcfg = Cell("mlp", 10, "ray"), PredictorConfig()
  folder.mkdir(parents=True)
  save_predictor(folder / "predictor.pt", make_predictor("mlp", 10, 11, pcfg), cell, pcfg, theta=0.0, metrics={})
  return folder


def load_script():
  return testlib.load_script("evaluate", "evaluate_script")


def test_cpu_smoke_evaluation_writes_every_output(tmp_path):
  cfg = testlib.eval_config_dict()
  cfg["checkpoints"].update(parkour=str(teacher_export(tmp_path / "teacher.pt")), avoid=str(AVOID),
                            selector=str(tmp_path / "missing_selector"),
                            selector_grid=str(tmp_path / "sel" / "{model}_n{n}_{input}"))
  ray_selector(tmp_path / "sel" / "mlp_n10_ray")
  cfg["env"]["task"].update(episode_length_s=0.6, stall_terminate_s=0.3)  # ~30 steps per episode
  cfg["videos"].update(worlds=2, frame_every=5, methods=["parkour_only", "avoid_only", "selector/mlp_n10_ray"])
  path = tmp_path / "eval.yaml"
  path.write_text(yaml.safe_dump(cfg))
  out = tmp_path / "out"
  res = load_script().main(["--config", str(path), "--device", "cpu", "--episodes", "2", "--out", str(out),
                            "--methods", "table1,baselines,selector/mlp_n10_ray,selector/lstm_n50_ray"])
  assert res["device"] == "cpu" and res["episodes"] == 2
  for name in ("table1.md", "table2.md", "episodes.csv", "evaluation.json", "success_time.png"):
    assert (out / name).stat().st_size > 0, name

  # every method that has its checkpoints ran on both suites, on the same tracks
  rows = list(csv.DictReader(open(out / "episodes.csv")))
  ran = {"parkour_only", "avoid_only", "oracle", "reach_avoid"}
  for suite in ("paper_tracks", "mixed"):
    tracks = {}
    for m in ran | ({"selector/mlp_n10_ray"} if suite == "paper_tracks" else set()):
      mine = sorted((int(r["episode"]), int(r["terrain"])) for r in rows if r["suite"] == suite and r["method"] == m)
      assert len(mine) == 2, (suite, m)
      tracks[m] = mine
    assert len({tuple(v) for v in tracks.values()}) == 1, f"methods met different tracks on {suite}: {tracks}"
  assert {r["outcome"] for r in rows} <= {"success", "fall", "stall", "timeout"}
  avoid = [r for r in rows if r["method"] == "avoid_only"]
  assert all(float(r["avoid_share"]) == 1.0 and int(r["switches"]) == 0 for r in avoid)
  # avoid acts from the start, ~3.0-5.2 m (minus half a box) before the box; parkour-only never hands over
  assert all(2.5 < float(r["first_avoid_gap_m"]) < 5.2 for r in avoid if r["suite"] == "paper_tracks")
  assert all(r["first_avoid_gap_m"] == "" for r in rows if r["method"] == "parkour_only")
  # ... and the other way round: parkour-only starts at rest, as far from the box; avoid-only never hands over
  parkour = [r for r in rows if r["method"] == "parkour_only"]
  assert all(float(r["first_parkour_speed_mps"]) < 0.05 for r in parkour)
  assert all(2.5 < float(r["first_parkour_gap_m"]) < 5.2 for r in parkour if r["suite"] == "paper_tracks")
  assert all(r["first_parkour_gap_m"] == r["first_parkour_speed_mps"] == "" for r in avoid)

  rec = json.loads((out / "evaluation.json").read_text())
  s = rec["suites"]["paper_tracks"]
  assert s["num_envs"] == 2 and s["episodes_per_world"] == 1 and s["seed"] == 1001 and s["distinct_tracks"] == 2
  assert "every episode on a track of its own" in (out / "table1.md").read_text()
  assert s["methods"]["avoid_only"]["summary"]["episodes"] == 2
  assert s["checkpoints"]["avoid"]["sha256"] == rec["suites"]["mixed"]["checkpoints"]["avoid"]["sha256"]
  assert len(s["checkpoints"]["parkour"]["sha256"]) == 64 and "selector/mlp_n10_ray" in s["checkpoints"]
  assert "no selector predictor checkpoint" in s["not_available"]["selector"]
  assert "selector/lstm_n50_ray" in s["not_available"] and "mlp_n10_ray" not in json.dumps(s["not_available"])
  assert rec["device"]["device"] == "cpu" and rec["device"]["card"] is None and rec["config"]["env"]["task"]
  assert rec["suites_pending"] == [] and "Partial" not in (out / "table1.md").read_text()
  assert set(rec["suites"]["mixed"]["methods"]["oracle"]["by_level"]) <= {str(i) for i in range(6)}

  t1, t2 = (out / "table1.md").read_text(), (out / "table2.md").read_text()
  assert "| Ours (selector) | — | not available: no selector predictor checkpoint" in t1 and "| 78 % | 87.8 |" in t1
  assert "| Parkour Policy Only | " in t1 and "## Suite `mixed`" in t1
  assert "| MLP | 10 | not available (paper 80 %, 85.7) | " in t2 and "(paper 75 %, 89.0)" in t2

  from parkoursafe.eval.video import apng_frame_count

  videos = rec["videos"]
  assert videos and all((out / v["path"]).is_file() and apng_frame_count(out / v["path"]) == v["frames"] >= 2
                        for v in videos)
  assert {v["method"] for v in videos} >= {"parkour_only", "avoid_only"} and rec["video_renderer"]


def test_a_run_cut_short_keeps_the_suites_it_finished(tmp_path, monkeypatch):
  """Outputs are written after each suite: when the second suite never finishes (a run's time
  limit), the first suite's tables and JSON are on disk and say which suite is missing."""
  import parkoursafe.eval.navigation as navigation

  real, calls = navigation.evaluate_suite, []

  def first_suite_only(cfg, suite, *args, **kwargs):
    calls.append(suite.name)
    if len(calls) > 1:
      raise KeyboardInterrupt("time limit")
    return real(cfg, suite, *args, **kwargs)

  monkeypatch.setattr(navigation, "evaluate_suite", first_suite_only)
  cfg = testlib.eval_config_dict()
  cfg["checkpoints"].update(avoid=str(AVOID))
  cfg["env"]["task"].update(episode_length_s=0.6, stall_terminate_s=0.3)
  path = tmp_path / "eval.yaml"
  path.write_text(yaml.safe_dump(cfg))
  out = tmp_path / "out"
  with pytest.raises(KeyboardInterrupt):
    load_script().main(["--config", str(path), "--device", "cpu", "--episodes", "2", "--out", str(out),
                        "--methods", "avoid_only"])
  assert calls == ["paper_tracks", "mixed"]
  rec = json.loads((out / "evaluation.json").read_text())
  assert rec["suites_pending"] == ["mixed"] and list(rec["suites"]) == ["paper_tracks"]
  assert rec["suites"]["paper_tracks"]["methods"]["avoid_only"]["summary"]["episodes"] == 2
  t1 = (out / "table1.md").read_text()
  assert t1.startswith("**Partial: suite(s) `mixed` not evaluated yet.**") and "## Suite `paper_tracks`" in t1
  assert len(list(csv.DictReader(open(out / "episodes.csv")))) == 2


def test_avoid_on_depth2ray_rays(tmp_path):
  """--avoid-rays depth2ray: the avoid policy (and reach-avoid's distance check) run on the shipped
  Depth2Ray's rays from the camera's 6 m view; the tables and the record say so."""
  cfg = testlib.eval_config_dict()
  cfg["checkpoints"].update(parkour=str(teacher_export(tmp_path / "teacher.pt")), avoid=str(AVOID))
  cfg["env"]["task"].update(episode_length_s=0.6, stall_terminate_s=0.3)
  path = tmp_path / "eval.yaml"
  path.write_text(yaml.safe_dump(cfg))
  out = tmp_path / "out"
  load_script().main(["--config", str(path), "--device", "cpu", "--episodes", "2", "--out", str(out), "--no-videos",
                      "--suite", "paper_tracks", "--methods", "avoid_only,reach_avoid", "--avoid-rays", "depth2ray",
                      "--handover-max-speed", "1.5", "--handover-blend-steps", "3"])
  rec = json.loads((out / "evaluation.json").read_text())
  s = rec["suites"]["paper_tracks"]
  assert s["methods"]["avoid_only"]["summary"]["episodes"] == 2 and s["methods"]["reach_avoid"]["summary"]["episodes"] == 2
  assert s["checkpoints"]["avoid"]["rays"] == "depth2ray (depth_far)" and len(s["checkpoints"]["depth2ray"]["sha256"]) == 64
  assert rec["config"]["avoid_rays"] == "depth2ray"
  t1 = (out / "table1.md").read_text()
  assert "Depth2Ray's rays predicted from the depth camera (the paper's deployment) (`avoid_rays: depth2ray`)" in t1
  assert rec["config"]["handover_max_speed"] == 1.5 and "at or below 1.5 m/s of base speed" in t1
  assert rec["config"]["handover_blend_steps"] == 3 and "over 3 steps (`handover_blend_steps`)" in t1
  with pytest.raises(ConfigError, match="handover_blend_steps"):
    load_script().main(["--config", str(path), "--device", "cpu", "--episodes", "1", "--out", str(out),
                        "--handover-blend-steps", "-1"])
  with pytest.raises(ConfigError, match="handover_max_speed"):
    load_script().main(["--config", str(path), "--device", "cpu", "--episodes", "1", "--out", str(out),
                        "--handover-max-speed", "-1"])


def test_a_ray_selector_on_depth2ray_rays(tmp_path):
  """--selector-rays depth2ray: a predictor trained on the privileged ray fan switches on Depth2Ray's rays
  from the depth camera instead, and the record and the tables call its input the deployable depth_image,
  trained on the ray fan; without the flag it reads the fan."""
  ray_selector = ROOT / "assets" / "policies" / "selector_teacher_clip48" / "lstm_n50_ray_h200_closed_loop"
  cfg = testlib.eval_config_dict()
  cfg["checkpoints"].update(parkour=str(teacher_export(tmp_path / "teacher.pt")), avoid=str(AVOID),
                            selector=str(ray_selector))
  cfg["env"]["task"].update(episode_length_s=0.6, stall_terminate_s=0.3)
  path = tmp_path / "eval.yaml"
  path.write_text(yaml.safe_dump(cfg))
  records = {}
  for rays in ("privileged", "depth2ray"):
    out = tmp_path / rays
    load_script().main(["--config", str(path), "--device", "cpu", "--episodes", "2", "--out", str(out), "--no-videos",
                        "--suite", "paper_tracks", "--methods", "selector", "--selector-rays", rays])
    rec = json.loads((out / "evaluation.json").read_text())
    assert rec["config"]["selector_rays"] == rays
    records[rays] = (rec["suites"]["paper_tracks"]["checkpoints"]["selector"], (out / "table1.md").read_text())
  fan, d2r = records["privileged"][0], records["depth2ray"][0]
  assert fan["input"] == "ray" and "trained_input" not in fan
  assert d2r["input"] == "depth_image" and d2r["trained_input"] == "ray" and d2r["sha256"] == fan["sha256"]
  assert "- selector (ray): **privileged**, the privileged 2-D ray fan" in records["privileged"][1]
  assert ("- selector (depth_image): deployable, depth frames through Depth2Ray (trained on its ray input: "
          "the privileged 2-D ray fan)") in records["depth2ray"][1]


def test_an_episode_count_off_whole_worlds_keeps_the_first_in_schedule_order(tmp_path):
  """5 episodes on at most 2 worlds: each world runs 3, and the first 5 in schedule order (episode
  e = slot * 2 + world) are kept, whichever world finishes first; the tables and the record say 5."""
  cfg = testlib.eval_config_dict()
  cfg["checkpoints"].update(parkour=str(teacher_export(tmp_path / "teacher.pt")), avoid=str(AVOID))
  cfg["env"]["task"].update(episode_length_s=0.4, stall_terminate_s=0.2)
  cfg["max_num_envs"] = 2
  path = tmp_path / "eval.yaml"
  path.write_text(yaml.safe_dump(cfg))
  out = tmp_path / "out"
  # a bank of 2 tracks: the 5 episodes meet both, and the table says its CIs count repeats
  suite = yaml.safe_load((ROOT / "configs" / "eval" / "suites" / "paper_tracks.yaml").read_text())
  suite["terrain"]["num_variants"] = 2
  (tmp_path / "paper_tracks.yaml").write_text(yaml.safe_dump(suite))
  load_script().main(["--config", str(path), "--device", "cpu", "--episodes", "5", "--out", str(out), "--no-videos",
                      "--suite", str(tmp_path / "paper_tracks.yaml"), "--methods", "parkour_only"])
  rec = json.loads((out / "evaluation.json").read_text())["suites"]["paper_tracks"]
  assert rec["episodes"] == 5 and rec["num_envs"] == 2 and rec["episodes_per_world"] == 3
  assert rec["distinct_tracks"] == 2
  assert "only 2 distinct tracks (the bank holds 2)" in (out / "table1.md").read_text()
  assert rec["checkpoints"]["parkour"]["action_clip"] == 4.8  # the clip of the export's config.yaml
  assert rec["methods"]["parkour_only"]["summary"]["episodes"] == 5
  assert "5 episodes (the first 5 in schedule order of 2 worlds x 3 episodes each)" in (out / "table1.md").read_text()
  import csv

  rows = list(csv.DictReader((out / "episodes.csv").read_text().splitlines()))
  assert [(int(r["episode"]), int(r["slot"]), int(r["world"])) for r in rows] == [(0, 0, 0), (1, 0, 1), (2, 1, 0),
                                                                                (3, 1, 1), (4, 2, 0)]


def test_avoid_policy_on_depth_replaces_only_the_rays(tmp_path):
  from parkoursafe.rl.models.depth2ray import Depth2Ray, Depth2RayConfig
  from parkoursafe.rl.models.policies import AvoidPolicy, AvoidPolicyOnDepth

  class Tail(torch.nn.Module):  # actions = the observation's last 11 columns (the rays) and its first
    def forward(self, x):
      return torch.cat([x[:, -11:], x[:, :1]], dim=1)

  torch.jit.script(Tail()).save(str(tmp_path / "tail.pt"))
  d2r = Depth2Ray(Depth2RayConfig(depth_height=8, depth_width=8, widths=(2, 2, 2, 2))).eval()
  with torch.no_grad():
    for p in d2r.parameters():
      p.zero_()
    d2r.head.bias.copy_(torch.linspace(-1.0, 1.0, 11))  # the same encoded rays for any frame
  policy = AvoidPolicyOnDepth(AvoidPolicy(tmp_path / "tail.pt"), d2r, "depth_far", clip=0.5)
  avoid = torch.randn(3, 57)
  obs = TensorDict({"avoid": avoid.clone(), "depth_far": torch.rand(3, 8, 8) - 0.5}, batch_size=[3])
  act = policy.act(obs)
  assert torch.equal(act[:, :11], torch.linspace(-1.0, 1.0, 11).clamp(-0.5, 0.5).expand(3, 11))  # clipped as the env does
  assert torch.equal(act[:, 11], avoid[:, 0]) and torch.equal(obs["avoid"], avoid)  # the rest as given, input untouched
  with pytest.raises(KeyError, match="depth_far"):
    policy.act(TensorDict({"avoid": avoid}, batch_size=[3]))


def test_selector_theta_override_is_used_and_recorded(tmp_path):
  """--selector-theta: "ours" acts on the given theta (a huge one: avoid at every step) and the record
  keeps the trained one beside it; the teacher's ray selector runs with the teacher export."""
  cfg = testlib.eval_config_dict()
  cfg["checkpoints"].update(parkour="assets/policies/parkour_teacher_clip48_cpu/policy.pt",
                            selector="assets/policies/selector_teacher_clip48_h200/lstm_n50_ray", avoid=str(AVOID))
  cfg["env"]["task"].update(episode_length_s=0.6, stall_terminate_s=0.3)
  path = tmp_path / "eval.yaml"
  path.write_text(yaml.safe_dump(cfg))
  out = tmp_path / "out"
  load_script().main(["--config", str(path), "--device", "cpu", "--episodes", "2", "--out", str(out), "--no-videos",
                      "--suite", "paper_tracks", "--methods", "selector", "--selector-theta", "1e6",
                      "--max-num-envs", "1"])
  rec = json.loads((out / "evaluation.json").read_text())
  s = rec["suites"]["paper_tracks"]
  assert s["checkpoints"]["selector"]["theta"] == 1e6 and abs(s["checkpoints"]["selector"]["theta_trained"]) < 1
  # recorded as the config names it, not as this machine's absolute folder
  assert s["checkpoints"]["selector"]["path"] == "assets/policies/selector_teacher_clip48_h200/lstm_n50_ray/predictor.pt"
  assert s["methods"]["selector"]["summary"]["episodes"] == 2
  rows = [r for r in csv.DictReader(open(out / "episodes.csv"))]
  assert rows and all(float(r["parkour_share"]) == 0.0 for r in rows), "theta 1e6 must hand every step to avoid"
  # --max-num-envs 1: one world runs both episodes, one after the other, on the schedule's tracks
  assert rec["config"]["max_num_envs"] == 1 and [(r["world"], r["slot"]) for r in rows] == [("0", "0"), ("0", "1")]
  assert rec["config"]["selector_theta"] == 1e6 and "acts on theta = 1e+06" in (out / "table1.md").read_text()


def test_a_theta_only_grid_cell_runs_on_its_source_weights_and_records_both(tmp_path):
  """A Table II cell that is a result.json alone (scripts/choose_selector_theta.py writes these) acts on its own
  theta, with the weights of the shipped cell it names; the record keeps the folder as the config names it, the
  weights' file and the sha256 of each."""
  import os

  from parkoursafe.rl.checkpoint import file_sha256

  source = ROOT / "assets" / "policies" / "selector_teacher_clip48_h200" / "lstm_n50_ray"
  grid = tmp_path / "grid"
  cell = grid / "lstm_n50_ray"
  cell.mkdir(parents=True)
  result = {**json.loads((source / "result.json").read_text()), "theta": 0.0123}
  result["theta_source"] = {"cell": os.path.relpath(source, cell), "theta": result["theta"],
                            "predictor_sha256": file_sha256(source / "predictor.pt")}
  (cell / "result.json").write_text(json.dumps(result))
  cfg = testlib.eval_config_dict()
  cfg["checkpoints"].update(parkour="assets/policies/parkour_teacher_clip48_cpu/policy.pt", avoid=str(AVOID),
                            selector_grid=str(grid / "{model}_n{n}_{input}"))
  cfg["env"]["task"].update(episode_length_s=0.4, stall_terminate_s=0.3)
  path = tmp_path / "eval.yaml"
  path.write_text(yaml.safe_dump(cfg))
  out = tmp_path / "out"
  load_script().main(["--config", str(path), "--device", "cpu", "--episodes", "1", "--out", str(out), "--no-videos",
                      "--suite", "paper_tracks", "--methods", "selector/lstm_n50_ray"])
  s = json.loads((out / "evaluation.json").read_text())["suites"]["paper_tracks"]
  rec = s["checkpoints"]["selector/lstm_n50_ray"]
  assert rec["path"] == str(cell)
  assert Path(rec["weights"]).resolve() == (source / "predictor.pt").resolve()
  assert rec["sha256"] == file_sha256(rec["weights"]) and rec["theta_file_sha256"] == file_sha256(cell / "result.json")
  assert rec["theta"] == 0.0123
  assert s["methods"]["selector/lstm_n50_ray"]["summary"]["episodes"] == 1
