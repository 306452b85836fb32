"""The avoid policy from its deployable export: the shipped ``policy.pt`` (TorchScript of rsl-rl's
MLPModel actor: observation normaliser, MLP, deterministic output).

The full checkpoints (``model_K.pt``, with both critics, the optimizer and the Lagrange multiplier) are not
shipped, so ``scripts/train_avoid.py --init-from`` starts a new run from the export: the actor's MLP is
copied in, the reward and cost critics start fresh, and the first ``warm_start_critic_iterations`` PPO
updates fit them alone (`teacher_export.frozen_actor`), so the advantages of random critics cannot undo
the actor. The export has no action std: the run takes the config's ``init_std``; its Lagrange multiplier
starts at the config's ``init``.
"""

from __future__ import annotations

import os
from pathlib import Path

import torch

from parkoursafe.rl.checkpoint import CheckpointError
from parkoursafe.rl.export.teacher_export import EXPORT_NAME, export_in_folder


def find_avoid_export(path: str | os.PathLike) -> Path:
  """The export file: `path` itself, or ``policy.pt`` / ``exported/policy.pt`` in the folder `path`."""
  p = Path(path)
  if p.is_dir():
    found = export_in_folder(p)
    if found is None:
      raise FileNotFoundError(f"{p}: no avoid export ({EXPORT_NAME} or exported/{EXPORT_NAME}) in this folder")
    return found
  if not p.is_file():
    raise FileNotFoundError(f"no avoid export at {p}")
  return p


def load_avoid_actor_from_export(actor, export_path: str | os.PathLike) -> None:
  """Copies the export's MLP into `actor` (an rsl-rl MLPModel with the same hidden sizes). The export's
  observation normaliser must be what the actor has (both none, or both empirical, whose statistics are
  copied too); its output layer must give the actor's action mean. Else CheckpointError, actor unchanged."""
  try:
    module = torch.jit.load(str(export_path), map_location="cpu")
  except Exception as e:
    raise CheckpointError(f"{export_path} is not a TorchScript avoid export [{type(e).__name__}]") from e
  state = module.state_dict()
  own = actor.state_dict()
  wanted = [k for k in own if k.startswith(("mlp.", "obs_normalizer."))]
  missing = [k for k in wanted if k not in state]
  unexpected = [k for k in state if k not in own]
  shapes = [f"{k}: {tuple(state[k].shape)} vs {tuple(own[k].shape)}" for k in wanted
            if k in state and state[k].shape != own[k].shape]
  if missing or unexpected or shapes:
    raise CheckpointError(f"avoid export {export_path} does not fit this actor: missing {missing[:6]}, "
                          f"unexpected {unexpected[:6]}, shape mismatches {shapes[:6]}")
  with torch.no_grad():
    for k in wanted:
      own[k].copy_(state[k].to(own[k].device))
