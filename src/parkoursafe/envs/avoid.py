"""The avoid task (paper Sec. III-A): reach the goal past the obstacles without touching them.

Observations (actor "policy"): base angular velocity, gravity in the base frame, joint
positions (minus the default pose) and velocities, the last action, the goal in the base yaw
frame, the goal-heading error, the remaining time, and the 2-D ray fan, log-encoded once.
The critic ("critic") also gets the base linear velocity, base height and foot contacts.
`ray_source` selects where the actor's rays come from: the simulator's exact ray fan
("privileged") or a Depth2Ray network run on the depth camera ("depth", student issue).
Reward: Eq. 10-15; cost: Eq. 16 (per step, in `extras["cost"]`).
"""

from __future__ import annotations

import dataclasses
import math

import torch

from parkoursafe.config import bounded, choice
from parkoursafe.envs import rewards as R
from parkoursafe.envs.nav import NavigationEnv, NavTaskConfig
from parkoursafe.robot.a1 import RobotConfig, default_joint_pos
from parkoursafe.sensors import ContactSensor, ContactSensorConfig, RayFan, RayFanConfig
from parkoursafe.sim.config import SimConfig
from parkoursafe.terrain.config import TerrainBankConfig


@dataclasses.dataclass(frozen=True)
class AvoidObsConfig:
  ang_vel_scale: float = bounded(0.25, 0.0, None)
  joint_vel_scale: float = bounded(0.05, 0.0, None)
  goal_scale: float = bounded(0.2, 0.0, None)
  clip: float = bounded(100.0, 0.0, None)
  ray_source: str = choice("privileged", ("privileged", "depth"))


@dataclasses.dataclass(frozen=True)
class AvoidEnvConfig:
  num_envs: int = bounded(4096, 1, None)
  seed: int = bounded(0, 0, None)
  sim: SimConfig = dataclasses.field(default_factory=SimConfig)
  terrain: TerrainBankConfig = dataclasses.field(
    default_factory=lambda: TerrainBankConfig(kinds=("obstacle_track",), num_levels=1, num_variants=64))
  task: NavTaskConfig = dataclasses.field(default_factory=NavTaskConfig)
  reward: R.AvoidRewardConfig = dataclasses.field(default_factory=R.AvoidRewardConfig)
  rays: RayFanConfig = dataclasses.field(default_factory=RayFanConfig)
  contacts: ContactSensorConfig = dataclasses.field(default_factory=ContactSensorConfig)
  obs: AvoidObsConfig = dataclasses.field(default_factory=AvoidObsConfig)


class AvoidEnv(NavigationEnv):
  def __init__(self, cfg: AvoidEnvConfig, device: str = "auto", depth_to_rays=None):
    self.env_cfg = cfg
    self._depth_to_rays = depth_to_rays
    self._sensors_ready = False
    super().__init__(cfg.sim, cfg.terrain, cfg.task, cfg.num_envs, device=device, seed=cfg.seed)
    self.cfg["env"] = dataclasses.asdict(cfg)

  # sensors are created lazily: the base constructor resets and observes before we could
  def _ensure_sensors(self) -> None:
    if self._sensors_ready:
      return
    self.rays = RayFan(self.sim, self.env_cfg.rays)
    self.contacts = ContactSensor(self.sim, self.env_cfg.contacts)
    rc = RobotConfig() if self.env_cfg.sim is None else self.env_cfg.sim.robot
    self.q_default = torch.tensor(default_joint_pos(rc), dtype=torch.float32, device=self.device)
    lim = self.sim.limits
    as_t = lambda x: torch.tensor(x, dtype=torch.float32, device=self.device)  # noqa: E731
    self.q_lower, self.q_upper, self.qd_lim, self.tau_lim = map(as_t, (lim.q_lower, lim.q_upper, lim.qd_max, lim.tau_max))
    self.term_sums = torch.zeros(self.num_envs, len(R.TASK_TERMS + R.REG_TERMS) + 2, device=self.device)
    self._sensors_ready = True

  def _after_physics(self) -> None:
    self._ensure_sensors()
    self.rays.update()
    self.contacts.update()

  def trunk_contact(self) -> torch.Tensor:
    self._ensure_sensors()
    return self.contacts.trunk_contact

  def _on_reset(self, mask: torch.Tensor) -> None:
    if self._sensors_ready:
      self.term_sums.masked_fill_(mask[:, None], 0.0)

  def _episode_end_extra(self) -> dict:
    return {"cost": self.term_sums[:, -2].clone(), "collided": self.term_sums[:, -1] > 0}

  def _extra_state(self) -> dict:
    self._ensure_sensors()
    return {"term_sums": self.term_sums.clone()}

  def _load_extra_state(self, state: dict) -> None:
    self.term_sums.copy_(state["term_sums"])

  # ------------------------------------------------------------------ observations
  def _observations(self):
    self._ensure_sensors()
    o = self.env_cfg.obs
    t = self.task
    if o.ray_source == "depth":
      if self._depth_to_rays is None:
        raise ValueError("obs.ray_source=depth needs a depth_to_rays callable (a trained Depth2Ray model)")
      rays = self._depth_to_rays(self)
    else:
      rays = self.rays.encoded
    proprio = torch.cat([
      self.base_ang_vel * o.ang_vel_scale,
      self.projected_gravity,
      self.sim.joint_pos - self.q_default,
      self.sim.joint_vel * o.joint_vel_scale,
      self.actions,
    ], dim=1)
    goal = torch.cat([
      self.goal_in_base * o.goal_scale,
      self.heading_error[:, None],
      (self.time_left / t.episode_length_s)[:, None],
    ], dim=1)
    policy = torch.clamp(torch.cat([proprio, goal, rays], dim=1), -o.clip, o.clip)
    critic = torch.cat([
      policy,
      self.base_lin_vel * 2.0,
      (self.base_pos[:, 2] - self.bank_ground_z[self.sim.world_terrain])[:, None],
      self.contacts.foot_contact.float(),
    ], dim=1)
    return self._obs_dict(policy=policy, critic=torch.clamp(critic, -o.clip, o.clip))

  # ------------------------------------------------------------------ reward and cost
  def reward_terms(self) -> dict[str, torch.Tensor]:
    c = self.env_cfg.reward
    sim = self.sim
    correct = R.correct_direction(self.goal_direction_error, math.radians(c.correct_direction_deg))
    near = c.sigma_soft if c.heading_only_near_goal else None
    planar = torch.linalg.norm(self.base_lin_vel[:, :2], dim=1)
    return {
      "pos_soft": R.pos_soft_reward(self.d_goal, self.time_left, c.sigma_soft, c.window_soft),
      "pos_tight": R.pos_tight_reward(self.d_goal, self.time_left, c.sigma_tight, c.window_tight),
      "heading": R.heading_reward(self.heading_error, self.d_goal, self.time_left, c.sigma_heading, c.window_soft, near),
      "stand": R.stand_reward(sim.joint_pos, self.q_default, self.d_goal, self.time_left, c.sigma_tight, c.window_stand),
      "agile": R.agile_reward(self.base_lin_vel[:, 0], correct, self.d_goal, c.v_max, c.sigma_tight),
      "stall": R.stall_reward(planar, self.base_ang_vel[:, 2], correct, self.d_goal, c.sigma_soft,
                              c.static_lin_vel, c.static_yaw_rate),
      "lin_vel_z": R.lin_vel_z_sq(self.base_lin_vel[:, 2]),
      "ang_vel_xy": R.ang_vel_xy_sq(self.base_ang_vel),
      "gravity_xy": R.gravity_xy_sq(self.projected_gravity),
      "torque": R.torque_sq(sim.torques),
      "torque_limit": R.torque_limit_excess(sim.torques, self.tau_lim, c.torque_soft),
      "joint_vel": R.joint_vel_sq(sim.joint_vel),
      "joint_vel_limit": R.joint_vel_limit_excess(sim.joint_vel, self.qd_lim, c.joint_vel_soft),
      "joint_pos_limit": R.joint_pos_limit_excess(sim.joint_pos, self.q_lower, self.q_upper, c.joint_pos_soft),
      "joint_acc": R.joint_acc_sq(sim.joint_vel, self.prev_joint_vel, self.dt),
      "action_acc": R.action_acc_sq(self.actions, self.prev_actions, self.dt),
      "fly": R.fly(self.contacts.foot_contact, self.episode_time, c.fly_grace_s),
    }

  def _reward_and_cost(self, terminated, time_out):
    c = self.env_cfg.reward
    terms = self.reward_terms()
    scale = self.dt if c.scale_by_dt else 1.0
    rew = R.total_reward(terms, c) * scale
    c_col = R.collision_cost(self.contacts.body_collision)
    cost = R.total_cost(c_col, R.feet_collision_cost(self.contacts.foot_side_contact),
                        R.termination_cost(terminated, time_out))
    names = R.TASK_TERMS + R.REG_TERMS
    step_terms = torch.stack([getattr(c, f"w_{n}") * terms[n] * scale for n in names] + [cost, c_col], dim=1)
    self.term_sums += step_terms
    done = terminated | time_out
    log = {}
    if bool(done.any()):
      ended = self.term_sums[done].mean(dim=0)
      log = {f"/episode/rew_{n}": ended[i] for i, n in enumerate(names)}
      log["/episode/cost"] = ended[-2]
      log["/episode/reached_goal"] = (self.d_goal[done] < self.task.goal_reached_radius).float().mean()
      log["/episode/collided"] = self.term_sums[done][:, -1].gt(0).float().mean()
    log["/health/bad_worlds_total"] = self.sim.bad_counts.sum().float()
    return rew, cost, log
