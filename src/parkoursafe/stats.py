"""Rates and times with 95 % confidence intervals (Wilson for rates, bootstrap for means); any layer may use it."""

from __future__ import annotations

import math

import numpy as np


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float, float]:
  """(rate, low, high): the Wilson score interval of a binomial rate; (nan, 0, 1) for n = 0."""
  if successes < 0 or successes > n:
    raise ValueError(f"successes must be in [0, n], got {successes} of {n}")
  if n == 0:
    return float("nan"), 0.0, 1.0
  p = successes / n
  denom = 1.0 + z * z / n
  centre = (p + z * z / (2 * n)) / denom
  half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
  # the rate itself lies inside the interval in exact arithmetic; rounding can put a bound past it (48 of 48:
  # high = 0.9999999999999999), which error bars drawn as rate - low and high - rate turn negative
  return p, min(p, max(0.0, centre - half)), max(p, min(1.0, centre + half))


def bootstrap_mean_ci(values, num_resamples: int = 2000, level: float = 0.95, seed: int = 0) -> tuple[float, float, float]:
  """(mean, low, high): percentile bootstrap interval of the mean; nan for no values."""
  x = np.asarray(values, dtype=np.float64)
  if x.size == 0:
    return float("nan"), float("nan"), float("nan")
  rng = np.random.default_rng(seed)
  means = x[rng.integers(0, x.size, (num_resamples, x.size))].mean(axis=1)
  alpha = (1.0 - level) / 2.0
  return float(x.mean()), float(np.quantile(means, alpha)), float(np.quantile(means, 1.0 - alpha))
