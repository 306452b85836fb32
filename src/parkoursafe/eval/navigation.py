"""Navigation benchmark: every method on the same obstacle tracks, batched (paper Sec. IV, Table I/II).

`NavigationEvalEnv` is the ParkourEnv (depth camera and ray fan on, so the parkour policy, the avoid
policy and the selectors all get their inputs) with what an evaluation needs on top:

- a schedule: world w's k-th episode runs bank terrain ``schedule[w, k]``, drawn once from the
  suite seed, so every method meets exactly the same tracks (the env config holds nothing else
  random: `check_deterministic`);
- the paper's success: the base comes within ``goal_radius`` of the goal (which ends the episode)
  with no fall and no prolonged stall before the time limit; completion time = the time it did;
- per-episode cost (Eq. 16 from the contact sensor: body collision + foot side collision +
  failure termination, the functions of `parkoursafe.envs.rewards`) and collision flag (trunk,
  thigh or calf touched the terrain at least once);
- optionally (``skip_passed_waypoints``) a waypoint the robot has left behind counts as reached: one it has
  passed along the track, or one more than ``waypoint_skip_angle_deg`` to the side of the track direction
  (`waypoint_passed`), so the teacher's heading targets stay ahead after an avoid detour.

`run_method` rolls one method out until each world has finished its quota of episodes (the first
ceil(E / N) of every world: a fixed quota per world keeps short, failed episodes from being
over-represented) and returns the per-episode records of the first E in schedule order (episode
e = slot * N + world); `evaluate` runs every suite and method.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import torch

from parkoursafe.envs import rewards as R
from parkoursafe.envs.parkour import ParkourEnv, ParkourEnvConfig
from parkoursafe.eval.config import EvalConfig, SuiteConfig, check_deterministic
from parkoursafe.eval.episodes import PolicyUsageTracker, outcome_of
from parkoursafe.eval.methods import MethodUnavailable, NavigationMethod


def episode_schedule(seed: int, num_terrains: int, num_envs: int, quota: int) -> np.ndarray:
  """(N, quota) bank indices: episode e = k * N + w (world w's k-th) gets ids[e] of one seeded
  stream, so the first E episodes use the same terrains whatever N is. The stream is a sequence of
  seeded permutations of the bank: the first B episodes meet B distinct tracks. An episode is
  deterministic, so a track drawn twice would repeat its outcome and shrink the CIs for nothing."""
  rng = np.random.default_rng([int(seed), 0x7A11])
  total = num_envs * quota
  cycles = [rng.permutation(num_terrains) for _ in range(-(-total // num_terrains))]
  ids = np.concatenate(cycles)[:total]
  return ids.reshape(quota, num_envs).T.copy()


def waypoint_passed(base_xy: torch.Tensor, start_xy: torch.Tensor, goal_xy: torch.Tensor, target_xy: torch.Tensor,
                    side_angle_deg: float = 90.0) -> torch.Tensor:
  """(N,) bool: the robot has left its target waypoint behind, i.e. the waypoint lies more than `side_angle_deg`
  off the track's direction (start -> goal) as seen from the robot. 90 degrees: the robot is past it along the
  track. Less also skips a waypoint beside the robot: after an avoid detour 0.4 m off the track, the one 0.1 m
  ahead would send the parkour policy into a sideways turn from rest, which it was never trained for."""
  track = goal_xy - start_xy
  unit = track / torch.linalg.norm(track, dim=1, keepdim=True).clamp(min=1e-6)
  rel = target_xy - base_xy
  ahead = (rel * unit).sum(dim=1)
  beside = (rel[:, 0] * unit[:, 1] - rel[:, 1] * unit[:, 0]).abs()
  if side_angle_deg >= 90.0:
    return ahead < 0
  return ahead < beside / math.tan(math.radians(side_angle_deg))


def suite_env_config(cfg: EvalConfig, suite: SuiteConfig, num_envs: int) -> ParkourEnvConfig:
  """The evaluation env of a suite: the eval config's env on the suite's terrains, with every
  sensor the methods need."""
  env = cfg.env
  obs = dataclasses.replace(env.obs, use_depth=True, use_rays=True)
  terrain = suite.terrain
  if terrain.terrain.num_waypoints != env.terrain.terrain.num_waypoints:
    raise ValueError(f"suite {suite.name}: terrain.terrain.num_waypoints must match the env's "
                     f"({env.terrain.terrain.num_waypoints}, what the parkour policy was trained with)")
  return dataclasses.replace(env, num_envs=num_envs, terrain=terrain, obs=obs)


class NavigationEvalEnv(ParkourEnv):
  def __init__(self, cfg: ParkourEnvConfig, schedule: np.ndarray, goal_radius: float, skip_passed_waypoints: bool,
               device: str = "auto", waypoint_skip_angle_deg: float = 90.0):
    check_deterministic(cfg)
    if schedule.shape[0] != cfg.num_envs:
      raise ValueError(f"schedule has {schedule.shape[0]} rows for {cfg.num_envs} worlds")
    self._schedule_np = schedule
    self.goal_radius = float(goal_radius)
    self.skip_passed_waypoints = bool(skip_passed_waypoints)
    self.waypoint_skip_angle_deg = float(waypoint_skip_angle_deg)
    self._eval_ready = False
    self._start_state: dict | None = None  # the state at the first restart(), which every later one restores
    super().__init__(cfg, device=device)

  # ---------------------------------------------------------------- set-up (the base constructor resets first)
  def _ensure_eval(self) -> None:
    if self._eval_ready:
      return
    dev, n = self.device, self.num_envs
    self.schedule = torch.as_tensor(self._schedule_np, dtype=torch.long, device=dev)
    self.next_slot = torch.zeros(n, dtype=torch.long, device=dev)
    self.slot = torch.zeros(n, dtype=torch.long, device=dev)  # episode slot each world is running
    self.ep_cost = torch.zeros(n, device=dev)
    self.ep_collided = torch.zeros(n, dtype=torch.bool, device=dev)
    self._world = torch.arange(n, device=dev)
    self._eval_ready = True

  def restart(self):
    """Every world back to its first episode slot (before each method): same tracks for all, and every
    counter and random stream as before the first method (the depth camera's step, frame and reset
    counters pick refresh steps, noise and pitch draws; the env's generators its resets), so each method
    meets the same episodes, bit for bit on CPU, whichever ran before it."""
    self._ensure_eval()
    if self._start_state is None:
      self._start_state = self.state_dict()
    else:
      self.load_state_dict(self._start_state)
    self.next_slot.zero_()
    return self.reset()

  def _sample_terrains(self, mask: torch.Tensor) -> torch.Tensor:
    self._ensure_task()
    self._ensure_eval()
    quota = self.schedule.shape[1]
    self.slot = torch.where(mask, self.next_slot, self.slot)
    self.next_slot = self.next_slot + mask.long()
    return self.schedule[self._world, self.slot % quota]  # worlds past their quota keep driving (unrecorded)

  def _on_reset(self, mask: torch.Tensor) -> None:
    super()._on_reset(mask)
    self._ensure_eval()
    self.ep_cost.masked_fill_(mask, 0.0)
    self.ep_collided.masked_fill_(mask, False)

  # ---------------------------------------------------------------- task
  def _task_step(self) -> None:
    if self.skip_passed_waypoints:  # before the base class's reach test, which then sees the new target
      start = self.bank_start[self.sim.world_terrain][:, :2]
      passed = waypoint_passed(self.base_pos[:, :2], start, self.goal_xy, self.target_xy, self.waypoint_skip_angle_deg)
      passed &= self.wp_idx < self.num_waypoints - 1  # never skips the goal itself
      self.wp_idx = self.wp_idx + passed.long()
      self._update_targets()
    super()._task_step()

  def _terminations(self):
    terminated, time_out = super()._terminations()
    reached = (self.d_goal < self.goal_radius) & ~terminated
    return terminated, (time_out | reached) & ~terminated

  def _reward_and_cost(self, terminated, time_out):
    rew, _, log = super()._reward_and_cost(terminated, time_out)
    c_col = R.collision_cost(self.contacts.body_collision)
    cost = R.total_cost(c_col, R.feet_collision_cost(self.contacts.foot_side_contact),
                        R.termination_cost(terminated, time_out))
    self.ep_cost += cost
    self.ep_collided |= c_col > 0
    return rew, cost, log

  def _episode_end_info(self, dones, terminated, time_out) -> dict:
    info = super()._episode_end_info(dones, terminated, time_out)
    stall_s = self.task.stall_terminate_s
    stalled = terminated & (self.stall_time > stall_s) if stall_s > 0 else torch.zeros_like(terminated)
    info.update(success=dones & ~terminated & (self.d_goal < self.goal_radius), fell=dones & terminated & ~stalled,
                stalled=dones & stalled, cost=self.ep_cost.clone(), collided=self.ep_collided.clone(),
                slot=self.slot.clone())
    return info


# ------------------------------------------------------------------------------------------ rollouts
EPISODE_KEYS = ("slot", "terrain", "level", "success", "fell", "stalled", "episode_time", "cost", "collided",
                "progress")


class TrajectoryRecorder:
  """qpos and the active policy of the first episode of worlds 0..K-1, every `every` steps (device
  buffers, copied to the host once at the end)."""

  def __init__(self, env, worlds: int, every: int, max_steps: int):
    self.k, self.every = min(worlds, env.num_envs), every
    frames = max_steps // every + 2
    self.qpos = torch.zeros(frames, self.k, env.sim.qpos.shape[1], device=env.device)
    self.active = torch.zeros(frames, self.k, dtype=torch.long, device=env.device)
    self.end_frame = np.full(self.k, -1)
    self.frame = 0
    self.record(env, torch.zeros(self.k, dtype=torch.long, device=env.device))

  def record(self, env, active: torch.Tensor) -> None:
    if self.frame < self.qpos.shape[0]:
      self.qpos[self.frame] = env.sim.qpos[:self.k]
      self.active[self.frame] = active[:self.k]
      self.frame += 1

  def episode_ended(self, done_host: np.ndarray) -> None:
    first = (self.end_frame < 0) & done_host[:self.k]
    self.end_frame[first] = self.frame  # frames before this one belong to the first episode

  @property
  def finished(self) -> bool:
    return bool((self.end_frame >= 0).all())

  def trajectories(self) -> list[dict]:
    q, a = self.qpos.cpu().numpy(), self.active.cpu().numpy()
    return [{"world": w, "qpos": q[:self.end_frame[w], w], "active": a[:self.end_frame[w], w]}
            for w in range(self.k) if self.end_frame[w] > 1]


@torch.no_grad()  # not inference_mode: the env updates its buffers in place between steps
def run_method(env: NavigationEvalEnv, method: NavigationMethod, quota: int, max_steps: int,
               recorder: TrajectoryRecorder | None = None, episodes: int | None = None,
               progress=None) -> dict[str, np.ndarray]:
  """Per-episode records of `method`: the first `quota` episodes of every world (N * quota), then, with
  `episodes`, the first `episodes` of those in schedule order (episode e = slot * N + world). The cut is
  by index, never by when an episode ends, so it keeps the draw unbiased. `progress`: a tqdm-like bar
  (``update(k)``), advanced by the recorded episodes as they end."""
  n = env.num_envs
  obs = env.restart()
  everyone = torch.ones(n, dtype=torch.bool, device=env.device)
  method.reset(everyone)
  usage = PolicyUsageTracker(n, env.device)
  count = torch.zeros(n, dtype=torch.long, device=env.device)
  rows: list[dict[str, torch.Tensor]] = []
  for step in range(max_steps):
    actions = method.act(obs)
    active = method.active
    usage.record(active, env.base_pos[:, 0], torch.linalg.vector_norm(env.base_lin_vel[:, :2], dim=1))
    obs, _, dones, extras = env.step(actions)
    if progress is not None and step % 50 == 0:  # alive before the first episode ends
      progress.set_postfix_str(f"{step} steps", refresh=True)
    if recorder is not None and not recorder.finished and (step + 1) % recorder.every == 0:
      recorder.record(env, active)
    if bool(dones.any()):  # the env synchronised on this already
      info = extras["episode_end"]
      used = usage.take(dones)
      method.reset(dones)
      take = dones & (count < quota)
      rows.append({k: v[take] for k, v in {**{k: info[k] for k in EPISODE_KEYS}, **used}.items()}
                  | {"world": torch.nonzero(take).squeeze(1)})
      count += dones.long()
      if progress is not None:
        done_now = int(count.clamp(max=quota).sum())
        progress.update(done_now - progress.n)
      if recorder is not None:
        recorder.episode_ended(dones.cpu().numpy())
      if bool((count >= quota).all()):
        break
  else:
    raise RuntimeError(f"{method.name}: only {int(count.clamp(max=quota).sum())} of {n * quota} episodes ended "
                       f"within {max_steps} steps")
  ep = {k: torch.cat([r[k] for r in rows]).cpu().numpy() for k in rows[0]}
  order = np.lexsort((ep["world"], ep["slot"]))  # episode e = slot * N + world
  ep = {k: v[order] for k, v in ep.items()}
  ep["episode"] = ep["slot"] * n + ep["world"]
  if episodes is not None:
    if not 0 < episodes <= n * quota:
      raise ValueError(f"episodes = {episodes}: expected 1..{n * quota} (worlds x quota)")
    ep = {k: v[:episodes] for k, v in ep.items()}
  ep["outcome"] = outcome_of(ep["success"].astype(bool), ep["fell"].astype(bool), ep["stalled"].astype(bool))
  ep["first_avoid_gap"] = box_gap_ahead(env.bank, ep["terrain"], ep.pop("first_avoid_x"))
  ep["first_parkour_gap"] = box_gap_ahead(env.bank, ep["terrain"], ep.pop("first_parkour_x"))
  return ep


def box_gap_ahead(bank, terrain: np.ndarray, x: np.ndarray) -> np.ndarray:
  """(E,) m from x to the near edge of the nearest active box of track `terrain` whose far edge lies
  ahead of x (negative: x is beside or on that box), as the oracle measures it; NaN where x is NaN or no
  box lies ahead."""
  from parkoursafe.terrain.ahead import next_box_gap

  t = lambda a: torch.as_tensor(np.asarray(a, dtype=np.float64))  # noqa: E731
  x_mid, x_half = bank.pos[terrain, :, 0], bank.half[terrain, :, 0]
  gap, _ = next_box_gap(t(x_mid - x_half), t(x_mid + x_half), torch.as_tensor(bank.active[terrain]), t(x))
  gap = gap.numpy()
  return np.where(np.isfinite(gap), gap, np.nan)


def obstacle_heights(bank) -> np.ndarray:
  """(B,) the tallest active box of each bank terrain above its ground plane (m)."""
  top = bank.pos[:, :, 2] + bank.half[:, :, 2] - bank.ground_z[:, None]
  return np.where(bank.active, top, 0.0).max(axis=1)


# ------------------------------------------------------------------------------------------ the whole evaluation
@dataclasses.dataclass
class SuiteResult:
  suite: SuiteConfig
  num_envs: int
  quota: int
  episodes: dict[str, dict[str, np.ndarray]]  # method -> records (the first num_episodes of num_envs x quota)
  unavailable: dict[str, str]  # method -> why
  checkpoints: dict[str, dict]
  trajectories: dict[str, list[dict]]  # method -> recorded first episodes
  bank: object
  seconds: dict[str, float]
  num_episodes: int = 0  # per method: the count asked for (0: every one of num_envs x quota)

  @property
  def episode_count(self) -> int:
    return self.num_episodes or self.num_envs * self.quota


@dataclasses.dataclass
class SuiteWorlds:
  """A suite's evaluation env and its episode quota, and the policies of the config loaded on it."""
  env: NavigationEvalEnv
  quota: int  # episodes per world: ceil(episodes / worlds)
  max_steps: int  # a method that has not ended quota episodes per world by then fails
  policies: object  # methods.PolicyCache
  episodes: int  # per method: the first `episodes` of worlds x quota count (run_method)


def suite_worlds(cfg: EvalConfig, suite: SuiteConfig, episodes: int, device: str) -> SuiteWorlds:
  from parkoursafe.eval.methods import PolicyCache

  num_envs = min(episodes, cfg.max_num_envs)
  quota = math.ceil(episodes / num_envs)
  env_cfg = suite_env_config(cfg, suite, num_envs)
  t = suite.terrain
  num_terrains = len(t.kinds) * t.num_levels * t.num_variants  # TerrainBank's size
  schedule = episode_schedule(suite.seed, num_terrains, num_envs, quota)
  env = NavigationEvalEnv(env_cfg, schedule, cfg.goal_radius, cfg.skip_passed_waypoints, device=device,
                          waypoint_skip_angle_deg=cfg.waypoint_skip_angle_deg)
  max_steps = int(math.ceil(cfg.max_steps_factor * quota * (env.max_episode_length + 1)))
  return SuiteWorlds(env, quota, max_steps, PolicyCache(cfg.checkpoints, env, avoid_rays=cfg.avoid_rays), episodes)


def progress_bar(total: int, desc: str, enabled: bool = True):
  """A tqdm bar over the episodes of one suite and method (None without tqdm or when disabled)."""
  if not enabled:
    return None
  try:
    from tqdm import tqdm
  except ImportError:
    return None
  return tqdm(total=total, desc=desc, unit="ep", dynamic_ncols=True, leave=True)


def evaluate_suite(cfg: EvalConfig, suite: SuiteConfig, methods: list[str], episodes: int, device: str,
                   log=print, progress: bool = False) -> SuiteResult:
  from parkoursafe.eval.methods import build_method

  worlds = suite_worlds(cfg, suite, episodes, device)
  env, quota, max_steps, policies = worlds.env, worlds.quota, worlds.max_steps, worlds.policies
  result = SuiteResult(suite, env.num_envs, quota, {}, {}, {}, {}, env.bank, {}, worlds.episodes)
  for name in methods:
    try:
      method = build_method(name, policies, cfg.checkpoints, env, cfg.handover_max_speed, cfg.selector_theta,
                             cfg.handover_blend_steps, cfg.selector_rays, cfg.oracle_avoid_hand_back_m)
    except MethodUnavailable as e:
      result.unavailable[name] = str(e)
      log(f"[{suite.name}] {name}: NOT AVAILABLE: {e}")
      continue
    v = cfg.videos
    recorder = (TrajectoryRecorder(env, v.worlds, v.frame_every, env.max_episode_length + 1)
                if v.enabled and name in v.methods and (not v.suites or suite.name in v.suites) else None)
    t0 = time.perf_counter()
    bar = progress_bar(env.num_envs * quota, f"{suite.name} / {name}", progress)
    try:
      ep = run_method(env, method, quota, max_steps, recorder, worlds.episodes, bar)
    finally:
      if bar is not None:
        bar.close()
    result.seconds[name] = time.perf_counter() - t0
    result.episodes[name] = ep
    if recorder is not None:
      result.trajectories[name] = recorder.trajectories()
    log(f"[{suite.name}] {name}: {len(ep['success'])} episodes, success {ep['success'].mean():.1%}, "
        f"{result.seconds[name]:.1f} s")
  result.checkpoints = dict(policies.records)
  return result
