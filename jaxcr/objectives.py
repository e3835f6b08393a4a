"""Tuning objectives: documented functions of the per-round outcomes of a population.

``population_metrics`` turns the outcomes of ``M`` candidate parameter sets x ``V``
variants x ``R`` rounds into the aggregates of eq. (37)-(39) (and ours) per (candidate,
variant); the objectives map those to one loss per candidate (lower is better):

* ``paper_distance``: the distance to the paper's Table 3 numbers, in units of 5 points
  of success rate, 0.05 of axis error and 20 steps, summed over the variants and the
  three numbers (``experiments/sweep_table.py`` scores the variant sweep with it);
* ``planner_loss`` (ours): encircled and collision-free success first, then axis error and
  steps, with weights.

Host-side numpy (the population's outcomes come back from ``engine.run`` as numpy).
"""

from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np


#: Units of ``paper_distance``: (success rate, axis error, steps).
PAPER_SCALE = (0.05, 0.05, 20.0)
#: ``paper_distance``'s penalty for a variant with no successful round (no means).
NO_SUCCESS_PENALTY = 100.0


class PopulationMetrics(NamedTuple):
    """Aggregates per (candidate, variant), each ``(M, V)``.

    Attributes:
      success_rate: eq. (37). collision_free_rate, encircled_rate: ours.
      axis_error, steps: means over successful rounds (eq. 38-39; NaN without any).
      max_dq: the largest single-step ``max |delta q|`` over the rounds (rad).
    """

    success_rate: np.ndarray
    collision_free_rate: np.ndarray
    encircled_rate: np.ndarray
    axis_error: np.ndarray
    steps: np.ndarray
    max_dq: np.ndarray


def population_metrics(success, collided, encircled, axis_error, steps,
                       max_dq) -> PopulationMetrics:
    """Aggregates of per-round outcome arrays of shape ``(M, V, R)`` (``encircled``: the
    planner's outcome, ``metrics.encircled``, not decided again here)."""
    ok = np.asarray(success, bool)
    collided = np.asarray(collided, bool)
    n_ok = ok.sum(-1)

    def over_successes(x):
        x = np.asarray(x, np.float64)
        total = np.where(ok, x, 0.0).sum(-1)
        return np.where(n_ok > 0, total / np.maximum(n_ok, 1), np.nan)

    return PopulationMetrics(
        success_rate=ok.mean(-1), collision_free_rate=(ok & ~collided).mean(-1),
        encircled_rate=np.asarray(encircled, bool).mean(-1), axis_error=over_successes(axis_error),
        steps=over_successes(steps), max_dq=np.asarray(max_dq, np.float64).max(-1))


def paper_distance(m: PopulationMetrics, paper: np.ndarray,
                   scale: Sequence[float] = PAPER_SCALE) -> np.ndarray:
    """``(M,)`` sum over variants of ``|d success| / 0.05 + |d axis error| / 0.05 +
    |d steps| / 20``; ``paper`` is ``(V, 3)`` (success rate, axis error, steps), a NaN
    entry drops that term; a variant without successes costs ``NO_SUCCESS_PENALTY`` per
    missing mean."""
    ours = np.stack([m.success_rate, m.axis_error, m.steps], -1)  # (M, V, 3)
    paper = np.asarray(paper, np.float64)[None]
    d = np.abs(ours - paper) / np.asarray(scale, np.float64)
    d = np.where(np.isnan(paper), 0.0, np.where(np.isnan(ours), NO_SUCCESS_PENALTY, d))
    return d.sum((-1, -2))


class PlannerWeights(NamedTuple):
    """Weights of ``planner_loss`` (ours; see its docstring)."""

    encircled: float = 1.0
    collision_free: float = 0.5
    axis_error: float = 0.1
    steps: float = 0.1
    steps_scale: float = 100.0


def planner_loss(m: PopulationMetrics, w: PlannerWeights = PlannerWeights(),
                 max_steps: int = 500) -> np.ndarray:
    """``(M,)`` mean over variants of ``w.encircled (1 - encircled rate) + w.collision_free (1 -
    collision-free rate) + w.axis_error * axis error + w.steps * steps / w.steps_scale``;
    a variant without successes counts axis error 2 (the largest possible for unit
    normals) and ``max_steps`` steps."""
    err = np.where(np.isnan(m.axis_error), 2.0, m.axis_error)
    steps = np.where(np.isnan(m.steps), float(max_steps), m.steps)
    loss = (w.encircled * (1 - m.encircled_rate) + w.collision_free * (1 - m.collision_free_rate)
            + w.axis_error * err + w.steps * steps / w.steps_scale)
    return loss.mean(-1)


def paper_row_distance(ours: Sequence[float], paper: Sequence[float]) -> float:
    """``paper_distance`` of one variant's (success rate, axis error, steps)."""
    total = 0.0
    for o, p, s in zip(ours, paper, PAPER_SCALE):
        if p is None or (isinstance(p, float) and math.isnan(p)):
            continue
        total += NO_SUCCESS_PENALTY if (o is None or math.isnan(o)) else abs(o - p) / s
    return total
