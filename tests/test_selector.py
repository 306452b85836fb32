"""Selector pieces without an env: Eq. 19 windows and targets on a hand-built rollout with resets, the
episode segmentation, theta by hand, predictor shapes, the per-world window buffer, the switch rule, the
reach-avoid value and the cell parser."""

from __future__ import annotations

import dataclasses

import math

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from parkoursafe.selector import dataset as D
from parkoursafe.selector.config import Cell, GridConfig, grid_cells, parse_cell
from parkoursafe.selector.features import FeatureExtractor
from parkoursafe.selector.predictors import LSTMPredictor, MLPPredictor, make_predictor
from parkoursafe.selector.runtime import (HandoverGate, ReachAvoidSelector, WindowBuffer, avoid_first_rule, blend_weight,
                                         hysteresis_rule)
from parkoursafe.terrain.ahead import box_tops
from parkoursafe.selector.train import choose_threshold


# ----------------------------------------------------------------------------- a hand-built rollout
# Two worlds, 12 steps each. World 0 falls at step 6 (episode 0: steps 0-6), then runs steps 7-11 without
# finishing (episode 1, incomplete). World 1 succeeds at its last step (episode 2: 12 steps).
# World 0's rewards: 1..7 then 10, 20, ..., 50; world 1's: all 1.
# Frames (distinct refreshes): world 0 at t = 0, 2, 4, 6 of episode 0; the reset frame t = 0 of episode 1
# (global step 7), then the global refreshes at steps 8 and 10 (t = 1, 3); world 1 every 2 steps.
def rollout():
  done = np.zeros((2, 12), bool)
  failed = np.zeros((2, 12), bool)
  success = np.zeros((2, 12), bool)
  done[0, 6] = failed[0, 6] = True
  done[1, 11] = success[1, 11] = True
  reward = np.array([[1, 2, 3, 4, 5, 6, 7, 10, 20, 30, 40, 50], [1] * 12], dtype=np.float32)
  frame_world = np.array([0] * 7 + [1] * 6)
  frame_step = np.array([0, 2, 4, 6, 7, 8, 10, 0, 2, 4, 6, 8, 10])
  return done, failed, success, reward, frame_world, frame_step


def frames_of(eps, frame_world, frame_step, steps=12):
  rows = frame_world * steps + frame_step
  return eps.step_episode[rows], eps.step_t[rows]


def test_segment_episodes_by_hand():
  done, failed, success, *_ = rollout()
  eps = D.segment_episodes(done, failed, success)
  assert eps.ep_start.tolist() == [0, 7, 12]
  assert eps.ep_length.tolist() == [7, 5, 12]
  assert eps.ep_outcome.tolist() == [D.OUTCOME_FAILURE, D.OUTCOME_INCOMPLETE, D.OUTCOME_SUCCESS]
  assert eps.ep_world.tolist() == [0, 0, 1]
  assert eps.step_t[7:12].tolist() == [0, 1, 2, 3, 4] and eps.step_episode[12:].tolist() == [2] * 12
  # a time-out at a world's last step, and a world ending exactly where the next begins
  d = np.zeros((2, 3), bool)
  d[0, 2] = True
  e = D.segment_episodes(d, np.zeros_like(d), np.zeros_like(d))
  assert e.ep_length.tolist() == [3, 3] and e.ep_outcome.tolist() == [D.OUTCOME_TIMEOUT, D.OUTCOME_INCOMPLETE]


def test_windows_and_targets_by_hand():
  done, failed, success, reward, fw, fs = rollout()
  eps = D.segment_episodes(done, failed, success)
  fe, ft = frames_of(eps, fw, fs)
  assert fe.tolist() == [0, 0, 0, 0, 1, 1, 1, 2, 2, 2, 2, 2, 2] and ft.tolist()[:7] == [0, 2, 4, 6, 0, 1, 3]
  s = D.window_samples(fe, ft, reward.ravel(), eps.ep_start, eps.ep_length, eps.ep_outcome, n=2, m=3,
                       pad_start=False)
  # episode 0: frame 1 (t=2): mean(3,4,5) = 4; frame 2 (t=4): mean(5,6,7) = 6, the fall is 3 steps ahead;
  # frame 3 (t=6): one step left before the fall -> (7 + 0 + 0) / 3. Episode 1: frame 5 (t=1): mean(20,30,40);
  # frame 6 (t=3) has 2 steps left and no failure -> dropped. Episode 2: frames 8-11 (t=2..8) have >= 3
  # steps left; frame 12 (t=10) has 2 left before the success -> dropped.
  assert s.anchor.tolist() == [1, 2, 3, 5, 8, 9, 10, 11]
  assert s.target.tolist() == pytest.approx([4.0, 6.0, 7.0 / 3.0, 30.0, 1.0, 1.0, 1.0, 1.0])
  assert s.fails.tolist() == [False, True, True, False, False, False, False, False]
  assert s.episode.tolist() == [0, 0, 0, 1, 2, 2, 2, 2]
  w = D.window_indices(s.anchor, s.first, 2)
  assert w.tolist()[:4] == [[0, 1], [1, 2], [2, 3], [4, 5]]  # episode 1's first window starts at its reset frame


def test_padded_windows_and_failure_reward():
  done, failed, success, reward, fw, fs = rollout()
  eps = D.segment_episodes(done, failed, success)
  fe, ft = frames_of(eps, fw, fs)
  s = D.window_samples(fe, ft, reward.ravel(), eps.ep_start, eps.ep_length, eps.ep_outcome, n=3, m=3,
                       failure_reward=-1.0, pad_start=True)
  target = dict(zip(s.anchor.tolist(), s.target.tolist()))
  assert target[0] == pytest.approx(2.0) and target[4] == pytest.approx(20.0)  # first frames anchor too
  assert target[3] == pytest.approx((7.0 - 1.0 - 1.0) / 3.0)  # two missing steps at the failure reward
  w = dict(zip(s.anchor.tolist(), D.window_indices(s.anchor, s.first, 3).tolist()))
  assert w[0] == [0, 0, 0] and w[1] == [0, 0, 1] and w[3] == [1, 2, 3]
  assert w[4] == [4, 4, 4] and w[5] == [4, 4, 5]  # padded with episode 1's own first frame, never episode 0's
  tw = D.window_indices(torch.as_tensor(s.anchor), torch.as_tensor(s.first), 3)
  assert tw.tolist() == D.window_indices(s.anchor, s.first, 3).tolist()


def test_survival_targets_by_hand():
  """samples target "survival": every step the episode runs is worth 1, a missing step after a failure 0."""
  from parkoursafe.selector.collector import SelectorData

  done, failed, success, reward, fw, fs = rollout()
  eps = D.segment_episodes(done, failed, success)
  fe, ft = frames_of(eps, fw, fs)
  data = SelectorData(meta={"config": {"driver": "avoid"}}, reward=reward.ravel(), ep_start=eps.ep_start,
                      ep_length=eps.ep_length, ep_outcome=eps.ep_outcome, ep_val=np.zeros(3, bool),
                      ep_obstacle_height=np.zeros(3), frame_ep=fe, frame_t=ft, features={})
  s = data.samples(2, 3, 0.0, False, target="survival")
  # episode 0 falls after step 6: t=2 and t=4 have 3 steps left (1), t=6 one step (1/3); all else 1
  assert s.anchor.tolist() == [1, 2, 3, 5, 8, 9, 10, 11]
  assert s.target.tolist() == pytest.approx([1.0, 1.0, 1.0 / 3.0, 1.0, 1.0, 1.0, 1.0, 1.0])
  assert s.fails.tolist() == [False, True, True, False, False, False, False, False]
  assert data.driver == "avoid" and data.samples(2, 3, 0.0, False).target[0] == pytest.approx(4.0)
  with pytest.raises(ValueError, match="target"):
    data.samples(2, 3, target="return")


def test_low_box_targets_by_hand():
  """samples target "low_box": a step is worth 1 where no low box lies within low_box_distance m ahead."""
  from parkoursafe.selector.collector import SelectorData

  inf = float("inf")
  assert D.low_box_clear(np.array([inf, 2.0, 1.5, 1.49, 0.0, -0.1]), 1.5).tolist() == [1, 1, 1, 0, 0, 0]
  done, failed, success, reward, fw, fs = rollout()
  eps = D.segment_episodes(done, failed, success)
  fe, ft = frames_of(eps, fw, fs)
  # episode 0 (steps 0-6) comes within 1.5 m of a low box at its step 4 and falls on it; episode 1 meets none
  gap = np.array([[5.0, 4.0, 3.0, 2.0, 1.0, 0.0, -0.2] + [inf] * 5, [inf] * 12], dtype=np.float32)
  data = SelectorData(meta={}, reward=reward.ravel(), ep_start=eps.ep_start, ep_length=eps.ep_length,
                      ep_outcome=eps.ep_outcome, ep_val=np.zeros(3, bool), ep_obstacle_height=np.zeros(3),
                      frame_ep=fe, frame_t=ft, features={}, low_gap=gap.ravel())
  s = data.samples(1, 2, 0.0, True, target="low_box", low_box_distance=1.5)
  t = dict(zip(s.anchor.tolist(), s.target.tolist()))
  # frames at t = 0, 2 (steps t, t+1 clear: 1), 4 (steps 4, 5 within 1.5 m: 0), 6 (step 6 on the box, one missing)
  assert (t[0], t[1], t[2], t[3]) == pytest.approx((1.0, 1.0, 0.0, 0.0))
  assert all(v == 1.0 for k, v in t.items() if k >= 4)  # episode 1: no low box
  with pytest.raises(ValueError, match="no low_gap stream"):
    dataclasses.replace(data, low_gap=None).samples(1, 2, target="low_box")


def test_avoid_first_rule_by_hand():
  r_hat = torch.tensor([0.9, 0.5, 0.3, 0.9])
  latched = torch.tensor([False, False, False, True])
  # theta 0.5: avoid iff r_hat > 0.5 -> world 0 avoid; 1 (at theta) and 2 parkour; 3 stays on parkour
  assert avoid_first_rule(r_hat, 0.5, latched).tolist() == [False, True, True, True]
  assert avoid_first_rule(r_hat, 0.2, latched).tolist() == [False, False, False, True]


def test_window_samples_rejects_unsorted_frames():
  with pytest.raises(ValueError, match="sorted"):
    D.window_samples(np.array([1, 0]), np.array([0, 0]), np.ones(4), np.array([0, 2]), np.array([2, 2]),
                     np.array([0, 0]), n=1, m=1)
  with pytest.raises(ValueError, match="beyond"):
    D.window_samples(np.array([0]), np.array([5]), np.ones(4), np.array([0]), np.array([4]), np.array([0]), n=1, m=1)


def test_split_is_by_episode_and_seeded():
  a, b = D.split_episodes(1000, 0.2, 3), D.split_episodes(1000, 0.2, 3)
  assert np.array_equal(a, b) and 150 < a.sum() < 250
  mean, std = D.feature_stats(np.array([[0.0, 1.0], [2.0, 1.0]]))
  assert mean.tolist() == [1.0, 1.0] and std[0] == pytest.approx(1.0) and std[1] == pytest.approx(1e-6)


# ----------------------------------------------------------------------------- theta
def test_choose_threshold_by_hand():
  pred = np.array([0.1, 0.2, 0.3, 0.4, 0.5])
  safe = np.array([False, False, True, False, True])
  r = choose_threshold(pred, safe)
  # splits: theta between 0.2 and 0.3 -> parkour for 0.3, 0.4, 0.5: safe 2/2, failing 2/3 avoided -> 0.8333
  assert r["theta"] == pytest.approx(0.25) and r["balanced_accuracy"] == pytest.approx(0.5 * (1 + 2 / 3))
  assert r["accuracy"] == pytest.approx(0.8) and r["parkour_fraction"] == pytest.approx(0.6)
  # ties never split; all safe -> theta below everything (always parkour)
  r = choose_threshold(np.array([0.1, 0.1, 0.2]), np.array([True, False, True]))
  assert r["theta"] == pytest.approx(0.15) and r["balanced_accuracy"] == pytest.approx(0.75)
  r = choose_threshold(np.array([0.3, 0.4]), np.array([True, True]))
  assert r["theta"] < 0.3 and r["parkour_fraction"] == 1.0


# ----------------------------------------------------------------------------- predictors
@pytest.mark.parametrize("cls", [MLPPredictor, LSTMPredictor])
def test_predictors_output_one_scalar_per_sample(cls):
  torch.manual_seed(0)
  model = cls(history=5, feature_dim=7)
  x = torch.randn(9, 5, 7)
  assert model(x).shape == (9,) and model.normalized_output(x).shape == (9,)
  model.set_normalization(torch.full((7,), 2.0), torch.full((7,), 3.0), target_mean=0.5, target_std=0.25)
  model.eval()
  y = model(x)
  assert torch.allclose(y, model.normalized_output(x) * 0.25 + 0.5)
  # a scalar target of shape (B,) against the output: no broadcasting to (B, B) or (B, 100)
  assert ((y - torch.zeros(9)) ** 2).shape == (9,)
  with pytest.raises(ValueError, match="expected input"):
    model(torch.randn(9, 4, 7))


def test_mlp_layers_follow_the_paper():
  mlp = make_predictor("mlp", 20, 32)
  linears = [m for m in mlp.modules() if isinstance(m, torch.nn.Linear)]
  assert [(m.in_features, m.out_features) for m in linears] == [(640, 128), (128, 64), (64, 1)]
  assert sum(isinstance(m, torch.nn.Dropout) and m.p == 0.2 for m in mlp.modules()) == 2
  lstm = make_predictor("lstm", 20, 32)
  assert lstm.lstm.hidden_size == 64 and lstm.head.out_features == 1 and lstm.dropout.p == 0.2


# ----------------------------------------------------------------------------- runtime pieces
def test_window_buffer_per_world_heads_and_reset_padding():
  b = WindowBuffer(2, 3, 1, "cpu")
  f = lambda a, c: torch.tensor([[float(a)], [float(c)]])  # noqa: E731
  yes, w0 = torch.tensor([True, True]), torch.tensor([True, False])
  b.push(f(1, 5), yes)  # first frames fill the windows
  assert b.ordered()[:, :, 0].tolist() == [[1, 1, 1], [5, 5, 5]]
  b.push(f(2, 0), w0)  # only world 0 has a new frame
  b.push(f(3, 6), yes)
  assert b.ordered()[:, :, 0].tolist() == [[1, 2, 3], [5, 5, 6]]
  b.push(f(4, 7), yes)
  assert b.ordered()[:, :, 0].tolist() == [[2, 3, 4], [5, 6, 7]]
  b.reset(torch.tensor([False, True]))
  b.push(f(8, 9), yes)
  assert b.ordered()[:, :, 0].tolist() == [[3, 4, 8], [9, 9, 9]]  # world 1 restarts from its new first frame


def test_switch_rule_and_hysteresis():
  v = torch.tensor([0.2, 0.1, 0.05, 0.12, 0.08])
  on_parkour = torch.tensor([True, True, True, False, False])
  fresh = torch.zeros(5, dtype=torch.bool)
  assert hysteresis_rule(v, 0.1, 0.0, on_parkour, fresh).tolist() == [True, False, False, True, False]  # Eq. 18
  # band +-0.03: parkour worlds leave below 0.07, avoid worlds return above 0.13
  assert hysteresis_rule(v, 0.1, 0.03, on_parkour, fresh).tolist() == [True, True, False, False, False]
  assert hysteresis_rule(v, 0.1, 0.03, on_parkour, torch.ones(5, dtype=torch.bool)).tolist() == [
    True, False, False, True, False]


class _Const:
  """A constant-action stand-in policy for the pure switch tests (the env tests use real policies)."""

  def __init__(self, value):
    self.value = value

  def act(self, obs):
    return torch.full((obs.batch_size[0], 12), float(self.value))

  def reset(self, mask):
    pass


def test_reach_avoid_value_from_encoded_rays():
  angles = np.radians([-40.0, -20.0, 0.0, 20.0, 40.0])
  dist = torch.tensor([[0.3, 3.0, 2.0, 4.0, 0.2], [6.0, 6.0, 0.8, 6.0, 6.0]])
  obs = TensorDict({"rays": torch.log2(dist)}, batch_size=[2])
  sel = ReachAvoidSelector(_Const(1.0), _Const(-1.0), angles, FeatureExtractor("ray"), safe_distance=1.0, cone_deg=25)
  assert sel.reach_avoid_value(obs).tolist() == pytest.approx([1.0, -0.2], rel=1e-5)  # side rays ignored
  a = sel.act(obs)
  assert a[:, 0].tolist() == [1.0, -1.0] and sel.active.tolist() == [0, 1]


def test_handover_gate_holds_a_fast_world_on_avoid():
  """The gate delays only avoid -> parkour, only while the base is faster than max_speed, and never the
  first decision after a reset."""
  angles = np.radians([-20.0, 0.0, 20.0])
  near, clear = torch.log2(torch.full((3, 3), 0.5)), torch.log2(torch.full((3, 3), 6.0))
  speed = torch.zeros(3)
  gate = HandoverGate(1.2, lambda: speed)
  sel = ReachAvoidSelector(_Const(1.0), _Const(-1.0), angles, FeatureExtractor("ray"), safe_distance=1.0,
                           gate=gate)
  sel.reset(torch.ones(3, dtype=torch.bool))
  speed[:] = 3.0
  sel.act(TensorDict({"rays": near}, batch_size=[3]))
  assert sel.active.tolist() == [1, 1, 1], "a switch to avoid is never delayed, at any speed"
  speed[:] = torch.tensor([3.0, 1.2, 0.4])
  a = sel.act(TensorDict({"rays": clear}, batch_size=[3]))  # clear ahead: reach-avoid wants parkour
  assert sel.active.tolist() == [1, 0, 0] and a[:, 0].tolist() == [-1.0, 1.0, 1.0]
  speed[:] = 0.5
  sel.act(TensorDict({"rays": clear}, batch_size=[3]))
  assert sel.active.tolist() == [0, 0, 0], "world 0 takes parkour once it is slow enough"
  sel.act(TensorDict({"rays": near}, batch_size=[3]))
  sel.reset(torch.tensor([True, False, False]))  # a new episode: its first decision is free
  speed[:] = 3.0
  sel.act(TensorDict({"rays": clear}, batch_size=[3]))
  assert sel.active.tolist() == [0, 1, 1]
  with pytest.raises(ValueError, match="max_speed"):
    HandoverGate(-1.0, lambda: speed)


def test_blend_weight_and_blended_switch_by_hand():
  """blend_steps k: the parkour weight moves 1/k per step towards the decision, a reset world starts at its
  decision, and the executed action is w * parkour + (1 - w) * avoid (parkour acts 1, avoid -1)."""
  w = blend_weight(torch.tensor([1.0, 0.0, 0.5, 1.0]), torch.tensor([False, True, True, False]),
                   torch.tensor([False, False, False, True]), 4)
  assert w.tolist() == [0.75, 0.25, 0.75, 0.0]
  angles = np.radians([-20.0, 0.0, 20.0])
  near, clear = torch.log2(torch.full((2, 3), 0.5)), torch.log2(torch.full((2, 3), 6.0))
  sel = ReachAvoidSelector(_Const(1.0), _Const(-1.0), angles, FeatureExtractor("ray"), safe_distance=1.0,
                           blend_steps=4)
  sel.reset(torch.ones(2, dtype=torch.bool))
  assert sel.act(TensorDict({"rays": clear}, batch_size=[2]))[:, 0].tolist() == [1.0, 1.0]  # fresh: no blend
  executed = [sel.act(TensorDict({"rays": near}, batch_size=[2]))[0, 0].item() for _ in range(5)]
  assert executed == pytest.approx([0.5, 0.0, -0.5, -1.0, -1.0])  # w: 0.75, 0.5, 0.25, 0, 0
  assert sel.active.tolist() == [1, 1], "the decision switches at once; only the action is blended"
  sel.reset(torch.tensor([True, False]))
  a = sel.act(TensorDict({"rays": clear}, batch_size=[2]))[:, 0]
  assert a.tolist() == pytest.approx([1.0, -0.5]), "a new episode starts unblended; world 1 moves back"
  instant = ReachAvoidSelector(_Const(1.0), _Const(-1.0), angles, FeatureExtractor("ray"), safe_distance=1.0)
  instant.act(TensorDict({"rays": clear}, batch_size=[2]))
  assert instant.act(TensorDict({"rays": near}, batch_size=[2]))[:, 0].tolist() == [-1.0, -1.0]
  with pytest.raises(ValueError, match="blend_steps"):
    ReachAvoidSelector(_Const(1.0), _Const(-1.0), angles, FeatureExtractor("ray"), blend_steps=-1)


def test_box_tops_of_rotated_boxes():
  half = torch.tensor([[0.2, 0.3, 0.5]])
  pos = torch.tensor([[1.0, 0.0, 0.5]])
  assert box_tops(torch.tensor([[1.0, 0.0, 0.0, 0.0]]), pos, half).item() == pytest.approx(1.0)
  c, s = math.cos(math.pi / 4), math.sin(math.pi / 4)  # 90 deg about x: the y half extent points up
  assert box_tops(torch.tensor([[c, s, 0.0, 0.0]]), pos, half).item() == pytest.approx(0.8, abs=1e-6)


def test_cells():
  assert parse_cell("model=mlp,n=20,input=depth_latent") == Cell("mlp", 20, "depth_latent")
  for bad in ("model=cnn,n=20,input=ray", "model=mlp,n=x,input=ray", "model=mlp,input=ray",
              "model=mlp,n=2,input=ray,x=1"):
    with pytest.raises(ValueError):
      parse_cell(bad)
  cells = grid_cells(GridConfig())
  assert len(cells) == 18 and len({c.name for c in cells}) == 18


def test_results_table_names_the_criterion_even_if_the_first_cell_stopped(tmp_path):
  from parkoursafe.selector.train import write_results

  cells = [{"name": "lstm_n10_depth_image", "status": "stopped", "cell": {"model": "lstm", "n": 10, "input": "depth_image"}},
           {"name": "lstm_n10_ray", "status": "done", "criterion": "balanced_accuracy", "epochs": 3,
            "cell": {"model": "lstm", "n": 10, "input": "ray"}, "val_mse": 1e-3, "val_mse_constant": 2e-3, "theta": 0.1,
            "balanced_accuracy": 0.7, "accuracy": 0.8, "parkour_fraction": 0.5, "train_samples": 10, "val_samples": 5}]
  write_results(cells, tmp_path, {"path": "d", "episodes": 2, "val_episodes": 1, "horizon": 5})
  assert "theta by balanced_accuracy" in (tmp_path / "results.md").read_text()
