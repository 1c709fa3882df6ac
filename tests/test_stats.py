"""Confidence intervals reported with every success rate, against hand-computed values."""

import numpy as np
import pytest

from experiments.common import aggregate, t_interval
from leafjax.evaluate import summarise, wilson_interval


def test_wilson_interval_hand_values():
    # 5/10: centre 0.5, half-width 1.96 * sqrt(.025 + 3.8416/400) / (1 + .38416) = 0.26341
    np.testing.assert_allclose(wilson_interval(5, 10), (0.23659, 0.76341), atol=1e-5)
    # 0/200: upper bound z^2 / (n + z^2) = 3.8416 / 203.8416
    np.testing.assert_allclose(wilson_interval(0, 200), (0.0, 3.8416 / 203.8416), atol=1e-6)
    lo, hi = wilson_interval(200, 200)
    assert hi == 1.0 and lo == pytest.approx(200 / 203.8416, abs=1e-6)


def test_t_interval_hand_values():
    # mean .8, sd (ddof 1) .1, n 3: half = t(.975, 2) * .1 / sqrt(3) = 4.302653 * .057735 = .248414
    np.testing.assert_allclose(t_interval([0.7, 0.8, 0.9]), (0.551586, 1.0), atol=1e-5)
    np.testing.assert_allclose(t_interval([0.5, 0.5]), (0.5, 0.5))


def test_aggregate_pools_episodes_and_averages_seeds():
    runs = [summarise(np.array([1, 1, 0, 0])), summarise(np.array([1, 1, 1, 1]))]
    agg = aggregate(runs)
    assert agg["mean"] == 0.75 and agg["per_seed"] == [0.5, 1.0] and agg["seeds"] == 2
    np.testing.assert_allclose(agg["pooled_ci95"], np.round(wilson_interval(6, 8), 4))


def test_summarise_counts():
    out = summarise(np.array([True, False, True]))
    assert out["episodes"] == 3 and out["successes"] == 2 and out["success_rate"] == pytest.approx(2 / 3)
