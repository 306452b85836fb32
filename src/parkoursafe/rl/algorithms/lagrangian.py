"""Lagrange multipliers for constrained RL (the lambda of Eq. 8-9 of the paper).

The constrained problem ``max_theta J_R  s.t.  J_C <= d`` is relaxed to
``min_{lambda >= 0} max_theta  J_R - lambda * (J_C - d)``. The policy ascends the Lagrangian
(PPO-Lagrangian's combined advantage, see :mod:`parkoursafe.rl.algorithms.ppo_lagrangian`); the multiplier
descends it. Two multipliers are provided, both with the same interface:

* :class:`Lagrangian` -- projected gradient descent on ``-lambda * (J_C - d)`` (OmniSafe's
  ``Lagrange``; defaults lambda_0 = 0.001, lr = 0.035 with Adam, d = 25). Lambda rises while the mean
  episode cost exceeds the limit and falls (down to 0) while it is below.
* :class:`PIDLagrangian` -- Stooke, Achiam & Abbeel, "Responsive Safety in Reinforcement Learning
  by PID Lagrangian Methods", ICML 2020 (their Algorithm 2, as in OmniSafe's ``PIDLagrangian``):
  ``lambda = max(0, Kp * e_p + I + Kd * D)`` with ``e = J_C - d``, ``e_p`` an EMA of ``e``,
  ``I = max(0, I + Ki * e)`` (the integral, kept >= 0 against wind-up) and
  ``D = max(0, C_t - C_{t - d_delay})`` on the EMA-smoothed cost ``C`` (only rising costs add
  penalty).

``update(mean_episode_cost)`` is called once per training iteration. It is SKIPPED when its
argument is ``None`` (no episode has finished, so there is no cost estimate) and returns whether it
updated. ``value`` is the current lambda (a float, never negative).
"""

from __future__ import annotations

import copy
import dataclasses
import math
from abc import ABC, abstractmethod
from collections import deque

import torch

from parkoursafe.config import bounded, choice

__all__ = [
  "LagrangeMultiplier",
  "Lagrangian",
  "PIDLagrangian",
  "PIDConfig",
  "LagrangianConfig",
  "make_lagrangian",
]


@dataclasses.dataclass(frozen=True)
class PIDConfig:
  """Gains of the PID Lagrangian (OmniSafe defaults)."""

  kp: float = bounded(0.1, 0.0, None)
  ki: float = bounded(0.01, 0.0, None)
  kd: float = bounded(0.01, 0.0, None)
  d_delay: int = bounded(10, 1, None)  # iterations between the two smoothed costs of the D term
  delta_p_ema_alpha: float = bounded(0.95, 0.0, 1.0)  # EMA weight of the old value (P term)
  delta_d_ema_alpha: float = bounded(0.95, 0.0, 1.0)  # EMA weight of the old value (D term)


@dataclasses.dataclass(frozen=True)
class LagrangianConfig:
  """The Lagrange multiplier: which update rule, the cost limit d, and lambda's start and bounds."""

  method: str = choice("lagrangian", ("lagrangian", "pid"))
  cost_limit: float = bounded(25.0, 0.0, None)  # d: limit on the mean (undiscounted) episode cost
  init: float = bounded(0.001, 0.0, None)  # lambda_0
  max_lambda: float | None = bounded(None, 0.0, None)  # upper clamp (None: unbounded)
  # cost-limit curriculum: d goes linearly from cost_limit_start to cost_limit over the first
  # cost_limit_anneal_updates lambda updates (None: the limit holds from the start). A loose limit
  # first lets an untrained policy explore (fall, stumble) before the constraint binds.
  cost_limit_start: float | None = bounded(None, 0.0, None)
  cost_limit_anneal_updates: int = bounded(0, 0, None)
  # method "lagrangian"
  lr: float = bounded(0.035, 0.0, None)
  optimizer: str = choice("adam", ("adam", "sgd"))
  # method "pid"
  pid: PIDConfig = dataclasses.field(default_factory=PIDConfig)

  def __post_init__(self):
    if self.max_lambda is not None and self.init > self.max_lambda:
      raise ValueError(f"init ({self.init}) must not exceed max_lambda ({self.max_lambda})")


def _check_cost(mean_episode_cost) -> float:
  cost = float(mean_episode_cost)
  if not math.isfinite(cost):
    raise ValueError(f"mean episode cost must be finite, got {cost}")
  return cost


class LagrangeMultiplier(ABC):
  """Common interface: ``value``, ``cost_limit``, ``update(J_c) -> bool``, ``state_dict()``."""

  cost_limit: float
  max_lambda: float | None

  def __init__(self) -> None:
    self.num_updates = 0
    self.last_cost: float | None = None  # the last J_c an update used
    self._limit_schedule: tuple[float, float, int] | None = None  # (start, final, updates)

  def anneal_cost_limit(self, start: float, updates: int) -> None:
    """Cost-limit curriculum: the k-th update uses d_k = start + (d - start) * min(1, k / updates),
    with d the configured limit (k counts from 0; updates <= 0: d from the first update on)."""
    if start < 0:
      raise ValueError(f"cost_limit_start must be >= 0, got {start}")
    final = self._limit_schedule[1] if self._limit_schedule else self.cost_limit
    self._limit_schedule = (float(start), float(final), int(updates))
    self._apply_limit_schedule()

  def _apply_limit_schedule(self) -> None:
    if self._limit_schedule is None:
      return
    start, final, n = self._limit_schedule
    frac = 1.0 if n <= 0 else min(1.0, self.num_updates / n)
    self.cost_limit = start + (final - start) * frac

  @property
  @abstractmethod
  def value(self) -> float:
    """The current multiplier lambda (>= 0)."""

  @abstractmethod
  def _update(self, cost: float) -> None: ...

  def update(self, mean_episode_cost: float | None) -> bool:
    """One step from the mean episode cost J_c; skipped (returns False) when it is None."""
    if mean_episode_cost is None:
      return False
    cost = _check_cost(mean_episode_cost)
    self._apply_limit_schedule()
    self._update(cost)
    self.last_cost = cost
    self.num_updates += 1
    return True

  def _clamp(self, lam: float) -> float:
    lam = max(0.0, lam)
    return lam if self.max_lambda is None else min(lam, self.max_lambda)

  def state_dict(self) -> dict:
    return {"type": type(self).__name__, "num_updates": self.num_updates, "last_cost": self.last_cost}

  def load_state_dict(self, state: dict) -> None:
    if state.get("type") != type(self).__name__:
      raise ValueError(f"state of a {state.get('type')!r} cannot be loaded into a {type(self).__name__}")
    self.num_updates = int(state["num_updates"])
    self.last_cost = state["last_cost"]
    self._apply_limit_schedule()

  def __repr__(self) -> str:
    return f"{type(self).__name__}(lambda={self.value:.6g}, cost_limit={self.cost_limit})"


class Lagrangian(LagrangeMultiplier):
  """Projected gradient descent on ``loss = -lambda * (J_c - d)``, clamped to ``[0, max_lambda]``.

  With SGD one step is ``lambda += lr * (J_c - d)``; with Adam (the default, as OmniSafe) each step
  moves lambda by about ``lr`` in the direction of ``sign(J_c - d)`` (Adam normalises the step).
  Lambda is held in float64.
  """

  def __init__(
    self,
    init: float = 0.001,
    lr: float = 0.035,
    cost_limit: float = 25.0,
    optimizer: str = "adam",
    max_lambda: float | None = None,
  ) -> None:
    super().__init__()
    if init < 0:
      raise ValueError(f"init must be >= 0, got {init}")
    if lr < 0:
      raise ValueError(f"lr must be >= 0, got {lr}")
    if max_lambda is not None and (max_lambda < 0 or init > max_lambda):
      raise ValueError(f"need 0 <= init <= max_lambda, got init={init}, max_lambda={max_lambda}")
    self.cost_limit = float(cost_limit)
    self.max_lambda = None if max_lambda is None else float(max_lambda)
    self.lr = float(lr)
    self.optimizer_name = optimizer.lower()
    self.lagrangian_multiplier = torch.nn.Parameter(torch.tensor(float(init), dtype=torch.float64))
    if self.optimizer_name == "adam":
      self.optimizer = torch.optim.Adam([self.lagrangian_multiplier], lr=self.lr)
    elif self.optimizer_name == "sgd":
      self.optimizer = torch.optim.SGD([self.lagrangian_multiplier], lr=self.lr)
    else:
      raise ValueError(f"unknown optimizer {optimizer!r}; use 'adam' or 'sgd'")

  @property
  def value(self) -> float:
    return float(self.lagrangian_multiplier.detach())

  def loss(self, mean_episode_cost: float) -> torch.Tensor:
    """The multiplier's loss ``-lambda * (J_c - d)`` (its gradient is ``-(J_c - d)``)."""
    return -self.lagrangian_multiplier * (mean_episode_cost - self.cost_limit)

  def _update(self, cost: float) -> None:
    self.optimizer.zero_grad(set_to_none=True)
    self.loss(cost).backward()
    self.optimizer.step()
    with torch.no_grad():
      self.lagrangian_multiplier.fill_(self._clamp(self.value))  # projection onto lambda >= 0

  def state_dict(self) -> dict:
    return {
      **super().state_dict(),
      "lambda": self.lagrangian_multiplier.detach().clone(),
      "optimizer": copy.deepcopy(self.optimizer.state_dict()),  # no aliasing of Adam's moments
    }

  def load_state_dict(self, state: dict) -> None:
    super().load_state_dict(state)
    with torch.no_grad():
      self.lagrangian_multiplier.copy_(torch.as_tensor(state["lambda"], dtype=torch.float64))
    self.optimizer.load_state_dict(copy.deepcopy(state["optimizer"]))


class PIDLagrangian(LagrangeMultiplier):
  """PID Lagrange multiplier (Stooke et al. 2020, Algorithm 2; OmniSafe's ``PIDLagrangian``).

  Per update with ``e = J_c - d``::

      e_p  <- a_p * e_p + (1 - a_p) * e                    (EMA of the error, P term)
      I    <- max(0, I + Ki * e)                           (integral, clamped >= 0: no wind-up)
      C    <- a_d * C + (1 - a_d) * J_c                    (EMA of the cost, D term)
      D     = max(0, C - C_{d_delay updates ago})          (only a rising cost adds penalty)
      lambda = clamp(Kp * e_p + I + Kd * D, 0, max_lambda)

  ``I`` starts at ``init`` so that lambda starts at ``init``. With ``a_p = a_d = 0`` the P term is
  the raw error and D the raw cost difference over ``d_delay`` updates.
  """

  def __init__(
    self,
    kp: float = 0.1,
    ki: float = 0.01,
    kd: float = 0.01,
    d_delay: int = 10,
    cost_limit: float = 25.0,
    init: float = 0.001,
    delta_p_ema_alpha: float = 0.95,
    delta_d_ema_alpha: float = 0.95,
    max_lambda: float | None = None,
  ) -> None:
    super().__init__()
    if min(kp, ki, kd) < 0:
      raise ValueError(f"PID gains must be >= 0, got kp={kp}, ki={ki}, kd={kd}")
    if int(d_delay) < 1:
      raise ValueError(f"d_delay must be >= 1, got {d_delay}")
    if not (0.0 <= delta_p_ema_alpha <= 1.0 and 0.0 <= delta_d_ema_alpha <= 1.0):
      raise ValueError("EMA alphas must lie in [0, 1]")
    if init < 0 or (max_lambda is not None and init > max_lambda):
      raise ValueError(f"need 0 <= init <= max_lambda, got init={init}, max_lambda={max_lambda}")
    self.kp, self.ki, self.kd = float(kp), float(ki), float(kd)
    self.d_delay = int(d_delay)
    self.delta_p_ema_alpha = float(delta_p_ema_alpha)
    self.delta_d_ema_alpha = float(delta_d_ema_alpha)
    self.cost_limit = float(cost_limit)
    self.max_lambda = None if max_lambda is None else float(max_lambda)
    self.integral = float(init)  # I (already multiplied by Ki)
    self.delta_p = 0.0  # EMA of the error
    self.cost_d = 0.0  # EMA of the cost
    self.cost_ds: deque[float] = deque([0.0], maxlen=self.d_delay)
    self._lambda = self._clamp(float(init))
    self.p_term = self.i_term = self.d_term = 0.0  # the last update's terms (for logging)

  @property
  def value(self) -> float:
    return self._lambda

  def _update(self, cost: float) -> None:
    error = cost - self.cost_limit
    self.integral = max(0.0, self.integral + self.ki * error)
    a_p, a_d = self.delta_p_ema_alpha, self.delta_d_ema_alpha
    self.delta_p = a_p * self.delta_p + (1.0 - a_p) * error
    self.cost_d = a_d * self.cost_d + (1.0 - a_d) * cost
    derivative = max(0.0, self.cost_d - self.cost_ds[0])
    self.p_term, self.i_term, self.d_term = self.kp * self.delta_p, self.integral, self.kd * derivative
    self._lambda = self._clamp(self.p_term + self.i_term + self.d_term)
    self.cost_ds.append(self.cost_d)

  def state_dict(self) -> dict:
    return {
      **super().state_dict(),
      "integral": self.integral,
      "delta_p": self.delta_p,
      "cost_d": self.cost_d,
      "cost_ds": list(self.cost_ds),
      "lambda": self._lambda,
    }

  def load_state_dict(self, state: dict) -> None:
    super().load_state_dict(state)
    self.integral = float(state["integral"])
    self.delta_p = float(state["delta_p"])
    self.cost_d = float(state["cost_d"])
    self.cost_ds = deque((float(c) for c in state["cost_ds"]), maxlen=self.d_delay)
    self._lambda = float(state["lambda"])


def make_lagrangian(cfg: LagrangianConfig | None = None) -> LagrangeMultiplier:
  """The multiplier a :class:`LagrangianConfig` describes."""
  cfg = cfg or LagrangianConfig()
  multiplier = _make_multiplier(cfg)
  if cfg.cost_limit_start is not None:
    multiplier.anneal_cost_limit(cfg.cost_limit_start, cfg.cost_limit_anneal_updates)
  return multiplier


def _make_multiplier(cfg: LagrangianConfig) -> LagrangeMultiplier:
  if cfg.method == "lagrangian":
    return Lagrangian(
      init=cfg.init, lr=cfg.lr, cost_limit=cfg.cost_limit, optimizer=cfg.optimizer, max_lambda=cfg.max_lambda
    )
  if cfg.method == "pid":
    p = cfg.pid
    return PIDLagrangian(
      kp=p.kp,
      ki=p.ki,
      kd=p.kd,
      d_delay=p.d_delay,
      cost_limit=cfg.cost_limit,
      init=cfg.init,
      delta_p_ema_alpha=p.delta_p_ema_alpha,
      delta_d_ema_alpha=p.delta_d_ema_alpha,
      max_lambda=cfg.max_lambda,
    )
  raise ValueError(f"unknown Lagrangian method {cfg.method!r}")
