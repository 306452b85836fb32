"""Closed-loop policy switching (paper Eq. 18) as batched navigation methods, and two baselines.

Every method here is a `NavigationMethod` (common interface of evaluation): ``name``, ``reset(mask)``,
``act(obs) -> (N, 12)`` and ``active`` ((N,) long, 0 = parkour, 1 = avoid, after the last act). All run
on the same `SwitchingRuntime`: at every step BOTH policies act on the observation, so their recurrent
states keep advancing and a switch is seamless, and the executed action is picked per world with
torch.where: a decision made on observation t controls the action of step t (control changes hands
within one policy step; with `blend_steps` k > 0 it moves over k steps instead, which measured worse:
results/archive/cpu_teacher_clip48_handover/). No host<->device sync in `act`.

  PolicySelector      Eq. 18: a per-world history of the last n distinct frames (updated only when a new
                      frame arrives, padded with the episode's first frame after a reset, as the dataset's
                      windows are), r_hat = predictor(window), parkour iff r_hat > theta. Optional
                      hysteresis h (off by default, the paper's rule): a world on parkour switches to avoid
                      only when r_hat <= theta - h, one on avoid back only when r_hat > theta + h; the first
                      decision of an episode uses the plain rule. With prefer="avoid" (a predictor of the
                      avoid policy's future, trained on its rollouts: collect.driver avoid) the rule reads
                      avoid iff r_hat > theta, and a world handed to parkour stays there until its episode
                      ends (the latch: the avoid policy stalls short of the goal when handed a slow robot,
                      results/archive/avoid_first_oracle/).
  OracleSelector      knows the terrain: parkour unless the next obstacle ahead of the robot (the nearest
                      active box whose far end is ahead, within `lookahead`) rises more than
                      `climbable_height` above the start surface. Gaps are not judged (no box to measure).
                      With prefer="avoid" the default flips: avoid, unless that box is one the avoid policy's
                      horizontal ray fan cannot see (its top at most `low_height` above the start surface),
                      which only the parkour policy crosses; `hand_back_after` m past its far edge the avoid
                      policy takes the robot back (inf: never). Where the avoid policy is the faster one,
                      this is the switch that spends the least time on the slow policy.
  ReachAvoidSelector  ABS-style, analytic: the reach-avoid value V = (closest ray distance within the
                      frontal cone +-cone_deg) - safe_distance, from the 2-D ray fan; V < 0 (an obstacle
                      closer than safe_distance ahead: a collision is imminent for a policy running straight
                      at it) switches to avoid. ABS learns V from rollouts; this is the hand-made surrogate.
                      The fan is horizontal at base height, so boxes lower than the ray plane do not count.

Any of them takes a `HandoverGate`: a world on the avoid policy is handed back to the parkour policy only
once its base moves no faster than the gate's speed (the parkour policy was trained from rest at
0.4-1.2 m/s and falls when it takes over a robot running at the avoid policy's ~3 m/s).
"""

from __future__ import annotations

import math

import torch
from tensordict import TensorDict

from parkoursafe.selector.features import FeatureExtractor, RefreshClock
from parkoursafe.terrain.ahead import next_box_gap, track_boxes

PARKOUR, AVOID = 0, 1
PREFERENCES = ("parkour", "avoid")  # the policy a switch runs by default


def check_prefer(prefer: str, who: str) -> str:
  if prefer not in PREFERENCES:
    raise ValueError(f"{who} prefer must be one of {PREFERENCES}, got {prefer!r}")
  return prefer


class WindowBuffer:
  """Per-world ring buffer of the last n frames with a head per world (worlds get frames at different
  steps). A reset marks a world pending: its next frame fills the whole window."""

  def __init__(self, num_envs: int, n: int, dim: int, device):
    self.n = int(n)
    self.buf = torch.zeros(num_envs, self.n, dim, device=device)
    self.head = torch.zeros(num_envs, dtype=torch.long, device=device)  # next slot = the oldest entry
    self.pending = torch.ones(num_envs, dtype=torch.bool, device=device)
    self._rows = torch.arange(num_envs, device=device)
    self._offsets = torch.arange(self.n, device=device)

  def reset(self, mask: torch.Tensor) -> None:
    self.pending = self.pending | mask

  def push(self, x: torch.Tensor, mask: torch.Tensor) -> None:
    fill, write = mask & self.pending, mask & ~self.pending
    slot = self.buf[self._rows, self.head]
    self.buf[self._rows, self.head] = torch.where(write[:, None], x, slot)
    self.head = torch.where(write, (self.head + 1) % self.n, self.head)
    self.buf = torch.where(fill[:, None, None], x[:, None, :].expand_as(self.buf), self.buf)
    self.head = torch.where(fill, 0, self.head)
    self.pending = self.pending & ~mask

  def ordered(self) -> torch.Tensor:
    """(N, n, dim), oldest first."""
    idx = (self.head[:, None] + self._offsets) % self.n
    return self.buf.gather(1, idx[:, :, None].expand_as(self.buf))


class HandoverGate:
  """Holds a world on the avoid policy while its planar base speed exceeds `max_speed` (m/s).

  `speed()` returns the (N,) speeds of the worlds at the observation being acted on (in evaluation the
  simulator's base velocity; on a robot its state estimate). Only the avoid -> parkour direction is
  gated: a switch to avoid is never delayed, and a world just reset is free (it starts at rest)."""

  def __init__(self, max_speed: float, speed):
    if not max_speed >= 0:
      raise ValueError(f"handover max_speed must be >= 0 m/s, got {max_speed}")
    self.max_speed, self.speed = float(max_speed), speed

  def __call__(self, use_parkour: torch.Tensor, on_avoid: torch.Tensor) -> torch.Tensor:
    too_fast = self.speed() > self.max_speed
    return use_parkour & ~(on_avoid & too_fast)


class SwitchingRuntime:
  """Both policies act every step; `decide(obs) -> (N,) bool use_parkour` picks per world, and the
  optional `gate` (HandoverGate) may hold a world on avoid. With `blend_steps` k > 0 the executed action
  moves from one policy's to the other's over k steps after a switch (`blended_action`); 0 is the
  paper's instant switch."""

  name = "switching"

  def __init__(self, parkour, avoid, name: str | None = None, gate: HandoverGate | None = None,
               blend_steps: int = 0):
    self.parkour, self.avoid = parkour, avoid
    self.name = name or self.name
    self.gate = gate
    if blend_steps < 0:
      raise ValueError(f"blend_steps must be >= 0, got {blend_steps}")
    self.blend_steps = int(blend_steps)
    self.parkour_weight: torch.Tensor | None = None  # (N,) share of the parkour action in the executed one
    self.active: torch.Tensor | None = None
    # (N,) bool: worlds not acted on since their reset (all of them before the first act); `decide` reads it
    # (a first decision of an episode), the gate frees them, and act clears it after
    self._fresh: torch.Tensor | None = None

  def reset(self, mask: torch.Tensor) -> None:
    self.parkour.reset(mask)
    self.avoid.reset(mask)
    self._fresh = torch.ones_like(mask) if self._fresh is None else self._fresh | mask
    self._on_reset(mask)

  @torch.no_grad()
  def act(self, obs: TensorDict) -> torch.Tensor:
    a_parkour = self.parkour.act(obs)  # first: the parkour policy's depth latent then encodes this observation
    a_avoid = self.avoid.act(obs)
    if self._fresh is None:
      self._fresh = torch.ones(a_parkour.shape[0], dtype=torch.bool, device=a_parkour.device)
    use_parkour = self.decide(obs)
    if self.gate is not None and self.active is not None:
      use_parkour = self.gate(use_parkour, (self.active == AVOID) & ~self._fresh)
    self.active = torch.where(use_parkour, PARKOUR, AVOID)
    if self.blend_steps == 0:
      action = torch.where(use_parkour[:, None], a_parkour, a_avoid)
    else:
      prev = self.parkour_weight if self.parkour_weight is not None else use_parkour.float()
      self.parkour_weight = blend_weight(prev, use_parkour, self._fresh, self.blend_steps)
      action = blended_action(a_parkour, a_avoid, self.parkour_weight)
    self._fresh.zero_()
    return action

  def decide(self, obs: TensorDict) -> torch.Tensor:
    raise NotImplementedError

  def _on_reset(self, mask: torch.Tensor) -> None:
    pass


def blend_weight(prev: torch.Tensor, use_parkour: torch.Tensor, fresh: torch.Tensor, steps: int) -> torch.Tensor:
  """(N,) parkour weight after one step: it moves 1/steps towards the decision (1 parkour, 0 avoid); a
  world just reset starts at its decision."""
  target = use_parkour.to(prev.dtype)
  step = torch.clamp(target - prev, -1.0 / steps, 1.0 / steps)
  return torch.where(fresh, target, prev + step)


def blended_action(a_parkour: torch.Tensor, a_avoid: torch.Tensor, parkour_weight: torch.Tensor) -> torch.Tensor:
  """(N, 12) w * a_parkour + (1 - w) * a_avoid per world."""
  w = parkour_weight[:, None]
  return w * a_parkour + (1.0 - w) * a_avoid


def hysteresis_rule(value: torch.Tensor, theta: float, h: float, on_parkour: torch.Tensor,
                    fresh: torch.Tensor) -> torch.Tensor:
  """Eq. 18 (h = 0: parkour iff value > theta) with an optional dead band of +-h around theta for worlds
  that already decided once (fresh: no decision yet this episode -> the plain rule)."""
  plain = value > theta
  if h <= 0:
    return plain
  keep = torch.where(on_parkour, value > theta - h, value > theta + h)
  return torch.where(fresh, plain, keep)


class PolicySelector(SwitchingRuntime):
  """Eq. 18 with a trained reward predictor (see the module docstring)."""

  name = "selector"

  def __init__(self, parkour, avoid, predictor, theta: float, features: FeatureExtractor, clock: RefreshClock,
               hysteresis: float = 0.0, name: str | None = None, gate: HandoverGate | None = None,
               blend_steps: int = 0, prefer: str = "parkour"):
    super().__init__(parkour, avoid, name, gate, blend_steps)
    self.predictor = predictor.eval()
    self.theta, self.hysteresis = float(theta), float(hysteresis)
    if not math.isfinite(self.theta) and self.hysteresis > 0:
      raise ValueError("hysteresis needs a finite theta")
    self.prefer = check_prefer(prefer, "selector")
    if prefer == "avoid" and self.hysteresis > 0:
      raise ValueError("the avoid-first rule latches on parkour; it takes no hysteresis")
    self.latched: torch.Tensor | None = None  # (N,) bool: avoid-first worlds handed to parkour this episode
    self.features, self.clock = features, clock
    self.window: WindowBuffer | None = None
    self.r_hat: torch.Tensor | None = None

  @classmethod
  def from_file(cls, path, parkour, avoid, env, depth2ray=None, hysteresis: float = 0.0, name: str | None = None,
                gate: HandoverGate | None = None, blend_steps: int = 0):
    """A selector from a trained cell's predictor.pt (its input kind, n and theta), on `env`'s frame clock."""
    from parkoursafe.selector.train import load_predictor

    predictor, theta, record = load_predictor(path, device=env.device)
    features = FeatureExtractor(record["input"], parkour=parkour if record["input"] == "depth_latent" else None,
                                depth2ray=depth2ray, camera=getattr(env, "depth_camera", None))
    return cls(parkour, avoid, predictor, theta, features, RefreshClock(env), hysteresis,
               name or f"selector_{record['model']}_n{record['history']}_{record['input']}", gate, blend_steps,
               prefer=predictor_driver(record))

  def _lazy(self, x: torch.Tensor) -> None:
    if self.window is None:
      n = x.shape[0]
      self.window = WindowBuffer(n, self.predictor.history, x.shape[1], x.device)
      self.active = torch.full((n,), PARKOUR, dtype=torch.long, device=x.device)
      self.latched = torch.zeros(n, dtype=torch.bool, device=x.device)

  def _on_reset(self, mask: torch.Tensor) -> None:
    if self.window is not None:
      self.window.reset(mask)
    if self.latched is not None:
      self.latched = self.latched & ~mask

  def decide(self, obs: TensorDict) -> torch.Tensor:
    x = self.features(obs)
    self._lazy(x)
    self.window.push(x, self.clock.advance(self._fresh))  # a reset world's first frame is always new
    self.r_hat = self.predictor(self.window.ordered())
    if self.prefer == "avoid":  # _on_reset has cleared the latch of every world just reset
      self.latched = avoid_first_rule(self.r_hat, self.theta, self.latched)
      return self.latched
    return hysteresis_rule(self.r_hat, self.theta, self.hysteresis, self.active == PARKOUR, self._fresh)


def avoid_first_rule(r_hat_avoid: torch.Tensor, theta: float, latched: torch.Tensor) -> torch.Tensor:
  """(N,) use_parkour of the avoid-first switch: parkour once the avoid policy's predicted future falls to
  theta or below, and from then on (latched) until the episode ends."""
  return latched | (r_hat_avoid <= theta)


def latent_student_sha256(record: dict) -> str | None:
  """sha256 of the depth student whose latent a depth-latent predictor reads: the student of its dataset
  (``latent_student_sha256``, recorded since) or, for older cells and theta-only cells, the student its
  closed loop ran; None when the record says neither."""
  metrics = record.get("metrics") or {}
  if metrics.get("latent_student_sha256"):
    return metrics["latent_student_sha256"]
  parkour = ((metrics.get("closed_loop") or {}).get("checkpoints") or {}).get("parkour") or {}
  sha = parkour.get("sha256")
  return sha if isinstance(sha, str) else None


def predictor_driver(record: dict) -> str:
  """Whose future a saved predictor predicts ("parkour" unless its training record says "avoid")."""
  return (record.get("metrics") or {}).get("driver", "parkour")


class OracleSelector(SwitchingRuntime):
  """Knows each world's terrain (the env's terrain bank) and whether the next obstacle is climbable."""

  name = "oracle"

  def __init__(self, env, parkour, avoid, climbable_height: float = 0.45, lookahead: float = 100.0,
               name: str | None = None, gate: HandoverGate | None = None, blend_steps: int = 0,
               prefer: str = "parkour", low_height: float = 0.25, hand_back_after: float = 0.6):
    super().__init__(parkour, avoid, name, gate, blend_steps)
    check_prefer(prefer, "oracle")
    if not 0 < low_height <= climbable_height:
      raise ValueError(f"oracle low_height must lie in (0, climbable_height={climbable_height}], got {low_height}")
    if not hand_back_after >= 0:  # inf: the parkour policy keeps the robot to the goal
      raise ValueError(f"oracle hand_back_after must be >= 0 m (inf: never), got {hand_back_after}")
    self.env, self.climbable_height, self.lookahead = env, float(climbable_height), float(lookahead)
    self.prefer, self.low_height, self.hand_back_after = prefer, float(low_height), float(hand_back_after)
    bank = env.bank.to_torch(env.device)
    self.x_start, self.x_end, self.active_box, tops = track_boxes(bank)
    self.infeasible = self.active_box & (tops > self.climbable_height)  # (B, K)
    self.low = self.active_box & (tops <= self.low_height)  # (B, K): under the avoid policy's ray fan

  def _nearest_box_within_lookahead(self, kind: torch.Tensor, past_far_edge: float = 0.0) -> torch.Tensor:
    """(N,) bool: the nearest box ahead lies within lookahead and is of `kind` ((B, K) per terrain bank
    box). A box counts as ahead until the base is `past_far_edge` m past its far edge."""
    terrain = self.env.sim.world_terrain
    gap, nearest = next_box_gap(self.x_start[terrain], self.x_end[terrain] + past_far_edge,
                                self.active_box[terrain], self.env.base_pos[:, 0])
    return (gap < self.lookahead) & kind[terrain].gather(1, nearest[:, None]).squeeze(1)

  def next_obstacle_feasible(self) -> torch.Tensor:
    """(N,) bool: no box ahead within lookahead, or the nearest one ahead is climbable."""
    return ~self._nearest_box_within_lookahead(self.infeasible)

  def next_obstacle_low(self) -> torch.Tensor:
    """(N,) bool: the nearest box ahead lies within lookahead and is low (top <= low_height), until the base is
    `hand_back_after` m past its far edge (the hind legs are still on it before; inf: to the end of the track)."""
    return self._nearest_box_within_lookahead(self.low, self.hand_back_after)

  def decide(self, obs: TensorDict) -> torch.Tensor:
    return self.next_obstacle_low() if self.prefer == "avoid" else self.next_obstacle_feasible()


class ReachAvoidSelector(SwitchingRuntime):
  """Analytic reach-avoid switch on the 2-D ray fan (see the module docstring)."""

  name = "reach_avoid"

  def __init__(self, parkour, avoid, ray_angles, rays: FeatureExtractor, safe_distance: float = 1.0,
               cone_deg: float = 25.0, hysteresis: float = 0.0, name: str | None = None,
               gate: HandoverGate | None = None, blend_steps: int = 0):
    super().__init__(parkour, avoid, name, gate, blend_steps)
    angles = torch.as_tensor(ray_angles, dtype=torch.float32)
    self.frontal = torch.nonzero(angles.abs() <= math.radians(cone_deg) + 1e-6).squeeze(1)  # index: no mask sync
    if len(self.frontal) == 0:
      raise ValueError(f"no ray within +-{cone_deg} deg of the heading")
    if rays.kind not in ("ray", "depth_image"):
      raise ValueError("ReachAvoidSelector needs encoded rays: a FeatureExtractor of kind 'ray' or 'depth_image'")
    self.rays, self.safe_distance, self.hysteresis = rays, float(safe_distance), float(hysteresis)
    self.value: torch.Tensor | None = None

  def reach_avoid_value(self, obs: TensorDict) -> torch.Tensor:
    """(N,) metres of frontal clearance beyond safe_distance (< 0: switch to avoid)."""
    dist = torch.exp2(self.rays(obs))  # inverse of the fan's log2 encoding (sensors.kernels.ray_encoding)
    if self.frontal.device != dist.device:
      self.frontal = self.frontal.to(dist.device)
    return dist.index_select(1, self.frontal).min(dim=1).values - self.safe_distance

  def decide(self, obs: TensorDict) -> torch.Tensor:
    self.value = self.reach_avoid_value(obs)
    if self.active is None:
      self.active = torch.full_like(self.value, PARKOUR, dtype=torch.long)
    return hysteresis_rule(self.value, 0.0, self.hysteresis, self.active == PARKOUR, self._fresh)
