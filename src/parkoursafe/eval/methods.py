"""Navigation methods the evaluation compares (Table I and II), behind one protocol.

A method acts on the observation TensorDict of the evaluation env (a ParkourEnv with the depth
camera and the ray fan on) and says per world which policy acted (`active`: 0 = parkour,
1 = avoid). ParkourOnly and AvoidOnly live here; the selector, the oracle and the reach-avoid
switch come from `parkoursafe.selector.runtime`. `build_method` turns a method name and the
checkpoint paths into a method, or raises `MethodUnavailable` with the reason (a missing
checkpoint, a module not written yet), which the evaluation prints as "not available: <why>".
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Protocol

import torch
from tensordict import TensorDict

from parkoursafe.eval.config import AVOID_RAY_SOURCES, CheckpointsConfig, resolve
from parkoursafe.rl.checkpoint import file_sha256

PARKOUR, AVOID = 0, 1


class MethodUnavailable(RuntimeError):
  """The method cannot run here (missing checkpoint or component); the message says why."""


class NavigationMethod(Protocol):
  name: str
  active: torch.Tensor  # (N,) long: 0 parkour, 1 avoid (after the last act)

  def reset(self, mask: torch.Tensor) -> None: ...

  def act(self, obs: TensorDict) -> torch.Tensor: ...


def checkpoint_file(path: str, what: str, hint: str) -> Path:
  """The resolved checkpoint path, or MethodUnavailable naming what is missing and how to make it."""
  p = resolve(path)
  if not p.exists():
    raise MethodUnavailable(f"no {what} checkpoint at {path} ({hint})")
  return p


class _SinglePolicy:
  """One policy for every world, every step."""

  def __init__(self, name: str, policy, num_envs: int, device, which: int):
    self.name, self.policy = name, policy
    self.active = torch.full((num_envs,), which, dtype=torch.long, device=device)

  def reset(self, mask: torch.Tensor) -> None:
    self.policy.reset(mask)

  def act(self, obs: TensorDict) -> torch.Tensor:
    return self.policy.act(obs)


class ParkourOnly(_SinglePolicy):
  def __init__(self, policy, num_envs: int, device, name: str = "parkour_only"):
    super().__init__(name, policy, num_envs, device, PARKOUR)


class AvoidOnly(_SinglePolicy):
  def __init__(self, policy, num_envs: int, device, name: str = "avoid_only"):
    super().__init__(name, policy, num_envs, device, AVOID)


# ------------------------------------------------------------------------------------------ policies
def load_parkour_policy(ckpts: CheckpointsConfig, env) -> tuple[object, dict]:
  """The parkour policy runtime (rl/models/student.py ParkourPolicy: a student checkpoint or run folder, or a
  teacher export as its fallback) and its checkpoint record."""
  path = checkpoint_file(ckpts.parkour, "parkour policy",
                         "train one: scripts/train_parkour.py --phase teacher, then --phase student")
  from parkoursafe.rl.models.student import ParkourPolicy

  policy = ParkourPolicy.load(path, device=env.device)
  policy.check_fits(env.get_observations(), env.num_actions, path)
  kind = "student" if policy.is_student else "teacher export (fallback: no depth latent)"
  return policy, {"path": str(ckpts.parkour), "kind": kind, "action_clip": policy.clip_actions, **_file_record(path)}


def load_avoid_policy(ckpts: CheckpointsConfig, env) -> tuple[object, dict]:
  """The avoid policy runtime (rl/models/policies.py AvoidPolicy on obs["avoid"]) and its checkpoint record."""
  path = checkpoint_file(ckpts.avoid, "avoid policy", "train one: scripts/train_avoid.py")
  from parkoursafe.rl.models.policies import AvoidPolicy

  policy = AvoidPolicy(path, device=env.device)
  policy.check_fits(env.get_observations(), env.num_actions)
  return policy, {"path": str(ckpts.avoid), "sha256": policy.sha256}


def load_depth2ray_model(ckpts: CheckpointsConfig, env) -> tuple[object, dict]:
  path = checkpoint_file(ckpts.depth2ray, "Depth2Ray", "train one: scripts/train_parkour.py --phase depth2ray")
  from parkoursafe.rl.models.depth2ray import load_depth2ray

  model = load_depth2ray(path).to(env.device).eval()
  return model, {"path": str(ckpts.depth2ray), **_file_record(path)}


def _file_record(path: Path) -> dict:
  """sha256 of a checkpoint file (a run folder: of each of its .pt files)."""
  if path.is_file():
    return {"sha256": file_sha256(path)}
  return {"sha256": {str(f.relative_to(path)): file_sha256(f) for f in sorted(path.rglob("*.pt"))}}


class PolicyCache:
  """Loads each policy once per env (several methods share the parkour and avoid policies) and
  remembers the reason when one cannot be loaded."""

  def __init__(self, ckpts: CheckpointsConfig, env, avoid_rays: str = "privileged"):
    if avoid_rays not in AVOID_RAY_SOURCES:
      raise ValueError(f"avoid_rays must be one of {AVOID_RAY_SOURCES}, got {avoid_rays!r}")
    self.ckpts, self.env, self.avoid_rays = ckpts, env, avoid_rays
    self._loaded: dict[str, tuple[object, dict] | MethodUnavailable] = {}
    self.records: dict[str, dict] = {}

  def get(self, which: str):
    if which not in self._loaded:
      loader = {"parkour": load_parkour_policy, "avoid": load_avoid_policy, "depth2ray": load_depth2ray_model}[which]
      try:
        self._loaded[which] = loader(self.ckpts, self.env)
        self.records[which] = self._loaded[which][1]
        if which == "avoid" and self.avoid_rays == "depth2ray":
          self._loaded[which] = (self._avoid_on_depth(self._loaded[which][0]), self.records[which])
      except MethodUnavailable as e:
        self._loaded[which] = e
    got = self._loaded[which]
    if isinstance(got, MethodUnavailable):
      raise MethodUnavailable(str(got))
    return got[0]

  def _avoid_on_depth(self, avoid):
    """The avoid policy on Depth2Ray's rays (avoid_rays: depth2ray); the rays' source goes in its record."""
    from parkoursafe.rl.models.depth2ray import camera_view
    from parkoursafe.rl.models.policies import AvoidPolicyOnDepth

    if self.env.depth_camera is None:
      raise MethodUnavailable("avoid_rays depth2ray needs the depth camera (env.obs.use_depth: true)")
    d2r = self.get("depth2ray")
    key = camera_view(d2r.cfg, self.env.depth_camera.cfg, "avoid_rays depth2ray")
    self.records["avoid"] = {**self.records["avoid"], "rays": f"depth2ray ({key})"}
    return AvoidPolicyOnDepth(avoid, d2r, key, self.env.env_cfg.avoid_obs.clip)


# ------------------------------------------------------------------------------------------ methods
def handover_gate(env, max_speed: float | None):
  """The switching methods' HandoverGate on the env's planar base speed (None: no gate)."""
  if max_speed is None:
    return None
  from parkoursafe.selector.runtime import HandoverGate

  return HandoverGate(max_speed, lambda: torch.linalg.vector_norm(env.base_lin_vel[:, :2], dim=1))


def build_method(name: str, policies: PolicyCache, ckpts: CheckpointsConfig, env,
                 handover_max_speed: float | None = None, selector_theta: float | None = None,
                 blend_steps: int = 0, selector_rays: str = "privileged",
                 oracle_hand_back: float | None = 0.6) -> NavigationMethod:
  """A method by name: parkour_only, avoid_only, selector (Table I "ours"), oracle (or oracle/<d>m: it sees
  only d m ahead), oracle_avoid (or oracle_avoid/<d>m: avoid first, parkour only for a low box, handed back
  `oracle_hand_back` m past it, None: never), reach_avoid, or a Table II cell ``selector/<model>_n<n>_<input>``. Raises
  MethodUnavailable. `handover_max_speed` (m/s) gates every switching method's avoid -> parkour hand-over
  (`HandoverGate`); `selector_theta` replaces the trained theta of "selector" (the grid cells keep theirs);
  `blend_steps` blends the actions after a switch (`SwitchingRuntime`); `selector_rays` "depth2ray" feeds a
  predictor trained on the privileged ray fan Depth2Ray's rays instead (its record then reads input
  depth_image, trained_input ray)."""
  n, dev = env.num_envs, env.device
  if name == "parkour_only":
    return ParkourOnly(policies.get("parkour"), n, dev)
  if name == "avoid_only":
    return AvoidOnly(policies.get("avoid"), n, dev)
  lookahead = oracle_lookahead(name)
  if name not in ("selector", "reach_avoid") and lookahead is None and not name.startswith("selector/"):
    raise ValueError(f"unknown method {name!r}: use parkour_only, avoid_only, selector, oracle, oracle/<d>m, "
                     f"oracle_avoid, oracle_avoid/<d>m, reach_avoid or selector/<model>_n<n>_<input>")
  parkour, avoid = policies.get("parkour"), policies.get("avoid")
  from parkoursafe.selector import runtime
  from parkoursafe.selector.features import FeatureExtractor, RefreshClock

  gate = handover_gate(env, handover_max_speed)
  if lookahead is not None:
    prefer = "avoid" if name.split("/")[0] == "oracle_avoid" else "parkour"
    hand_back = math.inf if oracle_hand_back is None else float(oracle_hand_back)
    return runtime.OracleSelector(env, parkour, avoid, lookahead=lookahead, name=name, gate=gate,
                                  blend_steps=blend_steps, prefer=prefer, hand_back_after=hand_back)
  if name == "reach_avoid":  # its distance check reads the rays the avoid policy acts on
    rays = FeatureExtractor("ray")
    if policies.avoid_rays == "depth2ray":
      rays = FeatureExtractor("depth_image", depth2ray=policies.get("depth2ray"), camera=env.depth_camera)
    return runtime.ReachAvoidSelector(parkour, avoid, env.ray_fan.angles, rays, name=name, gate=gate,
                                      blend_steps=blend_steps)
  given = selector_checkpoint(name, ckpts)
  path = checkpoint_file(given, "selector predictor",
                         "train it: scripts/train_selector.py (one cell, or --grid for Table II)")
  from parkoursafe.selector.train import is_theta_only_cell, load_predictor, predictor_weights

  predictor, theta, record = load_predictor(path, device=env.device)
  prefer = runtime.predictor_driver(record)
  trained = kind = record["input"]
  if kind == "depth_latent":
    if not getattr(parkour, "is_student", False):
      raise MethodUnavailable("input depth_latent needs the depth student; the parkour checkpoint is a teacher export")
    # another student's latent means something else: the predictor would read noise
    made_with, running = runtime.latent_student_sha256(record), policies.records["parkour"]["sha256"]
    running = sorted(running.values()) if isinstance(running, dict) else [running]  # a run folder: its .pt files
    if made_with is not None and made_with not in running:
      raise MethodUnavailable(f"{given} reads the depth latent of the student with sha256 {made_with[:12]}, and the "
                              f"parkour checkpoint {ckpts.parkour} is another ({running[-1][:12]}): collect and "
                              f"train the cell with this student (scripts/train_selector.py --collect)")
  if selector_rays not in AVOID_RAY_SOURCES:
    raise ValueError(f"selector_rays must be one of {AVOID_RAY_SOURCES}, got {selector_rays!r}")
  if kind == "ray" and selector_rays == "depth2ray":
    kind = "depth_image"  # the same 11 log-encoded rays, predicted from depth
  depth2ray = policies.get("depth2ray") if kind == "depth_image" else None
  features = FeatureExtractor(kind, parkour=parkour, depth2ray=depth2ray, camera=env.depth_camera)
  # the path as the config gives it (the resolved one names this machine's folders), as the other policies'
  if is_theta_only_cell(path):  # theta from the cell's result.json, the weights from the cell it names
    weights = predictor_weights(path)
    record = {"path": given, "theta_file_sha256": file_sha256(path / "result.json"),
              "weights": os.path.normpath(Path(given) / os.path.relpath(weights, path)), "sha256": file_sha256(weights)}
  else:
    record = {"path": str(Path(given) / "predictor.pt") if path.is_dir() else given, **_file_record(path)}
  record.update(theta=theta, input=kind)
  if trained != kind:
    record["trained_input"] = trained
  if name == "selector" and selector_theta is not None:
    if not math.isfinite(selector_theta):
      raise ValueError(f"selector_theta must be finite, got {selector_theta}")
    record.update(theta=float(selector_theta), theta_trained=theta)
    theta = float(selector_theta)
  if prefer != "parkour":
    record["driver"] = prefer
  policies.records[name] = record
  return runtime.PolicySelector(parkour, avoid, predictor, theta, features, RefreshClock(env), name=name, gate=gate,
                                blend_steps=blend_steps, prefer=prefer)


def oracle_lookahead(name: str) -> float | None:
  """The oracle's lookahead in m: "oracle" sees the whole track (it switches at once when the next box is too
  tall), "oracle/<d>m" only d m ahead, so it hands over to avoid d m before the box's near edge (a sweep of
  the room the avoid policy needs); the same for "oracle_avoid" (d m before a low box it hands over to
  parkour); None for every other method name."""
  head, _, text = name.partition("/")
  if head not in ("oracle", "oracle_avoid"):
    return None
  if name == head:
    return math.inf
  try:
    d = float(text[:-1]) if text.endswith("m") else math.nan
  except ValueError:
    d = math.nan
  if not (math.isfinite(d) and d > 0):
    raise ValueError(f"method {name!r}: the oracle's lookahead must read {head}/<d>m with d > 0 metres, "
                     f"e.g. {head}/2.5m")
  return d


def selector_checkpoint(name: str, ckpts: CheckpointsConfig) -> str:
  """The checkpoint of "selector" or of a grid cell "selector/<model>_n<n>_<input>" (a cell folder
  with predictor.pt, as scripts/train_selector.py writes them, or the file itself)."""
  if name == "selector":
    return ckpts.selector
  model, n, inputs = name.split("/", 1)[1].split("_", 2)
  return ckpts.selector_grid.format(model=model, n=int(n[1:]), input=inputs)
