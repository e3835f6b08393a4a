"""Static obstacles besides the target (ours; docs/MODEL.md "Obstacles (ours)").

A lane's world may hold solid spheres, capsules and boxes beside the target, fixed in the
arm's base (mount) frame (``Obstacles``; a scene's ``Scene.obstacles``). This module
gives their exact distances from the robot's link tubes, the same capsules of radius
``r_CR`` about the backbone links that ``jaxcr.contact`` uses for the target:

* ``segment_box`` / ``box_sdf``: the exact signed distance of a segment / a point to a
  solid box (any rotation), in a fixed number of closed-form steps; spheres and capsules
  are ``contact.segment_sphere`` / ``contact.segment_capsule`` (closed form);
* ``obstacle_link_clearances`` / ``obstacle_clearance``: each link tube's clearance from
  the nearest obstacle, and the backbone's (m; < 0: overlap);
* ``point_obstacles``: a ball's clearance about a point from the nearest obstacle and its
  outward direction (the caging objective's key points, the slide).

The swept-path certificate of ``contact.swept_clearance`` holds for them unchanged (a
link's clearance from a static set is ``delta_l``-Lipschitz along the path, with the
arm's own ``contact.motion_bound``). A kind with no obstacle is left out of the traced
program (the counts are static shapes); ``present`` says whether there is any.

All functions broadcast over leading axes of the robot's points; ``Obstacles`` is one
lane's (no lane axis). Pure ``jax.numpy``.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from jaxcr import contact, kinematics, struct, vec
from jaxcr.contact import segment_capsule, segment_point, segment_sphere
from jaxcr.robot import Robot

@struct.dataclass
class Obstacles:
    """Static obstacles besides the target, in the arm's base (mount) frame (ours;
    docs/MODEL.md "Obstacles (ours)"): solid spheres, capsules and boxes.

    One lane's obstacles (no lane axis; a batch of lanes adds a leading axis to every
    leaf). The counts are the arrays' shapes, so they are static under ``jit``: a kind
    with none is left out of the traced program, and a scene with no obstacle at all
    has ``Scene.obstacles = None`` (``scene.obstacles``).

    Attributes:
      sphere_centre: ``(Ns, 3)`` (m). sphere_radius: ``(Ns,)`` (m).
      capsule_start, capsule_end: ``(Nc, 3)`` the core segment's end points (m).
      capsule_radius: ``(Nc,)`` (m).
      box_centre: ``(Nb, 3)`` (m). box_rotation: ``(Nb, 3, 3)`` the box's axes as the
      columns of a rotation matrix (box frame -> base frame). box_half: ``(Nb, 3)`` the
      half-extents along those axes (m).
    """

    sphere_centre: jnp.ndarray
    sphere_radius: jnp.ndarray
    capsule_start: jnp.ndarray
    capsule_end: jnp.ndarray
    capsule_radius: jnp.ndarray
    box_centre: jnp.ndarray
    box_rotation: jnp.ndarray
    box_half: jnp.ndarray

    @staticmethod
    def make(spheres=(), capsules=(), boxes=(), dtype=np.float64) -> "Obstacles":
        """Obstacles from plain numbers (numpy leaves): ``spheres`` of ``(centre,
        radius)``, ``capsules`` of ``(start, end, radius)``, ``boxes`` of ``(centre,
        half_extents, rotation)`` (``rotation``: a rotation vector, axis times angle in
        rad, Rodrigues; ``(0, 0, 0)`` = axis-aligned)."""
        def arr(rows, shape):
            return np.asarray(rows, dtype).reshape((len(rows),) + shape)
        return Obstacles(
            sphere_centre=arr([s[0] for s in spheres], (3,)),
            sphere_radius=arr([s[1] for s in spheres], ()),
            capsule_start=arr([c[0] for c in capsules], (3,)),
            capsule_end=arr([c[1] for c in capsules], (3,)),
            capsule_radius=arr([c[2] for c in capsules], ()),
            box_centre=arr([b[0] for b in boxes], (3,)),
            box_rotation=arr([rotation_matrix(b[2]) for b in boxes], (3, 3)),
            box_half=arr([b[1] for b in boxes], (3,)))

    @property
    def counts(self) -> tuple[int, int, int]:
        """``(Ns, Nc, Nb)`` (static: the leaves' shapes, lane axis or not)."""
        return (self.sphere_radius.shape[-1], self.capsule_radius.shape[-1],
                self.box_half.shape[-2])


def rotation_matrix(rotvec) -> np.ndarray:
    """``(3, 3)`` the rotation of the rotation vector ``rotvec`` (rad; Rodrigues, numpy)."""
    r = np.asarray(rotvec, np.float64)
    angle = float(np.linalg.norm(r))
    if angle == 0.0:
        return np.eye(3)
    k = r / angle
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * kx + (1.0 - math.cos(angle)) * (kx @ kx)


def present(obstacles: Obstacles | None) -> bool:
    """Whether there is any obstacle (static: from the shapes)."""
    return obstacles is not None and sum(obstacles.counts) > 0


def _sqrt0(x):
    """``sqrt(max(x, 0))`` with a finite derivative at 0 (exact: no epsilon added)."""
    pos = x > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, x, 1.0)), 0.0)


def box_sdf(centre, rotation, half, p):
    """``(...,)`` signed distance from ``p (..., 3)`` to the solid box (m; negative
    inside): ``|max(w, 0)| + min(max_k w_k, 0)`` with ``w = |x| - half``, ``x`` the
    point in the box's frame (``x_k = (p - centre) . R[:, k]``). Exact (closed form)."""
    d = p - centre
    w = [jnp.abs(vec.dot(d, rotation[..., :, k])) - half[..., k] for k in range(3)]
    out = _sqrt0(sum(jnp.maximum(wk, 0.0) ** 2 for wk in w))
    inside = jnp.minimum(jnp.maximum(jnp.maximum(w[0], w[1]), w[2]), 0.0)
    return out + inside


def segment_box(p0, p1, centre, rotation, half):
    """``(distance (...,), t (...,))``: the smallest signed distance of the segment
    ``p0 + t (p1 - p0)``, ``t in [0, 1]``, to the solid box (``box_sdf``), and where.

    Exact, in a fixed number of closed-form steps (no iteration to convergence). In the
    box's frame the point is ``x(t) = u + t v``, and

    * outside, the squared distance ``f(t) = sum_k relu(|x_k(t)| - h_k)^2`` is convex,
      once differentiable and quadratic between the (at most 6) parameters where some
      ``x_k(t) = +-h_k``: with those and ``0, 1`` sorted (8 points, 7 pieces), each
      piece's own quadratic is minimised in closed form and clipped to the piece, and
      the smallest ``f`` of the 7 is the exact minimum (the minimiser lies in one
      piece, where ``f`` is that quadratic);
    * inside, ``g(t) = max_k |x_k(t)| - h_k`` is the maximum of 6 lines, convex and
      piecewise linear, so its minimum over ``[0, 1]`` is at an end or where two of the
      lines cross (15 pairs): the smallest ``g`` over those 17 parameters.

    The segment touches the box iff ``min g <= 0``; then the signed distance is
    ``min g`` (the deepest point's), else ``sqrt(min f)``. ``t`` is under
    ``stop_gradient``; the distance (``box_sdf`` at ``t``) is differentiable."""
    sg = jax.lax.stop_gradient
    a0, a1, c, rot, h = (sg(jnp.asarray(x)) for x in (p0, p1, centre, rotation, half))
    d0, dd = a0 - c, a1 - a0
    u = [vec.dot(d0, rot[..., :, k]) for k in range(3)]
    v = [vec.dot(dd, rot[..., :, k]) for k in range(3)]
    hk = [h[..., k] for k in range(3)]
    shape = jnp.broadcast_shapes(*(jnp.shape(x) for x in u + v + hk))
    u = [jnp.broadcast_to(x, shape) for x in u]
    v = [jnp.broadcast_to(x, shape) for x in v]
    hk = [jnp.broadcast_to(x, shape) for x in hk]
    zero, one = jnp.zeros(shape, u[0].dtype), jnp.ones(shape, u[0].dtype)

    def crossing(num, den):  # the parameter where a line meets 0, in [0, 1] (0 if none)
        ok = den != 0
        return jnp.clip(jnp.where(ok, num / jnp.where(ok, den, 1.0), 0.0), 0.0, 1.0)

    def f(t):  # the squared distance outside the box at t
        return sum(jnp.maximum(jnp.abs(u[k][..., None] + t * v[k][..., None])
                               - hk[k][..., None], 0.0) ** 2 for k in range(3))

    # outside: the pieces between the sorted breakpoints
    breaks = [zero, one] + [crossing(s * hk[k] - u[k], v[k]) for k in range(3) for s in (1, -1)]
    pts = jnp.sort(jnp.stack(breaks, -1), axis=-1)  # (..., 8)
    lo, hi = pts[..., :-1], pts[..., 1:]  # (..., 7)
    mid = 0.5 * (lo + hi)
    a_q, b_q = jnp.zeros_like(mid), jnp.zeros_like(mid)
    for k in range(3):
        x = u[k][..., None] + mid * v[k][..., None]
        sign = jnp.where(x > hk[k][..., None], 1.0, jnp.where(x < -hk[k][..., None], -1.0, 0.0))
        alpha = sign * u[k][..., None] - jnp.abs(sign) * hk[k][..., None]
        beta = sign * v[k][..., None]
        a_q, b_q = a_q + beta * beta, b_q + alpha * beta
    star = jnp.where(a_q > 0, -b_q / jnp.where(a_q > 0, a_q, 1.0), lo)
    cand = jnp.clip(star, lo, hi)  # (..., 7)
    f_c = f(cand)
    best = jnp.argmin(f_c, axis=-1)
    t_out = jnp.take_along_axis(cand, best[..., None], -1)[..., 0]

    # inside: the lines +-x_k - h_k, their crossings
    lines = [(s * u[k] - hk[k], s * v[k]) for k in range(3) for s in (1, -1)]
    ts = [zero, one] + [crossing(lines[i][0] - lines[j][0], lines[j][1] - lines[i][1])
                        for i in range(6) for j in range(i + 1, 6)]
    ts = jnp.stack(ts, -1)  # (..., 17)
    g_c = jnp.max(jnp.stack([a[..., None] + ts * b[..., None] for a, b in lines], -1), -1)
    inner = jnp.argmin(g_c, axis=-1)
    t_in = jnp.take_along_axis(ts, inner[..., None], -1)[..., 0]
    g_min = jnp.take_along_axis(g_c, inner[..., None], -1)[..., 0]
    t = sg(jnp.where(g_min <= 0, t_in, t_out))
    return box_sdf(centre, rotation, half, p0 + t[..., None] * (p1 - p0)), t


def _link_obstacle(p0, p1, obstacles: Obstacles) -> jnp.ndarray:
    """``(..., N)`` the signed distances of the segments ``[p0, p1] (..., 3)`` to every
    obstacle (spheres, capsules, boxes, in that order; kinds with none left out)."""
    a, b = p0[..., None, :], p1[..., None, :]
    out = []
    n_s, n_c, n_b = obstacles.counts
    if n_s:
        out.append(segment_sphere(a, b, obstacles.sphere_centre, obstacles.sphere_radius)[0])
    if n_c:
        out.append(segment_capsule(a, b, obstacles.capsule_start, obstacles.capsule_end,
                                   obstacles.capsule_radius)[0])
    if n_b:
        out.append(segment_box(a, b, obstacles.box_centre, obstacles.box_rotation,
                               obstacles.box_half)[0])
    return jnp.concatenate(out, -1)


def obstacle_link_clearances(robot: Robot, kin: kinematics.Kinematics,
                             obstacles: Obstacles) -> jnp.ndarray:
    """``(..., n_links)`` each link tube's clearance from the nearest obstacle (m; the
    segment's exact signed distance to each solid obstacle, the smallest, minus
    ``r_CR``; < 0: they overlap). ``obstacles``: one lane's (``present``)."""
    v = contact.backbone(robot, kin)
    return jnp.min(_link_obstacle(v[..., :-1, :], v[..., 1:, :], obstacles), -1) - robot.r_cr


def obstacle_clearance(robot: Robot, kin: kinematics.Kinematics,
                       obstacles: Obstacles) -> jnp.ndarray:
    """``(...)`` the backbone's clearance from every obstacle (m; < 0: collision)."""
    return jnp.min(obstacle_link_clearances(robot, kin, obstacles), axis=-1)


def point_obstacles(robot: Robot, obstacles: Obstacles, p: jnp.ndarray):
    """``(clearance (...,), direction (..., 3))``: the clearance of the ball of radius
    ``r_CR`` about each point ``p (..., 3)`` from the nearest obstacle (m; exact), and
    the outward unit direction of that obstacle's distance there (its gradient in
    ``p``). For the caging objective's and the slide's key points."""
    q = p[..., None, :]
    dists, dirs = [], []
    n_s, n_c, n_b = obstacles.counts
    if n_s:
        d = q - obstacles.sphere_centre
        dists.append(vec.norm(d, 1e-12) - obstacles.sphere_radius)
        dirs.append(vec.unit(d))
    if n_c:
        _, t = segment_point(obstacles.capsule_start, obstacles.capsule_end, q)
        near = obstacles.capsule_start + t[..., None] * (obstacles.capsule_end
                                                          - obstacles.capsule_start)
        d = q - near
        dists.append(vec.norm(d, 1e-12) - obstacles.capsule_radius)
        dirs.append(vec.unit(d))
    if n_b:
        rot, half = obstacles.box_rotation, obstacles.box_half
        dists.append(box_sdf(obstacles.box_centre, rot, half, q))
        d = q - obstacles.box_centre
        x = jnp.stack([vec.dot(d, rot[..., :, k]) for k in range(3)], -1)
        w = jnp.abs(x) - half
        outside = jnp.max(w, -1) > 0
        g_out = jnp.sign(x) * jnp.maximum(w, 0.0)
        g_in = jnp.where(x >= 0, 1.0, -1.0) * (jnp.arange(3) == jnp.argmax(w, -1)[..., None])
        local = vec.unit(jnp.where(outside[..., None], g_out, g_in))
        dirs.append(vec.matvec(rot, local))
    dist, direction = jnp.concatenate(dists, -1), jnp.concatenate(dirs, -2)
    k = jnp.argmin(dist, -1)
    best = jnp.take_along_axis(dist, k[..., None], -1)[..., 0]
    way = jnp.take_along_axis(direction, k[..., None, None], -2)[..., 0, :]
    return best - robot.r_cr, way
