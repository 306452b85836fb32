"""Reinforcement learning: PPO-Lagrangian on rsl-rl 5.5.1, its runner, checkpoints.

Env contract (in addition to rsl-rl's ``VecEnv``): ``step()`` returns ``extras["cost"]``, the
per-step cost as a (num_envs,) float tensor (>= 0; the sum of all cost terms, e.g. Eq. 16), and
``extras["time_outs"]`` for time-limit truncations. Episode costs are summed by the algorithm from
the per-step costs and the dones. Optionally ``state_dict()``/``load_state_dict()`` on the env
make resumed runs bit-exact. This package never imports a concrete env.

Layout: ``algorithms/`` (PPO-Lagrangian, the Lagrange multipliers, ROA), ``runners/`` (the training loops,
DAgger distillation, ``torchrun`` helpers, the clean stop), ``models/`` (the avoid policy runtime, the depth
student, Depth2Ray), ``export/`` (teacher, avoid and ONNX exports), and beside them ``checkpoint`` and
``train_config``. The modules of the earlier flat layout (``parkoursafe.rl.roa``, ...) still import, as
aliases of their new homes: configs and checkpoints name classes by module path (``class_name:
parkoursafe.rl.roa:ROAActor``).
"""

import importlib
import importlib.abc
import importlib.util
import sys

from parkoursafe.rl.checkpoint import CheckpointError, CheckpointNotFoundError, find_latest_checkpoint
from parkoursafe.rl.algorithms.lagrangian import (
  LagrangeMultiplier,
  Lagrangian,
  LagrangianConfig,
  PIDConfig,
  PIDLagrangian,
  make_lagrangian,
)
from parkoursafe.rl.algorithms.ppo_lagrangian import (
  CostRolloutStorage,
  EpisodeCostTracker,
  PPOLagrangian,
  PPOLagrangianConfig,
  RewardCostCritic,
  combine_advantages,
  compute_gae,
)
from parkoursafe.rl.runners.runner import LearnSummary, NonFiniteError, PPOLagrangianRunner, seed_everything

# module of the flat layout -> the sub-package it moved to
MOVED = {
  "lagrangian": "algorithms", "ppo_lagrangian": "algorithms", "roa": "algorithms",
  "distill": "runners", "distributed": "runners", "parkour_runner": "runners", "runner": "runners", "stop": "runners",
  "depth2ray": "models", "policies": "models", "student": "models",
  "avoid_export": "export", "onnx_export": "export", "teacher_export": "export",
}


class _MovedModuleFinder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
  """Imports ``parkoursafe.rl.<old>`` as the module it moved to (the same module object, not a copy)."""

  def find_spec(self, fullname, path=None, target=None):
    parent, _, name = fullname.rpartition(".")
    if parent != __name__ or name not in MOVED:
      return None
    return importlib.util.spec_from_loader(fullname, self)

  def create_module(self, spec):
    name = spec.name.rpartition(".")[2]
    return importlib.import_module(f"{__name__}.{MOVED[name]}.{name}")

  def exec_module(self, module):
    pass  # already executed under its new name


if not any(isinstance(f, _MovedModuleFinder) for f in sys.meta_path):
  sys.meta_path.append(_MovedModuleFinder())

__all__ = [
  "CheckpointError",
  "CheckpointNotFoundError",
  "CostRolloutStorage",
  "EpisodeCostTracker",
  "LagrangeMultiplier",
  "Lagrangian",
  "LagrangianConfig",
  "LearnSummary",
  "NonFiniteError",
  "PIDConfig",
  "PIDLagrangian",
  "PPOLagrangian",
  "PPOLagrangianConfig",
  "PPOLagrangianRunner",
  "RewardCostCritic",
  "combine_advantages",
  "compute_gae",
  "find_latest_checkpoint",
  "make_lagrangian",
  "seed_everything",
]
