"""Where the boxes of a track lie relative to a robot on it (torch, batched over worlds): the geometry the
oracle switches, the hand-over lead-in of DAgger and the selector's low-box label read."""

from __future__ import annotations

import math

import torch


def box_tops(quat: torch.Tensor, pos: torch.Tensor, half: torch.Tensor) -> torch.Tensor:
  """(..., K) highest z of each (possibly rotated) box: pos_z + sum_j |R_zj| half_j."""
  w, x, y, z = quat.unbind(-1)
  r_z = torch.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], dim=-1)
  return pos[..., 2] + (r_z.abs() * half).sum(-1)


def next_box_gap(x_start: torch.Tensor, x_end: torch.Tensor, active: torch.Tensor,
                 x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
  """For (E, K) box spans along the track and (E,) base x: the distance from x to the near edge of the
  nearest active box whose far edge lies ahead (negative beside a box; inf where none lies ahead), and
  that box's index."""
  ahead = active & (x_end > x[:, None])
  gap = torch.where(ahead, x_start - x[:, None], torch.full_like(x_start, math.inf))
  nearest = gap.argmin(dim=1)
  return gap.gather(1, nearest[:, None]).squeeze(1), nearest


def low_box_gap(x_start: torch.Tensor, x_end: torch.Tensor, active: torch.Tensor, low: torch.Tensor,
                x: torch.Tensor) -> torch.Tensor:
  """(E,) next_box_gap where the nearest box ahead is low (`low` (E, K): its top at most the avoid policy's
  ray fan), inf where it is not or no box lies ahead: the oracle's avoid-first rule hands over iff this is
  below its lookahead."""
  gap, nearest = next_box_gap(x_start, x_end, active, x)
  return torch.where(low.gather(1, nearest[:, None]).squeeze(1), gap, torch.full_like(gap, math.inf))


def track_boxes(bank: dict) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
  """(B, K) near-edge x, far-edge x, active flag and top above the start surface of every box of every
  terrain, from `TerrainBank.to_torch()`: the tracks run along +x."""
  x, half = bank["pos"][..., 0], bank["half"][..., 0]
  tops = box_tops(bank["quat"], bank["pos"], bank["half"]) - bank["start_height"][:, None]
  return x - half, x + half, bank["active"], tops
