"""jaxcr.ceiling: the planner-free encirclement ceiling's certificates, checked by the
package's metrics and contact geometry (not the ceiling's own)."""

import jax
import jax.numpy as jnp
import numpy as np

from jaxcr import ceiling, contact, grasping, kinematics, metrics, reachability, scenarios
from jaxcr.robot import Robot
from jaxcr.target import Target

ROBOT = Robot()


@jax.jit
def _independent_check(q, centre, axis, radius, length):
    """Per configuration ``q (B, 8)`` against its target: ``metrics.encircled`` (n_grasp
    3, at one configuration), the self-clearance and the clearance (m), from the
    package's metrics and contact geometry, not ``jaxcr.ceiling`` (one compiled program)."""
    t = Target(centre, axis, radius, length)
    kin = kinematics.forward(ROBOT, q)
    self_c = contact.self_clearance(ROBOT, kin)
    clear = metrics.clearance(ROBOT, kin, t)
    side = jax.vmap(lambda k, tt: metrics.sideways(ROBOT, k, tt, 3))(kin, t)
    return metrics.encircled(clear, self_c, side.blocked), self_c, clear


def test_ceiling_certificates_are_encircled_within_the_limits_and_reachability_holds():
    """The planner-free ceiling (jaxcr.ceiling) on 3 Table 3 targets with a small search:
    every certificate it reports (each target's and each passing lane's) is encircled
    (``metrics.encircled``, recomputed here at the returned q), free of self-contact and
    within the joint limits; the reachable flags are those of ``reachability.reachable``, and
    every configuration sampled along a reachable certificate's straight line from C0 is
    clear of the target and of itself."""
    ts = scenarios.box_targets(0, np.arange(3))
    assert grasping.n_grasp(ROBOT, 0.12) == 3
    small = ceiling.Config(n_near=3, n_random=2, n_aimed=4, iters=60, check_every=10)
    res = ceiling.search(ROBOT, ts.targets, small, lanes=64)
    cert, q, reach = res["certified"], res["q"], res["reachable"]
    assert cert.any() and reach.any() and not (reach & ~cert).any()
    np.testing.assert_array_equal(res["ok"].any(1), cert)
    for i in np.flatnonzero(cert):  # the reported certificate is one of its passing lanes
        assert res["ok"][i, res["lane"][i]]
        np.testing.assert_array_equal(q[i], res["lane_q"][i, res["lane"][i]])
    ti, si = np.nonzero(res["ok"])
    lane_q = res["lane_q"][ti, si]
    assert (np.abs(lane_q) <= float(ROBOT.q_max)).all()
    # the reachable flags: reachability.reachable of the reported certificates
    idx = np.flatnonzero(cert)
    pick = jax.tree.map(lambda a: np.asarray(a)[idx], ts.targets)
    again = reachability.reachable(ROBOT, pick, q[idx])
    np.testing.assert_array_equal(again["reachable"], reach[idx])
    # one batch, checked independently: every passing lane's certificate, then 257
    # configurations along the first reachable certificate's straight line from C0
    k = int(np.flatnonzero(again["reachable"])[0])
    c0 = np.asarray(scenarios.C0_SPATIAL)
    line = c0 + np.linspace(0.0, 1.0, 257)[:, None] * (q[idx[k]] - c0)
    rows = np.concatenate([ti, np.full(len(line), idx[k])])
    leaves = [np.asarray(x)[rows] for x in (ts.targets.centre, ts.targets.axis,
                                            ts.targets.radius, ts.targets.length)]
    enc, self_c, clear = map(np.asarray, _independent_check(
        jnp.asarray(np.concatenate([lane_q, line])), *map(jnp.asarray, leaves)))
    n = len(ti)
    assert enc[:n].all() and (self_c[:n] >= 0).all()
    assert (self_c[n:] >= 0).all() and clear[n:].min() >= again["path_clearance"][k] >= 0
