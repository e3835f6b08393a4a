"""The caging objective (ours, not the paper's): a smooth measure of how far one
configuration is from caging the target, and the joint increments that descend it.

The paper's planner stops on the gap test of eq. (24) alone. ``metrics.encircled`` asks
more: no contact with the solid target or the arm itself, and the target's sideways
escape blocked. This module writes smooth stand-ins of those conditions (the gap, the
enveloping angle, the plane offset, the clearance, the posture) as hinge residuals
(zero once the condition holds with a small margin), so
``U(q) = 1/2 |r(q)|^2`` is zero exactly on a band of caging configurations, and gives
the two ways ``Options.objective`` descends it: the gradient ``-dU/dq`` (``hinge``) and
the damped Gauss-Newton step (``lm``). ``stop_test`` is the matching stop rule.

Everything is one lane, pure ``jax.numpy``; derivatives are forward mode over the 2S
joints (``jax.jacfwd``), which compiles far faster than reverse mode here.
"""

from __future__ import annotations

from typing import Callable

import jax
import jax.numpy as jnp

from jaxcr import contact, fields, kinematics, metrics, target as tg, vec
from jaxcr import obstacles as ob
from jaxcr.params import Options, Params
from jaxcr.robot import Robot


def residuals(robot: Robot, q: jnp.ndarray, target: tg.Target, params: Params,
              options: Options, obstacles: ob.Obstacles | None = None) -> jnp.ndarray:
    """Hinge residuals ``r(q)``, ``(6 + K,)`` (``(6 + 2K,)`` with ``obstacles``), of the
    caging objective U = 1/2 |r|^2.

    With relu(x) = max(x, 0), gains from ``Params`` and ``target`` as planned:

    * ``sqrt(k_cgap) relu(gap - gap_goal)``: the eq. (24) gap (``options.gap_points``);
    * ``sqrt(k_cenv) relu(env_goal - env)``: the enveloping angle (``metrics``);
    * ``sqrt(w_err) relu(err - err_goal)``: the eq. (36) axis error, ``w_err = k_cerr``,
      or ``k_cerr K_atto / 2`` with ``posture_form="hinge"`` (the posture term);
    * ``sqrt(k_coff) relu(|off| - off_goal)``: the plane offset (``metrics``);
    * ``sqrt(k_canchor) relu(|rho_A - R| - anchor_radial_tol)`` and
      ``sqrt(k_canchor) relu(|a_A| - anchor_axial_tol)``: P_A (rho_A from the axis,
      a_A along it) near the wrap circle of radius R (``fields.wrap_radius``), so the
      delivery segments carry the grasping segments' base to where they can wrap;
    * per key point i, ``sqrt(k_cclr) relu(clr_goal - d_i)``: d_i the clearance of the
      ball of radius r_CR about it from the solid target (``contact.point_clearance``,
      exact on the end faces);
    * with ``obstacles`` (ours; ``obstacles.Obstacles``), per key point i,
      ``sqrt(k_cclr) relu(clr_goal - o_i)``: o_i its ball's clearance from the nearest
      obstacle (``obstacles.point_obstacles``, exact).
    """
    kin = kinematics.forward(robot, q)
    n_grasp = options.n_grasp
    g = metrics.gap(robot, kin, target, options)
    env = metrics.enveloping_angle(robot, kin, target, n_grasp)
    err = metrics.axis_error(robot, kin, target, n_grasp)
    off = metrics.plane_offset(robot, kin, target, n_grasp)
    d, _ = contact.point_clearance(robot, target, kin.key_points)
    p_a = kin.segment_end_positions[robot.n_segments - n_grasp]
    rho_a = vec.norm(tg.radial(target, p_a), 1e-12)
    radius = fields.wrap_radius(robot, target, params, n_grasp)
    w_err = params.k_cerr * (params.k_atto / 2 if options.posture_form == "hinge" else 1.0)
    relu, sq = jax.nn.relu, jnp.sqrt
    head = jnp.stack([
        sq(params.k_cgap) * relu(g - params.gap_goal),
        sq(params.k_cenv) * relu(params.env_goal - env),
        sq(w_err) * relu(err - params.err_goal),
        sq(params.k_coff) * relu(jnp.abs(off) - params.off_goal),
        sq(params.k_canchor) * relu(jnp.abs(rho_a - radius) - params.anchor_radial_tol),
        sq(params.k_canchor) * relu(jnp.abs(tg.axial(target, p_a)) - params.anchor_axial_tol),
    ])
    rows = [head, sq(params.k_cclr) * relu(params.clr_goal - d)]
    if obstacles is not None:
        o, _ = ob.point_obstacles(robot, obstacles, kin.key_points)
        rows.append(sq(params.k_cclr) * relu(params.clr_goal - o))
    return jnp.concatenate(rows)


def potential(robot: Robot, q: jnp.ndarray, target: tg.Target, params: Params,
              options: Options, obstacles: ob.Obstacles | None = None) -> jnp.ndarray:
    """``U(q) = 1/2 |residuals(q)|^2`` (scalar)."""
    r = residuals(robot, q, target, params, options, obstacles)
    return 0.5 * jnp.sum(r * r)


def joint_increment(robot: Robot, q: jnp.ndarray, target: tg.Target, params: Params,
                    options: Options, step: jnp.ndarray,
                    view: Callable[[jnp.ndarray], tuple[tg.Target, jnp.ndarray]] | None = None,
                    obstacles: ob.Obstacles | None = None) -> jnp.ndarray:
    """The caging objective's contribution to dQ (rad per unit ``dt``), ``(2S,)``.

    ``objective="hinge"``: ``-J^T r`` = ``-dU/dq``. ``objective="lm"``: the damped
    Gauss-Newton (Levenberg-Marquardt) step ``-(J^T J + lambda I)^-1 J^T r / dt`` with
    ``J = dr/dq`` (``(6 + K, 2S)``, forward mode) and the scale-free damping
    ``lambda = lm_damping trace(J^T J) / 2S``, so one planning step takes one LM step
    before the cap; from planning step ``gd_step`` on it is ``-J^T r`` instead (a lane
    the Gauss-Newton steps have not finished descends in another direction).
    ``objective="none"``: zeros.

    ``view`` (ours; a free base, ``Options.reaction = "aware"``): ``d -> (target, rows)``,
    the target as the base sees it after the joint increment ``d`` (the base's reaction,
    ``servicer.reaction``) and extra residual rows (the base attitude's). The residuals
    are then ``r(q + d, view(d))`` with the rows appended, and ``J`` their derivative in
    ``d`` at 0: the generalized Jacobian.

    ``obstacles`` (ours): the residuals' obstacle rows (``residuals``); the obstacles
    ride with the base (mount frame), so ``view`` does not move them.
    """
    if options.objective == "none":
        return jnp.zeros_like(q)
    if view is None:
        def f(x):
            r = residuals(robot, x, target, params, options, obstacles)
            return r, r  # the residuals once: as jacfwd's output and as its primal (aux)

        jac, r = jax.jacfwd(f, has_aux=True)(q)
    else:
        def f(d):
            seen, rows = view(d)
            r = jnp.concatenate([residuals(robot, q + d, seen, params, options, obstacles),
                                 rows])
            return r, r

        jac, r = jax.jacfwd(f, has_aux=True)(jnp.zeros_like(q))
    grad = jac.T @ r
    if options.objective == "hinge":
        return -grad
    jtj = jac.T @ jac
    n = q.shape[-1]
    # the trace of J^T J as computed, added in a fixed order: XLA would otherwise fold
    # ``trace(J^T J)`` into a reduction of J's squares, whose order depends on the batch
    lam = params.lm_damping * vec.total(jnp.diagonal(jax.lax.optimization_barrier(jtj))) / n
    lam = lam + 1e-9
    lm = -jnp.linalg.solve(jtj + lam * jnp.eye(n, dtype=q.dtype), grad) / params.dt
    return jnp.where(step >= params.gd_step, -grad, lm)


def relaxed(params: Params, step: jnp.ndarray) -> Params:
    """``params`` at planning step ``step``: from ``relax_step`` on, the stop test's
    axis-error bound grows by ``relax_rate`` per step and ``err_goal`` to at least 0.8
    of it (``Params``). Before ``relax_step`` the values are unchanged."""
    over = jnp.maximum(step - params.relax_step, 0.0)
    bound = params.stop_axis_error + params.relax_rate * over
    return params.replace(
        err_goal=jnp.maximum(params.err_goal, jnp.where(over > 0, 0.8 * bound, 0.0)),
        stop_axis_error=bound,
    )


def stop(robot: Robot, kin: kinematics.Kinematics, target: tg.Target, params: Params,
         options: Options, gap: jnp.ndarray, clearance: jnp.ndarray,
         self_clearance: jnp.ndarray, obstacle_clearance: jnp.ndarray | None = None,
         ) -> jnp.ndarray:
    """The stop test at the observed configuration (bool scalar).

    ``stop_test="gap"``: eq. (24), ``gap < 2 r_tar`` (paper). ``"encircled"`` (ours): the
    configuration encircles the target (``metrics.encircled`` at this configuration:
    clear of the solid target and of itself, its sideways escape blocked) AND the axis
    error is <= ``stop_axis_error`` (dropped when the posture term is off:
    ``posture_form="hinge"`` with ``K_atto = 0``); with a hold (``Options.hold_steps >
    0``) also a sideways opening below ``2 r_tar - hold_margin``. The eq. (24) gap, a conservative
    stand-in for the opening, is not part of it. ``obstacle_clearance`` (ours; the
    configuration's clearance from the obstacles besides the target, ``None``: none)
    joins the clearances of ``metrics.encircled``.
    """
    if options.stop_test == "gap":
        return gap < 2 * jnp.asarray(target.radius)
    side = metrics.sideways(robot, kin, target, options.n_grasp)
    err = metrics.axis_error(robot, kin, target, options.n_grasp)
    posture_ok = err <= params.stop_axis_error
    if options.posture_form == "hinge":
        posture_ok = posture_ok | (params.k_atto == 0)
    blocked = side.blocked
    if options.hold_steps > 0:  # a hold starts from a cage with some slack (hold_margin)
        blocked = blocked & (side.opening < 2 * target.radius - params.hold_margin)
    return metrics.encircled(clearance, self_clearance, blocked, obstacle_clearance) & posture_ok
