"""A free-floating servicer: the arm's mass model, the spacecraft it is mounted on, and
how that base moves when the arm moves with zero momentum (ours; the paper's stated
future work, "the influence of floating bases").

In orbit nothing holds the base: with no external force or torque and the system at rest
at the start, the total linear and angular momentum stay zero, so every joint motion
turns and shifts the base (Umetani and Yoshida 1989, the generalized Jacobian; Wilde et
al., Front. Robot. AI 2018). This module gives

* the **mass model** (``Servicer``, every number a leaf): each rigid link a thin-walled
  tube of the arm's radius ``r_CR``; the base a uniform cube whose mass is
  ``mass_ratio`` times the arm's, the arm mounted at the centre of its top face;
* the **momentum** of the system, ``momentum``, and the base twist that makes it zero
  for given joint rates, ``base_twist`` (closed form: the linear part keeps the system's
  centre of mass still, the angular part solves a 3x3 system);
* the base **pose** integrated on SE(3) over one planning period, ``advance``, with the
  joints moving at a constant rate (the straight line in joint space the planner's
  certificates assume);
* the target **as the moved base sees it**, ``view``: every kinematic quantity of the
  package (key points, contact, metrics) lives in the arm's mount frame, so a moved base
  is the same as the target moved the opposite way in that frame. Contact and metrics
  stay exact: a rigid motion preserves every distance.

Frames: the mount frame is the arm's base frame ``{1,0}`` (``jaxcr.kinematics``); a
``Pose`` is that frame in the inertial frame (where the target is given). At the start
the two coincide. A twist ``(v, w)`` is the mount frame's origin velocity and angular
velocity, both in mount-frame coordinates.

One lane, pure ``jax.numpy``; ``vmap`` for batches.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from jaxcr import contact, kinematics, struct, vec
from jaxcr import motion as mo
from jaxcr import target as tg
from jaxcr.robot import Robot

#: Documented defaults of the mass model (the paper's Table 1 is lost): aluminium links
#: (kg/m^3), a 3 mm tube wall (m), a base 20 times the arm's mass, a 1 m cube (m).
DENSITY, WALL, MASS_RATIO, BASE_SIZE = 2700.0, 0.003, 20.0, 1.0


@struct.dataclass
class Servicer:
    """The mass model of the arm and its base (every field a leaf; SI units).

    Attributes:
      density: ``()`` density of the links' material (kg/m^3; aluminium 2700).
      wall: ``()`` wall thickness of each link's tube (m; outer radius ``r_CR``). The
        joints' crosses, disks and cables are not modelled separately: raise ``density``
        or ``wall`` to carry them.
      mass_ratio: ``()`` base mass over the arm's mass (``arm_mass``).
      base_size: ``()`` side of the base, a uniform cube (m); the arm is mounted at the
        centre of its top face, so the base's centre of mass is ``(0, 0, -base_size/2)``
        in the mount frame.
    """

    density: jnp.ndarray
    wall: jnp.ndarray
    mass_ratio: jnp.ndarray
    base_size: jnp.ndarray

    @classmethod
    def make(cls, density=DENSITY, wall=WALL, mass_ratio=MASS_RATIO, base_size=BASE_SIZE,
             dtype=None) -> "Servicer":
        """A ``Servicer`` of scalar leaves of ``dtype`` (``None``: JAX's default float)."""
        f = lambda x: jnp.asarray(x, dtype)  # noqa: E731
        return cls(f(density), f(wall), f(mass_ratio), f(base_size))


@struct.dataclass
class Pose:
    """The mount frame in the inertial frame (one lane).

    Attributes:
      rotation: ``(3, 3)`` its axes in inertial coordinates.
      position: ``(3,)`` its origin (m).
    """

    rotation: jnp.ndarray
    position: jnp.ndarray

    @classmethod
    def identity(cls, dtype=None) -> "Pose":
        """The pose at the start: the mount frame is the inertial frame (``dtype``
        ``None``: JAX's default float)."""
        return cls(jnp.eye(3, dtype=dtype), jnp.zeros(3, dtype))


class Bodies(tuple):
    """``(mass (B,), com (..., B, 3), rotation (..., B, 3, 3), inertia (B, 3))``: the
    base (body 0) and the links (bodies 1..L) -- mass (kg), centre of mass in the mount
    frame (m), body axes, principal moments about the centre of mass in the body axes
    (kg m^2; the body axes are principal)."""


def links(robot: Robot, servicer: Servicer) -> tuple[jnp.ndarray, jnp.ndarray]:
    """``(mass (L,), inertia (L, 3))`` of the links: a tube of outer radius ``r_CR``,
    inner ``r_i = r_CR - wall`` and length ``h_l``: ``m = rho pi (r^2 - r_i^2) h``,
    ``I_z = m (r^2 + r_i^2) / 2`` about its axis, ``I_x = I_y = m (3 (r^2 + r_i^2) +
    h^2) / 12`` about a transverse axis through its centre."""
    h = jnp.asarray(contact.link_lengths(robot), servicer.density.dtype)
    r = robot.r_cr
    ri = jnp.maximum(r - servicer.wall, 0.0)
    s2 = r ** 2 + ri ** 2
    m = servicer.density * jnp.pi * (r ** 2 - ri ** 2) * h
    i_t = m * (3 * s2 + h ** 2) / 12
    return m, jnp.stack([i_t, i_t, m * s2 / 2], -1)


def arm_mass(robot: Robot, servicer: Servicer) -> jnp.ndarray:
    """``()`` the arm's mass (kg; defaults: about 2.7 kg)."""
    return jnp.sum(links(robot, servicer)[0])


def bodies_mass(robot: Robot, servicer: Servicer) -> Bodies:
    """The ``Bodies``' masses and inertias (``com`` and ``rotation`` left ``None``)."""
    m_l, i_l = links(robot, servicer)
    m_b = servicer.mass_ratio * jnp.sum(m_l)
    i_b = m_b * servicer.base_size ** 2 / 6
    return Bodies((jnp.concatenate([m_b[None], m_l]), None, None,
                   jnp.concatenate([jnp.stack([i_b, i_b, i_b])[None], i_l])))


def bodies(robot: Robot, servicer: Servicer, q: jnp.ndarray) -> Bodies:
    """The ``Bodies`` at configuration ``q (..., 2S)``."""
    mass, _, _, inertia = bodies_mass(robot, servicer)
    rot, origin = kinematics.link_frames(robot, q)
    h = jnp.asarray(contact.link_lengths(robot), q.dtype)
    com = origin + h[:, None] * rot[..., :, :, 2] / 2
    zero = jnp.zeros((), q.dtype)
    base_com = jnp.broadcast_to(jnp.stack([zero, zero, -servicer.base_size / 2]),
                                com.shape[:-2] + (1, 3)).astype(q.dtype)
    base_rot = jnp.broadcast_to(jnp.eye(3, dtype=q.dtype), rot.shape[:-3] + (1, 3, 3))
    return Bodies((mass, jnp.concatenate([base_com, com], -2),
                   jnp.concatenate([base_rot, rot], -3), inertia))


def _world_inertia(rotation: jnp.ndarray, inertia: jnp.ndarray) -> jnp.ndarray:
    """``(..., B, 3, 3)`` ``R diag(I) R^T``."""
    return vec.matmul(rotation * inertia[..., None, :], jnp.swapaxes(rotation, -1, -2))


def _vee(m: jnp.ndarray) -> jnp.ndarray:
    """``(..., 3)`` the vector of the skew part of ``m (..., 3, 3)``."""
    return 0.5 * jnp.stack([m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0],
                            m[..., 1, 0] - m[..., 0, 1]], -1)


def _rates(robot: Robot, servicer: Servicer, q: jnp.ndarray, qdot: jnp.ndarray):
    """The bodies at ``q`` and, for joint rates ``qdot`` with the base still, each
    body's centre-of-mass velocity and angular velocity (one forward-mode pass)."""
    def geometry(x):
        b = bodies(robot, servicer, x)
        return b[1], b[2]

    (com, rot), (dcom, drot) = jax.jvp(geometry, (q,), (qdot,))
    omega = _vee(vec.matmul(drot, jnp.swapaxes(rot, -1, -2)))
    mass, _, _, inertia = bodies_mass(robot, servicer)
    return Bodies((mass, com, rot, inertia)), dcom, omega


def momentum(robot: Robot, servicer: Servicer, q: jnp.ndarray, qdot: jnp.ndarray,
             v: jnp.ndarray, w: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
    """``(P (3,), L (3,))``: the system's linear momentum (kg m/s) and its angular momentum
    about the system's centre of mass (kg m^2/s), in mount-frame coordinates, for joint
    rates ``qdot (2S,)`` (rad/s) and the base twist ``(v, w)`` (m/s, rad/s; module
    docstring). Body ``i`` moves at ``v + w x c_i + dc_i/dq qdot`` and turns at
    ``w + omega_i(qdot)``."""
    (mass, com, rot, inertia), dcom, omega = _rates(robot, servicer, q, qdot)
    vel = v + vec.cross(w, com) + dcom
    p = jnp.sum(mass[:, None] * vel, 0)
    c = jnp.sum(mass[:, None] * com, 0) / jnp.sum(mass)
    spin = vec.matvec(_world_inertia(rot, inertia), w + omega)
    ang = jnp.sum(mass[:, None] * vec.cross(com - c, vel) + spin, 0)
    return p, ang


def base_twist(robot: Robot, servicer: Servicer, q: jnp.ndarray,
               qdot: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
    """``(v (3,), w (3,))``: the base twist that keeps the total momentum zero for joint
    rates ``qdot`` (``momentum(...) = 0``; linear in ``qdot``; the generalized Jacobian's
    base part ``-H_b^-1 H_bq qdot``).

    With ``d_i = c_i - c`` (``c`` the system's centre of mass, ``M`` its mass):
    ``w = -I_sys^-1 sum_i (m_i d_i x dc_i + I_i omega_i)``,
    ``I_sys = sum_i (I_i + m_i (|d_i|^2 1 - d_i d_i^T))``, and ``v = -(w x c + sum_i m_i
    dc_i / M)`` (the centre of mass stands still)."""
    (mass, com, rot, inertia), dcom, omega = _rates(robot, servicer, q, qdot)
    total = jnp.sum(mass)
    c = jnp.sum(mass[:, None] * com, 0) / total
    d = com - c
    i_w = _world_inertia(rot, inertia)
    eye = jnp.eye(3, dtype=q.dtype)
    i_sys = jnp.sum(i_w + mass[:, None, None] * (vec.dot(d, d)[:, None, None] * eye
                                                 - d[:, :, None] * d[:, None, :]), 0)
    h = jnp.sum(mass[:, None] * vec.cross(d, dcom) + vec.matvec(i_w, omega), 0)
    w = -jnp.linalg.solve(i_sys, h)
    v = -(vec.cross(w, c) + jnp.sum(mass[:, None] * dcom, 0) / total)
    return v, w


def centre_of_mass(robot: Robot, servicer: Servicer, q: jnp.ndarray) -> jnp.ndarray:
    """``(3,)`` the system's centre of mass in the mount frame (m)."""
    mass, com = bodies(robot, servicer, q)[:2]
    return jnp.sum(mass[:, None] * com, 0) / jnp.sum(mass)


def exp_so3(theta: jnp.ndarray) -> jnp.ndarray:
    """``(3, 3)`` the rotation of rotation vector ``theta (3,)`` (Rodrigues; exact at 0)."""
    angle = vec.norm(theta)
    u = theta / jnp.where(angle > 0, angle, 1.0)
    return mo.rotation_matrix(u, angle)


def log_angle(rotation: jnp.ndarray) -> jnp.ndarray:
    """``()`` the angle (rad) of a rotation matrix, robust near 0 (from the skew part and
    the trace together)."""
    s = vec.norm(_vee(rotation))
    c = 0.5 * (jnp.trace(rotation, axis1=-2, axis2=-1) - 1)
    return jnp.arctan2(s, c)


def quaternion(rotation: jnp.ndarray) -> jnp.ndarray:
    """``(..., 4)`` the unit quaternion ``(w, x, y, z)``, ``w >= 0``, of ``rotation``
    (Shepperd's method: the largest of the four candidates, so no division by ~0)."""
    r = rotation
    t = jnp.trace(r, axis1=-2, axis2=-1)
    cands = jnp.stack([
        jnp.stack([1 + t, r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0],
                   r[..., 1, 0] - r[..., 0, 1]], -1),
        jnp.stack([r[..., 2, 1] - r[..., 1, 2], 1 + 2 * r[..., 0, 0] - t,
                   r[..., 0, 1] + r[..., 1, 0], r[..., 0, 2] + r[..., 2, 0]], -1),
        jnp.stack([r[..., 0, 2] - r[..., 2, 0], r[..., 0, 1] + r[..., 1, 0],
                   1 + 2 * r[..., 1, 1] - t, r[..., 1, 2] + r[..., 2, 1]], -1),
        jnp.stack([r[..., 1, 0] - r[..., 0, 1], r[..., 0, 2] + r[..., 2, 0],
                   r[..., 1, 2] + r[..., 2, 1], 1 + 2 * r[..., 2, 2] - t], -1),
    ], -2)
    diag = jnp.stack([t, r[..., 0, 0], r[..., 1, 1], r[..., 2, 2]], -1)
    best = jnp.argmax(diag, -1)
    qv = jnp.take_along_axis(cands, best[..., None, None], -2)[..., 0, :]
    qv = qv / jnp.sqrt(jnp.sum(qv * qv, -1))[..., None]
    return qv * jnp.where(qv[..., :1] < 0, -1.0, 1.0)


def path(robot: Robot, servicer: Servicer, pose: Pose, q: jnp.ndarray, q_next: jnp.ndarray,
         substeps: int) -> tuple[jnp.ndarray, Pose]:
    """The base's poses along one period in which the joints move at a constant rate from
    ``q`` to ``q_next`` (the period's length cancels: the base's motion depends on the
    joint path only): ``(qs (n + 1, 2S), poses (n + 1,))`` at the nodes ``q + k/n (q_next -
    q)``, ``k = 0..n``, ``n = substeps`` (``Options.base_substeps``); node 0 is ``pose``.

    Attitude: midpoint steps on SO(3), ``R_{k+1} = R_k exp(w(q_{k+1/2}) / n)`` with
    ``w = base_twist(q_{k+1/2}, q_next - q)`` (second order). Position: exact given the
    attitude, from the still centre of mass ``C``: ``p_k = C - R_k c(q_k)``
    (``centre_of_mass``)."""
    dq = q_next - q
    fixed = pose.position + pose.rotation @ centre_of_mass(robot, servicer, q)

    def substep(rot, k):
        mid = q + (k + 0.5) / substeps * dq
        _, w = base_twist(robot, servicer, mid, dq)
        new = rot @ exp_so3(w / substeps)
        return new, new

    ks = jnp.arange(substeps, dtype=q.dtype)
    _, rots = jax.lax.scan(substep, pose.rotation, ks)
    rots = jnp.concatenate([pose.rotation[None], rots])
    qs = q + (jnp.arange(substeps + 1, dtype=q.dtype) / substeps)[:, None] * dq
    qs = qs.at[-1].set(q_next)
    coms = jax.vmap(lambda x: centre_of_mass(robot, servicer, x))(qs[1:])
    positions = jnp.concatenate([pose.position[None],
                                 fixed - vec.matvec(rots[1:], coms)])
    return qs, Pose(rots, positions)


def advance(robot: Robot, servicer: Servicer, pose: Pose, q: jnp.ndarray,
            q_next: jnp.ndarray, substeps: int) -> Pose:
    """The base pose at the end of the period of ``path``."""
    _, poses = path(robot, servicer, pose, q, q_next, substeps)
    return jax.tree.map(lambda x: x[-1], poses)


def reaction(robot: Robot, servicer: Servicer, q: jnp.ndarray,
             d: jnp.ndarray) -> tuple[Pose, jnp.ndarray]:
    """The base's displacement for a small joint increment ``d (2S,)``, to first order
    in ``d``: ``(Pose(1 + [w]_x, v), w)`` relative to where the base is, with ``(v, w) =
    base_twist(q, d)`` (the joints' path over one period, whatever its length). What the
    reaction-aware planner differentiates (``Options.reaction = "aware"``): ``jax.jacfwd``
    at ``d = 0`` gives the generalized Jacobian, and only the first order enters it (the
    rotation is left linear so the derivative at ``w = 0`` stays finite)."""
    v, w = base_twist(robot, servicer, q, d)
    skew = jnp.stack([jnp.stack([0 * w[0], -w[2], w[1]]), jnp.stack([w[2], 0 * w[0], -w[0]]),
                      jnp.stack([-w[1], w[0], 0 * w[0]])])
    return Pose(jnp.eye(3, dtype=q.dtype) + skew, v), w


def view(pose: Pose, target: tg.Target) -> tg.Target:
    """``target`` (inertial frame) in the mount frame of a base at ``pose``:
    ``c' = R^T (c - p)``, ``a' = R^T a``."""
    rt = pose.rotation.T
    return target.replace(centre=rt @ (target.centre - pose.position), axis=rt @ target.axis)


def to_inertial(pose: Pose, p: jnp.ndarray) -> jnp.ndarray:
    """``(..., 3)`` mount-frame points ``p`` in the inertial frame: ``R p + p_0``."""
    return vec.matvec(pose.rotation, p) + pose.position


def motion_bound(pose: Pose, moved: Pose, target: tg.Target) -> jnp.ndarray:
    """``()`` a bound (m) on how far any point of ``target`` (inertial frame) moves in the
    mount frame while the base goes from ``pose`` to ``moved``, to first order in the
    motion: ``|dp| + theta (|c' - p| + sqrt(r^2 + (L/2)^2))`` with ``theta`` the angle of
    the relative rotation and ``c'`` the target's centre. Added to the planner's
    per-period certificates like the target's own motion (``planner.physics``)."""
    rel = Pose(pose.rotation.T @ moved.rotation, pose.rotation.T @ (moved.position - pose.position))
    reach = vec.norm(view(pose, target).centre) + jnp.sqrt(target.radius ** 2
                                                          + (target.length / 2) ** 2)
    theta = log_angle(rel.rotation)
    return vec.norm(rel.position) + theta * (reach + vec.norm(rel.position))


def attitude_vector(rotation: jnp.ndarray) -> jnp.ndarray:
    """``(3,)`` the rotation vector (rad) of ``rotation`` (angle times unit axis; its
    angle below pi)."""
    angle = log_angle(rotation)
    s = _vee(rotation)
    n = vec.norm(s)
    return s * jnp.where(n > 1e-12, angle / jnp.where(n > 1e-12, n, 1.0), 1.0)
