"""The selector's perception inputs (paper Table II), computed the same way by the collector and the runtime.

  depth_latent  the parkour student's latest depth latent (ParkourPolicy.depth_latent, (N, L)); read after
                the policy has acted on the observation, so it encodes that observation's depth frame
  ray           the privileged 2-D ray fan, log-encoded once (obs["rays"], (N, 11)); simulator-only
  depth_image   the depth image through Depth2Ray: (N, 11) rays predicted from obs["depth"], same encoding

Also the per-world "a new frame arrived" mask: windows hold distinct frames only (the depth camera's
refresh rate, not the policy rate). `RefreshClock` derives it from the env's depth camera (its host-side
step counter: refresh on every update_every-th update) or, without a camera, from its own counter with the
same rule; a world that was just reset always has a new frame (the camera renders reset worlds at once).
"""

from __future__ import annotations

import torch
from tensordict import TensorDict

INPUTS = ("depth_latent", "ray", "depth_image")


class FeatureExtractor:
  """`__call__(obs) -> (N, dim)` for one input kind. `parkour` is needed for depth_latent (its
  depth_latent must exist: a teacher fallback raises), `depth2ray` for depth_image."""

  def __init__(self, kind: str, parkour=None, depth2ray=None, camera=None):
    if kind not in INPUTS:
      raise ValueError(f"unknown selector input {kind!r}; use one of {list(INPUTS)}")
    if kind == "depth_latent" and parkour is None:
      raise ValueError("input depth_latent needs the parkour policy (ParkourPolicy.depth_latent)")
    if kind == "depth_image" and depth2ray is None:
      raise ValueError("input depth_image needs a Depth2Ray model (rl/models/depth2ray.py)")
    if kind == "depth_image" and getattr(getattr(depth2ray, "cfg", None), "frames", 1) != 1:
      raise ValueError("input depth_image takes a single-frame Depth2Ray (frames: 1): the window already holds history")
    self.kind, self.parkour, self.depth2ray = kind, parkour, depth2ray
    # the observation group in the net's depth range: the image or the far view of `camera`
    # (the env's DepthCamera; without one, "depth")
    self.depth_key = "depth"
    if kind == "depth_image" and camera is not None:
      from parkoursafe.rl.models.depth2ray import camera_view

      self.depth_key = camera_view(depth2ray.cfg, camera.cfg, "selector input depth_image")

  @torch.no_grad()
  def __call__(self, obs: TensorDict) -> torch.Tensor:
    if self.kind == "depth_latent":
      return self.parkour.depth_latent.float()
    if self.kind == "ray":
      if "rays" not in obs.keys():
        raise KeyError("input ray needs the observation group 'rays' (ParkourObsConfig.use_rays: true)")
      return obs["rays"].float()
    if self.depth_key not in obs.keys():
      raise KeyError(f"input depth_image needs the observation group '{self.depth_key}' "
                     "(ParkourObsConfig.use_depth: true; depth_far: depth.far_view > 0)")
    return self.depth2ray(obs[self.depth_key]).float()


class RefreshClock:
  """Which worlds' current observation carries a new sensor frame. Call `advance(reset_mask)` exactly once
  per observation, before using it (reset_mask: worlds whose observation is the first of an episode, i.e.
  the previous step's dones; all True for the observation of env.reset()). Returns the (N,) bool mask.
  No host<->device sync: the refresh decision comes from the camera's host-side step counter."""

  def __init__(self, env, refresh_every: int = 5):
    self.camera = getattr(env, "depth_camera", None)
    self.refresh_every = int(self.camera.cfg.update_every) if self.camera is not None else int(refresh_every)
    if self.refresh_every < 1:
      raise ValueError("refresh_every must be >= 1")
    self._calls = 0  # own counter without a camera: refresh on every refresh_every-th observation, the first included
    self._last_steps = self.camera.steps if self.camera is not None else 0

  def advance(self, reset_mask: torch.Tensor) -> torch.Tensor:
    if self.camera is not None:
      # DepthCamera.update() refreshes when its counter, before the increment, is a multiple of update_every;
      # the counter went from _last_steps to steps since the previous observation
      before, now = self._last_steps, self.camera.steps
      refreshed = any(s % self.refresh_every == 0 for s in range(before, now))
      self._last_steps = now
    else:
      refreshed = self._calls % self.refresh_every == 0
    self._calls += 1
    return reset_mask.bool() | refreshed
