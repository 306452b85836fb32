"""TerrainBank: every (kind, level, variant) terrain generated once at start-up and stacked.

The simulator picks terrains on the device by flat index ``((kind * L) + level) * V + variant``;
``index``/``unravel`` are plain arithmetic, so they work on ints, numpy and torch integer arrays.
"""

from __future__ import annotations

import numpy as np

from parkoursafe.config import validate
from parkoursafe.terrain.boxes import BoxTerrain
from parkoursafe.terrain.config import KINDS, TerrainBankConfig
from parkoursafe.terrain.generators import generate

ARRAY_FIELDS = ("pos", "half", "quat", "active", "ground_z", "start", "start_height", "goal", "waypoints")


def variant_seed(bank_seed: int, kind: str, level: int, variant: int) -> int:
  """Generator seed of one bank cell. Uses the kind's index in the global KINDS registry, so a
  terrain does not change when other kinds are added to or removed from a bank."""
  ss = np.random.SeedSequence([int(bank_seed), KINDS.index(kind), int(level), int(variant)])
  return int(ss.generate_state(1, dtype=np.uint64)[0])


class TerrainBank:
  """Stacked terrains, B = num_kinds * L * V. Arrays (read-only numpy):

  pos (B,K,3), half (B,K,3), quat (B,K,4), active (B,K), ground_z (B,), start (B,3),
  start_height (B,), goal (B,2), waypoints (B,W,2), kind_id (B,), level (B,), difficulty (B,).
  ``kind_id`` indexes ``self.kinds`` (the bank's own order).
  """

  def __init__(self, cfg: TerrainBankConfig | None = None):
    cfg = TerrainBankConfig() if cfg is None else cfg
    validate(cfg, "<TerrainBankConfig>")
    self.cfg = cfg
    self.kinds: tuple[str, ...] = tuple(cfg.kinds)
    self.num_kinds, self.num_levels, self.num_variants = len(self.kinds), cfg.num_levels, cfg.num_variants
    L = self.num_levels
    if cfg.difficulties:
      self.level_difficulty = np.array(cfg.difficulties, dtype=np.float64)
    else:
      self.level_difficulty = np.arange(L, dtype=np.float64) / max(L - 1, 1)
    self.level_difficulty.setflags(write=False)

    # Start-up only: Python loops are fine here, never in the step path.
    terrains: list[BoxTerrain] = []
    for name in self.kinds:
      for level in range(L):
        for variant in range(self.num_variants):
          seed = variant_seed(cfg.seed, name, level, variant)
          terrains.append(generate(name, seed, self.level_difficulty[level], cfg.terrain))
    for f in ARRAY_FIELDS:
      setattr(self, f, np.stack([np.asarray(getattr(t, f)) for t in terrains]))
    grid = np.indices((self.num_kinds, L, self.num_variants)).reshape(3, -1)
    self.kind_id, self.level = grid[0].astype(np.int64), grid[1].astype(np.int64)
    self.difficulty = self.level_difficulty[self.level]
    for f in ARRAY_FIELDS + ("kind_id", "level", "difficulty"):
      getattr(self, f).setflags(write=False)

  # ------------------------------------------------------------------ sizes and indexing

  def __len__(self) -> int:
    return self.num_kinds * self.num_levels * self.num_variants

  @property
  def max_boxes(self) -> int:
    return self.pos.shape[1]

  @property
  def num_waypoints(self) -> int:
    return self.waypoints.shape[1]

  def kind_index(self, kind: str) -> int:
    if kind not in self.kinds:
      raise ValueError(f"terrain kind {kind!r} is not in this bank; its kinds: {list(self.kinds)}")
    return self.kinds.index(kind)

  def index(self, kind_id, level, variant):
    """Flat bank index; pure arithmetic, so ints, numpy and torch integer arrays all work."""
    return (kind_id * self.num_levels + level) * self.num_variants + variant

  def unravel(self, index):
    """Inverse of ``index``: (kind_id, level, variant)."""
    variant = index % self.num_variants
    rest = index // self.num_variants
    return rest // self.num_levels, rest % self.num_levels, variant

  def terrain(self, i: int) -> BoxTerrain:
    """Bank entry ``i`` as a BoxTerrain (for tests, debugging and building MuJoCo scenes)."""
    i = int(i)
    return BoxTerrain(
      pos=self.pos[i], half=self.half[i], quat=self.quat[i], active=self.active[i], ground_z=self.ground_z[i],
      start=self.start[i], start_height=self.start_height[i], goal=self.goal[i], waypoints=self.waypoints[i],
      kind=self.kinds[self.kind_id[i]], difficulty=self.difficulty[i],
    )

  def to_torch(self, device="cpu", float_dtype=None) -> dict:
    """All arrays as torch tensors on ``device``; floats as ``float_dtype`` (default float32,
    what the simulator uses), ints as int64, masks as bool. Torch is imported only here."""
    import torch

    float_dtype = torch.float32 if float_dtype is None else float_dtype
    out = {}
    for f in ARRAY_FIELDS + ("kind_id", "level", "difficulty"):
      a = getattr(self, f)
      dtype = torch.bool if a.dtype == np.bool_ else (torch.int64 if a.dtype.kind in "iu" else float_dtype)
      out[f] = torch.from_numpy(np.array(a)).to(device=device, dtype=dtype)  # copy: ours are read-only
    return out
