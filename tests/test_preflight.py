"""``jaxcr.preflight`` in-process: the estimate and the memory budget, and the first-step
check through the planner's own physics (``planner.physics``), paper fields and caging
objective alike."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxcr import caging, fields, planner, preflight, presets, results, scenarios
from jaxcr import config as cfg

Q_SPAN = 2 * math.pi / 3  # 2 q_max of the paper's robot


def resolved(rounds: int = 4, variants=({"name": "a"},), **top) -> cfg.Resolved:
    """A resolved config built as the CLI builds one (validate, then resolve)."""
    data = {"name": "preflight", "rounds": rounds, "variants": [dict(v) for v in variants]}
    data.update(top)
    return cfg.resolve(cfg.validate_data(data))


def refusal(res: cfg.Resolved, check=preflight.check_first_step) -> cfg.ConfigError:
    with pytest.raises(cfg.ConfigError) as info:
        check(res)
    assert "\n" not in str(info.value)
    return info.value


# ----------------------------------------------------------------- estimate and budget


def test_estimate_counts_rows_steps_and_memory():
    res = resolved(rounds=6, chunk_size=4, options={"max_steps": 50},
                   variants=[{"name": "a"}, {"name": "b", "options": {"max_steps": 20}}])
    est = preflight.estimate(res)
    assert est.rows == 12
    assert est.max_plan_steps == 6 * 51 + 6 * 21  # every plan to max_steps, + the stop step
    assert est.seconds == est.max_plan_steps / preflight.REFERENCE_RATE
    n_seg = res.robot.n_segments
    assert est.memory_bytes == (12 * results.row_bytes(n_seg) * preflight.JOIN_COPIES
                                + 4 * 2 * preflight.LANE_BYTES)
    assert est.first_steps is None
    assert "12 rows" in est.describe()


def test_check_budget_refuses_above_memory_gib_naming_the_field():
    res = resolved(rounds=100, limits={"memory_gib": 1e-4})
    err = refusal(res, preflight.check_budget)
    assert err.path == "rounds"
    assert "limits.memory_gib = 0.0001 GiB" in err.message
    assert "100 rounds x 1 variants" in err.message
    # a fixed-target scenario has no rounds to lower: the scenario is the field
    err = refusal(resolved(rounds=None, scenario={"kind": "table2"},
                           limits={"memory_gib": 1e-7}), preflight.check_budget)
    assert err.path == "scenario"
    # within the limit: the estimate
    assert preflight.check_budget(resolved(rounds=100)).rows == 100


# ----------------------------------------------------------------- the first step


def test_huge_dt_is_refused_for_paper_best_naming_the_dt_field():
    err = refusal(resolved(params={"dt": 1e3}))
    assert err.path == "params.dt"
    assert err.message.startswith("expected a step whose first update moves no joint by more "
                                  "than the joint range 2 q_max = 2.094 rad (variant 'a'")
    assert err.message.endswith("got 1000")
    err = refusal(resolved(variants=[{"name": "a"}, {"name": "b", "params": {"dt": 1e3}}]))
    assert err.path == "variants.1.params.dt" and "'b'" in err.message
    # a cap within the joint range keeps every first step within it, whatever dt
    ok = preflight.check_first_step(resolved(params={"dt": 1e3, "max_joint_step": 0.5}))
    assert ok["a"].step == 0.5 and ok["a"].update > 1e3 * 1e-3


def test_first_step_warn_plans_the_variant_anyway_with_one_warning_line():
    """``limits.first_step: warn`` (the variant sweep) names the variant in one warning and
    does not refuse; the run's digest does not change (``limits`` is not in it)."""
    warned = resolved(params={"dt": 1e3}, limits={"first_step": "warn"})
    with pytest.warns(preflight.FirstStepWarning, match="^variant 'a': its first update moves "
                      "a joint by max") as rec:
        out = preflight.check_first_step(warned)
    text = str(rec[0].message)
    assert len(rec) == 1 and "\n" not in text and text.endswith("limits.first_step is warn)")
    assert out["a"].update > 2.094
    assert warned.digest == resolved(params={"dt": 1e3}).digest


def test_enveloping_with_a_huge_uncapped_step_is_refused():
    # the paper's fields are off (K_rot = K_attp = K_rep = 0): the old check, which
    # measured fields.joint_increment alone, saw a zero step and passed this; the
    # caging objective's gradient step (objective hinge) is what the planner moves by
    res = resolved(preset="enveloping", options={"objective": "hinge"},
                   params={"dt": 1e3, "max_joint_step": math.inf})
    err = refusal(res)
    assert err.path == "params.dt" and "variant 'a'" in err.message
    assert err.message.endswith("got 1000")


def test_nan_first_step_at_every_probe_is_refused_naming_the_field():
    # dt dQ overflows to inf; the cap of 0.02 rad then makes the move inf * 0 = NaN
    err = refusal(resolved(params={"dt": 1e308, "max_joint_step": 0.02}))
    assert err.path == "params.dt"
    assert "non-finite at all 27 probe targets" in err.message and "overflows" in err.message
    assert err.message.startswith("expected a first step that is finite at some probe target")
    # an increment that is NaN itself: the largest gain in it is named
    err = refusal(resolved(variants=[{"name": "a", "params": {"k_rep": 1e308, "k_rot": 1e308,
                                                              "max_joint_step": 0.02}}]))
    assert err.path in ("variants.0.params.k_rep", "variants.0.params.k_rot"), err
    assert "increment dQ is not finite" in err.message and err.message.endswith("got 1e+308")


def test_shipped_presets_defaults_pass_and_report_their_first_steps():
    names = sorted(presets.PRESETS)
    res = resolved(variants=[{"name": n, "preset": n} for n in names])
    est = preflight.check(res)
    steps = est.first_steps
    assert list(steps) == names
    for name, s in steps.items():
        v = res.variant(name)
        assert s.probes == 27 and s.finite == 27, (name, s)
        assert 0 < s.step <= Q_SPAN and s.step == min(s.update, v.params.max_joint_step)
        # the actual move: the step control and the joint limits only shorten it
        assert 0 < s.move <= s.step * (1 + 1e-9), (name, s)
    assert steps["enveloping"].step == 0.03  # capped at max_joint_step
    assert steps["physical"].step <= 0.02
    # first_steps: the rule's quantity, the same numbers
    assert preflight.first_steps(res) == {n: s.step for n, s in steps.items()}


def test_enveloping_first_update_is_the_caging_plus_fields_increment():
    res = resolved(preset="enveloping")
    v = res.variants[0]
    o, robot = v.options, v.robot
    probes = scenarios.probe_targets(res.config.scenario, robot, np.float64)
    n = int(np.asarray(probes.radius).shape[0])
    q0 = np.tile(np.asarray(v.c0), (n, 1))

    def parts(q, target, params):  # as planner.physics makes them, one lane
        tgt = fields.planning_target(target, o)
        params = caging.relaxed(params, 0)
        dq, _ = fields.joint_increment(robot, q, tgt, params, o)
        return dq, caging.joint_increment(robot, q, tgt, params, o, 0)

    paper, cage = (np.asarray(x) for x in
                   jax.jit(jax.vmap(parts))(q0, probes, v.params.broadcast(n)))
    assert np.abs(paper).max() == 0.0  # what the old check measured
    want = v.params.dt * np.abs(paper + cage).max(axis=1)
    update = preflight.first_updates(robot, o, v.params, q0, probes)
    np.testing.assert_allclose(np.abs(update).max(axis=1), want, rtol=1e-9, atol=1e-12)
    report = preflight.first_step_report(res)["a"]
    assert report.update == pytest.approx(want.max(), rel=1e-9)
    assert report.update > 0.1 and report.step == 0.03 and report.move <= 0.03 + 1e-12
    np.testing.assert_allclose(preflight.first_step_sizes(robot, o, v.params, q0, probes),
                               np.minimum(want, 0.03), rtol=1e-9, atol=1e-12)
    # the Gauss-Newton step is divided by dt: the first update does not grow with dt,
    # so even an uncapped huge dt passes the first-step rule here (module docstring)
    big = preflight.check_first_step(resolved(preset="enveloping",
                                              params={"dt": 1e3, "max_joint_step": math.inf}))
    assert big["a"].update == pytest.approx(report.update, rel=1e-6)
    assert big["a"].step < Q_SPAN and big["a"].finite == 27 and big["a"].move > 0.03


# ----------------------------------------------------------------- the functions, directly


def test_describe_says_sizes_and_durations_in_units():
    est = preflight.Estimate(rows=2000, memory_bytes=int(2.3 * 2**20), max_plan_steps=10**6,
                             seconds=10.0)
    assert est.describe() == ("2000 rows, about 2.3 MiB of memory, at most ~10 s of planning "
                              "at 1e+05 plan-steps/s")
    assert "512 B" in est._replace(memory_bytes=512).describe()
    assert "3 GiB" in est._replace(memory_bytes=3 * 2**30).describe()
    assert "~2 h" in est._replace(seconds=7200.0).describe()
    assert "~1.5 days" in est._replace(seconds=1.5 * 86400).describe()
    step = preflight.FirstStep(update=0.5843, step=0.03, move=0.0299, finite=26, probes=27)
    assert step.describe() == ("first update 0.584 rad (capped 0.03), moved 0.0299 rad; "
                               "finite at 26/27 probes")


def test_lanes_go_in_calls_of_probe_lanes_and_come_back_in_order():
    calls = []

    def func(q, targets, pars):
        calls.append((q.shape, targets.shape, pars.shape))
        return {"q": q[:, 0] * 10, "t": targets + pars}

    n = 2 * preflight.PROBE_LANES + 6
    q = np.arange(n * 2, dtype=float).reshape(n, 2)
    out = preflight._batched(func, q, np.arange(n) * 1.0, np.ones(n))
    assert calls == [((preflight.PROBE_LANES, 2), (preflight.PROBE_LANES,),
                      (preflight.PROBE_LANES,))] * 3
    np.testing.assert_array_equal(out["q"], q[:, 0] * 10)
    np.testing.assert_array_equal(out["t"], np.arange(n) + 1.0)


def test_update_sizes_count_a_nan_lane_as_zero_and_keep_overflow():
    update = np.array([[np.nan, 1.0], [np.inf, 0.0], [0.5, -2.0]])
    np.testing.assert_array_equal(preflight._update_sizes(update), [0.0, np.inf, 2.0])


def _probe_lanes(res: cfg.Resolved):
    v = res.variants[0]
    probes = scenarios.probe_targets(res.config.scenario, v.robot, np.float64)
    n = int(np.asarray(probes.radius).shape[0])
    return v, np.tile(np.asarray(v.c0), (n, 1)), probes, n


def test_first_step_sizes_are_the_update_capped_per_lane():
    """``first_step_sizes``: ``min(dt max|dQ|, max_joint_step)`` lane by lane, with ``dt`` and
    the cap per lane; ``dQ`` does not depend on ``dt`` (paper_best)."""
    v, q0, probes, n = _probe_lanes(resolved())
    base = np.abs(preflight.first_updates(v.robot, v.options, v.params, q0, probes)).max(1)
    assert base.shape == (n,) and np.all(base > 0)
    dt = np.where(np.arange(n) % 2 == 0, v.params.dt, 4 * v.params.dt)
    cap = np.where(np.arange(n) % 3 == 0, 0.5 * base.min(), np.inf)
    sizes = preflight.first_step_sizes(v.robot, v.options,
                                       v.params.replace(dt=dt, max_joint_step=cap), q0, probes)
    want = np.minimum(base * dt / v.params.dt, cap)
    np.testing.assert_allclose(sizes, want, rtol=1e-9)
    assert np.any(sizes == cap) and np.any(sizes > base)


def test_first_moves_flag_the_non_finite_lane_alone():
    v, q0, probes, n = _probe_lanes(resolved())
    k_rot = np.full(n, v.params.k_rot)
    k_rot[5] = np.nan
    move, finite = preflight.first_moves(v.robot, v.options, v.params.replace(k_rot=k_rot), q0,
                                         probes)
    assert move.shape == finite.shape == (n,) and finite.dtype == bool
    assert not finite[5] and finite[np.arange(n) != 5].all()
    clean, _ = preflight.first_moves(v.robot, v.options, v.params, q0, probes)
    np.testing.assert_array_equal(move[finite], clean[finite])
    assert np.all(clean > 0)


def test_the_first_step_program_gives_the_update_and_the_period_bit_for_bit():
    """``first_steps_at`` computes the update and the first period in one program: the
    same values as the update's own program and as the period traced alone."""
    v, q0, probes, n = _probe_lanes(resolved())
    update, move, finite = preflight.first_steps_at(v.robot, v.options, v.params, q0, probes)
    np.testing.assert_array_equal(
        update, preflight.first_updates(v.robot, v.options, v.params, q0, probes))

    def period(q, target, params):
        tr = planner.physics(v.robot, q, target, params, v.options, 0)
        return jnp.max(jnp.abs(tr.q - q)), jnp.all(jnp.isfinite(tr.q))

    alone, ok = jax.jit(jax.vmap(period))(q0, probes, v.params.broadcast(n))
    np.testing.assert_array_equal(move, np.asarray(alone))
    np.testing.assert_array_equal(finite, np.asarray(ok))
    assert finite.all() and np.all(move > 0)


@pytest.mark.filterwarnings("ignore:overflow encountered in cast:RuntimeWarning")
def test_a_dt_beyond_the_precision_is_refused_naming_dt():
    """float32: ``dt = 1e39`` is ``inf``; capped, the first move is ``inf * 0 = NaN`` at every
    probe, and the refusal names ``dt`` as not finite in the run's precision."""
    err = refusal(resolved(precision="float32", params={"dt": 1e39, "max_joint_step": 0.02}))
    assert err.path == "params.dt"
    assert "dt is not finite in float32" in err.message and err.message.endswith("got 1e+39")


def test_the_compiled_first_step_functions_are_bounded():
    for func in (preflight._update_function, preflight._first_step_function):
        assert func.cache_info().maxsize == preflight.FUNCTION_CACHE_SIZE
    assert 0 < preflight.FUNCTION_CACHE_SIZE < 1000
