"""Dense, independent check of the planner's "collision-free" claim.

Claim checked: *no plan reported collision-free penetrates the target by more than
1 mm* (``--tolerance``) when its whole path is checked densely -- against the target
where it is at each sampled instant when the target moves (drift, tumble: config ``world``).

What is checked, for every checked plan (the first ``--rounds`` rounds of every
variant of a result folder):

* the path: every configuration ``q_0 .. q_steps`` of the plan (as trajectories.parquet
  records them: the start, each eq. (35) update -- those of the hold after the stop
  test (``world.hold``, ``Options.hold_steps``) included, as runs.parquet's ``steps``
  counts them -- the final configuration) and, between consecutive ones, ``K >= 10``
  sub-steps of the joint-space straight line ``q_k + s (q_{k+1} - q_k)``, ``s = i / K``,
  ``i = 0 .. K``;
* at each such configuration, the backbone polyline (base, 3 joint centres and the end
  of each segment) sampled every ``<= 2 mm`` (``--spacing``) along every straight link,
  both ends included; each link is a tube of radius ``r_CR``;
* a point ``p``'s penetration ``max(0, r_CR - sdf(p))``, ``sdf`` the signed distance to
  the *solid* finite cylinder (centre ``O_tar``, unit axis, radius ``r_tar``, length
  ``L``; negative inside) posed where the target is at that configuration's time (with
  a free-floating base: as the arm's mount frame, where the base then is, sees it); a
  plan's dense penetration is the max over all of the above.

**The target's pose.** Planning step ``k`` is at ``t_k = k T`` (``T``:
``world.period``), and the move from ``q_k`` to ``q_{k+1}`` takes the period from
``t_k`` to ``t_{k+1}``: sub-step ``s`` is at ``t_k + s T``. A hovering target (every
recorded pose equal to the first; every static run) is runs.parquet's target at t = 0
(``target_x/y/z``, ``axis_angle`` -> axis ``Rz(a) e_y = (-sin a, cos a, 0)``,
``r_tar``; ``target_length`` if that column exists, else the config's
``scenario.target_length``), exactly as before the target could move (the same numbers,
bit for bit). A moving target is posed from the re-planned trajectory's per-step pose
(trajectories.parquet's ``target_x/y/z`` and ``axis_x/y/z`` at ``time = t_k``; its first
pose must be runs.parquet's target): at sub-step ``s`` of move ``k`` its centre is
``c_k + s (c_{k+1} - c_k)`` (exact: the drift is a constant velocity) and its axis the
spherical linear interpolation ``slerp(a_k, a_{k+1}, s)`` (``interpolate_poses``). The
cylinder is axisymmetric, so its spin about its own axis does not matter; the slerp is
exact for a flat spin (nutation 90 deg: the axis turns on a great circle at a constant
rate). For a nutating spin the axis runs on a cone of half-angle ``theta`` about the
angular momentum, and the great-circle arc between two poses one period apart (a
precession ``dphi = w_p T``) misses it by at most ``theta - atan(tan(theta) cos(dphi /
2)) ~ sin(2 theta) dphi^2 / 16`` rad (mid-period; ``slerp_error``), O(dphi^2) per
period: for 10 deg/s at T = 0.1 s (``dphi`` = 1 deg = 0.01745 rad) at most
``dphi^2 / 16 = 1.9e-5`` rad (theta = 45 deg), i.e. 4.8e-6 m at the 0.25 m tip of a
0.5 m target (5.3e-6 m at its rim, ``sqrt(r^2 + (L/2)^2) = 0.277`` m for r = 0.12 m);
printed per variant as the "target interpolation error" (a bound, from the run's
``tumble_rate``, ``world.period`` and ``world.nutation``). An axis turning more than 90
deg per period is refused (the recorded poses no longer fix the arc).

**A free-floating base** (runs.parquet ``base == "free"``, ``mass_ratio``). The arm's
kinematics (``q``, the backbone) is in its mount frame, the target's columns are in the
inertial frame, and a free base moves the mount frame: trajectories.parquet records its
pose per configuration (``BASE_COLUMNS``: the origin ``base_x/y/z`` and the attitude
``base_qw/qx/qy/qz``, a unit quaternion, ``w >= 0``; point ``p`` of the mount frame is at
``R p + p_0``). At every sub-step the target is put in the mount frame where the base
then is, ``c' = R^T (c - p_0)``, ``a' = R^T a`` (a rigid motion keeps every distance),
and checked against the backbone as above. Between recorded configurations the base's
pose is interpolated like the target's (``interpolate_base``): sub-step ``s`` of move
``k`` has the origin ``p_k + s (p_{k+1} - p_k)`` and the attitude
``quaternion_slerp(q_k, q_{k+1}, s)`` (a constant rate about one axis, on the shorter
arc). A fixed base records the identity (0 and (1, 0, 0, 0)) on every row, and a
trajectory without the base columns (an older file) is read as one: both skip the
transform and give a fixed base's numbers bit for bit. Error: the model's base
(``jaxcr.servicer.path``: its attitude integrated in ``Options.base_substeps`` midpoint
steps per period, its end poses the recorded ones; not independent, like a moving
target's poses) turns at the rate ``w(s) = J(q(s)) dq`` of the joints' straight line,
which changes over the period because ``J`` depends on ``q``; the slerp turns at the
mean rate. To first order the attitude then misses by ``|int_0^s (w - mean w) ds'|``,
1/8 of the rate's change over the period (mid-period) for a linear change: O(|dq|^2)
per period, second order in the per-period motion (about the period's turn times the
step ``|dq|`` times ``J``'s sensitivity to ``q``) -- *not* bounded by the net turn
alone (a rate that reverses within a period turns little and still deviates). The
origin's linear interpolation misses by the same order (mostly that attitude error
times the lever to the system's still centre of mass). Measured against
``servicer.path`` with 64 midpoint steps over 300 random moves (``q`` uniform in +-0.6
rad, the largest joint step 0.03 rad, the planner's usual ``max_dq``): at mass ratio 20
the base turns <= 1.6 deg per period (median 0.33 deg), the slerp's attitude deviates
<= 2.9e-4 rad (median 4e-5 rad; <= 0.11 of the period's turn) and a backbone point (up
to 1.56 m from the mount) lies <= 0.48 mm (median 0.06 mm) from the model's; halving
the step quarters it (0.015 rad: <= 0.10 mm; 0.01 rad: <= 0.04 mm); mass ratio 5: <=
0.95 mm, mass ratio 100: <= 0.13 mm, at 0.03 rad. These are measurements, not a bound
the recorded poses give: per variant the script prints the largest per-period turn
(``base_turns``), and against the 1 mm tolerance the error matters only for light
bases and full-size steps. The base's own body (the cube the arm is mounted on) is not
checked for contact, neither with the target nor with the arm: only the arm's backbone
tubes against the target.

"Reported collision-free" is each of the runs.parquet flags that exist:
``collision_free`` and ``swept_clearance >= 0``; a plan claimed by either is held to
the claim. "Reported colliding" (for the conservatism count) is ``collided`` or
``swept_clearance < 0``, whichever exist; such a plan is *dense-clean* when its dense
penetration is exactly 0. Also printed: the closest dense approach (smallest
``sdf - r_CR``) of the collision-free plans, and how many plans come densely closer
than their ``swept_clearance`` (which the planner certifies as a lower bound on the
clearance along the whole path, the target's own motion over each period included;
informational, not part of the exit status).

Independence: the physics here -- forward kinematics of the Hooke-joint chain (each
segment ``Tz(h0) R Tz(h1) R Tz(h2) R Tz(h3)``, ``R = Rx(qx) Ry(qy)`` post-multiplied,
in the mount frame, robot along +z at q = 0), the backbone sampling, the
interpolation of the target's and the base's poses (quaternions included), the change
to the mount frame and the solid-cylinder signed distance -- is plain
numpy written from the model's description and uses none of ``jaxcr.kinematics``,
``jaxcr.contact``, ``jaxcr.target``, ``jaxcr.metrics``, ``jaxcr.motion`` or
``jaxcr.servicer``. A free base's poses at the step times are jaxcr's, as the
re-planned trajectory records them (``jaxcr.servicer.path``, zero momentum). The target's
geometry is read from runs.parquet's columns and the robot's numbers (link lengths,
segment count, ``r_CR``) from the run's metadata. A moving target's poses at the step
times are *not* independent: they are jaxcr's, as the re-planned trajectory records
them (``planner.Observation.target``, from ``jaxcr.motion.pose``, the closed-form
torque-free motion, itself checked against a numerical integration of Euler's
equations in tests/test_motion.py); only what happens between them is this script's.
jaxcr is used only to *re-plan* the paths (plans are deterministic): the
rounds are re-planned with the run's own variants (robot, options, params, C0, world
rebuilt from the metadata by ``jaxcr.results.load``) through
``jaxcr.runner.record_trajectories``
(what ``trajectories.rounds`` of a config records, batched by
``config.MAX_TRAJECTORY_ROUNDS``), under the run's XLA flags (CPU device count, no FMA)
and with the slots per device each round had in the run (``replan``: the `enveloping`
preset's last bits depended on them before issue 21 made its sums batch-independent;
kept so folders written before it still check), and every path must end, after runs.parquet's ``steps`` updates, in
runs.parquet's final ``q_*`` bit for bit (``--q-tol`` to loosen; else the script fails
loudly, exit status 3). A folder's own trajectories.parquet is not used: recorded with
other slots than the run's, it may differ from runs.parquet in the last bits.

Run:  python experiments/dense_check.py RESULTS_DIR [--rounds 200] [--substeps 10]
          [--spacing 0.002] [--tolerance 0.001] [--q-tol 0]
Prints one line per variant; exit status 1 if a reported collision-free plan
penetrates by more than the tolerance, 3 if a path does not reproduce the run (2: bad
arguments, an unreadable result folder, or a target that turns too fast to interpolate).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

# ------------------------------------------------------------------ independent physics


def _rx(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    m = np.zeros(a.shape + (3, 3))
    m[..., 0, 0] = 1.0
    m[..., 1, 1], m[..., 1, 2] = c, -s
    m[..., 2, 1], m[..., 2, 2] = s, c
    return m


def _ry(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    m = np.zeros(a.shape + (3, 3))
    m[..., 1, 1] = 1.0
    m[..., 0, 0], m[..., 0, 2] = c, s
    m[..., 2, 0], m[..., 2, 2] = -s, c
    return m


def forward(q: np.ndarray, link_lengths, n_segments: int):
    """numpy forward kinematics of the Hooke-joint chain.

    Args:
      q: ``(..., 2 S)`` ``[q1x, q1y, ..., qSx, qSy]`` (rad).
      link_lengths: ``(h0, ..., hJ)`` of one segment (m).

    Returns ``(joints (..., S J, 3), segment_ends (..., S, 4, 4))``: the joint centres
    base to tip and each segment end's homogeneous pose in the base frame.
    """
    q = np.asarray(q, np.float64)
    h = [float(x) for x in link_lengths]
    n_j = len(h) - 1
    if q.shape[-1] != 2 * n_segments:
        raise ValueError(f"q: expected (..., {2 * n_segments}), got {q.shape}")
    batch = q.shape[:-1]
    rot = np.broadcast_to(np.eye(3), batch + (3, 3)).copy()
    pos = np.zeros(batch + (3,))
    joints, ends = [], []
    for j in range(n_segments):
        joint_rot = _rx(q[..., 2 * j]) @ _ry(q[..., 2 * j + 1])
        for i in range(n_j):
            pos = pos + h[i] * rot[..., :, 2]  # Tz(h_i): along the current z axis
            joints.append(pos)
            rot = rot @ joint_rot  # R(q) post-multiplied
        pos = pos + h[n_j] * rot[..., :, 2]  # Tz(h_J) to the segment end
        pose = np.zeros(batch + (4, 4))
        pose[..., :3, :3], pose[..., :3, 3], pose[..., 3, 3] = rot, pos, 1.0
        ends.append(pose)
    return np.stack(joints, axis=-2), np.stack(ends, axis=-3)


def backbone(q: np.ndarray, link_lengths, n_segments: int) -> np.ndarray:
    """``(..., 1 + S (J + 1), 3)`` the backbone vertices: base origin, then per segment
    its joint centres and its end."""
    joints, ends = forward(q, link_lengths, n_segments)
    n_j = len(link_lengths) - 1
    pts = [np.zeros(joints.shape[:-2] + (3,))]
    for j in range(n_segments):
        pts += [joints[..., j * n_j + i, :] for i in range(n_j)]
        pts.append(ends[..., j, :3, 3])
    return np.stack(pts, axis=-2)


def link_samples(link_lengths, n_segments: int, spacing: float):
    """``(first vertex index (P,), fraction along the link (P,))`` of the sample points:
    every link cut into ``ceil(h / spacing)`` equal pieces, both ends included."""
    idx, frac = [], []
    for l, h in enumerate(list(link_lengths) * n_segments):
        n = max(1, math.ceil(h / spacing - 1e-12))
        idx.append(np.full(n + 1, l))
        frac.append(np.linspace(0.0, 1.0, n + 1))
    return np.concatenate(idx), np.concatenate(frac)


def solid_cylinder_sdf(p: np.ndarray, centre, axis, radius: float, length: float) -> np.ndarray:
    """``(...,)`` signed distance from ``p (..., 3)`` to the solid finite cylinder
    (negative inside): with ``a`` the axial and ``rho`` the radial coordinate,
    ``w = (rho - radius, |a| - length / 2)``, ``sdf = |max(w, 0)| + min(max(w), 0)``.
    ``centre`` and ``axis`` are ``(3,)`` (one pose) or ``(..., 3)`` broadcasting against
    ``p`` (a pose per point: the moving target)."""
    axis = np.asarray(axis, np.float64)
    d = np.asarray(p, np.float64) - np.asarray(centre, np.float64)
    if axis.ndim == 1:  # one target pose (the static check, unchanged)
        axis = axis / np.linalg.norm(axis)
        a = d @ axis
    else:  # a pose per point, broadcasting against p: (..., 3)
        axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
        a = np.sum(d * axis, axis=-1)
    rho = np.linalg.norm(d - a[..., None] * axis, axis=-1)
    w_r, w_a = rho - radius, np.abs(a) - length / 2
    outside = np.hypot(np.maximum(w_r, 0.0), np.maximum(w_a, 0.0))
    return outside + np.minimum(np.maximum(w_r, w_a), 0.0)


def axis_from_angle(angle: float) -> np.ndarray:
    """``Rz(angle) e_y``."""
    return np.array([-math.sin(angle), math.cos(angle), 0.0])


@dataclasses.dataclass(frozen=True)
class Geometry:
    """The robot's numbers: one segment's link lengths (m), segment count, tube radius
    ``r_CR`` (m)."""

    link_lengths: tuple[float, ...]
    n_segments: int
    r_cr: float


def interpolate(path: np.ndarray, substeps: int) -> np.ndarray:
    """``((T - 1) K + 1, 2S)``: the path with ``K`` joint-space sub-steps per move."""
    path = np.asarray(path, np.float64)
    if len(path) == 1:
        return path
    s = np.arange(substeps) / substeps
    moves = path[:-1, None, :] + s[None, :, None] * (path[1:] - path[:-1])[:, None, :]
    return np.concatenate([moves.reshape(-1, path.shape[1]), path[-1:]])


def slerp(a: np.ndarray, b: np.ndarray, s) -> np.ndarray:
    """``(..., 3)`` the spherical linear interpolation from unit ``a`` to unit ``b``
    (``(..., 3)``, broadcasting) at fraction ``s`` (``(...)``): the point at angle
    ``s omega`` from ``a`` on the shorter great-circle arc to ``b``,
    ``(sin((1 - s) omega) a + sin(s omega) b) / sin(omega)``, ``omega = angle(a, b)``
    (``atan2(|a x b|, a . b)``); ``(1 - s) a + s b`` where ``omega < 1e-9`` (equal
    axes). ``ValueError`` for (nearly) opposite axes, where the arc is not defined."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    s = np.asarray(s, np.float64)[..., None]
    omega = np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))
    if np.any(omega > math.pi - 1e-6):
        raise ValueError("slerp: opposite axes, the arc between them is not defined")
    omega = omega[..., None]
    tiny = omega < 1e-9
    sin_omega = np.where(tiny, 1.0, np.sin(omega))
    wa = np.where(tiny, 1.0 - s, np.sin((1.0 - s) * omega) / sin_omega)
    wb = np.where(tiny, s, np.sin(s * omega) / sin_omega)
    return wa * a + wb * b


def interpolate_poses(centres: np.ndarray, axes: np.ndarray, substeps: int
                      ) -> tuple[np.ndarray, np.ndarray]:
    """``((T - 1) K + 1, 3)`` twice: the target's pose at every configuration of
    ``interpolate(path, K)`` from its ``(T, 3)`` recorded centres and unit axes (one per
    recorded configuration): sub-step ``s = i / K`` of move ``k`` at the same fraction
    of the period, the centre ``c_k + s (c_{k+1} - c_k)`` (exact for a constant drift),
    the axis ``slerp(a_k, a_{k+1}, s)`` (exact for a flat spin; ``slerp_error``)."""
    centres = np.asarray(centres, np.float64)
    axes = np.asarray(axes, np.float64)
    axes = axes / np.linalg.norm(axes, axis=-1, keepdims=True)
    if len(centres) == 1:
        return centres, axes
    s = np.arange(substeps) / substeps
    c = centres[:-1, None, :] + s[None, :, None] * (centres[1:] - centres[:-1])[:, None, :]
    a = slerp(axes[:-1, None, :], axes[1:, None, :], s[None, :])
    return (np.concatenate([c.reshape(-1, 3), centres[-1:]]),
            np.concatenate([a.reshape(-1, 3), axes[-1:]]))


def slerp_error(nutation: float, turn: float, n: int = 201) -> float:
    """The largest angle (rad) between the slerp of two axes one period apart and the
    true axis in between, for an axis that precesses by ``turn`` (rad, ``< pi``) per
    period on the cone of half-angle ``nutation`` (rad) about a fixed direction: in a
    frame with that direction as ``z``, ``a(phi) = (sin th cos phi, sin th sin phi,
    cos th)``, the max over ``n`` fractions ``s`` of ``|slerp(a(0), a(turn), s) -
    a(s turn)|`` (a chord, <= the angle). 0 for a flat spin (``th = pi / 2``, a great
    circle) or no turn; about ``sin(2 th) turn^2 / 16`` for a small turn (at ``s =
    1/2``: ``th - atan(tan(th) cos(turn / 2))``)."""
    if turn == 0.0:
        return 0.0
    st, ct = math.sin(nutation), math.cos(nutation)
    cone = lambda phi: np.stack([st * np.cos(phi), st * np.sin(phi),  # noqa: E731
                                 np.full(np.shape(phi), ct)], axis=-1)
    s = np.linspace(0.0, 1.0, n)
    a0, a1 = cone(np.zeros(())), cone(np.full((), turn))
    return float(np.max(np.linalg.norm(slerp(a0, a1, s) - cone(s * turn), axis=-1)))


def quaternion_matrix(quat: np.ndarray) -> np.ndarray:
    """``(..., 3, 3)`` the rotation of the quaternion ``(w, x, y, z)`` (``(..., 4)``,
    normalised first): ``R v = quat v quat*``."""
    quat = np.asarray(quat, np.float64)
    w, x, y, z = np.moveaxis(quat / np.linalg.norm(quat, axis=-1, keepdims=True), -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def quaternion_slerp(a: np.ndarray, b: np.ndarray, s) -> np.ndarray:
    """``(..., 4)`` the unit quaternion at fraction ``s`` (``(...)``) of the way from
    ``a`` to ``b`` (``(..., 4)``, ``(w, x, y, z)``, broadcasting) on the shorter arc:
    ``b`` is negated where ``a . b < 0`` (``q`` and ``-q`` are one rotation; with ``w >=
    0`` recorded, two close attitudes near ``w = 0`` may come with opposite signs), then
    ``(sin((1 - s) omega) a + sin(s omega) b) / sin(omega)``, ``omega`` the angle
    between them (half the angle of the rotation from ``a`` to ``b``); the rotation
    turns at a constant rate about one fixed axis from ``a`` to ``b``. ``(1 - s) a + s
    b`` (renormalised) where ``omega < 1e-9``."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    dot = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(dot < 0, -b, b)
    dot = np.abs(dot)
    s = np.asarray(s, np.float64)[..., None]
    omega = np.arctan2(np.linalg.norm(b - dot * a, axis=-1, keepdims=True), dot)
    tiny = omega < 1e-9
    sin_omega = np.where(tiny, 1.0, np.sin(omega))
    wa = np.where(tiny, 1.0 - s, np.sin((1.0 - s) * omega) / sin_omega)
    wb = np.where(tiny, s, np.sin(s * omega) / sin_omega)
    out = wa * a + wb * b
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def base_turns(base: np.ndarray) -> np.ndarray:
    """``(T - 1,)`` the angle (rad) the base's attitude turns by over each recorded
    period (``base``: ``(T, 7)`` ``BASE_COLUMNS``): ``2 atan2(|v|, |w|)`` of the relative
    quaternion ``conj(q_k) q_{k+1}``, i.e. twice the angle between the two."""
    quat = np.asarray(base, np.float64)[:, 3:]
    quat = quat / np.linalg.norm(quat, axis=-1, keepdims=True)
    a, b = quat[:-1], quat[1:]
    w = np.sum(a * b, axis=-1)  # conj(a) b = (a . b, a_w b_v - b_w a_v - a_v x b_v)
    v = a[:, :1] * b[:, 1:] - b[:, :1] * a[:, 1:] - np.cross(a[:, 1:], b[:, 1:])
    return 2 * np.arctan2(np.linalg.norm(v, axis=-1), np.abs(w))


def interpolate_base(base: np.ndarray, substeps: int) -> tuple[np.ndarray, np.ndarray]:
    """``((T - 1) K + 1, 3)`` and ``((T - 1) K + 1, 3, 3)``: the mount frame's origin and
    axes (inertial frame) at every configuration of ``interpolate(path, K)`` from the
    ``(T, 7)`` recorded base poses (``BASE_COLUMNS``: origin, quaternion ``(w, x, y,
    z)``; one per recorded configuration): sub-step ``s = i / K`` of move ``k`` at the
    same fraction of the period, the origin ``p_k + s (p_{k+1} - p_k)`` and the attitude
    ``quaternion_slerp(q_k, q_{k+1}, s)`` (its error: the module docstring)."""
    base = np.asarray(base, np.float64)
    pos, quat = base[:, :3], base[:, 3:]
    if len(base) == 1:
        return pos, quaternion_matrix(quat)
    s = np.arange(substeps) / substeps
    p = pos[:-1, None, :] + s[None, :, None] * (pos[1:] - pos[:-1])[:, None, :]
    qt = quaternion_slerp(quat[:-1, None, :], quat[1:, None, :], s[None, :])
    return (np.concatenate([p.reshape(-1, 3), pos[-1:]]),
            quaternion_matrix(np.concatenate([qt.reshape(-1, 4), quat[-1:]])))


def dense_clearance(path: np.ndarray, geom: Geometry, centre, axis, radius: float,
                    length: float, substeps: int = 10, spacing: float = 0.002,
                    chunk: int = 2048, base: np.ndarray | None = None) -> tuple[float, int]:
    """The smallest tube-surface-to-solid-cylinder clearance (m; ``min sdf - r_CR`` over
    every sample point of the dense path, < 0: penetration) and the index of the
    recorded move where it happens (``k``: between ``q_k`` and ``q_{k+1}``; the last
    configuration gives ``T - 1``).

    ``centre``, ``axis``: ``(3,)`` a target that stands still, or ``(T, 3)`` (``T =
    len(path)``) its pose at each recorded configuration, interpolated between them
    like the path (``interpolate_poses``): the moving target. Both in the inertial frame.

    ``base``: ``None`` (a fixed base: the mount frame is the inertial frame; the code of
    the fixed base, unchanged) or ``(T, 7)`` the mount frame's pose at each recorded
    configuration (``BASE_COLUMNS``), interpolated like the path
    (``interpolate_base``): at every configuration the target is put in the mount frame
    where the base then is, ``c' = R^T (c - p_0)``, ``a' = R^T a``, where the backbone
    (``backbone``, mount frame) is."""
    qs = interpolate(path, substeps)
    moving = np.ndim(centre) == 2 or np.ndim(axis) == 2
    if moving:
        n = len(np.asarray(path))
        centre = np.broadcast_to(np.asarray(centre, np.float64), (n, 3))
        axis = np.broadcast_to(np.asarray(axis, np.float64), (n, 3))
        centres, axes = interpolate_poses(centre, axis, substeps)
    if base is not None:  # a free base: the target in the mount frame at every configuration
        base = np.asarray(base, np.float64)
        if base.shape != (len(np.asarray(path)), 7):
            raise ValueError(f"base: expected ({len(np.asarray(path))}, 7), got {base.shape}")
        if not moving:
            centres = np.broadcast_to(np.asarray(centre, np.float64), (len(qs), 3))
            axes = np.broadcast_to(np.asarray(axis, np.float64), (len(qs), 3))
        origin, rot = interpolate_base(base, substeps)
        centres = np.einsum("nji,nj->ni", rot, centres - origin)  # R^T (c - p_0)
        axes = np.einsum("nji,nj->ni", rot, axes)  # R^T a
        moving = True
    first, frac = link_samples(geom.link_lengths, geom.n_segments, spacing)
    best, where = math.inf, 0
    for a in range(0, len(qs), chunk):
        v = backbone(qs[a:a + chunk], geom.link_lengths, geom.n_segments)  # (M, V, 3)
        p0, p1 = v[:, first, :], v[:, first + 1, :]
        pts = p0 + frac[None, :, None] * (p1 - p0)
        if moving:  # every configuration against the target where it is then
            c, ax = centres[a:a + chunk, None, :], axes[a:a + chunk, None, :]
        else:
            c, ax = centre, axis
        per = solid_cylinder_sdf(pts, c, ax, radius, length).min(axis=1) - geom.r_cr
        i = int(np.argmin(per))
        if per[i] < best:
            best, where = float(per[i]), (a + i) // substeps
    return best, where


def dense_penetration(path: np.ndarray, geom: Geometry, centre, axis, radius: float,
                      length: float, substeps: int = 10, spacing: float = 0.002,
                      chunk: int = 2048, base: np.ndarray | None = None) -> tuple[float, int]:
    """The largest penetration ``max(0, r_CR - sdf)`` (m) over the dense path and the
    recorded move where it happens (``dense_clearance``; 0 when clear)."""
    c, where = dense_clearance(path, geom, centre, axis, radius, length, substeps, spacing,
                               chunk, base)
    return max(0.0, -c), where


# ------------------------------------------------------------------ re-planning (jaxcr)


def _pow2(n: int) -> int:
    return 1 << (max(1, int(n)) - 1).bit_length()


def run_slots(res, n_rounds: int, group: int, rounds: np.ndarray) -> np.ndarray:
    """``(len(rounds),)`` the slots per device (``engine.queue_size``) each round's lanes
    ran with in the run: its part (``chunk_size`` rounds) times the ``group`` variants
    sharing one planner, dealt over the run's devices (metadata ``device_count``)."""
    from jaxcr import engine

    conf = res.config
    chunk = int(conf.chunk_size)
    devices = int(res.metadata.get("device_count") or 1)
    cap = conf.engine.slots or engine.default_slots(res.metadata.get("backend", "cpu"))
    part_len = np.minimum(chunk, n_rounds - (rounds // chunk) * chunk)
    return np.array([min(cap, _pow2(math.ceil(n * group / devices))) for n in part_len])


def replan(res, rounds: np.ndarray) -> pd.DataFrame:
    """trajectories.parquet rows of ``rounds`` for every variant of ``res`` (a
    ``results.Results``), re-planned with the run's own variants
    (``runner.record_trajectories``, at most ``config.MAX_TRAJECTORY_ROUNDS`` rounds a
    call).

    The last bits of an ``enveloping`` plan depended, before issue 21's fixed-order sums
    (docs/MODEL.md, "Numerics"), on how many lanes its batch computed at once (the
    slots), so each round is re-planned with the slots it had in the run: the engine's
    ``slots`` set to that number, and the batch padded with other rounds of the run
    (planned, then dropped) until its queue holds that many lanes."""
    import jax

    from jaxcr import config as cfg
    from jaxcr import runner, runtime

    rounds = np.asarray(rounds, np.int64)
    frames = []
    with runtime.scope(res.config.precision):
        base = cfg.resolve(res.config)
        n_total = base.n_rounds
        devices = jax.device_count()
        variants = tuple(res.variants.values())
        for group in runner.group_variants(variants):
            names = [variants[i].name for i in group]
            slots = run_slots(res, n_total, len(group), rounds)
            for s in np.unique(slots):
                todo = list(rounds[slots == s])
                while todo:
                    part = todo[:cfg.MAX_TRAJECTORY_ROUNDS]
                    todo = todo[len(part):]
                    taken = set(part)
                    spare = (r for r in range(n_total) if r not in taken)
                    batch = list(part)
                    while (len(batch) < min(n_total, cfg.MAX_TRAJECTORY_ROUNDS)
                           and _pow2(math.ceil(len(batch) * len(group) / devices)) < s):
                        batch.append(next(spare))
                    data = res.config.model_dump(mode="python")
                    data["trajectories"] = {"rounds": [int(r) for r in batch],
                                            "variants": names}
                    data["engine"] = {**data["engine"], "slots": int(s)}
                    resolved = cfg.resolve(cfg.validate_data(data))
                    # the variants exactly as the run had them (metadata), not as the
                    # presets give them now
                    resolved = dataclasses.replace(
                        resolved, variants=tuple(variants[i] for i in group))
                    t = runner.record_trajectories(resolved, res.runs)
                    frames.append(t[t["round"].isin(part)])
    return pd.concat(frames, ignore_index=True)


def configure(folder: str | Path) -> None:
    """Set JAX up as the run had it (a fresh process only: before JAX's backends start):
    the run's ``XLA_FLAGS`` (its CPU device count and the no-FMA flag) unless the
    environment sets some, then ``runtime.configure_engine`` of its config."""
    import os

    from jaxcr import results, runtime

    meta = results.read_metadata(results.check_folder(folder))
    conf = results.config_from_metadata(meta)
    if meta.get("xla_flags") and not os.environ.get("XLA_FLAGS"):
        os.environ["XLA_FLAGS"] = str(meta["xla_flags"])
    runtime.configure_engine(conf.precision, conf.engine)


def _target_length(row, default: float) -> float:
    v = row.get("target_length", None)
    return float(v) if v is not None and np.isfinite(v) else float(default)


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    """The angle (rad) between two axes."""
    return math.atan2(float(np.linalg.norm(np.cross(a, b))), float(np.dot(a, b)))


#: trajectories.parquet's per-step target pose: centre (m), unit axis.
POSE_COLUMNS = ("target_x", "target_y", "target_z", "axis_x", "axis_y", "axis_z")
#: The largest turn of the target's axis per period (rad) the interpolation accepts.
MAX_TURN = math.pi / 2
#: trajectories.parquet's per-step pose of the arm's mount frame in the inertial frame:
#: origin (m), unit quaternion ``(w, x, y, z)``, ``w >= 0`` (a fixed base: 0, (1, 0, 0, 0)).
BASE_COLUMNS = ("base_x", "base_y", "base_z", "base_qw", "base_qx", "base_qy", "base_qz")
#: A fixed base's pose, ``BASE_COLUMNS``' values.
IDENTITY_BASE = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)


def base_poses(recorded: np.ndarray | None) -> np.ndarray | None:
    """One plan's base poses for ``dense_clearance``: ``recorded``, ``(T, 7)`` its
    trajectory's ``BASE_COLUMNS`` (``None``: not recorded, an older file), or ``None``
    where it is ``None`` or every row is exactly ``IDENTITY_BASE`` (a fixed base: the
    check of a fixed base, unchanged bit for bit). ``RuntimeError`` for a non-finite
    pose or a quaternion whose norm is not 1 to 1e-6."""
    if recorded is None:
        return None
    recorded = np.asarray(recorded, np.float64)
    if not np.any(recorded != np.asarray(IDENTITY_BASE)):
        return None
    if not np.all(np.isfinite(recorded)):
        raise RuntimeError("a recorded base pose is not finite")
    norm = np.linalg.norm(recorded[:, 3:], axis=-1)
    if not np.all(np.abs(norm - 1) <= 1e-6):
        raise RuntimeError(f"a recorded base quaternion is not a unit one (norm "
                           f"{norm[np.argmax(np.abs(norm - 1))]:.9g})")
    return recorded


def target_poses(row, recorded: np.ndarray | None, period: float, nutation_deg: float,
                 length: float) -> tuple[np.ndarray, np.ndarray, bool, float]:
    """``(centre, axis, moving, pose error)`` of one plan's target for ``dense_clearance``.

    ``row``: the plan's runs.parquet row (the target at t = 0); ``recorded``: ``(T, 6)``
    the re-planned trajectory's ``POSE_COLUMNS`` (``None``: not recorded). When every
    recorded pose equals the first (a hovering target) or none is recorded, the target
    is runs.parquet's, ``(3,)`` each, exactly as for a static run; else the ``(T, 3)``
    recorded centres and axes (``moving``). The first recorded pose must be
    runs.parquet's to 1e-6 (``RuntimeError``). ``pose error``: a bound (m) on how far
    the interpolated target's surface may lie from the true one, ``slerp_error`` of the
    axis' turn per period (``tumble_rate`` (deg/s) times ``period`` (s); ``ValueError``
    beyond ``MAX_TURN``) times the cylinder's reach ``sqrt(r^2 + (L / 2)^2)``; 0 when
    static."""
    centre = np.array([row["target_x"], row["target_y"], row["target_z"]], np.float64)
    axis = axis_from_angle(float(row["axis_angle"]))
    if recorded is None:
        return centre, axis, False, 0.0
    centres, axes = recorded[:, :3], recorded[:, 3:]
    d0 = max(float(np.max(np.abs(centres[0] - centre))),
             float(np.max(np.abs(axes[0] / np.linalg.norm(axes[0]) - axis))))
    if not d0 <= 1e-6:
        raise RuntimeError(f"variant {row['variant']!r} round {int(row['round'])}: the "
                           f"re-planned trajectory's target at t = 0 differs from "
                           f"runs.parquet's by {d0:.3g}")
    if not np.any(recorded != recorded[:1]):  # hovering: the static check, unchanged
        return centre, axis, False, 0.0
    rate = float(row["tumble_rate"]) if "tumble_rate" in row else 0.0
    turn = math.radians(abs(rate)) * float(period) if np.isfinite(rate) else math.inf
    if not turn <= MAX_TURN:
        raise ValueError(f"variant {row['variant']!r} round {int(row['round'])}: the target's "
                         f"axis turns {math.degrees(turn):.4g} deg per period, more than "
                         f"{math.degrees(MAX_TURN):g} deg: too far to interpolate between "
                         f"the recorded poses")
    reach = math.hypot(float(row["r_tar"]), length / 2)
    return centres, axes, True, slerp_error(math.radians(nutation_deg), turn) * reach


def check(folder: str | Path, n_rounds: int = 200, substeps: int = 10, spacing: float = 0.002,
          tolerance: float = 0.001, out=None, q_tol: float = 0.0
          ) -> tuple[pd.DataFrame, int]:
    """Dense-check the first ``n_rounds`` rounds of every variant of a result folder.

    Every checked round is re-planned (``replan``), recorded or not: a recording made
    with other slots than the run's may differ from runs.parquet in the last bits. The
    target is posed per ``target_poses``: runs.parquet's when it hovers, the re-planned
    trajectory's poses interpolated over each period when it moves; with a free base
    (``base_poses``: the trajectory's ``BASE_COLUMNS`` not all the identity) it is
    checked in the mount frame where the interpolated base is.

    Returns ``(per-plan frame, exit status)``; prints one line per variant on ``out``.
    Raises ``RuntimeError`` if a plan's path does not end in runs.parquet's final
    configuration (by more than ``q_tol`` rad in a joint; 0: bit for bit) after its
    ``steps`` updates.
    """
    from jaxcr import results

    out = sys.stdout if out is None else out
    if n_rounds < 1:
        raise ValueError(f"--rounds: expected >= 1, got {n_rounds}")
    if substeps < 10:
        raise ValueError(f"--substeps: expected >= 10, got {substeps}")
    if not 0 < spacing <= 0.002:
        raise ValueError(f"--spacing: expected in (0, 0.002] m, got {spacing}")
    res = results.load(folder)
    robot = res.robot
    geom = Geometry(tuple(float(h) for h in robot.link_lengths), int(robot.n_segments),
                    float(robot.r_cr))
    qcols = results.q_columns(geom.n_segments)
    runs = res.runs
    rounds = np.sort(runs["round"].unique())[:n_rounds]
    sel = runs[runs["round"].isin(rounds)]

    traj = replan(res, rounds)
    has_poses = all(c in traj.columns for c in POSE_COLUMNS)
    has_base = all(c in traj.columns for c in BASE_COLUMNS)
    paths, poses, bases = {}, {}, {}
    for (v, r), g in traj.groupby(["variant", "round"], sort=False):
        g = g.sort_values("step")
        paths[(str(v), int(r))] = g[qcols].to_numpy(np.float64)
        if has_poses:
            poses[(str(v), int(r))] = g[list(POSE_COLUMNS)].to_numpy(np.float64)
        if has_base:
            bases[(str(v), int(r))] = g[list(BASE_COLUMNS)].to_numpy(np.float64)
            if "time" in g.columns and len(g) > 1:  # the records are one period apart
                dt = np.diff(g["time"].to_numpy(np.float64))
                period = float(res.variants[str(v)].world.period)
                if not np.allclose(dt, period, rtol=1e-9, atol=0):
                    raise RuntimeError(f"variant {v!r} round {int(r)}: recorded times are "
                                       f"not {period:g} s apart")

    default_len = float(res.config.scenario.target_length)
    rows = []
    for _, row in sel.iterrows():
        key = (str(row["variant"]), int(row["round"]))
        if key not in paths:
            raise RuntimeError(f"{key}: re-planning did not record this plan")
        path = paths[key]
        final = row[qcols].to_numpy(np.float64)
        diff = float(np.max(np.abs(path[-1] - final)))
        if not diff <= q_tol:
            raise RuntimeError(f"variant {key[0]!r} round {key[1]}: the re-planned final q "
                               f"differs from runs.parquet's by {diff:.3g} rad (max |dq|); "
                               "the re-plan does not reproduce the run (has jaxcr changed "
                               "since the run was made? --q-tol accepts small differences)")
        if len(path) != int(row["steps"]) + 1:
            raise RuntimeError(f"variant {key[0]!r} round {key[1]}: {len(path)} recorded "
                               f"configurations, runs.parquet says {int(row['steps'])} steps")
        length = _target_length(row, default_len)
        centre, axis, moving, pose_err = target_poses(
            row, poses.get(key), res.variants[key[0]].world.period,
            res.variants[key[0]].world.nutation, length)
        try:
            base = base_poses(bases.get(key))
        except RuntimeError as exc:
            raise RuntimeError(f"variant {key[0]!r} round {key[1]}: {exc}") from None
        if base is not None and str(row.get("base", "free")) == "fixed":
            raise RuntimeError(f"variant {key[0]!r} round {key[1]}: runs.parquet says the "
                               "base is fixed, the re-planned trajectory moves it")
        clr, where = dense_clearance(path, geom, centre, axis, float(row["r_tar"]), length,
                                     substeps, spacing, base=base)
        pen = max(0.0, -clr)
        turns = base_turns(base) if base is not None and len(base) > 1 else np.zeros(1)
        flag = lambda col, test=bool: bool(test(row[col])) if col in row else None  # noqa: E731
        rows.append({"variant": key[0], "round": key[1], "steps": int(row["steps"]),
                     "penetration": pen, "clearance": clr, "worst_step": where,
                     "moving": moving, "pose_error": pose_err,
                     "axis_turn": (_angle(axis[0], axis[-1]) if moving else 0.0),
                     "free_base": base is not None, "base_turn": float(np.max(turns)),
                     "swept_clearance": (float(row["swept_clearance"])
                                         if "swept_clearance" in row else math.nan),
                     "collision_free": flag("collision_free"),
                     "swept_ok": flag("swept_clearance", lambda c: c >= 0),
                     "collided": flag("collided"),
                     "start_colliding": flag("start_clearance", lambda c: c < 0)})
    df = pd.DataFrame(rows)

    flags = [c for c in ("collision_free", "swept_ok") if df[c].notna().all()]
    claimed = np.zeros(len(df), bool)
    for c in flags:
        claimed |= df[c].astype(bool).to_numpy()
    colliding = np.zeros(len(df), bool)
    if df["collided"].notna().all():
        colliding |= df["collided"].astype(bool).to_numpy()
    if "swept_ok" in flags:
        colliding |= ~df["swept_ok"].astype(bool).to_numpy()
    df["claimed"], df["reported_colliding"] = claimed, colliding

    n_lk = sum(math.ceil(h / spacing - 1e-12) + 1 for h in geom.link_lengths) * geom.n_segments
    print(f"dense check of {folder}: {len(rounds)} rounds per variant, {substeps} sub-steps per "
          f"move, links sampled every <= {spacing * 1e3:g} mm ({n_lk} points per "
          f"configuration), r_CR {geom.r_cr * 1e3:g} mm, tolerance {tolerance * 1e3:g} mm",
          file=out)
    bad_total = 0
    for name in res.names:
        d = df[df["variant"] == name]
        if d.empty:
            continue
        parts = [f"{name}: checked {len(d)}"]
        if d["moving"].any():
            parts.append(f"against a moving target {int(d['moving'].sum())} (target "
                         f"interpolation error <= {d['pose_error'].max() * 1e3:.2g} mm)")
        if d["free_base"].any():
            parts.append(f"on a moving base {int(d['free_base'].sum())} (base turns <= "
                         f"{math.degrees(d['base_turn'].max()):.3g} deg per period)")
        for c in flags:
            label = "collision_free" if c == "collision_free" else "swept_clearance>=0"
            m = d[c].astype(bool).to_numpy()
            worst = d["penetration"][m].max() * 1e3 if m.any() else 0.0
            over = int((d["penetration"][m] > tolerance).sum())
            parts.append(f"{label} {int(m.sum())} (max dense penetration {worst:.3f} mm, "
                         f"> {tolerance * 1e3:g} mm: {over})")
        m = d["claimed"].to_numpy()
        over = int((d["penetration"][m] > tolerance).sum())
        bad_total += over
        rc = d["reported_colliding"].to_numpy()
        clean = int((d["penetration"][rc] <= 0).sum())
        text = f"reported colliding {int(rc.sum())}"
        if d["start_colliding"].notna().all():
            starts = int((rc & d["start_colliding"].astype(bool).to_numpy()).sum())
            text += f" ({starts} from a colliding start)"
        parts.append(f"{text}, dense-clean of them {clean}")
        parts.append(f"max dense penetration over all checked "
                     f"{d['penetration'].max() * 1e3:.3f} mm")
        if m.any():
            parts.append(f"closest dense approach of the collision-free "
                         f"{d['clearance'][m].min() * 1e3:.3f} mm")
        if d["swept_clearance"].notna().all():
            # swept_clearance is a lower bound on the clearance along the whole path
            below = int((d["clearance"] < d["swept_clearance"] - 1e-9).sum())
            parts.append(f"dense clearance below the swept bound: {below}")
        print("; ".join(parts), file=out)
        for _, r in d[m & (d["penetration"] > tolerance)].iterrows():
            print(f"  VIOLATION {name} round {r['round']}: {r['penetration'] * 1e3:.3f} mm "
                  f"between recorded configurations {r['worst_step']} and "
                  f"{r['worst_step'] + 1}", file=out)
    if not flags:
        print("no collision-free flag (collision_free, swept_clearance) in runs.parquet: "
              "nothing claimed", file=out)
    return df, int(bad_total > 0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("results_dir")
    ap.add_argument("--rounds", type=int, default=200, help="first N rounds per variant")
    ap.add_argument("--substeps", type=int, default=10, help="sub-steps per move (>= 10)")
    ap.add_argument("--spacing", type=float, default=0.002, help="backbone sample spacing (m)")
    ap.add_argument("--tolerance", type=float, default=0.001, help="allowed penetration (m)")
    ap.add_argument("--q-tol", type=float, default=0.0,
                    help="allowed |final q - runs.parquet's| of a re-plan (rad; 0: exact)")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    try:
        configure(args.results_dir)
        _, status = check(args.results_dir, args.rounds, args.substeps, args.spacing,
                          args.tolerance, q_tol=args.q_tol)
    except RuntimeError as exc:
        print(f"dense_check: FAILED: {exc}", file=sys.stderr)
        return 3
    except ValueError as exc:  # bad arguments, an unreadable result folder
        ap.error(str(exc))
    print(f"({time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    return status


if __name__ == "__main__":
    sys.exit(main())
