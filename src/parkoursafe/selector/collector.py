"""Batched rollout collector for the selector dataset (Eq. 19) and the shards it writes.

The pre-trained parkour policy drives a ParkourEnv on obstacle tracks that mix feasible and infeasible
obstacles. Per step and world the collector records, into device buffers of `chunk_steps` rows, the reward,
done / failure / success flags, the terrain index and whether the observation carries a new sensor frame;
and, for every configured input (`selector.features`), that observation's features. Once per chunk the
buffers go to the host in one copy each; only the frames that are new (distinct depth refreshes and the
first observation of each episode) are kept. At the end the streams are cut into episodes
(`dataset.segment_episodes`), split into train / validation by episode, and written as shards
(``shard_00000.npz`` ... , whole episodes each) with ``metadata.json``: the config, seeds, the policies'
sha256, counts per outcome and split, feature dimensions and the training frames' normalisation stats.

Under ``torchrun`` the worlds are split across ranks (rank r steps its share with env seed ``seed + 1000 r``
and splits its episodes with split seed ``seed + 1000 r``) and every rank writes its own shards
(``shard_r<r>_<k>.npz``) and ``metadata_rank<r>.json``; after a barrier rank 0 merges them into one
``metadata.json`` (shards in rank order, counts summed, world indices global, normalisation stats pooled
exactly from the ranks' moments), which ``load_dataset`` reads as usual.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from pathlib import Path

import numpy as np
import torch

from parkoursafe import resources
from parkoursafe.config import to_dict
from parkoursafe.selector import dataset as D
from parkoursafe.selector.features import FeatureExtractor, RefreshClock
from parkoursafe.terrain.ahead import low_box_gap, track_boxes

DATASET_FORMAT = "parkoursafe.selector_dataset"
DATASET_VERSION = 1


@dataclasses.dataclass
class Rollout:
  """Host arrays of one collection: steps (N, T) and the new frames, sorted world-major by time."""

  reward: np.ndarray  # (N, T) float32
  done: np.ndarray  # (N, T) bool
  failed: np.ndarray  # (N, T) bool
  success: np.ndarray  # (N, T) bool
  terrain: np.ndarray  # (N, T) int64 terrain index of the observation's world
  low_gap: np.ndarray  # (N, T) float32 m to the nearest box ahead if it is low, inf otherwise (terrain.ahead.low_box_gap)
  frame_world: np.ndarray  # (F,) int64
  frame_step: np.ndarray  # (F,) int64 global step index (0 .. T-1)
  features: dict[str, np.ndarray]  # kind -> (F, dim) float32


class AvoidDriving:
  """The avoid policy drives; the parkour policy acts on every observation too (its action is dropped), so
  its depth latent and recurrent state are those the runtime would have. ParkourPolicy interface."""

  def __init__(self, parkour, avoid):
    self.parkour, self.avoid = parkour, avoid

  @property
  def depth_latent(self):
    return self.parkour.depth_latent

  def reset(self, mask: torch.Tensor) -> None:
    self.parkour.reset(mask)
    self.avoid.reset(mask)

  def act(self, obs) -> torch.Tensor:
    self.parkour.act(obs)
    return self.avoid.act(obs)


class SelectorCollector:
  """Rolls `parkour` (act/reset, ParkourPolicy interface) on `env` and records the selector streams."""

  def __init__(self, env, parkour, extractors: dict[str, FeatureExtractor], clock: RefreshClock,
               chunk_steps: int = 100, low_box_height: float = 0.25):
    if not extractors:
      raise ValueError("the collector needs at least one input feature")
    self.env, self.parkour, self.extractors, self.clock = env, parkour, extractors, clock
    self.chunk_steps = int(chunk_steps)
    x_start, x_end, active, tops = track_boxes(env.bank.to_torch(env.device))
    self._boxes = (x_start, x_end, active, active & (tops <= low_box_height))

  def low_gap(self) -> torch.Tensor:
    """(N,) m from each base to the nearest box ahead if that box is low, else inf."""
    terrain = self.env.sim.world_terrain
    return low_box_gap(*(b[terrain] for b in self._boxes), self.env.base_pos[:, 0])

  @torch.no_grad()
  def run(self, steps: int, progress=None) -> Rollout:
    env, n, dev, c = self.env, self.env.num_envs, self.env.device, self.chunk_steps
    obs = env.reset()
    self.parkour.reset(torch.ones(n, dtype=torch.bool, device=dev))
    reset_mask = torch.ones(n, dtype=torch.bool, device=dev)
    bufs = {k: torch.zeros(c, n, dtype=dt, device=dev) for k, dt in
            (("reward", torch.float32), ("done", torch.bool), ("failed", torch.bool), ("success", torch.bool),
             ("refresh", torch.bool), ("terrain", torch.long), ("low_gap", torch.float32))}
    feats: dict[str, torch.Tensor] = {}
    host: dict[str, list] = {k: [] for k in bufs}
    frames: dict[str, list] = {"world": [], "step": [], **{k: [] for k in self.extractors}}
    for step in range(steps):
      j = step % c
      actions = self.parkour.act(obs)  # first: the depth latent then belongs to this observation
      bufs["refresh"][j] = self.clock.advance(reset_mask)
      bufs["terrain"][j] = env.sim.world_terrain
      bufs["low_gap"][j] = self.low_gap()
      for kind, extract in self.extractors.items():
        x = extract(obs)
        if kind not in feats:
          feats[kind] = torch.zeros(c, n, x.shape[1], device=dev)
        feats[kind][j] = x
      obs, rew, dones, extras = env.step(actions)
      info = extras["episode_end"]
      bufs["reward"][j] = rew
      bufs["done"][j] = dones
      bufs["failed"][j] = info["terminated"] & ~info["success"]
      bufs["success"][j] = info["success"]
      self.parkour.reset(dones)
      reset_mask = dones
      if j == c - 1 or step == steps - 1:
        self._flush(step - j, j + 1, bufs, feats, host, frames)
        if progress is not None:
          progress(step + 1, steps)
    return self._assemble(host, frames)

  def _flush(self, t0: int, rows: int, bufs, feats, host, frames) -> None:
    """One host copy per buffer for the chunk; keeps only the new frames."""
    # copy=True: on a CPU device .cpu() returns the buffer itself, and the next chunk would overwrite the rows
    cpu = {k: v[:rows].to("cpu", copy=True).numpy() for k, v in bufs.items()}
    for k in host:
      host[k].append(cpu[k].T)  # (N, rows)
    refresh = cpu["refresh"].T  # (N, rows), world-major like the frames below
    world, t = np.nonzero(refresh)
    frames["world"].append(world)
    frames["step"].append(t + t0)
    for kind, f in feats.items():
      frames[kind].append(f[:rows].cpu().numpy().transpose(1, 0, 2)[refresh])

  def _assemble(self, host, frames) -> Rollout:
    arr = {k: np.concatenate(v, axis=1) for k, v in host.items()}
    world, step = np.concatenate(frames["world"]), np.concatenate(frames["step"])
    order = np.lexsort((step, world))
    feats = {k: np.concatenate(frames[k])[order].astype(np.float32) for k in self.extractors}
    return Rollout(reward=arr["reward"].astype(np.float32), done=arr["done"], failed=arr["failed"],
                   success=arr["success"], terrain=arr["terrain"].astype(np.int64),
                   low_gap=arr["low_gap"].astype(np.float32), frame_world=world[order],
                   frame_step=step[order], features=feats)


# ------------------------------------------------------------------------------------------ shards
def obstacle_heights(bank) -> np.ndarray:
  """(B,) highest box top above the start surface per bank terrain (0 without boxes)."""
  _, _, active, tops = track_boxes(bank.to_torch("cpu"))
  return torch.where(active, tops, torch.zeros_like(tops)).amax(dim=1).clamp_min(0).numpy()


def write_dataset(rollout: Rollout, out_dir: str | os.PathLike, val_fraction: float, seed: int, metadata: dict,
                  bank=None, shard_episodes: int = 4096, rank: int | None = None, world_offset: int = 0) -> dict:
  """Cuts the rollout into episodes, splits by episode, writes shards and metadata.json; returns the metadata.
  With `rank` (torchrun): this rank's shards and metadata_rank<rank>.json (with the normalisation moments that
  `merge_rank_metadata` pools); its world w is world `world_offset + w` of the dataset."""
  out = Path(out_dir)
  out.mkdir(parents=True, exist_ok=True)
  prefix = "shard_" if rank is None else f"shard_r{rank}_"
  if any(out.glob(prefix + "*.npz")):
    raise FileExistsError(f"{out} already holds dataset shards; choose another folder")
  n, t = rollout.reward.shape
  eps = D.segment_episodes(rollout.done, rollout.failed, rollout.success)
  rows = rollout.frame_world * t + rollout.frame_step
  frame_ep, frame_t = eps.step_episode[rows], eps.step_t[rows]
  val = D.split_episodes(len(eps.ep_start), val_fraction, seed)
  ep_terrain = rollout.terrain.ravel()[eps.ep_start]
  ep_height = obstacle_heights(bank)[ep_terrain] if bank is not None else np.full(len(ep_terrain), np.nan)
  reward, low_gap = rollout.reward.ravel(), rollout.low_gap.ravel()
  files = []
  for k, e0 in enumerate(range(0, len(eps.ep_start), shard_episodes)):
    e1 = min(e0 + shard_episodes, len(eps.ep_start))
    s0, s1 = eps.ep_start[e0], eps.ep_start[e1 - 1] + eps.ep_length[e1 - 1]
    sel = (frame_ep >= e0) & (frame_ep < e1)
    shard = {"reward": reward[s0:s1], "low_gap": low_gap[s0:s1], "ep_length": eps.ep_length[e0:e1], "ep_outcome": eps.ep_outcome[e0:e1],
             "ep_world": eps.ep_world[e0:e1] + world_offset, "ep_terrain": ep_terrain[e0:e1], "ep_val": val[e0:e1],
             "ep_obstacle_height": ep_height[e0:e1].astype(np.float32), "frame_ep": frame_ep[sel] - e0,
             "frame_t": frame_t[sel], **{f"feat_{kind}": f[sel] for kind, f in rollout.features.items()}}
    name = f"{prefix}{k:05d}.npz"
    tmp = out / (name + ".tmp.npz")
    np.savez(tmp, **shard)
    os.replace(tmp, out / name)
    files.append(name)
  train_frames = ~val[frame_ep]
  stats, moments = {}, {}
  for kind, f in rollout.features.items():
    if not np.isfinite(f).all():
      raise FloatingPointError(f"input {kind}: non-finite features were collected")
    mean, std = D.feature_stats(f[train_frames] if train_frames.any() else f)
    stats[kind] = {"mean": mean.tolist(), "std": std.tolist()}
    if rank is not None:
      x = (f[train_frames] if train_frames.any() else f).astype(np.float64)
      moments[kind] = {"count": len(x), "mean": x.mean(0).tolist(), "m2": ((x - x.mean(0)) ** 2).sum(0).tolist()}
  outcomes = {name: {"train": int(((eps.ep_outcome == i) & ~val).sum()),
                     "val": int(((eps.ep_outcome == i) & val).sum())}
              for i, name in enumerate(D.OUTCOME_NAMES)}
  meta = {"format": DATASET_FORMAT, "version": DATASET_VERSION, **metadata, "shards": files,
          "counts": {"worlds": int(n), "steps_per_world": int(t), "steps": int(n * t), "frames": int(len(frame_ep)),
                     "episodes": int(len(eps.ep_start)), "val_episodes": int(val.sum()), "outcomes": outcomes},
          "val_fraction": float(val_fraction), "split_seed": int(seed),
          "feature_dims": {k: int(f.shape[1]) for k, f in rollout.features.items()}, "normalization": stats}
  if rank is not None:
    meta.update(rank=int(rank), world_offset=int(world_offset), moments=moments)
  _write_json(out / ("metadata.json" if rank is None else f"metadata_rank{rank}.json"), meta)
  return meta


def _write_json(path: Path, data: dict) -> None:
  tmp = path.with_name(path.name + ".tmp")
  tmp.write_text(json.dumps(data, indent=2, default=str))
  os.replace(tmp, path)


def merge_rank_metadata(out_dir: str | os.PathLike, world_size: int, eps: float = 1e-6) -> dict:
  """Rank 0, after every rank wrote its part: one metadata.json over all ranks' shards. Counts add up, the
  normalisation mean/std are those of all ranks' training frames together (pooled moments, float64)."""
  out = Path(out_dir)
  paths = [out / f"metadata_rank{r}.json" for r in range(world_size)]
  missing = [str(p) for p in paths if not p.is_file()]
  if missing:
    raise FileNotFoundError(f"cannot merge the selector dataset: rank metadata missing: {missing}")
  parts = [json.loads(p.read_text()) for p in paths]
  meta = {k: v for k, v in parts[0].items() if k not in ("rank", "world_offset", "moments")}
  meta["shards"] = [name for p in parts for name in p["shards"]]
  counts = {k: sum(p["counts"][k] for p in parts) for k in ("worlds", "steps", "frames", "episodes", "val_episodes")}
  counts["steps_per_world"] = parts[0]["counts"]["steps_per_world"]
  counts["outcomes"] = {name: {split: sum(p["counts"]["outcomes"][name][split] for p in parts)
                               for split in ("train", "val")} for name in D.OUTCOME_NAMES}
  meta["counts"] = counts
  meta["collect_wall_s"] = max(p.get("collect_wall_s", 0.0) for p in parts)
  stats = {}
  for kind in parts[0]["moments"]:
    m = [p["moments"][kind] for p in parts]
    n = np.array([x["count"] for x in m], dtype=np.float64)
    means = np.array([x["mean"] for x in m])
    mean = (n[:, None] * means).sum(0) / n.sum()
    m2 = sum(np.asarray(x["m2"]) for x in m) + (n[:, None] * (means - mean) ** 2).sum(0)
    std = np.maximum(np.sqrt(m2 / n.sum()), eps)
    stats[kind] = {"mean": mean.astype(np.float32).tolist(), "std": std.astype(np.float32).tolist()}
  meta["normalization"] = stats
  meta["world_size"] = int(world_size)
  meta["ranks"] = [{"rank": p["rank"], "world_offset": p["world_offset"], "seed": p["seed"],
                    "split_seed": p["split_seed"], "env_seed": p.get("env_seed"), "counts": p["counts"],
                    "shards": p["shards"]} for p in parts]
  _write_json(out / "metadata.json", meta)
  return meta


# ------------------------------------------------------------------------------------------ loading
@dataclasses.dataclass
class SelectorData:
  """Every shard of a dataset folder in memory, indices rebased to the whole dataset."""

  meta: dict
  reward: np.ndarray
  ep_start: np.ndarray
  ep_length: np.ndarray
  ep_outcome: np.ndarray
  ep_val: np.ndarray
  ep_obstacle_height: np.ndarray
  frame_ep: np.ndarray
  frame_t: np.ndarray
  features: dict[str, np.ndarray]
  low_gap: np.ndarray | None = None  # per step; None in datasets collected before it was recorded

  def samples(self, n: int, m: int, failure_reward: float = 0.0, pad_start: bool = True,
              target: str = "reward", low_box_distance: float = 1.5) -> D.Samples:
    """Eq. 19 windows; target "survival" replaces every recorded reward by 1, "low_box" by 1 where no low box
    lies within low_box_distance m ahead (see SamplesConfig)."""
    if target not in ("reward", "survival", "low_box"):
      raise ValueError(f"samples target must be 'reward', 'survival' or 'low_box', got {target!r}")
    if target == "low_box" and self.low_gap is None:
      raise ValueError("samples target low_box: this dataset has no low_gap stream (collected before it was "
                       "recorded); collect it again")
    reward = {"reward": lambda: self.reward, "survival": lambda: np.ones_like(self.reward),
              "low_box": lambda: D.low_box_clear(self.low_gap, low_box_distance)}[target]()
    return D.window_samples(self.frame_ep, self.frame_t, reward, self.ep_start, self.ep_length, self.ep_outcome,
                            n, m, failure_reward, pad_start)

  @property
  def driver(self) -> str:
    """The policy that drove the rollouts ("parkour" for datasets from before the option existed)."""
    return (self.meta.get("config") or {}).get("driver", "parkour")

  @property
  def parkour_sha256(self) -> str | None:
    """sha256 of the parkour policy file that acted in the rollouts: the student whose depth latents the
    dataset holds (None when its metadata does not say)."""
    return collected_parkour_record(self.meta).get("sha256")


def collected_parkour_record(meta: dict) -> dict:
  """The dataset metadata's record of the parkour policy that acted in the rollouts (path, sha256); empty for a
  dataset from before the metadata named it."""
  return (meta.get("policies") or {}).get("parkour_policy") or {}


def load_dataset(folder: str | os.PathLike) -> SelectorData:
  folder = Path(folder)
  meta_path = folder / "metadata.json"
  if not meta_path.is_file():
    raise FileNotFoundError(f"no selector dataset in {folder} (metadata.json missing)")
  meta = json.loads(meta_path.read_text())
  if meta.get("format") != DATASET_FORMAT or meta.get("version") != DATASET_VERSION:
    raise ValueError(f"{meta_path}: not a {DATASET_FORMAT} v{DATASET_VERSION} dataset "
                     f"(format={meta.get('format')!r}, version={meta.get('version')!r})")
  parts: dict[str, list] = {}
  ep_offset = 0
  for name in meta["shards"]:
    path = folder / name
    if not path.is_file():
      raise FileNotFoundError(f"dataset shard {path} listed in metadata.json is missing")
    with np.load(path) as z:
      for k in z.files:
        v = z[k]
        if k == "frame_ep":
          v = v + ep_offset
        parts.setdefault(k, []).append(v)
      ep_offset += len(z["ep_length"])
  cat = {k: np.concatenate(v) for k, v in parts.items()}
  ep_length = cat["ep_length"].astype(np.int64)
  ep_start = np.concatenate([[0], np.cumsum(ep_length)[:-1]]).astype(np.int64)
  feats = {k[len("feat_"):]: v.astype(np.float32) for k, v in cat.items() if k.startswith("feat_")}
  return SelectorData(meta=meta, reward=cat["reward"].astype(np.float32), ep_start=ep_start, ep_length=ep_length,
                      ep_outcome=cat["ep_outcome"], ep_val=cat["ep_val"].astype(bool),
                      ep_obstacle_height=cat["ep_obstacle_height"], frame_ep=cat["frame_ep"].astype(np.int64),
                      frame_t=cat["frame_t"].astype(np.int64), features=feats,
                      low_gap=cat["low_gap"].astype(np.float32) if "low_gap" in cat else None)


def collection_metadata(cfg, seed: int, files: dict[str, str | None], wall_s: float) -> dict:
  """The provenance block of metadata.json: config, seed, and the sha256 of every policy file used."""
  from parkoursafe.rl.checkpoint import file_sha256

  hashes = {}
  for role, path in files.items():
    if path:
      p = Path(path)
      hashes[role] = {"path": str(p), "sha256": file_sha256(p) if p.is_file() else None}
  return {"config": to_dict(cfg), "seed": int(seed), "policies": hashes, "collect_wall_s": round(wall_s, 2),
          "created": time.strftime("%Y-%m-%dT%H:%M:%S")}


# ------------------------------------------------------------------------------------------ one call
def resolve_policy_file(path: str) -> Path:
  """The file a policy path stands for (a run folder -> its latest model_*.pt or exported/policy.pt), for hashing;
  a path missing from the working directory names the package's file (assets/..., parkoursafe.resources)."""
  from parkoursafe.rl.checkpoint import find_latest_checkpoint

  p = resources.resolve(path)
  if p.is_dir():
    p = find_latest_checkpoint(p) or (p / "exported" / "policy.pt")
  return p


def rank_share(num_envs: int, rank: int, world_size: int) -> tuple[int, int]:
  """(worlds, first world) of `rank` when `num_envs` worlds are split over `world_size` ranks."""
  base, extra = divmod(num_envs, world_size)
  if base == 0:
    raise ValueError(f"collect.env.num_envs = {num_envs} worlds cannot be split over {world_size} ranks")
  return base + (rank < extra), rank * base + min(rank, extra)


def collect_to_folder(cfg, out_dir, device: str = "auto", seed: int = 0, log=print) -> dict:
  """Builds the env (cfg.env, a ParkourEnvConfig) and the policies of a CollectConfig, collects cfg.steps
  steps per world and writes the dataset to out_dir. Returns its metadata. Under torchrun (a collective: every
  rank calls it) the cfg.env.num_envs worlds are split across ranks, see the module doc."""
  from parkoursafe.envs.parkour import ParkourEnv
  from parkoursafe.rl.runners import distributed
  from parkoursafe.rl.models.student import ParkourPolicy

  if not cfg.parkour_policy:
    raise ValueError("collect.parkour_policy is empty: give the parkour student (or teacher export) to roll out")
  rank, world = distributed.world()
  env_cfg, offset = cfg.env, 0
  if world > 1:
    if any(Path(out_dir).glob("shard_*.npz")):
      raise FileExistsError(f"{out_dir} already holds dataset shards; choose another folder")
    distributed.barrier()  # every rank has looked before any rank writes
    num_envs, offset = rank_share(cfg.env.num_envs, rank, world)
    env_cfg = dataclasses.replace(cfg.env, num_envs=num_envs, seed=cfg.env.seed + 1000 * rank)
    seed = seed + 1000 * rank
  t0 = time.monotonic()
  env = ParkourEnv(env_cfg, device=device)
  parkour = ParkourPolicy.load(resources.resolve(cfg.parkour_policy), device=env.device, teacher_groups=cfg.teacher_groups)
  depth2ray = None
  if "depth_image" in cfg.inputs:
    if not cfg.depth2ray:
      raise ValueError("input depth_image needs collect.depth2ray (a trained Depth2Ray)")
    from parkoursafe.rl.models.depth2ray import load_depth2ray

    depth2ray = load_depth2ray(resources.resolve(cfg.depth2ray), map_location=env.device)
  extractors = {k: FeatureExtractor(k, parkour=parkour if k == "depth_latent" else None, depth2ray=depth2ray,
                                    camera=env.depth_camera) for k in cfg.inputs}
  clock = RefreshClock(env, cfg.refresh_every)
  driver, avoid_file = parkour, None
  if cfg.driver == "avoid":
    from parkoursafe.rl.models.policies import AvoidPolicy

    if not cfg.env.obs.use_rays:
      raise ValueError("collect.driver avoid needs collect.env.obs.use_rays: true (the avoid policy's observation)")
    avoid_file = resources.resolve(cfg.avoid_policy)
    avoid = AvoidPolicy(avoid_file, device=env.device)
    avoid.check_fits(env.get_observations(), env.num_actions)
    driver = AvoidDriving(parkour, avoid)
  collector = SelectorCollector(env, driver, extractors, clock, cfg.chunk_steps, cfg.low_box_height)

  def progress(done, total):
    log(f"collect: {done}/{total} steps x {env.num_envs} worlds ({time.monotonic() - t0:.0f} s)")

  rollout = collector.run(cfg.steps, progress)
  files = {"parkour_policy": str(resolve_policy_file(cfg.parkour_policy)),
           "depth2ray": str(resolve_policy_file(cfg.depth2ray)) if cfg.depth2ray else None,
           "avoid_policy": str(avoid_file) if avoid_file is not None else None}
  meta = collection_metadata(cfg, seed, files, time.monotonic() - t0)
  meta["refresh_every"] = clock.refresh_every
  meta["device"] = str(env.device)
  if world == 1:
    return write_dataset(rollout, out_dir, cfg.val_fraction, seed, meta, bank=env.bank,
                         shard_episodes=cfg.shard_episodes)
  meta["env_seed"] = env_cfg.seed
  write_dataset(rollout, out_dir, cfg.val_fraction, seed, meta, bank=env.bank, shard_episodes=cfg.shard_episodes,
                rank=rank, world_offset=offset)
  distributed.barrier()  # every rank's shards are on disk
  if rank == 0:
    merge_rank_metadata(out_dir, world)
  distributed.barrier()  # metadata.json is there for every rank to load
  return json.loads((Path(out_dir) / "metadata.json").read_text())
