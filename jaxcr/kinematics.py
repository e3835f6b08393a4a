"""Forward and differential kinematics of the Hooke-joint continuum robot.

Pure ``jax.numpy``; every function accepts ``q`` with any leading batch axes
``(..., 2 n_segments)`` and broadcasts over them. Conventions (docs/MODEL.md):
world = base frame {1,0}; the robot points along +z at q = 0; a joint is
``Rx(qx) @ Ry(qy)`` post-multiplied (eq. 1); ``q = [q1x, q1y, ..., q4x, q4y]``.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from jaxcr import vec
from jaxcr.robot import Robot


class Kinematics(NamedTuple):
    """Everything forward kinematics gives for one configuration (batched on ``...``).

    Attributes:
      joints: ``(..., N, 3)`` Hooke joint centres, base to tip (N = 12).
      x_axes: ``(..., N, 3)`` world direction of each joint's first axis ``x_n`` (eq. 11).
      y_axes: ``(..., N, 3)`` world direction of each joint's second axis ``y_n`` (eq. 12).
      segment_ends: ``(..., S, 4, 4)`` homogeneous transforms ``{j,end}`` in the base frame (eq. 2-3).
      key_points: ``(..., K, 3)`` backbone key points, base to tip (K = 120).
    """

    joints: jnp.ndarray
    x_axes: jnp.ndarray
    y_axes: jnp.ndarray
    segment_ends: jnp.ndarray
    key_points: jnp.ndarray

    @property
    def end(self) -> jnp.ndarray:
        """``(..., 4, 4)`` the end pose ``0T_end`` (eq. 3)."""
        return self.segment_ends[..., -1, :, :]

    @property
    def end_position(self) -> jnp.ndarray:
        """``(..., 3)`` the end point ``P_end``."""
        return self.segment_ends[..., -1, :3, 3]

    @property
    def segment_end_positions(self) -> jnp.ndarray:
        """``(..., S + 1, 3)`` base origin followed by every segment end ``P_{j,end}``."""
        ends = self.segment_ends[..., :3, 3]
        base = jnp.zeros_like(ends[..., :1, :])
        return jnp.concatenate([base, ends], axis=-2)


def _rot_x(angle: jnp.ndarray) -> jnp.ndarray:
    c, s = jnp.cos(angle), jnp.sin(angle)
    o, z = jnp.ones_like(c), jnp.zeros_like(c)
    return jnp.stack(
        [jnp.stack([o, z, z], -1), jnp.stack([z, c, -s], -1), jnp.stack([z, s, c], -1)], -2
    )


def _rot_y(angle: jnp.ndarray) -> jnp.ndarray:
    c, s = jnp.cos(angle), jnp.sin(angle)
    o, z = jnp.ones_like(c), jnp.zeros_like(c)
    return jnp.stack(
        [jnp.stack([c, z, s], -1), jnp.stack([z, o, z], -1), jnp.stack([-s, z, c], -1)], -2
    )


def _homogeneous(rot: jnp.ndarray, pos: jnp.ndarray) -> jnp.ndarray:
    top = jnp.concatenate([rot, pos[..., :, None]], axis=-1)
    bottom = jnp.broadcast_to(
        jnp.array([0.0, 0.0, 0.0, 1.0], dtype=rot.dtype), top.shape[:-2] + (1, 4)
    )
    return jnp.concatenate([top, bottom], axis=-2)


def _check_q(robot: Robot, q: jnp.ndarray) -> jnp.ndarray:
    q = jnp.asarray(q)
    if q.shape[-1:] != (robot.n_q,):
        raise ValueError(f"q: expected shape (..., {robot.n_q}), got {q.shape}")
    return q


def _links(robot: Robot, q: jnp.ndarray):
    """Chain the joints; returns joints, axes, link frames and segment ends (eq. 1-3)."""
    h = robot.link_lengths
    n_j = robot.joints_per_segment
    rot = jnp.broadcast_to(jnp.eye(3, dtype=q.dtype), q.shape[:-1] + (3, 3))
    pos = jnp.zeros(q.shape[:-1] + (3,), dtype=q.dtype)
    joints, x_axes, y_axes, link_rot, link_pos, seg_ends = [], [], [], [], [], []
    for j in range(robot.n_segments):
        r_x = _rot_x(q[..., 2 * j])
        r_xy = vec.matmul(r_x, _rot_y(q[..., 2 * j + 1]))
        link_rot.append(rot)
        link_pos.append(pos)
        for i in range(n_j):
            pos = pos + h[i] * rot[..., :, 2]  # Trans_z(h_{i}) of eq. (1)
            joints.append(pos)
            x_axes.append(rot[..., :, 0])  # eq. (11)
            y_axes.append(vec.matmul(rot, r_x)[..., :, 1])  # eq. (12)
            rot = vec.matmul(rot, r_xy)
            link_rot.append(rot)
            link_pos.append(pos)
        pos = pos + h[n_j] * rot[..., :, 2]  # j,3 T_{j,end} = Trans_z(h3)
        seg_ends.append(_homogeneous(rot, pos))
    stack = lambda xs: jnp.stack(xs, axis=-2)  # noqa: E731
    return (
        stack(joints),
        stack(x_axes),
        stack(y_axes),
        jnp.stack(link_rot, axis=-3),
        stack(link_pos),
        jnp.stack(seg_ends, axis=-3),
    )


def forward(robot: Robot, q: jnp.ndarray) -> Kinematics:
    """Forward kinematics, eq. (1)-(3), plus the key points.

    Args:
      robot: the robot's parameters.
      q: ``(..., 2 S)`` coupled joint angles in radians.

    Returns:
      ``Kinematics`` with joints ``(..., N, 3)``, segment ends ``(..., S, 4, 4)`` and
      key points ``(..., K, 3)``.
    """
    q = _check_q(robot, q)
    joints, x_axes, y_axes, link_rot, link_pos, seg_ends = _links(robot, q)
    _, offset = robot.key_point_layout()
    offset = jnp.asarray(offset, dtype=q.dtype)
    # static slices per link instead of a gather (gathers are slow on CPU)
    key_points = jnp.concatenate(
        [
            link_pos[..., l, None, :] + offset[a:b, None] * link_rot[..., l, None, :, 2]
            for l, (a, b) in enumerate(robot.key_point_slices())
            if b > a
        ],
        axis=-2,
    )
    return Kinematics(joints, x_axes, y_axes, seg_ends, key_points)


def link_frames(robot: Robot, q: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
    """Every rigid link's frame, base to tip (eq. 1-2): ``(rot (..., L, 3, 3), origin
    (..., L, 3))``, ``L = n_segments (J + 1)`` (``contact.n_links``). Link ``l``'s origin
    is its proximal end (the segment base or the joint before it) and it runs along its
    frame's ``z`` axis for its length (``contact.link_lengths``)."""
    q = _check_q(robot, q)
    _, _, _, link_rot, link_pos, _ = _links(robot, q)
    return link_rot, link_pos


def segment_end_points(robot: Robot, q: jnp.ndarray) -> jnp.ndarray:
    """``(..., S + 1, 3)`` the base origin and every segment end ``P_{j,end}`` (eq. 1-3).

    The chain of ``forward`` without the key points, so forward-mode derivatives through
    it (``jax.jacfwd`` over the 2S joints, as ``fields.posture_gradient`` takes) stay cheap.
    """
    q = _check_q(robot, q)
    ends = _links(robot, q)[5][..., :3, 3]
    base = jnp.zeros_like(ends[..., :1, :])
    return jnp.concatenate([base, ends], axis=-2)


def _couple(robot: Robot, cols_x: jnp.ndarray, cols_y: jnp.ndarray) -> jnp.ndarray:
    """Sum the per-joint columns of each segment (eq. 13-19).

    ``cols_*``: ``(..., R, N)`` per-joint columns; returns ``(..., R, 2 S)`` ordered
    ``[q1x, q1y, q2x, ...]``.
    """
    n_j = robot.joints_per_segment
    # explicit per-segment sums: a reduction over a size-3 axis is slow on CPU
    seg_sum = lambda c, j: sum(c[..., j * n_j + i] for i in range(n_j))  # noqa: E731
    cols = [seg_sum(c, j) for j in range(robot.n_segments) for c in (cols_x, cols_y)]
    return jnp.stack(cols, axis=-1)


def point_jacobian_columns(kin: Kinematics, point: jnp.ndarray, n_joints_before: int):
    """Per-joint linear and angular columns for a point behind ``n_joints_before`` joints.

    Eq. (9)-(12): ``J_nx^(v) = x_n x (P - P_n)``, ``J_nx^(w) = x_n`` (same for y).
    Joints at or beyond ``n_joints_before`` do not move the point (zero columns).

    Returns ``(jv_x, jv_y, jw_x, jw_y)``, each ``(..., 3, N)``.
    """
    n = kin.joints.shape[-2]
    mask = (jnp.arange(n) < n_joints_before).astype(kin.joints.dtype)[:, None]
    lever = point[..., None, :] - kin.joints  # (..., N, 3)
    jv_x = vec.cross(kin.x_axes, lever) * mask
    jv_y = vec.cross(kin.y_axes, lever) * mask
    jw_x = kin.x_axes * mask
    jw_y = kin.y_axes * mask
    t = lambda a: jnp.swapaxes(a, -1, -2)  # noqa: E731
    return t(jv_x), t(jv_y), t(jw_x), t(jw_y)


def end_jacobian(robot: Robot, q: jnp.ndarray, kin: Kinematics | None = None) -> jnp.ndarray:
    """The coupled geometric Jacobian of the end, eq. (7)-(19).

    Args:
      q: ``(..., 2 S)``. kin: ``forward(robot, q)`` if already computed.

    Returns:
      ``(..., 6, 2 S)``: rows 0-2 linear velocity of ``P_end``, rows 3-5 angular velocity
      of the end frame, both in the base frame.
    """
    q = _check_q(robot, q)
    kin = forward(robot, q) if kin is None else kin
    jv_x, jv_y, jw_x, jw_y = point_jacobian_columns(kin, kin.end_position, robot.n_joints)
    jv = _couple(robot, jv_x, jv_y)
    jw = _couple(robot, jw_x, jw_y)
    return jnp.concatenate([jv, jw], axis=-2)


def _joints_before_key_points(robot: Robot) -> np.ndarray:
    """``(K,)`` number of joints proximal to each key point (static)."""
    link, _ = robot.key_point_layout()
    n_links = robot.joints_per_segment + 1
    seg, local = np.divmod(link, n_links)
    return seg * robot.joints_per_segment + local


def key_point_jacobians(
    robot: Robot, q: jnp.ndarray, kin: Kinematics | None = None
) -> jnp.ndarray:
    """Coupled linear Jacobians of every key point, ``J_i^(v)`` of eq. (34).

    Returns ``(..., K, 3, 2 S)``. Builds all K Jacobians; the planner uses the cheaper
    ``key_point_jacobian_transpose`` instead.
    """
    q = _check_q(robot, q)
    kin = forward(robot, q) if kin is None else kin
    before = jnp.asarray(_joints_before_key_points(robot))
    n = robot.n_joints
    mask = (jnp.arange(n)[None, :] < before[:, None]).astype(q.dtype)  # (K, N)
    lever = kin.key_points[..., :, None, :] - kin.joints[..., None, :, :]  # (..., K, N, 3)
    jv_x = vec.cross(kin.x_axes[..., None, :, :], lever) * mask[..., None]
    jv_y = vec.cross(kin.y_axes[..., None, :, :], lever) * mask[..., None]
    t = lambda a: jnp.swapaxes(a, -1, -2)  # noqa: E731
    return _couple(robot, t(jv_x), t(jv_y))


def key_point_jacobian_transpose(
    robot: Robot, q: jnp.ndarray, forces: jnp.ndarray, kin: Kinematics | None = None
) -> jnp.ndarray:
    """``sum_i F_i^T J_i^(v)`` over the key points (the repulsive term of eq. 34).

    Without building K Jacobians: joint n's share is the moment about its centre of
    all forces distal to it, ``M_n = sum_{i > n} (P_i - P_n) x F_i``, projected on its
    axes (``x_n . M_n``, ``y_n . M_n``) -- the identity ``(a x r) . F = a . (r x F)``.
    Distal sums are suffix sums because key points are ordered base to tip.

    Args:
      forces: ``(..., K, 3)`` force on each key point (N).

    Returns:
      ``(..., 2 S)`` joint-space vector (the coupled generalized forces).
    """
    q = _check_q(robot, q)
    kin = forward(robot, q) if kin is None else kin
    moments = vec.cross(kin.key_points, forces)  # (..., K, 3) P_i x F_i
    # Distal sums, component-major (..., 3, K) so reductions run over the minor axis:
    # sum the points in groups of g (g divides every link's point count, so a group never
    # straddles a joint), accumulate the groups from the tip, and let each joint read the
    # suffix sum at its first distal group. (A cumsum or a 0/1 contraction over all K
    # points is several times slower on CPU.)
    counts = [b - a for a, b in robot.key_point_slices()]
    g = int(np.gcd.reduce([c for c in counts if c > 0]))
    n_groups = robot.n_key_points // g
    first = np.searchsorted(
        _joints_before_key_points(robot), np.arange(robot.n_joints), side="right"
    ) // g

    def distal(x):  # (..., K, 3) -> (..., N, 3)
        parts = jnp.swapaxes(x, -1, -2).reshape(x.shape[:-2] + (3, n_groups, g))
        # explicit adds, not a reduce: a fixed summation order whatever the batch shape,
        # so a lane's result does not depend on which lanes share its batch
        grouped = parts[..., 0]
        for j in range(1, g):
            grouped = grouped + parts[..., j]
        acc, suffix = jnp.zeros_like(grouped[..., 0]), {}
        for k in range(n_groups - 1, -1, -1):
            acc = acc + grouped[..., k]
            suffix[k] = acc
        return jnp.stack([suffix[int(k)] for k in first], axis=-2)

    total_f = distal(forces)
    moment = distal(moments)
    moment = moment - vec.cross(kin.joints, total_f)
    gx = vec.dot(kin.x_axes, moment)[..., None, :]
    gy = vec.dot(kin.y_axes, moment)[..., None, :]
    return _couple(robot, gx, gy)[..., 0, :]


def cable_lengths(robot: Robot, q: jnp.ndarray) -> jnp.ndarray:
    """Driving-cable lengths between the two disks of every joint, eq. (4)-(6).

    Holes lie on a circle of radius ``r_t`` at ``pi/6 + 2 pi (k-1)/3``; the hole on
    link i-1 sits ``h/2`` before joint i and the hole on link i ``h/2`` after it, so at
    q = 0 every length equals ``h`` (``disk_spacing``).

    Returns ``(..., N, 3)``: joint n (base to tip), cable k = 1..3.
    """
    q = _check_q(robot, q)
    r, h = robot.cable_hole_radius, robot.disk_spacing
    ang = jnp.pi / 6 + 2 * jnp.pi / 3 * jnp.arange(3)
    ring = jnp.stack([jnp.cos(ang), jnp.sin(ang), jnp.zeros(3)], -1).astype(q.dtype) * r
    up = jnp.array([0.0, 0.0, 1.0], dtype=q.dtype) * (h / 2)
    p_near = ring + up  # eq. (4), hole on link i in frame {j,i}
    p_far_rel = ring - up  # eq. (5) relative to joint i (h_{i-1} - h/2 in frame {j,i-1})
    qx = q[..., 0::2]
    qy = q[..., 1::2]
    rot = vec.matmul(_rot_x(qx), _rot_y(qy))  # (..., S, 3, 3)
    moved = vec.matvec(rot[..., :, None, :, :], p_near)  # (..., S, 3, 3)
    lengths = vec.norm(moved - p_far_rel)  # eq. (6), (..., S, 3)
    return jnp.repeat(lengths, robot.joints_per_segment, axis=-2)
