"""Grasping geometry and grasping workspace (Sections 3.2, 3.3 and 4.1).

The last ``n_grasp`` segments (the *grasping* segments) curl around the target like a
gripper; the first ``n_arr = n_segments - n_grasp`` (the *delivery* segments) carry them
to it. Curled with every joint turned by ``2 alpha``, the grasping segments form a
polygon whose inscribed circle has radius ``r_grasp`` (``tan(alpha) = h_v / r_grasp``,
eq. 24-26). The grasping workspace (eq. 20-22) is the union, over the delivery
segments' configurations, of a solid torus around the z axis of the delivery segment's
end frame {arr,end}: core (major) radius ``r_grasp``, tube (minor) radius
``r' = r_grasp - r_CR - r_tar``.

Conventions: lengths in metres, angles in radians; ``h_v = robot.link_lengths[0]``
(= h0 = h1/2, half the joint spacing); ``J = robot.joints_per_segment``. Structural
quantities (``n_grasp``, ``n_arr``, ``r_tar_range``) are Python numbers computed from
concrete inputs; ``r_grasp``, ``r_prime``, ``gap_chord`` and ``torus_distance`` are pure
``jax.numpy`` and jit/vmap-able in their array arguments once ``n`` is given.

Length: one module because eq. (20)-(26) are one construction -- ``n_grasp``, ``r_grasp``
and the workspace torus all follow from the same curled-polygon geometry.
"""

from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
import optax

from jaxcr import kinematics
from jaxcr.robot import Robot

_BISECTION_STEPS = 80
_METHODS = ("exact", "taylor")


# --------------------------------------------------------------------------- n_grasp
def l_cr(robot: Robot, bend=None):
    """Arc length ``l_CR`` of the inner tangent circle of one segment (Section 3.2).

    With every joint of the segment turned by ``bend``, the segment's backbone is a
    polygon of J sides of length ``2 h_v`` tangent to a circle of radius
    ``h_v / tan(bend / 2)``; the arc it covers is ``J * bend * h_v / tan(bend / 2)``.
    ``bend -> 0`` gives the segment length ``2 J h_v`` (0.39 m for the paper);
    ``bend = q_max`` gives the shortest, conservative arc (0.3537 m), hence the paper's
    ``l_CR in [0.3537, 0.3900]``.

    Args:
      robot: the robot.
      bend: joint turn (rad), scalar or array; ``None`` means ``robot.q_max``.

    Returns:
      ``l_CR`` in metres, same shape as ``bend``.
    """
    bend = robot.q_max if bend is None else bend
    # numpy for concrete values: the config checks call this before any run, and op by
    # op in jax.numpy every operation would be a compilation of its own
    xp = jnp if isinstance(bend, jax.core.Tracer) else np
    b = xp.asarray(bend, dtype=jnp.result_type(float))
    small = xp.abs(b) < 1e-6
    safe = xp.where(small, 1.0, b)
    ratio = xp.where(small, 2.0 - b**2 / 6.0, safe / xp.tan(safe / 2))  # x / tan(x/2)
    return robot.joints_per_segment * robot.link_lengths[0] * ratio


def n_grasp(robot: Robot, r_tar: float, l_cr_bend=None) -> int:
    """Number of grasping segments, eq. (23): ``ceil((r_tar + r_CR) pi / l_CR) + 1``.

    The ceiling counts the segments needed to wrap half the target's (link-radius
    expanded) circumference; the ``+ 1`` is the paper's extra segment against collisions.

    Args:
      r_tar: target radius (m), a concrete Python/NumPy scalar.
      l_cr_bend: joint turn used for ``l_CR`` (``None``: ``q_max``, conservative).

    Returns:
      ``n_grasp`` as a Python ``int``.

    Raises:
      ValueError: if ``r_tar <= 0`` or if fewer than one delivery segment would remain.
    """
    r_tar = float(r_tar)
    if not r_tar > 0:
        raise ValueError(f"r_tar: expected a positive target radius, got {r_tar}")
    length = float(l_cr(robot, l_cr_bend))
    n = math.ceil((r_tar + float(robot.r_cr)) * math.pi / length) + 1  # eq. (23)
    if n > robot.n_segments - 1:
        raise ValueError(
            f"r_tar = {r_tar} m needs n_grasp = {n} grasping segments (eq. 23) but the robot "
            f"has {robot.n_segments} segments and needs at least one delivery segment"
        )
    return n


def n_arr(robot: Robot, r_tar: float) -> int:
    """Number of delivery segments, ``N_CR = n_arr + n_grasp`` (Section 3.2)."""
    return robot.n_segments - n_grasp(robot, r_tar)


# --------------------------------------------------------------------------- r_grasp
def _tan(alpha: jnp.ndarray, method: str) -> jnp.ndarray:
    if method == "exact":
        return jnp.tan(alpha)
    if method == "taylor":
        return alpha + alpha**3 / 3.0  # third-order Taylor expansion of tan
    raise ValueError(f"method: expected one of {_METHODS}, got {method!r}")


@functools.partial(jax.jit, static_argnames=("n", "method"))
def _alpha_root_jit(robot: Robot, r_tar, n: int, method: str) -> jnp.ndarray:
    return _alpha_root(robot, r_tar, n, method)


def _alpha_root(robot: Robot, r_tar, n: int, method: str) -> jnp.ndarray:
    """Solve ``(h_v / tan(alpha) - r_CR) sin(phi) = r_tar``, ``phi = pi - J n alpha``.

    Eq. (25)-(26) (eq. 25 as printed, ``2 phi = 2 pi - 6 n alpha``, is this for J = 3).
    The left side decreases on ``alpha in [pi/(2 J n), pi/(J n)]`` (phi from pi/2 to 0),
    from ``h_v/tan - r_CR`` down to 0, so a bisection with a fixed step count finds the
    unique root. NaN where the target is too large for ``n`` segments (no root).
    """
    r_tar = jnp.asarray(r_tar, dtype=jnp.result_type(float))
    h_v = robot.link_lengths[0]
    jn = robot.joints_per_segment * n

    def f(alpha):
        phi = jnp.pi - jn * alpha  # eq. (25)
        return (h_v / _tan(alpha, method) - robot.r_cr) * jnp.sin(phi) - r_tar  # eq. (26)

    lo0 = jnp.full_like(r_tar, jnp.pi / (2 * jn))
    hi0 = jnp.full_like(r_tar, jnp.pi / jn)

    def step(_, bounds):
        lo, hi = bounds
        mid = 0.5 * (lo + hi)
        pos = f(mid) > 0
        return jnp.where(pos, mid, lo), jnp.where(pos, hi, mid)

    lo, hi = jax.lax.fori_loop(0, _BISECTION_STEPS, step, (lo0, hi0))
    alpha = 0.5 * (lo + hi)
    return jnp.where(f(lo0) >= 0, alpha, jnp.nan)


def r_grasp(robot: Robot, r_tar, method: str = "exact", n: int | None = None) -> jnp.ndarray:
    """Radius of the grasping segments' inscribed circle, Section 3.3.2, eq. (24)-(26).

    The boundary of eq. (24)/(26), ``(h_v / tan(alpha) - r_CR) sin(phi) = r_tar`` with
    ``phi = pi - J n alpha`` (eq. 25), is solved for alpha by bisection; then
    ``r_grasp = h_v / tan(alpha)``. ``method="taylor"`` replaces ``tan(alpha)`` by
    ``alpha + alpha^3 / 3`` inside eq. (26) (the paper's "third-order Taylor
    expansion"; it reproduces the printed 0.2299 m and 0.2490 m for r_tar = 0.12 m and
    0.16 m), while the final ``h_v / tan(alpha)`` is exact. ``"exact"`` gives
    0.23001 m and 0.24908 m.

    Args:
      r_tar: target radius (m), scalar or array ``(...)``; must be concrete if ``n`` is None.
      method: ``"exact"`` or ``"taylor"``.
      n: number of grasping segments (static int); default ``n_grasp(robot, r_tar)``.

    Returns:
      ``(...)`` r_grasp in metres (NaN where no root exists for ``n`` segments).
    """
    if method not in _METHODS:
        raise ValueError(f"method: expected one of {_METHODS}, got {method!r}")
    n = n_grasp(robot, r_tar) if n is None else int(n)
    if n < 1:
        raise ValueError(f"n: expected >= 1 grasping segments, got {n}")
    alpha = _alpha_root_jit(robot, r_tar, n=n, method=method)
    return robot.link_lengths[0] / jnp.tan(alpha)


def r_prime(robot: Robot, r_tar, method: str = "taylor", n: int | None = None) -> jnp.ndarray:
    """In-plane workspace radius ``r' = r_grasp - r_CR - r_tar`` (m), Section 3.2 / 4.1.

    Not written as a formula in the paper; this reproduces its 0.0749 m (r_tar 0.12 m)
    and 0.0540 m (0.16 m): the target's centre may lie anywhere within r' of
    ``O_grasp`` in the grasping plane.
    """
    return torus_radii(robot, r_tar, method, n)[1]


def torus_radii(robot: Robot, r_tar, method: str = "taylor", n: int | None = None):
    """``(r_grasp, r')`` (m): the grasping workspace torus's major and minor radii."""
    rg = r_grasp(robot, r_tar, method, n)
    return rg, rg - robot.r_cr - jnp.asarray(r_tar)


def r_tar_range(robot: Robot) -> tuple[float, float]:
    """Range of graspable target radii (m), Section 4.1 (paper: [0.07759, 0.33363]).

    Lower end: one segment bent to its joint limit, ``alpha = q_max / 2``,
    ``phi = pi - J alpha``: ``(h_v / tan(alpha) - r_CR) sin(phi)`` (eq. 26).
    Upper end: all but one segment (``n = n_segments - 1``) enclosing exactly 180 degrees,
    ``alpha = pi / (2 J n)``, ``phi = pi / 2``: ``h_v / tan(alpha) - r_CR``.
    """
    h_v, r_cr, jps = robot.link_lengths[0], float(robot.r_cr), robot.joints_per_segment
    alpha = float(robot.q_max) / 2
    lo = (h_v / math.tan(alpha) - r_cr) * math.sin(math.pi - jps * alpha)
    n = robot.n_segments - 1
    hi = h_v / math.tan(math.pi / (2 * jps * n)) - r_cr
    return float(lo), float(hi)


def gap_chord(robot: Robot, r_grasp_value, n: int) -> jnp.ndarray:
    """``||P_A P_E|| = 2 (r_grasp - r_CR) sin(phi)``, eq. (24), with eq. (25) for phi.

    The chord (m) between the inner sides of the grasping segments' start P_A and end P_E
    when the n grasping segments are curled to inscribed radius ``r_grasp_value`` (m).
    At the exact root of eq. (26) it equals ``2 r_tar``.
    """
    rg = jnp.asarray(r_grasp_value, dtype=jnp.result_type(float))
    alpha = jnp.arctan(robot.link_lengths[0] / rg)  # tan(alpha) = h_v / r_grasp
    phi = jnp.pi - robot.joints_per_segment * n * alpha  # eq. (25)
    return 2 * (rg - robot.r_cr) * jnp.sin(phi)  # eq. (24)


# --------------------------------------------------------------------- workspace eq. 20-22
@jax.jit
def delivery_end_frame(robot: Robot, q_del: jnp.ndarray) -> jnp.ndarray:
    """``T_{arr,end}``: ``(..., 4, 4)`` end frame of the delivery segments (eq. 21).

    Equal to ``kinematics.forward(robot, q).segment_ends[..., n_arr - 1]`` with ``q`` the
    delivery angles padded with zeros (the grasping segments do not move this frame);
    computed with the first ``n_arr`` segments only, which keeps ``jax.grad`` through it
    cheap to compile.

    Args:
      q_del: ``(..., 2 n_arr)`` delivery joint angles (rad).
    """
    n_del = q_del.shape[-1] // 2
    if not 1 <= n_del <= robot.n_segments or q_del.shape[-1] != 2 * n_del:
        raise ValueError(f"q_del: expected shape (..., 2 n_arr), got {q_del.shape}")
    sub = robot.replace(n_segments=n_del)
    return kinematics.forward(sub, q_del).segment_ends[..., n_del - 1, :, :]


def delivery_frames(robot: Robot, key: jax.Array, n_samples: int, r_tar: float) -> jnp.ndarray:
    """Monte Carlo set of frames ``T_{arr,end}`` (Section 3.2, eq. 21).

    The delivery segments' angles are uniform in ``[-q_max, q_max]``.

    Returns:
      ``(n_samples, 4, 4)`` homogeneous transforms in the base frame.
    """
    n_del = n_arr(robot, r_tar)
    q_del = jax.random.uniform(
        key, (n_samples, 2 * n_del), minval=-robot.q_max, maxval=robot.q_max,
        dtype=jnp.result_type(float),
    )
    return delivery_end_frame(robot, q_del)


def torus_points(
    robot: Robot,
    frames: jnp.ndarray,
    r_tar: float,
    beta: jnp.ndarray,
    gamma: jnp.ndarray,
    radius_scale: jnp.ndarray | float = 1.0,
    method: str = "taylor",
) -> jnp.ndarray:
    """Eq. (20)-(22) for given frames and angles.

    In {arr,end}: ``O_grasp = [r_grasp cos b, r_grasp sin b, 0]``,
    ``s = [rho cos g, 0, rho sin g]`` with ``rho = radius_scale * r'``,
    ``C = Rz(b) s + O_grasp`` (eq. 22); then ``transl(T_arr,end [C; 1])`` (eq. 21).

    Args:
      frames: ``(F, 4, 4)``; beta, gamma, radius_scale: broadcastable to ``(F, P)``
        (or ``(P,)``).

    Returns:
      ``(F, P, 3)`` points in the base frame (m).
    """
    rg, rp = torus_radii(robot, r_tar, method)
    return _torus_points(frames, rg, rp, beta, gamma, radius_scale)


@jax.jit
def _torus_points(frames, rg, rp, beta, gamma, radius_scale):
    rho = radius_scale * rp
    beta, gamma, rho = jnp.broadcast_arrays(beta, gamma, rho)
    radial = rg + rho * jnp.cos(gamma)
    local = jnp.stack([radial * jnp.cos(beta), radial * jnp.sin(beta), rho * jnp.sin(gamma)], -1)
    local = jnp.broadcast_to(local, (frames.shape[0],) + local.shape[-2:])
    rot, org = frames[:, None, :3, :3], frames[:, None, :3, 3]
    return jnp.einsum("fpij,fpj->fpi", jnp.broadcast_to(rot, local.shape + (3,)), local) + org


def workspace_points(
    robot: Robot,
    key: jax.Array,
    n_frames: int,
    r_tar: float,
    n_beta: int = 36,
    n_gamma: int = 24,
    method: str = "taylor",
    filled: bool = False,
) -> jnp.ndarray:
    """Monte Carlo spatial grasping workspace, eq. (20)-(22) (Figure 11).

    Frames come from ``delivery_frames(robot, key, n_frames, r_tar)`` (same key). With
    ``filled=False`` the points are the torus surface on a grid of ``n_beta`` x
    ``n_gamma`` angles; with ``filled=True`` each (beta, gamma) cell gets a random point
    of the solid disk (radius ``sqrt(u) r'``, random gamma) using ``fold_in(key, 1)``.

    Returns:
      ``(n_frames * n_beta * n_gamma, 3)`` points (m), frame-major
      (index ``(f * n_beta + b) * n_gamma + g``).
    """
    frames = delivery_frames(robot, key, n_frames, r_tar)
    beta = jnp.repeat(jnp.linspace(0, 2 * jnp.pi, n_beta, endpoint=False), n_gamma)
    gamma = jnp.tile(jnp.linspace(0, 2 * jnp.pi, n_gamma, endpoint=False), n_beta)
    scale = 1.0
    if filled:
        k_g, k_u = jax.random.split(jax.random.fold_in(key, 1))
        shape = (n_frames, n_beta * n_gamma)
        gamma = jax.random.uniform(k_g, shape, maxval=2 * jnp.pi, dtype=frames.dtype)
        scale = jnp.sqrt(jax.random.uniform(k_u, shape, dtype=frames.dtype))
    pts = torus_points(robot, frames, r_tar, beta, gamma, scale, method)
    return pts.reshape(-1, 3)


def planar_frames(robot: Robot, key: jax.Array, n_samples: int, r_tar: float) -> jnp.ndarray:
    """Delivery frames with every ``qx = 0`` (the x-z plane case of Figure 10).

    Returns ``(n_samples, 4, 4)``; every frame's y axis is the world y axis.
    """
    n_del = n_arr(robot, r_tar)
    qy = jax.random.uniform(
        key, (n_samples, n_del), minval=-robot.q_max, maxval=robot.q_max,
        dtype=jnp.result_type(float),
    )
    q_del = jnp.stack([jnp.zeros_like(qy), qy], -1).reshape(n_samples, 2 * n_del)
    return delivery_end_frame(robot, q_del)


def planar_workspace_points(
    robot: Robot,
    key: jax.Array,
    n_frames: int,
    r_tar: float,
    n_gamma: int = 48,
    method: str = "taylor",
    filled: bool = False,
) -> jnp.ndarray:
    """Planar grasping workspace in the x-z plane (Figure 10): the torus cut by y = 0.

    Frames from ``planar_frames(robot, key, n_frames, r_tar)``; ``beta in {0, pi}``,
    so the two disks of radius r' around ``+-r_grasp`` on the frame's x axis lie in the
    x-z plane. ``filled`` as in ``workspace_points``.

    Returns:
      ``(n_frames * 2 * n_gamma, 3)`` points (m) with ``y = 0``.
    """
    frames = planar_frames(robot, key, n_frames, r_tar)
    beta = jnp.repeat(jnp.array([0.0, jnp.pi]), n_gamma)
    gamma = jnp.tile(jnp.linspace(0, 2 * jnp.pi, n_gamma, endpoint=False), 2)
    scale = 1.0
    if filled:
        k_g, k_u = jax.random.split(jax.random.fold_in(key, 1))
        shape = (n_frames, 2 * n_gamma)
        gamma = jax.random.uniform(k_g, shape, maxval=2 * jnp.pi, dtype=frames.dtype)
        scale = jnp.sqrt(jax.random.uniform(k_u, shape, dtype=frames.dtype))
    pts = torus_points(robot, frames, r_tar, beta, gamma, scale, method)
    return pts.reshape(-1, 3)


# ------------------------------------------------------------------------- membership
def _safe_norm(x: jnp.ndarray, axis: int = -1) -> jnp.ndarray:
    """Euclidean norm with a finite (zero) gradient at the origin."""
    sq = jnp.sum(x**2, axis=axis)
    nonzero = sq > 0
    return jnp.where(nonzero, jnp.sqrt(jnp.where(nonzero, sq, 1.0)), 0.0)


@jax.jit
def _torus_distance(frame: jnp.ndarray, point: jnp.ndarray, rg) -> jnp.ndarray:
    p = jnp.einsum("...ji,...j->...i", frame[..., :3, :3], point - frame[..., :3, 3])
    radial = _safe_norm(p[..., :2]) - rg
    return _safe_norm(jnp.stack([radial, p[..., 2]], -1))


def torus_distance(
    robot: Robot, frame: jnp.ndarray, point: jnp.ndarray, r_tar, method: str = "taylor",
    n: int | None = None,
) -> jnp.ndarray:
    """Distance (m) from ``point`` to the torus core circle of ``frame`` (eq. 20-22).

    With ``p = R^T (point - o)`` in {arr,end}:
    ``d = sqrt((sqrt(px^2 + py^2) - r_grasp)^2 + pz^2)``; the point lies in that frame's
    grasping workspace iff ``d <= r'``.

    Args:
      frame: ``(..., 4, 4)`` ``T_{arr,end}``. point: ``(..., 3)`` in the base frame.

    Returns:
      ``(...)`` distances (broadcast of the batch shapes).
    """
    return _torus_distance(frame, point, r_grasp(robot, r_tar, method, n))


@functools.partial(jax.jit, static_argnames=("n_del", "n_samples", "refine_steps", "n_refine"))
def _min_torus_distance(
    robot: Robot, point, key, rg, lr, *, n_del: int, n_samples: int, refine_steps: int,
    n_refine: int,
):
    """Min over delivery angles of the torus distance: Monte Carlo, then projected Adam."""
    dtype = jnp.result_type(float)
    q_max = robot.q_max

    def dist(q_del):
        return _torus_distance(delivery_end_frame(robot, q_del), point, rg)

    q0 = jax.random.uniform(key, (n_samples, 2 * n_del), minval=-q_max, maxval=q_max, dtype=dtype)
    d0 = dist(q0)
    n_refine = min(n_refine, n_samples)
    _, best = jax.lax.top_k(-d0, n_refine)
    q = q0[best]

    opt = optax.adam(lr)
    # gradient of d^2 per start, in forward mode: 2 n_arr inputs, and XLA:CPU compiles
    # the reverse pass of kinematics.forward (many pad/slice ops) very slowly
    grad_d2 = jax.vmap(jax.jacfwd(lambda qq: dist(qq) ** 2))

    def step(carry, _):
        qq, state = carry
        g = grad_d2(qq)
        upd, state = opt.update(g, state, qq)
        qq = jnp.clip(optax.apply_updates(qq, upd), -q_max, q_max)  # projection
        return (qq, state), None

    (q, _), _ = jax.lax.scan(step, (q, opt.init(q)), None, length=refine_steps)
    d = dist(q)
    return jnp.minimum(jnp.min(d0), jnp.min(d))


def in_workspace(
    robot: Robot,
    point,
    r_tar: float,
    key: jax.Array,
    n_samples: int = 4096,
    refine_steps: int = 100,
    method: str = "taylor",
    n_refine: int = 16,
    lr: float = 0.02,
):
    """Is ``point`` (m, ``(3,)``, or ``(P, 3)`` points) in the grasping workspace (eq. 20-22)?

    It is iff some delivery configuration puts it inside that configuration's torus:
    ``min_q torus_distance <= r'``. The minimum is estimated by Monte Carlo over
    ``n_samples`` delivery configurations, then the best ``n_refine`` are refined by
    ``refine_steps`` of Adam with the angles clipped to ``[-q_max, q_max]`` after each
    step (projected gradient descent). The estimate is an upper bound of the true
    minimum, so ``False`` answers near the boundary can be false negatives. ``(P, 3)``
    points run as one ``jax.vmap`` with the keys ``jax.random.split(key, P)``.

    Returns:
      ``(inside, min_distance)``: bool and float (m) JAX arrays, shape ``()`` or ``(P,)``.
    """
    points = jnp.asarray(point, dtype=jnp.result_type(float))
    n_del = n_arr(robot, r_tar)
    rg, rp = torus_radii(robot, r_tar, method)
    fn = functools.partial(
        _min_torus_distance, n_del=n_del, n_samples=n_samples, refine_steps=refine_steps,
        n_refine=n_refine,
    )
    if points.ndim == 1:
        d = fn(robot, points, key, rg, lr)
    else:
        keys = jax.random.split(key, points.shape[0])
        d = jax.vmap(lambda p, k: fn(robot, p, k, rg, lr))(points, keys)
    return d <= rp, d
