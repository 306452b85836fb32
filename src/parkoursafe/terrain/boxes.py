"""Box terrains: a fixed number K of boxes per world plus an infinite ground plane.

Every terrain of a run has the same K box slots, so the simulator can hold one (nworld, K)
batch of box geoms and only rewrite their poses and sizes; slots a terrain does not use are
"parked" far below the ground where nothing can touch or see them.

Quaternions are MuJoCo order (w, x, y, z).
"""

from __future__ import annotations

import dataclasses

import numpy as np

PARK_Z = -50.0  # parked slots sit here, far below any pit floor
PARK_HALF = 0.01  # half size of a parked box (tiny but > 0: MuJoCo rejects zero sizes)
IDENTITY_QUAT = np.array([1.0, 0.0, 0.0, 0.0])


# ----------------------------------------------------------------------------- rotations


def yaw_quat(yaw) -> np.ndarray:
  """Rotation about +z by ``yaw`` (rad); scalar -> (4,), array (...) -> (..., 4)."""
  return rpy_quat(0.0, 0.0, yaw)


def rpy_quat(roll, pitch, yaw) -> np.ndarray:
  """Roll about x, then pitch about y, then yaw about z (fixed axes): R = Rz(yaw) Ry(pitch) Rx(roll).

  Broadcasts over array arguments; returns (..., 4) unit quaternions (w, x, y, z).
  """
  r, p, y = np.broadcast_arrays(*(0.5 * np.asarray(a, dtype=np.float64) for a in (roll, pitch, yaw)))
  cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
  return np.stack(
    [
      cr * cp * cy + sr * sp * sy,
      sr * cp * cy - cr * sp * sy,
      cr * sp * cy + sr * cp * sy,
      cr * cp * sy - sr * sp * cy,
    ],
    axis=-1,
  )


def quat_to_mat(quat) -> np.ndarray:
  """(..., 4) quaternions (w, x, y, z) -> (..., 3, 3) rotation matrices (normalises first)."""
  q = np.asarray(quat, dtype=np.float64)
  q = q / np.linalg.norm(q, axis=-1, keepdims=True)
  w, x, y, z = np.moveaxis(q, -1, 0)
  rows = [
    [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
    [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
    [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
  ]
  return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


# ----------------------------------------------------------------------------- terrain


@dataclasses.dataclass(frozen=True, eq=False)
class BoxTerrain:
  """One terrain: K box slots, a ground plane, a start pose and waypoints. Arrays are read-only."""

  pos: np.ndarray  # (K, 3) box centres, world frame (m)
  half: np.ndarray  # (K, 3) half sizes (m), all > 0
  quat: np.ndarray  # (K, 4) unit quaternions (w, x, y, z)
  active: np.ndarray  # (K,) bool; inactive slots are parked
  ground_z: float  # height of the infinite ground plane (the pit floor for gaps)
  start: np.ndarray  # (3,) x, y, yaw of the robot start
  start_height: float  # z of the walkable surface under the start
  goal: np.ndarray  # (2,) x, y of the final goal
  waypoints: np.ndarray  # (W, 2) x, y along the track; waypoints[-1] == goal
  kind: str
  difficulty: float

  def __post_init__(self):
    arrays = dict(
      pos=(np.float64, (-1, 3)),
      half=(np.float64, (-1, 3)),
      quat=(np.float64, (-1, 4)),
      active=(np.bool_, (-1,)),
      start=(np.float64, (3,)),
      goal=(np.float64, (2,)),
      waypoints=(np.float64, (-1, 2)),
    )
    for name, (dtype, shape) in arrays.items():
      a = np.array(getattr(self, name), dtype=dtype)  # a private copy, so read-only is safe
      if a.ndim != len(shape) or any(s not in (-1, n) for s, n in zip(shape, a.shape)):
        raise ValueError(f"BoxTerrain.{name}: expected shape {shape}, got {a.shape}")
      a.setflags(write=False)
      object.__setattr__(self, name, a)
    k = self.pos.shape[0]
    if not (self.half.shape[0] == self.quat.shape[0] == self.active.shape[0] == k):
      raise ValueError("BoxTerrain: pos, half, quat and active must have the same number of slots")
    if len(self.waypoints) == 0:
      raise ValueError("BoxTerrain.waypoints: needs at least one waypoint (the goal)")
    object.__setattr__(self, "ground_z", float(self.ground_z))
    object.__setattr__(self, "start_height", float(self.start_height))
    object.__setattr__(self, "difficulty", float(self.difficulty))

  @property
  def num_boxes(self) -> int:
    return int(self.active.sum())


def park_unused(pos, half, quat, max_boxes: int, kind: str):
  """Pads n boxes to ``max_boxes`` slots with parked boxes.

  Returns (pos (K,3), half (K,3), quat (K,4), active (K,)). Raises ValueError naming the
  terrain kind when n > max_boxes.
  """
  pos = np.asarray(pos, dtype=np.float64).reshape(-1, 3)
  half = np.asarray(half, dtype=np.float64).reshape(-1, 3)
  quat = np.asarray(quat, dtype=np.float64).reshape(-1, 4)
  n = len(pos)
  if not (len(half) == len(quat) == n):
    raise ValueError(f"terrain '{kind}': pos, half and quat disagree on the number of boxes")
  if n > max_boxes:
    raise ValueError(
      f"terrain '{kind}' needs {n} boxes but max_boxes={max_boxes}; "
      "raise terrain.max_boxes or use fewer obstacles"
    )
  if n and np.any(half <= 0):
    raise ValueError(f"terrain '{kind}': every box half size must be > 0")
  out_pos = np.tile([0.0, 0.0, PARK_Z], (max_boxes, 1))
  out_half = np.full((max_boxes, 3), PARK_HALF)
  out_quat = np.tile(IDENTITY_QUAT, (max_boxes, 1))
  active = np.zeros(max_boxes, dtype=bool)
  out_pos[:n], out_half[:n], active[:n] = pos, half, True
  out_quat[:n] = quat / np.linalg.norm(quat, axis=-1, keepdims=True)
  return out_pos, out_half, out_quat, active


def make_terrain(
  kind: str,
  difficulty: float,
  *,
  pos,
  half,
  quat=None,
  max_boxes: int,
  ground_z: float = 0.0,
  start,
  start_height: float = 0.0,
  waypoints,
) -> BoxTerrain:
  """Builds a BoxTerrain from the n used boxes (quat defaults to identity); goal = last waypoint."""
  pos = np.asarray(pos, dtype=np.float64).reshape(-1, 3)
  if quat is None:
    quat = np.tile(IDENTITY_QUAT, (len(pos), 1))
  p, h, q, active = park_unused(pos, half, quat, max_boxes, kind)
  waypoints = np.asarray(waypoints, dtype=np.float64).reshape(-1, 2)
  return BoxTerrain(
    pos=p, half=h, quat=q, active=active, ground_z=ground_z, start=start,
    start_height=start_height, goal=waypoints[-1], waypoints=waypoints, kind=kind,
    difficulty=difficulty,
  )


# ----------------------------------------------------------------------------- geometry

_CORNER_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64)


def box_corners(terrain: BoxTerrain) -> np.ndarray:
  """(K, 8, 3) world-frame corners of every slot (parked slots included; mask with ``active``)."""
  local = _CORNER_SIGNS[None] * terrain.half[:, None, :]  # (K, 8, 3)
  rot = quat_to_mat(terrain.quat)  # (K, 3, 3)
  return terrain.pos[:, None, :] + np.einsum("kij,kcj->kci", rot, local)


def surface_height(terrain: BoxTerrain, xy) -> np.ndarray:
  """(P, 2) points -> (P,) height of the highest walkable surface along each vertical line.

  That is the top of the highest active box the vertical line through the point meets (exact for
  any rotation: a slab test in the box frame), and never below the ground plane.
  """
  xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
  out = np.full(len(xy), terrain.ground_z)
  idx = np.flatnonzero(terrain.active)
  if len(idx) == 0 or len(xy) == 0:
    return out
  c, h = terrain.pos[idx], terrain.half[idx]
  rot = quat_to_mat(terrain.quat[idx])  # (n, 3, 3), columns = box axes in the world
  # Line p(t) = (x, y, t). In the box frame: o + t * d with o = R^T (p(0) - c), d = R^T e_z.
  p0 = np.concatenate([xy, np.zeros((len(xy), 1))], axis=1)
  o = np.einsum("pni,nij->pnj", p0[:, None, :] - c[None], rot)  # (P, n, 3)
  d = np.broadcast_to(rot[:, 2, :][None], o.shape)  # (P, n, 3)
  parallel = np.abs(d) < 1e-12  # the line never crosses this slab's faces
  inside = np.abs(o) <= h[None]
  safe_d = np.where(parallel, 1.0, d)
  t1, t2 = (-h[None] - o) / safe_d, (h[None] - o) / safe_d
  lo = np.where(parallel, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
  hi = np.where(parallel, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
  t_in, t_out = lo.max(axis=-1), hi.min(axis=-1)  # (P, n)
  top = np.where(t_in <= t_out, t_out, -np.inf).max(axis=-1)
  return np.maximum(out, top)
