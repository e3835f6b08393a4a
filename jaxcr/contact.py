"""Exact contact geometry: the backbone as a chain of capsules against solid shapes.

The physical robot is a chain of rigid links, each a straight tube (a *capsule*: a
segment of the backbone swept by a ball of radius ``r_CR``); the target is a *solid*
body (a finite cylinder of radius ``r_tar`` and length ``L``; spheres and capsules for
other obstacles, with boxes and a scene's obstacles in ``jaxcr.obstacles``). This module
gives, for one configuration:

* ``backbone(robot, kin)``: ``(..., V, 3)`` the backbone's vertices (base, every joint
  centre and segment end, base to tip); link ``l`` is the segment ``[V_l, V_{l+1}]``;
* signed distances of a segment to a solid cylinder (``segment_cylinder``), a sphere
  (``segment_sphere``) and a capsule's core segment (``segment_segment``): exact up to
  ``BISECTION_STEPS`` bisections on the sign of its slope for the cylinder (the signed
  distance of a convex body is convex along a segment, so the minimum is bracketed and
  the search cannot go wrong; the error is below ``6e-11`` m on a 0.13 m link), closed
  form for the others;
* ``link_clearances`` / ``clearance``: each link's (the backbone's) distance from its
  tube's surface to the solid target (m; < 0: the tube and the target overlap);
* ``self_clearance``: the smallest distance between the surfaces of two links that
  share no joint (m; < 0: the arm passes through itself);
* ``motion_bound`` and ``swept_clearance``: a conservative test of the whole path
  between two configurations (the joint-space straight line): ``motion_bound`` bounds
  how fast any point of link ``l`` can move along it (``delta_l``, from the joint rates
  and the lever arms), so the link's clearance is ``delta_l``-Lipschitz along the path
  and at least ``(c_l(q0) + c_l(q1) - delta_l) / 2`` everywhere on it.

Derivatives: the minimising segment parameter is found under ``stop_gradient`` and the
distance evaluated there, so autodiff gives the envelope-theorem derivative of the
minimum (exact wherever the minimiser is unique).

All functions broadcast over leading axes; pure ``jax.numpy``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from jaxcr import kinematics, vec
from jaxcr import target as tg
from jaxcr.robot import Robot

#: Bisection steps of ``segment_cylinder``: the bracket shrinks to 2^-30 ~ 9e-10 of the
#: segment, so the distance is within 2^-31 of the segment's length (6e-11 m on a 0.13 m
#: link) of the exact minimum.
BISECTION_STEPS = 30


# ------------------------------------------------------------------------ the backbone


def backbone(robot: Robot, kin: kinematics.Kinematics) -> jnp.ndarray:
    """``(..., V, 3)`` the backbone polyline, base to tip: the base origin, then per
    segment its ``J`` joint centres and its end (``V = 1 + S (J + 1)``; paper: 17).

    Link ``l`` (``l = 0 .. V - 2``) is the straight segment ``[V_l, V_{l+1}]`` of the
    rigid link ``h_{l mod (J+1)}`` of eq. (1)."""
    n_j = robot.joints_per_segment
    pts = [jnp.zeros_like(kin.joints[..., 0, :])]
    for j in range(robot.n_segments):
        pts += [kin.joints[..., j * n_j + i, :] for i in range(n_j)]
        pts.append(kin.segment_ends[..., j, :3, 3])
    return jnp.stack(pts, axis=-2)


def n_links(robot: Robot) -> int:
    """Links of the backbone polyline (paper: 16)."""
    return robot.n_segments * (robot.joints_per_segment + 1)


def link_lengths(robot: Robot) -> np.ndarray:
    """``(n_links,)`` the polyline's link lengths (m, static)."""
    return np.tile(np.asarray(robot.link_lengths, np.float64), robot.n_segments)


def _bodies(robot: Robot) -> np.ndarray:
    """``(n_links,)`` which rigid body each link belongs to: link ``i`` of segment ``j``
    is body ``j J + i``, so a segment's last link and the next segment's first link are
    one body (no joint between them)."""
    n_l = robot.joints_per_segment + 1
    return np.array([j * robot.joints_per_segment + i
                     for j in range(robot.n_segments) for i in range(n_l)], np.int64)


def self_pairs(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """``(first, second)`` link indices of every pair of links on rigid bodies that share
    no joint (bodies at least two apart along the chain): the pairs whose tubes may not
    overlap (static)."""
    body = _bodies(robot)
    i, j = np.triu_indices(len(body), 1)
    keep = body[j] - body[i] >= 2
    return i[keep], j[keep]


# ------------------------------------------------------------------------ point distances


def solid_cylinder_sdf(centre, axis, radius, half_length, p):
    """``(...,)`` signed distance from ``p (..., 3)`` to the solid finite cylinder
    (m; negative inside): ``target.cylinder_distance`` with no expansion, i.e.
    ``|max(w, 0)| + min(max(w_r, w_a), 0)`` with ``w = (rho - radius, |a| - half_length)``
    (``rho``, ``a``: the radial and axial coordinates of ``p``)."""
    solid = tg.Target(centre=centre, axis=axis, radius=radius, length=2 * half_length)
    return tg.cylinder_distance(solid, p)[0]


def target_sdf(target: tg.Target, p: jnp.ndarray) -> jnp.ndarray:
    """``(...,)`` signed distance from ``p`` to the solid target cylinder (m)."""
    return solid_cylinder_sdf(target.centre, target.axis, target.radius, target.length / 2, p)


def point_clearance(robot: Robot, target: tg.Target, p: jnp.ndarray):
    """``(clearance (...,), direction (..., 3))``: distance from the surface of a ball of
    radius ``r_CR`` about ``p`` to the solid target (m), exact on the end faces and rims
    too (the set within ``r_CR`` of the target is its offset, rounded at the rims), and
    the outward unit direction (``target.cylinder_distance``)."""
    dist, direction = tg.cylinder_distance(target, p)
    return dist - robot.r_cr, direction


# ------------------------------------------------------------------------ segment distances


def segment_cylinder(p0, p1, centre, axis, radius, half_length):
    """``(distance (...,), t (...,))``: the smallest signed distance of the segment
    ``p0 + t (p1 - p0)``, ``t in [0, 1]``, to the solid finite cylinder, and where.

    The signed distance ``f`` of a convex body is convex along a line, so the sign of
    any subgradient of ``f`` at ``t`` says on which side of ``t`` a minimiser lies.
    ``BISECTION_STEPS`` bisections on that sign narrow ``[0, 1]`` to a bracket of width
    ``2^-BISECTION_STEPS`` around a minimiser, and the best of its midpoint and the
    segment's ends is returned (distance error below ``2^-(BISECTION_STEPS + 1)`` times
    the segment's length: the distance is 1-Lipschitz). The bracket's lower end is the
    only state (the width after ``k`` steps is ``2^-k``), so a step is one elementwise
    kernel with one square root. On CPU a ``fori_loop`` runs it ``BISECTION_STEPS``
    times: the same values as the steps unrolled into one chain (which XLA:CPU compiled
    into a kernel per step), a smaller program, faster to compile and to run
    (docs/SPEED.md, "The bisection as a loop"); on other platforms the steps stay
    unrolled (``jax.lax.platform_dependent``). The subgradient, with the axial
    coordinate ``a(t)`` (a line in ``t``), the squared radial distance ``rho^2(t)`` (a
    quadratic), ``w_r = rho - r`` and ``w_a = |a| - h``: outside the solid
    ``f = |max(w, 0)|``, whose slope has the sign
    of ``max(w_r, 0) rho rho' + max(w_a, 0) rho |a|'`` (``rho rho'`` is the quadratic's
    half slope, no division); inside, ``f = max(w_r, w_a)`` and the larger one's slope.
    ``t`` is under ``stop_gradient``; the distance is differentiable in ``p0, p1`` and
    the cylinder (the envelope theorem's derivative)."""
    sg = jax.lax.stop_gradient
    a0, a1, c, n, r, h = (sg(jnp.asarray(x)) for x in (p0, p1, centre, axis, radius,
                                                        half_length))
    d0, dd = a0 - c, a1 - a0
    ax0, axd = vec.dot(d0, n), vec.dot(dd, n)
    u0, ud = d0 - ax0[..., None] * n, dd - axd[..., None] * n
    rho_a, rho_b, rho_c = vec.dot(u0, u0), vec.dot(u0, ud), vec.dot(ud, ud)

    def parts(t):  # rho, a, w_r, w_a at t
        rho = jnp.sqrt(jnp.maximum(rho_a + t * (2 * rho_b + t * rho_c), 0.0))
        a = ax0 + t * axd
        return rho, a, rho - r, jnp.abs(a) - h

    def slope(t):  # a subgradient of f at t, times a positive factor
        rho, a, w_r, w_a = parts(t)
        d_rho = rho_b + t * rho_c  # rho rho'
        d_ax = jnp.sign(a) * axd  # |a|'
        out = jnp.where(w_r > 0, w_r * d_rho + jnp.maximum(w_a, 0.0) * d_ax * rho, d_ax)
        return jnp.where((w_r > 0) | (w_a > 0), out, jnp.where(w_r >= w_a, d_rho, d_ax))

    def g(t):  # f(t) |f(t)|: monotone in f, one square root
        _, _, w_r, w_a = parts(t)
        inside = jnp.maximum(w_r, w_a)
        out2 = jnp.maximum(w_r, 0.0) ** 2 + jnp.maximum(w_a, 0.0) ** 2
        return jnp.where(inside > 0, out2, -inside * inside)

    shape = jnp.broadcast_shapes(jnp.shape(p0)[:-1], jnp.shape(p1)[:-1],
                                 jnp.shape(centre)[:-1], jnp.shape(radius))
    lo = jnp.zeros(shape, jnp.result_type(p0, p1))

    def bisect(k, lo):  # lo stays a dyadic fraction: no rounding in it
        mid = lo + jnp.ldexp(jnp.ones((), lo.dtype), -(k + 1))  # lo + 2^-(k+1), exact
        return jnp.where(slope(mid) < 0, mid, lo)

    def unrolled(lo):
        for k in range(BISECTION_STEPS):
            lo = bisect(k, lo)
        return lo

    # a loop on CPU; elsewhere the steps stay unrolled, as they were before the loop
    # (a GPU runs each pass of a loop as its own kernel; not measured there)
    lo = jax.lax.platform_dependent(
        lo, cpu=lambda lo: jax.lax.fori_loop(0, BISECTION_STEPS, bisect, lo),
        default=unrolled)
    t = lo + 0.5 ** (BISECTION_STEPS + 1)
    f_t, f_lo, f_hi = g(t), g(jnp.zeros_like(t)), g(jnp.ones_like(t))
    t = jnp.where(f_lo < f_t, 0.0, t)  # a minimum at an end is taken exactly there
    t = sg(jnp.where(f_hi < jnp.minimum(f_t, f_lo), 1.0, t))
    return solid_cylinder_sdf(centre, axis, radius, half_length,
                              p0 + t[..., None] * (p1 - p0)), t


def segment_point(p0, p1, c):
    """``(distance (...,), t (...,))``: distance from the point ``c`` to the segment
    ``p0 + t (p1 - p0)`` and the closest ``t`` (closed form, ``t`` under
    ``stop_gradient``)."""
    d = p1 - p0
    t = jnp.clip(vec.dot(c - p0, d) / jnp.maximum(vec.dot(d, d), 1e-30), 0.0, 1.0)
    t = jax.lax.stop_gradient(t)
    return vec.norm(p0 + t[..., None] * d - c, 1e-12), t


def segment_sphere(p0, p1, centre, radius):
    """``(distance (...,), t (...,))``: signed distance of the segment to the solid ball."""
    dist, t = segment_point(p0, p1, centre)
    return dist - radius, t


def segment_segment(p0, p1, q0, q1):
    """``(distance (...,), s (...,), t (...,))``: the distance between the segments
    ``p0 + s (p1 - p0)`` and ``q0 + t (q1 - q0)``, ``s, t in [0, 1]``, and the closest
    parameters (closed form: the unconstrained minimiser clamped, then each parameter
    re-solved against the other; parallel segments handled; ``s, t`` under
    ``stop_gradient``). Works for any dimension of the last axis."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0

    def dot(a, b):  # explicit adds: one summation order whatever the batch shape
        out = a[..., 0] * b[..., 0]
        for k in range(1, a.shape[-1]):
            out = out + a[..., k] * b[..., k]
        return out

    a, e, f = dot(d1, d1), dot(d2, d2), dot(d2, r)
    c, b = dot(d1, r), dot(d1, d2)
    tiny = 1e-30
    denom = a * e - b * b
    s = jnp.where(denom > 1e-14 * a * e, jnp.clip((b * f - c * e) / jnp.maximum(denom, tiny),
                                                  0.0, 1.0), 0.0)
    t = (b * s + f) / jnp.maximum(e, tiny)
    # t outside [0, 1]: clamp it and recompute s for the clamped t
    s = jnp.where(t < 0, jnp.clip(-c / jnp.maximum(a, tiny), 0.0, 1.0),
                  jnp.where(t > 1, jnp.clip((b - c) / jnp.maximum(a, tiny), 0.0, 1.0), s))
    t = jnp.clip(t, 0.0, 1.0)
    # a segment of zero length is a point: the other's closest point to it
    point_q = e <= 1e-30
    s = jnp.where(point_q, jnp.clip(-c / jnp.maximum(a, tiny), 0.0, 1.0), s)
    t = jnp.where(point_q, 0.0, t)
    point_p = a <= 1e-30
    s = jnp.where(point_p, 0.0, s)
    t = jnp.where(point_p, jnp.clip(f / jnp.maximum(e, tiny), 0.0, 1.0), t)
    s, t = jax.lax.stop_gradient(s), jax.lax.stop_gradient(t)
    gap = p0 + s[..., None] * d1 - (q0 + t[..., None] * d2)
    return jnp.sqrt(dot(gap, gap) + 1e-24), s, t


def segment_capsule(p0, p1, c0, c1, radius):
    """``(distance (...,), t (...,))``: signed distance of the segment to the solid
    capsule of core segment ``[c0, c1]`` and radius ``radius``."""
    dist, s, _ = segment_segment(p0, p1, c0, c1)
    return dist - radius, s


# ------------------------------------------------------------------------ the robot


def link_clearances(robot: Robot, kin: kinematics.Kinematics, target: tg.Target) -> jnp.ndarray:
    """``(..., n_links)`` each link tube's clearance from the solid target (m): the
    segment's signed distance to the cylinder minus ``r_CR``; < 0: they overlap."""
    v = backbone(robot, kin)
    centre = jnp.asarray(target.centre)[..., None, :]
    axis = jnp.asarray(target.axis)[..., None, :]
    radius = jnp.asarray(target.radius)[..., None]
    half = (jnp.asarray(target.length) / 2)[..., None]
    dist, _ = segment_cylinder(v[..., :-1, :], v[..., 1:, :], centre, axis, radius, half)
    return dist - robot.r_cr


def clearance(robot: Robot, kin: kinematics.Kinematics, target: tg.Target) -> jnp.ndarray:
    """``(...)`` the backbone's clearance from the solid target (m; < 0: collision):
    the smallest of ``link_clearances``."""
    return jnp.min(link_clearances(robot, kin, target), axis=-1)


def self_clearance(robot: Robot, kin: kinematics.Kinematics) -> jnp.ndarray:
    """``(...)`` the smallest distance between the surfaces of two link tubes on rigid
    bodies that share no joint (``self_pairs``), m; < 0: the arm passes through itself."""
    v = backbone(robot, kin)
    i, j = self_pairs(robot)
    n = v.shape[-2] - 1
    pair = np.zeros((n, n), bool)
    pair[i, j] = True
    # every link against every link, the pairs kept by a static mask: 2.6x the
    # arithmetic of the pairs alone, but no gather (3x faster on XLA:CPU; the same
    # distances to rounding: XLA writes some divisions as reciprocal products here)
    dist, _, _ = segment_segment(v[..., :-1, None, :], v[..., 1:, None, :],
                                 v[..., None, :-1, :], v[..., None, 1:, :])
    dist = jnp.where(pair, dist, jnp.inf)
    return jnp.min(dist, axis=(-2, -1)) - 2 * robot.r_cr


# ------------------------------------------------------------------------ the swept path


def lever_arms(robot: Robot) -> np.ndarray:
    """``(n_links, N)`` arc length (m) from joint ``n`` to the distal end of link ``l``
    along the backbone, 0 where the joint is not proximal to the link (static)."""
    ends = np.cumsum(link_lengths(robot))  # arc length of each link's distal end
    n_l = robot.joints_per_segment + 1
    joint_s = np.array([ends[j * n_l + i] for j in range(robot.n_segments)
                        for i in range(robot.joints_per_segment)])  # joint after link i
    arm = ends[:, None] - joint_s[None, :]
    return np.where(arm > 0, arm, 0.0)


def motion_bound(robot: Robot, kin: kinematics.Kinematics, dq: jnp.ndarray) -> jnp.ndarray:
    """``(..., n_links)`` a bound on how far any point of each link moves (m) along the
    joint-space straight line from ``q`` (``kin``: its kinematics) to ``q + dq``
    (``dq (..., 2S)``; ``kin`` may have fewer leading axes and broadcasts).

    Joint ``n`` turns at the rate ``a_n = |(dq_x, dq_y)|`` of its segment (its two axes
    are orthogonal), so a point ``p`` distal to it moves at most
    ``sum_n a_n |p - P_n|``, and ``|p - P_n|`` grows along the path by at most
    ``sum_{m >= n} a_m s(m, p)`` (``s``: arc length, ``lever_arms``). With
    ``r_ln = max(|V_l - P_n|, |V_{l+1} - P_n|)`` at ``q`` (a link is a segment, so its
    farthest point from ``P_n`` is an end), every point of link ``l`` moves at most
    ``V0_l + V1_l`` per unit of the path: ``V0_l = sum_n a_n r_ln`` and
    ``V1_l = sum_m a_m s(m, l) sum_{n <= m} a_n``. That speed bound, over a path of
    unit length, is the returned distance (and the Lipschitz constant of each link's
    clearance along the path, ``swept_clearance``)."""
    arms = lever_arms(robot)
    mask = jnp.asarray(arms > 0, dq.dtype)  # (L, N): joint n moves link l
    v = backbone(robot, kin)  # (..., V, 3)
    near = vec.norm(v[..., :-1, None, :] - kin.joints[..., None, :, :])  # (..., L, N)
    far = vec.norm(v[..., 1:, None, :] - kin.joints[..., None, :, :])
    reach = jnp.maximum(near, far) * mask
    rate = jnp.sqrt(dq[..., 0::2] ** 2 + dq[..., 1::2] ** 2)  # (..., S)
    a = jnp.repeat(rate, robot.joints_per_segment, axis=-1)  # (..., N)
    # explicit adds over the joints (a reduce's order may depend on the batch shape, and
    # a lane's result must not)
    before, acc = [], jnp.zeros_like(a[..., 0])
    for n in range(a.shape[-1]):
        acc = acc + a[..., n]
        before.append(acc)  # sum_{m <= n} a_m
    arms = jnp.asarray(arms, dq.dtype)
    v0 = jnp.zeros_like(reach[..., 0])
    v1 = jnp.zeros_like(reach[..., 0])
    for n in range(a.shape[-1]):
        v0 = v0 + a[..., n, None] * reach[..., n]
        v1 = v1 + (a[..., n] * before[n])[..., None] * arms[:, n]
    return v0 + v1


def swept_clearance(c_from: jnp.ndarray, c_to: jnp.ndarray, delta: jnp.ndarray) -> jnp.ndarray:
    """``(...)`` a lower bound on the backbone's clearance over the whole path between
    two configurations: ``min_l (c_l(q0) + c_l(q1) - delta_l) / 2`` (``c``, ``delta``:
    ``(..., n_links)`` from ``link_clearances`` and ``motion_bound``), never above the
    ends' clearances."""
    bound = 0.5 * (c_from + c_to - delta)
    return jnp.min(jnp.minimum(bound, jnp.minimum(c_from, c_to)), axis=-1)
