"""Robot parameters: the paper's defaults, key-point layout, input validation."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxcr import kinematics
from jaxcr.robot import Robot


def test_defaults_are_the_papers():
    r = Robot()
    assert r.n_segments == 4
    assert r.joints_per_segment == 3
    assert r.link_lengths == (0.065, 0.13, 0.13, 0.065)
    assert r.q_max == pytest.approx(math.pi / 3)
    assert r.r_cr == pytest.approx(0.035)
    assert r.key_points_per_segment == 30
    assert r.n_joints == 12 and r.n_q == 8 and r.n_key_points == 120
    assert r.segment_length == pytest.approx(0.39)


def test_robot_is_static_and_hashable():
    """Every field is static: no pytree leaves, equal values hash equal, and a ``jax.jit``
    taking a ``Robot`` compiles once per value with its numbers as constants."""
    r = Robot()
    leaves, treedef = jax.tree_util.tree_flatten(r)
    assert leaves == []
    assert jax.tree_util.tree_unflatten(treedef, leaves) == r
    assert hash(r) == hash(Robot()) and {r: 1}[Robot()] == 1
    assert r.replace(q_max=1.0).q_max == 1.0 and r.q_max == pytest.approx(math.pi / 3)
    assert r.replace(q_max=1.0) != r

    traces = []

    @jax.jit
    def limit(robot, q):
        traces.append(robot)
        return jnp.clip(q, -robot.q_max, robot.q_max)

    q = jnp.full(8, 2.0)
    np.testing.assert_array_equal(limit(r, q), jnp.full(8, math.pi / 3))
    np.testing.assert_array_equal(limit(Robot(), q), jnp.full(8, math.pi / 3))
    np.testing.assert_array_equal(limit(r.replace(q_max=1.0), q), jnp.ones(8))
    assert traces == [r, r.replace(q_max=1.0)]  # one trace per robot value


def test_robot_numbers_must_be_plain_numbers():
    with pytest.raises(TypeError, match="q_max: expected a number .* one variant per value"):
        Robot(q_max=jnp.asarray(1.0))
    with pytest.raises(TypeError, match="r_cr: expected a number"):
        Robot(r_cr="0.035")
    assert Robot(r_cr=np.float64(0.03)).r_cr == 0.03


def test_key_point_layout():
    r = Robot()
    link, offset = r.key_point_layout()
    assert link.shape == offset.shape == (120,)
    assert np.all(np.diff(link) >= 0)
    lengths = np.tile(np.asarray(r.link_lengths), r.n_segments)
    assert np.all(offset > 0) and np.all(offset <= lengths[link] + 1e-12)


def test_key_points_13mm_apart_straight():
    r = Robot()
    kp = np.asarray(kinematics.forward(r, jnp.zeros(8)).key_points)
    d = np.linalg.norm(np.diff(np.concatenate([np.zeros((1, 3)), kp]), axis=0), axis=1)
    np.testing.assert_allclose(d, 0.013, atol=1e-12)
    np.testing.assert_allclose(kp[-1], [0, 0, 1.56], atol=1e-12)


def test_key_points_13mm_apart_on_same_link_when_bent():
    r = Robot()
    q = jax.random.uniform(jax.random.PRNGKey(3), (8,), minval=-r.q_max, maxval=r.q_max)
    kin = kinematics.forward(r, q)
    kp = np.asarray(kin.key_points)
    link, _ = r.key_point_layout()
    same = link[1:] == link[:-1]
    assert same.sum() > 80
    d = np.linalg.norm(np.diff(kp, axis=0), axis=1)
    np.testing.assert_allclose(d[same], 0.013, atol=1e-12)
    # the last key point of each segment is that segment's end
    np.testing.assert_allclose(
        kp[29::30], np.asarray(kin.segment_ends[:, :3, 3]), atol=1e-12
    )


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(link_lengths=(0.1,)),
        dict(link_lengths=(0.065, -0.13, 0.13, 0.065)),
        dict(link_lengths=(0.065, 0.0, 0.13, 0.065)),
        dict(n_segments=0),
        dict(key_points_per_segment=0),
    ],
)
def test_bad_inputs_raise(kwargs):
    with pytest.raises(ValueError):
        Robot(**kwargs)


def test_bad_q_shape_raises():
    with pytest.raises(ValueError, match="q"):
        kinematics.forward(Robot(), jnp.zeros(7))
