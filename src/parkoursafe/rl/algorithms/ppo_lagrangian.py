"""PPO-Lagrangian on top of rsl-rl 5.5.1's :class:`rsl_rl.algorithms.PPO`.

What is added to PPO (nothing of PPO is copied; its ``act``/``update`` run unchanged):

* **Cost critic.** A separate network (own hidden sizes: ``train_cfg["cost_critic"]``, by default a
  copy of ``train_cfg["critic"]``) estimates the discounted cost return V_c. The reward critic and
  the cost critic are wrapped in :class:`RewardCostCritic`, which PPO sees as its critic: it outputs
  the two values side by side, ``(..., 2) = [V_r, V_c]``, and the rollout stores values and returns
  with two columns. PPO's (clipped) value loss is then the mean over both columns; we hand PPO
  ``2 * value_loss_coef`` so the objective is exactly
  ``surrogate + value_loss_coef * (L_value_r + L_value_c) - entropy_coef * entropy``: the cost-value
  loss is added to the value loss, both heads are trained by PPO's optimizer (and KL-adaptive
  learning rate), clipped with ``clip_param`` like the reward value, gradient-norm clipped together
  (``max_grad_norm`` over both critics), all-reduced on multi-GPU, saved and broadcast with the
  critic.
* **Costs in the rollout.** The env puts the per-step cost in ``extras["cost"]`` (shape (N,) or
  (N, 1), >= 0 by convention). Time-outs (``extras["time_outs"]``) are bootstrapped exactly as
  rsl-rl does for rewards: ``c_t += gamma_c * V_c(s_t)`` on a time-out step.
* **Cost GAE** with its own ``cost_gamma``/``cost_lam`` (default: PPO's gamma/lam), same recursion
  as the reward GAE (:func:`compute_gae`).
* **Combined advantage** ``A = (A_r' - lambda * A_c') / (1 + lambda)`` (:func:`combine_advantages`),
  where ``A_r'`` is the reward advantage z-scored over the batch (as PPO does) and ``A_c'`` the cost
  advantage normalised *separately* (``cost_advantage_normalization``: "standard" z-scores it too,
  so lambda weighs the two in units of their own spread and is independent of the cost scale;
  "center" only subtracts the mean, as OmniSafe does; "none" leaves it). Normalising before the
  combination keeps the ``1 / (1 + lambda)`` scaling meaningful: PPO's batch normalisation of the
  sum would undo it, so PPO's own normalisation is off and ``normalize_advantage_per_mini_batch``
  is rejected. Caveat of "standard": in a batch without any cost the cost advantage is the cost
  critic's noise, blown up to unit variance; lambda is ~0 in that regime, so it hardly matters.
* **Lambda** (:mod:`parkoursafe.rl.algorithms.lagrangian`) is updated once per iteration, at the start of
  :meth:`PPOLagrangian.update` and before the advantages are combined, from J_c, the mean
  undiscounted cost of the episodes that finished within the last ``episode_cost_window``
  iterations (tracked by :class:`EpisodeCostTracker` from the raw per-step costs and the dones).
  The update is skipped in an iteration in which no episode finished.

Logged per iteration (``PPOLagrangian.safety_stats``): lambda, J_c, the cost limit, whether lambda
was updated, the mean cost return (the cost-value targets) and the number of episodes behind J_c;
``update()`` returns the losses "value" (reward critic), "cost_value", "surrogate", "entropy".
"""

from __future__ import annotations

import copy
import dataclasses
from collections import deque

import torch
import torch.nn as nn
from tensordict import TensorDict

from rsl_rl.algorithms import PPO
from rsl_rl.env import VecEnv
from rsl_rl.extensions import resolve_rnd_config, resolve_symmetry_config
from rsl_rl.storage import RolloutStorage
from rsl_rl.utils import resolve_class, resolve_obs_groups

from parkoursafe.config import bounded, choice, from_dict, validate
from parkoursafe.rl.algorithms.lagrangian import LagrangeMultiplier, LagrangianConfig, make_lagrangian

__all__ = [
  "PPOLagrangianConfig",
  "PPOLagrangian",
  "RewardCostCritic",
  "CostRolloutStorage",
  "EpisodeCostTracker",
  "compute_gae",
  "combine_advantages",
  "get_step_costs",
]

COST_KEY = "cost"


@dataclasses.dataclass(frozen=True)
class PPOLagrangianConfig:
  """The safe-RL part of the algorithm config (``train_cfg["algorithm"]["safety_cfg"]``)."""

  lagrangian: LagrangianConfig = dataclasses.field(default_factory=LagrangianConfig)
  cost_gamma: float | None = bounded(None, 0.0, 1.0)  # None: PPO's gamma
  cost_lam: float | None = bounded(None, 0.0, 1.0)  # None: PPO's lam
  cost_advantage_normalization: str = choice("standard", ("standard", "center", "none"))
  episode_cost_window: int = bounded(1, 1, 100000)  # iterations of finished episodes pooled into J_c


def _resolve_safety_cfg(safety_cfg) -> PPOLagrangianConfig:
  if safety_cfg is None:
    return PPOLagrangianConfig()
  if isinstance(safety_cfg, PPOLagrangianConfig):
    validate(safety_cfg, "algorithm.safety_cfg")
    return safety_cfg
  if isinstance(safety_cfg, dict):
    return from_dict(PPOLagrangianConfig, safety_cfg, "train_cfg['algorithm']['safety_cfg']")
  raise TypeError(f"safety_cfg must be a PPOLagrangianConfig, a dict or None, got {type(safety_cfg).__name__}")


# ----------------------------------------------------------------------------------------------
# Pure functions (unit-tested against hand computations)


def compute_gae(
  rewards: torch.Tensor,
  values: torch.Tensor,
  dones: torch.Tensor,
  last_values: torch.Tensor,
  gamma: float,
  lam: float,
) -> tuple[torch.Tensor, torch.Tensor]:
  """Generalised advantage estimation over a (T, N, 1) rollout, rsl-rl's recursion.

  ``rewards`` already include the time-out bootstrap. ``dones[t]`` ends the episode after step t
  (no value flows back across it). Returns ``(returns, advantages)``, both (T, N, 1), with
  ``returns = advantages + values``.
  """
  T = rewards.shape[0]
  returns = torch.zeros_like(values)
  advantage = torch.zeros_like(last_values)
  for t in reversed(range(T)):
    next_values = last_values if t == T - 1 else values[t + 1]
    not_done = 1.0 - dones[t].float()
    delta = rewards[t] + not_done * gamma * next_values - values[t]
    advantage = delta + not_done * gamma * lam * advantage
    returns[t] = advantage + values[t]
  return returns, returns - values


def _normalize(x: torch.Tensor, mode: str) -> torch.Tensor:
  if mode == "standard":
    return (x - x.mean()) / (x.std() + 1e-8)
  if mode == "center":
    return x - x.mean()
  if mode == "none":
    return x
  raise ValueError(f"unknown advantage normalization {mode!r}")


def combine_advantages(
  reward_advantages: torch.Tensor,
  cost_advantages: torch.Tensor,
  lagrange_multiplier: float,
  cost_normalization: str = "standard",
  reward_normalization: str = "standard",
) -> torch.Tensor:
  """``(norm(A_r) - lambda * norm(A_c)) / (1 + lambda)``; each normalised over the whole batch."""
  lam = float(lagrange_multiplier)
  if lam < 0:
    raise ValueError(f"the Lagrange multiplier must be >= 0, got {lam}")
  a_r = _normalize(reward_advantages, reward_normalization)
  a_c = _normalize(cost_advantages, cost_normalization)
  return (a_r - lam * a_c) / (1.0 + lam)


def get_step_costs(extras: dict, num_envs: int, device) -> torch.Tensor:
  """The per-step costs ``extras["cost"]`` as a float (N,) tensor on ``device``; raises if absent."""
  if COST_KEY not in extras:
    raise KeyError(
      f"PPO-Lagrangian needs the per-step cost in extras['{COST_KEY}'] (a (num_envs,) tensor) from "
      f"env.step(); the env returned extras with keys {sorted(extras)}"
    )
  costs = torch.as_tensor(extras[COST_KEY], device=device)
  if costs.ndim == 2 and costs.shape[1] == 1:
    costs = costs[:, 0]
  if costs.shape != (num_envs,):
    raise ValueError(f"extras['{COST_KEY}'] must have shape ({num_envs},), got {tuple(costs.shape)}")
  return costs.float()


# ----------------------------------------------------------------------------------------------
# Episode-cost bookkeeping


class EpisodeCostTracker:
  """Undiscounted per-episode sums of a per-step signal, pooled per iteration, no host syncs per step.

  ``step(values, dones)`` adds to the running per-env sums and moves finished episodes into the
  iteration's totals (all on device). ``end_iteration()`` closes the iteration (one host sync),
  ``mean()`` is the mean over the episodes that finished in the last ``window`` iterations (None if
  none did), ``last_count`` the number that finished in the iteration just closed.
  """

  def __init__(self, num_envs: int, window: int = 1, device: str | torch.device = "cpu") -> None:
    self.num_envs, self.window, self.device = num_envs, int(window), device
    self.current = torch.zeros(num_envs, dtype=torch.float64, device=device)
    self._iter_sum = torch.zeros((), dtype=torch.float64, device=device)
    self._iter_count = torch.zeros((), dtype=torch.float64, device=device)
    self.history: deque[tuple[float, float]] = deque(maxlen=self.window)
    self.last_count = 0
    self.total_episodes = 0

  def step(self, values: torch.Tensor, dones: torch.Tensor) -> None:
    self.current += values.to(torch.float64)
    done = dones.reshape(-1) > 0
    self._iter_sum += torch.where(done, self.current, 0.0).sum()
    self._iter_count += done.sum()
    self.current.masked_fill_(done, 0.0)

  def end_iteration(self, reduce_fn=None) -> None:
    totals = torch.stack([self._iter_sum, self._iter_count])
    if reduce_fn is not None:
      totals = reduce_fn(totals)
    s, c = totals.tolist()
    self.history.append((s, c))
    self.last_count = int(round(c))
    self.total_episodes += self.last_count
    self._iter_sum.zero_()
    self._iter_count.zero_()

  def mean(self) -> float | None:
    s = sum(h[0] for h in self.history)
    c = sum(h[1] for h in self.history)
    return s / c if c > 0 else None

  @property
  def window_count(self) -> int:
    return int(round(sum(h[1] for h in self.history)))

  def state_dict(self) -> dict:
    return {
      "current": self.current.detach().cpu().clone(),
      "iter_sum": float(self._iter_sum),
      "iter_count": float(self._iter_count),
      "history": [list(h) for h in self.history],
      "last_count": self.last_count,
      "total_episodes": self.total_episodes,
    }

  def load_state_dict(self, state: dict) -> None:
    current = torch.as_tensor(state["current"], dtype=torch.float64)
    if current.shape != self.current.shape:
      raise ValueError(
        f"episode-cost tracker of {current.shape[0]} envs cannot be loaded into one of {self.num_envs} envs"
      )
    self.current.copy_(current.to(self.device))
    self._iter_sum.fill_(float(state["iter_sum"]))
    self._iter_count.fill_(float(state["iter_count"]))
    self.history = deque((tuple(h) for h in state["history"]), maxlen=self.window)
    self.last_count = int(state["last_count"])
    self.total_episodes = int(state["total_episodes"])


# ----------------------------------------------------------------------------------------------
# Storage and critic


class CostRolloutStorage(RolloutStorage):
  """rsl-rl's RolloutStorage with per-step costs and two-column (reward, cost) values/returns.

  ``values``/``returns`` are (T, N, 2) = [reward, cost]; ``advantages`` (T, N, 1) is the combined
  advantage PPO's surrogate reads; ``reward_advantages``/``cost_advantages`` (T, N, 1) are the raw
  GAE advantages; ``costs`` (T, N, 1) the per-step costs incl. the time-out bootstrap.
  """

  class Transition(RolloutStorage.Transition):
    def __init__(self) -> None:
      super().__init__()
      self.costs: torch.Tensor | None = None
      """Per-step costs (incl. the time-out bootstrap)."""

  def __init__(self, training_type, num_envs, num_transitions_per_env, obs, actions_shape, device="cpu") -> None:
    if training_type != "rl":
      raise ValueError("CostRolloutStorage is for reinforcement learning ('rl') only")
    super().__init__(training_type, num_envs, num_transitions_per_env, obs, actions_shape, device)
    T, N = num_transitions_per_env, num_envs
    self.values = torch.zeros(T, N, 2, device=self.device)
    self.returns = torch.zeros(T, N, 2, device=self.device)
    self.costs = torch.zeros(T, N, 1, device=self.device)
    self.reward_advantages = torch.zeros(T, N, 1, device=self.device)
    self.cost_advantages = torch.zeros(T, N, 1, device=self.device)
    self.current_batch: RolloutStorage.Batch | None = None

  def add_transition(self, transition: RolloutStorage.Transition) -> None:
    if getattr(transition, "costs", None) is None:
      raise ValueError("CostRolloutStorage.add_transition: the transition carries no costs")
    if self.step < self.num_transitions_per_env:
      self.costs[self.step].copy_(transition.costs.view(-1, 1))
    super().add_transition(transition)  # raises on overflow, increments step

  def mini_batch_generator(self, num_mini_batches: int, num_epochs: int = 8):
    # Same batches as rsl-rl's; remembers the current one so the cost-value loss can be logged.
    try:
      for batch in super().mini_batch_generator(num_mini_batches, num_epochs):
        self.current_batch = batch
        yield batch
    finally:
      self.current_batch = None


class RewardCostCritic(nn.Module):
  """The reward critic and the cost critic side by side: ``forward -> (..., 2) = [V_r, V_c]``."""

  is_recurrent: bool = False

  def __init__(self, reward_critic: nn.Module, cost_critic: nn.Module) -> None:
    super().__init__()
    for name, m in (("critic", reward_critic), ("cost_critic", cost_critic)):
      if getattr(m, "is_recurrent", False):
        raise NotImplementedError(f"PPOLagrangian does not support a recurrent {name} yet")
    self.reward = reward_critic
    self.cost = cost_critic

  def forward(self, obs: TensorDict, masks=None, hidden_state=None, **kwargs) -> torch.Tensor:
    return torch.cat([self.reward(obs, masks=masks), self.cost(obs, masks=masks)], dim=-1)

  def reset(self, dones=None, hidden_state=None) -> None:
    pass

  def get_hidden_state(self):
    return None

  def detach_hidden_state(self, dones=None) -> None:
    pass

  def update_normalization(self, obs: TensorDict) -> None:
    self.reward.update_normalization(obs)
    self.cost.update_normalization(obs)


# ----------------------------------------------------------------------------------------------
# The algorithm


class PPOLagrangian(PPO):
  """PPO with a cost critic, cost GAE, the combined advantage and a Lagrange multiplier.

  Args:
    actor, critic, cost_critic: rsl-rl models (``MLPModel``/``CNNModel``); critics output 1 value.
    storage: a :class:`CostRolloutStorage`.
    safety_cfg: :class:`PPOLagrangianConfig` or a dict of its keys (validated).
    value_loss_coef: weight of each of the reward- and the cost-value loss.
    **ppo_kwargs: everything :class:`rsl_rl.algorithms.PPO` takes (``normalize_advantage_per_mini_batch``
      must stay False).
  """

  storage: CostRolloutStorage

  def __init__(
    self,
    actor: nn.Module,
    critic: nn.Module,
    cost_critic: nn.Module,
    storage: CostRolloutStorage,
    safety_cfg: PPOLagrangianConfig | dict | None = None,
    value_loss_coef: float = 1.0,
    normalize_advantage_per_mini_batch: bool = False,
    **ppo_kwargs,
  ) -> None:
    if normalize_advantage_per_mini_batch:
      raise ValueError(
        "PPOLagrangian normalises the reward and the cost advantage separately over the whole batch before "
        "combining them; normalize_advantage_per_mini_batch=True would re-normalise the combination and is "
        "not supported"
      )
    if not isinstance(storage, CostRolloutStorage):
      raise TypeError(f"PPOLagrangian needs a CostRolloutStorage, got {type(storage).__name__}")
    if getattr(actor, "is_recurrent", False):
      raise NotImplementedError("PPOLagrangian does not support a recurrent actor yet")
    self.safety_cfg = _resolve_safety_cfg(safety_cfg)
    self.reward_value_loss_coef = float(value_loss_coef)
    # PPO averages its value loss over the two value columns: 2x keeps each loss at value_loss_coef.
    super().__init__(
      actor,
      RewardCostCritic(critic, cost_critic),
      storage,
      value_loss_coef=2.0 * self.reward_value_loss_coef,
      normalize_advantage_per_mini_batch=False,
      **ppo_kwargs,
    )
    self.transition = CostRolloutStorage.Transition()
    self.cost_gamma = self.gamma if self.safety_cfg.cost_gamma is None else self.safety_cfg.cost_gamma
    self.cost_lam = self.lam if self.safety_cfg.cost_lam is None else self.safety_cfg.cost_lam
    self.cost_advantage_normalization = self.safety_cfg.cost_advantage_normalization
    self.lagrangian: LagrangeMultiplier = make_lagrangian(self.safety_cfg.lagrangian)
    self.cost_tracker = EpisodeCostTracker(storage.num_envs, self.safety_cfg.episode_cost_window, self.device)
    self.safety_stats: dict[str, float] = {}
    self._value_loss_sums: torch.Tensor | None = None
    self._value_loss_batches = 0
    self.last_losses: dict[str, float] = {}
    self.last_ppo_value_loss: float | None = None

  # -- views --------------------------------------------------------------------------------------

  @property
  def reward_critic(self) -> nn.Module:
    return self._raw_critic.reward

  @property
  def cost_critic(self) -> nn.Module:
    return self._raw_critic.cost

  @property
  def lagrange_multiplier(self) -> float:
    return self.lagrangian.value

  @property
  def cost_limit(self) -> float:
    return self.lagrangian.cost_limit

  # -- rollout ------------------------------------------------------------------------------------

  def process_env_step(self, obs: TensorDict, rewards: torch.Tensor, dones: torch.Tensor, extras: dict) -> None:
    """Records one step; reads ``extras["cost"]`` and bootstraps rewards and costs on time-outs."""
    costs = get_step_costs(extras, rewards.shape[0], self.device)
    self.cost_tracker.step(costs, dones.to(self.device))  # raw costs: the episode cost J_c
    rewards = rewards.to(self.device)
    if "time_outs" in extras:
      time_outs = extras["time_outs"].to(self.device).float().reshape(-1)
      values = self.transition.values  # (N, 2) from act(): V(s_t), rsl-rl's convention
      rewards = rewards + self.gamma * values[:, 0] * time_outs
      costs = costs + self.cost_gamma * values[:, 1] * time_outs
      extras = {k: v for k, v in extras.items() if k != "time_outs"}  # done here, not again in PPO
    self.transition.costs = costs
    super().process_env_step(obs, rewards, dones, extras)

  def compute_returns(self, obs: TensorDict) -> None:
    """Reward and cost GAE; the advantages are combined in :meth:`update` (after lambda's step)."""
    st = self.storage
    last_values = self.critic(obs).detach()
    st.returns[..., :1], st.reward_advantages = compute_gae(
      st.rewards, st.values[..., :1], st.dones, last_values[:, :1], self.gamma, self.lam
    )
    st.returns[..., 1:], st.cost_advantages = compute_gae(
      st.costs, st.values[..., 1:], st.dones, last_values[:, 1:], self.cost_gamma, self.cost_lam
    )
    self._combine()

  def _combine(self) -> None:
    st = self.storage
    st.advantages = combine_advantages(
      st.reward_advantages, st.cost_advantages, self.lagrangian.value, self.cost_advantage_normalization
    )

  # -- update -------------------------------------------------------------------------------------

  def _reduce_sum(self, t: torch.Tensor) -> torch.Tensor:
    if self.is_multi_gpu:
      t = t.clone()
      torch.distributed.all_reduce(t, op=torch.distributed.ReduceOp.SUM)
    return t

  def update_lagrange_multiplier(self) -> bool:
    """Closes the iteration's episode-cost window and steps lambda (skipped if no episode finished)."""
    self.cost_tracker.end_iteration(self._reduce_sum)
    j_c = self.cost_tracker.mean() if self.cost_tracker.last_count > 0 else None
    return self.lagrangian.update(j_c)

  def _value_loss_hook(self, module, args, output) -> None:
    batch = self.storage.current_batch
    if batch is None:
      return
    with torch.no_grad():
      values = output.detach().float()
      old, ret = batch.values.float(), batch.returns.float()
      losses = (values - ret).pow(2)
      if self.use_clipped_value_loss:
        clipped = old + (values - old).clamp(-self.clip_param, self.clip_param)
        losses = torch.max(losses, (clipped - ret).pow(2))
      per_head = losses.reshape(-1, 2).mean(dim=0)
      self._value_loss_sums = per_head if self._value_loss_sums is None else self._value_loss_sums + per_head
      self._value_loss_batches += 1

  def update(self) -> dict[str, float]:
    """Steps lambda, combines the advantages, runs PPO's update; returns the mean losses."""
    updated = self.update_lagrange_multiplier()
    self._combine()
    st = self.storage
    cost_return_mean = float(st.returns[..., 1].mean())
    reward_return_mean = float(st.returns[..., 0].mean())
    self._value_loss_sums, self._value_loss_batches = None, 0
    handle = self._raw_critic.register_forward_hook(self._value_loss_hook)
    try:
      loss_dict = super().update()
    finally:
      handle.remove()
    self.last_ppo_value_loss = loss_dict["value"]  # PPO's: the mean over both heads
    if self._value_loss_batches > 0:
      l_r, l_c = (self._value_loss_sums / self._value_loss_batches).tolist()
      loss_dict["value"], loss_dict["cost_value"] = l_r, l_c
    self.last_losses = dict(loss_dict)
    self.safety_stats = {
      "lambda": self.lagrangian.value,
      "episode_cost": self.cost_tracker.mean(),
      "cost_limit": self.lagrangian.cost_limit,
      "lambda_updated": float(updated),
      "mean_cost_return": cost_return_mean,
      "mean_reward_return": reward_return_mean,
      "episodes_in_window": float(self.cost_tracker.window_count),
      "episodes_this_iteration": float(self.cost_tracker.last_count),
    }
    return loss_dict

  # -- persistence --------------------------------------------------------------------------------

  def save(self) -> dict:
    saved = super().save()
    saved["critic_state_dict"] = self.reward_critic.state_dict()
    saved["cost_critic_state_dict"] = self.cost_critic.state_dict()
    saved["lagrangian_state"] = self.lagrangian.state_dict()
    saved["cost_tracker_state"] = self.cost_tracker.state_dict()
    return saved

  def load(self, loaded_dict: dict, load_cfg: dict | None = None, strict: bool = True) -> bool:
    """Loads what ``load_cfg`` selects (default: everything); returns whether to resume the iteration."""
    if load_cfg is None:
      load_cfg = {
        "actor": True,
        "critic": True,
        "cost_critic": True,
        "optimizer": True,
        "iteration": True,
        "rnd": True,
        "lagrangian": True,
        "cost_tracker": True,
      }
    if load_cfg.get("actor"):
      self._raw_actor.load_state_dict(loaded_dict["actor_state_dict"], strict=strict)
    if load_cfg.get("critic"):
      self.reward_critic.load_state_dict(loaded_dict["critic_state_dict"], strict=strict)
    if load_cfg.get("cost_critic"):
      self.cost_critic.load_state_dict(loaded_dict["cost_critic_state_dict"], strict=strict)
    if load_cfg.get("optimizer"):
      self.optimizer.load_state_dict(loaded_dict["optimizer_state_dict"])
      self.learning_rate = self.optimizer.param_groups[0]["lr"]
    if load_cfg.get("rnd") and self.rnd:
      self.rnd.load_state_dict(loaded_dict["rnd_state_dict"], strict=strict)
      self.rnd.optimizer.load_state_dict(loaded_dict["rnd_optimizer_state_dict"])
    if load_cfg.get("lagrangian"):
      self.lagrangian.load_state_dict(loaded_dict["lagrangian_state"])
    if load_cfg.get("cost_tracker"):
      self.cost_tracker.load_state_dict(loaded_dict["cost_tracker_state"])
    return bool(load_cfg.get("iteration", False))

  # -- construction (mirrors PPO.construct_algorithm, plus the cost critic) ------------------------

  @staticmethod
  def construct_algorithm(obs: TensorDict, env: VecEnv, cfg: dict, device: str) -> PPOLagrangian:
    """Builds actor, critic, cost critic, storage and the algorithm from an rsl-rl train cfg.

    ``cfg["cost_critic"]`` (rsl-rl model dict, e.g. ``{"class_name": "MLPModel", "hidden_dims": [...]}``)
    defaults to a copy of ``cfg["critic"]``; its observation set ``obs_groups["cost_critic"]``
    defaults to the critic's.
    """
    alg_class, alg_cfg = resolve_class(cfg["algorithm"])
    actor_class, actor_cfg = resolve_class(cfg["actor"])
    critic_class, critic_cfg = resolve_class(cfg["critic"])
    if cfg.get("cost_critic") is None:
      cfg["cost_critic"] = copy.deepcopy(cfg["critic"])
    cost_class, cost_cfg = resolve_class(cfg["cost_critic"])

    default_sets = ["actor", "critic"]
    if alg_cfg.get("rnd_cfg") is not None:
      default_sets.append("rnd_state")
    obs_groups = resolve_obs_groups(obs, cfg.get("obs_groups", {}), default_sets)
    obs_groups.setdefault("cost_critic", list(obs_groups["critic"]))
    for group in obs_groups["cost_critic"]:
      if group not in obs:
        raise ValueError(f"observation group '{group}' of obs_groups['cost_critic'] not in {list(obs.keys())}")
    cfg["obs_groups"] = obs_groups

    alg_cfg = resolve_rnd_config(alg_cfg, obs, obs_groups, env)
    alg_cfg = resolve_symmetry_config(alg_cfg, env)

    actor = actor_class(obs, obs_groups, "actor", env.num_actions, **actor_cfg).to(device)
    if alg_cfg.pop("share_cnn_encoders", None):
      critic_cfg["cnns"] = actor.cnns
      cost_cfg["cnns"] = actor.cnns
    critic = critic_class(obs, obs_groups, "critic", 1, **critic_cfg).to(device)
    cost_critic = cost_class(obs, obs_groups, "cost_critic", 1, **cost_cfg).to(device)

    storage = CostRolloutStorage("rl", env.num_envs, cfg["num_steps_per_env"], obs, [env.num_actions], device)
    alg = alg_class(
      actor, critic, cost_critic, storage, device=device, **alg_cfg, multi_gpu_cfg=cfg.get("multi_gpu")
    )
    if not isinstance(alg, PPOLagrangian):
      raise TypeError(f"algorithm class {alg_class} is not a PPOLagrangian")
    alg.compile(cfg.get("torch_compile_mode"))
    return alg
