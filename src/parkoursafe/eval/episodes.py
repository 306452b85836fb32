"""Per-episode navigation records and their summary with 95 % confidence intervals.

`PolicyUsageTracker` counts, per world and batched on the device, the policy steps spent in each
policy (0 = parkour, 1 = avoid) and the switches between them within the running episode.
`summarize` turns the records of one method into the paper's metrics (success rate, completion
time of successful episodes) and ours (collision rate, episode cost, time shares, switches,
failure kinds), Wilson intervals for rates and bootstrap intervals for means.
"""

from __future__ import annotations

import numpy as np
import torch

from parkoursafe.stats import bootstrap_mean_ci, wilson_interval

OUTCOMES = ("success", "fall", "stall", "timeout")


class PolicyUsageTracker:
  """Policy steps per policy and switches, per world, for the episode each world is running.

  Call `record(active, base_x)` once per policy step with the policies that acted (and the base x they
  acted at), then `take(done)` for the worlds whose episode ended in that step (it returns their counts
  and clears them). The first decision of an episode is not a switch. `first_avoid_x` is the base x at
  the avoid policy's first step of the episode (NaN before it): how much room a hand-over left;
  `first_parkour_x` and `first_parkour_speed` (planar base speed, when `record` is given it) those of the
  parkour policy's first step: where, and how fast, an avoid-first switch handed the robot over."""

  def __init__(self, num_envs: int, device):
    self.steps = torch.zeros(num_envs, 2, dtype=torch.long, device=device)  # (parkour, avoid)
    self.switches = torch.zeros(num_envs, dtype=torch.long, device=device)
    self.prev = torch.full((num_envs,), -1, dtype=torch.long, device=device)
    self.first_avoid_x = torch.full((num_envs,), float("nan"), device=device)
    self.first_parkour_x = torch.full_like(self.first_avoid_x, float("nan"))
    self.first_parkour_speed = torch.full_like(self.first_avoid_x, float("nan"))

  def record(self, active: torch.Tensor, base_x: torch.Tensor, speed: torch.Tensor | None = None) -> None:
    active = active.long()
    self.switches += ((self.prev >= 0) & (active != self.prev)).long()
    self.steps += torch.stack([active == 0, active == 1], dim=1).long()
    self.prev = active.clone()
    x = base_x.to(self.first_avoid_x.dtype)
    first = (active == 1) & torch.isnan(self.first_avoid_x)
    self.first_avoid_x = torch.where(first, x, self.first_avoid_x)
    first = (active == 0) & torch.isnan(self.first_parkour_x)
    self.first_parkour_x = torch.where(first, x, self.first_parkour_x)
    if speed is not None:
      self.first_parkour_speed = torch.where(first, speed.to(x.dtype), self.first_parkour_speed)

  def reset(self, mask: torch.Tensor) -> None:
    self.steps.masked_fill_(mask[:, None], 0)
    self.switches.masked_fill_(mask, 0)
    self.prev.masked_fill_(mask, -1)
    for buf in (self.first_avoid_x, self.first_parkour_x, self.first_parkour_speed):
      buf.masked_fill_(mask, float("nan"))

  def take(self, done: torch.Tensor) -> dict[str, torch.Tensor]:
    """Counts of the episodes ending now (all worlds; read the `done` entries), then clears them."""
    steps = self.steps.sum(dim=1).clamp(min=1).float()
    out = {"parkour_share": self.steps[:, 0].float() / steps, "avoid_share": self.steps[:, 1].float() / steps,
           "switches": self.switches.clone(), "policy_steps": self.steps.sum(dim=1),
           "first_avoid_x": self.first_avoid_x.clone(), "first_parkour_x": self.first_parkour_x.clone(),
           "first_parkour_speed": self.first_parkour_speed.clone()}
    self.reset(done)
    return out


def outcome_of(success: np.ndarray, fell: np.ndarray, stalled: np.ndarray) -> np.ndarray:
  """One label per episode: success, fall (failure termination other than a stall), stall, or timeout."""
  out = np.full(len(success), "timeout", dtype=object)
  out[stalled] = "stall"
  out[fell & ~stalled] = "fall"
  out[success] = "success"
  return out


def summarize(ep: dict[str, np.ndarray]) -> dict:
  """The metrics of one method on one suite. `ep` holds per-episode arrays: success, collided,
  cost, episode_time, parkour_share, avoid_share, switches, outcome."""
  n = len(ep["success"])
  success = ep["success"].astype(bool)
  out = {"episodes": n, "successes": int(success.sum()),
         "success_rate": wilson_interval(int(success.sum()), n),
         "completion_time_s": bootstrap_mean_ci(ep["episode_time"][success]),
         "collision_rate": wilson_interval(int(ep["collided"].astype(bool).sum()), n),
         "episode_cost": bootstrap_mean_ci(ep["cost"]),
         "parkour_share": bootstrap_mean_ci(ep["parkour_share"]),
         "avoid_share": bootstrap_mean_ci(ep["avoid_share"]),
         "switches": bootstrap_mean_ci(ep["switches"])}
  for kind in OUTCOMES[1:]:
    out[f"{kind}_rate"] = wilson_interval(int((ep["outcome"] == kind).sum()), n)
  return out
