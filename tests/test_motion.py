"""The target's torque-free motion (jaxcr.motion) against an independent integration of
Euler's rigid-body equations (scipy DOP853, rtol = atol = 1e-13, float64)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from jaxcr import motion as mo
from jaxcr.target import Target

DEG = np.pi / 180
HOLD = 60.0  # s
TIMES = np.linspace(0.0, HOLD, 13)


def _target(centre=(0.4, -0.1, 0.25), axis=(0.0, 0.0, 1.0), radius=0.12, length=0.5):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return Target(centre=jnp.asarray(centre, float), axis=jnp.asarray(axis),
                  radius=jnp.asarray(radius, float), length=jnp.asarray(length, float))


def _perpendicular(a, hint=(0.3, -0.8, 0.5)):
    u = np.asarray(hint, float) - np.dot(hint, a) * a
    return u / np.linalg.norm(u)


def _tilted(a, theta):
    """A unit vector at angle ``theta`` from the unit ``a``."""
    return np.cos(theta) * a + np.sin(theta) * _perpendicular(a)


def _frame(a):
    """A right-handed rotation whose third column is ``a`` (the body's symmetry axis)."""
    e1 = _perpendicular(a, (0.6, 0.7, -0.2))
    return np.stack([e1, np.cross(a, e1), a], 1)


def _integrate(r, length, rho, R0, w_space0, times):
    """Independent oracle: body-frame Euler equations ``I dw/dt + w x (I w) = 0`` and
    ``dR/dt = R [w]_x`` from ``(R0, w(0))``; returns ``R(t) (T, 3, 3)`` and the space
    angular velocity ``R w_body (T, 3)``."""
    m = rho * np.pi * r * r * length
    inertia = np.array([m * (3 * r * r + length ** 2) / 12] * 2 + [m * r * r / 2])

    def rhs(_, y):
        w, R = y[:3], y[3:].reshape(3, 3)
        dw = -np.cross(w, inertia * w) / inertia
        hat = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
        return np.concatenate([dw, (R @ hat).ravel()])

    y0 = np.concatenate([R0.T @ w_space0, R0.ravel()])
    sol = solve_ivp(rhs, (0.0, times[-1]), y0, method="DOP853", t_eval=times,
                    rtol=1e-13, atol=1e-13)
    assert sol.success
    R = sol.y[3:].T.reshape(-1, 3, 3)
    return R, np.einsum("tij,tj->ti", R, sol.y[:3].T)


def _angle(a, b):
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, -1))


def _rotation_angle(Ra, Rb):
    """``(T,)`` the angle of ``Ra^T Rb`` (rad), accurate for small angles."""
    d = np.einsum("tji,tjk->tik", Ra, Rb)
    vee = np.stack([d[:, 2, 1] - d[:, 1, 2], d[:, 0, 2] - d[:, 2, 0], d[:, 1, 0] - d[:, 0, 1]], -1)
    return np.arctan2(np.linalg.norm(vee, axis=-1) / 2, (np.trace(d, axis1=1, axis2=2) - 1) / 2)


A0 = np.array([0.2, -0.3, 0.9]) / np.linalg.norm([0.2, -0.3, 0.9])
CASES = {
    # name: (radius, length, n, tumble rate rad/s)
    "flat spin 10 deg/s": (0.12, 0.5, _perpendicular(A0), 10 * DEG),
    "nutation 40 deg, prolate": (0.12, 0.5, _tilted(A0, 40 * DEG), 10 * DEG),
    "nutation 130 deg, oblate": (0.3, 0.1, _tilted(A0, 130 * DEG), 8 * DEG),
    "pure spin": (0.12, 0.5, A0, 5 * DEG),
}


@pytest.mark.parametrize("case", list(CASES))
def test_closed_form_matches_integrated_euler_equations(case):
    r, length, n, rate = CASES[case]
    target = _target(axis=A0, radius=r, length=length)
    motion = mo.Motion.make(velocity=(0.01, -0.02, 0.005), momentum_axis=n, tumble_rate=rate)
    R0 = _frame(A0)
    w0 = np.asarray(mo.angular_velocity(target, motion, 0.0))
    R_ode, w_ode = _integrate(r, length, mo.DENSITY, R0, w0, TIMES)

    axes = np.stack([np.asarray(mo.axis(target, motion, t)) for t in TIMES])
    rots = np.stack([np.asarray(mo.rotation(target, motion, t)) @ R0 for t in TIMES])
    ws = np.stack([np.asarray(mo.angular_velocity(target, motion, t)) for t in TIMES])
    assert _angle(axes, R_ode[:, :, 2]).max() <= 1e-9  # rad
    assert _rotation_angle(R_ode, rots).max() <= 1e-9  # rad
    assert np.abs(ws - w_ode).max() <= 1e-9  # rad/s
    # the case is what it says: the axis moves (except in pure spin), the body turns
    moved = _angle(axes[-1], A0)
    assert moved < 1e-12 if case == "pure spin" else moved > 0.1
    assert _rotation_angle(rots[:1], rots[-1:])[0] > 0.1


def test_spin_follows_from_tumble_rate_and_nutation():
    r, length, n, rate = CASES["nutation 40 deg, prolate"]
    target = _target(axis=A0, radius=r, length=length)
    motion = mo.Motion.make(momentum_axis=n, tumble_rate=rate)
    _, i_a, i_t = (float(x) for x in mo.inertia(r, length, mo.DENSITY))
    w = np.asarray(mo.angular_velocity(target, motion, 7.0))
    a = np.asarray(mo.axis(target, motion, 7.0))
    np.testing.assert_allclose(w @ a, rate * np.cos(40 * DEG) * i_t / i_a, rtol=1e-13)
    np.testing.assert_allclose(float(mo.spin_rate(target, motion)), w @ a, rtol=1e-13)
    assert abs(float(mo.inertia_ratio(target)) - i_t / i_a) < 1e-13


def test_inertia_against_quadrature():
    r, length, rho = 0.12, 0.5, 2700.0
    x, wx = np.polynomial.legendre.leggauss(8)  # exact for these polynomials
    s, z = np.meshgrid(r * (x + 1) / 2, length * x / 2, indexing="ij")
    dm = rho * 2 * np.pi * s * np.outer(wx, wx) * (r / 2) * (length / 2)  # ring masses
    mass, i_a, i_t = (float(v) for v in mo.inertia(r, length, rho))
    np.testing.assert_allclose(mass, dm.sum(), rtol=1e-13)
    np.testing.assert_allclose(i_a, (dm * s ** 2).sum(), rtol=1e-13)
    np.testing.assert_allclose(i_t, (dm * (s ** 2 / 2 + z ** 2)).sum(), rtol=1e-13)


@pytest.mark.parametrize("case", list(CASES))
def test_momentum_and_energy_are_conserved(case):
    r, length, n, rate = CASES[case]
    target = _target(axis=A0, radius=r, length=length)
    motion = mo.Motion.make(velocity=(0.01, 0.0, -0.03), momentum_axis=n, tumble_rate=rate,
                            density=1500.0)
    _, _, i_t = mo.inertia(r, length, 1500.0)
    moms = np.stack([np.asarray(mo.angular_momentum(target, motion, t)) for t in TIMES])
    energies = np.array([float(mo.kinetic_energy(target, motion, t)) for t in TIMES])
    scale = float(i_t) * rate
    np.testing.assert_allclose(moms, np.broadcast_to(scale * n, moms.shape), rtol=0,
                               atol=1e-13 * scale)  # fixed, along n, |L| = w_p I_t
    np.testing.assert_allclose(energies, energies[0], rtol=1e-13)
    assert energies[0] > 0


def test_static_motion_is_the_identity_bitwise():
    target = _target(axis=(0.3, -0.2, 0.9))
    static = mo.Motion.static()
    p = jnp.asarray([[0.5, 0.1, -0.2], [0.4, -0.1, 0.3]])
    pose = jax.jit(mo.pose)
    for t in (0.0, 0.5, 60.0, 1e6, -3.0):
        for f in (mo.pose, pose):
            moved = f(target, static, t)
            np.testing.assert_array_equal(moved.centre, target.centre)
            np.testing.assert_array_equal(moved.axis, target.axis)
            np.testing.assert_array_equal(moved.radius, target.radius)
            np.testing.assert_array_equal(moved.length, target.length)
        np.testing.assert_array_equal(mo.move_point(target, static, t, p), p)
        np.testing.assert_array_equal(mo.rotation(target, static, t), np.eye(3))
        np.testing.assert_array_equal(mo.point_velocity(target, static, t, p), 0.0)


def test_drift_is_exactly_linear():
    target = _target()
    v = np.array([0.013, -0.027, 0.004])
    motion = mo.Motion.make(velocity=v, momentum_axis=(1.0, 2.0, 0.5), tumble_rate=3 * DEG)
    c0 = np.asarray(target.centre)
    for t in (0.0, 1.5, 60.0):
        c = mo.pose(target, motion, t).centre
        np.testing.assert_array_equal(c, c0 + v * t)
        np.testing.assert_array_equal(mo.point_velocity(target, motion, t, c), v)


def test_point_velocity_is_the_rate_of_the_moved_point():
    r, length, n, rate = CASES["nutation 40 deg, prolate"]
    target = _target(axis=A0, radius=r, length=length)
    motion = mo.Motion.make(velocity=(0.02, 0.01, -0.01), momentum_axis=n, tumble_rate=rate)
    p0 = jnp.asarray([[0.5, 0.0, 0.3], [0.3, -0.2, 0.1], [0.4, -0.1, 0.5]])
    h = 1e-4
    for t in (0.0, 13.0, 47.5):
        p = mo.move_point(target, motion, t, p0)
        fd = (mo.move_point(target, motion, t + h, p0)
              - mo.move_point(target, motion, t - h, p0)) / (2 * h)
        _, exact = jax.jvp(lambda s: mo.move_point(target, motion, s, p0), (t,), (1.0,))
        v = mo.point_velocity(target, motion, t, p)
        np.testing.assert_allclose(v, fd, rtol=0, atol=1e-9)
        np.testing.assert_allclose(v, exact, rtol=0, atol=1e-14)
        # the moved points are where the rotation puts them
        np.testing.assert_allclose(
            p, mo.centre(target, motion, t)
            + (p0 - target.centre) @ np.asarray(mo.rotation(target, motion, t)).T, atol=1e-15)


def test_flat_spin_turns_the_axis_in_the_plane_normal_to_n():
    rate_deg = 10.0
    target = _target(axis=A0)
    n = _perpendicular(A0)
    motion = mo.Motion.make(momentum_axis=n, tumble_rate=rate_deg * DEG)
    assert float(mo.relative_spin(target, motion)) == pytest.approx(0.0, abs=1e-16)
    for t in np.linspace(0.0, 36.0, 10):
        assert abs(float(mo.axis(target, motion, t) @ n)) < 1e-12
    np.testing.assert_allclose(mo.axis(target, motion, 360.0 / rate_deg), A0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(mo.axis(target, motion, 180.0 / rate_deg), -A0, rtol=0, atol=1e-12)


unit_vec = st.tuples(*[st.floats(-1.0, 1.0)] * 3).filter(lambda u: np.linalg.norm(u) > 0.1)


@settings(max_examples=25, deadline=None)
@given(unit_vec, unit_vec, st.floats(-1.0, 1.0), st.floats(0.0, 600.0),
       st.floats(0.05, 0.4), st.floats(0.05, 1.0))
def test_axis_stays_unit_on_its_nutation_cone(n, a0, rate, t, r, length):
    target = _target(axis=a0, radius=r, length=length)
    motion = mo.Motion.make(momentum_axis=n, tumble_rate=rate)
    a = np.asarray(mo.axis(target, motion, t))
    n = np.asarray(motion.momentum_axis)
    assert abs(np.linalg.norm(a) - 1.0) < 1e-13
    assert abs(a @ n - np.asarray(target.axis) @ n) < 1e-13
    R = np.asarray(mo.rotation(target, motion, t))
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-13)
    np.testing.assert_allclose(R @ np.asarray(target.axis), a, atol=1e-13)


def test_jit_vmap_over_motions_matches_one_by_one():
    target = _target(axis=A0)
    rng = np.random.default_rng(0)
    motions = [mo.Motion.make(velocity=rng.normal(0, 0.02, 3), momentum_axis=rng.normal(size=3),
                              tumble_rate=rng.uniform(-0.3, 0.3), density=rng.uniform(500, 3000))
               for _ in range(6)]
    batch = jax.tree.map(lambda *x: jnp.stack(x), *motions)
    p = jnp.asarray([0.5, 0.1, 0.2])

    def state(m, t):
        moved = mo.pose(target, m, t)
        return (moved.centre, moved.axis, mo.angular_velocity(target, m, t),
                mo.point_velocity(target, m, t, p), mo.rotation(target, m, t),
                mo.angular_momentum(target, m, t))

    batched = jax.jit(jax.vmap(state, in_axes=(0, None)))(batch, 21.0)
    for i, m in enumerate(motions):
        for got, want in zip(batched, state(m, 21.0)):
            np.testing.assert_allclose(got[i], want, rtol=1e-14, atol=1e-15)
