"""Reinforcement learning: PPO-Lagrangian on rsl-rl 5.5.1, its runner, checkpoints.

Env contract (in addition to rsl-rl's ``VecEnv``): ``step()`` returns ``extras["cost"]``, the
per-step cost as a (num_envs,) float tensor (>= 0; the sum of all cost terms, e.g. Eq. 16), and
``extras["time_outs"]`` for time-limit truncations. Episode costs are summed by the algorithm from
the per-step costs and the dones. Optionally ``state_dict()``/``load_state_dict()`` on the env
make resumed runs bit-exact. This package never imports a concrete env.
"""

from parkoursafe.rl.checkpoint import CheckpointError, CheckpointNotFoundError, find_latest_checkpoint
from parkoursafe.rl.lagrangian import (
  LagrangeMultiplier,
  Lagrangian,
  LagrangianConfig,
  PIDConfig,
  PIDLagrangian,
  make_lagrangian,
)
from parkoursafe.rl.ppo_lagrangian import (
  CostRolloutStorage,
  EpisodeCostTracker,
  PPOLagrangian,
  PPOLagrangianConfig,
  RewardCostCritic,
  combine_advantages,
  compute_gae,
)
from parkoursafe.rl.runner import LearnSummary, NonFiniteError, PPOLagrangianRunner, seed_everything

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
