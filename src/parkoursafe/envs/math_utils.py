"""Batched quaternion helpers (MuJoCo order: w, x, y, z), torch."""

from __future__ import annotations

import math

import torch


def quat_rotate_inverse(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
  """Rotates world vectors v (N,3) into the frame of q (N,4): R(q)^T v."""
  w, xyz = q[:, :1], q[:, 1:]
  t = 2.0 * torch.cross(xyz, v, dim=1)
  return v - w * t + torch.cross(xyz, t, dim=1)


def quat_rotate(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
  """R(q) v."""
  w, xyz = q[:, :1], q[:, 1:]
  t = 2.0 * torch.cross(xyz, v, dim=1)
  return v + w * t + torch.cross(xyz, t, dim=1)


def yaw_of(q: torch.Tensor) -> torch.Tensor:
  """Heading angle of the body x axis projected on the ground plane."""
  w, x, y, z = q.unbind(dim=1)
  return torch.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def roll_pitch_of(q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
  w, x, y, z = q.unbind(dim=1)
  roll = torch.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
  pitch = torch.asin(torch.clamp(2.0 * (w * y - z * x), -1.0, 1.0))
  return roll, pitch


def wrap_to_pi(a: torch.Tensor) -> torch.Tensor:
  return torch.remainder(a + math.pi, 2.0 * math.pi) - math.pi


def rotate_xy(v: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
  """World xy vectors (N,2) into the yaw frame (rotation by -yaw)."""
  c, s = torch.cos(yaw), torch.sin(yaw)
  return torch.stack((c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1]), dim=1)
