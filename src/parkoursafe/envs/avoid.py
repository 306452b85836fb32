"""The avoid task (paper Sec. III-A): reach the goal past the obstacles without touching them.

Observations (actor "policy"): base angular velocity, gravity in the base frame, joint
positions (minus the default pose) and velocities, the last action, the goal in the base yaw
frame, the goal-heading error, the remaining time, and the 2-D ray fan, log-encoded once.
The critic ("critic") also gets the base linear velocity, base height and foot contacts.
`ray_source` selects where the actor's rays come from: the simulator's exact ray fan
("privileged") or a callable `depth_to_rays(env) -> (N, 11)` encoded rays, typically a Depth2Ray
network run on the depth camera ("depth"). With ``obs.use_depth`` the env owns a DepthCamera
(``env.depth_camera``, refreshed at its rate, reset with the worlds) and the observations have a
group "depth": (N, H, W) normalised frames as the camera delivers them; ``env.depth_refreshed``
tells whether this step's update rendered a new frame (python bool; reset worlds always get one).
The 57-D actor observation is built by `avoid_policy_observation`, shared with ParkourEnv.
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
from parkoursafe.sensors import ContactSensor, ContactSensorConfig, DepthCamera, DepthCameraConfig, RayFan, RayFanConfig
from parkoursafe.sensors.contacts import COLLISION_GROUPS
from parkoursafe.sim.config import SimConfig
from parkoursafe.terrain.config import TerrainBankConfig


@dataclasses.dataclass(frozen=True)
class AvoidObsConfig:
  ang_vel_scale: float = bounded(0.25, 0.0, None)
  joint_vel_scale: float = bounded(0.05, 0.0, None)
  goal_scale: float = bounded(0.2, 0.0, None)
  clip: float = bounded(100.0, 0.0, None)
  ray_source: str = choice("privileged", ("privileged", "depth"))
  use_depth: bool = False  # own a depth camera and add the obs group "depth" (needed by ray_source: depth)
  # the episode length the "time left / T" input is scaled by: 0 = this env's own. An env with longer
  # episodes than the avoid policy trained on (ParkourEnv, 20 s vs 9 s) sets the training length, and
  # the input reads min(time left, T) / T, the range the policy saw
  time_horizon_s: float = bounded(0.0, 0.0, None)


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
  depth: DepthCameraConfig = dataclasses.field(default_factory=DepthCameraConfig)  # used when obs.use_depth
  obs: AvoidObsConfig = dataclasses.field(default_factory=AvoidObsConfig)


AVOID_OBS_DIM = 3 + 3 + 12 + 12 + 12 + 2 + 1 + 1  # + the ray fan (11 by default): 57

# AvoidEnv.term_sums: one column per weighted reward term (TASK_TERMS + REG_TERMS), then these
PROGRESS_COL, COST_COL, COLLISION_COL = -3, -2, -1
# AvoidEnv.cost_sources: this step's contact flags behind the cost, one column each
COST_SOURCES = (*COLLISION_GROUPS, "foot_side")


def avoid_policy_observation(env, rays_encoded: torch.Tensor, cfg: AvoidObsConfig | None = None) -> torch.Tensor:
  """The avoid policy's actor observation (N, 46 + R), the one layout every env feeds it:
  ang_vel*s (3) | gravity in the base frame (3) | q - q_default (12) | qd*s (12) | last action (12) |
  goal in the base yaw frame * goal_scale (2) | goal-heading error (1) | time left / T (1) | rays (R),
  clipped to +-clip. `env` is a NavigationEnv with `q_default` (AvoidEnv, ParkourEnv: their goal is the
  track's final waypoint); `cfg` defaults to AvoidObsConfig() (the scales the avoid policy trains with)."""
  o = cfg or AvoidObsConfig()
  proprio = torch.cat([
    env.base_ang_vel * o.ang_vel_scale,
    env.projected_gravity,
    env.sim.joint_pos - env.q_default,
    env.sim.joint_vel * o.joint_vel_scale,
    env.actions,
  ], dim=1)
  goal = torch.cat([
    env.goal_in_base * o.goal_scale,
    env.heading_error[:, None],
    _time_left_fraction(env, o)[:, None],
  ], dim=1)
  return torch.clamp(torch.cat([proprio, goal, rays_encoded], dim=1), -o.clip, o.clip)


def _time_left_fraction(env, o: AvoidObsConfig) -> torch.Tensor:
  """time left / T with T = the env's episode length, or min(time left, T) / T for a set horizon."""
  if o.time_horizon_s <= 0.0:
    return env.time_left / env.task.episode_length_s
  return torch.clamp(env.time_left, max=o.time_horizon_s) / o.time_horizon_s


_DEPTH_STATE = ("ring", "image_wp", "ring_far", "image_far_wp", "pitch_wp", "reset_count", "frame_count")


def depth_camera_state(camera: DepthCamera) -> dict:
  """Everything a DepthCamera carries between steps (for exact resume)."""
  import warp as wp

  return {"steps": int(camera.steps), **{k: wp.to_torch(getattr(camera, k)).clone() for k in _DEPTH_STATE}}


def load_depth_camera_state(camera: DepthCamera, state: dict) -> None:
  import warp as wp

  for k in _DEPTH_STATE:
    dst = wp.to_torch(getattr(camera, k))
    if tuple(state[k].shape) != tuple(dst.shape):
      raise ValueError(f"depth camera state '{k}' has shape {tuple(state[k].shape)}, expected {tuple(dst.shape)}")
    dst.copy_(state[k])
  camera.steps = int(state["steps"])


class AvoidEnv(NavigationEnv):
  def __init__(self, cfg: AvoidEnvConfig, device: str = "auto", depth_to_rays=None):
    self.env_cfg = cfg
    self._depth_to_rays = depth_to_rays
    self._sensors_ready = False
    self.depth_camera: DepthCamera | None = None
    self.depth_refreshed = False
    self._camera_due = False  # set by step(): the camera updates once per step, after the physics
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
    self.term_sums = torch.zeros(self.num_envs, len(R.TASK_TERMS + R.REG_TERMS) - PROGRESS_COL, device=self.device)
    self.cost_sources = torch.zeros(self.num_envs, len(COST_SOURCES), dtype=torch.bool, device=self.device)
    if self.env_cfg.obs.use_depth:
      self.depth_camera = DepthCamera(self.sim, self.env_cfg.depth)  # its constructor renders every world
    elif self.env_cfg.obs.ray_source == "depth":
      raise ValueError("obs.ray_source=depth needs obs.use_depth: true (the depth camera)")
    self._sensors_ready = True

  def _after_physics(self) -> None:
    self._ensure_sensors()
    self.rays.update()
    self.contacts.update()
    if self._camera_due:  # not again after the resets inside a step (reset() renders those worlds)
      self._camera_due = False
      self.depth_refreshed = self.depth_camera.update() if self.depth_camera is not None else False

  def step(self, actions: torch.Tensor):
    self._camera_due = True
    return super().step(actions)

  def trunk_contact(self) -> torch.Tensor:
    self._ensure_sensors()
    return self.contacts.trunk_contact

  def _on_reset(self, mask: torch.Tensor) -> None:
    if self._sensors_ready:
      self.term_sums.masked_fill_(mask[:, None], 0.0)
    if self.depth_camera is not None:  # the simulator has reset these worlds: fresh frames in every latency slot
      self.depth_camera.reset(mask)

  def _episode_end_extra(self) -> dict:
    return {"cost": self.term_sums[:, COST_COL].clone(), "collided": self.term_sums[:, COLLISION_COL] > 0}

  def _extra_state(self) -> dict:
    self._ensure_sensors()
    out = {"term_sums": self.term_sums.clone()}
    if self.depth_camera is not None:
      out["depth_camera"] = depth_camera_state(self.depth_camera)
    return out

  def _load_extra_state(self, state: dict) -> None:
    sums = state["term_sums"].to(self.device)
    if sums.shape[1] == self.term_sums.shape[1] - 1:  # saved before the goal-progress column existed
      sums = torch.cat([sums[:, :COST_COL], torch.zeros_like(sums[:, :1]), sums[:, COST_COL:]], dim=1)
    if sums.shape != self.term_sums.shape:
      raise ValueError(f"env state term_sums has shape {tuple(sums.shape)}, expected {tuple(self.term_sums.shape)}")
    self.term_sums.copy_(sums)
    if self.depth_camera is not None:
      if "depth_camera" not in state:
        raise ValueError("env state has no depth camera state but this env has obs.use_depth on")
      load_depth_camera_state(self.depth_camera, state["depth_camera"])

  # ------------------------------------------------------------------ observations
  def _observations(self):
    self._ensure_sensors()
    o = self.env_cfg.obs
    if o.ray_source == "depth":
      if self._depth_to_rays is None:
        raise ValueError("obs.ray_source=depth needs a depth_to_rays callable (a trained Depth2Ray model)")
      rays = self._depth_to_rays(self)
    else:
      rays = self.rays.encoded
    policy = avoid_policy_observation(self, rays, o)
    critic = torch.cat([
      policy,
      self.base_lin_vel * 2.0,
      (self.base_pos[:, 2] - self.bank_ground_z[self.sim.world_terrain])[:, None],
      self.contacts.foot_contact.float(),
    ], dim=1)
    groups = dict(policy=policy, critic=torch.clamp(critic, -o.clip, o.clip))
    if self.depth_camera is not None:
      groups["depth"] = self.depth_camera.image.clone()  # the camera overwrites its buffer in place
      if self.depth_camera.image_far is not None:
        groups["depth_far"] = self.depth_camera.image_far.clone()  # depth.far_view: Depth2Ray's range
    return self._obs_dict(**groups)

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
      "agile": R.agile_reward(self.base_lin_vel[:, 0], correct, self.d_goal, c.v_max, c.sigma_tight,
                                c.agile_cap),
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
    progress = R.goal_progress(self.prev_d_goal, self.d_goal)
    rew = R.step_reward(terms, c, self.dt, terminated, progress)
    c_col = R.collision_cost(self.contacts.body_collision)
    cost = R.total_cost(c_col, R.feet_collision_cost(self.contacts.foot_side_contact),
                        R.termination_cost(terminated, time_out))
    # this step's contacts by source (COST_SOURCES), read before the resets re-sense the ended worlds
    groups = len(COLLISION_GROUPS)
    self.cost_sources[:, :groups] = self.contacts.body_collision  # in place: the buffer of _ensure_sensors
    torch.any(self.contacts.foot_side_contact, dim=1, out=self.cost_sources[:, groups])
    names = R.TASK_TERMS + R.REG_TERMS
    step_terms = torch.stack([getattr(c, f"w_{n}") * terms[n] * scale for n in names]
                             + [c.w_goal_progress * progress, cost, c_col], dim=1)  # PROGRESS_COL, COST_COL, COLLISION_COL
    self.term_sums += step_terms
    done = terminated | time_out
    log = {}
    if bool(done.any()):
      sums_done = self.term_sums[done]
      ended = sums_done.mean(dim=0)
      log = {f"/episode/rew_{n}": ended[i] for i, n in enumerate(names)}
      if c.w_goal_progress > 0.0:
        log["/episode/rew_goal_progress"] = ended[PROGRESS_COL]
      log["/episode/cost"] = ended[COST_COL]
      log["/episode/reached_goal"] = (self.d_goal[done] < self.task.goal_reached_radius).float().mean()
      log["/episode/collided"] = sums_done[:, COLLISION_COL].gt(0).float().mean()
    log["/health/bad_worlds_total"] = self.sim.bad_counts.sum().float()
    return rew, cost, log
