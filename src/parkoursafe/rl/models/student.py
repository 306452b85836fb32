"""The parkour depth student (paper Sec. III-B phase 2, Extreme Parkour's depth policy) and its runtime.

The student is Extreme Parkour's (rsl_rl/modules/depth_backbone.py, runners/on_policy_runner.py
``learn_vision``): the teacher's actor with the depth latent in the scan latent's place.

* :class:`RecurrentDepthEncoder` -- EP's ``RecurrentDepthBackbone``: conv features of one frame
  (:class:`DepthEncoder`) and the proprioception (waypoint yaw zeroed) -> MLP -> GRU -> tanh ->
  (depth latent (32), yaw (2) scaled by 1.5). It steps only where a frame is new (the camera's 10 Hz,
  and a world's first frame after its reset), and holds its output in between.
* :class:`StudentActor` -- the teacher's history encoder and backbone MLP (copied from the teacher at
  the start of distillation: :meth:`StudentActor.load_teacher_weights`, as EP's ``deepcopy(actor)``),
  fed [proprio with the student's own yaw, depth latent, history latent (, velocity estimate)].

What the student reads is deployable: depth, proprioception and its history, the commanded speed, and
(``yaw_source`` goal, goal_corrected) the goal's direction from the base, which the avoid policy reads too.
The env's waypoint yaw errors (``delta_yaw``, ``delta_next_yaw``) are replaced by the student's own
prediction in the proprio and zeroed in every history entry, and the two terrain-class flags (which
tell a flat world from a parkour one) are held at "parkour" (``hide_terrain_class``): a robot knows
neither. Deliberate differences from EP, each tested: our smaller conv encoder (three stride-2 convs
and a 128-unit head, against EP's 62 k x 128 linear layer), the history and terrain-flag masking (EP's
student reads the env's class flags and its training env's heading-free history), the recurrent state
zeroed at each reset (EP's runner never resets it), a reset world's frame used at once, and the
student's own yaw used everywhere (EP's training takes the true yaw where ``delta_yaw >= 0.6``), and
(``yaw_source``) the yaw as the goal's direction or a correction to it: EP's tracks run between pit edges
that show the way, ours lie on open ground, where a student predicting its yaw from depth alone turned
away from its track as soon as it stepped its own actions.

Runtime: :class:`ParkourPolicy` (``act(obs)``, ``reset(dones)``, ``depth_latent``, ``latent_dim``) on
an env with ``obs.use_depth`` (it reads ``depth``, ``depth_fresh``, ``proprio`` and ``history``); it
loads a student checkpoint or, as a fallback, a teacher's TorchScript export (which has no depth
latent: ``depth_latent`` raises).
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import torch
import torch.nn as nn
from tensordict import TensorDict

from parkoursafe.config import bounded, choice, from_dict, to_dict
from parkoursafe.rl.checkpoint import CheckpointError, find_latest_checkpoint, float32_state, read_checkpoint

STUDENT_CHECKPOINT_FORMAT = "parkoursafe.depth_student"
STUDENT_CHECKPOINT_VERSION = 2  # 2: Extreme Parkour's student (teacher's actor + recurrent depth encoder)
STUDENT_INPUTS = ("depth", "depth_fresh", "proprio", "history", "goal_direction")  # the env groups it reads


@dataclasses.dataclass(frozen=True)
class StudentConfig:
  depth_height: int = bounded(58, 8, 4096)
  depth_width: int = bounded(87, 8, 4096)
  proprio_dim: int = bounded(53, 1, None)  # ParkourEnv's proprio (rl/ never imports an env: the script checks it)
  yaw_slots: tuple[int, int] = bounded((6, 8), 0, None)  # proprio[6:8] = delta_yaw, delta_next_yaw (PROPRIO_LAYOUT)
  terrain_class_slots: tuple[int, int] = bounded((11, 13), 0, None)  # proprio[11:13] = parkour, flat flags
  hide_terrain_class: bool = True  # the student reads the flags as (parkour 1, flat 0) everywhere
  conv_channels: tuple[int, int, int] = bounded((16, 32, 64), 1, 1024)  # three stride-2 convs (5x5, 3x3, 3x3)
  depth_feature_dim: int = bounded(32, 1, 4096)  # the conv encoder's output (EP's scandots_output_dim)
  combine_hidden: int = bounded(128, 1, 8192)  # EP's combination MLP: [features, proprio] -> 128 -> GRU input
  latent_dim: int = bounded(32, 1, 4096)  # the depth latent, in the teacher's scan latent's place (EP: 32)
  gru_hidden: int = bounded(512, 1, 8192)  # EP: 512
  yaw_scale: float = bounded(1.5, 0.0, None)  # EP: yaw = 1.5 * tanh(.)
  # the yaw the student writes into its proprio's heading slots: "depth" (EP: the head's 1.5 * tanh(.), from
  # depth alone), "goal" (the goal's direction, obs goal_direction: what the avoid policy knows of the goal)
  # or "goal_corrected" (that plus the head's correction)
  yaw_source: str = choice("depth", ("depth", "goal", "goal_corrected"))
  history_len: int = bounded(10, 1, 1000)  # the teacher's history (steps)
  history_encoder: str = choice("conv", ("conv", "mlp"))  # the teacher's
  history_hidden_dims: tuple[int, ...] = (256, 128)
  history_latent_dim: int = bounded(20, 1, 4096)  # the teacher's z_hist
  velocity_dim: int = bounded(0, 0, 64)  # the teacher's velocity estimator output (0: it has none)
  estimator_dims: tuple[int, ...] = (128, 64)
  mlp_dims: tuple[int, ...] = (512, 256, 128)  # the teacher's backbone
  activation: str = choice("elu", ("elu", "relu", "tanh"))


def _act(name: str) -> nn.Module:
  return {"elu": nn.ELU, "relu": nn.ReLU, "tanh": nn.Tanh}[name]()


class DepthEncoder(nn.Module):
  """(N, H, W) normalised depth -> (N, depth_feature_dim): three stride-2 convolutions, an MLP head, the
  activation on the output (EP's depth backbone)."""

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
    self.head = nn.Sequential(nn.Flatten(), nn.Linear(flat, 128), _act(cfg.activation),
                              nn.Linear(128, cfg.depth_feature_dim), _act(cfg.activation))

  def forward(self, depth: torch.Tensor) -> torch.Tensor:
    if not torch.jit.is_tracing() and (depth.shape[-2] != self.height or depth.shape[-1] != self.width):
      raise ValueError(f"depth frames of shape {(depth.shape[-2], depth.shape[-1])}, the encoder takes {(self.height, self.width)}")
    return self.head(self.convs(depth.unsqueeze(1)))


def _mlp(in_dim: int, dims, out_dim: int, activation: str, last_activation: str | None = None) -> nn.Sequential:
  layers, d = [], in_dim
  for h in dims:
    layers += [nn.Linear(d, h), _act(activation)]
    d = h
  layers.append(nn.Linear(d, out_dim))
  if last_activation is not None:
    layers.append(_act(last_activation))
  return nn.Sequential(*layers)


class RecurrentDepthEncoder(nn.Module):
  """EP's RecurrentDepthBackbone: (frame, blind proprio, GRU state) -> (tanh [latent, yaw], new state)."""

  def __init__(self, cfg: StudentConfig):
    super().__init__()
    self.features = DepthEncoder(cfg)
    self.combine = _mlp(cfg.depth_feature_dim + cfg.proprio_dim, (cfg.combine_hidden,), cfg.latent_dim, cfg.activation)
    self.gru = nn.GRUCell(cfg.latent_dim, cfg.gru_hidden)
    self.out = nn.Sequential(nn.Linear(cfg.gru_hidden, cfg.latent_dim + 2), nn.Tanh())

  def forward(self, depth: torch.Tensor, blind_proprio: torch.Tensor, hidden: torch.Tensor):
    x = self.combine(torch.cat([self.features(depth), blind_proprio], dim=1))
    hidden = self.gru(x, hidden)
    return self.out(hidden), hidden


class StudentActor(nn.Module):
  """One policy step: (depth, depth_fresh, proprio, history, latent_yaw, GRU state) -> (actions, yaw,
  GRU state, latent_yaw). ``latent_yaw`` (N, latent_dim + 2) is the encoder's held output: the depth
  latent, then the yaw before its 1.5 scale."""

  num_actions = 12

  def __init__(self, cfg: StudentConfig):
    super().__init__()
    from parkoursafe.rl.algorithms.roa import make_history_encoder

    self.cfg = cfg
    self.yaw_slots = (int(cfg.yaw_slots[0]), int(cfg.yaw_slots[1]))
    self.flag_slots = (int(cfg.terrain_class_slots[0]), int(cfg.terrain_class_slots[1]))
    for name, (a, b) in (("yaw_slots", self.yaw_slots), ("terrain_class_slots", self.flag_slots)):
      if b - a != 2 or b > cfg.proprio_dim:
        raise ValueError(f"{name} {(a, b)} must be two adjacent proprio entries (proprio_dim {cfg.proprio_dim})")
    self.hide_terrain_class = bool(cfg.hide_terrain_class)
    self.latent_dim, self.yaw_scale = int(cfg.latent_dim), float(cfg.yaw_scale)
    self.goal_gain = 0.0 if cfg.yaw_source == "depth" else 1.0
    self.head_gain = 0.0 if cfg.yaw_source == "goal" else 1.0
    self.history_len = int(cfg.history_len)
    self.depth_encoder = RecurrentDepthEncoder(cfg)
    self.history_encoder = make_history_encoder(cfg.history_encoder, cfg.proprio_dim, cfg.history_len,
                                                cfg.history_latent_dim, cfg.activation, cfg.history_hidden_dims)
    self.velocity_dim = int(cfg.velocity_dim)
    self.estimator = (_mlp(cfg.proprio_dim, cfg.estimator_dims, cfg.velocity_dim, cfg.activation)
                      if cfg.velocity_dim > 0 else None)
    backbone_in = cfg.proprio_dim + cfg.latent_dim + cfg.history_latent_dim + cfg.velocity_dim
    self.mlp = _mlp(backbone_in, cfg.mlp_dims, self.num_actions, cfg.activation)

  # -- what the student may read
  def blind(self, x: torch.Tensor) -> torch.Tensor:
    """Proprio vectors (..., proprio_dim) with the waypoint yaw zeroed and (hide_terrain_class) the
    terrain flags at (parkour 1, flat 0): out of place."""
    a, b = self.yaw_slots
    x = torch.cat([x[..., :a], torch.zeros_like(x[..., a:b]), x[..., b:]], dim=-1)
    if self.hide_terrain_class:
      c, d = self.flag_slots
      flags = torch.cat([torch.ones_like(x[..., c:c + 1]), torch.zeros_like(x[..., c + 1:d])], dim=-1)
      x = torch.cat([x[..., :c], flags, x[..., d:]], dim=-1)
    return x

  def blind_history(self, history: torch.Tensor) -> torch.Tensor:
    n = history.shape[0]
    return self.blind(history.reshape(n, self.history_len, -1)).reshape(n, -1)

  # -- the two halves of a step
  def encode(self, depth: torch.Tensor, proprio: torch.Tensor, hidden: torch.Tensor):
    """The recurrent depth encoder's step on new frames -> (latent_yaw, hidden)."""
    return self.depth_encoder(depth, self.blind(proprio), hidden)

  def encode_fresh(self, depth: torch.Tensor, fresh: torch.Tensor, proprio: torch.Tensor, latent_yaw: torch.Tensor,
                   hidden: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The encoder's step on the rows where `fresh` (N,) is True alone, the others held -> (latent_yaw,
    hidden): the batched forward's values with one encoder pass per new frame (fewer passes, and a
    smaller graph in training). Out of place."""
    idx = fresh.nonzero().squeeze(1)
    if idx.numel() == 0:
      return latent_yaw, hidden
    if idx.numel() == fresh.numel():
      return self.encode(depth, proprio, hidden)
    new_ly, new_h = self.encode(depth[idx], proprio[idx], hidden[idx])
    return latent_yaw.index_copy(0, idx, new_ly), hidden.index_copy(0, idx, new_h)

  def act(self, proprio: torch.Tensor, history: torch.Tensor, goal_direction: torch.Tensor, latent_yaw: torch.Tensor):
    """Actions from the held encoder output -> (actions, yaw). The yaw enters the proprio without its
    gradient (EP: ``obs_student[:, 6:8] = yaw.detach()``); the action loss trains the latent.
    `goal_direction` (N, 1) is read with the goal yaw sources only."""
    a, b = self.yaw_slots
    latent, head = latent_yaw[:, :self.latent_dim], self.yaw_scale * latent_yaw[:, self.latent_dim:]
    yaw = self.head_gain * head + self.goal_gain * goal_direction  # a gain of 0 keeps the input in an exported graph
    blind = self.blind(proprio)
    own = torch.cat([blind[:, :a], yaw.detach(), blind[:, b:]], dim=1)
    parts = [own, latent, self.history_encoder(self.blind_history(history))]
    if self.estimator is not None:
      parts.append(self.estimator(own))
    return self.mlp(torch.cat(parts, dim=1)), yaw

  def forward(self, depth: torch.Tensor, fresh: torch.Tensor, proprio: torch.Tensor, history: torch.Tensor,
              goal_direction: torch.Tensor, latent_yaw: torch.Tensor, hidden: torch.Tensor):
    """One exportable step: the encoder steps where ``fresh`` (N,) is nonzero, holds elsewhere.
    Returns (actions, yaw, hidden, latent_yaw)."""
    new_latent_yaw, new_hidden = self.encode(depth, proprio, hidden)
    f = fresh.reshape(-1, 1) > 0.5
    latent_yaw = torch.where(f, new_latent_yaw, latent_yaw)
    hidden = torch.where(f, new_hidden, hidden)
    actions, yaw = self.act(proprio, history, goal_direction, latent_yaw)
    return actions, yaw, hidden, latent_yaw

  def initial_state(self, n: int, device=None) -> tuple[torch.Tensor, torch.Tensor]:
    """(GRU state, held encoder output) of a world before its first frame: zeros."""
    return (torch.zeros(n, self.cfg.gru_hidden, device=device),
            torch.zeros(n, self.cfg.latent_dim + 2, device=device))

  # -- from the teacher
  def load_teacher_weights(self, teacher) -> None:
    """Copies the teacher's (ROAActor) history encoder, backbone and velocity estimator into the student,
    as EP starts its depth actor from ``deepcopy(actor)``; ValueError when the shapes do not fit."""
    if getattr(teacher, "extra_groups", []):
      raise ValueError(f"the teacher's backbone reads further groups {teacher.extra_groups}: the student cannot")
    if (teacher.velocity_dim > 0) != (self.velocity_dim > 0):
      raise ValueError(f"the teacher has a velocity estimator of {teacher.velocity_dim} outputs, the student config "
                       f"velocity_dim {self.velocity_dim}: set distill.student.velocity_dim to the teacher's")
    pairs = [("history_encoder", teacher.history_encoder, self.history_encoder), ("mlp", teacher.mlp, self.mlp)]
    if self.estimator is not None:
      pairs.append(("estimator", teacher.estimator, self.estimator))
    for name, src, dst in pairs:
      src_sd, dst_sd = src.state_dict(), dst.state_dict()
      shapes = lambda sd: [tuple(v.shape) for v in sd.values()]  # noqa: E731
      if shapes(src_sd) != shapes(dst_sd):
        raise ValueError(f"the teacher's {name} {shapes(src_sd)} does not fit the student's {shapes(dst_sd)}: set "
                         "distill.student's history / mlp / estimator settings to the teacher's")
      dst.load_state_dict(dict(zip(dst_sd.keys(), (v.detach().clone() for v in src_sd.values()))))

  # -- from an earlier student
  def load_depth_encoder(self, data: dict, source: str) -> None:
    """Copies the recurrent depth encoder (convolutions, combination MLP, GRU, head) of an earlier student's
    checkpoint dict into this one: a warm start for distilling from a new teacher, whose own parts the
    history encoder and backbone already hold. CheckpointError naming `source` when the shapes differ."""
    prefix = "depth_encoder."
    src = {k[len(prefix):]: v for k, v in data["student_state_dict"].items() if k.startswith(prefix)}
    own = self.depth_encoder.state_dict()
    bad = sorted(set(src) ^ set(own)) + [f"{k}: {tuple(src[k].shape)} vs {tuple(v.shape)}" for k, v in own.items()
                                          if k in src and src[k].shape != v.shape]
    if bad:
      raise CheckpointError(f"{source}: its depth encoder does not fit this student's ({bad[:6]}): distil with "
                            "the same distill.student depth settings")
    self.depth_encoder.load_state_dict(float32_state(src))


def student_config_for_teacher(cfg: StudentConfig, teacher) -> StudentConfig:
  """`cfg` with the architecture of the teacher's parts it copies (history encoder, backbone, estimator) and
  the depth latent of the teacher's scan latent's size (the backbone reads one in the other's place)."""
  enc = teacher.history_encoder
  scan_latent = [int(m.out_features) for m in teacher.scan_encoder.modules() if isinstance(m, nn.Linear)][-1]
  kind = "conv" if type(enc).__name__ == "StateHistoryEncoder" else "mlp"
  mlp_dims = tuple(int(m.out_features) for m in teacher.mlp.modules() if isinstance(m, nn.Linear))[:-1]
  est = (tuple(int(m.out_features) for m in teacher.estimator.modules() if isinstance(m, nn.Linear))[:-1]
         if teacher.estimator is not None else cfg.estimator_dims)
  hist_hidden = (tuple(int(m.out_features) for m in enc.modules() if isinstance(m, nn.Linear))[:-1]
                 if kind == "mlp" else cfg.history_hidden_dims)
  return dataclasses.replace(cfg, latent_dim=scan_latent, history_encoder=kind, history_len=int(teacher.history_len),
                             history_latent_dim=int(teacher.latent_dim), history_hidden_dims=hist_hidden,
                             velocity_dim=int(teacher.velocity_dim), estimator_dims=est, mlp_dims=mlp_dims)


def masked_mean(x: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
  """Mean of (N,) `x` over the rows in `mask` (all rows without one); 0 where the mask holds none."""
  if mask is None:
    return x.mean()
  m = mask.to(x.dtype)
  return (x * m).sum() / m.sum().clamp(min=1.0)


def distillation_loss(actions: torch.Tensor, teacher_actions: torch.Tensor, yaw: torch.Tensor,
                      yaw_target: torch.Tensor, yaw_weight: float = 1.0, label_clip: float | None = None,
                      yaw_mask: torch.Tensor | None = None,
                      action_mask: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
  """Extreme Parkour's DAgger loss (algorithms/ppo.py ``update_depth_actor``): the batch mean of the
  L2 norm of the action error, plus yaw_weight times that of the yaw error. Returns (total, action, yaw).

  `label_clip`: the teacher's actions are clipped to [-label_clip, label_clip] first, as the env
  executes them. `yaw_mask` (N,): the yaw term averages over these rows only (EP scores the yaw
  at the frames where the encoder stepped); with none of them, the yaw term is 0. `action_mask` (N,):
  the action term averages over these rows only (the rows the student drives: rl/runners/lead_in.py);
  with none of them, it is 0."""
  if label_clip is not None:
    teacher_actions = teacher_actions.clamp(-label_clip, label_clip)
  action_loss = masked_mean(torch.linalg.vector_norm(actions - teacher_actions, dim=1), action_mask)
  yaw_loss = masked_mean(torch.linalg.vector_norm(yaw - yaw_target, dim=1), yaw_mask)
  return action_loss + yaw_weight * yaw_loss, action_loss, yaw_loss


# ------------------------------------------------------------------------------------------ checkpoints
def load_student_checkpoint(path: str | os.PathLike, map_location=None) -> dict:
  """Reads a student checkpoint (format ``parkoursafe.depth_student``); raises CheckpointError."""
  return read_checkpoint(path, STUDENT_CHECKPOINT_FORMAT, STUDENT_CHECKPOINT_VERSION, ("student_cfg", "student_state_dict"),
                         map_location, format_hint="", version_hint=(
                           " (version 1 was the per-step GRU student, which never walked: distil a new one with "
                           "`parkoursafe-train student --teacher ...`)"))


DEPLOY_KEYS = ("format", "format_version", "iter", "tot_steps", "student_cfg", "student_state_dict", "distill_cfg", "teacher",
               "action_clip", "stored_dtype")
STORED_DTYPES = ("float32", "float16")


def save_deployable_student(src: str | os.PathLike, dst: str | os.PathLike, dtype: str = "float32") -> Path:
  """Writes the part of a student checkpoint a policy needs (weights and config, no optimizer, env or
  RNG state: a third of the size) atomically to `dst`; it loads like the full checkpoint. dtype "float16"
  stores the weights at half precision (half the file again; `student_from_checkpoint` loads them back into
  float32 parameters, so the policy still computes in float32 and only the weights are rounded) and
  records it as "stored_dtype"."""
  from parkoursafe.rl.checkpoint import atomic_save

  if dtype not in STORED_DTYPES:
    raise ValueError(f"dtype must be one of {STORED_DTYPES}, got {dtype!r}")
  data = load_student_checkpoint(src, map_location="cpu")
  out = {k: data[k] for k in DEPLOY_KEYS if k in data}
  if dtype != "float32":
    half = getattr(torch, dtype)
    out["student_state_dict"] = {k: v.to(half) if v.is_floating_point() else v
                                 for k, v in data["student_state_dict"].items()}
    out["stored_dtype"] = dtype
  return atomic_save(out, dst)


def student_from_checkpoint(data: dict, device=None) -> StudentActor:
  """The StudentActor of a checkpoint's dict, in float32 whatever dtype its weights are stored in."""
  actor = StudentActor(from_dict(StudentConfig, data["student_cfg"], "<student checkpoint>"))
  actor.load_state_dict(float32_state(data["student_state_dict"]))
  return actor.to(device).eval()


EXPORT_INPUTS = ["depth", "depth_fresh", "proprio", "history", "goal_direction", "latent_yaw", "hidden"]
EXPORT_OUTPUTS = ["actions", "yaw", "hidden_out", "latent_yaw_out"]


def export_inputs(cfg: StudentConfig, n: int = 2) -> tuple[torch.Tensor, ...]:
  """Example inputs of one exported step (``EXPORT_INPUTS``; depth_fresh as 0/1 floats)."""
  return (torch.zeros(n, cfg.depth_height, cfg.depth_width), torch.ones(n), torch.zeros(n, cfg.proprio_dim),
          torch.zeros(n, cfg.history_len * cfg.proprio_dim), torch.zeros(n, 1), torch.zeros(n, cfg.latent_dim + 2),
          torch.zeros(n, cfg.gru_hidden))


def export_student(actor: StudentActor, folder: str | os.PathLike, action_clip: float | None = None,
                   onnx: bool | None = None) -> dict[str, Path]:
  """TorchScript export student.pt of one step, ``EXPORT_INPUTS`` -> ``EXPORT_OUTPUTS`` (the
  StudentActor's forward; latent_yaw_out[:, :latent_dim] is the selector's depth latent), plus
  student_cfg.json. A CPU copy, scripted (no shapes baked in).

  With `onnx` (None: when onnx and onnxruntime are installed) also student.onnx with the same inputs and
  outputs, checked against torch on random inputs; `action_clip` (the clip the student trained under)
  goes into student_cfg.json's sibling student_runtime.json, which ParkourPolicy.load reads for an ONNX
  student."""
  import copy
  import json

  from parkoursafe.rl.export.onnx_export import export_onnx, onnx_available

  folder = Path(folder)
  folder.mkdir(parents=True, exist_ok=True)
  cfg = actor.cfg
  cpu = copy.deepcopy(actor).cpu().eval()
  paths = {"student": folder / "student.pt", "config": folder / "student_cfg.json"}
  with torch.no_grad():
    torch.jit.script(cpu).save(str(paths["student"]))
  paths["config"].write_text(json.dumps(to_dict(cfg), indent=2))
  if action_clip is not None:
    paths["runtime"] = folder / STUDENT_RUNTIME_NAME
    paths["runtime"].write_text(json.dumps({"action_clip": float(action_clip)}, indent=2))
  if onnx if onnx is not None else onnx_available():
    paths["student_onnx"] = export_onnx(cpu, export_inputs(cfg), folder / "student.onnx", EXPORT_INPUTS,
                                        EXPORT_OUTPUTS)
  return paths


STUDENT_RUNTIME_NAME = "student_runtime.json"


class OnnxStudent:
  """student.onnx (with student_cfg.json beside it) in the place of a StudentActor: called with
  ``EXPORT_INPUTS``, gives ``EXPORT_OUTPUTS``; ``cfg`` and ``initial_state`` as the actor's."""

  def __init__(self, path: str | os.PathLike):
    import json

    from parkoursafe.rl.export.onnx_export import OnnxModule

    path = Path(path)
    cfg_file = path.parent / "student_cfg.json"
    if not cfg_file.is_file():
      raise FileNotFoundError(f"{path}: an ONNX student needs its student_cfg.json beside it ({cfg_file})")
    self.cfg = from_dict(StudentConfig, json.loads(cfg_file.read_text()), str(cfg_file))
    self.module, self.path = OnnxModule(path), path
    if self.module.input_names != EXPORT_INPUTS:
      raise CheckpointError(f"{path} takes {self.module.input_names}, this runtime feeds {EXPORT_INPUTS}: "
                            "export the student again")

  def __call__(self, *inputs: torch.Tensor):
    return self.module(*inputs)

  def eval(self) -> OnnxStudent:
    return self

  def initial_state(self, n: int, device=None) -> tuple[torch.Tensor, torch.Tensor]:
    return (torch.zeros(n, self.cfg.gru_hidden, device=device),
            torch.zeros(n, self.cfg.latent_dim + 2, device=device))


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

  ``act(obs)`` -> (N, 12) actions from obs["depth"], ["depth_fresh"], ["proprio"] and ["history"]
  (student), advancing the per-world recurrent state where the frame is new; ``reset(dones)`` zeroes
  the state of the masked worlds only; ``depth_latent`` is the (N, latent_dim) depth latent the last
  ``act`` used (the recurrent encoder's held output).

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
    self._latent_yaw: torch.Tensor | None = None
    self._acted = False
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
    if not self._acted:
      raise RuntimeError("depth_latent is available after the first act()")
    return self._latent_yaw[:, :self.latent_dim]

  @torch.no_grad()
  def act(self, obs: TensorDict) -> torch.Tensor:
    if not self.is_student:
      actions = self._teacher(torch.cat([obs[g] for g in self._teacher_groups], dim=1))
    else:
      missing = [k for k in STUDENT_INPUTS if k not in obs.keys()]
      if missing:
        raise KeyError(f"the depth student reads {list(STUDENT_INPUTS)}; this observation lacks {missing} "
                       "(ParkourEnv with obs.use_depth gives them)")
      proprio = obs["proprio"]
      if self._hidden is None or self._hidden.shape[0] != proprio.shape[0]:
        self._hidden, self._latent_yaw = self.actor.initial_state(proprio.shape[0], proprio.device)
      fresh = obs["depth_fresh"]
      if isinstance(self.actor, StudentActor) and proprio.device.type == "cpu":  # the encoder on new frames only
        self._latent_yaw, self._hidden = self.actor.encode_fresh(obs["depth"], fresh, proprio, self._latent_yaw,
                                                                 self._hidden)
        actions, self.last_yaw = self.actor.act(proprio, obs["history"], obs["goal_direction"], self._latent_yaw)
      else:  # one batched step, no host sync (and the exported file's interface)
        actions, self.last_yaw, self._hidden, self._latent_yaw = self.actor(
          obs["depth"], fresh.to(proprio.dtype), proprio, obs["history"], obs["goal_direction"], self._latent_yaw,
          self._hidden)
      self._acted = True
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
    missing = [k for k in STUDENT_INPUTS if k not in obs.keys()]
    if missing:
      raise ValueError(f"parkour student {path} reads {list(STUDENT_INPUTS)}; this env's observation lacks {missing}")
    proprio, depth, history, goal = obs["proprio"][:1], obs["depth"][:1], obs["history"][:1], obs["goal_direction"][:1]
    hidden, latent_yaw = self.actor.initial_state(1, proprio.device)
    fresh = torch.ones(1, device=proprio.device)
    _check_forward(lambda: self.actor(depth, fresh, proprio, history, goal, latent_yaw, hidden)[0], f"parkour student {path}",
                   f"proprio {tuple(proprio.shape[1:])}, history {tuple(history.shape[1:])}, depth "
                   f"{tuple(depth.shape[1:])}", num_actions)

  def reset(self, dones: torch.Tensor | None = None) -> None:
    """Zeroes the recurrent state and the held depth latent of the worlds where `dones` is True (all
    worlds for None): a reset world acts as on its very first step."""
    if self._hidden is None:
      return
    if dones is None:
      self._hidden, self._latent_yaw = torch.zeros_like(self._hidden), torch.zeros_like(self._latent_yaw)
    else:
      keep = (~dones.to(torch.bool))[:, None].to(self._hidden.dtype)
      self._hidden, self._latent_yaw = self._hidden * keep, self._latent_yaw * keep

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
