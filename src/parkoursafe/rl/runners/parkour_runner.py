"""Runner of the parkour teacher: rsl-rl's OnPolicyRunner driving :class:`~parkoursafe.rl.algorithms.roa.ROAPPO`.

It reuses :class:`~parkoursafe.rl.runners.runner.PPOLagrangianRunner`'s loop and machinery unchanged
(``learn(n, max_minutes)``, completed-iteration counting, atomic checkpoints with RNG and env
state, NaN guards, TorchScript/ONNX export, TensorBoard) and swaps the safe-RL parts for ROA's:
no cost critic or Lagrange multiplier; checkpoints (format ``parkoursafe.roa_ppo``) hold the
actor (with its history encoder), the critic, PPO's optimizer, the history encoder's optimizer
and the lambda schedule's state; the progress line and the ``ROA/*`` scalars show lambda, the
latent gap ||z_priv - z_hist|| and the adaptation loss. The exported policy uses the history
latent (the deployable teacher). A resumed run reproduces an uninterrupted one bit-for-bit on CPU.
"""

from __future__ import annotations

import datetime
import math
import os
import warnings

from parkoursafe.config import to_dict
from parkoursafe.rl.checkpoint import CheckpointError, read_checkpoint
from parkoursafe.rl.algorithms.roa import ROAPPO
from parkoursafe.rl.runners.runner import NonFiniteError, PPOLagrangianRunner, SafeLogger, _fmt, nonfinite_parameters

__all__ = ["ROARunner", "ROA_CHECKPOINT_FORMAT", "load_roa_checkpoint"]

ROA_CHECKPOINT_FORMAT = "parkoursafe.roa_ppo"
ROA_CHECKPOINT_VERSION = 1
DEFAULT_ROA_ALGORITHM = "parkoursafe.rl.algorithms.roa:ROAPPO"
REQUIRED_KEYS = ("format", "format_version", "iter", "actor_state_dict", "critic_state_dict", "optimizer_state_dict",
                 "history_optimizer_state_dict", "roa_state", "rng_state", "config")
LOAD_PARTS = ("actor", "critic", "optimizer", "iteration", "rnd", "roa", "rng", "env")


def load_roa_checkpoint(path: str | os.PathLike, map_location=None) -> dict:
  """Reads and structurally validates a ROA-PPO checkpoint; raises CheckpointError."""
  return read_checkpoint(path, ROA_CHECKPOINT_FORMAT, ROA_CHECKPOINT_VERSION, REQUIRED_KEYS, map_location)


class ROALogger(SafeLogger):
  """SafeLogger with ROA's scalars (``ROA/*``) and progress line."""

  scalar_prefix = "ROA"

  def _progress_line(self, it, total_it, fps, mean_reward, mean_length, loss_dict, safety, eta_s) -> str:
    return (f"[{it}/{total_it}] {fps:,.0f} steps/s | reward {_fmt(mean_reward, '.3f')} | "
            f"ep len {_fmt(mean_length, '.0f')} | ROA lambda {safety.get('lambda', float('nan')):.3f} "
            f"gap {_fmt(safety.get('latent_gap'), '.4f')} adapt {_fmt(safety.get('adaptation_loss'), '.4f')} | "
            f"ETA {datetime.timedelta(seconds=int(eta_s))}")


class ROARunner(PPOLagrangianRunner):
  """PPOLagrangianRunner's loop, checkpoints and export for :class:`ROAPPO` (see the module doc)."""

  alg: ROAPPO

  default_algorithm = DEFAULT_ROA_ALGORITHM
  algorithm_type = ROAPPO
  logger_type = ROALogger

  def _episode_window(self) -> int:
    return 1  # no cost: the window only smooths the (absent) episode cost

  def _check_finite(self, iteration: int, loss_dict: dict) -> None:
    bad = sorted(k for k, v in loss_dict.items() if v is not None and not math.isfinite(v))
    if bad:
      raise NonFiniteError(iteration, f"non-finite loss(es) {bad}: { {k: loss_dict[k] for k in bad} }")
    for name, module in (("actor", self.alg._raw_actor), ("critic", self.alg._raw_critic)):
      bad = nonfinite_parameters(module)
      if bad:
        raise NonFiniteError(iteration, f"non-finite parameters in the {name} after the update: {bad}")

  def _algorithm_config_record(self) -> dict:
    return {"roa_cfg": to_dict(self.alg.roa_cfg)}

  def checkpoint_dict(self, infos: dict | None = None) -> dict:
    data = super().checkpoint_dict(infos)
    data.update(format=ROA_CHECKPOINT_FORMAT, format_version=ROA_CHECKPOINT_VERSION)
    return data

  def load(self, path: str, load_cfg: dict | None = None, strict: bool = True, map_location: str | None = None):
    """Loads a checkpoint written by :meth:`save`; returns its ``infos``.

    ``load_cfg`` selects parts (None: everything): actor, critic, optimizer, iteration, rnd, roa
    (history optimizer + schedule), rng, env. A checkpoint of another number of envs loads
    without the env state (warning). Raises CheckpointError and leaves the runner unchanged if
    the file is missing, unreadable, not a ROA checkpoint or does not fit the models.
    """
    data = load_roa_checkpoint(path, map_location=map_location or self.device)
    parts = {k: bool(load_cfg is None or (load_cfg or {}).get(k, False)) for k in LOAD_PARTS}
    saved_envs = data["config"].get("num_envs")
    if saved_envs != self.env.num_envs and parts["env"]:
      warnings.warn(f"checkpoint {path} was taken with {saved_envs} envs, this run has {self.env.num_envs}: "
                    "the env state is not restored")
      parts["env"] = False
    if self.is_distributed and parts["env"]:
      parts["env"] = False  # rank 0's env state only (see PPOLagrangianRunner.load)
    has_env_state = data.get("env_state") is not None
    if parts["env"] and has_env_state and not callable(getattr(self.env, "load_state_dict", None)):
      raise CheckpointError(f"checkpoint {path} holds an env state but {type(self.env).__name__} has no load_state_dict")
    return self._apply_checkpoint(data, parts, strict, path)
