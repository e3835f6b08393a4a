"""Outcome metrics of one plan (eq. 24, 36) and the one decision of its outcome.

Pure ``jax.numpy`` on one robot state; the Monte Carlo aggregates over many plans
(eq. 37-39) are ``jaxcr.aggregate``'s.
"""

from __future__ import annotations

import jax.numpy as jnp

from jaxcr import contact, enclosure, fields, kinematics, target as tg, vec
from jaxcr.params import Options
from jaxcr.robot import Robot


def gap_points(robot: Robot, kin: kinematics.Kinematics, target: tg.Target, options: Options):
    """``(P_A, P_E)``, each ``(3,)``: start of the grasping segments and the robot end.

    ``inner`` moves each by ``r_CR`` towards the target axis, perpendicular to the
    backbone there (Figure 8: the target touches the inner side of the links).
    """
    n_arr = robot.n_segments - options.n_grasp
    pos = kin.segment_end_positions
    p_a, p_e = pos[n_arr], pos[-1]
    if options.gap_points == "backbone":
        return p_a, p_e
    z_a = kin.segment_ends[n_arr - 1, :3, 2] if n_arr >= 1 else jnp.array([0.0, 0.0, 1.0])
    z_e = kin.segment_ends[-1, :3, 2]

    def inward(p, tangent):
        to_axis = -tg.radial(target, p)
        v = to_axis - vec.dot(to_axis, tangent) * tangent
        return p + robot.r_cr * vec.unit(v, 1e-12)

    return inward(p_a, z_a), inward(p_e, z_e)


def gap(robot: Robot, kin: kinematics.Kinematics, target: tg.Target, options: Options):
    """``||P_A P_E||`` (m), the grasping-area test of eq. (24): success when ``< 2 r_tar``."""
    p_a, p_e = gap_points(robot, kin, target, options)
    return vec.norm(p_e - p_a)


def clearance(robot: Robot, kin: kinematics.Kinematics, target: tg.Target):
    """The backbone's clearance from the solid target (m; negative means collision):
    the link tubes of radius ``r_CR`` against the finite cylinder, exact
    (``contact.clearance``). ``(...)`` for a ``kin`` of configurations ``(..., 2S)``."""
    return contact.clearance(robot, kin, target)


def axis_error(robot: Robot, kin: kinematics.Kinematics, target: tg.Target, n_grasp: int):
    """``xi_err,ave`` of eq. (36): ``|| sum(xi_g - xi_tar) || / (n_grasp - 1)``.

    Always uses the n_grasp - 1 grasping-segment normals (the size eq. 36 divides by),
    whatever normals the planner used, so variants stay comparable.
    """
    idx = fields.normal_indices(robot.n_segments, n_grasp, "grasping")
    normals = fields.grasp_normals(kin.segment_end_positions, idx)
    return vec.norm(jnp.sum(normals - target.axis, 0)) / max(n_grasp - 1, 1)


def _grasp_points(robot: Robot, kin: kinematics.Kinematics, n_grasp: int) -> jnp.ndarray:
    """Key points from P_A to P_E (the grasping segments' backbone), ``(M, 3)``."""
    n_arr = robot.n_segments - n_grasp
    pts = kin.key_points[n_arr * robot.key_points_per_segment :]
    start = kin.segment_end_positions[n_arr][None, :]
    return jnp.concatenate([start, pts], 0)


def enveloping_angle(robot: Robot, kin: kinematics.Kinematics, target: tg.Target, n_grasp: int):
    """Angle (rad) the grasping segments sweep around the target axis (Section 3.2
    asks for more than pi): the unwrapped polar angle of their key points projected on
    the target's mid-plane, from P_A to P_E."""
    pts = tg.radial(target, _grasp_points(robot, kin, n_grasp))
    axis = target.axis
    helper = jnp.where(jnp.abs(axis[0]) < 0.9, jnp.array([1.0, 0, 0]), jnp.array([0, 1.0, 0]))
    e1 = vec.unit(vec.cross(axis, helper))
    e2 = vec.cross(axis, e1)
    theta = jnp.arctan2(vec.dot(pts, e2), vec.dot(pts, e1))
    step = jnp.diff(theta)
    step = (step + jnp.pi) % (2 * jnp.pi) - jnp.pi
    return jnp.abs(vec.total(step))  # a fixed order: batch-independent


def plane_offset(robot: Robot, kin: kinematics.Kinematics, target: tg.Target, n_grasp: int):
    """Mean signed offset (m) of the grasping segments' backbone from the target's
    mid-plane, along the axis (Section 3.3 wants the grasping plane through O_tar)."""
    offsets = tg.axial(target, _grasp_points(robot, kin, n_grasp))
    return vec.total(offsets) / offsets.shape[-1]  # a fixed order: batch-independent


def grasp_chain(robot: Robot, kin: kinematics.Kinematics, n_grasp: int) -> jnp.ndarray:
    """``(..., M + 1, 3)`` the grasping segments' backbone vertices, P_A to P_E
    (``contact.backbone``; M = n_grasp (J + 1) links)."""
    first = (robot.n_segments - n_grasp) * (robot.joints_per_segment + 1)
    return contact.backbone(robot, kin)[..., first:, :]


def sideways(robot: Robot, kin: kinematics.Kinematics, target: tg.Target,
             n_grasp: int) -> enclosure.Sideways:
    """Whether the grasping segments block the target's sideways escape, and the opening
    it would have to pass (``enclosure.sideways``)."""
    return enclosure.sideways(grasp_chain(robot, kin, n_grasp), target, robot.r_cr)


def axial_escape(robot: Robot, kin: kinematics.Kinematics, target: tg.Target):
    """Whether the target can slide out along its axis (``enclosure.axial_escape``)."""
    return enclosure.axial_escape(contact.backbone(robot, kin), target, robot.r_cr)


def encircled(swept_clearance, self_clearance, blocked, obstacle_clearance=None):
    """THE outcome of a plan (ours; every caller decides it here): the target is
    *encircled* when the whole swept path is clear of it (``swept_clearance >= 0``:
    the link tubes against the solid target, exact, between configurations too), the
    arm never passes through itself (``self_clearance >= 0``) and the final grasping
    segments block its sideways escape (``blocked``: the opening of ``sideways``
    narrower than the target's diameter). Elementwise on numpy or JAX arrays; at one
    configuration pass its clearance as ``swept_clearance``.

    It says nothing of escape along the axis: one wrap cannot block it
    (``axial_escape``).

    ``obstacle_clearance`` (ours): with obstacles besides the target
    (``obstacles.Obstacles``), the swept path's certified clearance from them (or one
    configuration's), which must be ``>= 0`` too: touching an obstacle is a collision.
    ``None`` (no obstacles): not read."""
    out = (swept_clearance >= 0) & (self_clearance >= 0) & blocked
    return out if obstacle_clearance is None else out & (obstacle_clearance >= 0)
