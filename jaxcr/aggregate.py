"""The Monte Carlo aggregates of per-round outcomes (eq. 37-39), on host arrays.

``aggregate`` is the one reduction of a set of plans' outcomes to the numbers a study
reports: the success rate of eq. (37), the means over successful rounds of eq. (38)-(39)
and ours (collision-free and encircled rates, the largest step). Both the run summary
(``results.summarize``, one variant's rounds: arrays ``(R,)``) and the tuner's
objectives (``objectives.population_metrics``, a population: ``(M, V, R)``) call it, so
a number in ``summary.csv`` and the same number in a tuning history are one formula.
The intervals (``wilson_interval``, ``mean_interval``) are the summary's 95 % bounds.

Plain numpy; no jax.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


class Aggregates(NamedTuple):
    """The aggregates over the last (round) axis; each has the leading shape of the input.

    Attributes:
      success_rate: ``xi_sr`` of eq. (37): the fraction of rounds the stop test stopped.
      collision_free_rate: the fraction that succeeded with the swept path clear (ours).
      encircled_rate: the fraction ``metrics.encircled`` (ours).
      axis_error: eq. (38): the mean ``xi_err,ave`` over successful rounds (NaN without any).
      steps: eq. (39): the mean step count over successful rounds (NaN without any).
      max_dq: the largest single-step ``max |delta q|`` over the rounds (rad; NaN for none).
    """

    success_rate: np.ndarray
    collision_free_rate: np.ndarray
    encircled_rate: np.ndarray
    axis_error: np.ndarray
    steps: np.ndarray
    max_dq: np.ndarray


def mean_over_successes(values, success) -> np.ndarray:
    """Eq. (38)/(39): the mean of ``values`` over the successful rounds along the last
    axis (NaN where there is none), row by row as numpy's ``mean`` of the selected values
    (so a one-variant summary and the same row of a population are the same float)."""
    v, ok = np.broadcast_arrays(np.asarray(values, np.float64), np.asarray(success, bool))
    rows = zip(v.reshape(-1, v.shape[-1]), ok.reshape(-1, ok.shape[-1]))
    means = [x[m].mean() if m.any() else np.nan for x, m in rows]
    return np.asarray(means, np.float64).reshape(v.shape[:-1])


def aggregate(success, collided, encircled, axis_error, steps, max_dq) -> Aggregates:
    """``Aggregates`` of per-round outcome arrays of one shape ``(..., R)``
    (``encircled``: the planner's outcome, ``metrics.encircled``, not decided again)."""
    ok = np.asarray(success, bool)
    collided = np.asarray(collided, bool)
    n = ok.shape[-1]
    rate = lambda flags: flags.mean(-1) if n else np.full(flags.shape[:-1], np.nan)  # noqa: E731
    max_dq = np.asarray(max_dq, np.float64)
    return Aggregates(
        success_rate=rate(ok), collision_free_rate=rate(ok & ~collided),
        encircled_rate=rate(np.asarray(encircled, bool)),
        axis_error=mean_over_successes(axis_error, ok), steps=mean_over_successes(steps, ok),
        max_dq=max_dq.max(-1) if n else np.full(max_dq.shape[:-1], np.nan))


def rate(flags) -> float:
    """The fraction of true ``flags`` (NaN for none)."""
    f = np.asarray(flags, bool)
    return float(f.mean()) if f.size else float("nan")


def wilson_interval(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a proportion ``k / n`` (``(nan, nan)`` for n = 0)."""
    if n <= 0:
        return float("nan"), float("nan")
    p = k / n
    denom = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, mid - half), min(1.0, mid + half)


def mean_interval(values) -> tuple[float, float, int]:
    """``(mean, 1.96 std / sqrt(n), n)`` of the finite values (half-width nan for n < 2)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return float("nan"), float("nan"), 0
    half = 1.96 * float(np.std(v, ddof=1)) / math.sqrt(v.size) if v.size > 1 else float("nan")
    return float(v.mean()), half, int(v.size)
