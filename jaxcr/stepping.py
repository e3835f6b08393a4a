"""Step control: how far one planning period moves along dQ (eq. 35 and ours).

The paper moves ``q + dt dQ``. ``cap`` (used by the ``physical`` reading) scales the step
down so that ``max |delta q| <= max_joint_step``. The other two forms are ours
(``Options.step_control``):

* ``backtrack``: the capped step is halved until the whole path to it is certified
  clear of the solid target (``contact.swept_clearance`` >= 0: the link tubes of radius
  ``r_CR``, exact distances, a bound on how far any backbone point moves), or, from a
  start that already overlaps the target, until its end goes no deeper;
* ``slide``: first the part of dQ that pushes key points near the target into it is
  projected out (the step slides along the surface), then ``backtrack``, trying the
  direction that raises the clearance last.

Obstacles besides the target (``obstacles.Obstacles``, ours) are certified and slid along
the same way when a scene has them (``backtrack``'s and ``slide``'s ``obstacles``).

One lane, pure ``jax.numpy``; the candidate steps are evaluated at once (no loop), the
escape steps only where some lane of the batch needs them (``backtrack``'s ``anyone``).
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp

from jaxcr import contact, kinematics, target as tg
from jaxcr import obstacles as ob
from jaxcr.params import Params
from jaxcr.robot import Robot


class Move(NamedTuple):
    """The accepted move of one planning period.

    Attributes:
      q: ``(2S,)`` the configuration after the move (joint limits applied).
      halvings: int32, how many times the capped step was halved (0 without
        backtracking; the number of candidates when none was accepted).
      stalled: no candidate was accepted, so ``q`` is the current configuration.
      swept: a certified lower bound on the clearance along the move (m; ``inf`` where
        it is left to the next observation: ``cap`` and stalls).
      obstacle_swept: the same bound for the obstacles besides the target
        (``obstacles.Obstacles``; ours), ``None`` when there are none.
    """

    q: jnp.ndarray
    halvings: jnp.ndarray
    stalled: jnp.ndarray
    swept: jnp.ndarray
    obstacle_swept: jnp.ndarray | None = None


def cap(delta: jnp.ndarray, max_joint_step) -> jnp.ndarray:
    """``delta`` scaled so ``max |delta| <= max_joint_step`` (direction kept), ``(2S,)``.

    A ``where``, not a ``minimum``: the infinite default cap then has a zero tangent
    (autodiff through a plan stays finite).
    """
    size = jnp.max(jnp.abs(delta))
    capped = size > max_joint_step
    return delta * jnp.where(capped, max_joint_step / jnp.maximum(size, 1e-30), 1.0)


def segment_cables(robot: Robot, q: jnp.ndarray) -> jnp.ndarray:
    """``(..., S, 3)`` the driving-cable lengths (m) of each segment, eq. (4)-(6): the
    three cables of segment ``j`` span the two disks of one joint (the linkage cables
    make the segment's other joints follow; docs/MODEL.md "Cables")."""
    return kinematics.cable_lengths(robot, q)[..., ::robot.joints_per_segment, :]


def cable_limit(robot: Robot, q: jnp.ndarray, delta: jnp.ndarray, reach) -> jnp.ndarray:
    """``(2S,)`` ``delta`` scaled down so that no driving cable changes length by more
    than ``reach`` (m; ``max_cable_speed T``) over the move ``q -> q + delta`` (ours).

    The scale is ``min(1, reach / max_k |l_k(q + delta) - l_k(q)|)``, applied twice (the
    second time to the scaled move): the lengths are smooth in ``q``, so one scaling
    meets ``reach`` to second order in the step (0.4 % over it for a 0.03 rad step) and
    the second to the square of that (measured by the plans' ``max_cable_speed``;
    ``tests/test_floating.py``). ``reach = inf`` returns ``delta`` value for value."""
    now = segment_cables(robot, q)
    for _ in range(2):
        change = jnp.max(jnp.abs(segment_cables(robot, q + delta) - now))
        delta = delta * jnp.minimum(1.0, reach / change)
    return delta


def backtrack(robot: Robot, q: jnp.ndarray, kin: kinematics.Kinematics, delta: jnp.ndarray,
              links: jnp.ndarray, target: tg.Target, n: int,
              limit: Callable[[jnp.ndarray], jnp.ndarray],
              escape: jnp.ndarray | Callable[[], jnp.ndarray] | None = None, spread=0.0,
              obstacles: ob.Obstacles | None = None,
              obstacle_links: jnp.ndarray | None = None,
              anyone: Callable[[jnp.ndarray], jnp.ndarray] | None = None) -> Move:
    """The first acceptable of ``limit(q + delta / 2^i)``, i = 0..n, then (with ``escape``,
    ``(2S,)``, or a function of no arguments that returns it, called only where the
    escape steps are measured) ``limit(q + escape / 2^j)``, j = 0..3.

    ``kin``: the kinematics at ``q``; ``links``: ``(n_links,)`` the link clearances at
    ``q`` (``contact.link_clearances``). ``target``: the target at the *end* of the
    period, where the candidates are measured; ``spread`` (m, ``()``): how far any point
    of the target may move over the period (``T scene.speed_bound``; 0 for a hovering
    target), added to every link's motion bound, so a certified move is clear of the
    moving target at every instant of the period. A candidate is acceptable when the path to it is
    certified clear of the solid target (its swept bound >= 0) or, when ``q`` itself
    overlaps the target, when the candidate's clearance is no worse than ``q``'s: once
    clear, the plan never touches the target again, on its configurations or between
    them. When none is acceptable, the lane stays at ``q`` for this period (a stall).

    The swept bound of a candidate is the better of two certificates: the direct one,
    ``contact.swept_clearance`` from ``q`` to it, and (when the limits cut no candidate,
    so the halved candidates lie on the path to it, and the target does not move, since
    the halvings are measured at the period's end only) the chain of the intervals between
    consecutive halvings, each ``contact.swept_clearance`` with its share of the full
    step's ``contact.motion_bound``: the same clearances, a finer subdivision.

    With ``obstacles`` (ours; ``obstacles.Obstacles``, static in the mount frame, and
    ``obstacle_links``: ``(n_links,)`` the link clearances from them at ``q``,
    ``obstacles.obstacle_link_clearances``) a candidate must also pass the same test
    against them: its swept bound from the obstacles (the arm's motion bound alone, no
    ``spread``: they do not move; the chain over the halvings whenever the limits cut
    no candidate) >= 0, or, from a ``q`` that already overlaps one, no deeper.

    ``anyone`` (``need -> bool``, ``()`` each; ``planner.physics``'s): whether any lane
    stepped together with this one needs the escape candidates, ``need`` being that
    this lane found no acceptable halving. Where it is false the escape candidates are
    not measured (``lax.cond``; the lane takes its halving, or stalls only where it
    does not run), the same result for every lane that needs none. ``None``: they are
    always measured.
    """
    now = jnp.min(links)
    o_now = None if obstacles is None else jnp.min(obstacle_links)

    def measure(cand):
        """``(C, 2S)`` candidates -> ``(C, L)`` link clearances and ``(C,)`` direct swept
        bounds, and the same from the obstacles (``None`` without)."""
        c_kin = kinematics.forward(robot, cand)
        c_links = contact.link_clearances(robot, c_kin, target)  # (C, L)
        arm = contact.motion_bound(robot, kin, cand - q[None, :])
        swept = contact.swept_clearance(links[None, :], c_links, arm + spread)
        if obstacles is None:
            return c_links, swept, None, None
        o_links = ob.obstacle_link_clearances(robot, c_kin, obstacles)  # (C, L)
        return c_links, swept, o_links, contact.swept_clearance(obstacle_links[None, :],
                                                                o_links, arm)

    def acceptable(c_links, swept, o_links, o_swept):
        ok = (swept >= 0) | ((now < 0) & (jnp.min(c_links, -1) >= now))
        if obstacles is not None:  # the same test against the static obstacles (ours)
            ok = ok & ((o_swept >= 0) | ((o_now < 0) & (jnp.min(o_links, -1) >= o_now)))
        return ok

    def chained(half, swept, first_links, along):
        """The better of the direct and the chain certificate of the halvings (``half``:
        their ``(n + 1, L)`` clearances, ``first_links``: ``q``'s)."""
        inner = contact.swept_clearance(half[1:], half[:-1], scale[1:, None] * full[None, :])
        first = contact.swept_clearance(first_links, half[n], scale[n] * full)
        chain = jax.lax.cummin(jnp.concatenate([inner, first[None]]), reverse=True)
        return jnp.where(along, jnp.maximum(swept, chain), swept)

    def escape_candidates():
        """``(4, 2S)`` the escape steps ``limit(q + escape / 2^j)``."""
        step = escape() if callable(escape) else escape
        return limit(q[None, :] + (0.5 ** jnp.arange(4, dtype=q.dtype))[:, None] * step[None, :])

    scale = 0.5 ** jnp.arange(n + 1, dtype=q.dtype)
    steps = scale[:, None] * delta[None, :]
    cand = limit(q[None, :] + steps)  # (n + 1, 2S)
    # without a group every lane measures the escape steps: then all n + 5 candidates in
    # one measurement (one traced copy of it, a smaller program); rows are independent
    joint = escape is not None and anyone is None
    esc = escape_candidates() if joint else None
    measured = measure(cand if esc is None else jnp.concatenate([cand, esc], 0))
    rows = lambda x, sl: None if x is None else x[sl]  # noqa: E731
    c_links, swept, o_links, o_swept = (rows(x, slice(0, n + 1)) for x in measured)
    # the chain over the halvings: interval i between candidates i + 1 and i (length
    # 2^-(i+1) of the full step), and the first interval from q to candidate n
    full = contact.motion_bound(robot, kin, delta)  # (L,)
    along = jnp.all(cand == q[None, :] + steps, axis=-1)
    swept = chained(c_links, swept, links, along & (spread == 0))
    if obstacles is not None:
        o_swept = chained(o_links, o_swept, obstacle_links, along)
    ok = acceptable(c_links, swept, o_links, o_swept)
    if escape is not None:
        if joint:
            e = tuple(rows(x, slice(n + 1, None)) for x in measured)
            e_ok, e_swept, e_o_swept = acceptable(*e), e[1], e[3]
        else:
            def escapes():
                esc = escape_candidates()
                e = measure(esc)
                return esc, acceptable(*e), e[1], e[3]

            def skipped():  # never taken: no running lane of the group needs them
                no = jnp.full((4,), jnp.inf, q.dtype)
                return (jnp.broadcast_to(q, (4,) + q.shape), jnp.zeros((4,), bool), no,
                        None if obstacles is None else no)

            esc, e_ok, e_swept, e_o_swept = jax.lax.cond(anyone(~jnp.any(ok)), escapes,
                                                         skipped)
        cand = jnp.concatenate([cand, esc], 0)
        ok = jnp.concatenate([ok, e_ok])
        swept = jnp.concatenate([swept, e_swept])
        if obstacles is not None:
            o_swept = jnp.concatenate([o_swept, e_o_swept])
    i = jnp.argmax(ok)
    stalled = ~jnp.any(ok)
    return Move(jnp.where(stalled, q, cand[i]),
                jnp.where(stalled, cand.shape[0], i).astype(jnp.int32), stalled,
                jnp.where(stalled, jnp.inf, swept[i]),
                None if o_swept is None else jnp.where(stalled, jnp.inf, o_swept[i]))


def follow(robot: Robot, q: jnp.ndarray, kin: kinematics.Kinematics, target: tg.Target,
           velocity: jnp.ndarray, period, params: Params, reach: float = 0.05) -> jnp.ndarray:
    """``(2S,)`` the joint step that carries the key points near the target along with it
    over one period (ours; the hold's tracking step, ``planner.physics``)::

        argmin_dq  sum_i w_i |J_i dq - T v_i|^2 + lambda |dq|^2,   w_i = relu(reach - d_i) / reach

    (damped least squares, ``lambda = lm_damping``; ``J_i`` the key point Jacobians,
    ``kinematics.key_point_jacobians``; ``d_i`` key point ``i``'s clearance,
    ``contact.point_clearance``; ``v_i`` (``(K, 3)`` ``velocity``) the target body's
    velocity at key point ``i``), capped at ``max_joint_step``. Exactly zero for a
    hovering target: the arm then stands still.
    """
    d, _ = contact.point_clearance(robot, target, kin.key_points)
    w = jax.nn.relu(reach - d) / reach
    jac = kinematics.key_point_jacobians(robot, q, kin)  # (K, 3, 2S)
    eye = jnp.eye(q.shape[0], dtype=q.dtype)
    a = jnp.einsum("k,kia,kib->ab", w, jac, jac) + params.lm_damping * eye
    b = jnp.einsum("k,kia,ki->a", w, jac, period * velocity)
    return cap(jnp.linalg.solve(a, b), params.max_joint_step)


def slide(robot: Robot, q: jnp.ndarray, kin: kinematics.Kinematics, dq: jnp.ndarray,
          target: tg.Target, params: Params,
          obstacles: ob.Obstacles | None = None) -> tuple[jnp.ndarray, jnp.ndarray]:
    """``dq`` without the part that drives near key points into the target, and the
    escape direction; each ``(2S,)`` (``slide_step`` and ``escape_step``).

    ``G = sum_i w_i grad_q d_i`` over the key points, ``w_i = relu(m - d_i) / m``
    (m = ``slide_margin``, d_i the key point's clearance from the solid target,
    ``contact.point_clearance``,
    ``grad_q d_i = J_i^T n_i``); when ``dq . G < 0`` the component of dq along G is
    removed. The escape direction is ``grad_q`` of the deepest key point's distance,
    scaled to ``max |.| = max_joint_step``.

    With ``obstacles`` (ours) the key points' clearances from them join ``G`` with the
    same weights (``obstacles.point_obstacles``), and the deepest key point is the deepest
    from the target or an obstacle.
    """
    return (slide_step(robot, q, kin, dq, target, params, obstacles),
            escape_step(robot, q, kin, target, params, obstacles))


def _near(robot: Robot, kin: kinematics.Kinematics, target: tg.Target,
          obstacles: ob.Obstacles | None):
    """The key points' ``(K,)`` clearances and ``(K, 3)`` normals from the target, and
    from the obstacles (``None``, ``None`` without)."""
    d, n = contact.point_clearance(robot, target, kin.key_points)
    if obstacles is None:
        return d, n, None, None
    return (d, n) + tuple(ob.point_obstacles(robot, obstacles, kin.key_points))


def slide_step(robot: Robot, q: jnp.ndarray, kin: kinematics.Kinematics, dq: jnp.ndarray,
               target: tg.Target, params: Params,
               obstacles: ob.Obstacles | None = None) -> jnp.ndarray:
    """``slide``'s first output: ``(2S,)`` ``dq`` with its component along ``-G`` removed."""
    d, n, d_o, n_o = _near(robot, kin, target, obstacles)
    w = jax.nn.relu(params.slide_margin - d) / params.slide_margin
    push = w[:, None] * n
    if obstacles is not None:
        push = push + (jax.nn.relu(params.slide_margin - d_o) / params.slide_margin)[:, None] * n_o
    g = kinematics.key_point_jacobian_transpose(robot, q, push, kin)
    gg = jnp.sum(g * g)
    into = jnp.sum(dq * g)
    return jnp.where((into < 0) & (gg > 1e-20), dq - into / jnp.maximum(gg, 1e-20) * g, dq)


def escape_step(robot: Robot, q: jnp.ndarray, kin: kinematics.Kinematics,
                target: tg.Target, params: Params,
                obstacles: ob.Obstacles | None = None) -> jnp.ndarray:
    """``slide``'s second output: ``(2S,)`` the escape direction, ``grad_q`` of the
    deepest key point's distance scaled to ``max |.| = max_joint_step``."""
    d, n, d_o, n_o = _near(robot, kin, target, obstacles)
    if obstacles is not None:
        nearer = d_o < d
        d, n = jnp.where(nearer, d_o, d), jnp.where(nearer[:, None], n_o, n)
    deepest = (jnp.arange(d.shape[0]) == jnp.argmin(d)).astype(d.dtype)
    g_min = kinematics.key_point_jacobian_transpose(robot, q, deepest[:, None] * n, kin)
    return g_min * params.max_joint_step / jnp.maximum(jnp.max(jnp.abs(g_min)), 1e-30)
