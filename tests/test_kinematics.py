"""Kinematics (eq. 1-19) against autodiff, finite differences and geometric properties
(hypothesis); ``test_kinematics_rtb.py`` compares it with roboticstoolbox-python."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jaxcr import kinematics
from jaxcr.robot import Robot

ROBOT = Robot()
QMAX = float(ROBOT.q_max)
H = ROBOT.link_lengths
S, J = ROBOT.n_segments, ROBOT.joints_per_segment

fwd = jax.jit(lambda q: kinematics.forward(ROBOT, q))
end_jac = jax.jit(lambda q: kinematics.end_jacobian(ROBOT, q))
kp_jac = jax.jit(lambda q: kinematics.key_point_jacobians(ROBOT, q))
kp_jac_t = jax.jit(lambda q, f: kinematics.key_point_jacobian_transpose(ROBOT, q, f))
cables = jax.jit(lambda q: kinematics.cable_lengths(ROBOT, q))



def _autodiff_outputs(q):
    kin = kinematics.forward(ROBOT, q)
    return kin.end_position, kin.end[:3, :3], kin.key_points


# forward-mode autodiff of (end position, end rotation, key points), one compilation
autodiff = jax.jit(jax.jacfwd(_autodiff_outputs))

SETTINGS = settings(max_examples=30, deadline=None)
angle = st.floats(-QMAX, QMAX, allow_nan=False)
q_strategy = st.lists(angle, min_size=8, max_size=8).map(lambda v: jnp.asarray(v))


def random_q(seed, shape=()):
    return jax.random.uniform(
        jax.random.PRNGKey(seed), shape + (ROBOT.n_q,), minval=-QMAX, maxval=QMAX
    )


# ------------------------------------------------ analytic = autodiff = finite differences
def _skew_to_vec(w):
    return jnp.stack([w[..., 2, 1], w[..., 0, 2], w[..., 1, 0]], -1)


@pytest.mark.parametrize("seed", range(4))
def test_end_jacobian_autodiff_and_finite_differences(seed):
    q = random_q(200 + seed)
    analytic = np.asarray(end_jac(q))
    jv, d_rot, _ = autodiff(q)  # (3, 8), (3, 3, 8)
    r = fwd(q).end[:3, :3]
    jw = _skew_to_vec(jnp.einsum("ijk,lj->kil", d_rot, r)).T  # skew(w) = dR/dt R^T
    np.testing.assert_allclose(analytic, np.concatenate([jv, jw]), atol=1e-12)

    step = 1e-6
    fd = np.zeros((6, ROBOT.n_q))
    for k in range(ROBOT.n_q):
        e = jnp.zeros(ROBOT.n_q).at[k].set(step)
        tp, tm = fwd(q + e).end, fwd(q - e).end
        fd[:3, k] = (tp[:3, 3] - tm[:3, 3]) / (2 * step)
        w = (tp[:3, :3] - tm[:3, :3]) / (2 * step) @ r.T
        fd[3:, k] = np.asarray(_skew_to_vec(w))
    np.testing.assert_allclose(analytic, fd, atol=1e-7)


@pytest.mark.parametrize("seed", range(3))
def test_key_point_jacobians_match_autodiff(seed):
    q = random_q(300 + seed)
    auto = autodiff(q)[2]  # (K, 3, 8)
    ours = kp_jac(q)
    assert ours.shape == (ROBOT.n_key_points, 3, ROBOT.n_q)
    np.testing.assert_allclose(ours, auto, atol=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_key_point_jacobian_transpose(seed):
    q = random_q(400 + seed)
    f = jax.random.normal(jax.random.PRNGKey(seed), (ROBOT.n_key_points, 3))
    ours = kp_jac_t(q, f)
    assert ours.shape == (ROBOT.n_q,)
    dense = jnp.einsum("...kij,...ki->...j", kp_jac(q), f)
    np.testing.assert_allclose(ours, dense, atol=1e-12)


def test_key_point_jacobian_transpose_equals_vjp():
    """Against reverse-mode autodiff. Run eagerly on a 2-segment robot with 7 key points
    per segment (points off the joints): XLA:CPU takes 30-100 s to compile the jitted
    reverse pass of the full ``forward``, and op-by-op it is still ~10 s."""
    robot = Robot(n_segments=2, key_points_per_segment=7)
    q = jax.random.uniform(jax.random.PRNGKey(9), (4,), minval=-QMAX, maxval=QMAX)
    f = jax.random.normal(jax.random.PRNGKey(10), (14, 3))
    _, vjp = jax.vjp(lambda qq: kinematics.forward(robot, qq).key_points, q)
    ours = kinematics.key_point_jacobian_transpose(robot, q, f)
    np.testing.assert_allclose(ours, vjp(f)[0], atol=1e-12)
    dense = jnp.einsum("...kij,...ki->...j", kinematics.key_point_jacobians(robot, q), f)
    np.testing.assert_allclose(ours, dense, atol=1e-12)


def test_batched_equals_looped():
    q = random_q(500, (5, 3))
    f = jax.random.normal(jax.random.PRNGKey(5), (5, 3, ROBOT.n_key_points, 3))
    kin, jac, kpj, kpt, cab = jax.jit(
        lambda q, f: (
            kinematics.forward(ROBOT, q),
            kinematics.end_jacobian(ROBOT, q),
            kinematics.key_point_jacobians(ROBOT, q),
            kinematics.key_point_jacobian_transpose(ROBOT, q, f),
            kinematics.cable_lengths(ROBOT, q),
        )
    )(q, f)
    assert kin.joints.shape == (5, 3, 12, 3)
    assert kin.segment_ends.shape == (5, 3, 4, 4, 4)
    assert kin.key_points.shape == (5, 3, 120, 3)
    assert jac.shape == (5, 3, 6, 8) and kpj.shape == (5, 3, 120, 3, 8)
    assert kpt.shape == (5, 3, 8) and cab.shape == (5, 3, 12, 3)
    for a in range(5):
        for b in range(3):
            one = fwd(q[a, b])
            for name in one._fields:
                np.testing.assert_allclose(
                    getattr(kin, name)[a, b], getattr(one, name), atol=1e-13, err_msg=name
                )
            np.testing.assert_allclose(jac[a, b], end_jac(q[a, b]), atol=1e-13)
            np.testing.assert_allclose(kpj[a, b], kp_jac(q[a, b]), atol=1e-13)
            np.testing.assert_allclose(kpt[a, b], kp_jac_t(q[a, b], f[a, b]), atol=1e-13)
            np.testing.assert_allclose(cab[a, b], cables(q[a, b]), atol=1e-13)


# ------------------------------------------------------------------ cable lengths
def test_cable_lengths_at_zero_equal_disk_spacing():
    c = cables(jnp.zeros(ROBOT.n_q))
    assert c.shape == (ROBOT.n_joints, 3)
    np.testing.assert_allclose(c, ROBOT.disk_spacing, atol=1e-15)


def _expected_single_axis(theta, about):
    """Hole-to-hole distance when a joint turns by theta about one axis only (by hand).

    The two holes of cable k sit at ``c_k = r_t cos/sin(pi/6 + 2 pi k/3)`` across the
    rotation plane and ``-h/2`` / ``+h/2`` along the link; the distal one turns about
    the joint centre by ``-theta`` (Ry, in the (x, z) plane) or ``+theta`` (Rx, in the
    (y, z) plane). Both lie at distance rho from the centre; the chord is
    ``2 rho |sin(Delta/2)|`` with ``Delta = 2 psi -+ theta``, ``psi = atan2(h/2, c_k)``.
    """
    r, h = ROBOT.cable_hole_radius, ROBOT.disk_spacing
    a = np.pi / 6 + 2 * np.pi / 3 * np.arange(3)
    c = r * (np.cos(a) if about == "y" else np.sin(a))
    psi = np.arctan2(h / 2, c)
    rho = np.hypot(c, h / 2)
    sign = -1.0 if about == "y" else 1.0
    return 2 * rho * np.abs(np.sin(psi + sign * theta / 2))


@SETTINGS
@given(theta=angle, seg=st.integers(0, S - 1), about=st.sampled_from(["x", "y"]))
def test_cable_lengths_single_axis_by_hand(theta, seg, about):
    q = np.zeros(ROBOT.n_q)
    q[2 * seg + (1 if about == "y" else 0)] = theta
    c = np.asarray(cables(jnp.asarray(q)))
    expected = np.full((ROBOT.n_joints, 3), ROBOT.disk_spacing)
    expected[seg * J : (seg + 1) * J] = _expected_single_axis(theta, about)
    np.testing.assert_allclose(c, expected, atol=1e-13)


@SETTINGS
@given(q=q_strategy)
def test_cable_lengths_mirror_symmetry(q):
    """Mirroring x -> -x maps Rx(a) Ry(b) to Rx(a) Ry(-b) and swaps holes 1 (30 deg) and
    2 (150 deg); hole 3 (270 deg) is its own mirror image."""
    mirrored = q.at[1::2].multiply(-1.0)
    c, cm = cables(q), cables(mirrored)
    np.testing.assert_allclose(c[:, 0], cm[:, 1], atol=1e-13)
    np.testing.assert_allclose(c[:, 2], cm[:, 2], atol=1e-13)


# --------------------------------------------------------------- property tests
def test_straight_configuration_joints_on_z_axis():
    kin = fwd(jnp.zeros(ROBOT.n_q))
    heights = [s * ROBOT.segment_length + sum(H[: i + 1]) for s in range(S) for i in range(J)]
    expected = np.stack([np.zeros(12), np.zeros(12), heights], -1)
    np.testing.assert_allclose(kin.joints, expected, atol=1e-15)
    np.testing.assert_allclose(kin.end, np.eye(4) + np.diag([0, 0, 0, 0])
                               + np.pad([[1.56]], ((2, 1), (3, 0))), atol=1e-15)


@SETTINGS
@given(q=q_strategy)
def test_backbone_length_preserved(q):
    kin = fwd(q)
    pts = jnp.concatenate([jnp.zeros((1, 3)), kin.joints, kin.end_position[None]], 0)
    d = np.linalg.norm(np.diff(np.asarray(pts), axis=0), axis=1)
    expected = [H[0]] + [H[1], H[2], H[3] + H[0]] * (S - 1) + [H[1], H[2], H[3]]
    np.testing.assert_allclose(d, expected, atol=1e-13)
    assert d.sum() == pytest.approx(S * ROBOT.segment_length, abs=1e-12)


@SETTINGS
@given(qy=st.lists(angle, min_size=4, max_size=4))
def test_planar_configurations_stay_in_xz_plane(qy):
    q = jnp.zeros(ROBOT.n_q).at[1::2].set(jnp.asarray(qy))
    kin = fwd(q)
    for pts in (kin.joints, kin.key_points, kin.segment_ends[:, :3, 3]):
        np.testing.assert_allclose(pts[..., 1], 0.0, atol=1e-15)
    jac = np.asarray(end_jac(q))
    qx_cols, qy_cols = jac[:, 0::2], jac[:, 1::2]
    # qy turns about the world y axis: in-plane velocity, angular velocity along y
    np.testing.assert_allclose(qy_cols[[1, 3, 5]], 0.0, atol=1e-15)
    np.testing.assert_allclose(qy_cols[4], J, atol=1e-15)  # J coupled unit y axes
    # qx turns about an in-plane axis: out-of-plane velocity only
    np.testing.assert_allclose(qx_cols[[0, 2, 4]], 0.0, atol=1e-15)


@SETTINGS
@given(seg=st.integers(0, S - 1), idx=st.integers(0, 1), sign=st.sampled_from([-1.0, 1.0]))
def test_segment_at_limit_turns_tangent_by_pi(seg, idx, sign):
    """One segment at q = +-q_max about one axis: J q_max = pi, the tangent flips to -z."""
    q = jnp.zeros(ROBOT.n_q).at[2 * seg + idx].set(sign * QMAX)
    kin = fwd(q)
    assert J * QMAX == pytest.approx(math.pi)
    for s in range(S):
        expected = [0, 0, 1] if s < seg else [0, 0, -1]
        np.testing.assert_allclose(kin.segment_ends[s, :3, 2], expected, atol=1e-12)


@SETTINGS
@given(q=q_strategy)
def test_rotations_orthonormal(q):
    rot = np.asarray(fwd(q).segment_ends[:, :3, :3])
    np.testing.assert_allclose(rot @ np.swapaxes(rot, -1, -2), np.broadcast_to(np.eye(3), rot.shape),
                               atol=1e-13)
    np.testing.assert_allclose(np.linalg.det(rot), 1.0, atol=1e-13)
    np.testing.assert_allclose(np.asarray(fwd(q).segment_ends[:, 3]),
                               np.broadcast_to([0, 0, 0, 1.0], (S, 4)), atol=0)
