"""Our planner forms beyond the paper: the posture potential's gradient, the capsule
obstacle, the caging objective, step control and the enveloping preset."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from jaxcr import contact, caging, config as cfg, engine, fields, kinematics, metrics, planner
from jaxcr import runner, scenarios, stepping, target as tg
from jaxcr.params import Options, Params
from jaxcr.presets import preset
from jaxcr.robot import Robot
from jaxcr.target import Target

ROBOT = Robot()
C0 = jnp.array(scenarios.C0_SPATIAL)


def target(centre=(0.3, 0.0, 0.4), axis=(0.0, 1.0, 0.0), r=0.12, length=0.5):
    return Target(jnp.array(centre), jnp.array(axis), jnp.array(r), jnp.array(length))


def central_difference(f, q, h=1e-6):
    e = np.eye(q.shape[0])
    return np.array([(f(q + h * e[i]) - f(q - h * e[i])) / (2 * h) for i in range(q.shape[0])])


@pytest.mark.parametrize("q", [C0, jnp.array([0.3, -0.2, 0.1, 0.5, -0.4, 0.2, 0.25, 0.6])])
def test_posture_gradient_equals_finite_differences_and_reverse_mode(q):
    axis = jnp.array([0.0, -1.0, 0.0])
    idx = fields.normal_indices(ROBOT.n_segments, 3, "grasping")
    u = jax.jit(lambda x: fields.posture_potential(ROBOT, x, axis, idx))
    g = np.asarray(fields.posture_gradient(ROBOT, q, axis, idx))
    np.testing.assert_allclose(g, central_difference(lambda x: float(u(x)), np.asarray(q)),
                               rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(g, jax.grad(u)(q), rtol=1e-10, atol=1e-12)
    assert np.linalg.norm(g) > 0.1  # not trivially zero


def test_potential_posture_form_adds_minus_k_grad_u_to_the_paper_increment():
    t = fields.planning_target(target(), Options())
    base = Options(posture_form="negated")
    pot = Options(posture_form="potential", posture_joints="all")
    p = Params()
    dq_pot, f = fields.joint_increment(ROBOT, C0, t, p, pot)
    dq_none, _ = fields.joint_increment(ROBOT, C0, t, p.replace(k_atto=0.0), base)
    idx = fields.normal_indices(ROBOT.n_segments, 3, "grasping")
    g = fields.posture_gradient(ROBOT, C0, t.axis, idx)
    np.testing.assert_allclose(dq_pot, dq_none - 2.0 * g, atol=1e-10)
    np.testing.assert_array_equal(f.atto, 0.0)


@settings(max_examples=40, deadline=None)
@given(st.floats(-0.6, 0.6), st.floats(-0.6, 0.6), st.floats(-0.6, 0.6))
def test_capsule_contains_the_finite_cylinder(x, y, z):
    t = target(centre=(0.0, 0.0, 0.0), axis=(0.0, 0.6, 0.8))
    p = jnp.array([x, y, z])
    d_cap, u = tg.capsule_distance(t, p, 0.035)
    d_cyl, _ = tg.cylinder_distance(t, p, 0.035)
    assert float(d_cap) <= float(d_cyl) + 1e-12
    if float(d_cap) > -0.155 + 1e-6:  # off the axis segment the direction is a unit vector
        np.testing.assert_allclose(float(jnp.linalg.norm(u)), 1.0, atol=1e-9)
    # on the side (within the caps' span) both measure the same radial distance
    if abs(float(tg.axial(t, p))) <= 0.25:
        np.testing.assert_allclose(float(d_cap), float(tg.axis_distance(t, p)[0]) - 0.155,
                                   atol=1e-12)


def test_caging_objective_gradient_equals_finite_differences():
    pars = Params(**preset("enveloping")["params"])
    opts = Options(**preset("enveloping")["options"])
    t = fields.planning_target(scenarios.box_targets(0, np.arange(1)).targets, opts)
    t = jax.tree.map(lambda a: a[0], t)
    q = np.array([0.2, 0.1, -0.1, 0.4, 0.3, 0.5, 0.2, 0.6])
    u = jax.jit(lambda x: caging.potential(ROBOT, x, t, pars, opts))
    hinge = opts.replace(objective="hinge")
    g = -np.asarray(caging.joint_increment(ROBOT, jnp.asarray(q), t, pars, hinge, 0))
    fd = central_difference(lambda x: float(u(x)), q, h=1e-7)
    assert float(u(q)) > 0
    np.testing.assert_allclose(g, fd, rtol=1e-4, atol=1e-4 * np.abs(fd).max())


def test_caging_residuals_vanish_on_an_encircling_configuration():
    """The hand-built wrap of tests/test_metrics.py (grasping segments a regular polygon
    around the target, P_A on it): encircled, and every hinge residual of the caging
    objective but the anchor's is zero there (the delivery segment is straight up, so P_A
    sits off the wrap circle and only the anchor term asks to move it)."""
    bend, r_tar = 0.6, 0.12
    r_in = 0.065 / np.tan(bend / 2)
    t = target(centre=(r_in, 0.0, 0.39), axis=(0.0, -1.0, 0.0), r=r_tar)  # the curl's normal
    q = jnp.array([0.0, 0.0, 0.0, bend, 0.0, bend, 0.0, bend])
    opts = Options(**preset("enveloping")["options"]).replace(n_grasp=3)
    pars = Params(**preset("enveloping")["params"]).replace(clr_goal=0.0, env_goal=3.5)
    kin = kinematics.forward(ROBOT, q)
    assert bool(metrics.encircled(metrics.clearance(ROBOT, kin, t),
                                  contact.self_clearance(ROBOT, kin),
                                  metrics.sideways(ROBOT, kin, t, 3).blocked))
    assert float(metrics.axis_error(ROBOT, kin, t, 3)) < 1e-9
    r = np.asarray(caging.residuals(ROBOT, q, t, pars, opts))
    np.testing.assert_array_equal(r[:4], 0.0)
    np.testing.assert_array_equal(r[6:], 0.0)


def test_backtracking_never_enters_the_target_on_the_swept_path():
    """A hand-built case: a target just beside the arm and a step straight into it. The
    capped step collides; backtracking halves it until the whole path to it is certified
    clear (and a dense check of that path agrees), and a step that would go deeper from
    inside is refused (the lane stalls)."""
    t = target(centre=(0.22, 0.0, 0.35), axis=(0.0, 1.0, 0.0), r=0.05)
    q = jnp.zeros(8)
    kin = kinematics.forward(ROBOT, q)
    links = contact.link_clearances(ROBOT, kin, t)
    assert metrics.clearance(ROBOT, kin, t) > 0
    towards = jnp.array([0.0, 0.4, 0.0, 0.4, 0.0, 0.4, 0.0, 0.0])  # bends towards +x
    c_full = metrics.clearance(ROBOT, kinematics.forward(ROBOT, q + towards), t)
    assert c_full < 0  # the plain step would collide
    move = stepping.backtrack(ROBOT, q, kin, towards, links, t, 8, lambda x: x)
    assert 0 < int(move.halvings) <= 8 and not bool(move.stalled) and float(move.swept) >= 0
    np.testing.assert_allclose(move.q, q + towards / 2 ** int(move.halvings))
    path = q + jnp.linspace(0, 1, 41)[:, None] * (move.q - q)[None, :]
    assert float(jnp.min(metrics.clearance(ROBOT, kinematics.forward(ROBOT, path), t))) >= \
        float(move.swept)
    # from inside, a step that only goes deeper is refused: minus the escape direction
    inside = q + towards
    kin_in = kinematics.forward(ROBOT, inside)
    links_in = contact.link_clearances(ROBOT, kin_in, t)
    _, escape = stepping.slide(ROBOT, inside, kin_in, jnp.zeros(8), t,
                               Params(max_joint_step=0.01))
    assert np.isfinite(np.asarray(escape)).all()
    stay = stepping.backtrack(ROBOT, inside, kin_in, -escape, links_in, t, 3, lambda x: x)
    assert bool(stay.stalled)
    np.testing.assert_array_equal(stay.q, inside)


def test_slide_removes_only_the_component_into_the_target():
    t = target(centre=(0.25, 0.0, 0.35), axis=(0.0, 1.0, 0.0), r=0.07)
    q = jnp.array([0.0, 0.25, 0.0, 0.2, 0.0, 0.0, 0.0, 0.0])
    kin = kinematics.forward(ROBOT, q)
    pars = Params(slide_margin=0.05, max_joint_step=0.03)
    d, n = contact.point_clearance(ROBOT, t, kin.key_points)
    assert float(d.min()) < 0.05  # some key points are near
    w = jax.nn.relu(0.05 - d) / 0.05
    g = kinematics.key_point_jacobian_transpose(ROBOT, q, w[:, None] * n, kin)
    dq = -g + jnp.arange(8.0) * 0.01  # mostly into the target
    out, escape = stepping.slide(ROBOT, q, kin, dq, t, pars)
    np.testing.assert_allclose(float(jnp.dot(out, g)), 0.0, atol=1e-10)
    np.testing.assert_allclose(float(jnp.max(jnp.abs(escape))), 0.03)
    away = g * 2.0
    np.testing.assert_array_equal(stepping.slide(ROBOT, q, kin, away, t, pars)[0], away)


@pytest.fixture(scope="module")
def enveloping_runs():
    """The enveloping preset on 24 Table 3 targets (both variants, one batched call)."""
    res = cfg.load("configs/table3_enveloping.yaml", ["rounds=24", "chunk_size=24", "seed=7"])
    v = res.variants[0]
    ts = runner.round_targets(res, np.arange(24))  # valid starts (resampled)
    n = 24
    params = jax.tree.map(lambda a: jnp.broadcast_to(jnp.asarray(a), (n,)), v.params)
    out = engine.run(planner.make(v.robot, v.options), jnp.broadcast_to(C0, (n, 8)),
                     ts.targets, params, engine.Settings(slots=8, chunk_steps=16))
    return ts, v, jax.tree.map(np.asarray, out)


def test_enveloping_preset_caps_every_step_and_stops_only_when_encircled(enveloping_runs):
    ts, v, out = enveloping_runs
    assert out.max_dq.max() <= 0.03 + 1e-12
    done = out.status == planner.SUCCESS
    assert done.mean() >= 0.75
    # the stop test is the outcome: every success ends with the sideways escape blocked
    assert out.blocked[done].all() and (out.opening[done] < 2 * 0.12).all()
    # every start is valid (resampled), and no plan touches the target on its swept path
    assert (out.start_clearance >= 0).all()
    assert (out.swept_clearance >= 0).all() and (out.self_clearance >= 0).all()
    assert out.encircled[done].all()


@pytest.mark.slow
def test_enveloping_plans_do_not_depend_on_the_batch(enveloping_runs):
    """The enveloping step is the same arithmetic in a batch of any size (its sums are
    added in a fixed order, ``vec.total``; docs/MODEL.md, "Numerics"): the fixture's 24
    plans (8 slots stepped at once, refilled every 16 steps) again in 6 slots stepped 2
    at a time and refilled every 5 steps, bit for bit."""
    ts, v, ref = enveloping_runs
    n = 24
    params = jax.tree.map(lambda a: jnp.broadcast_to(jnp.asarray(a), (n,)), v.params)
    out = engine.run(planner.make(v.robot, v.options), jnp.broadcast_to(C0, (n, 8)),
                     ts.targets, params, engine.Settings(slots=6, chunk_steps=5, group=2))
    for k, a, b in zip(ref._fields, out, ref):
        np.testing.assert_array_equal(np.asarray(a), b, err_msg=k)


def test_paper_presets_compile_the_paper_program():
    """The forms of ours are off in the paper's readings: their options are the defaults."""
    for name in ("literal", "paper_best", "physical"):
        o = Options(**preset(name)["options"])
        assert (o.objective, o.stop_test, o.step_control, o.caging_fields) == (
            "none", "gap", "cap", "off")
