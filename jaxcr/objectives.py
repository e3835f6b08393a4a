"""Tuning objectives: documented functions of the per-round outcomes of a population.

``population_metrics`` turns the outcomes of ``M`` candidate parameter sets x ``V``
variants x ``R`` rounds into the aggregates of eq. (37)-(39) (and ours) per (candidate,
variant) -- ``jaxcr.aggregate``, the reduction the run summary uses too; the objectives
map those to one loss per candidate (lower is better):

* ``paper_distance``: the distance to the paper's Table 3 numbers, in units of 5 points
  of success rate, 0.05 of axis error and 20 steps, summed over the variants and the
  three numbers (``experiments/sweep_table.py`` scores the variant sweep with it);
* ``planner_loss`` (ours): encircled and collision-free success first, then axis error and
  steps, with weights.

Host-side numpy (the population's outcomes come back from ``engine.run`` as numpy).
"""

from __future__ import annotations

from typing import NamedTuple, Sequence

import numpy as np

from jaxcr import aggregate


#: Units of ``paper_distance``: (success rate, axis error, steps).
PAPER_SCALE = (0.05, 0.05, 20.0)
#: ``paper_distance``'s penalty for a variant with no successful round (no means).
NO_SUCCESS_PENALTY = 100.0


#: Aggregates per (candidate, variant), each ``(M, V)`` (``aggregate.Aggregates``).
PopulationMetrics = aggregate.Aggregates


def population_metrics(success, collided, encircled, axis_error, steps,
                       max_dq) -> PopulationMetrics:
    """``aggregate.aggregate`` of per-round outcome arrays of shape ``(M, V, R)``: the
    same reduction as the run summary's."""
    return aggregate.aggregate(success, collided, encircled, axis_error, steps, max_dq)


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


def paper_row_distance(ours: Sequence[float | None], paper: Sequence[float | None]) -> float:
    """``paper_distance`` of one variant's (success rate, axis error, steps); ``None``
    stands for NaN (a missing mean or a number the paper does not give)."""
    o = np.array([np.nan if x is None else x for x in ours], np.float64)
    m = PopulationMetrics(*(np.array([[x]]) for x in (o[0], 0.0, 0.0, o[1], o[2], 0.0)))
    return float(paper_distance(m, [[np.nan if x is None else x for x in paper]])[0])
