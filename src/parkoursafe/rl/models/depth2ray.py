"""Depth2Ray (paper Sec. III-D): a ResNet-18-style CNN that predicts the avoid policy's 2-D ray fan
from depth, so the avoid policy can run on the depth camera instead of privileged rays.

* :class:`Depth2Ray` -- BasicBlocks [2, 2, 2, 2] (narrow widths, default 16-32-64-128) on one
  normalised depth frame (N, H, W) or a short history (N, K, H, W; K frames as channels, oldest
  first) -> (N, R) rays in the RayFan's log2 encoding (``encoded_to_metres`` is the inverse).
* :class:`FrameHistory` -- the last K delivered frames per world (pushed at each camera refresh,
  filled with the fresh frame at resets), the same in data collection and at run time.
* :func:`collect_depth_rays` -- batched collection on an AvoidEnv with the depth camera: at every
  refresh step, the delivered frame (history) and the privileged ray fan of that step (the rays the
  avoid policy would see now: with latency the net learns to look through the delay), with the
  world and episode index of each sample for a split by world.
* :func:`fit_depth2ray` -- MSE in the encoded space, Adam, train / validation split by world;
  :func:`ray_errors_m` -- per-ray and overall absolute error in metres.
* :class:`DepthRays` -- the callable ``depth_to_rays(env)`` AvoidEnv takes for ``ray_source: depth``.

Under ``torchrun`` (:mod:`parkoursafe.rl.runners.distributed`) every rank holds its own samples: ``fit_depth2ray``
averages the gradients and the BatchNorm statistics over ranks (every rank takes the same number of
batches), and ``ray_errors_m`` / ``mean_rays_baseline_mae`` score all ranks' samples together; they are
collectives then, called on every rank.
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path

import torch
import torch.nn as nn

from parkoursafe.config import bounded, from_dict, to_dict
from parkoursafe.rl.runners import distributed
from parkoursafe.rl.checkpoint import CheckpointError, CheckpointNotFoundError, atomic_save
from parkoursafe.rl.runners.stop import StopOnSignal

DEPTH2RAY_FORMAT = "parkoursafe.depth2ray"


@dataclasses.dataclass(frozen=True)
class Depth2RayConfig:
  depth_height: int = bounded(58, 4, 4096)
  depth_width: int = bounded(87, 4, 4096)
  frames: int = bounded(1, 1, 16)  # K: history frames as input channels
  widths: tuple[int, int, int, int] = bounded((16, 32, 64, 128), 1, 2048)
  num_rays: int = bounded(11, 1, 4096)
  min_range: float = bounded(0.1, 1e-6, None)  # the RayFan's clip range (predictions are clamped to it)
  max_range: float = bounded(6.0, 1e-6, None)
  # the depth range [near, far] the training frames were normalised with: a frame of another range
  # means other pixel values for the same scene, so users check it (camera_view)
  depth_near: float = bounded(0.0, 0.0, 100.0)
  depth_far: float = bounded(2.0, 0.01, 100.0)


def camera_view(cfg: Depth2RayConfig, camera_cfg, where: str = "") -> str:
  """The camera's view in the depth range the net was trained on: "depth" (its image, [near, far])
  or "depth_far" (its far view, [near, far_view]), also the names of their observation groups.
  Fails when neither matches: a frame of another range means other pixel values for the same scene."""
  want = (cfg.depth_near, cfg.depth_far)
  views = {"depth": (camera_cfg.near, camera_cfg.far)}
  if camera_cfg.far_view > 0:
    views["depth_far"] = (camera_cfg.near, camera_cfg.far_view)
  for key, got in views.items():
    if all(abs(float(a) - b) <= 1e-6 for a, b in zip(got, want)):
      return key
  have = " or ".join(f"[{a}, {b}] m" for a, b in views.values())
  raise ValueError(f"{where + ': ' if where else ''}Depth2Ray was trained on depth frames of [near, far] = "
                   f"[{want[0]}, {want[1]}] m, the camera gives {have} (depth.near / depth.far / depth.far_view)")


def camera_image(camera, key: str) -> torch.Tensor:
  """The DepthCamera's delivered frames of view `key` (camera_view's answer)."""
  return camera.image_far if key == "depth_far" else camera.image


class BasicBlock(nn.Module):
  """ResNet's basic block: two 3x3 conv-BN layers plus the (projected) identity."""

  def __init__(self, cin: int, cout: int, stride: int):
    super().__init__()
    self.conv1 = nn.Conv2d(cin, cout, 3, stride, 1, bias=False)
    self.bn1 = nn.BatchNorm2d(cout)
    self.conv2 = nn.Conv2d(cout, cout, 3, 1, 1, bias=False)
    self.bn2 = nn.BatchNorm2d(cout)
    self.skip = nn.Identity() if stride == 1 and cin == cout else nn.Sequential(
      nn.Conv2d(cin, cout, 1, stride, bias=False), nn.BatchNorm2d(cout))

  def forward(self, x: torch.Tensor) -> torch.Tensor:
    y = torch.relu(self.bn1(self.conv1(x)))
    return torch.relu(self.bn2(self.conv2(y)) + self.skip(x))


class Depth2Ray(nn.Module):
  """Depth (N, H, W) or (N, K, H, W) -> (N, R) log2-encoded rays, clamped to the RayFan's range in eval mode."""

  def __init__(self, cfg: Depth2RayConfig | None = None):
    super().__init__()
    self.cfg = cfg = cfg or Depth2RayConfig()
    w = cfg.widths
    self.stem = nn.Sequential(nn.Conv2d(cfg.frames, w[0], 3, 2, 1, bias=False), nn.BatchNorm2d(w[0]), nn.ReLU())
    layers, cin = [], w[0]
    for i, cout in enumerate(w):
      stride = 1 if i == 0 else 2
      layers += [BasicBlock(cin, cout, stride), BasicBlock(cout, cout, 1)]
      cin = cout
    self.layers = nn.Sequential(*layers)
    self.head = nn.Linear(w[-1], cfg.num_rays)
    self.enc_lo, self.enc_hi = math.log2(cfg.min_range), math.log2(cfg.max_range)

  def forward(self, depth: torch.Tensor) -> torch.Tensor:
    x = depth.unsqueeze(1) if depth.dim() == 3 else depth
    if x.shape[1] != self.cfg.frames:
      raise ValueError(f"Depth2Ray takes {self.cfg.frames} frame(s), got input of shape {tuple(depth.shape)}")
    x = self.layers(self.stem(x))
    out = self.head(torch.flatten(torch.mean(x, dim=(2, 3)), 1))
    # clamped for use only: a clamp in training has zero gradient wherever the prediction overshoots,
    # and most rays sit at max range, so one epoch pushed every output past the top and froze the net
    # (seen in a GPU run: the same training loss to 9 digits for 8 epochs)
    return out if self.training else torch.clamp(out, self.enc_lo, self.enc_hi)


def encoded_to_metres(encoded: torch.Tensor) -> torch.Tensor:
  """Inverse of the RayFan's log2 encoding."""
  return torch.exp2(encoded)


def save_depth2ray(model: Depth2Ray, path, extra: dict | None = None) -> Path:
  return atomic_save({"format": DEPTH2RAY_FORMAT, "format_version": 1, "cfg": to_dict(model.cfg),
                      "state_dict": model.state_dict(), **(extra or {})}, path)


def load_depth2ray(path: str | os.PathLike, map_location="cpu") -> Depth2Ray:
  """A trained Depth2Ray (eval mode) from `save_depth2ray`'s file or a run folder (its depth2ray.pt)."""
  p = Path(path)
  if p.is_dir():
    p = p / "depth2ray.pt"
  if not p.is_file():
    raise CheckpointNotFoundError(f"Depth2Ray model not found: {p}")
  try:
    data = torch.load(p, map_location=map_location, weights_only=True)
  except Exception as e:
    raise CheckpointError(f"could not read Depth2Ray model {p} [{type(e).__name__}]") from e
  if not isinstance(data, dict) or data.get("format") != DEPTH2RAY_FORMAT:
    raise CheckpointError(f"{p} is not a {DEPTH2RAY_FORMAT} file")
  model = Depth2Ray(from_dict(Depth2RayConfig, data["cfg"], str(p)))
  model.load_state_dict(data["state_dict"])
  return model.to(map_location).eval()


# ------------------------------------------------------------------------------------------ frame history
class FrameHistory:
  """(N, K, H, W) the last K delivered frames, oldest first; batched, no host syncs."""

  def __init__(self, frames: int, image: torch.Tensor):
    self.k = int(frames)
    self.buf = image[:, None].expand(-1, self.k, -1, -1).clone()

  def observe(self, image: torch.Tensor, refreshed: bool, reset: torch.Tensor | None) -> torch.Tensor:
    """After an env step: push the frame if the camera refreshed; fill reset worlds with their frame."""
    if refreshed and self.k > 1:
      self.buf = torch.cat([self.buf[:, 1:], image[:, None]], dim=1)
    elif refreshed:
      self.buf = image[:, None].clone()
    if reset is not None:
      self.buf = torch.where(reset[:, None, None, None], image[:, None].expand_as(self.buf), self.buf)
    return self.buf


class DepthRays:
  """``depth_to_rays(env)`` for AvoidEnv(ray_source="depth"): Depth2Ray on the env's delivered frames."""

  def __init__(self, model: Depth2Ray):
    self.model = model.eval()
    self.history: FrameHistory | None = None
    self.view: str | None = None

  @torch.no_grad()
  def __call__(self, env) -> torch.Tensor:
    if self.view is None:
      self.view = camera_view(self.model.cfg, env.depth_camera.cfg, "ray_source depth")
    image = camera_image(env.depth_camera, self.view)
    if self.history is None or self.history.buf.shape[0] != image.shape[0]:
      self.history = FrameHistory(self.model.cfg.frames, image)
    else:
      reset = env.episode_length_buf == 0  # worlds (re)started this step hold a fresh frame
      self.history.observe(image, bool(env.depth_refreshed), reset)
    x = self.history.buf if self.model.cfg.frames > 1 else image
    return self.model(x)


# ------------------------------------------------------------------------------------------ data
@torch.no_grad()
def collect_depth_rays(env, num_samples: int, frames: int = 1, policy=None, seed: int = 0,
                       action_scale: float = 0.3, policy_noise: float = 0.0, max_steps: int | None = None,
                       max_seconds: float | None = None, log=None, view: str = "depth") -> dict[str, torch.Tensor]:
  """Steps `env` (AvoidEnv with obs.use_depth) until `num_samples` samples; one sample per world at
  every refresh step. Actions: `policy(obs["policy"])` if given, else smooth random actions
  (an AR(1) process, std `action_scale`). `policy_noise`: that AR(1) process, with this std, is added
  to the policy's actions, so the data covers paths beside the policy's own (a deterministic
  policy takes one detour per track, and a net trained on it never sees a box on the other side).
  Host copies once per refresh (float16 frames).
  `max_seconds`: stop early, with what has been collected, once this wall-clock budget is spent
  (a CPU run of a few worlds would otherwise collect for hours); `log` gets progress lines.
  `view`: the camera's image ("depth") or its far view ("depth_far"), see `camera_view`.

  Returns depth (S, K, H, W) float16, rays (S, R) encoded float32, world (S,), episode (S,) long."""
  import time

  t0, next_report = time.monotonic(), num_samples // 10
  if env.depth_camera is None:
    raise ValueError("collect_depth_rays needs an env with obs.use_depth: true")
  gen = torch.Generator(device=env.device).manual_seed(seed)
  n = env.num_envs
  obs = env.get_observations()
  hist = FrameHistory(frames, camera_image(env.depth_camera, view))
  episode = torch.zeros(n, dtype=torch.long, device=env.device)
  smooth = torch.zeros(n, 12, device=env.device)  # the AR(1) process (zero without noise)
  world = torch.arange(n, device=env.device)
  out = {"depth": [], "rays": [], "world": [], "episode": []}
  got, steps = 0, 0
  max_steps = max_steps or 100 * env.depth_camera.cfg.update_every * (num_samples // n + 1)
  while got < num_samples:
    if steps >= max_steps:
      raise RuntimeError(f"only {got} of {num_samples} Depth2Ray samples in {max_steps} steps")
    if policy is None or policy_noise > 0.0:
      noise = torch.randn(n, 12, device=env.device, generator=gen)
      smooth = 0.9 * smooth + math.sqrt(1 - 0.81) * (action_scale if policy is None else policy_noise) * noise
    act = smooth if policy is None else policy(obs["policy"]) + smooth
    obs, _, dones, _ = env.step(act)
    steps += 1
    episode = episode + dones.long()
    frames_now = hist.observe(camera_image(env.depth_camera, view), bool(env.depth_refreshed), dones)
    if env.depth_refreshed:
      out["depth"].append(frames_now.to(torch.float16).cpu())
      out["rays"].append(env.rays.encoded.clone().cpu())
      out["world"].append(world.cpu())
      out["episode"].append(episode.cpu())
      got += n
      if log is not None and got >= next_report and got < num_samples:
        log(f"[depth2ray data] {got}/{num_samples} samples, {time.monotonic() - t0:.0f} s", flush=True)
        next_report += num_samples // 10
      if max_seconds is not None and got < num_samples and time.monotonic() - t0 > max_seconds:
        if log is not None:
          log(f"[depth2ray data] time budget of {max_seconds:.0f} s spent: keeping {got} of {num_samples} samples",
              flush=True)
        break
  data = {k: torch.cat(v)[:num_samples] for k, v in out.items()}
  if not torch.isfinite(data["depth"].float()).all() or not torch.isfinite(data["rays"]).all():
    raise FloatingPointError("non-finite depth frames or rays in the collected Depth2Ray data")
  return data


def split_by_world(world: torch.Tensor, num_envs: int, val_fraction: float) -> tuple[torch.Tensor, torch.Tensor]:
  """Boolean (train, val) masks: the last ceil(val_fraction * num_envs) worlds are held out (>= 1)."""
  held = max(1, math.ceil(val_fraction * num_envs))
  if held >= num_envs:
    raise ValueError(f"val_fraction {val_fraction} leaves no training world of {num_envs}")
  val = world >= num_envs - held
  return ~val, val


@torch.no_grad()
def ray_errors_m(model: Depth2Ray, depth: torch.Tensor, rays: torch.Tensor, batch: int = 1024, device="cpu") -> dict:
  """Mean absolute ray error in metres per ray and overall, plus the encoded-space MSE."""
  model.eval()
  abs_sum = torch.zeros(rays.shape[1], dtype=torch.float64)
  se = 0.0
  for i in range(0, len(depth), batch):
    x = depth[i:i + batch].to(device).float()
    y = rays[i:i + batch].to(device)
    pred = model(x if model.cfg.frames > 1 else x[:, 0])
    abs_sum += (encoded_to_metres(pred) - encoded_to_metres(y)).abs().sum(0).double().cpu()
    se += float(((pred - y) ** 2).sum())
  samples = len(depth)
  if distributed.is_distributed():  # one score over all ranks' samples
    tot = distributed.all_reduce_sum(torch.cat([abs_sum, torch.tensor([se, float(samples)], dtype=torch.float64)])
                                     .to(device))
    abs_sum, se, samples = tot[:-2].cpu(), float(tot[-2]), int(tot[-1])
  n = max(samples, 1)
  per_ray = (abs_sum / n).tolist()
  return {"samples": samples, "mae_m_per_ray": per_ray, "mae_m": float(sum(per_ray) / len(per_ray)),
          "mse_encoded": se / (n * rays.shape[1])}


def fit_depth2ray(model: Depth2Ray, train: tuple, val: tuple, epochs: int, batch_size: int, lr: float,
                  device="cpu", seed: int = 0, max_minutes: float | None = None, log=print) -> dict:
  """Adam on MSE in the encoded space; keeps the weights of the best validation epoch. Returns history."""
  import copy
  import time

  gen = torch.Generator().manual_seed(seed)
  opt = torch.optim.Adam(model.parameters(), lr=lr)
  xs, ys = train
  best, best_state, history = float("inf"), None, []
  t0 = time.monotonic()
  with StopOnSignal() as stop:  # Ctrl-C / SIGTERM: stop after this epoch, keep the best weights so far
    for epoch in range(1, epochs + 1):
      model.train()
      perm = torch.randperm(len(xs), generator=gen)
      total, count = 0.0, 0
      for i in range(0, distributed.all_reduce_min(len(xs), device), batch_size):  # the same batch count on every rank
        idx = perm[i:i + batch_size]
        if len(idx) < 2:  # BatchNorm needs two samples
          continue
        x, y = xs[idx].to(device).float(), ys[idx].to(device)
        loss = torch.mean((model(x if model.cfg.frames > 1 else x[:, 0]) - y) ** 2)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        distributed.average_gradients(model.parameters())
        opt.step()
        total, count = total + float(loss.detach()) * len(idx), count + len(idx)
      if distributed.is_distributed():
        distributed.average_buffers(model)  # BatchNorm statistics: one model on every rank
        tc = distributed.all_reduce_sum(torch.tensor([total, float(count)], dtype=torch.float64, device=device))
        total, count = float(tc[0]), int(tc[1])
      if count == 0 or not math.isfinite(total):
        raise FloatingPointError(f"Depth2Ray epoch {epoch}: non-finite or empty training loss")
      v = ray_errors_m(model, *val, device=device)
      history.append({"epoch": epoch, "train_mse_encoded": total / count, "val_mse_encoded": v["mse_encoded"],
                      "val_mae_m": v["mae_m"]})
      log(f"[depth2ray {epoch}/{epochs}] train mse {total / count:.4f} | val mse {v['mse_encoded']:.4f} | "
          f"val ray error {v['mae_m']:.3f} m")
      if v["mse_encoded"] < best:
        best, best_state = v["mse_encoded"], copy.deepcopy(model.state_dict())
      if max_minutes is not None and distributed.rank0_flag(time.monotonic() - t0 > 60 * max_minutes, device):
        log(f"Time limit of {max_minutes:g} min: stopping after epoch {epoch}")
        break
      if distributed.any_rank_flag(stop.requested is not None, device):
        log(f"{stop.name or 'a signal to another rank'}: stopping after epoch {epoch}")
        break
  if best_state is not None:
    model.load_state_dict(best_state)
  return {"history": history, "best_val_mse_encoded": best, "stopped_by_signal": stop.name}


def mean_rays_baseline_mae(train_rays: torch.Tensor, val_rays: torch.Tensor, device="cpu") -> torch.Tensor:
  """(R,) error in metres of the trivial baseline that always predicts the mean training rays (how much does
  depth help?); under torchrun the mean and the error cover all ranks' samples."""
  if not distributed.is_distributed():
    mean_rays = train_rays.mean(0, keepdim=True)
    return (torch.exp2(mean_rays) - torch.exp2(val_rays)).abs().mean(0)
  count = lambda x: torch.tensor([float(len(x))], dtype=torch.float64)  # noqa: E731
  tot = distributed.all_reduce_sum(torch.cat([train_rays.double().sum(0), count(train_rays)]).to(device)).cpu()
  mean_rays = (tot[:-1] / tot[-1]).float()[None]
  err = (torch.exp2(mean_rays) - torch.exp2(val_rays)).abs().double()
  tot = distributed.all_reduce_sum(torch.cat([err.sum(0), count(val_rays)]).to(device)).cpu()
  return (tot[:-1] / tot[-1]).float()
