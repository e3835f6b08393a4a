"""jaxcr.reachability: the straight-line certificate from C0, on hand-made cases."""

import jax
import jax.numpy as jnp
import numpy as np

from jaxcr import contact, kinematics, reachability, scenarios
from jaxcr.robot import Robot
from jaxcr.target import Target

ROBOT = Robot()


def target(centre=(0.3, 0.0, 0.4), axis=(0.0, 1.0, 0.0), r=0.12, length=0.5):
    return Target(jnp.array(centre), jnp.array(axis), jnp.array(r), jnp.array(length))


def test_reachable_hand_cases():
    """``reachability.reachable`` (straight line from C0, certified piece by piece): True far
    from every target; False when C0 overlaps the target (whatever the certificate), and
    False when both ends are clear but the straight line passes through the target."""
    c0 = np.asarray(scenarios.C0_SPATIAL)
    tip = np.asarray(contact.backbone(ROBOT, kinematics.forward(ROBOT, jnp.asarray(c0))))[8]
    side_a = np.array([0.0, 0.5, 0, 0, 0, 0, 0, 0])  # the arm bent in x-z, one way
    side_b = -side_a  # ... and the other: straight (through z = 1.2) half-way
    far = target(centre=(-1.0, -1.0, 0.4))
    on_c0 = target(centre=tuple(tip))
    middle = target(centre=(0.0, 0.0, 1.2), r=0.05, length=0.2)
    targets = jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), far, on_c0, middle)
    starts = np.stack([c0, c0, side_a])
    goals = np.stack([c0 + 0.3, c0 + 0.3, side_b])
    out = reachability.reachable(ROBOT, targets, goals, starts)
    np.testing.assert_array_equal(out["reachable"], [True, False, False])
    assert list(out["status"]) == [reachability.CERTIFIED, reachability.COLLIDES,
                                     reachability.COLLIDES]
    assert out["start_clearance"][1] < 0 <= min(out["start_clearance"][[0, 2]])
    assert out["pieces"][0] >= 64 and out["path_clearance"][0] > 0
    assert np.isnan(out["path_clearance"][1:]).all()
    # the default C0 is C0_SPATIAL
    alone = reachability.reachable(ROBOT, jax.tree.map(lambda a: a[:2], targets), goals[:2])
    np.testing.assert_array_equal(alone["reachable"], [True, False])
