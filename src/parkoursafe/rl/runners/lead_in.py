"""DAgger on the avoid-first hand-over: the avoid policy drives the start of an episode, the student the rest.

The deployable avoid-first system (configs/eval/paper_deployable_avoid_first.yaml) runs the avoid policy
(~3 m/s, its own gait) until the selector hands the robot to the depth student in front of a box, and the
student keeps it to the goal. A student distilled only from episodes it started itself at rest (or from a
base thrown forward from the default pose: `ParkourTaskConfig.start_speed_range`) never visits the states
it is handed there. With a lead-in, an episode on one of `kinds` (a share `fraction` of them) starts with
the avoid policy stepping; once the near edge of the next box ahead is closer than a distance drawn per
episode from `handover_distance` (or no box lies ahead) the student takes over for good. The student's
depth encoder steps all along (its recurrent state at the hand-over is the one the system's student has),
and the DAgger loss scores only the steps the student drives.

Deliberate difference from the deployed system, measured: the lead-in's avoid actions go through the
training env's action clip (the teacher's 4.8 units), where the evaluation leaves them unclipped. On
`mixed_val` the avoid policy exceeds 4.8 in 0.005 % of its action values.
"""

from __future__ import annotations

import dataclasses

import torch

from parkoursafe.config import bounded
from parkoursafe.terrain.ahead import next_box_gap, track_boxes

Range = tuple[float, float]


@dataclasses.dataclass(frozen=True)
class AvoidLeadInConfig:
  avoid_policy: str = ""  # the avoid policy export (TorchScript/ONNX) on obs["avoid"]; "": no lead-in
  kinds: tuple[str, ...] = ("obstacle_track",)  # terrain kinds whose episodes may start under the avoid policy
  fraction: float = bounded(1.0, 0.0, 1.0)  # share of those episodes that do
  handover_distance: Range = bounded((1.0, 3.0), 0.0, 20.0)  # m from the next box's near edge, U(lo, hi)
  seed: int = bounded(0, 0, None)

  def __post_init__(self):
    if self.handover_distance[0] > self.handover_distance[1]:
      raise ValueError("handover_distance: low end above the high end")
    if self.avoid_policy and not self.kinds:
      raise ValueError("kinds: empty; name the terrain kinds whose episodes start under the avoid policy")

  @property
  def enabled(self) -> bool:
    return bool(self.avoid_policy)


def lead_in_continues(driving: torch.Tensor, gap: torch.Tensor, handover_at: torch.Tensor) -> torch.Tensor:
  """(N,) bool: the avoid policy keeps the robot, i.e. it had it and the next box ahead is still at least
  `handover_at` m away (gap: metres to its near edge, inf where no box lies ahead, which hands over too)."""
  return driving & torch.isfinite(gap) & (gap >= handover_at)


class AvoidLeadIn:
  """Per-world lead-in state on a ParkourEnv with the ray fan on (obs["avoid"]): `driving` (N,) bool.
  `update()` before acting hands over the worlds that reached their distance; `act(obs)` is the avoid
  policy's action; `start(mask)` after a step draws the new episodes' lead-ins (the env has reset them)."""

  def __init__(self, cfg: AvoidLeadInConfig, env, device, rank: int = 0):
    from parkoursafe import resources
    from parkoursafe.rl.models.policies import AvoidPolicy

    obs = env.get_observations()
    if "avoid" not in obs.keys():
      raise ValueError("distill.lead_in needs the avoid policy's observation: set env.obs.use_rays: true")
    missing = [k for k in cfg.kinds if k not in env.bank.kinds]
    if missing:
      raise ValueError(f"distill.lead_in.kinds: {missing} not among the env's terrain kinds {list(env.bank.kinds)}")
    self.cfg, self.env, self.device = cfg, env, torch.device(device)
    self.policy = AvoidPolicy(resources.resolve(cfg.avoid_policy), device=self.device)
    self.policy.check_fits(obs, env.num_actions)
    bank = env.bank.to_torch(self.device)
    self.x_start, self.x_end, self.active, _ = track_boxes(bank)
    kind_ok = torch.tensor([k in cfg.kinds for k in env.bank.kinds], device=self.device)
    self.kind_ok = kind_ok[bank["kind_id"]]  # (B,)
    self.gen = torch.Generator(device=self.device)
    self.gen.manual_seed(cfg.seed + 7919 * rank)
    n = env.num_envs
    self.driving = torch.zeros(n, dtype=torch.bool, device=self.device)
    self.handover_at = torch.zeros(n, device=self.device)
    self.start(torch.ones(n, dtype=torch.bool, device=self.device))

  def start(self, mask: torch.Tensor) -> None:
    """Draws the lead-in of the worlds in `mask` (episodes that just began, on their new terrains)."""
    n = self.env.num_envs
    u = torch.rand(n, device=self.device, generator=self.gen)
    lo, hi = self.cfg.handover_distance
    d = lo + (hi - lo) * torch.rand(n, device=self.device, generator=self.gen)
    drive = self.kind_ok[self.env.sim.world_terrain] & (u < self.cfg.fraction)
    self.driving = torch.where(mask, drive, self.driving)
    self.handover_at = torch.where(mask, d, self.handover_at)

  def update(self) -> torch.Tensor:
    """Hands over where the next box came within the drawn distance; returns `driving`."""
    terrain = self.env.sim.world_terrain
    gap, _ = next_box_gap(self.x_start[terrain], self.x_end[terrain], self.active[terrain], self.env.base_pos[:, 0])
    self.driving = lead_in_continues(self.driving, gap, self.handover_at)
    return self.driving

  def act(self, obs) -> torch.Tensor:
    return self.policy.act(obs)

  def state_dict(self) -> dict:
    return {"driving": self.driving.clone(), "handover_at": self.handover_at.clone(), "rng": self.gen.get_state()}

  def load_state_dict(self, state: dict) -> None:
    self.driving = state["driving"].to(self.device).clone()
    self.handover_at = state["handover_at"].to(self.device).clone()
    self.gen.set_state(state["rng"].cpu())

  @property
  def record(self) -> dict:
    return {"avoid_policy": str(self.policy.path), "avoid_sha256": self.policy.sha256}

