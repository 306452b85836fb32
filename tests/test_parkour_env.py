"""The parkour teacher task: reward terms by hand, the curriculum, the history ring buffer, and the
env on Warp's CPU backend (observations, domain randomisation, waypoints, terminations,
curriculum moves, evaluation, exact resume)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import torch

from parkoursafe.envs import parkour_rewards as P
from parkoursafe.envs.curriculum import CurriculumConfig, TerrainCurriculum, promotion
from parkoursafe.envs.nav import NavTaskConfig
from parkoursafe.envs.parkour import (
  NUM_PRIV,
  NUM_PROPRIO,
  PRIV_SLICES,
  PROPRIO_SLICES,
  HistoryBuffer,
  ParkourEnv,
  ParkourEnvConfig,
  ParkourTaskConfig,
)
from parkoursafe.eval.teacher import evaluate_teacher
from parkoursafe.terrain.config import TerrainBankConfig, TerrainConfig
from testlib import ROOT

t = lambda *v: torch.tensor(v, dtype=torch.float32)  # noqa: E731
N = 4


pytestmark = pytest.mark.usefixtures("one_torch_thread", "sim_backend")  # every test on both simulator backends


# ----------------------------------------------------------------------------- reward terms
def test_task_terms_by_hand():
  vel = torch.tensor([[1.0, 0.0], [0.2, 0.2], [-1.0, 0.0]])
  d = torch.tensor([[1.0, 0.0], [0.6, 0.8], [1.0, 0.0]])
  cmd = t(0.5, 1.0, 0.5)
  # capped at the command: min(1, 0.5) / 0.5 = 1; 0.12 + 0.16 = 0.28 below the command; backwards: -1 / 0.5
  assert P.tracking_goal_vel(vel, d, cmd).tolist() == pytest.approx([1.0, 0.28, -2.0], rel=1e-4)
  assert P.tracking_yaw(t(0.5, -0.5, 0.0)).tolist() == pytest.approx([math.exp(-0.5), math.exp(-0.5), 1.0])
  assert P.direction_to(torch.tensor([[3.0, 4.0]]), torch.zeros(1, 2)).tolist()[0] == pytest.approx([0.6, 0.8], rel=1e-4)


def test_regularisation_terms_by_hand():
  assert P.action_rate(torch.tensor([[3.0, 4.0]]), torch.zeros(1, 2)).item() == pytest.approx(5.0)  # a norm
  assert P.delta_torques(torch.tensor([[1.0, 2.0]]), torch.zeros(1, 2)).item() == pytest.approx(5.0)
  q0 = torch.zeros(12)
  q = torch.zeros(1, 12)
  q[0, 0], q[0, 3], q[0, 1] = 0.1, -0.2, 0.5  # two hips and a thigh
  assert P.hip_pos(q, q0, [0, 3, 6, 9]).item() == pytest.approx(0.01 + 0.04)
  assert P.dof_error(q, q0).item() == pytest.approx(0.01 + 0.04 + 0.25)
  assert P.lin_vel_z(t(0.5)).item() == 0.25 and P.orientation(torch.tensor([[0.1, -0.2, -0.97]])).item() == pytest.approx(0.05)
  assert P.dof_acc(torch.tensor([[2.0]]), torch.tensor([[1.0]]), 0.02).item() == pytest.approx(2500.0)
  assert P.torques(torch.tensor([[3.0, 4.0]])).item() == 25.0 and P.ang_vel_xy(torch.tensor([[1.0, 2.0, 9.0]])).item() == 5.0
  # collision: 0.2 N on a penalised body counts, 0.05 N does not, a non-penalised body never does
  f = torch.tensor([[[0.2, 0.0, 0.0], [0.05, 0.0, 0.0], [0.0, 0.0, 5.0]]])
  assert P.collision(f, torch.tensor([True, True, False]), 0.1).item() == 1.0
  # stumble: |f_xy| = 5 > 4 * |f_z| = 4 on one foot
  feet = torch.tensor([[[5.0, 0.0, 1.0], [0.0, 0.0, 10.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
                       [[3.0, 0.0, 1.0], [0.0, 0.0, 10.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]])
  assert P.feet_stumble(feet).tolist() == [1.0, 0.0]


def test_feet_edge_from_scan_dots():
  h = torch.tensor([[[0.0, 0.0, 0.0], [0.2, 0.2, 0.2], [0.2, 0.2, 0.2]]])  # a 0.2 m step between x rows 0 and 1
  edge = P.scan_edge_mask(h, 0.1)
  assert edge[0].tolist() == [[True] * 3, [True] * 3, [False] * 3]
  # grid x in [0, 2], y in [-1, 1], 3 x 3 -> 1 m cells; feet: on row 0 (edge, in contact), row 2 (no edge),
  # outside the grid, on row 1 but in the air
  feet = torch.tensor([[[0.1, 0.0], [2.1, 0.0], [5.0, 0.0], [1.0, -1.0]]])
  contact = torch.tensor([[True, True, True, False]])
  assert P.feet_edge(feet, contact, edge, (0.0, 2.0), (-1.0, 1.0)).item() == 1.0
  assert P.feet_edge(feet, contact, edge, (0.0, 2.0), (-1.0, 1.0), gate=torch.tensor([False])).item() == 0.0


def test_weighted_total_dt_and_positive_clip():
  cfg = P.ParkourRewardConfig()
  ones = {k: torch.ones(1) for k in P.TERMS}
  weights = [getattr(cfg, f"w_{k}") for k in P.TERMS]
  assert P.weighted_sum(ones, cfg).item() == pytest.approx(sum(weights))
  assert sum(weights) < 0 and P.total_reward(ones, cfg, 0.02).item() == 0.0  # clipped at zero
  raw = dataclasses.replace(cfg, only_positive_rewards=False)
  assert P.total_reward(ones, raw, 0.02).item() == pytest.approx(0.02 * sum(weights))
  task = {k: (torch.ones(1) if k.startswith("tracking") else torch.zeros(1)) for k in P.TERMS}
  assert P.total_reward(task, cfg, 0.02).item() == pytest.approx(0.02 * (1.5 + 0.5))


# ----------------------------------------------------------------------------- curriculum
def make_curriculum(n=8, **kw):
  return TerrainCurriculum(CurriculumConfig(**kw), num_kinds=3, num_levels=4, num_variants=2, num_envs=n,
                           device="cpu", generator=torch.Generator().manual_seed(0))


def test_curriculum_kinds_levels_and_ids():
  c = make_curriculum(kind_weights=(1.0, 1.0, 2.0), max_init_level=1)
  assert torch.bincount(c.kind, minlength=3).tolist() == [2, 2, 4]
  assert (c.level <= 1).all() and (c.level >= 0).all()
  ids = c.terrain_ids()
  assert torch.equal(ids // 2 // 4, c.kind) and torch.equal((ids // 2) % 4, c.level)  # TerrainBank.index layout
  with pytest.raises(ValueError, match="kind_weights"):
    make_curriculum(kind_weights=(1.0, 1.0))


def test_promotion_rule():
  progress, track, required = t(9.0, 5.0, 3.0, 1.0), t(10.0, 10.0, 10.0, 10.0), t(10.0, 10.0, 4.0, 10.0)
  up, down = promotion(progress, track, required, 0.8, 0.5)
  # past 80 % of the track -> up; 5 m of 10 required -> neither; 3 m of 4 required -> neither; 1 of 10 -> down
  assert up.tolist() == [True, False, False, False]
  assert down.tolist() == [False, False, False, True]


def test_curriculum_moves_and_state():
  c = make_curriculum(n=4, max_init_level=0)
  c.level = torch.tensor([0, 1, 3, 2])
  mask = torch.tensor([True, True, True, False])
  up, down = torch.tensor([False, False, True, True]), torch.tensor([True, True, False, False])
  c.update(mask, up, down)
  assert c.level[0] == 0 and c.level[1] == 0 and c.level[3] == 2  # clipped at 0; unmasked unchanged
  assert 0 <= int(c.level[2]) < 4  # promoted past the top: redrawn over all levels (legged_gym)
  stay = make_curriculum(n=1, top_level="stay")
  stay.level = torch.tensor([3])
  stay.update(torch.tensor([True]), torch.tensor([True]), torch.tensor([False]))
  assert stay.level.item() == 3
  other = make_curriculum(n=4)
  other.load_state_dict(c.state_dict())
  assert torch.equal(other.level, c.level) and torch.equal(other.kind, c.kind)
  assert c.mean_level().shape == (3,)


def test_history_ring_buffer():
  h = HistoryBuffer(2, 3, 1, "cpu")
  for v in range(1, 6):
    h.push(torch.full((2, 1), float(v)))
  assert h.ordered()[:, :, 0].tolist() == [[3.0, 4.0, 5.0]] * 2
  h.reset(torch.tensor([True, False]), torch.tensor([[9.0], [7.0]]))
  assert h.flat().tolist() == [[9.0, 9.0, 9.0], [3.0, 4.0, 5.0]]
  h.push(torch.tensor([[1.0], [6.0]]))
  assert h.flat().tolist() == [[9.0, 9.0, 1.0], [4.0, 5.0, 6.0]]
  g = HistoryBuffer(2, 3, 1, "cpu")
  g.load_state_dict(h.state_dict())
  assert torch.equal(g.flat(), h.flat())


# ----------------------------------------------------------------------------- the env
def make_env(task=None, **kw) -> ParkourEnv:
  terrain = TerrainBankConfig(kinds=("flat", "hurdles"), num_levels=2, num_variants=2, seed=0,
                              terrain=TerrainConfig(max_boxes=4))
  task = task or NavTaskConfig(episode_length_s=20.0, timer_randomization_s=0.0, max_roll=1.5, max_pitch=1.5,
                               terminate_on_trunk_contact=False)
  kw.setdefault("parkour", ParkourTaskConfig(joint_reset_noise=(0.0, 0.0)))  # physics tests start from the default pose
  return ParkourEnv(ParkourEnvConfig(num_envs=N, terrain=terrain, task=task, **kw), device="cpu")


@pytest.fixture(scope="module")
def env(sim_backend):
  return make_env()


def test_observation_layout(env):
  obs = env.reset()
  assert {k: tuple(v.shape) for k, v in obs.items()} == {
    "proprio": (N, 53), "scan": (N, 132), "priv": (N, 29), "history": (N, 530), "lin_vel": (N, 3),
    "goal_direction": (N, 1)}
  # the goal's direction from the base: the angle of (goal - base) in the base frame
  to_goal = env.goal_xy - env.base_pos[:, :2]
  expect = torch.atan2(to_goal[:, 1], to_goal[:, 0]) - env.base_yaw
  assert torch.allclose(obs["goal_direction"][:, 0], torch.atan2(torch.sin(expect), torch.cos(expect)), atol=1e-6)
  assert NUM_PROPRIO == 53 and NUM_PRIV == 29
  p = obs["proprio"]
  flat = env.bank_is_flat[env.sim.world_terrain]
  assert torch.equal(p[:, PROPRIO_SLICES["flat_terrain"]][:, 0], flat.float())
  assert torch.equal(p[:, PROPRIO_SLICES["parkour_terrain"]][:, 0], 1.0 - flat.float())
  lo, hi = env.env_cfg.parkour.speed_range
  cmd = p[:, PROPRIO_SLICES["cmd_speed"]][:, 0]
  assert ((cmd >= lo) & (cmd <= hi)).all() and torch.equal(cmd, env.cmd_speed)
  # the start faces +x and the first waypoints lie ahead on y = 0: both yaw errors are small
  assert p[:, PROPRIO_SLICES["delta_yaw"]].abs().max() < 0.05
  assert p[:, PROPRIO_SLICES["delta_next_yaw"]].abs().max() < 0.05
  for reserved in ("reserved_yaw", "reserved_cmd"):
    assert (p[:, PROPRIO_SLICES[reserved]] == 0).all()
  assert (p[:, PROPRIO_SLICES["foot_contact"]] == -0.5).all(), "no contact flags in the first frame of an episode"
  # the history of a fresh episode is the current proprio, ten times
  assert torch.equal(obs["history"].view(N, 10, 53), p[:, None].expand(N, 10, 53))
  # the scan dots at 0.42 m over flat ground: base_z - 0.3 - 0 on every dot ahead of a flat start
  assert ((obs["scan"] - (env.base_pos[:, 2:3] - 0.3)).abs() < 1e-4).float().mean() > 0.5
  prev = p.clone()
  obs, _, _, _ = env.step(torch.zeros(N, 12))
  assert torch.equal(obs["history"].view(N, 10, 53)[:, -1], prev), "the newest history entry is the last proprio"


def test_domain_randomisation_is_observed_and_in_the_model(env):
  env.reset()
  priv = env.get_observations()["priv"]
  d = env.env_cfg.domain_rand
  mass = priv[:, PRIV_SLICES["added_mass"]][:, 0]
  assert ((mass >= d.added_mass[0]) & (mass <= d.added_mass[1])).all() and mass.std() > 0
  trunk = env.sim.info.trunk_body
  assert torch.allclose(env._body_mass[:, trunk], env._mass0[trunk] + mass)
  assert torch.allclose(env._subtreemass[:, 0], env._subtreemass0[0] + mass)
  assert torch.allclose(env._body_ipos[:, trunk], env._ipos0[trunk] + priv[:, PRIV_SLICES["com_offset"]])
  fr = priv[:, PRIV_SLICES["friction"]][:, 0]
  assert torch.equal(env._geom_friction[:, :, 0], fr[:, None].expand(N, env._geom_friction.shape[1]))
  assert torch.allclose(priv[:, PRIV_SLICES["kp_factor"]], env.sim.kp_scale - 1)
  assert torch.allclose(priv[:, PRIV_SLICES["kd_factor"]], env.sim.kd_scale - 1)


def test_added_mass_acts_in_the_physics():
  e = make_env(domain_rand=dict_dr(added_mass=(0.0, 0.0), com_offset=(0.0, 0.0), kp_factor=(1.0, 1.0),
                                   kd_factor=(1.0, 1.0), friction=(1.0, 1.0), push_interval_s=0.0))
  e.added_mass = t(0.0, 4.0, 0.0, 4.0)
  e._apply_model_params()
  for _ in range(40):
    e.step(torch.zeros(N, 12))
  z = e.base_pos[:, 2]
  assert z[1] < z[0] - 0.003 and z[3] < z[2] - 0.003, f"the 4 kg payload should sink the trunk: {z.tolist()}"


def test_start_speed_moves_the_reset_robot_along_its_heading():
  from parkoursafe.envs.math_utils import yaw_of
  from parkoursafe.envs.parkour import ParkourTaskConfig

  e = make_env(parkour=ParkourTaskConfig(start_speed_range=(2.0, 2.0), joint_reset_noise=(0.0, 0.0)),
               domain_rand=dict_dr(push_interval_s=0.0))
  e.reset()
  rest = make_env(domain_rand=dict_dr(push_interval_s=0.0))
  rest.reset()  # start speeds draw from their own stream: the same worlds, only moving
  assert torch.equal(e.sim.world_terrain, rest.sim.world_terrain) and torch.equal(e.added_mass, rest.added_mass)
  assert torch.equal(e.sim.qpos, rest.sim.qpos) and (rest.sim.qvel == 0).all()
  yaw = yaw_of(e.sim.qpos[:, 3:7])
  heading = torch.stack((torch.cos(yaw), torch.sin(yaw)), dim=1)
  assert torch.allclose((e.sim.qvel[:, 0:2] * heading).sum(1), torch.full((N,), 2.0))
  start = e.base_pos[:, :2].clone()
  for _ in range(5):  # 0.1 s: the physics carries the given speed on (friction slows it, nothing reverses it)
    e.step(torch.zeros(N, 12))
  ahead = ((e.base_pos[:, :2] - start) * heading).sum(1)
  assert (ahead > 0.1).all(), ahead.tolist()
  with pytest.raises(ValueError, match="start_speed_range"):
    ParkourTaskConfig(start_speed_range=(2.0, 1.0))


def dict_dr(**kw):
  from parkoursafe.envs.parkour import DomainRandConfig

  return DomainRandConfig(**kw)


def test_waypoints_reach_timer_success_and_reset(env):
  env.reset()
  w = 0
  W = env.num_waypoints
  steps_needed = env._reach_steps + 1  # EP: more than reach_delay_s within reach_radius

  def teleport(xy):
    env.sim.qpos[w, 0:2] = xy
    env.sim.qvel[w, :] = 0.0

  wp0 = env.world_wps[w, 0].clone()
  for k in range(steps_needed):
    teleport(wp0)
    assert env.wp_idx[w] == 0
    env.step(torch.zeros(N, 12))
  assert env.wp_idx[w] == 1 and env.reach_timer[w] == 0
  assert torch.allclose(env.target_xy[w], env.world_wps[w, 1])
  # jump to the last waypoint: success ends the episode as a (bootstrapped) time-out
  env.wp_idx[w] = W - 1
  last = env.world_wps[w, W - 1].clone()
  for k in range(steps_needed):
    teleport(last)
    _, rew, done, extras = env.step(torch.zeros(N, 12))
    if done[w]:
      break
  assert k == steps_needed - 1 and done[w] and extras["time_outs"][w]
  end = extras["episode_end"]
  assert end["success"][w] and not end["fell"][w] and end["waypoint_fraction"][w] == 1.0
  assert env.wp_idx[w] == 0 and env.episode_length_buf[w] == 0, "the world was reset"
  assert not done[1:].any()


def test_terminations(env):
  env.reset()
  z0 = env.sim.qpos[:, 2].clone()
  env.sim.qpos[1, 2] = -0.3  # below the start surface by more than 0.25 m (in a pit)
  env._update_state()
  terminated, time_out = env._terminations()
  assert terminated.tolist() == [False, True, False, False] and not time_out.any()
  env.sim.qpos[1, 2] = z0[1]
  env.sim.qpos[2, 3:7] = torch.tensor([0.0, 1.0, 0.0, 0.0])  # upside down: roll = pi
  env._update_state()
  terminated, _ = env._terminations()
  assert terminated.tolist() == [False, False, True, False]
  env.reset()


def test_curriculum_promotes_and_demotes_on_reset(env):
  env.reset()
  env.curriculum.level = torch.tensor([0, 1, 0, 1])
  track = env.bank_track_length[env.sim.world_terrain]
  env.sim.qpos[0, 0] = env._start_xy[0, 0] + 0.9 * track[0]  # world 0 got past most of its track
  env._update_state()
  mask = torch.tensor([True, True, False, False])  # world 1 covered nothing: down
  env._sample_terrains(mask)
  assert env.curriculum.level.tolist() == [1, 0, 0, 1]
  env.reset()


def test_rollout_rewards_costs_and_logs(env):
  env.reset()
  gen = torch.Generator().manual_seed(0)
  logs = {}
  for _ in range(15):
    obs, rew, done, extras = env.step(0.3 * torch.randn(N, 12, generator=gen))
    assert torch.isfinite(rew).all() and (rew >= 0).all(), "EP clips the total reward at zero"
    assert (extras["cost"] == 0).all()
    logs.update(extras["log"])
    for v in obs.values():
      assert torch.isfinite(v).all()
  terms = env.reward_terms()
  assert set(terms) == set(P.TERMS) and all(v.shape == (N,) for v in terms.values())
  assert (terms["tracking_yaw"] > 0).all() and (terms["torques"] > 0).all()
  assert "/health/bad_worlds_total" in logs


def test_evaluate_teacher_counts_per_kind_and_level():
  task = NavTaskConfig(episode_length_s=0.3, timer_randomization_s=0.0, max_roll=1.5, max_pitch=1.5,
                       terminate_on_trunk_contact=False)
  e = make_env(task=task, curriculum=CurriculumConfig(enabled=False))
  res = evaluate_teacher(e, lambda obs: torch.zeros(N, 12), episodes=8)
  assert res["complete"] and res["episodes"] == 8 and res["episodes_per_world"] == 2
  per = [s for kind in res["by_terrain"].values() for s in kind.values()]
  assert sum(s["episodes"] for s in per) == 8
  assert set(res["by_terrain"]) <= {"flat", "hurdles"}
  assert all(lvl in (0, 1) for kind in res["by_terrain"].values() for lvl in kind)
  assert res["fall_rate"] == 0.0 and res["success_rate"] == 0.0  # standing still: time-outs
  assert 0.0 <= res["waypoint_fraction"] < 0.2
  lo, hi = res["fall_rate_ci95"]
  assert lo == 0.0 and 0.2 < hi < 0.5  # Wilson interval of 0 falls in 8 episodes: [0, 0.324]
  # every interval lies inside [0, 1] and holds its estimate (a normal interval on the waypoint
  # fraction ran past 100 % in a GPU evaluation)
  for s in [res, *per]:
    for k in ("waypoint_fraction", "fall_rate", "success_rate"):
      lo, hi = s[k + "_ci95"]
      assert 0.0 <= lo <= s[k] + 1e-12 and s[k] - 1e-12 <= hi <= 1.0


def test_state_dict_resumes_bit_exactly():
  a = make_env()
  gen = torch.Generator().manual_seed(0)
  acts = [0.5 * torch.randn(N, 12, generator=gen) for _ in range(24)]
  for x in acts[:8]:
    a.step(x)
  state = a.state_dict()
  out_a = [a.step(x) for x in acts[8:]]
  b = make_env()
  b.load_state_dict(state)
  out_b = [b.step(x) for x in acts[8:]]
  for (oa, ra, da, _), (ob, rb, db, _) in zip(out_a, out_b):
    for k in oa.keys():
      assert torch.equal(oa[k], ob[k]), k
    assert torch.equal(ra, rb) and torch.equal(da, db)
  assert torch.equal(a.curriculum.level, b.curriculum.level) and torch.equal(a.wp_idx, b.wp_idx)
  assert torch.equal(a._body_mass, b._body_mass)


def _max_foot_lift(clip_rad: float) -> list[float]:
  """Per leg, how high MuJoCo's kinematics of our A1 (trunk held, joint targets reached exactly, joint
  limits kept) lifts the foot over its height at the default pose, with thigh and calf offsets within
  +-clip_rad."""
  import itertools

  import mujoco
  import numpy as np

  from parkoursafe.robot.a1 import RobotConfig, build_a1_spec, default_joint_pos

  m = build_a1_spec(RobotConfig()).compile()
  d = mujoco.MjData(m)
  q0 = default_joint_pos(RobotConfig())
  lo, hi = m.jnt_range[1:, 0], m.jnt_range[1:, 1]
  feet = [m.body(f"{leg}_foot").id for leg in ("FR", "FL", "RR", "RL")]

  def foot_z(q):
    d.qpos[:] = 0.0
    d.qpos[3] = 1.0
    d.qpos[7:] = np.clip(q, lo, hi)
    mujoco.mj_kinematics(m, d)
    return d.xpos[feet, 2].copy()

  z0 = foot_z(q0)
  best = [0.0] * 4
  for leg in range(4):
    for dt, dc in itertools.product(np.linspace(-clip_rad, clip_rad, 25), repeat=2):
      q = q0.copy()
      q[3 * leg + 1] += dt
      q[3 * leg + 2] += dc
      best[leg] = max(best[leg], float(foot_z(q)[leg] - z0[leg]))
  return best


def test_parkour_action_clip_lets_a_foot_clear_ep_obstacles():
  # The teacher config's clip, in radians of joint offset, is Extreme Parkour's 1.2 and lifts every foot
  # by 0.3 m or more. The clip of 1.2 action units (0.3 rad) that the teachers shipped before 2026-12-18
  # trained with lifts a foot by 6 cm at most: they stalled in front of 6-10 cm hurdles.
  import yaml

  cfg = yaml.safe_load((ROOT / "configs" / "train_parkour_teacher.yaml").read_text())["env"]
  clip_rad = cfg["parkour"]["clip_actions"] * cfg["sim"]["pd"]["action_scale"]
  assert clip_rad == pytest.approx(1.2)
  assert min(_max_foot_lift(clip_rad)) > 0.29
  assert max(_max_foot_lift(1.2 * 0.25)) < 0.065


# ----------------------------------------------------------------------------- issue 28: Extreme Parkour's recipe
def test_ep_curriculum_rule_by_hand():
  from parkoursafe.envs.curriculum import command_promotion, curriculum_moves

  # v = 0.5 m/s, T = 20 s: 10 m asked; EP: up above 8 m, down below 4 m
  up, down = command_promotion(t(8.1, 7.9, 4.1, 3.9), t(10.0, 10.0, 10.0, 10.0), 0.8, 0.4)
  assert up.tolist() == [True, False, False, False] and down.tolist() == [False, False, False, True]
  ep = CurriculumConfig()
  assert (ep.rule, ep.max_init_level, ep.promote_fraction, ep.demote_fraction) == ("command", 5, 0.8, 0.4)
  # an 8 m track: 0.8 m/s x 20 s = 16 m asked is capped at 8 m (up above 6.4 m, down below 3.2 m); 0.3 m/s
  # asks for 6 m (up above 4.8 m, down below 2.4 m)
  progress, track, speed = t(6.5, 6.3, 3.1, 4.9, 2.3), t(8.0, 8.0, 8.0, 8.0, 8.0), t(0.8, 0.8, 0.8, 0.3, 0.3)
  up, down = curriculum_moves(ep, progress, track, speed, 20.0)
  assert up.tolist() == [True, False, False, True, False] and down.tolist() == [False, False, True, False, True]
  uncapped = dataclasses.replace(ep, cap_at_track=False)  # 16 m asked: 6.5 m neither promotes nor demotes
  up, down = curriculum_moves(uncapped, progress, track, speed, 20.0)
  assert up.tolist() == [False, False, False, True, False] and down.tolist() == [False, True, True, False, True]
  # the rule before issue 28: up past 0.8 x track (6.4 m) whatever the speed, down below 0.5 x min(v T, track)
  old = CurriculumConfig(rule="track", max_init_level=3, demote_fraction=0.5)
  up, down = curriculum_moves(old, progress, track, speed, 20.0)
  assert up.tolist() == [True, False, False, False, False] and down.tolist() == [False, False, True, False, True]


def test_ep_initial_levels_are_0_to_5():
  c = TerrainCurriculum(CurriculumConfig(), 1, 10, 1, 4000, "cpu", torch.Generator().manual_seed(0))
  assert int(c.level.min()) == 0 and int(c.level.max()) == 5


def _box_frame(n=1, x=3.0, half=(0.2, 0.4, 0.15), quat=None):
  pos = torch.tensor([[[x, 0.0, half[2]]]]).expand(n, 1, 3)
  rot = torch.eye(3).expand(n, 1, 3, 3) if quat is None else quat
  return pos, rot, torch.tensor([[half]]).expand(n, 1, 3), torch.ones(n, 1, dtype=torch.bool)


def test_box_edge_feet_against_hand_placed_feet():
  # a 0.4 m long (x), 0.8 m wide, 0.3 m high box centred at x = 3: its x-faces at 2.8 and 3.2 m
  pos, rot, half, edge = _box_frame()
  feet = torch.tensor([[[2.8 - 0.10, 0.0, 0.02],   # on the ground 10 cm short of the riser: EP flags it
                        [2.8 - 0.15, 0.0, 0.02],   # 15 cm short: not (EP: 12.5 cm)
                        [2.8 + 0.02, 0.3, 0.32],   # on the top 2 cm past the front edge: flagged
                        [3.0, 0.0, 0.32]]])        # mid top: not
  at = P.box_edge_feet(feet, pos, rot, half, edge, outside=0.125, inside=0.025)
  assert at.tolist() == [[True, False, True, False]]
  back = torch.tensor([[[3.2 + 0.12, 0.0, 0.02], [3.2 - 0.03, 0.0, 0.32], [3.2 + 0.05, 0.5, 0.02], [3.2, -0.39, 0.3]]])
  # behind the back face (12 cm: flagged), 3 cm onto the top (not), beside the box (|y| 0.5 > 0.4: not; EP
  # has x-edges only), the back edge's corner (flagged)
  assert P.box_edge_feet(back, pos, rot, half, edge, 0.125, 0.025).tolist() == [[True, False, False, True]]
  assert not P.box_edge_feet(feet, pos, rot, half, torch.zeros_like(edge), 0.125, 0.025).any()  # no real edge
  # the same box turned 90 degrees about z: its x-faces now face y
  c = math.cos(math.pi / 4)
  from parkoursafe.terrain.boxes import quat_to_mat

  turned = torch.tensor(quat_to_mat([c, 0.0, 0.0, c]), dtype=torch.float32)[None, None]
  side = torch.tensor([[[3.0, 0.2 + 0.1, 0.02], [3.0, 0.0, 0.32], [3.0 - 0.3, 0.0, 0.02], [3.0, -0.2 - 0.1, 0.02]]])
  assert P.box_edge_feet(side, pos, turned, half, edge, 0.125, 0.025).tolist() == [[True, False, False, True]]
  # counting: feet in contact only, and only where the gate (level > 3) is on
  contact = torch.tensor([[True, True, False, True]])
  assert P.count_edge_feet(at, contact).item() == 1.0
  assert P.count_edge_feet(at, contact, gate=torch.tensor([False])).item() == 0.0


def test_box_edge_band_against_the_old_scan_grid_on_a_box_top():
  """On a 0.4 m box top the old 15 cm scan-grid test flagged most of the top; the geometric band flags
  2.5 cm at each x-edge: 12.5 % of a 0.4 m top."""
  pos, rot, half, edge = _box_frame()
  xs = torch.linspace(2.8 + 1e-3, 3.2 - 1e-3, 400)
  feet = torch.stack([xs, torch.zeros_like(xs), torch.full_like(xs, 0.32)], dim=1)[None].reshape(1, 400, 3)
  at = P.box_edge_feet(feet, pos.expand(1, 1, 3), rot, half, edge, 0.125, 0.025)
  assert at.float().mean().item() == pytest.approx(0.05 / 0.4, abs=0.01)


def test_env_feet_at_box_edge_uses_its_worlds_boxes(env):
  """The env's geometric term on a hurdle world: feet placed by hand at the first hurdle's riser."""
  env.reset()
  hurdle = env.bank.kind_index("hurdles")
  w = int(torch.nonzero(env.bank_kind[env.sim.world_terrain] == hurdle)[0])
  tid = int(env.sim.world_terrain[w])
  k = int(np.argmax(env.bank.active[tid]))
  x0 = float(env.bank.pos[tid, k, 0] - env.bank.half[tid, k, 0])  # the front face
  feet = env.sim.xpos[w, env.foot_body_ids].clone()
  env.sim.xpos[w, env.foot_body_ids] = torch.tensor([[x0 - 0.1, 0.0, 0.02], [x0 - 0.5, 0.0, 0.02],
                                                     [x0 + 0.01, 0.2, 0.2], [x0 - 0.2, 0.1, 0.02]])
  at = env.feet_at_box_edge()
  env.sim.xpos[w, env.foot_body_ids] = feet
  assert at[w].tolist() == [True, False, True, False]
  flat = torch.nonzero(env.bank_is_flat[env.sim.world_terrain]).flatten()
  assert not at[flat].any()  # no boxes, no edges
  env.reset()


def test_reward_gating_off_flat_ground(env):
  """EP: lin_vel_z x 0.5 and orientation x 0 on every terrain but flat ground."""
  env.reset()
  for _ in range(3):
    env.step(0.5 * torch.ones(N, 12))
  terms = env.reward_terms()
  flat = env.bank_is_flat[env.sim.world_terrain]
  assert flat.any() and (~flat).any()
  raw_z, raw_o = P.lin_vel_z(env.base_lin_vel[:, 2]), P.orientation(env.projected_gravity)
  assert torch.allclose(terms["lin_vel_z"], torch.where(flat, raw_z, 0.5 * raw_z))
  assert torch.allclose(terms["orientation"], torch.where(flat, raw_o, torch.zeros_like(raw_o)))
  assert (raw_o[~flat] > 0).all()
  env.reset()


def test_ep_command_defaults_and_resampling():
  p = ParkourTaskConfig()
  assert (p.speed_range, p.speed_resample_s, p.joint_reset_noise) == ((0.3, 0.8), 6.0, (0.0, 0.9))
  e = make_env(parkour=ParkourTaskConfig(joint_reset_noise=(0.0, 0.0), speed_resample_s=0.1),  # every 5 steps
               domain_rand=dict_dr(push_interval_s=0.0))
  e.reset()
  seen = [e.cmd_speed.clone()]
  for _ in range(10):
    e.step(torch.zeros(N, 12))
    seen.append(e.cmd_speed.clone())
  for k in range(1, 11):  # steps 1-4 keep the reset's command, step 5 and 10 draw new ones
    assert torch.equal(seen[k], seen[k - 1]) == (k % 5 != 0), k
  s = torch.stack(seen)
  assert (s >= 0.3).all() and (s <= 0.8).all()


def test_ep_joint_reset_noise_inside_the_joint_ranges():
  from parkoursafe.robot.a1 import a1_limits

  e = make_env(parkour=ParkourTaskConfig(), domain_rand=dict_dr(push_interval_s=0.0))
  lim = a1_limits()
  lo, hi = torch.tensor(lim.q_lower, dtype=torch.float32), torch.tensor(lim.q_upper, dtype=torch.float32)
  offsets = []
  for _ in range(3):
    e.reset()
    q = e.sim.joint_pos.clone()
    assert (q >= lo - 1e-5).all() and (q <= hi + 1e-5).all()
    # U(0, 0.9) above the default pose, or at the upper joint limit where the draw went past it
    d = q - e.q_default
    assert (d >= -1e-5).all() and (d <= 0.9 + 1e-5).all()
    offsets.append(d)
  d = torch.stack(offsets)
  assert d.std() > 0.1 and (d > 0.45).any()
  calf = [2, 5, 8, 11]  # default -1.5 rad; the A1's calves stop at about -0.92 rad
  assert torch.allclose(d[:, :, calf].max(), hi[calf].max() - e.q_default[calf].max(), atol=1e-4)
  for _ in range(5):
    obs, rew, *_ = e.step(torch.zeros(N, 12))
    assert torch.isfinite(rew).all() and all(torch.isfinite(v).all() for v in obs.values())


def test_random_initial_episode_timers(env):
  env.reset()
  env.randomize_episode_timers()
  k = env.episode_length_buf
  assert (k >= 0).all() and (k < env.max_episode_length).all() and len(set(k.tolist())) > 1
  assert torch.allclose(env.time_left, env.task.episode_length_s - k.float() * env.dt)
  env.reset()  # a reset (evaluation's first call) starts every episode from zero again
  assert (env.episode_length_buf == 0).all() and torch.allclose(env.time_left, torch.full((N,), 20.0))


def test_ep_heading_refresh_and_history_without_heading():
  from parkoursafe.envs.parkour import ParkourObsConfig

  e = make_env(obs=ParkourObsConfig(heading_update_every=5, scan_update_every=5, history_zero_heading=True),
               domain_rand=dict_dr(push_interval_s=0.0))
  e.reset()
  yaw = PROPRIO_SLICES["delta_yaw"]
  gen = torch.Generator().manual_seed(1)
  seen, fresh, scans = [], [], []
  for _ in range(11):
    obs, *_ = e.step(0.8 * torch.randn(N, 12, generator=gen))
    seen.append(obs["proprio"][:, yaw].clone())
    fresh.append(e.delta_yaw.clone())
    scans.append(obs["scan"].clone())
  counters = [e._obs_counter - 11 + i for i in range(11)]  # the counter each step's observation saw
  for i in range(1, 11):
    if counters[i] % 5 == 0:
      assert torch.allclose(seen[i][:, 0], fresh[i])
    else:
      assert torch.equal(seen[i], seen[i - 1]) and torch.equal(scans[i], scans[i - 1])
  hist = obs["history"].reshape(N, 10, NUM_PROPRIO)
  assert (hist[:, :, yaw.start:PROPRIO_SLICES["delta_next_yaw"].stop] == 0).all()
  assert (hist[:, -1, PROPRIO_SLICES["joint_pos"]] != 0).any()  # the rest of the history is kept


def test_waypoint_pass_advances_past_a_missed_waypoint():
  # a base 0.5 m beside the track (beyond reach_radius) that has passed waypoint 0 moves on to waypoint 1 with
  # waypoint_pass, and keeps waypoint 0 as its target without it; the goal is never passed, only reached
  import dataclasses

  from parkoursafe.envs.parkour import ParkourEnv, ParkourEnvConfig, ParkourTaskConfig
  from parkoursafe.terrain.config import TerrainBankConfig, TerrainConfig

  terrain = TerrainBankConfig(kinds=("flat",), num_levels=1, num_variants=1, seed=0, terrain=TerrainConfig(max_boxes=2))
  out = {}
  for flag in (False, True):
    env = ParkourEnv(ParkourEnvConfig(num_envs=2, terrain=terrain, parkour=ParkourTaskConfig(waypoint_pass=flag)),
                     device="cpu")
    env.reset()
    wps = env.world_wps[0]
    x = float((wps[0, 0] + wps[1, 0]) / 2)  # between waypoints 0 and 1, 0.5 m to the side
    env.sim.qpos[:, 0], env.sim.qpos[:, 1] = x, 0.5
    env.sim.forward()
    env.step(torch.zeros(2, 12))
    out[flag] = env.wp_idx.tolist()
  assert out[False] == [0, 0] and out[True] == [1, 1]
