"""Deployable policy runtimes that do not depend on a concrete env: the avoid policy.

`AvoidPolicy` loads the avoid policy's TorchScript export (``assets/policies/<name>/policy.pt``, written by
PPOLagrangianRunner.export_policy: the deterministic actor with its observation normaliser) or its ONNX
export (``policy.onnx``, rl/export/onnx_export.py) and acts on
the observation group "avoid" (the 57-D layout of `envs.avoid.avoid_policy_observation`; the group
"policy" of AvoidEnv is accepted too). The exported actor is feed-forward, so `reset` has no state to
clear; a recurrent export is refused because rsl-rl's TorchScript exporters reset every world at once.
"""

from __future__ import annotations

import os
from pathlib import Path

import torch
from tensordict import TensorDict

from parkoursafe.rl.checkpoint import file_sha256
from parkoursafe.rl.export.onnx_export import load_exported


class AvoidPolicy:
  """`act(obs) -> (N, 12)` from obs["avoid"] (or obs["policy"]); `reset(dones)`; `sha256`, `path`."""

  OBS_KEYS = ("avoid", "policy")

  def __init__(self, path: str | os.PathLike, device: str | torch.device = "cpu"):
    path = Path(path)
    if path.is_dir():  # policy.pt, else policy.onnx
      path = path / ("policy.onnx" if not (path / "policy.pt").is_file() and (path / "policy.onnx").is_file()
                     else "policy.pt")
    if not path.is_file():
      raise FileNotFoundError(f"avoid policy export not found: {path} (expected the TorchScript policy.pt or policy.onnx)")
    kind = "ONNX" if path.suffix == ".onnx" else "TorchScript"
    try:
      self.module = load_exported(path, device)
    except ModuleNotFoundError:
      raise
    except Exception as e:  # not TorchScript / ONNX, truncated, ...
      raise RuntimeError(f"could not load the avoid policy {path} as {kind}: {type(e).__name__}: {e}") from e
    self.module.eval()
    if any(name.startswith("hidden_state") for name, _ in self.module.named_buffers()):
      raise NotImplementedError(f"{path} is a recurrent export: its reset() clears every world at once, so "
                                "per-world resets are not possible; export a feed-forward avoid actor")
    self.path, self.sha256, self.device = path, file_sha256(path), torch.device(device)

  def observation(self, obs: TensorDict) -> torch.Tensor:
    for key in self.OBS_KEYS:
      if key in obs.keys():
        return obs[key]
    raise KeyError(f"the avoid policy needs the observation group 'avoid' (ParkourObsConfig.use_rays) or 'policy' "
                   f"(AvoidEnv); this observation has {list(obs.keys())}")

  @torch.no_grad()
  def act(self, obs: TensorDict) -> torch.Tensor:
    return self.module(self.observation(obs).float())

  @torch.no_grad()
  def check_fits(self, obs: TensorDict, num_actions: int) -> None:
    """One world's observation through the export: a policy of another observation or action size fails
    here, naming the file, instead of mid-rollout with a raw TorchScript shape error."""
    x = self.observation(obs)[:1].float()
    _check_forward(lambda: self.module(x), f"avoid policy {self.path}", f"{x.shape[1]} observation values", num_actions)

  def reset(self, dones: torch.Tensor | None = None) -> None:
    """Feed-forward actor: nothing to reset (kept for the common policy interface)."""


class AvoidPolicyOnDepth:
  """The avoid policy on Depth2Ray's rays from the depth camera instead of the privileged fan (the
  paper's deployment, Sec. III-D): the last R columns of its observation (the encoded rays, the last
  block of `avoid_policy_observation`) are replaced by `depth2ray(obs[depth_key])`. `depth_key` is the
  camera view in the net's depth range (rl/models/depth2ray.py camera_view). Same interface as AvoidPolicy."""

  def __init__(self, avoid: AvoidPolicy, depth2ray, depth_key: str = "depth", clip: float = 100.0):
    self.avoid, self.depth2ray, self.depth_key, self.clip = avoid, depth2ray.eval(), depth_key, float(clip)
    self.path, self.sha256, self.device = avoid.path, avoid.sha256, avoid.device
    self._obs: torch.Tensor | None = None  # the observation with the predicted rays, reused every step
    # the camera refreshes every few policy steps, and between refreshes the frames, and so the rays,
    # stand still; on a CPU, where the ResNet is most of an evaluation's time, an unchanged input
    # reuses the last prediction (exactly what the net would return). On a GPU it runs every step.
    self._last_depth: torch.Tensor | None = None
    self._last_rays: torch.Tensor | None = None

  def observation(self, obs: TensorDict) -> torch.Tensor:
    if self.depth_key not in obs.keys():
      raise KeyError(f"the avoid policy on depth needs the observation group '{self.depth_key}' (the depth camera)")
    base = self.avoid.observation(obs)
    rays = self._rays(obs[self.depth_key].float())
    if self._obs is None or self._obs.shape != base.shape:
      self._obs = torch.empty_like(base, dtype=torch.float32)
    self._obs.copy_(base)
    self._obs[:, -rays.shape[1]:] = torch.clamp(rays, -self.clip, self.clip)
    return self._obs

  def _rays(self, depth: torch.Tensor) -> torch.Tensor:
    if depth.device.type != "cpu":
      return self.depth2ray(depth)
    last = self._last_depth
    if last is not None and last.shape == depth.shape and torch.equal(last, depth):
      return self._last_rays
    self._last_rays = self.depth2ray(depth)
    self._last_depth = depth.clone()  # (the camera overwrites its buffer in place)
    return self._last_rays

  @torch.no_grad()
  def act(self, obs: TensorDict) -> torch.Tensor:
    return self.avoid.module(self.observation(obs))

  def reset(self, dones: torch.Tensor | None = None) -> None:
    self.avoid.reset(dones)


def _check_forward(forward, what: str, given: str, num_actions: int) -> None:
  """Runs `forward()`; ValueError naming `what` if it fails or does not return `num_actions` per world."""
  try:
    out = forward()
  except Exception as e:  # noqa: BLE001 -- TorchScript raises RuntimeError / torch.jit.Error for shapes
    first = (str(e).strip().splitlines() or [""])[-1][:300]
    raise ValueError(f"{what} does not take this env's input ({given}): {type(e).__name__}: {first}") from None
  if out.ndim != 2 or out.shape[1] != num_actions:
    raise ValueError(f"{what} outputs shape {tuple(out.shape)}, the env takes {num_actions} actions per world")
