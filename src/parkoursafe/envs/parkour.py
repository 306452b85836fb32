"""The parkour teacher task (paper Sec. III-B, phase 1; Extreme Parkour, Cheng et al. 2023).

Each world runs a track of W waypoints (the terrain bank's ``waypoints``, the last one is the
goal) over a curriculum terrain (flat, hurdles, gaps, steps, tilted stones, obstacle tracks at
climbable heights). A waypoint counts as reached once the base has spent more than
``reach_delay_s`` within ``reach_radius`` (0.2 m) of it (Extreme Parkour's reach timer), or (with
``parkour.waypoint_pass``) once the base has passed it; then the next one becomes the target. Reaching the last waypoint is a success and ends the episode.
The heading is given as the yaw errors to the current and the next waypoint. Terrain difficulty
follows a per-world curriculum (`parkoursafe.envs.curriculum`). Trunk mass and COM, friction and
motor strength (Kp/Kd factors per joint) are randomised per world at every reset, and the robot
is pushed every ``push_interval_s``.

Observation groups (all flat (N, D) float tensors):

  proprio (53)   Extreme Parkour's proprioception, same layout (`PROPRIO_LAYOUT`):
                 ang_vel*0.25 (3) | roll, pitch (2) | 0 (1, EP's zeroed yaw slot) | delta_yaw (1) |
                 delta_next_yaw (1) | 0, 0 (2, EP's zeroed planar command) | commanded speed (1) |
                 parkour-terrain flag (1) | flat-terrain flag (1) | q - q_default (12) |
                 qd*0.05 (12) | last action (12) | filtered foot contacts - 0.5 (4)
  scan (132)     12 x 11 scan dots as Extreme Parkour feeds them: clip(base_z - 0.3 - hit_z, -1, 1)
  priv (29)      `PRIV_LAYOUT`: added trunk mass (kg) | trunk COM offset (3, m) | friction |
                 Kp factor - 1 (12) | Kd factor - 1 (12)
  history (530)  the 10 previous proprio vectors, oldest first (a per-world ring buffer, filled
                 with the current proprio at reset), flattened
  lin_vel (3)    base linear velocity (base frame) * 2: critic only (EP's "priv_explicit")
  goal_direction (1) the angle from the base heading to the episode's goal (rad, wrapped): what the
                 avoid policy knows of the goal (odometry and the goal), for a student that heads for it

Optional sensors (off by default; the student, the selector and the evaluation turn them on):

  depth (H, W)   with ``obs.use_depth``: the DepthCamera's delivered frames (``env.depth_camera``,
                 cfg ``depth``), normalised to [-0.5, 0.5], refreshed every ``depth.update_every``
                 steps with ``depth.latency`` refreshes of delay; reset worlds get a fresh frame.
                 ``env.depth_refreshed`` (python bool) tells whether this step's update rendered.
  depth_fresh (N,) with ``obs.use_depth``: bool, True where ``depth`` is a frame delivered at this step
                 (a refresh, or the world's reset): the student's recurrent depth encoder steps only
                 on those (Extreme Parkour runs it at the camera's rate, not the policy's)
  rays (11)      with ``obs.use_rays``: the RayFan (``env.ray_fan``, cfg ``rays``), log-encoded
  avoid (57)     with ``obs.use_rays``: the avoid policy's actor observation from
                 `parkoursafe.envs.avoid.avoid_policy_observation` (scales ``avoid_obs``), whose
                 goal is the track's final waypoint, so one env can drive either policy

Reward: Extreme Parkour's terms (`parkoursafe.envs.parkour_rewards`), weighted, times dt,
clipped at 0. There is no cost: ``extras["cost"]`` is zero. Terminations: roll/pitch beyond
the limits, base too low (below the ground plane + min_base_height, or ``min_base_z`` below the
start surface, e.g. in a pit), bad physics, time-out; success (all waypoints reached) is
reported as a time-out by default, so PPO bootstraps it (``success_bootstraps``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import torch
from tensordict import TensorDict

from parkoursafe.config import bounded
from parkoursafe.envs import parkour_rewards as P
from parkoursafe.envs.avoid import AvoidObsConfig, avoid_policy_observation, depth_camera_state, load_depth_camera_state
from parkoursafe.envs.curriculum import CurriculumConfig, TerrainCurriculum, curriculum_moves
from parkoursafe.envs.math_utils import wrap_to_pi, yaw_of
from parkoursafe.envs.nav import NavigationEnv, NavTaskConfig
from parkoursafe.robot.a1 import RobotConfig, a1_limits, default_joint_pos
from parkoursafe.sensors import (ContactSensor, ContactSensorConfig, DepthCamera, DepthCameraConfig, RayFan, RayFanConfig,
                                 ScanDots, ScanDotsConfig)
from parkoursafe.sim.config import SimConfig
from parkoursafe.terrain.config import ObstacleTrackConfig, TerrainBankConfig, TerrainConfig

Range = tuple[float, float]

PROPRIO_LAYOUT = (("ang_vel", 3), ("roll_pitch", 2), ("reserved_yaw", 1), ("delta_yaw", 1), ("delta_next_yaw", 1),
                  ("reserved_cmd", 2), ("cmd_speed", 1), ("parkour_terrain", 1), ("flat_terrain", 1),
                  ("joint_pos", 12), ("joint_vel", 12), ("last_action", 12), ("foot_contact", 4))
PRIV_LAYOUT = (("added_mass", 1), ("com_offset", 3), ("friction", 1), ("kp_factor", 12), ("kd_factor", 12))


def _slices(layout) -> dict[str, slice]:
  out, i = {}, 0
  for name, n in layout:
    out[name] = slice(i, i + n)
    i += n
  return out


PROPRIO_SLICES = _slices(PROPRIO_LAYOUT)
PRIV_SLICES = _slices(PRIV_LAYOUT)
NUM_PROPRIO = sum(n for _, n in PROPRIO_LAYOUT)  # 53
NUM_PRIV = sum(n for _, n in PRIV_LAYOUT)  # 29
HIP_IDS = (0, 3, 6, 9)  # abduction joints in JOINT_NAMES order
DR_MODEL_FIELDS = ("body_mass", "body_ipos", "body_subtreemass", "geom_friction")


# ------------------------------------------------------------------------------------------ configs
@dataclasses.dataclass(frozen=True)
class ParkourTaskConfig:
  reach_radius: float = bounded(0.2, 0.0, None)  # m
  reach_delay_s: float = bounded(0.1, 0.0, None)  # time within reach_radius before the next waypoint
  # commanded speed (m/s), drawn at every reset and every speed_resample_s (EP: U(0.3, 0.8) every 6 s)
  speed_range: Range = bounded((0.3, 0.8), 0.0, 10.0)
  speed_resample_s: float = bounded(6.0, 0.0, None)  # 0: one command per episode
  # added to the default joint pose at every reset, U(lo, hi) per joint (EP: U(0, 0.9) rad), then clipped
  # to the joint ranges: EP's draw puts a calf up to 0.3 rad and a hip up to 0.2 rad past the A1's limits
  joint_reset_noise: Range = bounded((0.0, 0.9), -1.0, 1.0)
  # training starts from episode timers drawn uniformly over the episode (EP's init_at_random_ep_len), so
  # resets, and curriculum moves, spread over time instead of coming all at once
  random_initial_episode_length: bool = True
  # forward base speed (m/s, along the start heading) given at reset: trains the take-over of a robot
  # that another policy (avoid runs at ~3 m/s) hands over in motion; (0, 0) starts at rest
  start_speed_range: Range = bounded((0.0, 0.0), 0.0, 5.0)
  start_speed_fraction: float = bounded(1.0, 0.0, 1.0)  # share of episodes that start at speed
  min_base_z: float = bounded(-0.25, None, None)  # terminate when the base is this far below the start surface
  success_bootstraps: bool = True  # success is a time-out (bootstrapped), not a failure termination
  # |a| clip in action units. Extreme Parkour clips at 1.2 rad of joint offset, i.e. at
  # normalization.clip_actions / action_scale = 1.2 / 0.25 = 4.8 (its legged_robot.py step). A clip of
  # 1.2 units (0.3 rad) lets a foot rise 5-6 cm at most: the teachers shipped before 2026-12-18 had it.
  clip_actions: float = bounded(4.8, 0.0, None)
  # a waypoint (not the goal) also counts once the base has passed it: beyond the line through it across
  # the path to the next one. A policy that cannot see the waypoints (the depth student) misses some by
  # more than reach_radius; without this the target stays behind it, and so do the teacher's labels
  waypoint_pass: bool = False

  def __post_init__(self):
    if self.speed_range[0] > self.speed_range[1]:
      raise ValueError("speed_range: low end above the high end")
    if self.start_speed_range[0] > self.start_speed_range[1]:
      raise ValueError("start_speed_range: low end above the high end")
    if self.joint_reset_noise[0] > self.joint_reset_noise[1]:
      raise ValueError("joint_reset_noise: low end above the high end")


@dataclasses.dataclass(frozen=True)
class DomainRandConfig:
  """Per-world randomisation, redrawn at every reset (Extreme Parkour's ranges). A range (a, a)
  fixes the value.

  Mass, COM and friction live in per-world copies of the model fields body_mass, body_ipos,
  body_subtreemass and geom_friction (the env adds them to SimConfig.batched_model_fields). As in
  Extreme Parkour the trunk's inertia tensor keeps its nominal value; MuJoCo's constants computed
  at qpos0 (dof/body_invweight0, which scale the constraint softness) stay nominal too. Friction
  is written to every geom (robot and terrain) because MuJoCo takes the max over a contact pair.
  """

  added_mass: Range = bounded((0.0, 3.0), -5.0, 20.0)  # kg added to the trunk (its inertia unchanged)
  com_offset: Range = bounded((-0.2, 0.2), -0.5, 0.5)  # m, each axis of the trunk's COM (body frame)
  friction: Range = bounded((0.6, 2.0), 0.0, 10.0)  # sliding friction of every geom (MuJoCo takes the max)
  kp_factor: Range = bounded((0.8, 1.2), 0.0, 10.0)  # motor strength: Kp and Kd factors per joint
  kd_factor: Range = bounded((0.8, 1.2), 0.0, 10.0)
  push_interval_s: float = bounded(8.0, 0.0, None)  # 0: no pushes
  push_max_vel_xy: float = bounded(0.5, 0.0, None)  # pushes set the base xy velocity to U(-v, v)

  def __post_init__(self):
    for name in ("added_mass", "com_offset", "friction", "kp_factor", "kd_factor"):
      lo, hi = getattr(self, name)
      if lo > hi:
        raise ValueError(f"{name}: low end {lo} above the high end {hi}")


@dataclasses.dataclass(frozen=True)
class ParkourObsConfig:
  ang_vel_scale: float = bounded(0.25, 0.0, None)
  joint_vel_scale: float = bounded(0.05, 0.0, None)
  lin_vel_scale: float = bounded(2.0, 0.0, None)
  scan_offset: float = bounded(0.3, None, None)  # EP: base_z - 0.3 - hit_z
  scan_clip: float = bounded(1.0, 0.0, None)
  history_len: int = bounded(10, 1, 1000)
  clip: float = bounded(100.0, 0.0, None)
  # Extreme Parkour's refresh rates and history: the heading errors and the scan dots the policy sees are
  # refreshed every k-th step (EP: 5, its depth.update_interval; reset worlds get fresh ones at once), and
  # the history keeps the two heading slots at 0 (EP: obs_buf[:, 6:8] = 0). 1 / 1 / false: every step and
  # the full proprio in the history, as every policy trained before issue 28 (their runs resume so).
  heading_update_every: int = bounded(1, 1, 1000)
  scan_update_every: int = bounded(1, 1, 1000)
  history_zero_heading: bool = False
  use_depth: bool = False  # depth camera + obs group "depth" (the student)
  use_rays: bool = False  # ray fan + obs groups "rays" and "avoid" (the avoid policy, the selector)


def _default_terrain() -> TerrainBankConfig:
  return TerrainBankConfig(
    kinds=("flat", "hurdles", "gaps", "steps", "tilted", "obstacle_track"), num_levels=10, num_variants=4,
    terrain=TerrainConfig(max_boxes=8, obstacle_track=ObstacleTrackConfig(height=(0.1, 0.45), height_mode="difficulty")))


@dataclasses.dataclass(frozen=True)
class ParkourEnvConfig:
  num_envs: int = bounded(6144, 1, None)
  seed: int = bounded(0, 0, None)
  sim: SimConfig = dataclasses.field(default_factory=SimConfig)
  terrain: TerrainBankConfig = dataclasses.field(default_factory=_default_terrain)
  # min_base_height 0: no base-height termination above the ground plane (EP has none; the pits' floor is
  # caught by parkour.min_base_z, EP's z < -0.25)
  task: NavTaskConfig = dataclasses.field(default_factory=lambda: NavTaskConfig(
    episode_length_s=20.0, timer_randomization_s=0.0, max_roll=1.5, max_pitch=1.5, min_base_height=0.0,
    terminate_on_trunk_contact=False))
  parkour: ParkourTaskConfig = dataclasses.field(default_factory=ParkourTaskConfig)
  curriculum: CurriculumConfig = dataclasses.field(default_factory=CurriculumConfig)
  domain_rand: DomainRandConfig = dataclasses.field(default_factory=DomainRandConfig)
  reward: P.ParkourRewardConfig = dataclasses.field(default_factory=P.ParkourRewardConfig)
  scan: ScanDotsConfig = dataclasses.field(default_factory=ScanDotsConfig)
  contacts: ContactSensorConfig = dataclasses.field(default_factory=ContactSensorConfig)
  depth: DepthCameraConfig = dataclasses.field(default_factory=DepthCameraConfig)  # used when obs.use_depth
  rays: RayFanConfig = dataclasses.field(default_factory=RayFanConfig)  # used when obs.use_rays
  avoid_obs: AvoidObsConfig = dataclasses.field(default_factory=AvoidObsConfig)  # scales of the "avoid" group
  obs: ParkourObsConfig = dataclasses.field(default_factory=ParkourObsConfig)


# ------------------------------------------------------------------------------------------ history
class HistoryBuffer:
  """Batched ring buffer of the last L vectors per world (one shared write head: every world
  pushes once per step). ``ordered()`` is (N, L, D) oldest first; ``reset(mask, x)`` fills the
  masked worlds' whole history with x; no host syncs."""

  def __init__(self, num_envs: int, length: int, dim: int, device):
    self.length, self.dim = int(length), int(dim)
    self.buf = torch.zeros(num_envs, self.length, self.dim, device=device)
    self.head = 0  # next slot to write = the oldest entry
    self._order = [torch.remainder(torch.arange(self.length, device=device) + h, self.length) for h in range(self.length)]

  def push(self, x: torch.Tensor) -> None:
    self.buf[:, self.head].copy_(x)
    self.head = (self.head + 1) % self.length

  def reset(self, mask: torch.Tensor, x: torch.Tensor) -> None:
    self.buf.copy_(torch.where(mask[:, None, None], x[:, None, :].expand_as(self.buf), self.buf))

  def ordered(self) -> torch.Tensor:
    return self.buf.index_select(1, self._order[self.head])

  def flat(self) -> torch.Tensor:
    return self.ordered().reshape(self.buf.shape[0], -1)

  def state_dict(self) -> dict:
    return {"buf": self.buf.clone(), "head": int(self.head)}

  def load_state_dict(self, state: dict) -> None:
    if tuple(state["buf"].shape) != tuple(self.buf.shape):
      raise ValueError(f"history buffer of shape {tuple(state['buf'].shape)}, expected {tuple(self.buf.shape)}")
    self.buf.copy_(state["buf"])
    self.head = int(state["head"])


def _rotate_xy_batch(v: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
  """(N, K, 2) world xy vectors into the yaw frame of each world."""
  c, s = torch.cos(yaw)[:, None], torch.sin(yaw)[:, None]
  return torch.stack((c * v[..., 0] + s * v[..., 1], -s * v[..., 0] + c * v[..., 1]), dim=-1)


# ------------------------------------------------------------------------------------------ env
class ParkourEnv(NavigationEnv):
  """The parkour teacher env (rsl-rl VecEnv); see the module docstring for the observations."""

  _TASK_STATE = ("added_mass", "com_offset", "friction", "cmd_speed", "wp_idx", "reach_timer", "last_contacts",
                 "contact_filt", "last_torques", "term_sums", "_hist_pending")

  def __init__(self, cfg: ParkourEnvConfig, device: str = "auto"):
    self.env_cfg = cfg
    self._task_ready = False
    self._in_init = True
    self.depth_camera: DepthCamera | None = None
    self.ray_fan: RayFan | None = None
    self.depth_refreshed = False
    self._camera_due = False  # set by step(): the camera updates once per step, after the physics
    self._skip_curriculum_update = False
    fields = tuple(dict.fromkeys(tuple(cfg.sim.batched_model_fields) + DR_MODEL_FIELDS))
    sim_cfg = dataclasses.replace(cfg.sim, batched_model_fields=fields)
    super().__init__(sim_cfg, cfg.terrain, cfg.task, cfg.num_envs, device=device, seed=cfg.seed)
    self._in_init = False
    self.cfg["env"] = dataclasses.asdict(cfg)
    # the base constructor observed before any sensor had run: observe again from a clean history
    self._after_physics()
    self._update_state()
    self._hist_pending.fill_(True)
    self._obs = self._observations()

  # ---------------------------------------------------------------- lazy set-up (the base constructor resets first)
  def _ensure_task(self) -> None:
    if self._task_ready:
      return
    cfg, dev, n, sim = self.env_cfg, self.device, self.num_envs, self.sim
    self.scan = ScanDots(sim, cfg.scan)
    self.contacts = ContactSensor(sim, cfg.contacts)
    if cfg.obs.use_depth:
      self.depth_camera = DepthCamera(sim, cfg.depth)  # its constructor renders every world
      # constants to point at (a step reassigns, never writes in place: see reset's note on inference mode)
      self._fresh_all = torch.ones(n, dtype=torch.bool, device=dev)
      self._fresh_none = torch.zeros(n, dtype=torch.bool, device=dev)
      self._depth_fresh = self._fresh_all
    if cfg.obs.use_rays:
      self.ray_fan = RayFan(sim, cfg.rays)
    rc = cfg.sim.robot if cfg.sim is not None else RobotConfig()
    self.q_default = torch.tensor(default_joint_pos(rc), dtype=torch.float32, device=dev)
    limits = a1_limits()
    self._q_lower = torch.tensor(limits.q_lower, dtype=torch.float32, device=dev)
    self._q_upper = torch.tensor(limits.q_upper, dtype=torch.float32, device=dev)
    bank_t = self.bank.to_torch(dev)
    self.bank_waypoints = bank_t["waypoints"]  # (B, W, 2)
    self.num_waypoints = int(self.bank_waypoints.shape[1])
    self.bank_start_height = bank_t["start_height"]
    self.bank_track_length = torch.linalg.norm(bank_t["goal"] - bank_t["start"][:, :2], dim=1)
    flat_id = self.bank.kinds.index("flat") if "flat" in self.bank.kinds else -1
    self.bank_is_flat = self.bank_kind == flat_id
    self._init_box_edges(cfg.reward)
    self.curriculum = TerrainCurriculum(cfg.curriculum, self.bank.num_kinds, self.bank.num_levels,
                                        self.bank.num_variants, n, dev, self.gen)
    # domain randomisation: per-world views of the batched model fields
    import warp as wp

    m = sim.m
    self._body_mass, self._body_ipos = wp.to_torch(m.body_mass), wp.to_torch(m.body_ipos)
    self._subtreemass, self._geom_friction = wp.to_torch(m.body_subtreemass), wp.to_torch(m.geom_friction)
    for name, t in (("body_mass", self._body_mass), ("body_ipos", self._body_ipos),
                    ("body_subtreemass", self._subtreemass), ("geom_friction", self._geom_friction)):
      if t.shape[0] != n:
        raise RuntimeError(f"model field {name} is not batched per world (sim.batched_model_fields)")
    self._mass0, self._ipos0 = self._body_mass[0].clone(), self._body_ipos[0].clone()
    self._subtreemass0 = self._subtreemass[0].clone()
    trunk = int(sim.info.trunk_body)
    self._trunk = trunk
    anc, b = [], trunk
    parent = sim.mj_model.body_parentid
    while True:
      anc.append(b)
      if b == 0:
        break
      b = int(parent[b])
    self._trunk_ancestors = torch.zeros(self._subtreemass.shape[1], dtype=torch.bool, device=dev)
    self._trunk_ancestors[anc] = True
    # penalised collision bodies (Extreme Parkour: base, thighs, calves) among the contact sensor's bodies
    names = self.contacts.body_names
    self.penalised_bodies = torch.tensor([nm == "trunk" or nm.endswith(("_thigh", "_calf")) for nm in names],
                                         dtype=torch.bool, device=dev)
    self.foot_body_ids = torch.as_tensor(sim.info.foot_bodies, dtype=torch.long, device=dev)
    z = lambda *s, **k: torch.zeros(n, *s, device=dev, **k)  # noqa: E731
    self.added_mass, self.com_offset, self.friction = z(), z(3), torch.ones(n, device=dev)
    self.cmd_speed = z()
    self.wp_idx, self.reach_timer = z(dtype=torch.long), z(dtype=torch.long)
    self.world_wps = torch.zeros(n, self.num_waypoints, 2, device=dev)
    self.last_contacts, self.contact_filt = z(4, dtype=torch.bool), z(4, dtype=torch.bool)
    self.last_torques = z(12)
    self.term_sums = z(len(P.TERMS))
    self._hist_pending = torch.ones(n, dtype=torch.bool, device=dev)
    self.history = HistoryBuffer(n, cfg.obs.history_len, NUM_PROPRIO, dev)
    # what the policy sees of the heading and the scan, refreshed every heading/scan_update_every steps
    self.seen_delta_yaw, self.seen_delta_next_yaw = z(), z()
    self.seen_scan = torch.zeros(n, int(self.scan.heights.shape[1]), device=dev)
    self._obs_counter = 0
    self._arange = torch.arange(n, device=dev)
    p = cfg.parkour
    self._reach_steps = int(round(p.reach_delay_s / self.dt))
    self._push_steps = int(round(cfg.domain_rand.push_interval_s / self.dt))
    self._resample_steps = int(round(p.speed_resample_s / self.dt))
    # start speeds draw from their own stream, so a config with them meets the same worlds (terrains,
    # randomised physics) as one without: the two evaluations compare episode by episode
    self._start_gen = torch.Generator(device=dev).manual_seed(int(self.gen.initial_seed()) + 7919)
    self._joint_gen = torch.Generator(device=dev).manual_seed(int(self.gen.initial_seed()) + 104729)  # likewise
    self._task_ready = True

  def _init_box_edges(self, c: P.ParkourRewardConfig) -> None:
    """Per bank terrain: box rotations and which boxes have real x-edges (top above the ground plane
    by edge_min_step), for the geometric feet_edge term."""
    from parkoursafe.terrain.boxes import quat_to_mat

    b, dev = self.bank, self.device
    rot = quat_to_mat(b.quat)  # (B, K, 3, 3) box-to-world
    top = b.pos[..., 2] + np.einsum("bkj,bkj->bk", np.abs(rot[..., 2, :]), b.half)  # highest point of each box
    edge = b.active & (top - b.ground_z[:, None] > c.edge_min_step)
    self.bank_box_rot = torch.tensor(rot, dtype=torch.float32, device=dev)
    self.bank_box_pos = torch.tensor(np.array(b.pos), dtype=torch.float32, device=dev)
    self.bank_box_half = torch.tensor(np.array(b.half), dtype=torch.float32, device=dev)
    self.bank_box_edge = torch.tensor(edge, dtype=torch.bool, device=dev)

  def feet_at_box_edge(self) -> torch.Tensor:
    """(N, 4) bool: feet in EP's x-edge band of a box of their world (P.box_edge_feet)."""
    c, w = self.env_cfg.reward, self.sim.world_terrain
    feet = self.sim.xpos[:, self.foot_body_ids]
    return P.box_edge_feet(feet, self.bank_box_pos[w], self.bank_box_rot[w], self.bank_box_half[w],
                           self.bank_box_edge[w], c.edge_outside, c.edge_inside)

  def _feet_edge(self) -> torch.Tensor:
    c, sc = self.env_cfg.reward, self.env_cfg.scan
    gate = self.level > c.feet_edge_min_level
    if c.feet_edge_source == "boxes":
      return P.count_edge_feet(self.feet_at_box_edge(), self.contact_filt, gate)
    feet = self.sim.xpos[:, self.foot_body_ids, :2] - self.base_pos[:, None, :2]
    edges = P.scan_edge_mask(self.scan.heights_grid, c.edge_height)
    return P.feet_edge(_rotate_xy_batch(feet, self.base_yaw), self.contact_filt, edges, sc.x_range, sc.y_range, gate=gate)

  def _uniform(self, lo: float, hi: float, *shape, generator: torch.Generator | None = None) -> torch.Tensor:
    gen = self.gen if generator is None else generator
    return lo + (hi - lo) * torch.rand(self.num_envs, *shape, device=self.device, generator=gen)

  # ---------------------------------------------------------------- terrains (curriculum)
  def _sample_terrains(self, mask: torch.Tensor) -> torch.Tensor:
    self._ensure_task()
    c = self.env_cfg.curriculum
    if not c.enabled:
      return super()._sample_terrains(mask)
    if not self._in_init and not self._skip_curriculum_update:
      progress = torch.linalg.norm(self.base_pos[:, :2] - self._start_xy, dim=1)
      track = self.bank_track_length[self.sim.world_terrain]
      up, down = curriculum_moves(c, progress, track, self.cmd_speed, self.task.episode_length_s)
      self.curriculum.update(mask, up, down)
    return self.curriculum.terrain_ids()

  # ---------------------------------------------------------------- resets
  def _on_reset(self, mask: torch.Tensor) -> None:
    self._ensure_task()
    m, m1 = mask, mask[:, None]
    d, p = self.env_cfg.domain_rand, self.env_cfg.parkour
    sim = self.sim
    self.added_mass = torch.where(m, self._uniform(*d.added_mass), self.added_mass)
    self.com_offset = torch.where(m1, self._uniform(*d.com_offset, 3), self.com_offset)
    self.friction = torch.where(m, self._uniform(*d.friction), self.friction)
    sim.kp_scale.copy_(torch.where(m1, self._uniform(*d.kp_factor, 12), sim.kp_scale))
    sim.kd_scale.copy_(torch.where(m1, self._uniform(*d.kd_factor, 12), sim.kd_scale))
    self._apply_model_params()
    self.cmd_speed = torch.where(m, self._uniform(*p.speed_range), self.cmd_speed)
    if p.joint_reset_noise != (0.0, 0.0):
      self._perturb_joints(m1, p.joint_reset_noise)
    if p.start_speed_range[1] > 0.0:
      self._give_start_speed(m, p)
    # (buffers that steps reassign are reassigned here too: a step inside torch.inference_mode
    # leaves inference tensors behind, which must never be updated in place outside it)
    self.wp_idx = torch.where(m, 0, self.wp_idx)
    self.reach_timer = torch.where(m, 0, self.reach_timer)
    self.world_wps = torch.where(m[:, None, None], self.bank_waypoints[sim.world_terrain], self.world_wps)
    self.last_contacts = self.last_contacts & ~m1
    self.contact_filt = self.contact_filt & ~m1
    self.last_torques.masked_fill_(m1, 0.0)
    self.term_sums.masked_fill_(m1, 0.0)
    self._hist_pending |= m
    if self.depth_camera is not None:  # the simulator has reset these worlds: fresh frames in every latency slot
      self.depth_camera.reset(m)
      self._depth_fresh = self._depth_fresh | m

  def _perturb_joints(self, m1: torch.Tensor, noise: Range) -> None:
    """Joint positions of the reset worlds: default + U(noise) per joint, inside the joint ranges. The
    first physics step brings the body poses up to date (the base and its sensors are unchanged)."""
    q = (self.q_default + self._uniform(*noise, 12, generator=self._joint_gen)).clamp(self._q_lower, self._q_upper)
    self.sim.qpos[:, 7:19] = torch.where(m1, q, self.sim.qpos[:, 7:19])

  def randomize_episode_timers(self) -> None:
    """Spreads the current episodes' timers uniformly over the episode length, as EP's runner does at
    the start of training: a world with k steps elapsed has T - k dt left."""
    elapsed = torch.randint(0, self.max_episode_length, (self.num_envs,), device=self.device, generator=self.gen)
    self.episode_length_buf = elapsed
    self.episode_time = elapsed.float() * self.dt
    self.time_left = self.task.episode_length_s - self.episode_time

  def _give_start_speed(self, mask: torch.Tensor, p: ParkourTaskConfig) -> None:
    """Sets the base's world xy velocity of the reset worlds to a forward speed along their start
    heading (a share p.start_speed_fraction of them; the rest start at rest)."""
    speed = self._uniform(*p.start_speed_range, generator=self._start_gen)
    moving = mask & (self._uniform(0.0, 1.0, generator=self._start_gen) < p.start_speed_fraction)
    yaw = yaw_of(self.sim.base_quat)
    v = speed[:, None] * torch.stack((torch.cos(yaw), torch.sin(yaw)), dim=1)
    self.sim.qvel[:, 0:2] = torch.where(moving[:, None], v, self.sim.qvel[:, 0:2])

  def _apply_model_params(self) -> None:
    """Writes every world's mass, COM and friction into the batched model fields."""
    t = self._trunk
    mass = self._mass0.expand_as(self._body_mass).clone()
    mass[:, t] += self.added_mass
    self._body_mass.copy_(mass)
    self._subtreemass.copy_(self._subtreemass0 + self.added_mass[:, None] * self._trunk_ancestors)
    ipos = self._ipos0.expand_as(self._body_ipos).clone()
    ipos[:, t] += self.com_offset
    self._body_ipos.copy_(ipos)
    self._geom_friction[:, :, 0] = self.friction[:, None]

  def reset(self) -> TensorDict:
    """Resets every world (new terrains, no curriculum step) and returns the observations."""
    self._skip_curriculum_update = True
    try:
      self._reset_envs(torch.ones(self.num_envs, dtype=torch.bool, device=self.device))
    finally:
      self._skip_curriculum_update = False
    self._update_state()
    self._after_physics()
    self._obs = self._observations()
    return self._obs

  # ---------------------------------------------------------------- stepping
  def step(self, actions: torch.Tensor):
    self._ensure_task()
    if self._push_steps > 0:
      d = self.env_cfg.domain_rand
      due = (self.episode_length_buf > 0) & (self.episode_length_buf % self._push_steps == 0)
      push = self._uniform(-d.push_max_vel_xy, d.push_max_vel_xy, 2)
      self.sim.qvel[:, 0:2] = torch.where(due[:, None], push, self.sim.qvel[:, 0:2])
    if self._resample_steps > 0:
      # EP resamples once the k-th step of an episode is done, before its reward: here before that step's
      # physics, which the reward follows
      due = (self.episode_length_buf + 1) % self._resample_steps == 0
      self.cmd_speed = torch.where(due, self._uniform(*self.env_cfg.parkour.speed_range), self.cmd_speed)
    c = self.env_cfg.parkour.clip_actions
    self._camera_due = True
    return super().step(torch.clamp(actions, -c, c))

  def _after_physics(self) -> None:
    self._ensure_task()
    self.scan.update()
    self.contacts.update()
    if self.ray_fan is not None:
      self.ray_fan.update()
    if self._camera_due:  # once per step (not again after the resets inside it: reset() renders those worlds)
      self._camera_due = False
      self.depth_refreshed = self.depth_camera.update() if self.depth_camera is not None else False
      if self.depth_camera is not None:
        self._depth_fresh = self._fresh_all if self.depth_refreshed else self._fresh_none

  def trunk_contact(self) -> torch.Tensor:
    self._ensure_task()
    return self.contacts.trunk_contact

  def _update_state(self) -> None:
    super()._update_state()
    self._update_targets()

  def _update_targets(self) -> None:
    W = self.num_waypoints
    cur = self.wp_idx.clamp(max=W - 1)
    nxt = (self.wp_idx + 1).clamp(max=W - 1)
    base = self.base_pos[:, :2]
    self.target_xy = self.world_wps[self._arange, cur]
    self.next_target_xy = self.world_wps[self._arange, nxt]
    rel = self.target_xy - base
    rel_next = self.next_target_xy - base
    self.target_dist = torch.linalg.norm(rel, dim=1)
    self.target_dir = P.direction_to(self.target_xy, base)
    self.target_yaw = torch.atan2(rel[:, 1], rel[:, 0])
    self.delta_yaw = wrap_to_pi(self.target_yaw - self.base_yaw)
    self.delta_next_yaw = wrap_to_pi(torch.atan2(rel_next[:, 1], rel_next[:, 0]) - self.base_yaw)

  def _task_step(self) -> None:
    """Once per step after the physics: waypoint progress and the foot-contact filter."""
    inside = (self.target_dist < self.env_cfg.parkour.reach_radius) & (self.wp_idx < self.num_waypoints)
    self.reach_timer = self.reach_timer + inside.long()
    advance = self.reach_timer > self._reach_steps
    if self.env_cfg.parkour.waypoint_pass:  # past it along the path (the goal's next is itself: never)
      ahead = ((self.base_pos[:, :2] - self.target_xy) * (self.next_target_xy - self.target_xy)).sum(dim=1)
      advance = advance | ((ahead > 0.0) & (self.wp_idx < self.num_waypoints - 1))
    self.wp_idx = self.wp_idx + advance.long()
    self.reach_timer = torch.where(advance, 0, self.reach_timer)
    self._update_targets()
    contact = self.contacts.foot_contact
    self.contact_filt = contact | self.last_contacts
    self.last_contacts = contact.clone()

  @property
  def success(self) -> torch.Tensor:
    return self.wp_idx >= self.num_waypoints

  def _terminations(self) -> tuple[torch.Tensor, torch.Tensor]:
    # NavigationEnv calls this exactly once per step, after the physics and before the reward
    self._task_step()
    terminated, time_out = super()._terminations()
    p = self.env_cfg.parkour
    start_z = self.bank_start_height[self.sim.world_terrain]
    terminated = terminated | (self.base_pos[:, 2] - start_z < p.min_base_z)
    success = self.success & ~terminated
    if p.success_bootstraps:
      time_out = (time_out | success) & ~terminated
    else:
      terminated = terminated | success
      time_out = time_out & ~terminated
    return terminated, time_out

  def _episode_end_info(self, dones, terminated, time_out) -> dict:
    info = super()._episode_end_info(dones, terminated, time_out)
    success = dones & self.success
    info.update(success=success, fell=dones & terminated & ~self.success,
                waypoint_fraction=self.wp_idx.float() / self.num_waypoints,
                kind=self.bank_kind[self.sim.world_terrain].clone())
    return info

  # ---------------------------------------------------------------- observations
  def proprioception(self) -> torch.Tensor:
    """(N, 53) in PROPRIO_LAYOUT order."""
    o, n = self.env_cfg.obs, self.num_envs
    sim = self.sim
    zero = torch.zeros(n, 1, device=self.device)
    flat = self.bank_is_flat[sim.world_terrain].float()[:, None]
    contact = (self.contact_filt & (self.episode_length_buf > 0)[:, None]).float() - 0.5
    return torch.cat([
      self.base_ang_vel * o.ang_vel_scale,
      torch.stack([self.roll, self.pitch], dim=1),
      zero, self.seen_delta_yaw[:, None], self.seen_delta_next_yaw[:, None],
      zero, zero, self.cmd_speed[:, None],
      1.0 - flat, flat,
      sim.joint_pos - self.q_default,
      sim.joint_vel * o.joint_vel_scale,
      self.actions,
      contact,
    ], dim=1)

  def scan_observation(self) -> torch.Tensor:
    """(N, 132) clip(base_z - offset - hit_z, -clip, clip) from the scan dots (hit_z - base_z)."""
    o = self.env_cfg.obs
    return torch.clamp(-self.scan.heights - o.scan_offset, -o.scan_clip, o.scan_clip)

  def privileged_params(self) -> torch.Tensor:
    """(N, 29) in PRIV_LAYOUT order."""
    return torch.cat([self.added_mass[:, None], self.com_offset, self.friction[:, None],
                      self.sim.kp_scale - 1.0, self.sim.kd_scale - 1.0], dim=1)

  def _refresh_seen(self, fresh: torch.Tensor) -> None:
    """Refreshes the heading errors and scan dots the policy sees: on every heading/scan_update_every-th
    call (EP's global counter), and for the worlds in `fresh` (just reset) at once."""
    o = self.env_cfg.obs
    heading = fresh | (self._obs_counter % o.heading_update_every == 0)
    scan = fresh | (self._obs_counter % o.scan_update_every == 0)
    self.seen_delta_yaw = torch.where(heading, self.delta_yaw, self.seen_delta_yaw)
    self.seen_delta_next_yaw = torch.where(heading, self.delta_next_yaw, self.seen_delta_next_yaw)
    self.seen_scan = torch.where(scan[:, None], self.scan_observation(), self.seen_scan)
    self._obs_counter += 1

  def history_entry(self, proprio: torch.Tensor) -> torch.Tensor:
    """What the history stores of a proprio vector: with history_zero_heading, the two heading
    slots are 0 (EP masks them in its history)."""
    if not self.env_cfg.obs.history_zero_heading:
      return proprio
    h = proprio.clone()
    h[:, PROPRIO_SLICES["delta_yaw"].start:PROPRIO_SLICES["delta_next_yaw"].stop] = 0.0
    return h

  def _observations(self) -> TensorDict:
    # called once per step (and at construction): it advances the proprio history
    self._ensure_task()
    o = self.env_cfg.obs
    self._refresh_seen(self._hist_pending)
    proprio = self.proprioception()
    entry = self.history_entry(proprio)
    self.history.reset(self._hist_pending, entry)
    self._hist_pending.zero_()
    history = self.history.flat()
    self.history.push(entry)
    clip = lambda x: torch.clamp(x, -o.clip, o.clip)  # noqa: E731
    groups = dict(proprio=clip(proprio), scan=self.seen_scan.clone(), priv=self.privileged_params(),
                  history=clip(history), lin_vel=clip(self.base_lin_vel * o.lin_vel_scale),
                  goal_direction=self.goal_direction_error[:, None].clone())
    if self.depth_camera is not None:
      groups["depth"] = self.depth_camera.image.clone()  # the camera overwrites its buffer in place
      groups["depth_fresh"] = self._depth_fresh.clone()
      if self.depth_camera.image_far is not None:
        groups["depth_far"] = self.depth_camera.image_far.clone()  # depth.far_view: Depth2Ray's range
    if self.ray_fan is not None:
      groups["rays"] = self.ray_fan.encoded.clone()
      groups["avoid"] = avoid_policy_observation(self, self.ray_fan.encoded, self.env_cfg.avoid_obs)
    return self._obs_dict(**groups)

  # ---------------------------------------------------------------- reward
  def reward_terms(self) -> dict[str, torch.Tensor]:
    c, sim = self.env_cfg.reward, self.sim
    off_flat = ~self.bank_is_flat[sim.world_terrain]
    return {
      "tracking_goal_vel": P.tracking_goal_vel(sim.base_lin_vel_world[:, :2], self.target_dir, self.cmd_speed),
      "tracking_yaw": P.tracking_yaw(self.delta_yaw),
      "lin_vel_z": P.lin_vel_z(self.base_lin_vel[:, 2]) * P.off_flat_scale(off_flat, c.lin_vel_z_off_flat),
      "ang_vel_xy": P.ang_vel_xy(self.base_ang_vel),
      "orientation": P.orientation(self.projected_gravity) * P.off_flat_scale(off_flat, c.orientation_off_flat),
      "dof_acc": P.dof_acc(sim.joint_vel, self.prev_joint_vel, self.dt),
      "collision": P.collision(self.contacts.body_force, self.penalised_bodies, c.collision_force),
      "action_rate": P.action_rate(self.actions, self.prev_actions),
      "delta_torques": P.delta_torques(sim.torques, self.last_torques),
      "torques": P.torques(sim.torques),
      "hip_pos": P.hip_pos(sim.joint_pos, self.q_default, list(HIP_IDS)),
      "dof_error": P.dof_error(sim.joint_pos, self.q_default),
      "feet_stumble": P.feet_stumble(self.contacts.foot_force, c.stumble_ratio),
      "feet_edge": self._feet_edge(),
    }

  def _reward_and_cost(self, terminated, time_out):
    c = self.env_cfg.reward
    terms = self.reward_terms()
    rew = P.total_reward(terms, c, self.dt)
    scale = self.dt if c.scale_by_dt else 1.0
    self.term_sums += torch.stack([getattr(c, f"w_{k}") * terms[k] * scale for k in P.TERMS], dim=1)
    self.last_torques.copy_(self.sim.torques)
    done = terminated | time_out
    log = {}
    if bool(done.any()):
      ended = self.term_sums[done].mean(dim=0)
      log = {f"/episode/rew_{k}": ended[i] for i, k in enumerate(P.TERMS)}
      log["/episode/success"] = self.success[done].float().mean()
      log["/episode/waypoint_fraction"] = (self.wp_idx[done].float() / self.num_waypoints).mean()
      log["/episode/fell"] = (terminated[done] & ~self.success[done]).float().mean()
      if self.env_cfg.curriculum.enabled:
        levels = self.curriculum.mean_level()
        for k, name in enumerate(self.bank.kinds):
          log[f"/curriculum/level_{name}"] = levels[k]
    log["/health/bad_worlds_total"] = self.sim.bad_counts.sum().float()
    return rew, torch.zeros(self.num_envs, device=self.device), log

  # ---------------------------------------------------------------- save / restore
  def _extra_state(self) -> dict:
    self._ensure_task()
    out = {"task": {k: getattr(self, k).clone() for k in self._TASK_STATE},
           "seen": {"delta_yaw": self.seen_delta_yaw.clone(), "delta_next_yaw": self.seen_delta_next_yaw.clone(),
                    "scan": self.seen_scan.clone(), "counter": int(self._obs_counter)},
           "curriculum": self.curriculum.state_dict(), "history": self.history.state_dict(),
           "start_generator": self._start_gen.get_state(), "joint_generator": self._joint_gen.get_state()}
    if self.depth_camera is not None:
      out["depth_camera"] = depth_camera_state(self.depth_camera)
    return out

  def _load_extra_state(self, state: dict) -> None:
    for k in self._TASK_STATE:
      cur = getattr(self, k)
      if tuple(state["task"][k].shape) != tuple(cur.shape):
        raise ValueError(f"env state '{k}' has shape {tuple(state['task'][k].shape)}, expected {tuple(cur.shape)}")
      setattr(self, k, state["task"][k].to(device=self.device, dtype=cur.dtype).clone())
    self.curriculum.load_state_dict(state["curriculum"])
    self.history.load_state_dict(state["history"])
    seen = state.get("seen")  # absent in states saved before issue 28: every step was fresh then
    if seen is not None:
      self.seen_delta_yaw = seen["delta_yaw"].to(self.device).clone()
      self.seen_delta_next_yaw = seen["delta_next_yaw"].to(self.device).clone()
      self.seen_scan = seen["scan"].to(self.device).clone()
      self._obs_counter = int(seen["counter"])
    if "start_generator" in state:  # absent in states saved before start speeds existed
      self._start_gen.set_state(state["start_generator"].cpu())
    if "joint_generator" in state:  # absent in states saved before joint reset noise existed
      self._joint_gen.set_state(state["joint_generator"].cpu())
    if self.depth_camera is not None:
      if "depth_camera" not in state:
        raise ValueError("env state has no depth camera state but this env has obs.use_depth on")
      load_depth_camera_state(self.depth_camera, state["depth_camera"])
    self._apply_model_params()
    self.world_wps = self.bank_waypoints[self.sim.world_terrain].clone()
    self._update_targets()
