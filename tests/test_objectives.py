"""jaxcr.objectives: the tuner's losses on the one aggregation (jaxcr.aggregate)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from jaxcr import objectives
from jaxcr import tune


def test_objectives_by_hand():
    ok = np.array([[[True, True, False, True]]])  # (M=1, V=1, R=4)
    m = objectives.population_metrics(
        ok, np.array([[[False, True, False, False]]]), np.array([[[True, False, False, False]]]),
        np.array([[[0.1, 0.2, 9.0, 0.3]]]), np.array([[[10, 20, 500, 30]]]), np.zeros((1, 1, 4)))
    assert m.success_rate[0, 0] == 0.75 and m.collision_free_rate[0, 0] == 0.5
    assert m.encircled_rate[0, 0] == 0.25  # the planner's outcome, counted as it is
    np.testing.assert_allclose([m.axis_error[0, 0], m.steps[0, 0]], [0.2, 20.0])
    d = objectives.paper_distance(m, np.array([[0.70, 0.25, 25.0]]))
    np.testing.assert_allclose(d, [0.05 / 0.05 + 0.05 / 0.05 + 5 / 20])
    loss = objectives.planner_loss(m, objectives.PlannerWeights())
    np.testing.assert_allclose(loss, [0.75 + 0.5 * 0.5 + 0.1 * 0.2 + 0.1 * 0.2])


def test_paper_row_distance_is_paper_distance_of_one_row():
    ours, paper = (0.9, 0.2, 100.0), (0.978, 0.16, 113.0)
    expected = abs(0.9 - 0.978) / 0.05 + abs(0.2 - 0.16) / 0.05 + abs(100 - 113) / 20
    assert math.isclose(objectives.paper_row_distance(ours, paper), expected, rel_tol=1e-12)
    # a number the paper does not give drops its term; a missing mean of ours is penalised
    assert math.isclose(objectives.paper_row_distance(ours, (0.978, None, 113.0)),
                        abs(0.9 - 0.978) / 0.05 + 13 / 20, rel_tol=1e-12)
    assert objectives.paper_row_distance((0.5, math.nan, math.nan), (0.5, 0.2, 100.0)) == (
        2 * objectives.NO_SUCCESS_PENALTY)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 1), st.floats(0, 2), st.floats(1, 500)), min_size=1,
                max_size=4))
def test_paper_distance_sums_the_rows(rows):
    paper = [(0.978, 0.16, 113.16)] * len(rows)
    m = objectives.PopulationMetrics(*(np.array([[r[k] for r in rows]]) if k is not None
                                       else np.zeros((1, len(rows)))
                                       for k in (0, None, None, 1, 2, None)))
    whole = objectives.paper_distance(m, paper)[0]
    assert math.isclose(whole, sum(objectives.paper_row_distance(r, p)
                                   for r, p in zip(rows, paper)), rel_tol=1e-9, abs_tol=1e-12)


def test_tune_weights_are_the_planner_weights():
    """The ``tune.weights`` section is made from ``PlannerWeights``: same names, defaults."""
    assert tune.Weights().model_dump() == objectives.PlannerWeights()._asdict()
