"""jaxcr.aggregate: the one reduction of per-round outcomes (eq. 37-39)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from jaxcr import aggregate, objectives, results


def test_aggregates_eq37_39_by_hand():
    success = np.array([1, 0, 1, 1], bool)
    a = aggregate.aggregate(success, [False, False, True, False], [True, False, False, True],
                            [0.1, 9.0, 0.3, 0.2], [10, 999, 20, 30], [0.01, 0.03, 0.02, 0.0])
    assert a.success_rate == 0.75 and a.collision_free_rate == 0.5 and a.encircled_rate == 0.5
    assert a.axis_error == pytest.approx(0.2) and a.steps == 20 and a.max_dq == 0.03
    assert np.isnan(aggregate.mean_over_successes([1, 2], [False, False]))
    # Wilson interval, textbook values (k = 0 of 16; 98 of 100)
    assert aggregate.wilson_interval(0, 16) == pytest.approx((0.0, 0.19361), abs=1e-5)
    assert aggregate.wilson_interval(98, 100) == pytest.approx((0.92999, 0.99450), abs=1e-5)


@settings(max_examples=30, deadline=None)
@given(hnp.arrays(bool, (2, 3, 7)), hnp.arrays(bool, (2, 3, 7)), hnp.arrays(bool, (2, 3, 7)),
       hnp.arrays(np.float64, (2, 3, 7), elements=st.floats(0, 2)))
def test_batched_aggregate_is_the_per_row_aggregate(ok, collided, enc, err):
    """A population ``(M, V, R)`` reduces exactly as each of its rows alone."""
    steps, dq = err * 100, err / 10
    whole = aggregate.aggregate(ok, collided, enc, err, steps, dq)
    for m in range(2):
        for v in range(3):
            one = aggregate.aggregate(ok[m, v], collided[m, v], enc[m, v], err[m, v],
                                      steps[m, v], dq[m, v])
            for name, x in one._asdict().items():
                np.testing.assert_array_equal(getattr(whole, name)[m, v], x)


def test_summary_and_objectives_share_the_aggregation():
    """The run summary of some rows and the tuner's metrics of the same outcomes are the
    same numbers (one formula: ``aggregate.aggregate``)."""
    rng = np.random.default_rng(0)
    n = 50
    ok, col, enc = (rng.random(n) < p for p in (0.8, 0.3, 0.6))
    err, steps, dq = rng.random(n), rng.integers(1, 500, n), rng.random(n) * 0.03
    runs = pd.DataFrame({
        "variant": "v", "success": ok, "collided": col, "collision_free": ok & ~col,
        "encircled": enc, "axis_error": err, "steps": steps, "max_dq": dq,
        "enclosed": ok, "final_gap": err, "r_tar": 0.12, "start_clearance": 0.01,
        "axial_escape": False, "rejected_draws": 0, "min_clearance": 0.0})
    row = results.summarize(runs, ["v"]).iloc[0]
    m = objectives.population_metrics(*(x[None, None] for x in (ok, col, enc, err, steps, dq)))
    for key, metric in (("success_rate", "success_rate"), ("encircled_rate", "encircled_rate"),
                        ("collision_free_rate", "collision_free_rate"),
                        ("axis_error", "axis_error"), ("steps", "steps"), ("max_step", "max_dq")):
        assert row[key] == getattr(m, metric)[0, 0], key
