# SPDX-License-Identifier: MIT
"""The run metrics, computed as the C++ tools compute them (tools/analysis/include/lucid/
analysis/run_stats.hpp): RMS over a scoring window, the transparency ratio, nearest-rank
percentiles. tests/tools/python_metrics_test.sh checks these against `lucid metrics` on one log.
"""
from __future__ import annotations

import math

import numpy as np

WINDOW_EPS_S = 1e-9  # slack at the window start: sample times are seq x period, rounded


def in_window(t_s, from_s):
    """Samples at or after the window start are scored."""
    return np.asarray(t_s) >= from_s - WINDOW_EPS_S


def rms(x):
    """Root mean square; NaN for no values, and NaN when a value is not finite (as RunStats:
    a run with a NaN must not look better than it was)."""
    x = np.asarray(x, dtype=float)
    if x.size == 0 or not np.all(np.isfinite(x)):
        return float("nan")
    return float(math.sqrt(float(np.sum(x * x)) / x.size))


def max_abs(x):
    """Largest |x|; 0 for no values, infinity when a value is not finite."""
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return 0.0
    return float("inf") if not np.all(np.isfinite(x)) else float(np.max(np.abs(x)))


def transparency_ratio(rms_controlled_n, rms_passive_n):
    """RMS f_i with the controller over RMS f_i with the robot passive; NaN when the passive
    RMS is not a positive finite number."""
    if not (rms_passive_n > 0) or not math.isfinite(rms_passive_n):
        return float("nan")
    return rms_controlled_n / rms_passive_n


def percentile(values, p):
    """Nearest-rank percentile: the smallest value with at least p % of the values at or below it."""
    v = np.sort(np.asarray(values, dtype=float))
    if v.size == 0:
        return float("nan")
    rank = math.ceil(min(max(p, 0.0), 100.0) / 100.0 * v.size)
    return float(v[min(max(rank, 1) - 1, v.size - 1)])
