"""Reward predictors of the policy selector (paper Sec. III-C, IV-C): MLP and LSTM.

Both map a window of n feature frames (B, n, F) to ONE scalar per sample (B,): the predicted mean of
the next m rewards, in reward units (Eq. 17). Inputs are normalised with per-feature statistics of the
training frames and the target with the training targets' mean/std; both are buffers of the model, so a
saved predictor carries its own normalisation and theta is compared against plain reward units.

  MLP   the n frames concatenated -> 128 -> 64 -> 1 (three linear layers, ReLU, dropout 0.2)
  LSTM  one layer, hidden 64, over the n frames oldest first; dropout 0.2 on the last hidden state -> 1
"""

from __future__ import annotations

import dataclasses

import torch
from torch import nn

from parkoursafe.config import bounded, choice

MODELS = ("mlp", "lstm")


@dataclasses.dataclass(frozen=True)
class PredictorConfig:
  mlp_hidden: tuple[int, int] = bounded((128, 64), 1, 100000)  # paper: hidden sizes 128 and 64
  lstm_hidden: int = bounded(64, 1, 100000)  # paper: hidden size 64
  dropout: float = bounded(0.2, 0.0, 0.99)  # paper: 0.2 for both
  activation: str = choice("relu", ("relu", "elu", "tanh"))


_ACT = {"relu": nn.ReLU, "elu": nn.ELU, "tanh": nn.Tanh}


class RewardPredictor(nn.Module):
  """Base: normalisation buffers and the (B, n, F) -> (B,) contract."""

  def __init__(self, history: int, feature_dim: int):
    super().__init__()
    self.history, self.feature_dim = int(history), int(feature_dim)
    self.register_buffer("in_mean", torch.zeros(feature_dim))
    self.register_buffer("in_std", torch.ones(feature_dim))
    self.register_buffer("target_mean", torch.zeros(()))
    self.register_buffer("target_std", torch.ones(()))

  def set_normalization(self, in_mean, in_std, target_mean: float, target_std: float) -> None:
    self.in_mean.copy_(torch.as_tensor(in_mean, dtype=torch.float32))
    self.in_std.copy_(torch.as_tensor(in_std, dtype=torch.float32).clamp_min(1e-6))
    self.target_mean.fill_(float(target_mean))
    self.target_std.fill_(max(float(target_std), 1e-6))

  def _check(self, x: torch.Tensor) -> None:
    if x.dim() != 3 or x.shape[1] != self.history or x.shape[2] != self.feature_dim:
      raise ValueError(f"expected input (B, {self.history}, {self.feature_dim}), got {tuple(x.shape)}")

  def normalized_output(self, x: torch.Tensor) -> torch.Tensor:
    """(B,) prediction in normalised target units (what the MSE is taken on)."""
    self._check(x)
    return self._core((x - self.in_mean) / self.in_std)

  def forward(self, x: torch.Tensor) -> torch.Tensor:
    """(B,) predicted mean reward of the next m steps, in reward units."""
    return self.normalized_output(x) * self.target_std + self.target_mean

  def _core(self, x: torch.Tensor) -> torch.Tensor:
    raise NotImplementedError


class MLPPredictor(RewardPredictor):
  def __init__(self, history: int, feature_dim: int, cfg: PredictorConfig = PredictorConfig()):
    super().__init__(history, feature_dim)
    h1, h2 = cfg.mlp_hidden
    act = _ACT[cfg.activation]
    self.net = nn.Sequential(nn.Linear(history * feature_dim, h1), act(), nn.Dropout(cfg.dropout),
                             nn.Linear(h1, h2), act(), nn.Dropout(cfg.dropout), nn.Linear(h2, 1))

  def _core(self, x):
    return self.net(x.flatten(1)).squeeze(-1)


class LSTMPredictor(RewardPredictor):
  def __init__(self, history: int, feature_dim: int, cfg: PredictorConfig = PredictorConfig()):
    super().__init__(history, feature_dim)
    self.lstm = nn.LSTM(feature_dim, cfg.lstm_hidden, batch_first=True)
    self.dropout = nn.Dropout(cfg.dropout)
    self.head = nn.Linear(cfg.lstm_hidden, 1)  # ONE output: the paper's code had 100 broadcast against a scalar

  def _core(self, x):
    out, _ = self.lstm(x)
    return self.head(self.dropout(out[:, -1])).squeeze(-1)


def make_predictor(model: str, history: int, feature_dim: int,
                   cfg: PredictorConfig = PredictorConfig()) -> RewardPredictor:
  if model == "mlp":
    return MLPPredictor(history, feature_dim, cfg)
  if model == "lstm":
    return LSTMPredictor(history, feature_dim, cfg)
  raise ValueError(f"unknown predictor model {model!r}; use one of {list(MODELS)}")
