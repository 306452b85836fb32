"""The parkour teacher from its deployable export: the shipped ``policy.pt`` (TorchScript, the history-latent
actor of ``ROAActor.as_jit``) beside the run's ``config.yaml``.

A full training checkpoint (``model_K.pt``, 42 MB with the critic and both optimizers) is too big to ship,
so the repository keeps only the export. That is enough for two things:

- distilling the depth student (``--phase student --teacher assets/policies/parkour_teacher_clip48_cpu``): the
  labels need the actor alone, rebuilt as a frozen :class:`ROAActor` (``rl.runners.distill.load_teacher``);
- warm-starting a new teacher run (``--phase teacher --init-from ...``): the actor's weights are copied in,
  the critic starts fresh, and :func:`critic_only` lets the first PPO updates fit the critic alone, so the
  advantages of a random critic cannot undo the actor.

The export has no action std (its output is the mean): a warm-started run takes the config's ``init_std``.
"""

from __future__ import annotations

import contextlib
import os
import zipfile
from pathlib import Path

import torch

from parkoursafe.rl.checkpoint import CheckpointError

EXPORT_NAME = "policy.pt"


def is_torchscript_file(path: str | os.PathLike) -> bool:
  """TorchScript archives hold ``constants.pkl`` and ``code/``; a ``torch.save`` zip holds neither."""
  try:
    with zipfile.ZipFile(path) as z:
      return any(n.endswith("/constants.pkl") for n in z.namelist())
  except (zipfile.BadZipFile, OSError):
    return False


def export_in_folder(folder: Path) -> Path | None:
  """The teacher export a folder holds: ``policy.pt`` (a shipped policy) or ``exported/policy.pt`` (a run)."""
  return next((c for c in (folder / EXPORT_NAME, folder / "exported" / EXPORT_NAME) if c.is_file()), None)


def find_teacher_export(path: str | os.PathLike) -> tuple[Path, Path]:
  """(export, config) for a teacher export file or a folder holding one (:func:`export_in_folder`); the
  config is the ``config.yaml`` beside the export or one folder up (a run folder's layout). Raises
  FileNotFoundError naming what is missing."""
  p = Path(path)
  if p.is_dir():
    found = export_in_folder(p)
    if found is None:
      raise FileNotFoundError(f"{p}: no teacher export ({EXPORT_NAME} or exported/{EXPORT_NAME}) in this folder")
    p = found
  elif not p.is_file():
    raise FileNotFoundError(f"no teacher export at {p}")
  config = _run_config_near(p.parent)
  if config is None:
    raise FileNotFoundError(f"teacher export {p}: its training config.yaml is neither beside it nor one folder up "
                            "(it gives the actor's architecture)")
  return p, config


def _run_config_near(folder: Path) -> Path | None:
  """The run's config.yaml in `folder` or one folder up (a run folder's layout), else None."""
  return next((c for c in (folder / "config.yaml", folder.parent / "config.yaml") if c.is_file()), None)


def _export_offsets(module) -> dict[str, tuple[int, int]]:
  return {role: (int(getattr(module, f"{role}_lo")), int(getattr(module, f"{role}_hi")))
          for role in ("prop", "scan", "priv", "hist")}


def _actor_offsets(actor) -> dict[str, tuple[int, int]]:
  offsets, r = actor.flat_input_offsets(), actor.roles
  return {"prop": offsets[r["proprio"]], "scan": offsets[r["scan"]], "priv": offsets[r["priv"]],
          "hist": offsets[r["history"]]}


def load_actor_from_export(actor, export_path: str | os.PathLike) -> None:
  """Copies the export's weights into `actor` (a ROAActor). Everything but the action distribution must
  be in the export with the same shape, and the export must read its input in the actor's layout;
  else CheckpointError, with the actor unchanged."""
  try:
    module = torch.jit.load(str(export_path), map_location="cpu")
  except Exception as e:
    raise CheckpointError(f"{export_path} is not a TorchScript teacher export [{type(e).__name__}]") from e
  state = {k: v for k, v in module.state_dict().items() if k != "extra_idx"}
  own = actor.state_dict()
  state = _widen_for_estimator(actor, state, own)
  missing = [k for k in own if k not in state and not k.startswith("distribution.") and not k.startswith("estimator.")]
  unexpected = [k for k in state if k not in own]
  shapes = [f"{k}: {tuple(state[k].shape)} vs {tuple(own[k].shape)}" for k in state
            if k in own and state[k].shape != own[k].shape]
  problems = []
  if missing or unexpected or shapes:
    problems.append(f"missing {missing[:6]}, unexpected {unexpected[:6]}, shape mismatches {shapes[:6]}")
  try:
    if _export_offsets(module) != _actor_offsets(actor):
      problems.append(f"input layout {_export_offsets(module)} vs this env's {_actor_offsets(actor)}")
  except AttributeError as e:
    problems.append(f"not a ROAActor export ({e})")
  if problems:
    raise CheckpointError(f"teacher export {export_path} does not fit this actor: " + "; ".join(problems))
  with torch.no_grad():
    for k, v in state.items():
      own[k].copy_(v.to(own[k].device))


def _widen_for_estimator(actor, state: dict, own: dict) -> dict:
  """An export without a velocity estimator into an actor with one (issue 28's recipe from a teacher before it):
  the backbone's first layer gets zero weights on the velocity columns (its input's last ones), so the
  warm-started actor acts exactly as the export; the estimator keeps its fresh weights."""
  if getattr(actor, "estimator", None) is None or any(k.startswith("estimator.") for k in state):
    return state
  out = dict(state)
  for k, w in state.items():
    mine = own.get(k)
    if (k.startswith("mlp.") and mine is not None and w.dim() == 2 and mine.shape[0] == w.shape[0]
        and mine.shape[1] == w.shape[1] + actor.velocity_dim):
      wide = torch.zeros_like(mine, device="cpu")
      wide[:, :w.shape[1]] = w
      out[k] = wide
  return out


def config_clip_actions(config: str | os.PathLike):
  """``env.parkour.clip_actions`` as a config file (its bases merged in) sets it, or None where it does not."""
  from parkoursafe.config import read_merged_yaml

  data = read_merged_yaml(config)[0]
  return ((data.get("env") or {}).get("parkour") or {}).get("clip_actions")


def teacher_action_clip(config: Path) -> float:
  """The action clip a teacher trained under: ``env.parkour.clip_actions`` of its run's config.yaml, or
  the env's default where the file leaves it out. Its runtime and its student must clip the same way."""
  from parkoursafe.config import ConfigError
  from parkoursafe.envs.parkour import ParkourTaskConfig

  value = config_clip_actions(config)
  if value is None:
    value = ParkourTaskConfig().clip_actions
  if isinstance(value, bool) or not isinstance(value, (int, float)) or value <= 0:
    raise ConfigError(str(config), "env.parkour.clip_actions", f"expected a number > 0, got {value!r}")
  return float(value)


def teacher_run_config(path: str | os.PathLike) -> Path:
  """The training config.yaml of a teacher given as an export, a run folder or a checkpoint file (the
  run folder's config.yaml beside it or one folder up). FileNotFoundError when there is none."""
  p = Path(path)
  if (p.is_dir() and export_in_folder(p) is not None) or (p.is_file() and is_torchscript_file(p)):
    return find_teacher_export(p)[1]
  config = _run_config_near(p if p.is_dir() else p.parent)
  if config is None:
    raise FileNotFoundError(f"teacher {p}: no config.yaml beside it or one folder up (it gives the action clip)")
  return config


def export_train_cfg(config: Path) -> dict:
  """The ``train`` block of an export's config.yaml, which gives the actor's architecture."""
  from parkoursafe.config import read_merged_yaml

  train_cfg = read_merged_yaml(config)[0].get("train") or {}
  if "actor" not in train_cfg or "obs_groups" not in train_cfg:
    raise CheckpointError(f"{config}: train.actor and train.obs_groups are needed to rebuild the teacher")
  return train_cfg


def critic_only(alg):
  """PPO's updates inside change the critic alone (:func:`frozen_actor`): the teacher's actor is frozen
  but for its history encoder and velocity estimator, which their own supervised steps train."""
  actor = alg.roa_actor
  own = {id(p) for p in actor.history_encoder.parameters()}
  if getattr(actor, "estimator", None) is not None:
    own |= {id(p) for p in actor.estimator.parameters()}
  return frozen_actor(alg, [p for p in actor.parameters() if id(p) not in own])


@contextlib.contextmanager
def frozen_actor(alg, params):
  """PPO's updates inside leave `params` (an actor's) unchanged, and the adaptive learning-rate schedule
  is held, since a frozen actor's KL of zero would push the rate to its maximum. Everything is restored
  after. For the first updates of a run warm-started from an export, whose critic starts fresh."""
  frozen = [p for p in params if p.requires_grad]
  schedule, lr = alg.schedule, alg.learning_rate
  for p in frozen:
    p.requires_grad_(False)
  alg.schedule = "fixed"
  try:
    yield
  finally:
    for p in frozen:
      p.requires_grad_(True)
    alg.schedule, alg.learning_rate = schedule, lr
    for group in alg.optimizer.param_groups:
      group["lr"] = lr
