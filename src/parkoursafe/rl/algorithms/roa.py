"""Regularized Online Adaptation (ROA, Extreme Parkour / Cheng et al. 2023) on rsl-rl 5.5.1's PPO.

The actor (:class:`ROAActor`, an rsl-rl-style model) encodes

* the scan dots with an MLP (132 -> 128 -> 64 -> 32, tanh output),
* the privileged physics parameters with the privileged encoder (29 -> 64 -> 20): z_priv,
* the 10-step proprioception history with the history encoder (Extreme Parkour's 1-D conv
  encoder, or an MLP) to z_hist (20),

and feeds [proprio, scan latent, any further groups, z] to the backbone MLP, where z is z_priv
(training) or z_hist (deployment, and the rollouts of every ``history_rollout_interval``-th
iteration, as Extreme Parkour does). With ``velocity_group`` (Extreme Parkour's estimator,
rsl_rl/modules/estimator.py and algorithms/ppo.py), an MLP estimates that group (the base velocity)
from the current proprioception and the backbone gets it last: the estimate in rollouts and in the
export, the true value in PPO's update (as EP's ``train_with_estimated_states``); ROAPPO trains the
estimator on the true value with its own Adam after PPO's epochs, as many mini-batch steps as PPO's.

:class:`ROAPPO` is rsl-rl's :class:`~rsl_rl.algorithms.PPO`, unchanged, plus

* the regularisation ``lambda * ||z_priv - sg(z_hist)||_2`` (batch mean) added to PPO's loss:
  the actor attaches it to its backbone output inside the forward pass PPO's update runs
  (:func:`add_loss`: an identity whose backward also hands ``lambda * d reg`` to the graph), so
  PPO's own ``loss.backward()``, gradient clipping, multi-GPU reduction and optimizer step see
  exactly ``L_PPO + lambda * reg``. lambda follows :class:`RegularizationSchedule` (0 -> 0.1,
  linear over a configurable iteration window) indexed by the number of completed updates.
* the adaptation update: after PPO's epochs, the history encoder alone is trained on
  ``||sg(z_priv) - z_hist||_2`` with its own Adam optimizer for a few mini-batches of the same
  rollout. PPO's optimizer does not hold the history encoder's parameters.

Checkpoints (``save``/``load``) add the history encoder's optimizer and the schedule state to
rsl-rl's; the history encoder itself is part of the actor's state dict. This module never
imports a concrete env; the observation groups are named in the actor config.
"""

from __future__ import annotations

import copy
import dataclasses

import torch
import torch.nn as nn
from tensordict import TensorDict

from rsl_rl.algorithms import PPO
from rsl_rl.modules import MLP
from rsl_rl.modules.distribution import Distribution
from rsl_rl.storage import RolloutStorage
from rsl_rl.utils import reduce_gradients_in_buckets, resolve_class, resolve_nn_activation, resolve_optimizer

from parkoursafe.config import bounded, from_dict, validate

__all__ = [
  "RegularizationSchedule",
  "ROAConfig",
  "ROAActor",
  "ROAPPO",
  "StateHistoryEncoder",
  "MLPHistoryEncoder",
  "make_history_encoder",
  "add_loss",
  "latent_gap",
  "action_bound_loss",
  "regularization_loss",
  "adaptation_loss",
  "teacher_policy",
]


# ----------------------------------------------------------------------------------------------
# Losses and schedule (pure, unit-tested against hand computations)


def latent_gap(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
  """Batch mean of the per-sample L2 distance ||a - b||_2 (Extreme Parkour's ROA norm)."""
  return torch.linalg.norm(a - b, dim=-1).mean()


def regularization_loss(z_priv: torch.Tensor, z_hist: torch.Tensor) -> torch.Tensor:
  """||z_priv - sg(z_hist)||: pulls the privileged latent towards what the history can recover."""
  return latent_gap(z_priv, z_hist.detach())


def adaptation_loss(z_priv: torch.Tensor, z_hist: torch.Tensor) -> torch.Tensor:
  """||sg(z_priv) - z_hist||: trains the history encoder to reproduce the privileged latent."""
  return latent_gap(z_priv.detach(), z_hist)


class _AddLoss(torch.autograd.Function):
  @staticmethod
  def forward(ctx, x, loss, coef):
    ctx.coef = float(coef)
    ctx.loss_shape = loss.shape
    return x.clone()

  @staticmethod
  def backward(ctx, grad_x):
    return grad_x, torch.full(ctx.loss_shape, ctx.coef, dtype=grad_x.dtype, device=grad_x.device), None


def add_loss(x: torch.Tensor, loss: torch.Tensor, coef: float) -> torch.Tensor:
  """Returns x unchanged; a backward pass through it also backpropagates ``coef * loss``.

  For any scalar L computed from the result y: grad(L(y)) == grad(L(x) + coef * loss), provided
  the backward reaches y exactly once (PPO's loss reaches the action mean once per mini-batch)."""
  return _AddLoss.apply(x, loss, coef)


@dataclasses.dataclass(frozen=True)
class RegularizationSchedule:
  """lambda(k) after k completed updates: ``start_value`` until ``start_iteration``, then linear to
  ``end_value`` over ``ramp_iterations`` (Extreme Parkour: 0 -> 0.1 from 2000 over 3000)."""

  start_value: float = bounded(0.0, 0.0, None)
  end_value: float = bounded(0.1, 0.0, None)
  start_iteration: int = bounded(2000, 0, None)
  ramp_iterations: int = bounded(3000, 0, None)

  def value(self, iteration: int) -> float:
    if self.ramp_iterations == 0:
      frac = 1.0 if iteration >= self.start_iteration else 0.0
    else:
      frac = min(max((iteration - self.start_iteration) / self.ramp_iterations, 0.0), 1.0)
    return self.start_value + frac * (self.end_value - self.start_value)


@dataclasses.dataclass(frozen=True)
class ROAConfig:
  regularization: RegularizationSchedule = dataclasses.field(default_factory=RegularizationSchedule)
  adaptation_lr: float = bounded(2e-4, 0.0, None)
  # EP's dagger update: every 20th iteration (the one whose rollout acted on z_hist), num_learning_epochs (5)
  # epochs over the rollout (rsl_rl/runners/on_policy_runner.py dagger_update_freq, algorithms/ppo.py update_dagger)
  adaptation_interval: int = bounded(20, 0, None)  # updates between adaptation steps (0: never)
  adaptation_epochs: int = bounded(5, 1, None)
  adaptation_mini_batches: int = bounded(4, 1, None)
  adaptation_max_grad_norm: float | None = bounded(None, 0.0, None)  # None: PPO's max_grad_norm
  history_rollout_interval: int = bounded(20, 0, None)  # every k-th rollout acts on z_hist (EP: 20; 0 = never)
  estimator_lr: float = bounded(1e-4, 0.0, None)  # the velocity estimator's Adam (EP: estimator.learning_rate)


def action_bound_loss(mean: torch.Tensor, bound: float) -> torch.Tensor:
  """Batch mean over samples of sum_j relu(|mu_j| - bound)^2: a penalty on action means beyond the
  env's action clip. Past the clip every mean acts alike, so PPO's surrogate no longer holds them
  back, and the entropy bonus grows the std: one teacher run ended with |mu| ~ 30 and std 10-17,
  a bang-bang policy that never learned to step over anything."""
  return (torch.relu(mean.abs() - bound) ** 2).sum(dim=-1).mean()


def _resolve_roa_cfg(cfg) -> ROAConfig:
  if cfg is None:
    return ROAConfig()
  if isinstance(cfg, ROAConfig):
    validate(cfg, "algorithm.roa_cfg")
    return cfg
  if isinstance(cfg, dict):
    return from_dict(ROAConfig, cfg, "train_cfg['algorithm']['roa_cfg']")
  raise TypeError(f"roa_cfg must be a ROAConfig, a dict or None, got {type(cfg).__name__}")


# ----------------------------------------------------------------------------------------------
# Encoders and the actor


class StateHistoryEncoder(nn.Module):
  """Extreme Parkour's history encoder: per-step Linear(D, 30) -> two 1-D convs over the 10 steps
  (k4 s2, k2 s1, to 10 channels x 3) -> Linear -> out, with the activation after every layer
  (the output too, as EP's). Input (N, 10 * D), oldest step first."""

  def __init__(self, step_dim: int, steps: int, out_dim: int, activation: str = "elu", channel_size: int = 10):
    super().__init__()
    if steps != 10:
      raise ValueError(f"the conv history encoder is Extreme Parkour's 10-step one; got {steps} steps "
                       "(use history_encoder='mlp')")
    self.step_dim, self.steps = int(step_dim), int(steps)
    c = channel_size
    act = lambda: resolve_nn_activation(activation)  # noqa: E731
    self.encoder = nn.Sequential(nn.Linear(self.step_dim, 3 * c), act())
    self.conv = nn.Sequential(nn.Conv1d(3 * c, 2 * c, kernel_size=4, stride=2), act(),
                              nn.Conv1d(2 * c, c, kernel_size=2, stride=1), act(), nn.Flatten())
    self.out = nn.Sequential(nn.Linear(3 * c, out_dim), act())

  def forward(self, history: torch.Tensor) -> torch.Tensor:
    n = history.shape[0]
    x = self.encoder(history.reshape(n * self.steps, self.step_dim)).reshape(n, self.steps, -1)
    return self.out(self.conv(x.permute(0, 2, 1)))


class MLPHistoryEncoder(nn.Module):
  """An MLP over the flattened history (any length), activation on the output too."""

  def __init__(self, step_dim: int, steps: int, out_dim: int, activation: str = "elu", hidden_dims=(256, 128)):
    super().__init__()
    self.net = MLP(int(step_dim) * int(steps), out_dim, list(hidden_dims), activation, last_activation=activation)

  def forward(self, history: torch.Tensor) -> torch.Tensor:
    return self.net(history)


def make_history_encoder(kind: str, step_dim: int, steps: int, out_dim: int, activation: str = "elu",
                         hidden_dims=(256, 128)) -> nn.Module:
  if kind == "conv":
    return StateHistoryEncoder(step_dim, steps, out_dim, activation)
  if kind == "mlp":
    return MLPHistoryEncoder(step_dim, steps, out_dim, activation, hidden_dims)
  raise ValueError(f"history_encoder must be 'conv' or 'mlp', got {kind!r}")


class ROAActor(nn.Module):
  """Teacher actor: scan encoder + privileged encoder / history encoder + backbone, rsl-rl model API.

  Args (besides rsl-rl's ``obs, obs_groups, obs_set, output_dim``):
    proprio_group, scan_group, priv_group, history_group: names of the observation groups with
      these roles; all four must be in ``obs_groups[obs_set]``. Any further groups listed there
      are concatenated raw into the backbone input. Their order in ``obs_groups[obs_set]`` is the
      order of the exported policy's flat input.
    scan_encoder_dims: [hidden..., latent] (last layer tanh); priv_encoder_dims: [hidden..., latent].
    history_encoder: "conv" (EP, 10 steps) or "mlp"; history_hidden_dims for the MLP variant.
    hidden_dims, activation, distribution_cfg: the backbone, as rsl-rl's MLPModel.
    action_bound, action_bound_coef: with coef > 0, PPO's loss gains
      ``coef * action_bound_loss(mean, action_bound)`` (set action_bound to the env's clip_actions).
    velocity_group, estimator_dims: EP's velocity estimator (None: none, the actors before issue 28):
      the group must be in ``obs_groups[obs_set]``; the estimator is an MLP proprio -> that group.
  """

  is_recurrent: bool = False

  def __init__(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str, output_dim: int,
               proprio_group: str = "proprio", scan_group: str = "scan", priv_group: str = "priv",
               history_group: str = "history", scan_encoder_dims=(128, 64, 32), priv_encoder_dims=(64, 20),
               history_encoder: str = "conv", history_hidden_dims=(256, 128), hidden_dims=(512, 256, 128),
               activation: str = "elu", obs_normalization: bool = False, distribution_cfg: dict | None = None,
               action_bound: float = 1.2, action_bound_coef: float = 0.0, velocity_group: str | None = None,
               estimator_dims=(128, 64)) -> None:
    super().__init__()
    if action_bound <= 0.0 or action_bound_coef < 0.0:
      raise ValueError(f"ROAActor: action_bound must be > 0 and action_bound_coef >= 0, got {action_bound}, "
                       f"{action_bound_coef}")
    self.action_bound, self.action_bound_coef = float(action_bound), float(action_bound_coef)
    if obs_normalization:
      raise ValueError("ROAActor does not normalise observations (Extreme Parkour does not either)")
    self.obs_groups = list(obs_groups[obs_set])
    roles = {"proprio": proprio_group, "scan": scan_group, "priv": priv_group, "history": history_group}
    for role, g in roles.items():
      if g not in self.obs_groups:
        raise ValueError(f"ROAActor: the {role} group '{g}' is not in obs_groups['{obs_set}'] = {self.obs_groups}")
      if obs[g].dim() != 2:
        raise ValueError(f"ROAActor: group '{g}' must be flat (N, D), got shape {tuple(obs[g].shape)}")
    self.roles = roles
    if velocity_group is not None and velocity_group not in self.obs_groups:
      raise ValueError(f"ROAActor: the velocity group '{velocity_group}' is not in obs_groups['{obs_set}'] = {self.obs_groups}")
    self.velocity_group = velocity_group
    self.extra_groups = [g for g in self.obs_groups if g not in roles.values() and g != velocity_group]
    self.group_dims = {g: int(obs[g].shape[-1]) for g in self.obs_groups}
    d = self.group_dims
    prop_dim, hist_dim = d[proprio_group], d[history_group]
    if hist_dim % prop_dim:
      raise ValueError(f"ROAActor: history dim {hist_dim} is not a multiple of the proprio dim {prop_dim}")
    self.history_len = hist_dim // prop_dim
    scan_dims, priv_dims = list(scan_encoder_dims), list(priv_encoder_dims)
    self.scan_encoder = MLP(d[scan_group], scan_dims[-1], scan_dims[:-1], activation, last_activation="tanh")
    self.priv_encoder = MLP(d[priv_group], priv_dims[-1], priv_dims[:-1], activation, last_activation=activation)
    self.latent_dim = priv_dims[-1]
    self.history_encoder = make_history_encoder(history_encoder, prop_dim, self.history_len, self.latent_dim,
                                                activation, history_hidden_dims)
    if distribution_cfg is not None:
      dist_class, dist_cfg = resolve_class(distribution_cfg)
      self.distribution: Distribution | None = dist_class(output_dim, **dist_cfg)
      mlp_out = self.distribution.input_dim
    else:
      self.distribution = None
      mlp_out = output_dim
    if mlp_out != output_dim and action_bound_coef > 0.0:
      raise ValueError("ROAActor: action_bound_coef needs a distribution whose input is the action mean "
                       f"(input dim {mlp_out} != {output_dim} actions)")
    extra = sum(d[g] for g in self.extra_groups)
    self.velocity_dim = d[velocity_group] if velocity_group is not None else 0
    self.estimator = (MLP(prop_dim, self.velocity_dim, list(estimator_dims), activation)
                      if velocity_group is not None else None)
    self.backbone_dim = prop_dim + scan_dims[-1] + extra + self.latent_dim + self.velocity_dim
    self.mlp = MLP(self.backbone_dim, mlp_out, list(hidden_dims), activation)
    if self.distribution is not None:
      self.distribution.init_mlp_weights(self.mlp)
    self.latent_source = "priv"  # "priv" | "history": which latent the backbone sees
    self.regularization_coef = 0.0  # lambda, set by ROAPPO around its update
    self.reset_update_stats()

  # -- encoders ------------------------------------------------------------------------------------
  def encode_priv(self, obs: TensorDict) -> torch.Tensor:
    return self.priv_encoder(obs[self.roles["priv"]])

  def encode_history(self, obs: TensorDict) -> torch.Tensor:
    return self.history_encoder(obs[self.roles["history"]])

  def estimate_velocity(self, obs: TensorDict) -> torch.Tensor:
    """The estimator's output from the current proprioception (no estimator: an error)."""
    return self.estimator(obs[self.roles["proprio"]])

  def backbone_input(self, obs: TensorDict, z: torch.Tensor, true_velocity: bool = False) -> torch.Tensor:
    parts = [obs[self.roles["proprio"]], self.scan_encoder(obs[self.roles["scan"]])]
    parts += [obs[g] for g in self.extra_groups] + [z]
    if self.estimator is not None:  # EP: the true value in PPO's update, the estimate (no gradient) in rollouts
      parts.append(obs[self.velocity_group] if true_velocity else self.estimate_velocity(obs).detach())
    return torch.cat(parts, dim=-1)

  def reset_update_stats(self) -> None:
    # device tensors summed over PPO's mini-batches, read once per update (no sync per mini-batch)
    self._stat_sums, self._stat_count = None, 0

  def pop_update_stats(self) -> dict[str, float]:
    """Means over the mini-batches since the last reset: the ROA latent gap ``roa_regularization``,
    ``action_bound_loss`` and ``action_mean_saturated`` (the share of action means past
    action_bound). Empty when no mini-batch ran."""
    if not self._stat_count:
      return {}
    means = (self._stat_sums / self._stat_count).tolist()
    self.reset_update_stats()
    return dict(zip(("roa_regularization", "action_bound_loss", "action_mean_saturated"), means))

  # -- rsl-rl model API ----------------------------------------------------------------------------
  def forward(self, obs: TensorDict, masks: torch.Tensor | None = None, hidden_state=None,
              stochastic_output: bool = False, latent: str | None = None, deploy: bool = False) -> torch.Tensor:
    source = latent or self.latent_source
    z_priv = self.encode_priv(obs)
    track = torch.is_grad_enabled()  # PPO's update; rollouts run under inference mode
    z_hist = self.encode_history(obs).detach() if (source == "history" or track) else None
    z = z_hist if source == "history" else z_priv
    out = mean = self.mlp(self.backbone_input(obs, z, true_velocity=track and not deploy))
    if track:
      reg = regularization_loss(z_priv, z_hist)
      if self.regularization_coef > 0.0:
        out = add_loss(out, reg, self.regularization_coef)
      bound = action_bound_loss(mean, self.action_bound)
      stats = torch.stack([reg.detach(), bound.detach(), (mean.detach().abs() > self.action_bound).float().mean()])
      self._stat_sums = stats if self._stat_sums is None else self._stat_sums + stats
      self._stat_count += 1
      if self.action_bound_coef > 0.0:
        out = add_loss(out, bound, self.action_bound_coef)
    if self.distribution is not None:
      if stochastic_output:
        self.distribution.update(out)
        return self.distribution.sample()
      return self.distribution.deterministic_output(out)
    return out

  def act_inference(self, obs: TensorDict, latent: str = "history") -> torch.Tensor:
    """Deterministic actions with the given latent ("history": deployable, "priv": privileged), on the
    estimated velocity (with an estimator), as the export acts."""
    return self.forward(obs, latent=latent, deploy=True)

  def reset(self, dones=None, hidden_state=None) -> None:
    pass

  def get_hidden_state(self):
    return None

  def detach_hidden_state(self, dones=None) -> None:
    pass

  def update_normalization(self, obs: TensorDict) -> None:
    pass

  @property
  def output_mean(self) -> torch.Tensor:
    return self.distribution.mean

  @property
  def output_std(self) -> torch.Tensor:
    return self.distribution.std

  @property
  def output_entropy(self) -> torch.Tensor:
    return self.distribution.entropy

  @property
  def output_distribution_params(self) -> tuple[torch.Tensor, ...]:
    return self.distribution.params

  def get_output_log_prob(self, outputs: torch.Tensor) -> torch.Tensor:
    return self.distribution.log_prob(outputs)

  def get_kl_divergence(self, old_params, new_params) -> torch.Tensor:
    return self.distribution.kl_divergence(old_params, new_params)

  def flat_input_offsets(self) -> dict[str, tuple[int, int]]:
    """[lo, hi) of each group in the flat input of the exports (groups concatenated in obs_groups order)."""
    offsets, i = {}, 0
    for g in self.obs_groups:
      offsets[g] = (i, i + self.group_dims[g])
      i += self.group_dims[g]
    return offsets

  def as_jit(self, latent: str = "history") -> nn.Module:
    """TorchScript-able deterministic policy on the flat input (groups in obs_groups order)."""
    return _ExportedROAActor(self, latent)

  def as_onnx(self, verbose: bool = False, latent: str = "history") -> nn.Module:
    return _ExportedROAActor(self, latent, onnx=True)


class _NoVelocity(nn.Module):
  """The export's estimator slot of an actor without one: no columns (and no weights)."""

  def forward(self, prop: torch.Tensor) -> torch.Tensor:
    return prop[:, :0]


class _ExportedROAActor(nn.Module):
  is_recurrent: bool = False

  def __init__(self, actor: ROAActor, latent: str = "history", onnx: bool = False):
    super().__init__()
    if latent not in ("history", "priv"):
      raise ValueError(f"latent must be 'history' or 'priv', got {latent!r}")
    offsets = actor.flat_input_offsets()
    self.input_size = sum(actor.group_dims[g] for g in actor.obs_groups)
    r = actor.roles
    self.prop_lo, self.prop_hi = offsets[r["proprio"]]
    self.scan_lo, self.scan_hi = offsets[r["scan"]]
    self.priv_lo, self.priv_hi = offsets[r["priv"]]
    self.hist_lo, self.hist_hi = offsets[r["history"]]
    extra = [j for g in actor.extra_groups for j in range(*offsets[g])]
    self.register_buffer("extra_idx", torch.tensor(extra, dtype=torch.long))
    self.use_history = latent == "history"
    self.scan_encoder = copy.deepcopy(actor.scan_encoder)
    self.priv_encoder = copy.deepcopy(actor.priv_encoder)
    self.history_encoder = copy.deepcopy(actor.history_encoder)
    self.mlp = copy.deepcopy(actor.mlp)
    self.estimator = copy.deepcopy(actor.estimator) if actor.estimator is not None else _NoVelocity()
    dist = actor.distribution
    self.deterministic_output = dist.as_deterministic_output_module() if dist is not None else nn.Identity()
    self._onnx = onnx

  def forward(self, x: torch.Tensor) -> torch.Tensor:
    if self.use_history:
      z = self.history_encoder(x[:, self.hist_lo:self.hist_hi])
    else:
      z = self.priv_encoder(x[:, self.priv_lo:self.priv_hi])
    prop = x[:, self.prop_lo:self.prop_hi]
    h = torch.cat([prop, self.scan_encoder(x[:, self.scan_lo:self.scan_hi]), x.index_select(1, self.extra_idx), z,
                   self.estimator(prop)], dim=-1)
    return self.deterministic_output(self.mlp(h))

  @torch.jit.export
  def reset(self) -> None:
    pass

  def get_dummy_inputs(self) -> tuple[torch.Tensor]:
    return (torch.zeros(1, self.input_size),)

  @property
  def input_names(self) -> list[str]:
    return ["obs"]

  @property
  def output_names(self) -> list[str]:
    return ["actions"]


def teacher_policy(actor: ROAActor, latent: str = "history"):
  """A callable obs -> deterministic actions (for evaluation) using the given latent."""
  def policy(obs: TensorDict) -> torch.Tensor:
    with torch.no_grad():
      return actor.act_inference(obs, latent=latent)
  return policy


# ----------------------------------------------------------------------------------------------
# The algorithm


class ROAPPO(PPO):
  """rsl-rl's PPO with ROA: the regularisation term in the loss and the history-encoder update.

  Args:
    actor: a :class:`ROAActor`; critic, storage: as for PPO.
    roa_cfg: :class:`ROAConfig` or a dict of its keys (``train_cfg["algorithm"]["roa_cfg"]``).
    **ppo_kwargs: everything :class:`rsl_rl.algorithms.PPO` takes.
  """

  def __init__(self, actor: nn.Module, critic: nn.Module, storage: RolloutStorage, roa_cfg: ROAConfig | dict | None = None,
               **ppo_kwargs) -> None:
    if not isinstance(actor, ROAActor):
      raise TypeError(f"ROAPPO needs a ROAActor, got {type(actor).__name__}")
    super().__init__(actor, critic, storage, **ppo_kwargs)
    self.roa_cfg = _resolve_roa_cfg(roa_cfg)
    opt_name = ppo_kwargs.get("optimizer", "adam")
    own = {id(p) for p in actor.history_encoder.parameters()}
    if actor.estimator is not None:
      own |= {id(p) for p in actor.estimator.parameters()}
    # PPO's optimizer without the history encoder and the estimator: their own steps train them
    self.optimizer = resolve_optimizer(opt_name)(
      [p for p in self.actor.parameters() if id(p) not in own] + list(self.critic.parameters()), lr=self.learning_rate)
    self.history_optimizer = torch.optim.Adam(actor.history_encoder.parameters(), lr=self.roa_cfg.adaptation_lr)
    self.estimator_optimizer = (torch.optim.Adam(actor.estimator.parameters(), lr=self.roa_cfg.estimator_lr)
                                if actor.estimator is not None else None)
    self.num_updates = 0  # completed updates: the index of lambda's schedule
    self.roa_stats: dict[str, float] = {}
    self._set_latent_source()

  @property
  def roa_actor(self) -> ROAActor:
    return self._raw_actor

  @property
  def regularization_coef(self) -> float:
    """lambda of the next update."""
    return self.roa_cfg.regularization.value(self.num_updates)

  @property
  def safety_stats(self) -> dict[str, float]:
    """The per-iteration ROA scalars (the runner's loop logs ``alg.safety_stats``)."""
    return self.roa_stats

  def _set_latent_source(self) -> None:
    k = self.roa_cfg.history_rollout_interval
    self.roa_actor.latent_source = "history" if (k > 0 and self.num_updates % k == 0) else "priv"

  def update(self) -> dict[str, float]:
    """PPO's update with lambda * reg in the loss, then the adaptation step; returns the losses."""
    actor = self.roa_actor
    lam = self.regularization_coef
    rollout_latent = actor.latent_source
    actor.regularization_coef = lam
    actor.reset_update_stats()
    # PPO clips the norm of all actor gradients: no stale history-encoder gradients may count
    self.history_optimizer.zero_grad(set_to_none=True)
    try:
      loss_dict = super().update()  # ends with storage.clear(), which only rewinds the write cursor
    finally:
      actor.regularization_coef = 0.0
    stats = actor.pop_update_stats()
    reg = stats.get("roa_regularization")
    k = self.roa_cfg.adaptation_interval
    adapt = self.update_history_encoder() if (k > 0 and self.num_updates % k == 0) else None
    est = self.update_velocity_estimator() if self.estimator_optimizer is not None else None
    self.num_updates += 1
    self._set_latent_source()
    loss_dict.update({"roa_regularization": None, **stats, "roa_adaptation": adapt})  # the gap's key even when no mini-batch ran
    if est is not None:
      loss_dict["velocity_estimator"] = est
    self.roa_stats = {"lambda": lam, "latent_gap": reg, "adaptation_loss": adapt, "estimator_loss": est,
                      "rollout_used_history": float(rollout_latent == "history"), "updates": float(self.num_updates)}
    return loss_dict

  def update_history_encoder(self, obs: TensorDict | None = None, num_epochs: int | None = None,
                             num_mini_batches: int | None = None) -> float:
    """Trains the history encoder on ||sg(z_priv) - z_hist|| over `obs` (default: the last rollout,
    flattened); returns the mean loss. Nothing but the history encoder changes."""
    c = self.roa_cfg
    actor = self.roa_actor
    if obs is None:
      obs = self.storage.observations.flatten(0, 1)
    epochs = num_epochs or c.adaptation_epochs
    mbs = num_mini_batches or c.adaptation_mini_batches
    size = obs.batch_size[0]
    mb = max(size // mbs, 1)
    params = list(actor.history_encoder.parameters())
    max_norm = self.max_grad_norm if c.adaptation_max_grad_norm is None else c.adaptation_max_grad_norm
    total, steps = 0.0, 0
    for _ in range(epochs):
      perm = torch.randperm(size, device=self.device)
      for i in range(min(mbs, size)):
        idx = perm[i * mb:(i + 1) * mb]
        batch = obs[idx]
        with torch.no_grad():
          z_priv = actor.encode_priv(batch)
        loss = adaptation_loss(z_priv, actor.encode_history(batch))
        self.history_optimizer.zero_grad()
        loss.backward()
        if self.is_multi_gpu:
          reduce_gradients_in_buckets(params, self.gpu_world_size, self.grad_reduce_bucket_mb)
        nn.utils.clip_grad_norm_(params, max_norm)
        self.history_optimizer.step()
        total += float(loss.detach())
        steps += 1
    self.history_optimizer.zero_grad(set_to_none=True)
    return total / max(steps, 1)

  def update_velocity_estimator(self, obs: TensorDict | None = None) -> float:
    """EP's estimator step: MSE of the estimate against the true velocity group over `obs` (default: the
    last rollout), num_learning_epochs x num_mini_batches Adam steps (EP: one per PPO mini-batch);
    returns the mean loss. Nothing but the estimator changes."""
    actor = self.roa_actor
    if obs is None:
      obs = self.storage.observations.flatten(0, 1)
    size = obs.batch_size[0]
    mbs = min(self.num_mini_batches, size)
    mb = max(size // mbs, 1)
    params = list(actor.estimator.parameters())
    total, steps = 0.0, 0
    for _ in range(self.num_learning_epochs):
      perm = torch.randperm(size, device=self.device)
      for i in range(mbs):
        batch = obs[perm[i * mb:(i + 1) * mb]]
        loss = (actor.estimate_velocity(batch) - batch[actor.velocity_group]).pow(2).mean()
        self.estimator_optimizer.zero_grad()
        loss.backward()
        if self.is_multi_gpu:
          reduce_gradients_in_buckets(params, self.gpu_world_size, self.grad_reduce_bucket_mb)
        nn.utils.clip_grad_norm_(params, self.max_grad_norm)
        self.estimator_optimizer.step()
        total += float(loss.detach())
        steps += 1
    self.estimator_optimizer.zero_grad(set_to_none=True)
    return total / max(steps, 1)

  def broadcast_parameters(self) -> None:
    super().broadcast_parameters()  # the actor's state dict holds the history encoder too

  # -- persistence ---------------------------------------------------------------------------------
  def save(self) -> dict:
    saved = super().save()
    saved["history_optimizer_state_dict"] = self.history_optimizer.state_dict()
    if self.estimator_optimizer is not None:
      saved["estimator_optimizer_state_dict"] = self.estimator_optimizer.state_dict()
    saved["roa_state"] = {"num_updates": int(self.num_updates)}
    return saved

  def load(self, loaded_dict: dict, load_cfg: dict | None = None, strict: bool = True) -> bool:
    """As PPO.load; ``load_cfg["roa"]`` (default on) also restores the history optimizer and the
    schedule state."""
    if load_cfg is None:
      load_cfg = {"actor": True, "critic": True, "optimizer": True, "iteration": True, "rnd": True, "roa": True}
    resume = super().load(loaded_dict, load_cfg, strict)
    if load_cfg.get("roa"):
      self.history_optimizer.load_state_dict(loaded_dict["history_optimizer_state_dict"])
      if self.estimator_optimizer is not None and "estimator_optimizer_state_dict" in loaded_dict:
        self.estimator_optimizer.load_state_dict(loaded_dict["estimator_optimizer_state_dict"])
      self.num_updates = int(loaded_dict["roa_state"]["num_updates"])
    self._set_latent_source()
    return bool(resume)
