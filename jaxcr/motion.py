"""The target's free motion: drift and torque-free tumble, in closed form (ours).

Not yet used by the planner. The target (``jaxcr.target.Target``: a *solid,
homogeneous* finite cylinder of radius ``r``, length ``L`` and density ``rho``) floats
free of torque. Every function takes the target **at t = 0** (``target``: centre
``c0``, unit axis ``a0``) and a ``Motion``, and returns the state at time ``t`` (s);
all are pure ``jax.numpy`` on one lane (``vmap`` over targets, motions or times).

**Frame.** Everything is in the servicer's frame, treated as *inertial* (our
assumption): no orbital relative-motion terms (Clohessy-Wiltshire), no rotation of the
servicer's frame. Both grow with ``n_orbit t`` (LEO: ``n_orbit ~ 1.1e-3 rad/s``), so the
model is meant for holds of a minute or so.

**Mass properties** (``inertia``; solid cylinder about its centroid)::

    m = rho pi r^2 L,   I_a = m r^2 / 2,   I_t = m (3 r^2 + L^2) / 12
    I_t / I_a = (3 r^2 + L^2) / (6 r^2)          (independent of rho)

**Drift.** No force: the centre moves at constant velocity ``v``,
``c(t) = c0 + v t``.

**Tumble** (Euler's equations of a torque-free axisymmetric rigid body; e.g. Landau &
Lifshitz, *Mechanics*, section 33, or Goldstein, *Classical Mechanics*, section 5.6). The
angular momentum ``L_vec = |L_vec| n`` is fixed in space (``n``:
``Motion.momentum_axis``). Writing ``w = w_perp + (w . a) a``, ``L_vec = I_t w +
(I_a - I_t) (w . a) a``, so::

    w(t) = w_p n + w_s a(t),                     w_p = |L_vec| / I_t   (tumble rate)
    da/dt = w x a = w_p n x a                   -> a(t) = Rot(n, w_p t) a0
    n . a = cos(theta) constant                  (theta: the nutation angle)
    w . a = |L_vec| cos(theta) / I_a = w_p cos(theta) I_t / I_a        (``spin_rate``)
    w_s   = w . a - w_p cos(theta) = w_p cos(theta) (I_t / I_a - 1)   (``relative_spin``)
    R(t)  = Rot(n, w_p t) Rot(a0, w_s t) R0      (``rotation``: R(t) R0^T)

``Rot(u, phi) x = x + sin(phi) u x x + 2 sin^2(phi / 2) u x (u x x)`` (Rodrigues). The
composed rotation's angular velocity is ``w_p n + Rot(n, w_p t) (w_s a0) = w_p n + w_s
a(t)``, the ``w`` above. A body point moves at ``v + w(t) x (p - c(t))``
(``point_velocity``). So ``(n, w_p)`` fixes the whole rotation: the own-axis spin is not
free for a torque-free body, it follows from ``w_p`` and ``theta`` (``spin_rate``).
Cases: flat spin (``n`` perpendicular to ``a0``, ``theta = pi/2``: the axis turns in the
plane normal to ``n``, ``w_s = 0``); pure spin (``theta = 0``: the axis stands still, the
body spins about it at ``w_p I_t / I_a``); general nutation in between (the axis sweeps
the cone of half-angle ``theta`` about ``n``). The density enters only the mass and the
momentum (``|L_vec| = w_p I_t``), not the motion.

**Static motion** (``Motion.static()``: zero drift, zero tumble) leaves the target
where it is, exactly: ``c0 + 0 t`` and Rodrigues with ``phi = 0`` (``sin 0 = 0``,
``2 sin^2 0 = 0``) give back ``c0`` and ``a0`` value for value, for every finite ``t``
(a ``-0.0`` component may come back as ``+0.0``).

Checked against a numerical integration of Euler's equations in the body frame
(``tests/test_motion.py``: ``python -m pytest tests/test_motion.py``).
"""

from __future__ import annotations

import jax.numpy as jnp

from jaxcr import struct, vec
from jaxcr.target import Target

#: Default density (kg/m^3): solid aluminium, our assumption for a homogeneous body.
#: A real target (a spent stage, a satellite) is mostly hollow: its mass and momentum
#: are then overstated and its ``I_t / I_a`` differs (a thin shell: ``(6 r^2 + L^2) /
#: (12 r^2)``). Only the mass and momentum depend on it, not the motion.
DENSITY = 2700.0


@struct.dataclass
class Motion:
    """A free-floating target's motion relative to the servicer (every field a leaf).

    Attributes:
      velocity: ``(3,)`` the centre's constant drift ``v`` (m/s).
      momentum_axis: ``(3,)`` unit ``n``, the fixed direction of the angular momentum.
      tumble_rate: ``()`` ``w_p = |L_vec| / I_t`` (rad/s), the axis's precession rate
        about ``n`` (flat spin: the rate the axis turns at).
      density: ``()`` ``rho`` (kg/m^3) of the solid cylinder (default ``DENSITY``, ours);
        mass and momentum only.
    """

    velocity: jnp.ndarray
    momentum_axis: jnp.ndarray
    tumble_rate: jnp.ndarray
    density: jnp.ndarray

    @classmethod
    def make(cls, velocity=(0.0, 0.0, 0.0), momentum_axis=(0.0, 0.0, 1.0),
             tumble_rate=0.0, density=DENSITY, dtype=None) -> "Motion":
        """A ``Motion`` from plain numbers; ``momentum_axis`` is normalised (any nonzero
        vector)."""
        return cls(velocity=jnp.asarray(velocity, dtype),
                   momentum_axis=vec.unit(jnp.asarray(momentum_axis, dtype)),
                   tumble_rate=jnp.asarray(tumble_rate, dtype),
                   density=jnp.asarray(density, dtype))

    @classmethod
    def static(cls, dtype=None) -> "Motion":
        """Zero drift, zero tumble: ``pose`` returns the target's centre and axis
        unchanged (value for value) at every ``t``."""
        return cls.make(dtype=dtype)


# ------------------------------------------------------------------- mass properties


def inertia(radius, length, density=DENSITY):
    """``(m, I_a, I_t)`` of the solid homogeneous cylinder (kg, kg m^2, kg m^2): mass,
    moment of inertia about its axis and about a transverse axis through its centroid.

    ``m = rho pi r^2 L``, ``I_a = m r^2 / 2``, ``I_t = m (3 r^2 + L^2) / 12``."""
    mass = density * jnp.pi * radius ** 2 * length
    return mass, mass * radius ** 2 / 2, mass * (3 * radius ** 2 + length ** 2) / 12


def inertia_ratio(target: Target) -> jnp.ndarray:
    """``()`` ``I_t / I_a = (3 r^2 + L^2) / (6 r^2)`` (> 1: prolate, < 1: oblate)."""
    r2 = target.radius ** 2
    return (3 * r2 + target.length ** 2) / (6 * r2)


# ---------------------------------------------------------------------- rotations


def rotate(u: jnp.ndarray, angle: jnp.ndarray, x: jnp.ndarray) -> jnp.ndarray:
    """``(..., 3)`` ``Rot(u, angle) x`` (Rodrigues) for a unit ``u (..., 3)``, ``angle``
    (rad; broadcasting); ``angle = 0`` returns ``x`` value for value."""
    s = jnp.sin(angle)[..., None]
    h = (2 * jnp.sin(angle / 2) ** 2)[..., None]
    ux = vec.cross(u, x)
    return x + s * ux + h * vec.cross(u, ux)


def rotation_matrix(u: jnp.ndarray, angle: jnp.ndarray) -> jnp.ndarray:
    """``(..., 3, 3)`` ``Rot(u, angle) = I + sin K + 2 sin^2(angle/2) K^2``, ``K = [u]_x``,
    ``K^2 = u u^T - I``."""
    s = jnp.sin(angle)
    h = 2 * jnp.sin(angle / 2) ** 2
    u0, u1, u2 = u[..., 0], u[..., 1], u[..., 2]
    rows = [
        [1 - h + h * u0 * u0, h * u0 * u1 - s * u2, h * u0 * u2 + s * u1],
        [h * u1 * u0 + s * u2, 1 - h + h * u1 * u1, h * u1 * u2 - s * u0],
        [h * u2 * u0 - s * u1, h * u2 * u1 + s * u0, 1 - h + h * u2 * u2],
    ]
    return jnp.stack([jnp.stack(r, -1) for r in rows], -2)


# ------------------------------------------------------------------------ the motion


def cos_nutation(target: Target, motion: Motion) -> jnp.ndarray:
    """``()`` ``cos(theta) = n . a0`` (constant in time)."""
    return vec.dot(motion.momentum_axis, target.axis)


def spin_rate(target: Target, motion: Motion) -> jnp.ndarray:
    """``()`` ``w . a = w_p cos(theta) I_t / I_a`` (rad/s): the spin about the target's
    own axis, fixed by ``(w_p, theta)`` for a torque-free body; constant in time."""
    return motion.tumble_rate * cos_nutation(target, motion) * inertia_ratio(target)


def relative_spin(target: Target, motion: Motion) -> jnp.ndarray:
    """``()`` ``w_s = w_p cos(theta) (I_t / I_a - 1)`` (rad/s): the body's spin about
    its axis relative to the precessing frame (``R(t) = Rot(n, w_p t) Rot(a0, w_s t) R0``)."""
    return motion.tumble_rate * cos_nutation(target, motion) * (inertia_ratio(target) - 1)


def centre(target: Target, motion: Motion, t) -> jnp.ndarray:
    """``(3,)`` ``c(t) = c0 + v t`` (m)."""
    return target.centre + motion.velocity * t


def axis(target: Target, motion: Motion, t) -> jnp.ndarray:
    """``(3,)`` unit ``a(t) = Rot(n, w_p t) a0``."""
    return rotate(motion.momentum_axis, motion.tumble_rate * t, target.axis)


def pose(target: Target, motion: Motion, t) -> Target:
    """The ``Target`` at time ``t`` (s): centre ``c(t)``, axis ``a(t)``; radius and length
    unchanged. A static ``Motion`` returns the centre and axis values unchanged."""
    return target.replace(centre=centre(target, motion, t), axis=axis(target, motion, t))


def rotation(target: Target, motion: Motion, t) -> jnp.ndarray:
    """``(3, 3)`` ``R(t) R0^T = Rot(n, w_p t) Rot(a0, w_s t)``: the body's rotation from
    its attitude at ``t = 0`` (any initial attitude ``R0`` whose symmetry axis is ``a0``;
    the body's attitude is ``rotation(...) @ R0``)."""
    precess = rotation_matrix(motion.momentum_axis, motion.tumble_rate * t)
    spin = rotation_matrix(target.axis, relative_spin(target, motion) * t)
    return vec.matmul(precess, spin)


def move_point(target: Target, motion: Motion, t, p: jnp.ndarray) -> jnp.ndarray:
    """``(..., 3)`` where the body point at ``p (..., 3)`` at ``t = 0`` is at ``t`` (m):
    ``c(t) + Rot(n, w_p t) Rot(a0, w_s t) (p - c0)``."""
    spun = rotate(target.axis, relative_spin(target, motion) * t, p - target.centre)
    return centre(target, motion, t) + rotate(motion.momentum_axis, motion.tumble_rate * t, spun)


def angular_velocity(target: Target, motion: Motion, t) -> jnp.ndarray:
    """``(3,)`` ``w(t) = w_p n + w_s a(t)`` (rad/s, servicer frame)."""
    return (motion.tumble_rate * motion.momentum_axis
            + relative_spin(target, motion) * axis(target, motion, t))


def point_velocity(target: Target, motion: Motion, t, p: jnp.ndarray) -> jnp.ndarray:
    """``(..., 3)`` velocity (m/s) of the body point *now* at ``p (..., 3)`` (time ``t``):
    ``v + w(t) x (p - c(t))``."""
    w = angular_velocity(target, motion, t)
    return motion.velocity + vec.cross(w, p - centre(target, motion, t))


def angular_momentum(target: Target, motion: Motion, t) -> jnp.ndarray:
    """``(3,)`` ``L_vec = I_t w + (I_a - I_t) (w . a) a`` (kg m^2/s) about the centre,
    evaluated from the state at ``t`` (so its constancy, ``= w_p I_t n``, is a check of
    the closed form, not an assumption of it)."""
    _, i_a, i_t = inertia(target.radius, target.length, motion.density)
    w, a = angular_velocity(target, motion, t), axis(target, motion, t)
    return i_t * w + ((i_a - i_t) * vec.dot(w, a))[..., None] * a


def kinetic_energy(target: Target, motion: Motion, t) -> jnp.ndarray:
    """``()`` ``m |v|^2 / 2 + w . L_vec / 2`` (J), from the state at ``t``."""
    mass, _, _ = inertia(target.radius, target.length, motion.density)
    w = angular_velocity(target, motion, t)
    return (mass * vec.dot(motion.velocity, motion.velocity)
            + vec.dot(w, angular_momentum(target, motion, t))) / 2
