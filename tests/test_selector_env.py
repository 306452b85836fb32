"""The selector on a real ParkourEnv (Warp CPU, 4 worlds, depth camera + ray fan) with real policies: the
depth student (random weights, saved in its checkpoint format), the avoid TorchScript export from assets/,
a real Depth2Ray and predictors. Checks that a switch hands control over within one policy step while both
policies keep stepping, that the history takes only distinct frames, the oracle's feasibility, and
collect -> train one cell -> theta end to end through scripts/train_selector.py (every output file)."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from parkoursafe.config import to_dict
from parkoursafe.envs.curriculum import CurriculumConfig
from parkoursafe.envs.nav import NavTaskConfig
from parkoursafe.envs.parkour import ParkourEnv, ParkourEnvConfig, ParkourObsConfig
from parkoursafe.rl.models.depth2ray import Depth2Ray, Depth2RayConfig, save_depth2ray
from parkoursafe.rl.models.policies import AvoidPolicy
from parkoursafe.rl.models.student import (STUDENT_CHECKPOINT_FORMAT, STUDENT_CHECKPOINT_VERSION, ParkourPolicy, StudentActor,
                                    StudentConfig)
from parkoursafe.selector.collector import SelectorCollector, load_dataset
from parkoursafe.selector.features import FeatureExtractor, RefreshClock
from parkoursafe.selector.predictors import make_predictor
from parkoursafe.selector.runtime import OracleSelector, PolicySelector
from parkoursafe.selector.train import load_predictor
from parkoursafe.terrain.config import ObstacleTrackConfig, TerrainBankConfig, TerrainConfig

import testlib

ROOT = Path(__file__).resolve().parents[1]
AVOID = ROOT / "assets" / "policies" / "avoid" / "policy.pt"
N = 4
STUDENT = dict(conv_channels=(4, 8, 8), latent_dim=8, gru_hidden=16, mlp_dims=(32,))


pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module")
def env():
  terrain = TerrainBankConfig(kinds=("obstacle_track",), num_levels=2, num_variants=2, seed=1,
                              terrain=TerrainConfig(max_boxes=2, obstacle_track=ObstacleTrackConfig(
                                height=(0.2, 1.0), height_mode="difficulty")))
  task = NavTaskConfig(episode_length_s=20.0, timer_randomization_s=0.0, max_roll=1.5, max_pitch=1.5,
                       terminate_on_trunk_contact=False)
  from parkoursafe.selector.config import _mixed_obstacle_env

  recipe = _mixed_obstacle_env()  # the selectors' collection recipe (commands, resets, reward) of before issue 28
  cfg = ParkourEnvConfig(num_envs=N, terrain=terrain, task=task, curriculum=CurriculumConfig(enabled=False),
                         obs=ParkourObsConfig(use_depth=True, use_rays=True), parkour=recipe.parkour, reward=recipe.reward)
  return ParkourEnv(cfg, device="cpu")


@pytest.fixture(scope="module")
def policy_files(tmp_path_factory):
  folder = tmp_path_factory.mktemp("policies")
  torch.manual_seed(0)
  scfg = StudentConfig(**STUDENT)
  student = folder / "student.pt"
  torch.save({"format": STUDENT_CHECKPOINT_FORMAT, "format_version": STUDENT_CHECKPOINT_VERSION,
              "student_cfg": to_dict(scfg), "student_state_dict": StudentActor(scfg).state_dict()}, student)
  d2r = folder / "depth2ray.pt"
  save_depth2ray(Depth2Ray(Depth2RayConfig(widths=(4, 4, 8, 8))).eval(), d2r)
  return {"student": student, "depth2ray": d2r}


def make_selector(env, policy_files, theta=0.0, n=3):
  parkour = ParkourPolicy.student(policy_files["student"])
  avoid = AvoidPolicy(AVOID)
  torch.manual_seed(1)
  predictor = make_predictor("lstm", n, 11)
  return PolicySelector(parkour, avoid, predictor, theta, FeatureExtractor("ray"), RefreshClock(env))


def test_switch_hands_control_over_within_one_step(env, policy_files):
  sel = make_selector(env, policy_files, theta=-math.inf)
  parkour, avoid = sel.parkour, sel.avoid
  obs = env.reset()
  sel.reset(torch.ones(N, dtype=torch.bool))
  with torch.no_grad():
    h0, ly0 = parkour.actor.initial_state(N)
    expected_parkour = parkour.actor(obs["depth"], obs["depth_fresh"].float(), obs["proprio"], obs["history"], obs["goal_direction"], ly0,
                                     h0)[0]
  a = sel.act(obs)
  assert torch.equal(a, expected_parkour) and sel.active.tolist() == [0] * N
  obs, *_ = env.step(a)
  # theta jumps above every prediction: the very next action is the avoid policy's, in every world, while the
  # parkour student still steps (its GRU state advances from the one it had)
  sel.theta = math.inf
  h1, ly1 = parkour._hidden.clone(), parkour._latent_yaw.clone()
  assert obs["depth_fresh"].all()  # the first step refreshes every frame: the encoder steps
  with torch.no_grad():
    expected_hidden = parkour.actor(obs["depth"], torch.ones(N), obs["proprio"], obs["history"], obs["goal_direction"], ly1,
                                    h1)[2]
  a = sel.act(obs)
  assert torch.equal(a, avoid.act(obs)) and sel.active.tolist() == [1] * N
  assert torch.allclose(parkour._hidden, expected_hidden) and not torch.equal(parkour._hidden, h1)
  obs, *_ = env.step(a)
  # a theta between the worlds' predictions splits them per world, by Eq. 18
  sel.theta = math.inf
  sel.act(obs)
  r = sel.r_hat.clone()
  assert r.shape == (N,)
  sel.theta = float(r.median())
  obs_before = obs
  h2, ly2 = parkour._hidden.clone(), parkour._latent_yaw.clone()
  a = sel.act(obs_before)  # same observation, same window content: r_hat unchanged
  with torch.no_grad():
    p = parkour.actor(obs_before["depth"], obs_before["depth_fresh"].float(), obs_before["proprio"],
                      obs_before["history"], obs_before["goal_direction"], ly2, h2)[0]
  use = r > sel.theta
  assert torch.allclose(sel.r_hat, r)
  assert sel.active.tolist() == [0 if u else 1 for u in use.tolist()]
  assert torch.equal(a, torch.where(use[:, None], p, avoid.act(obs_before)))


def test_history_holds_distinct_frames_only(env, policy_files):
  sel = make_selector(env, policy_files, theta=0.0, n=3)
  obs = env.reset()
  sel.reset(torch.ones(N, dtype=torch.bool))
  every = env.depth_camera.cfg.update_every
  new_frame, rays, any_reset = [], [], []
  for step in range(2 * every + 2):
    # this observation has a new depth frame if it is the reset one or the camera refreshed in the step that
    # produced it (DepthCamera.update refreshes when its counter, before the increment, is a multiple of k)
    new_frame.append(step == 0 or (env.depth_camera.steps - 1) % every == 0)
    rays.append(obs["rays"].clone())
    obs, _, d, _ = env.step(sel.act(obs))
    sel.reset(d)
    any_reset.append(bool(d.any()))
  sel.act(obs)  # the last observation enters too (if it carries a new frame)
  new_frame.append((env.depth_camera.steps - 1) % every == 0)
  rays.append(obs["rays"].clone())
  assert not any(any_reset), "no world may reset here (20 s episodes)"
  newest = [s for s, new in enumerate(new_frame) if new][-3:]
  assert len(newest) == 3 and newest[-1] - newest[-2] == every
  assert not torch.equal(rays[newest[-1] - 1], rays[newest[-1]]), "the rays must move for this test to mean anything"
  w = sel.window.ordered()
  for k, s in enumerate(newest):  # the window: the last 3 distinct frames, oldest first, nothing in between
    assert torch.equal(w[:, k], rays[s]), f"window slot {k} is not the frame of observation {s}"


class _RecordingEnv:
  """The env as the collector sees it, keeping each step's reward and dones as env.step returned them."""

  def __init__(self, env):
    self._env, self.rewards, self.dones = env, [], []

  def __getattr__(self, name):
    return getattr(self._env, name)

  def step(self, actions):
    out = self._env.step(actions)
    self.rewards.append(out[1].clone())
    self.dones.append(out[2].clone())
    return out


def test_collector_streams_are_the_env_steps_across_chunks(env, policy_files):
  """Every chunk's rows reach the host as they were: on a CPU device .cpu() aliases the device buffer,
  and a chunk once came back overwritten by the next one (all chunks showed the last)."""
  parkour = ParkourPolicy.student(policy_files["student"])
  recording = _RecordingEnv(env)
  steps = 17
  rollout = SelectorCollector(recording, parkour, {"ray": FeatureExtractor("ray")}, RefreshClock(env), chunk_steps=5).run(steps)
  assert rollout.reward.shape == (N, steps)
  expected = torch.stack(recording.rewards, dim=1).numpy()
  assert len(np.unique(expected[0])) > 3, "the rewards must change over the steps for this test to mean anything"
  np.testing.assert_array_equal(rollout.reward, expected)
  np.testing.assert_array_equal(rollout.done, torch.stack(recording.dones, dim=1).numpy())


def test_avoid_driving_steps_the_avoid_policy_and_keeps_the_student_latent(env, policy_files):
  """collect.driver avoid: the executed action is the avoid policy's; the student acts on the same
  observation, so the depth latent the collector records is the one the runtime would read."""
  from parkoursafe.selector.collector import AvoidDriving

  obs = env.reset()
  everyone = torch.ones(N, dtype=torch.bool)
  driving = AvoidDriving(ParkourPolicy.student(policy_files["student"]), AvoidPolicy(AVOID))
  alone_student, alone_avoid = ParkourPolicy.student(policy_files["student"]), AvoidPolicy(AVOID)
  for p in (driving, alone_student, alone_avoid):
    p.reset(everyone)
  for _ in range(3):
    action = driving.act(obs)
    alone_student.act(obs)
    torch.testing.assert_close(action, alone_avoid.act(obs))
    torch.testing.assert_close(driving.depth_latent, alone_student.depth_latent)  # (recurrent: it steps)
  assert driving.depth_latent.abs().sum() > 0


def reset_on_every_terrain(env, monkeypatch):
  """env.reset() with world w on terrain w mod B (the bank's 2 levels x 2 variants: both box heights), not a
  random draw that depends on how many resets the module's earlier tests made."""
  monkeypatch.setattr(env, "_sample_terrains", lambda mask: torch.arange(env.num_envs, device=env.device) % len(env.bank))
  env.reset()
  monkeypatch.undo()


def test_oracle_knows_the_next_obstacle(env, policy_files, monkeypatch):
  reset_on_every_terrain(env, monkeypatch)
  parkour = ParkourPolicy.student(policy_files["student"])
  oracle = OracleSelector(env, parkour, AvoidPolicy(AVOID), climbable_height=0.45)
  terrain = env.sim.world_terrain.numpy()
  bank = env.bank
  height = (bank.pos[terrain, :, 2] + bank.half[terrain, :, 2])[:, 0]  # one upright box per track
  assert set(np.round(height, 3)) <= {0.2, 1.0}
  assert oracle.next_obstacle_feasible().tolist() == (height <= 0.45).tolist()
  # an oracle that sees d m ahead (eval method "oracle/<d>m") ignores a tall box whose near edge is farther
  gap = bank.pos[terrain, 0, 0] - bank.half[terrain, 0, 0] - env.base_pos[:, 0].numpy()
  tall = height > 0.45
  assert tall.any(), "a tall box must occur for this check to mean anything"
  for d in (gap[tall].min() - 0.05, gap[tall].min() + 0.05):  # the nearest tall box just out of / in sight
    short = OracleSelector(env, parkour, AvoidPolicy(AVOID), climbable_height=0.45, lookahead=float(d))
    assert short.next_obstacle_feasible().tolist() == (~tall | (gap >= d)).tolist(), d
  # behind the box there is no obstacle ahead: parkour everywhere
  saved = env.base_pos[:, 0].clone()
  env.base_pos[:, 0] = 7.9
  try:
    assert oracle.next_obstacle_feasible().tolist() == [True] * N
  finally:
    env.base_pos[:, 0] = saved


def test_avoid_first_selector_latches_on_parkour_until_reset(env, policy_files):
  """prefer="avoid": avoid while r_hat > theta; a world handed to parkour stays there, whatever r_hat does
  next, until its episode ends."""
  sel = make_selector(env, policy_files, theta=-math.inf)
  sel.prefer = "avoid"
  obs = env.reset()
  everyone = torch.ones(N, dtype=torch.bool)
  sel.reset(everyone)
  sel.act(obs)
  assert sel.active.tolist() == [1] * N  # r_hat > -inf everywhere: avoid
  sel.theta = math.inf  # every r_hat at or below theta: every world handed to parkour
  sel.act(obs)
  assert sel.active.tolist() == [0] * N
  sel.theta = -math.inf
  sel.act(obs)
  assert sel.active.tolist() == [0] * N, "a world handed to parkour stays there"
  sel.reset(torch.tensor([True] + [False] * (N - 1)))
  sel.act(obs)
  assert sel.active.tolist() == [1] + [0] * (N - 1), "a reset world starts on avoid again, the others stay"
  with pytest.raises(ValueError, match="prefer"):
    PolicySelector(sel.parkour, sel.avoid, sel.predictor, 0.0, sel.features, sel.clock, prefer="fast")
  with pytest.raises(ValueError, match="hysteresis"):
    PolicySelector(sel.parkour, sel.avoid, sel.predictor, 0.0, sel.features, sel.clock, hysteresis=0.1, prefer="avoid")


def test_avoid_first_oracle_takes_parkour_only_for_a_low_box(env, policy_files, monkeypatch):
  """prefer="avoid": parkour exactly where the next box is low (under the ray fan), from `lookahead` m before
  its near edge until `hand_back_after` m past its far edge; the tall box and the open track stay on avoid."""
  reset_on_every_terrain(env, monkeypatch)
  parkour = ParkourPolicy.student(policy_files["student"])
  terrain = env.sim.world_terrain.numpy()
  bank = env.bank
  height = (bank.pos[terrain, :, 2] + bank.half[terrain, :, 2])[:, 0]
  low = height <= 0.25
  assert low.any() and (~low).any(), "both a low and a tall box must occur for this test to mean anything"
  near = bank.pos[terrain, 0, 0] - bank.half[terrain, 0, 0]
  far = bank.pos[terrain, 0, 0] + bank.half[terrain, 0, 0]

  def decide(oracle, x):
    saved = env.base_pos[:, 0].clone()
    env.base_pos[:, 0] = torch.as_tensor(x, dtype=env.base_pos.dtype)
    try:
      return oracle.decide(None).tolist()
    finally:
      env.base_pos[:, 0] = saved

  whole = OracleSelector(env, parkour, AvoidPolicy(AVOID), prefer="avoid", low_height=0.25, lookahead=math.inf)
  assert decide(whole, np.zeros(N)) == low.tolist()
  short = OracleSelector(env, parkour, AvoidPolicy(AVOID), prefer="avoid", low_height=0.25, lookahead=1.0)
  assert decide(short, near - 1.05) == [False] * N  # the low box just out of sight
  assert decide(short, near - 0.95) == low.tolist()
  assert decide(short, far + 0.55) == low.tolist()  # hind legs still on it: 0.6 m by default
  assert decide(short, far + 0.65) == [False] * N
  keep = OracleSelector(env, parkour, AvoidPolicy(AVOID), prefer="avoid", low_height=0.25, lookahead=1.0,
                        hand_back_after=math.inf)
  assert decide(keep, far + 3.0) == low.tolist()
  with pytest.raises(ValueError, match="prefer"):
    OracleSelector(env, parkour, AvoidPolicy(AVOID), prefer="fast")
  with pytest.raises(ValueError, match="low_height"):
    OracleSelector(env, parkour, AvoidPolicy(AVOID), prefer="avoid", low_height=0.5, climbable_height=0.45)


def test_collected_low_gap_is_the_avoid_first_oracles_rule(env, policy_files, monkeypatch):
  """The collector's low_gap stream (the "low_box" target's label): below d m exactly where the avoid-first
  oracle with lookahead d (and no hand-back margin) takes the parkour policy; inf on a tall box's track."""
  reset_on_every_terrain(env, monkeypatch)
  parkour = ParkourPolicy.student(policy_files["student"])
  collector = SelectorCollector(env, parkour, {"ray": FeatureExtractor("ray")}, RefreshClock(env), low_box_height=0.25)
  oracle = OracleSelector(env, parkour, AvoidPolicy(AVOID), prefer="avoid", low_height=0.25, lookahead=1.0,
                          hand_back_after=0.0)
  terrain = env.sim.world_terrain.numpy()
  near = env.bank.pos[terrain, 0, 0] - env.bank.half[terrain, 0, 0]
  far = env.bank.pos[terrain, 0, 0] + env.bank.half[terrain, 0, 0]
  saved = env.base_pos[:, 0].clone()
  try:
    for x in (near - 1.05, near - 0.95, near + 0.1, far - 0.01, far + 0.01):
      env.base_pos[:, 0] = torch.as_tensor(x, dtype=env.base_pos.dtype)
      gap = collector.low_gap()
      assert (gap < 1.0).tolist() == oracle.decide(None).tolist()
      low = oracle.low[env.sim.world_terrain, 0]
      assert torch.isinf(gap[~low]).all() and torch.isfinite(gap[low]).all() == bool((torch.as_tensor(x) < torch.as_tensor(far)).all())
  finally:
    env.base_pos[:, 0] = saved
  rollout = collector.run(3)
  assert rollout.low_gap.shape == rollout.reward.shape and rollout.low_gap.dtype == np.float32


# ----------------------------------------------------------------------------- end to end through the script
def load_script():
  return testlib.load_script("train_selector")


def test_collect_train_cell_and_theta_end_to_end(tmp_path, policy_files, env):
  cfg = yaml.safe_load((ROOT / "configs" / "train_selector.yaml").read_text())
  c = cfg["collect"]
  c.update(parkour_policy=str(policy_files["student"]), depth2ray=str(policy_files["depth2ray"]), steps=120,
           chunk_steps=32, val_fraction=0.5)
  e = c["env"]
  e["num_envs"] = N
  e["terrain"].update(num_levels=2, num_variants=2)
  e["terrain"]["terrain"]["max_boxes"] = 2
  e["task"]["episode_length_s"] = 0.8  # 40 steps: several episodes per world, resets inside chunks
  cfg["samples"]["horizon"] = 10
  cfg["train"].update(epochs=2, batch_size=16, max_samples_per_epoch=0)
  path = tmp_path / "selector_small.yaml"
  path.write_text(yaml.safe_dump(cfg))
  mod = load_script()
  common = ["--config", str(path), "--device", "cpu", "--run-root", str(tmp_path / "runs")]
  out = mod.main(common + ["--name", "e2e", "--collect", "--cell", "model=lstm,n=3,input=depth_latent"])
  run = Path(out["run_dir"])
  ds = Path(out["dataset"])
  meta = json.loads((ds / "metadata.json").read_text())
  assert meta["counts"]["worlds"] == N and meta["counts"]["steps"] == N * 120
  assert meta["policies"]["parkour_policy"]["sha256"] and meta["policies"]["depth2ray"]["sha256"]
  assert set(meta["normalization"]) == {"depth_latent", "ray", "depth_image"}
  assert meta["feature_dims"] == {"depth_latent": 8, "ray": 11, "depth_image": 11}
  data = load_dataset(ds)
  assert len(data.ep_length) >= 2 * N and data.ep_length.sum() == N * 120 and data.ep_val.any() and (~data.ep_val).any()
  # distinct frames: about one per update_every steps, plus each episode's first observation
  every = e.get("depth", {}).get("update_every", 5)
  assert len(data.frame_t) <= N * 120 // every + N + len(data.ep_length)
  assert np.all(np.diff(data.frame_t)[np.diff(data.frame_ep) == 0] >= 1)
  r = out["results"][0]
  assert r["status"] == "done" and r["epochs"] == 2 and math.isfinite(r["val_mse"]) and math.isfinite(r["theta"])
  assert r["samples"] == {"horizon": 10, "failure_reward": cfg["samples"]["failure_reward"], "pad_start": True,
                          "target": "reward", "low_box_distance": 1.5}
  assert r["driver"] == "parkour"
  # a depth-latent cell names the student whose latents it learned from (the runtime refuses another student)
  assert r["latent_student_sha256"] == meta["policies"]["parkour_policy"]["sha256"]
  cell = run / "cells" / "lstm_n3_depth_latent"
  for f in ("checkpoint.pt", "predictor.pt", "result.json"):
    assert (cell / f).is_file(), f
  for f in ("results.json", "results.md", "run.json", "config.yaml", "config_resolved.json"):
    assert (run / f).is_file(), f
  assert list((run / "tensorboard").glob("events.out.tfevents.*"))
  assert "lstm | 3 | depth_latent | done" in (run / "results.md").read_text()
  # resume the run with another cell on the same dataset (no recollection), then drive the env with it
  out2 = mod.main(common + ["--resume", str(run), "--cell", "model=mlp,n=3,input=depth_image"])
  assert out2["dataset"] == str(ds) and out2["results"][0]["status"] == "done"
  assert "latent_student_sha256" not in out2["results"][0]  # depth images mean the same to any student
  table = (run / "results.md").read_text()
  assert "lstm | 3 | depth_latent | done" in table and "mlp | 3 | depth_image | done" in table
  predictor, theta, record = load_predictor(run / "cells" / "mlp_n3_depth_image" / "predictor.pt")
  assert record["input"] == "depth_image" and theta == pytest.approx(out2["results"][0]["theta"])
  # with closed_loop on, a new cell's theta is chosen on validation tracks and the table shows the sweep
  ecfg = testlib.eval_config_dict()
  ecfg["checkpoints"].update(parkour="assets/policies/parkour_teacher_clip48_cpu/policy.pt", avoid=str(AVOID))
  ecfg["env"]["task"].update(episode_length_s=0.6, stall_terminate_s=0.3)
  (tmp_path / "eval.yaml").write_text(yaml.safe_dump(ecfg))
  cfg["closed_loop"] = {"enabled": True, "eval_config": str(tmp_path / "eval.yaml"), "episodes": 2,
                        "quantiles": [0.5]}
  path.write_text(yaml.safe_dump(cfg))
  out3 = mod.main(common + ["--resume", str(run), "--cell", "model=mlp,n=2,input=ray"])
  r3 = out3["results"][0]
  assert [row["theta"] for row in r3["closed_loop"]["rows"]] == sorted({r3["theta_offline"],
                                                                          r3["val_prediction_quantiles"][50]})
  assert load_predictor(run / "cells" / "mlp_n2_ray" / "predictor.pt")[1] == r3["theta"]
  # ... with the student that drove the collection, not the eval config's parkour policy (the teacher)
  driver = meta["policies"]["parkour_policy"]
  assert r3["closed_loop"]["checkpoints"]["parkour"]["path"] == driver["path"]
  assert r3["closed_loop"]["checkpoints"]["parkour"]["sha256"] == driver["sha256"]
  from parkoursafe.cli.train_selector import collected_parkour_policy

  assert collected_parkour_policy({"policies": {"parkour_policy": driver}}) == driver["path"]
  assert collected_parkour_policy({"policies": None}) is None
  with pytest.raises(ValueError, match="collect again"):
    collected_parkour_policy({"policies": {"parkour_policy": {**driver, "sha256": "0" * 64}}})
  with pytest.raises(FileNotFoundError, match="missing"):
    collected_parkour_policy({"policies": {"parkour_policy": {"path": str(tmp_path / "gone.pt")}}})
  assert "## mlp_n2_ray: theta in closed loop (mixed_val, 2 episodes" in (run / "results.md").read_text()
  # a cell stopped after one epoch and resumed to two equals a straight two-epoch cell, bit for bit (CPU)
  from parkoursafe.config import load
  from parkoursafe.selector.config import Cell, TrainSelectorConfig
  from parkoursafe.selector.train import train_cell

  tcfg = load(TrainSelectorConfig, path)
  one = dataclasses.replace(tcfg, train=dataclasses.replace(tcfg.train, epochs=1))
  cell = Cell("mlp", 2, "ray")
  train_cell(cell, data, one, tmp_path / "chained", log=lambda s: None)
  chained = train_cell(cell, data, tcfg, tmp_path / "chained", log=lambda s: None)
  straight = train_cell(cell, data, tcfg, tmp_path / "straight", log=lambda s: None)
  assert chained["epochs"] == straight["epochs"] == 2 and chained["val_mse"] == straight["val_mse"]
  a, b = (torch.load(tmp_path / d / "predictor.pt", weights_only=True)["state_dict"] for d in ("chained", "straight"))
  assert all(torch.equal(a[k], b[k]) for k in a)

  from parkoursafe.rl.models.depth2ray import load_depth2ray

  parkour = ParkourPolicy.student(policy_files["student"])
  sel = PolicySelector.from_file(run / "cells" / "mlp_n3_depth_image" / "predictor.pt", parkour, AvoidPolicy(AVOID),
                                 env, depth2ray=load_depth2ray(policy_files["depth2ray"]))
  assert sel.theta == theta and sel.name == "selector_mlp_n3_depth_image"
  obs = env.reset()
  sel.reset(torch.ones(N, dtype=torch.bool))
  a = sel.act(obs)
  assert a.shape == (N, 12) and sel.active.shape == (N,) and torch.isfinite(sel.r_hat).all()


def test_refresh_clock_follows_the_camera_counter_and_accepts_a_rewind():
  """The clock reads the camera's host step counter: a refresh whenever update() ran at a multiple of
  update_every since the last observation; a counter rewound by an evaluation's restart owes none (the
  observation after a restart is every world's first, and the reset mask flags it)."""
  from types import SimpleNamespace

  camera = SimpleNamespace(steps=0, cfg=SimpleNamespace(update_every=5))
  clock = RefreshClock(SimpleNamespace(depth_camera=camera))
  none, every = torch.zeros(2, dtype=torch.bool), torch.ones(2, dtype=torch.bool)
  seen = []
  for _ in range(7):
    camera.steps += 1  # one update() per env step, as DepthCamera.update after the physics
    seen.append(bool(clock.advance(none)[0]))
  assert seen == [True, False, False, False, False, True, False]  # update() at steps 0 and 5 refreshed
  camera.steps = 0  # rewound
  assert clock.advance(every).all() and not clock.advance(none).any()  # steps 0 -> 0: nothing new yet
  camera.steps = 1
  assert clock.advance(none).all()  # update() at step 0 again refreshed


@pytest.mark.parametrize("cell", ["mlp_n50_ray", "lstm_n50_ray"])
def test_a_half_precision_predictor_file_is_smaller_and_predicts_as_its_source(tmp_path, cell):
  """save_half_precision: weight matrices stored as float16 (a smaller file), loaded back into float32
  parameters; predictions agree with the float32 source's to a small fraction of their spread."""
  from parkoursafe.selector.train import save_half_precision

  src = ROOT / "assets" / "policies" / "selector_teacher_clip48_h200" / cell / "predictor.pt"
  dst = save_half_precision(src, tmp_path / "predictor.pt")
  assert dst.stat().st_size < 0.65 * src.stat().st_size
  a, theta_a, rec_a = load_predictor(src)
  b, theta_b, rec_b = load_predictor(dst)
  assert theta_a == theta_b and rec_b["stored_dtype"] == "float16" and rec_a["metrics"] == rec_b["metrics"]
  assert all(p.dtype == torch.float32 for p in b.parameters())
  stored = torch.load(dst, weights_only=True)["state_dict"]
  assert any(v.dtype == torch.float16 for v in stored.values()) and stored["target_mean"].dtype == torch.float32
  x = b.in_mean + b.in_std * torch.randn(256, rec_a["history"], rec_a["feature_dim"], generator=torch.Generator().manual_seed(0))
  with torch.no_grad():
    pa, pb = a(x), b(x)
  assert not torch.equal(pa, pb), "the weights were rounded"
  assert (pa - pb).abs().max() < 0.01 * (pa.max() - pa.min())
