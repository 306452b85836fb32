"""Each reward/cost term of Eq. 10-16 against a computation by hand."""

import math

import pytest
import torch

from parkoursafe.envs import rewards as R

t = lambda *v: torch.tensor(v, dtype=torch.float64)  # noqa: E731


def test_eq12_tracking_reward():
  # error 1.0, sigma 2.0 -> 1 / (1 + 0.25) = 0.8; inside the window of 2 s -> 0.8 / 2 = 0.4
  r = R.tracking_reward(t(1.0, 1.0, 0.0), 2.0, t(1.5, 2.5, 0.0), 2.0)
  assert r.tolist() == pytest.approx([0.4, 0.0, 0.5])
  # vector errors use the squared norm: (3, 4) / 5 -> 1 / (1 + 1) = 0.5, window 1 -> 0.5
  assert R.tracking_reward(torch.tensor([[3.0, 4.0]]), 5.0, t(0.5), 1.0).item() == pytest.approx(0.5)


def test_position_and_heading_terms():
  d, tl = t(1.0, 0.25), t(0.5, 0.5)
  assert R.pos_soft_reward(d, tl, 2.0, 2.0).tolist() == pytest.approx([0.8 / 2, 1 / (1 + 0.015625) / 2])
  assert R.pos_tight_reward(d, tl, 0.5, 1.0).tolist() == pytest.approx([1 / (1 + 4.0), 1 / (1 + 0.25)])
  # heading error pi/2 with sigma 1 -> 1/(1+(pi/2)^2), window 2 -> /2; gated beyond 2 m from the goal
  h = R.heading_reward(t(math.pi / 2, math.pi / 2), t(1.0, 3.0), t(1.0, 1.0), 1.0, 2.0, near_goal=2.0)
  assert h.tolist() == pytest.approx([1 / (1 + (math.pi / 2) ** 2) / 2, 0.0])
  assert R.heading_reward(t(0.0), t(3.0), t(1.0), 1.0, 2.0, near_goal=None).item() == pytest.approx(0.5)


def test_eq13_stand():
  q = torch.tensor([[0.1, 0.9, -1.4], [0.0, 0.8, -1.5]], dtype=torch.float64)
  q0 = torch.tensor([0.0, 0.8, -1.5], dtype=torch.float64)
  # |dev|_1 = 0.3 at the goal in the last second -> 0.3 / 1; the second robot has no deviation
  r = R.stand_reward(q, q0, t(0.1, 0.1), t(0.5, 0.5), 0.5, 1.0)
  assert r.tolist() == pytest.approx([0.3, 0.0])
  assert R.stand_reward(q, q0, t(0.6, 0.1), t(0.5, 1.5), 0.5, 1.0).tolist() == [0.0, 0.0]


def test_eq14_agile_and_direction():
  ok = R.correct_direction(t(math.radians(149), math.radians(151), -math.radians(10)), math.radians(150))
  assert ok.tolist() == [True, False, True]
  # 2.25 m/s forward in the right direction -> 0.5; wrong direction -> 0; at the goal -> 1; backwards -> 0
  r = R.agile_reward(t(2.25, 2.25, 0.0, -1.0), torch.tensor([True, False, False, True]), t(3.0, 3.0, 0.2, 3.0), 4.5, 0.5)
  assert r.tolist() == pytest.approx([0.5, 0.0, 1.0, 0.0])
  # faster than v_max: capped at the value of standing on the goal (1), or 6.3 / 4.5 = 1.4 uncapped
  fast = (t(6.3, 6.3), torch.tensor([True, True]), t(3.0, 0.2), 4.5, 0.5)
  assert R.agile_reward(*fast).tolist() == pytest.approx([1.0, 1.0])
  assert R.agile_reward(*fast, cap=False).tolist() == pytest.approx([1.4, 1.4])


def test_stall():
  # static, far, wrong direction -> 1; moving -> 0; turning -> 0; near -> 0; right direction -> 0
  r = R.stall_reward(t(0.05, 0.5, 0.05, 0.05, 0.05), t(0.0, 0.0, 0.5, 0.0, 0.0),
                     torch.tensor([False, False, False, False, True]), t(3.0, 3.0, 3.0, 1.0, 3.0), 2.0, 0.1, 0.1)
  assert r.tolist() == [1.0, 0.0, 0.0, 0.0, 0.0]


def test_eq15_terms():
  assert R.lin_vel_z_sq(t(0.5)).item() == 0.25
  assert R.ang_vel_xy_sq(torch.tensor([[1.0, 2.0, 3.0]])).item() == 5.0
  assert R.gravity_xy_sq(torch.tensor([[0.1, -0.2, -0.97]])).item() == pytest.approx(0.05)
  tau = torch.tensor([[10.0, -30.0, 0.0]])
  assert R.torque_sq(tau).item() == 1000.0
  lim = torch.tensor([33.5, 33.5, 33.5])
  assert R.torque_limit_excess(tau, lim).item() == pytest.approx(30.0 - 0.85 * 33.5)
  qd = torch.tensor([[20.0, -1.0, 0.0]])
  assert R.joint_vel_sq(qd).item() == 401.0
  assert R.joint_vel_limit_excess(qd, torch.tensor([21.0, 21.0, 21.0])).item() == pytest.approx(20.0 - 18.9)
  # thigh range [-1.0472, 4.1888]: middle 1.5708, 95 % half-range 2.4871 -> soft range [-0.9163, 4.0579]
  lo, hi = torch.tensor([-1.0471975511965976]), torch.tensor([4.1887902047863905])
  mid, half = 0.5 * (hi + lo), 0.5 * (hi - lo) * 0.95
  for q, expected in ((4.1, 4.1 - (mid + half)), (-1.0, (mid - half) - (-1.0)), (1.0, 0.0)):
    assert R.joint_pos_limit_excess(torch.tensor([[q]]), lo, hi).item() == pytest.approx(float(expected), abs=1e-6)
  # q_ddot = (2 - 1) / 0.02 = 50 per joint, two joints -> 2 * 2500
  assert R.joint_acc_sq(torch.tensor([[2.0, 2.0]]), torch.tensor([[1.0, 1.0]]), 0.02).item() == pytest.approx(5000.0)
  # a_dot = (1 - 0.5) / 0.02 = 25 -> 625; times 4e-6 = 0.0025 = ABS's 0.01 * 0.5^2
  a, a1 = torch.tensor([[1.0]]), torch.tensor([[0.5]])
  assert R.action_acc_sq(a, a1, 0.02).item() == pytest.approx(625.0)
  assert 4e-6 * R.action_acc_sq(a, a1, 0.02).item() == pytest.approx(0.01 * 0.5**2)
  feet = torch.tensor([[False] * 4, [True, False, False, False], [False] * 4])
  assert R.fly(feet, t(1.0, 1.0, 0.2), 0.5).tolist() == [1.0, 0.0, 0.0]


def test_eq16_costs():
  body = torch.tensor([[False, True], [False, False]])
  feet = torch.tensor([[False] * 4, [False, False, True, False]])
  term, tout = torch.tensor([True, True]), torch.tensor([False, True])
  c = R.total_cost(R.collision_cost(body), R.feet_collision_cost(feet), R.termination_cost(term, tout))
  assert c.tolist() == [2.0, 1.0]


def test_eq10_11_15_weighted_sums():
  cfg = R.AvoidRewardConfig()
  terms = {n: torch.ones(1) for n in R.TASK_TERMS + R.REG_TERMS}
  assert R.task_reward(terms, cfg).item() == pytest.approx(60 + 60 + 30 - 10 + 10 - 20)
  reg = -2 - 0.05 - 20 - 0.0005 - 20 - 0.0005 - 20 - 20 - 2e-7 - 4e-6 - 20
  assert R.regularization_reward(terms, cfg).item() == pytest.approx(reg)
  assert R.total_reward(terms, cfg).item() == pytest.approx(130 + reg)


def test_step_reward_scales_by_dt_and_clips_only_when_asked():
  import dataclasses
  terms = {n: torch.zeros(2) for n in R.TASK_TERMS + R.REG_TERMS}
  terms["agile"] = torch.tensor([1.0, 0.0])  # +10 per second
  terms["fly"] = torch.tensor([0.0, 1.0])  # -20 per second
  cfg = R.AvoidRewardConfig()
  assert R.step_reward(terms, cfg, 0.02).tolist() == pytest.approx([0.2, -0.4])
  clipped = dataclasses.replace(cfg, only_positive_rewards=True)
  assert R.step_reward(terms, clipped, 0.02).tolist() == pytest.approx([0.2, 0.0])
  assert R.step_reward(terms, dataclasses.replace(cfg, scale_by_dt=False), 0.02).tolist() == pytest.approx([10.0, -20.0])


def test_termination_penalty_only_on_failures_after_the_clip():
  import dataclasses
  terms = {n: torch.zeros(3) for n in R.TASK_TERMS + R.REG_TERMS}
  terms["fly"] = torch.tensor([1.0, 1.0, 0.0])  # -20 per second before the clip
  cfg = dataclasses.replace(R.AvoidRewardConfig(), only_positive_rewards=True, termination_penalty=5.0)
  terminated = torch.tensor([True, False, True])
  assert R.step_reward(terms, cfg, 0.02, terminated).tolist() == pytest.approx([-5.0, 0.0, -5.0])
  assert R.step_reward(terms, cfg, 0.02).tolist() == pytest.approx([0.0, 0.0, 0.0])  # no flags: no penalty
  plain = R.AvoidRewardConfig()  # the paper's Eq. 10: no penalty even with flags
  assert R.step_reward(terms, plain, 0.02, terminated).tolist() == pytest.approx([-0.4, -0.4, 0.0])


def test_goal_progress_shaping_adds_metres_after_the_clip():
  import dataclasses
  d_prev, d_now = torch.tensor([8.0, 1.0, 0.2]), torch.tensor([7.9, 1.3, 0.2])
  progress = R.goal_progress(d_prev, d_now)
  assert progress.tolist() == pytest.approx([0.1, -0.3, 0.0])
  terms = {n: torch.zeros(3) for n in R.TASK_TERMS + R.REG_TERMS}
  terms["fly"] = torch.ones(3)  # -20 per second: -0.4 per step, clipped to 0 below
  cfg = dataclasses.replace(R.AvoidRewardConfig(), only_positive_rewards=True, w_goal_progress=5.0)
  assert R.step_reward(terms, cfg, 0.02, None, progress).tolist() == pytest.approx([0.5, -1.5, 0.0])
  with pytest.raises(ValueError, match="goal progress"):
    R.step_reward(terms, cfg, 0.02)
  # off by default (the paper's Eq. 10): the progress is ignored
  plain = R.AvoidRewardConfig()
  assert R.step_reward(terms, plain, 0.02, None, progress).tolist() == pytest.approx([-0.4] * 3)
