"""The ``train:`` block of a training YAML, checked on load against the keys rsl-rl 5.5.1 accepts.

The block stays the plain dict rsl-rl's OnPolicyRunner takes (the runners pass it on as given, so
checking changes no behaviour), but a typo (``learning_rte``), a wrong type or a bad value
(``num_steps_per_env: 0``) fails on load naming the file and the dotted key, instead of surfacing as
a raw TypeError from inside rsl-rl when the runner is built.

The dataclasses mirror rsl-rl 5.5.1's code: ``OnPolicyRunner`` and ``Logger`` read the runner keys;
``PPO.__init__`` takes the algorithm keys; ``MLPModel`` / ``RNNModel`` / ``CNNModel`` the model keys;
``GaussianDistribution`` / ``HeteroscedasticGaussianDistribution`` / ``BetaDistribution`` the
``distribution_cfg`` keys. Our own algorithms add theirs: ``PPOLagrangian`` (``safety_cfg``, typed by
PPOLagrangianConfig), ``ROAPPO`` (``roa_cfg``: ROAConfig). A block naming any other class (ROAActor,
a user's model) is checked against that class's constructor: unknown keys fail.
"""

from __future__ import annotations

import dataclasses
import inspect
from typing import Any

from parkoursafe.config import ConfigError, bounded, choice

ACTIVATIONS = ("elu", "selu", "relu", "crelu", "lrelu", "tanh", "sigmoid", "softplus", "gelu", "swish", "mish",
               "identity")  # rsl_rl.utils.resolve_nn_activation


def _checked(check) -> Any:
  """A free-form (dict) field whose contents ``check(value, source, key)`` validates."""
  return dataclasses.field(default=None, metadata={"check": check})


# -- distributions (rsl_rl.modules.distribution) ------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class GaussianDistributionConfig:
  class_name: str = "GaussianDistribution"
  init_std: float = bounded(1.0, 0.0, None)
  std_range: tuple[float, float] = bounded((1e-6, 1e6), 0.0, None)
  std_type: str = choice("scalar", ("scalar", "log"))
  learn_std: bool = True


@dataclasses.dataclass(frozen=True)
class HeteroscedasticGaussianDistributionConfig:
  class_name: str = "HeteroscedasticGaussianDistribution"
  init_std: float = bounded(1.0, 0.0, None)
  std_range: tuple[float, float] = bounded((1e-6, 1e6), 0.0, None)
  std_type: str = choice("scalar", ("scalar", "log"))


@dataclasses.dataclass(frozen=True)
class BetaDistributionConfig:
  class_name: str = "BetaDistribution"
  action_range: tuple[float, float] = (-1.0, 1.0)


DISTRIBUTIONS = {"GaussianDistribution": GaussianDistributionConfig,
                 "HeteroscedasticGaussianDistribution": HeteroscedasticGaussianDistributionConfig,
                 "BetaDistribution": BetaDistributionConfig}


def check_distribution(value, source: str, key: str) -> None:
  check_block(value, DISTRIBUTIONS, source, key, "GaussianDistribution", skip=("output_dim",))


# -- models (rsl_rl.models) ---------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class MLPModelConfig:
  class_name: str = "MLPModel"
  hidden_dims: tuple[int, ...] = bounded((256, 256, 256), -1, None)  # -1: the input's size (rsl-rl MLP)
  activation: str = choice("elu", ACTIVATIONS)
  obs_normalization: bool = False
  distribution_cfg: dict[str, Any] | None = _checked(check_distribution)


@dataclasses.dataclass(frozen=True)
class RNNModelConfig(MLPModelConfig):
  class_name: str = "RNNModel"
  rnn_type: str = choice("lstm", ("lstm", "gru"))
  rnn_hidden_dim: int = bounded(256, 1, None)
  rnn_num_layers: int = bounded(1, 1, None)


@dataclasses.dataclass(frozen=True)
class CNNModelConfig(MLPModelConfig):
  class_name: str = "CNNModel"
  cnn_cfg: dict[str, Any] | None = None
  cnns: Any = None  # set by PPO for a critic sharing the actor's CNNs


# ROAActor (rl/algorithms/roa.py, still growing keys) is checked against its constructor's signature
MODELS = {"MLPModel": MLPModelConfig, "RNNModel": RNNModelConfig, "CNNModel": CNNModelConfig}


def check_model(value, source: str, key: str) -> None:
  check_block(value, MODELS, source, key, None, skip=("obs", "obs_groups", "obs_set", "output_dim"))


# -- algorithms (rsl_rl.algorithms.PPO and ours) ------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class PPOConfig:
  class_name: str = "PPO"
  num_learning_epochs: int = bounded(5, 1, None)
  num_mini_batches: int = bounded(4, 1, None)
  clip_param: float = bounded(0.2, 0.0, None)
  gamma: float = bounded(0.99, 0.0, 1.0)
  lam: float = bounded(0.95, 0.0, 1.0)
  value_loss_coef: float = bounded(1.0, 0.0, None)
  entropy_coef: float = bounded(0.01, None, None)
  learning_rate: float = bounded(0.001, 0.0, None)
  max_grad_norm: float = bounded(1.0, 0.0, None)
  optimizer: str = choice("adam", ("adam", "adamw", "sgd", "rmsprop"))
  use_clipped_value_loss: bool = True
  schedule: str = choice("adaptive", ("adaptive", "fixed"))
  desired_kl: float = bounded(0.01, 0.0, None)
  normalize_advantage_per_mini_batch: bool = False
  use_mixed_precision: bool = False
  rnd_cfg: dict[str, Any] | None = None
  symmetry_cfg: dict[str, Any] | None = None
  grad_reduce_bucket_mb: float = bounded(25.0, 0.0, None)


def _safety_cfg_check(value, source: str, key: str) -> None:
  from parkoursafe.rl.algorithms.ppo_lagrangian import PPOLagrangianConfig

  _typed(PPOLagrangianConfig, value, source, key)


def _roa_cfg_check(value, source: str, key: str) -> None:
  from parkoursafe.rl.algorithms.roa import ROAConfig

  _typed(ROAConfig, value, source, key)


@dataclasses.dataclass(frozen=True)
class PPOLagrangianAlgorithmConfig(PPOConfig):
  class_name: str = "parkoursafe.rl.algorithms.ppo_lagrangian:PPOLagrangian"
  safety_cfg: dict[str, Any] | None = _checked(_safety_cfg_check)


@dataclasses.dataclass(frozen=True)
class ROAPPOAlgorithmConfig(PPOConfig):
  class_name: str = "parkoursafe.rl.algorithms.roa:ROAPPO"
  roa_cfg: dict[str, Any] | None = _checked(_roa_cfg_check)


ALGORITHMS = {"PPO": PPOConfig, "parkoursafe.rl.algorithms.ppo_lagrangian:PPOLagrangian": PPOLagrangianAlgorithmConfig,
              "parkoursafe.rl.algorithms.roa:ROAPPO": ROAPPOAlgorithmConfig}


def check_algorithm(value, source: str, key: str) -> None:
  check_block(value, ALGORITHMS, source, key, "parkoursafe.rl.algorithms.ppo_lagrangian:PPOLagrangian",
              skip=("actor", "critic", "cost_critic", "storage", "device", "multi_gpu_cfg"))


# -- the runner (rsl_rl.runners.OnPolicyRunner, rsl_rl.utils.logger.Logger, PPOLagrangianRunner) ------
@dataclasses.dataclass(frozen=True)
class TrainConfig:
  num_steps_per_env: int = bounded(24, 1, None)  # required: rollout steps per env and iteration
  save_interval: int = bounded(50, 1, None)
  obs_groups: dict[str, list[str]] = dataclasses.field(default_factory=dict)
  actor: dict[str, Any] = _checked(check_model)
  critic: dict[str, Any] = _checked(check_model)
  cost_critic: dict[str, Any] | None = _checked(check_model)  # PPO-Lagrangian: default a copy of critic
  algorithm: dict[str, Any] = _checked(check_algorithm)
  check_for_nan: bool = True
  torch_compile_mode: str | None = None
  logger: Any = "tensorboard"  # "tensorboard" | "wandb" | "neptune" | {class_name: ..., ...}
  run_name: str | None = None
  wandb_project: str | None = None
  neptune_project: str | None = None
  # parkoursafe runner keys (rl/runners/runner.py)
  seed: int | None = None
  print_progress: bool = True
  export_formats: list[str] = dataclasses.field(default_factory=lambda: ["jit"])

  def __post_init__(self):
    bad = [f for f in self.export_formats if f not in ("jit", "onnx")]
    if bad:
      raise ValueError(f"export_formats: unknown format(s) {bad}; use 'jit' and/or 'onnx'")


REQUIRED_TRAIN_KEYS = ("num_steps_per_env", "actor", "critic")


def check_train(value, source: str, key: str) -> None:
  """The check of a ``train:`` field (metadata ``{"check": check_train}``)."""
  if not isinstance(value, dict):
    raise ConfigError(source, key, f"expected a mapping, got {type(value).__name__}")
  for k in REQUIRED_TRAIN_KEYS:
    if k not in value:
      raise ConfigError(source, f"{key}.{k}", "required key is missing (rsl-rl reads it)")
  _typed(TrainConfig, value, source, key)


def train_field() -> Any:
  """The ``train:`` field of a training config: a dict for rsl-rl, checked by :func:`check_train`."""
  return dataclasses.field(default_factory=dict, metadata={"check": check_train})


# -- helpers ------------------------------------------------------------------------------------------
def _typed(cls, value, source: str, key: str) -> None:
  """Checks ``value`` against dataclass ``cls`` (keys, types, ranges), errors under ``key``."""
  if not isinstance(value, dict):
    raise ConfigError(source, key, f"expected a mapping for {cls.__name__}, got {type(value).__name__}")
  from parkoursafe.config import _from_dict

  _from_dict(cls, value, source, key + ".")


def current_class_name(name: str) -> str:
  """``name`` with a module of parkoursafe.rl's flat layout (``parkoursafe.rl.roa:ROAPPO``, as older configs
  and checkpoints write it) spelled by its new home (``parkoursafe.rl.algorithms.roa:ROAPPO``)."""
  from parkoursafe.rl import MOVED

  module, sep, attr = name.partition(":")
  parent, _, leaf = module.rpartition(".")
  if parent == "parkoursafe.rl" and leaf in MOVED:
    return f"{parent}.{MOVED[leaf]}.{leaf}{sep}{attr}"
  return name


def check_block(value, registry: dict, source: str, key: str, default: str | None, skip: tuple[str, ...]) -> None:
  """A ``{class_name: ..., **kwargs}`` block: checked by the registry's dataclass for its class, else
  against the class's constructor (after it imports); ``skip``: the arguments rsl-rl passes itself."""
  if not isinstance(value, dict):
    raise ConfigError(source, key, f"expected a mapping with a class_name, got {type(value).__name__}")
  name = value.get("class_name", default)
  if name is None:
    raise ConfigError(source, f"{key}.class_name", "required key is missing")
  if not isinstance(name, str):
    raise ConfigError(source, f"{key}.class_name", f"expected a string, got {name!r}")
  params = _constructor_params(name, source, key)
  cls = registry.get(current_class_name(name))
  if cls is not None:
    # a key the class itself has gained since this mirror was written is its own code's to check
    mirrored = {f.name for f in dataclasses.fields(cls)}
    _typed(cls, {k: v for k, v in value.items() if k in mirrored or k not in params}, source, key)
    return
  if isinstance(params, _AnyName):
    return  # takes anything: its own code checks
  known = sorted(set(params) - set(skip) - {"self"})
  for k in value:
    if k != "class_name" and k not in known:
      raise ConfigError(source, f"{key}.{k}", f"unknown key for {name}; known keys: {known}")


def _constructor_params(name: str, source: str, key: str) -> set[str]:
  """The explicit keyword arguments of the class ``class_name`` names (as rsl-rl resolves it); every
  name if its constructor takes **kwargs it does not hand to a mirrored parent (then its code checks)."""
  from rsl_rl.utils import resolve_callable

  try:
    target = resolve_callable(name)
  except Exception as e:  # noqa: BLE001 -- any import failure is a bad class_name
    raise ConfigError(source, f"{key}.class_name", f"cannot resolve {name!r} ({type(e).__name__}: {e})") from None
  params = inspect.signature(target).parameters
  explicit = {n for n, p in params.items() if p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)}
  if any(p.kind is p.VAR_KEYWORD for p in params.values()) and current_class_name(name) not in ALGORITHMS:
    return _AnyName()
  return explicit


class _AnyName(set):
  """Every name is a member: a constructor taking **kwargs accepts any key."""

  def __contains__(self, item) -> bool:
    return True


def check_train_dict(train: dict, source: str = "train_cfg") -> None:
  """The same check for a train dict built in code (tests, notebooks)."""
  check_train(train, source, "train")
