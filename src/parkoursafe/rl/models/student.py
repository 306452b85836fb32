"""The parkour depth student (paper Sec. III-B phase 2, Extreme Parkour's depth policy) and its runtime.

Networks:

* :class:`DepthEncoder` -- one normalised depth frame (N, H, W) -> the depth latent (N, L), L = 32 by
  default (Extreme Parkour's depth latent). A function of the frame only, so the selector can
  compute it from the same frames without the student's recurrent state.
* :class:`StudentActor` -- per policy step: the proprioception with its two waypoint-yaw slots
  zeroed (the student never sees the waypoints) and the depth latent enter a GRU cell; a head on
  the GRU state predicts the yaw errors (delta_yaw, delta_next_yaw) the student chooses itself,
  written back into the proprio's yaw slots (as Extreme Parkour does), and an MLP on
  [GRU state, that proprio] outputs the 12 actions.

Runtime: :class:`ParkourPolicy` (``act(obs)``, ``reset(dones)``, ``depth_latent``, ``latent_dim``) on
an env with ``obs.use_depth``; it loads a student checkpoint or, as a fallback, a teacher's
TorchScript export (which has no depth latent: ``depth_latent`` raises).
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import torch
import torch.nn as nn
from tensordict import TensorDict

from parkoursafe.config import bounded, choice, from_dict, to_dict
from parkoursafe.rl.checkpoint import CheckpointError, find_latest_checkpoint, read_checkpoint

STUDENT_CHECKPOINT_FORMAT = "parkoursafe.depth_student"
STUDENT_CHECKPOINT_VERSION = 1


@dataclasses.dataclass(frozen=True)
class StudentConfig:
  depth_height: int = bounded(58, 8, 4096)
  depth_width: int = bounded(87, 8, 4096)
  proprio_dim: int = bounded(53, 1, None)  # ParkourEnv's proprio (rl/ never imports an env: the script checks it)
  yaw_slots: tuple[int, int] = bounded((6, 8), 0, None)  # proprio[6:8] = delta_yaw, delta_next_yaw (PROPRIO_LAYOUT)
  conv_channels: tuple[int, int, int] = bounded((16, 32, 64), 1, 1024)  # three stride-2 convs (5x5, 3x3, 3x3)
  latent_dim: int = bounded(32, 1, 4096)  # the depth latent (Extreme Parkour: 32)
  gru_hidden: int = bounded(256, 1, 8192)
  mlp_dims: tuple[int, ...] = (512, 256, 128)
  activation: str = choice("elu", ("elu", "relu", "tanh"))


def _act(name: str) -> nn.Module:
  return {"elu": nn.ELU, "relu": nn.ReLU, "tanh": nn.Tanh}[name]()


class DepthEncoder(nn.Module):
  """(N, H, W) normalised depth -> (N, latent_dim): three stride-2 convolutions, a linear layer."""

  def __init__(self, cfg: StudentConfig):
    super().__init__()
    c1, c2, c3 = cfg.conv_channels
    self.height, self.width = int(cfg.depth_height), int(cfg.depth_width)
    self.convs = nn.Sequential(
      nn.Conv2d(1, c1, 5, stride=2, padding=2), _act(cfg.activation),
      nn.Conv2d(c1, c2, 3, stride=2, padding=1), _act(cfg.activation),
      nn.Conv2d(c2, c3, 3, stride=2, padding=1), _act(cfg.activation),
    )
    with torch.no_grad():
      flat = int(self.convs(torch.zeros(1, 1, self.height, self.width)).numel())
    self.head = nn.Sequential(nn.Flatten(), nn.Linear(flat, 128), _act(cfg.activation), nn.Linear(128, cfg.latent_dim))

  def forward(self, depth: torch.Tensor) -> torch.Tensor:
    if not torch.jit.is_tracing() and (depth.shape[-2] != self.height or depth.shape[-1] != self.width):
      raise ValueError(f"depth frames of shape {(depth.shape[-2], depth.shape[-1])}, the encoder takes {(self.height, self.width)}")
    return self.head(self.convs(depth.unsqueeze(1)))


def _mlp(in_dim: int, dims, out_dim: int, activation: str) -> nn.Sequential:
  layers, d = [], in_dim
  for h in dims:
    layers += [nn.Linear(d, h), _act(activation)]
    d = h
  return nn.Sequential(*layers, nn.Linear(d, out_dim))


class StudentActor(nn.Module):
  """One policy step: (proprio, depth latent, GRU state) -> (actions, yaw, new GRU state)."""

  num_actions = 12

  def __init__(self, cfg: StudentConfig):
    super().__init__()
    self.cfg = cfg
    self.yaw_slots = (int(cfg.yaw_slots[0]), int(cfg.yaw_slots[1]))
    if self.yaw_slots[1] - self.yaw_slots[0] != 2 or self.yaw_slots[1] > cfg.proprio_dim:
      raise ValueError(f"yaw_slots {cfg.yaw_slots} must be two adjacent proprio entries (proprio_dim {cfg.proprio_dim})")
    self.depth_encoder = DepthEncoder(cfg)
    self.gru = nn.GRUCell(cfg.latent_dim + cfg.proprio_dim, cfg.gru_hidden)
    self.yaw_head = nn.Linear(cfg.gru_hidden, 2)  # (delta_yaw, delta_next_yaw)
    self.action_mlp = _mlp(cfg.gru_hidden + cfg.proprio_dim, cfg.mlp_dims, self.num_actions, cfg.activation)

  def step(self, proprio: torch.Tensor, latent: torch.Tensor, hidden: torch.Tensor):
    a, b = self.yaw_slots
    blind = torch.cat([proprio[:, :a], torch.zeros_like(proprio[:, a:b]), proprio[:, b:]], dim=1)  # waypoints: teacher's
    hidden = self.gru(torch.cat([latent, blind], dim=1), hidden)
    yaw = self.yaw_head(hidden)
    own = torch.cat([blind[:, :a], yaw, blind[:, b:]], dim=1)
    return self.action_mlp(torch.cat([hidden, own], dim=1)), yaw, hidden

  def forward(self, depth: torch.Tensor, proprio: torch.Tensor, hidden: torch.Tensor):
    """Scriptable single step: returns (actions, yaw, hidden, depth latent)."""
    latent = self.depth_encoder(depth)
    actions, yaw, hidden = self.step(proprio, latent, hidden)
    return actions, yaw, hidden, latent

  def initial_hidden(self, n: int, device=None) -> torch.Tensor:
    return torch.zeros(n, self.cfg.gru_hidden, device=device)


def distillation_loss(actions: torch.Tensor, teacher_actions: torch.Tensor, yaw: torch.Tensor,
                      yaw_target: torch.Tensor, yaw_weight: float = 1.0,
                      label_clip: float | None = None) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
  """DAgger loss: MSE(actions, teacher's) + yaw_weight * MSE(yaw, waypoint yaw errors). Returns (total, a, y).

  `label_clip`: the teacher's actions are clipped to [-label_clip, label_clip] first, as the env
  executes them, so a teacher mean far past the clip asks the student for the clip, not for itself."""
  if label_clip is not None:
    teacher_actions = teacher_actions.clamp(-label_clip, label_clip)
  action_loss = torch.mean((actions - teacher_actions) ** 2)
  yaw_loss = torch.mean((yaw - yaw_target) ** 2)
  return action_loss + yaw_weight * yaw_loss, action_loss, yaw_loss


# ------------------------------------------------------------------------------------------ checkpoints
def load_student_checkpoint(path: str | os.PathLike, map_location=None) -> dict:
  """Reads a student checkpoint (format ``parkoursafe.depth_student``); raises CheckpointError."""
  return read_checkpoint(path, STUDENT_CHECKPOINT_FORMAT, STUDENT_CHECKPOINT_VERSION, ("student_cfg", "student_state_dict"),
                         map_location)


DEPLOY_KEYS = ("format", "format_version", "iter", "tot_steps", "student_cfg", "student_state_dict", "distill_cfg", "teacher",
               "action_clip")


def save_deployable_student(src: str | os.PathLike, dst: str | os.PathLike) -> Path:
  """Writes the part of a student checkpoint a policy needs (weights and config, no optimizer, env or
  RNG state: a third of the size) atomically to `dst`; it loads like the full checkpoint."""
  from parkoursafe.rl.checkpoint import atomic_save

  data = load_student_checkpoint(src, map_location="cpu")
  return atomic_save({k: data[k] for k in DEPLOY_KEYS if k in data}, dst)


def student_from_checkpoint(data: dict, device=None) -> StudentActor:
  actor = StudentActor(from_dict(StudentConfig, data["student_cfg"], "<student checkpoint>"))
  actor.load_state_dict(data["student_state_dict"])
  return actor.to(device).eval()


def export_student(actor: StudentActor, folder: str | os.PathLike, action_clip: float | None = None,
                   onnx: bool | None = None) -> dict[str, Path]:
  """TorchScript exports: student.pt (depth, proprio, hidden) -> (actions, yaw, hidden, latent) and
  depth_encoder.pt (depth) -> latent (for the selector), plus student_cfg.json. CPU copies, scripted.

  With `onnx` (None: when onnx and onnxruntime are installed) also student.onnx (inputs depth, proprio,
  hidden; outputs actions, yaw, hidden_out, latent) and depth_encoder.onnx, each checked against torch on
  random inputs; `action_clip` (the clip the student trained under) goes into student_cfg.json's sibling
  student_runtime.json, which ParkourPolicy.load reads for an ONNX student."""
  import copy
  import json

  from parkoursafe.rl.export.onnx_export import export_onnx, onnx_available

  folder = Path(folder)
  folder.mkdir(parents=True, exist_ok=True)
  cfg = actor.cfg
  cpu = copy.deepcopy(actor).cpu().eval()
  depth = torch.zeros(2, cfg.depth_height, cfg.depth_width)
  proprio, hidden = torch.zeros(2, cfg.proprio_dim), torch.zeros(2, cfg.gru_hidden)
  paths = {"student": folder / "student.pt", "depth_encoder": folder / "depth_encoder.pt",
           "config": folder / "student_cfg.json"}
  with torch.no_grad():
    torch.jit.script(cpu).save(str(paths["student"]))  # scripted: no shapes baked in, the frame-size check kept
    torch.jit.script(cpu.depth_encoder).save(str(paths["depth_encoder"]))
  paths["config"].write_text(json.dumps(to_dict(cfg), indent=2))
  if action_clip is not None:
    paths["runtime"] = folder / STUDENT_RUNTIME_NAME
    paths["runtime"].write_text(json.dumps({"action_clip": float(action_clip)}, indent=2))
  if onnx if onnx is not None else onnx_available():
    paths["student_onnx"] = export_onnx(cpu, (depth, proprio, hidden), folder / "student.onnx",
                                        ["depth", "proprio", "hidden"], ["actions", "yaw", "hidden_out", "latent"])
    paths["depth_encoder_onnx"] = export_onnx(cpu.depth_encoder, (depth,), folder / "depth_encoder.onnx", ["depth"],
                                              ["latent"])
  return paths


STUDENT_RUNTIME_NAME = "student_runtime.json"


class OnnxStudent:
  """student.onnx (with student_cfg.json beside it) in the place of a StudentActor: called with (depth,
  proprio, hidden), gives (actions, yaw, hidden, latent); ``cfg``, ``initial_hidden`` as the actor's."""

  def __init__(self, path: str | os.PathLike):
    import json

    from parkoursafe.rl.export.onnx_export import OnnxModule

    path = Path(path)
    cfg_file = path.parent / "student_cfg.json"
    if not cfg_file.is_file():
      raise FileNotFoundError(f"{path}: an ONNX student needs its student_cfg.json beside it ({cfg_file})")
    self.cfg = from_dict(StudentConfig, json.loads(cfg_file.read_text()), str(cfg_file))
    self.module, self.path = OnnxModule(path), path

  def __call__(self, depth: torch.Tensor, proprio: torch.Tensor, hidden: torch.Tensor):
    return self.module(depth, proprio, hidden)

  def eval(self) -> OnnxStudent:
    return self

  def initial_hidden(self, n: int, device=None) -> torch.Tensor:
    return torch.zeros(n, self.cfg.gru_hidden, device=device)


# ------------------------------------------------------------------------------------------ runtime
# Every policy clips its actions as its training env did (ParkourTaskConfig.clip_actions), and the runtime
# applies that clip itself: an env that hosts several policies (evaluation, selector) must not clip them
# all alike -- the avoid policy trains unclipped. A teacher's clip is in its run's config.yaml, a
# student's in its checkpoint ("action_clip"). Student checkpoints written before that key existed all
# trained under the old 1.2 clip.
LEGACY_STUDENT_ACTION_CLIP = 1.2


def student_action_clip(data: dict) -> float:
  """The action clip a student checkpoint (its dict) trained under."""
  return float(data.get("action_clip", LEGACY_STUDENT_ACTION_CLIP))


class ParkourPolicy:
  """The parkour policy for closed-loop use (selector, evaluation): batched, no host syncs.

  ``act(obs)`` -> (N, 12) actions from obs["depth"] and obs["proprio"] (student), advancing the
  per-world GRU state; ``reset(dones)`` zeroes the state of the masked worlds only;
  ``depth_latent`` is the (N, latent_dim) latent of the frames seen by the last ``act`` (the encoder
  is a function of the frame: recomputing it every step equals recomputing it at each refresh).

  Teacher fallback (``ParkourPolicy.teacher(path, obs_groups)``): a TorchScript teacher export fed the
  concatenated groups; it has no depth latent, so ``depth_latent`` and ``latent_dim`` raise.

  Actions are clipped to +-``clip_actions`` (None: not clipped). ``load``, ``student`` and ``teacher``
  take it from the policy's own training (see LEGACY_STUDENT_ACTION_CLIP above).
  """

  def __init__(self, actor: StudentActor | None = None, teacher=None, teacher_groups=None, device="cpu",
               clip_actions: float | None = None):
    self.device = torch.device(device)
    self.clip_actions = clip_actions
    self.actor, self._teacher, self._teacher_groups = actor, teacher, list(teacher_groups or [])
    self.is_student = actor is not None
    self._hidden: torch.Tensor | None = None
    self._latent: torch.Tensor | None = None
    self.last_yaw: torch.Tensor | None = None

  # -- construction
  @classmethod
  def load(cls, path: str | os.PathLike, device="cpu", teacher_groups=("proprio", "scan", "priv", "history")):
    """A student run folder (its latest model_*.pt) or checkpoint file, or an ONNX student export
    (student.onnx); else a TorchScript or ONNX teacher export (file, or a folder with
    exported/policy.pt or exported/policy.onnx) as the fallback."""
    p = Path(path)
    if p.suffix == ".onnx" and p.is_file():
      return cls.student_onnx(p, device) if (p.parent / "student_cfg.json").is_file() else \
        cls.teacher(p, teacher_groups, device)
    if p.is_dir():
      ckpt = find_latest_checkpoint(p)
      if ckpt is not None and _is_student_file(ckpt):
        return cls.student(ckpt, device)
      for export in (p / "exported" / "policy.pt", p / "exported" / "policy.onnx"):
        if export.is_file():
          return cls.teacher(export, teacher_groups, device)
      raise FileNotFoundError(f"{p}: neither a student checkpoint (model_*.pt) nor a teacher export (exported/policy.pt)")
    if not p.is_file():
      raise FileNotFoundError(f"no parkour policy at {p}")
    return cls.student(p, device) if _is_student_file(p) else cls.teacher(p, teacher_groups, device)

  @classmethod
  def student(cls, path, device="cpu"):
    data = load_student_checkpoint(path, map_location=device)
    return cls(actor=student_from_checkpoint(data, device), device=device, clip_actions=student_action_clip(data))

  @classmethod
  def student_onnx(cls, path, device="cpu"):
    """An ONNX student export (student.onnx, student_cfg.json and student_runtime.json beside it)."""
    import json

    runtime = Path(path).parent / STUDENT_RUNTIME_NAME
    data = json.loads(runtime.read_text()) if runtime.is_file() else {}
    return cls(actor=OnnxStudent(path), device=device, clip_actions=student_action_clip(data))

  @classmethod
  def teacher(cls, path, obs_groups=("proprio", "scan", "priv", "history"), device="cpu"):
    from parkoursafe.rl.export.onnx_export import load_exported

    try:
      module = load_exported(path, device)
    except ModuleNotFoundError:
      raise
    except Exception as e:
      raise CheckpointError(f"{path} is neither a student checkpoint nor a TorchScript teacher export "
                            f"[{type(e).__name__}]") from e
    from parkoursafe.rl.export.teacher_export import teacher_action_clip, teacher_run_config

    clip = teacher_action_clip(teacher_run_config(path))
    return cls(teacher=module.eval(), teacher_groups=obs_groups, device=device, clip_actions=clip)

  # -- interface
  @property
  def latent_dim(self) -> int:
    if not self.is_student:
      raise AttributeError("the teacher fallback has no depth latent (it sees scan dots, not depth)")
    return int(self.actor.cfg.latent_dim)

  @property
  def depth_latent(self) -> torch.Tensor:
    if not self.is_student:
      raise AttributeError("the teacher fallback has no depth latent (it sees scan dots, not depth)")
    if self._latent is None:
      raise RuntimeError("depth_latent is available after the first act()")
    return self._latent

  @torch.no_grad()
  def act(self, obs: TensorDict) -> torch.Tensor:
    if not self.is_student:
      actions = self._teacher(torch.cat([obs[g] for g in self._teacher_groups], dim=1))
    else:
      proprio, depth = obs["proprio"], obs["depth"]
      if self._hidden is None or self._hidden.shape[0] != proprio.shape[0]:
        self._hidden = self.actor.initial_hidden(proprio.shape[0], proprio.device)
      actions, self.last_yaw, self._hidden, self._latent = self.actor(depth, proprio, self._hidden)
    c = self.clip_actions
    if c is None:
      return actions
    # +-inf would clamp to +-c silently: as NaN (which survives the clamp) the env's finiteness check refuses it
    return torch.clamp(actions.masked_fill(torch.isinf(actions), float("nan")), -c, c)

  @torch.no_grad()
  def check_fits(self, obs: TensorDict, num_actions: int, path="") -> None:
    """One world's observation through the policy, its recurrent state untouched: another observation
    or action size fails here, naming the file, not mid-rollout."""
    from parkoursafe.rl.models.policies import _check_forward

    if not self.is_student:
      x = torch.cat([obs[g][:1] for g in self._teacher_groups], dim=1).float()
      _check_forward(lambda: self._teacher(x), f"parkour teacher export {path}",
                     f"{x.shape[1]} values of {self._teacher_groups}", num_actions)
      return
    proprio, depth = obs["proprio"][:1], obs["depth"][:1]
    hidden = self.actor.initial_hidden(1, proprio.device)
    _check_forward(lambda: self.actor(depth, proprio, hidden)[0], f"parkour student {path}",
                   f"proprio {tuple(proprio.shape[1:])}, depth {tuple(depth.shape[1:])}", num_actions)

  def reset(self, dones: torch.Tensor | None = None) -> None:
    """Zeroes the recurrent state of the worlds where `dones` is True (all worlds for None)."""
    if self._hidden is None:
      return
    if dones is None:
      self._hidden = torch.zeros_like(self._hidden)
    else:
      self._hidden = self._hidden * (~dones.to(torch.bool))[:, None].to(self._hidden.dtype)

  __call__ = act


def _is_student_file(path: Path) -> bool:
  import warnings

  try:
    with warnings.catch_warnings():  # a TorchScript export is a zip too: torch.load warns before dispatching
      warnings.simplefilter("ignore")
      data = torch.load(path, map_location="cpu", weights_only=True)
  except Exception:
    return False
  return isinstance(data, dict) and data.get("format") == STUDENT_CHECKPOINT_FORMAT
