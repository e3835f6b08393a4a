"""The planner (``jaxcr.planner``): one step by hand (eq. 34-35), the stop statuses,
``physics`` against the bookkeeping of ``step``, ``rollout`` against ``plan``, and the
``Planner`` that ``make`` builds. The batch driver's tests are in ``tests/test_engine.py``."""

import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from jaxcr import fields, kinematics, metrics, planner, scenarios
from jaxcr.params import Options, Params
from jaxcr.robot import Robot
from jaxcr.target import Target

sys.path.insert(0, str(Path(__file__).resolve().parent))
from lanes import C0, OPTS, ROBOT, box, lane, plan1  # noqa: E402, F401  (fixtures)


def test_one_step_is_eq35_by_hand(box):
    t = lane(box.targets, 0)
    p = Params()
    s0 = planner.init_state(ROBOT, C0, t)
    s1 = planner.step(ROBOT, s0, t, p, OPTS)
    pt = fields.planning_target(t, OPTS)
    kin = kinematics.forward(ROBOT, C0)
    f = fields.forces(ROBOT, kin, pt, p, OPTS)
    jac = kinematics.end_jacobian(ROBOT, C0)
    jw = jac[3:].at[:, :2].set(0.0)  # posture through the grasping segments (paper_best)
    kj = kinematics.key_point_jacobians(ROBOT, C0)
    dq = (f.rot + f.attp) @ jac[:3] + f.atto @ jw + jnp.einsum("ki,kij->j", f.rep, kj)  # eq. (34)
    q_new = jnp.clip(C0 + p.dt * dq, -ROBOT.q_max, ROBOT.q_max)  # eq. (35) + limits
    np.testing.assert_allclose(s1.q, q_new, rtol=1e-12, atol=1e-14)
    assert int(s1.step) == 1 and int(s1.status) == planner.RUNNING
    np.testing.assert_allclose(s1.gap, metrics.gap(ROBOT, kin, pt, OPTS))


def test_finished_lane_does_not_move(box):
    t = lane(box.targets, 0)
    s = planner.init_state(ROBOT, C0, t).replace(status=jnp.int32(planner.SUCCESS))
    s2 = planner.step(ROBOT, s, t, Params(), OPTS)
    assert jax.tree.all(jax.tree.map(lambda a, b: bool(jnp.all(a == b)), s, s2))


def test_success_at_start_when_the_gap_is_already_closed():
    # a target so large that 2 r_tar exceeds the straight robot's gap (1.17 m)
    t = Target(jnp.array([0.3, 0.0, 0.6]), jnp.array([0.0, 1.0, 0.0]), jnp.array(0.6), jnp.array(0.5))
    out = planner.plan(ROBOT, C0, t, Params(), OPTS)
    assert int(out.status) == planner.SUCCESS and int(out.steps) == 0


def test_step_limit_when_nothing_moves(box):
    t = lane(box.targets, 0)
    out = planner.plan(ROBOT, C0, t, Params(dt=0.0), Options(max_steps=7))
    assert int(out.status) == planner.STEP_LIMIT and int(out.steps) == 7
    np.testing.assert_array_equal(out.q, C0)


def test_physics_is_the_move_and_step_the_bookkeeping(box):
    """``step`` moves exactly where ``physics`` says and records its observation."""
    t = lane(box.targets, 2)
    p = Params()
    tr = planner.physics(ROBOT, C0, t, p, OPTS)
    s0 = planner.init_state(ROBOT, C0, t)
    s1, obs = planner.observed_step(ROBOT, s0, t, p, OPTS)
    np.testing.assert_array_equal(s1.q, tr.q)
    assert float(s1.gap) == float(tr.observation.gap) == float(obs.gap)
    assert float(s1.min_clearance) == float(obs.clearance)
    assert float(s1.max_dq) == float(jnp.max(jnp.abs(tr.q - C0)))


def test_rollout_agrees_with_plan(box):
    t = lane(box.targets, 1)
    p = Params()
    traj = planner.rollout(ROBOT, C0, t, p, OPTS)
    out = planner.plan(ROBOT, C0, t, p, OPTS)
    k = int(out.steps)
    assert traj.q.shape == (OPTS.max_steps + 1, 8)
    np.testing.assert_allclose(traj.q[k], out.q, rtol=1e-12)
    np.testing.assert_array_equal(traj.status[: k + 1], planner.RUNNING)
    np.testing.assert_allclose(traj.gap[k], out.final_gap, rtol=1e-9)


def test_table2_points_run(plan1):
    ts = scenarios.table2_targets()
    for i in range(3):
        out = plan1(lane(ts.targets, i), Params())
        assert int(out.status) in (planner.SUCCESS, planner.STEP_LIMIT)
        assert np.isfinite(out.axis_error) and int(out.steps) > 0


def test_planner_factory_is_shared_and_bounded():
    pl = planner.make(ROBOT, OPTS)
    assert pl is planner.make(Robot(), Options(max_steps=120))
    assert pl.robot == ROBOT and pl.options == OPTS
    assert planner.make.cache_info().maxsize == planner.CACHE_SIZE
    # another robot value is another planner (a Robot is static)
    assert planner.make(Robot(q_max=1.0), OPTS) is not pl


def test_lane_functions_compose_to_plan(box, plan1):
    """``Planner.lane`` (what ``jaxcr.engine`` vectorises): ``init``, ``step`` until the
    lane stops, ``outcome``, bit for bit ``planner.plan``; ``record`` is ``planner.record``."""
    lf = planner.make(ROBOT, OPTS).lane
    t, p = lane(box.targets, 4), Params()

    def whole(t, p):
        s = jax.lax.while_loop(lambda s: s.status == planner.RUNNING,
                               lambda s: lf.step(s, t, p)[0], lf.init(C0, t))
        return lf.outcome(s, t)

    got = jax.jit(whole)(t, p)
    ref = plan1(t, p)
    assert int(got.steps) > 0
    for k, a, b in zip(planner.Outcome._fields, got, ref):
        np.testing.assert_array_equal(a, b, err_msg=k)
    s0 = lf.init(C0, t)
    s1, obs = lf.step(s0, t, p)
    rec = lf.record(s0, obs)
    np.testing.assert_array_equal(rec.q, C0)
    assert float(rec.gap) == float(obs.gap) == float(s1.gap)
