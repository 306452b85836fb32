"""Checkpoint I/O: atomic writes, validated reads, RNG state capture.

* :func:`atomic_save` writes ``path.tmp``, fsyncs it and ``os.replace``-s it onto ``path``, so a
  crash mid-write never leaves a truncated checkpoint under the real name.
* :func:`load_checkpoint` reads with ``torch.load(weights_only=True)`` (checkpoints hold only
  tensors and plain Python data, so nothing executes on load) and raises :class:`CheckpointError`
  with the path and the reason for a missing, unreadable, foreign or old-format file.
* :func:`file_sha256` is the one file hash of the project's evaluation and provenance records.
* :func:`capture_rng_state` / :func:`restore_rng_state` cover torch (CPU and every CUDA device),
  NumPy's global generator and Python's ``random``.
"""

from __future__ import annotations

import dataclasses
import os
import random
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import torch

from parkoursafe.fileio import atomic_write

__all__ = [
  "CHECKPOINT_FORMAT",
  "CHECKPOINT_VERSION",
  "CheckpointError",
  "CheckpointNotFoundError",
  "atomic_save",
  "load_checkpoint",
  "capture_rng_state",
  "restore_rng_state",
  "plain",
  "find_latest_checkpoint",
  "file_sha256",
]

def file_sha256(path: str | os.PathLike) -> str:
  """Hex sha256 of a file (checkpoints and exports are hashed into every evaluation record), read in 1 MiB blocks."""
  import hashlib

  h = hashlib.sha256()
  with open(path, "rb") as f:
    for block in iter(lambda: f.read(1 << 20), b""):
      h.update(block)
  return h.hexdigest()


CHECKPOINT_FORMAT = "parkoursafe.ppo_lagrangian"
CHECKPOINT_VERSION = 1
REQUIRED_KEYS = (
  "format",
  "format_version",
  "iter",
  "actor_state_dict",
  "critic_state_dict",
  "cost_critic_state_dict",
  "optimizer_state_dict",
  "lagrangian_state",
  "cost_tracker_state",
  "rng_state",
  "config",
)


class CheckpointError(RuntimeError):
  """A checkpoint is missing, unreadable, not ours, or does not fit the current model."""


class CheckpointNotFoundError(CheckpointError, FileNotFoundError):
  pass


def atomic_save(obj: Any, path: str | os.PathLike) -> Path:
  """``torch.save`` to ``path.tmp``, fsync, then ``os.replace`` onto ``path`` (fileio.atomic_write)."""
  path = Path(path)
  return atomic_write(path, lambda f: torch.save(obj, f), tmp=path.with_name(path.name + ".tmp"))


def float32_state(state: dict) -> dict:
  """A state dict with its floating tensors in float32: weights stored at half precision (a shipped file
  of half the size) load back into float32 parameters; integer buffers stay as they are."""
  return {k: v.float() if v.is_floating_point() else v for k, v in state.items()}


def read_checkpoint(path: str | os.PathLike, fmt: str, version: int, required: tuple[str, ...],
                    map_location: str | torch.device | None = None, format_hint: str = "",
                    version_hint: str = "") -> dict:
  """Reads a parkoursafe checkpoint of format `fmt` / `version` holding the `required` keys, with
  ``torch.load(weights_only=True)``; raises CheckpointNotFoundError / CheckpointError naming the file.
  `format_hint` is appended to the wrong-format message, `version_hint` to the wrong-version one."""
  path = Path(path)
  if not path.is_file():
    hint = ""
    if path.with_name(path.name + ".tmp").is_file():
      hint = f" (only an unfinished '{path.name}.tmp' exists: the writer was interrupted)"
    raise CheckpointNotFoundError(f"checkpoint not found: {path}{hint}")
  try:
    data = torch.load(path, map_location=map_location, weights_only=True)
  except Exception as e:  # truncated zip, garbage bytes, pickled code objects, ...
    raise CheckpointError(
      f"could not read checkpoint {path} ({path.stat().st_size} bytes): it is corrupt, truncated or not a "
      f"torch checkpoint written by parkoursafe [{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}]"
    ) from e
  if not isinstance(data, dict):
    raise CheckpointError(f"checkpoint {path} holds a {type(data).__name__}, expected a dict")
  if data.get("format") != fmt:
    raise CheckpointError(f"checkpoint {path} is not a {fmt} checkpoint (format={data.get('format')!r}){format_hint}")
  if data.get("format_version") != version:
    raise CheckpointError(
      f"checkpoint {path} has format version {data.get('format_version')!r}, this code reads version {version}"
      f"{version_hint}")
  missing = [k for k in required if k not in data]
  if missing:
    raise CheckpointError(f"checkpoint {path} is incomplete: missing keys {missing}")
  return data


def load_checkpoint(path: str | os.PathLike, map_location: str | torch.device | None = None) -> dict:
  """Reads and structurally validates a PPO-Lagrangian checkpoint; raises CheckpointError."""
  return read_checkpoint(path, CHECKPOINT_FORMAT, CHECKPOINT_VERSION, REQUIRED_KEYS, map_location,
                         "; plain rsl-rl checkpoints cannot be resumed by the PPO-Lagrangian runner")


def capture_rng_state() -> dict:
  """Every global RNG the training loop draws from, as tensors and plain data."""
  np_state = np.random.get_state()
  state = {
    "torch": torch.get_rng_state(),
    "numpy": {
      "name": str(np_state[0]),
      "keys": torch.from_numpy(np.asarray(np_state[1], dtype=np.int64)),
      "pos": int(np_state[2]),
      "has_gauss": int(np_state[3]),
      "cached_gaussian": float(np_state[4]),
    },
    "python": random.getstate(),
    "cuda": [],
  }
  if torch.cuda.is_available() and torch.cuda.is_initialized():
    state["cuda"] = [s.cpu() for s in torch.cuda.get_rng_state_all()]
  return state


def restore_rng_state(state: dict) -> None:
  torch.set_rng_state(state["torch"].cpu())
  n = state["numpy"]
  np.random.set_state(
    (n["name"], n["keys"].cpu().numpy().astype(np.uint32), n["pos"], n["has_gauss"], n["cached_gaussian"])
  )
  py = state["python"]
  random.setstate((py[0], tuple(py[1]), py[2]))
  cuda = state.get("cuda") or []
  if cuda and torch.cuda.is_available():
    n = torch.cuda.device_count()
    if len(cuda) != n:
      warnings.warn(f"checkpoint holds the RNG states of {len(cuda)} CUDA devices, this machine has {n}")
    for i, s in enumerate(cuda[:n]):
      torch.cuda.set_rng_state(s.cpu(), i)


def plain(obj: Any) -> Any:
  """A copy of a config made of plain data (dict/list/str/int/float/bool/None); others become repr()."""
  if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
    return {f.name: plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
  if isinstance(obj, dict):
    return {str(k): plain(v) for k, v in obj.items()}
  if isinstance(obj, (list, tuple)):
    return [plain(v) for v in obj]
  if obj is None or isinstance(obj, (bool, int, float, str)):
    return obj
  if isinstance(obj, type):
    return f"{obj.__module__}:{obj.__qualname__}"
  return repr(obj)


def find_latest_checkpoint(log_dir: str | os.PathLike) -> Path | None:
  """The ``model_<N>.pt`` with the largest N in ``log_dir`` (None if there is none)."""
  best, best_n = None, -1
  for p in Path(log_dir).glob("model_*.pt"):
    stem = p.stem[len("model_") :]
    if stem.isdigit() and int(stem) > best_n:
      best, best_n = p, int(stem)
  return best
