"""Confidence intervals against hand computations."""

import math

import numpy as np
import pytest

from parkoursafe.stats import bootstrap_mean_ci, wilson_interval


def test_wilson_interval_by_hand():
  # 8 of 10, z = 1.96: centre = (0.8 + 1.9208/10)/(1 + 0.38416) ; half = 1.96 sqrt(0.016 + 0.00096)/(1.38416)
  z = 1.959963984540054
  n, p = 10, 0.8
  centre = (p + z * z / (2 * n)) / (1 + z * z / n)
  half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
  rate, lo, hi = wilson_interval(8, 10)
  assert rate == 0.8 and lo == pytest.approx(centre - half) and hi == pytest.approx(centre + half)
  assert lo == pytest.approx(0.4902, abs=1e-4) and hi == pytest.approx(0.9433, abs=1e-4)  # textbook values
  assert wilson_interval(0, 5)[1] == 0.0 and wilson_interval(5, 5)[2] == 1.0
  assert math.isnan(wilson_interval(0, 0)[0])
  with pytest.raises(ValueError):
    wilson_interval(6, 5)


def test_wilson_interval_holds_its_rate_at_every_count():
  # 48 of 48 once gave high = 0.9999999999999999 < rate: the plot's error bar (high - rate) went negative
  for n in range(1, 301):
    for s in range(n + 1):
      rate, lo, hi = wilson_interval(s, n)
      assert 0.0 <= lo <= rate <= hi <= 1.0, (s, n, lo, rate, hi)
  assert wilson_interval(48, 48)[2] == 1.0 and wilson_interval(0, 48)[1] == 0.0


def test_bootstrap_mean_ci():
  x = np.array([1.0, 2.0, 3.0, 4.0])
  m, lo, hi = bootstrap_mean_ci(x, num_resamples=4000, seed=1)
  assert m == 2.5 and 1.0 <= lo < 2.5 < hi <= 4.0
  assert bootstrap_mean_ci([7.0, 7.0]) == (7.0, 7.0, 7.0)
  assert all(math.isnan(v) for v in bootstrap_mean_ci([]))
