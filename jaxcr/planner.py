"""The IAPF pre-grasping planner (Section 3.1 flow, eq. 34-35) as pure JAX functions.

One lane = one (start configuration, target, params). The module has three layers, as
gymnax wraps each environment's ``step_env`` in a generic ``step``:

* ``physics``: one planning period of one lane -- what the configuration shows (the
  grasping-area gap of eq. 24, the clearance) and where eq. (34)-(35) move it. A new
  planner form changes only this (and the fields it calls).
* ``step``: the generic bookkeeping around ``physics`` -- stop on success (eq. 24), at
  ``max_steps`` or on a non-finite update, freeze finished lanes, track the minimum
  clearance, joint-limit hits and the largest step. ``advance`` loops it in a
  ``lax.while_loop``; ``plan`` is one whole plan; ``rollout`` records every step.
* ``make(robot, options)``: the one-lane functions of one (robot, options) as a
  ``Planner`` NamedTuple closed over the static settings (in the manner of optax's
  ``GradientTransformation``; each function typed by a ``Protocol``: ``LaneInit``,
  ``LaneStep``, ``LaneOutcome``, ``LaneRecord``), built once per (robot, options):
  ``Planner.lane``, which ``jaxcr.engine`` vectorises and runs over a batch of lanes
  (``engine.run``, ``engine.record``). For a simple batch without the engine, ``jax.vmap``
  ``plan`` or ``rollout``.

No host callbacks inside the loop.

Length: one module because its three layers are one contract -- ``PlanState``,
``Outcome`` and ``Trajectory`` are read and written by ``physics``, ``step`` and the
``Lane`` functions together, and splitting them would spread one state machine over
files.
"""

from __future__ import annotations

import functools
from typing import Callable, NamedTuple, Protocol

import jax
import jax.numpy as jnp

from jaxcr import caging, contact, fields, kinematics, metrics, stepping, struct, vec
from jaxcr import obstacles as ob
from jaxcr import scene as sc
from jaxcr import servicer as sv
from jaxcr import target as tg
from jaxcr.params import Options, Params
from jaxcr.robot import Robot

RUNNING, SUCCESS, STEP_LIMIT, NON_FINITE = 0, 1, 2, 3
#: ``STATUS_NAMES[status]`` is the name a status code stands for.
STATUS_NAMES = ("running", "success", "step_limit", "non_finite")


@struct.dataclass
class PlanState:
    """State of one plan. Shapes are per lane; a batch adds a leading axis.

    Attributes:
      q: ``(2S,)`` current joint angles (rad).
      step: planning steps taken (eq. 35 updates), int32.
      status: ``RUNNING``/``SUCCESS``/``STEP_LIMIT``/``NON_FINITE``, int32.
      gap: ``||P_A P_E||`` at ``q`` (m).
      min_clearance: smallest link-to-target clearance seen so far (m; < 0: collision).
      hit_limit: whether any step was cut by the joint limits.
      max_dq: largest single-step ``max |delta q|`` so far (rad).
      start_clearance: clearance at the start configuration (m; ``inf`` before the
        first step; < 0: the start itself collides, so no plan from it is collision-free).
      exit_clearance: smallest clearance since the first configuration with clearance
        >= 0 (m; ``inf`` until then): >= 0 means that once clear of the expanded target
        the plan never entered it again.
      backtracks: step halvings taken by ``step_control`` ``backtrack``/``slide`` (int32).
      stalls: periods in which no candidate step was accepted (the lane stood still).
      swept_clearance: a lower bound on the clearance over the whole path so far, the
        start and the motion between configurations included (``contact.swept_clearance``;
        m; >= 0: the swept path never touched the target).
      self_clearance: smallest ``contact.self_clearance`` seen so far (m; < 0: the arm
        passed through itself at some configuration).
      links: ``(n_links,)`` the link clearances at ``q`` as last observed (``inf``
        before the first observation).
      delta: ``(n_links,)`` the motion bound (``contact.motion_bound``, plus the
        target's own motion over the period) of the move into ``q`` (0 before the first
        move).
      previous: ``(2S,)`` the configuration before the last move (``q0`` before the
        first), for the arm's speed at the end (``Outcome.relative_speed``).
      encircled_at: the step at which the stop test first held (int32; -1 before).
      hold_broken: during the hold after it (``Options.hold_steps``), some observed
        configuration did not encircle the target (``metrics.encircled`` there).
      base: the base's pose (``servicer.Pose``: the arm's mount frame in the inertial
        frame; the identity with a fixed base, ``Options.base``).
      previous_base: the base's pose before the last move.
      max_cable_speed: the largest driving-cable speed of any move so far (m/s; eq. 4-6
        lengths, ``stepping.segment_cables``, over the period).
      obstacle_links, obstacle_delta, obstacle_clearance, obstacle_swept: with obstacles
        besides the target (``scene.obstacles``; ours), as ``links``, ``delta``,
        ``min_clearance`` and ``swept_clearance`` against them (the motion bound the arm's
        alone: they are static in the mount frame); ``None`` when the scene has none, so
        the state, and the program, are those of a plan without obstacles.
    """

    q: jnp.ndarray
    step: jnp.ndarray
    status: jnp.ndarray
    gap: jnp.ndarray
    min_clearance: jnp.ndarray
    hit_limit: jnp.ndarray
    max_dq: jnp.ndarray
    start_clearance: jnp.ndarray
    exit_clearance: jnp.ndarray
    backtracks: jnp.ndarray
    stalls: jnp.ndarray
    swept_clearance: jnp.ndarray
    self_clearance: jnp.ndarray
    links: jnp.ndarray
    delta: jnp.ndarray
    previous: jnp.ndarray
    encircled_at: jnp.ndarray
    hold_broken: jnp.ndarray
    base: sv.Pose
    previous_base: sv.Pose
    max_cable_speed: jnp.ndarray
    obstacle_links: jnp.ndarray | None = None
    obstacle_delta: jnp.ndarray | None = None
    obstacle_clearance: jnp.ndarray | None = None
    obstacle_swept: jnp.ndarray | None = None


class Outcome(NamedTuple):
    """What one finished plan reports (per lane; a batch adds a leading axis). The
    fields are in the order of the ``runs.parquet`` columns they fill.

    Attributes:
      status: int32 status code (``STATUS_NAMES[status]`` names it).
      steps: planning steps taken (eq. 35 updates).
      success: the stop test stopped the plan: the paper's ``||P_A P_E|| < 2 r_tar``
        (eq. 24), or with ``stop_test="encircled"`` (ours) ``caging.stop``.
      encircled: ``metrics.encircled`` of the plan (swept path and self-contact clear,
        sideways escape blocked at the end).
      axis_error: ``xi_err,ave`` of eq. (36) at the final configuration.
      final_gap: ``||P_A P_E||`` at the final configuration (m).
      min_clearance: smallest link-to-target clearance over the plan (m).
      swept_clearance, self_clearance: as in ``PlanState``.
      collided: the swept path may touch the target, or the arm itself, or an obstacle
        (``swept_clearance < 0`` or ``self_clearance < 0`` or
        ``obstacle_swept_clearance < 0``).
      hit_limit: a step was cut by the joint limits.
      max_dq: largest single-step ``max |delta q|`` (rad).
      enveloping_angle: angle the grasping segments sweep around the axis (rad).
      plane_offset: mean axial offset of the grasping segments from ``O_tar`` (m).
      opening: the sideways opening of the final configuration (m; ``metrics.sideways``).
      blocked: the final grasping segments block the target's sideways escape.
      axial_escape: the target can slide out of the final configuration along its axis.
      start_clearance, exit_clearance, backtracks, stalls: as in ``PlanState``.
      time_to_encircle: ``encircled_at T`` (s): when the stop test first held (``nan``:
        never).
      held: the stop test held, and every configuration of the hold after it (the
        ``Options.hold_steps`` periods, ``H = hold_steps T``) encircled the moving
        target, and the plan is ``encircled`` (swept path and self-contact clear over
        the approach and the hold). With no hold: ``success & encircled``.
      relative_speed: the largest speed (m/s) of a grasping-segment backbone vertex
        relative to the target's surface point nearest it, at the end (the arm's
        velocity over the last period, the surface's at the final time): what a soft
        capture must absorb. With a free base, velocities are inertial (the base's
        motion over the last period included).
      base_attitude_change: the angle (deg) the base has turned by at the end (0 with a
        fixed base): what the servicer's attitude control must undo.
      base_displacement: how far (m) the arm's mount point has moved at the end.
      momentum_residual: ``|(P, L)| / |(P_0, L_0)|`` of the last move: the momentum the
        base twist the plan applied leaves, over the momentum the same joint rates carry
        with the base held (``servicer.momentum``; 0 with a fixed base or no move).
      max_cable_speed: as in ``PlanState`` (m/s).
      q: ``(2S,)`` final configuration (rad).
      obstacle_clearance: the smallest clearance of the link tubes from the obstacles
        besides the target over the plan's configurations (m, exact; ours; ``inf``: the
        scene has none). Last, with a default, so outcomes built by hand need not name it.
      obstacle_swept_clearance: a certified lower bound on it over the whole swept path
        (m; as ``swept_clearance`` for the target; ``inf``: no obstacles).
    """

    status: jnp.ndarray
    steps: jnp.ndarray
    success: jnp.ndarray
    encircled: jnp.ndarray
    axis_error: jnp.ndarray
    final_gap: jnp.ndarray
    min_clearance: jnp.ndarray
    swept_clearance: jnp.ndarray
    self_clearance: jnp.ndarray
    collided: jnp.ndarray
    hit_limit: jnp.ndarray
    max_dq: jnp.ndarray
    enveloping_angle: jnp.ndarray
    plane_offset: jnp.ndarray
    opening: jnp.ndarray
    blocked: jnp.ndarray
    axial_escape: jnp.ndarray
    start_clearance: jnp.ndarray
    exit_clearance: jnp.ndarray
    backtracks: jnp.ndarray
    stalls: jnp.ndarray
    time_to_encircle: jnp.ndarray
    held: jnp.ndarray
    relative_speed: jnp.ndarray
    base_attitude_change: jnp.ndarray
    base_displacement: jnp.ndarray
    momentum_residual: jnp.ndarray
    max_cable_speed: jnp.ndarray
    q: jnp.ndarray
    obstacle_clearance: jnp.ndarray | float = float("inf")
    obstacle_swept_clearance: jnp.ndarray | float = float("inf")


class Observation(NamedTuple):
    """What one step sees at the current ``q`` (before moving).

    Attributes:
      gap: ``||P_A P_E||`` (m), the test of eq. (24).
      clearance: the backbone's clearance from the solid target (m, exact).
      links: ``(n_links,)`` each link's clearance (``contact.link_clearances``).
      self_clearance: the arm's clearance from itself (``contact.self_clearance``).
      forces: the fields at ``q`` (``fields.Forces``).
      time: ``()`` the step's time ``t = step T`` (s).
      target: the target where it is at ``time`` (``scene.at``; as the scenario gives
        its axis, before ``fields.planning_target``; inertial frame).
      obstacle_links: ``(n_links,)`` each link's clearance from the obstacles besides the
        target (``obstacles.obstacle_link_clearances``; ``None``: the scene has none).
    """

    gap: jnp.ndarray
    clearance: jnp.ndarray
    links: jnp.ndarray
    self_clearance: jnp.ndarray
    forces: fields.Forces
    time: jnp.ndarray
    target: tg.Target
    obstacle_links: jnp.ndarray | None = None


class Transition(NamedTuple):
    """One period of ``physics``: the observation at ``q`` and the move from it.

    Attributes:
      q: ``(2S,)`` the configuration after eq. (35) and the joint limits.
      hit_limit: the joint limits cut the move.
      observation: what ``q`` (before the move) shows.
      stop: the stop test holds at ``q`` before the move (``caging.stop``).
      halvings: step halvings of ``step_control`` (int32; 0 for ``cap``).
      stalled: no candidate step was accepted (``q`` is unchanged).
      swept: the move's certified swept bound (m; ``stepping.Move.swept``).
      delta: ``(n_links,)`` the motion bound the next observation certifies the move
        with (``contact.motion_bound`` plus the target's motion over the period; 0 when
        ``swept`` already certified it).
      enclosed: ``metrics.encircled`` at ``q`` (before the move) against the target
        where it is (the hold's test; computed only with ``Options.hold_steps > 0``,
        else ``stop``).
      base: the base's pose after the move (``servicer.advance``; unchanged with a
        fixed base).
      cable_speed: the move's largest driving-cable speed (m/s).
      obstacle_swept: the move's certified swept bound from the obstacles (m;
        ``stepping.Move.obstacle_swept``; ``inf`` with ``cap``); ``None``: no obstacles.
      obstacle_delta: ``(n_links,)`` the arm's motion bound the next observation
        certifies the move from the obstacles with (0 when ``obstacle_swept`` did);
        ``None``: no obstacles.
    """

    q: jnp.ndarray
    hit_limit: jnp.ndarray
    observation: Observation
    stop: jnp.ndarray
    halvings: jnp.ndarray
    stalled: jnp.ndarray
    swept: jnp.ndarray
    delta: jnp.ndarray
    enclosed: jnp.ndarray
    base: sv.Pose
    cable_speed: jnp.ndarray
    obstacle_swept: jnp.ndarray | None = None
    obstacle_delta: jnp.ndarray | None = None


World = tg.Target | sc.Scene
"""What a lane plans against: a ``Scene`` (the target at t = 0, its motion and the
planning clock), or a ``Target`` that hovers (``scene.still``)."""


def init_state(robot: Robot, q0: jnp.ndarray, target: World) -> PlanState:
    """A plan at ``q0`` that has not been observed yet (of ``target`` only whether its
    scene has obstacles is read: the state then tracks them, ``PlanState``)."""
    q0 = jnp.asarray(q0)
    dt = q0.dtype
    n_l = contact.n_links(robot)
    tracks = {}
    if isinstance(target, sc.Scene) and sc.obstacles(target) is not None:
        tracks = dict(obstacle_links=jnp.full((n_l,), jnp.inf, dt),
                      obstacle_delta=jnp.zeros((n_l,), dt),
                      obstacle_clearance=jnp.full((), jnp.inf, dt),
                      obstacle_swept=jnp.full((), jnp.inf, dt))
    return PlanState(
        q=q0,
        step=jnp.zeros((), jnp.int32),
        status=jnp.full((), RUNNING, jnp.int32),
        gap=jnp.full((), jnp.inf, dt),
        min_clearance=jnp.full((), jnp.inf, dt),
        hit_limit=jnp.zeros((), bool),
        max_dq=jnp.zeros((), dt),
        start_clearance=jnp.full((), jnp.inf, dt),
        exit_clearance=jnp.full((), jnp.inf, dt),
        backtracks=jnp.zeros((), jnp.int32),
        stalls=jnp.zeros((), jnp.int32),
        swept_clearance=jnp.full((), jnp.inf, dt),
        self_clearance=jnp.full((), jnp.inf, dt),
        links=jnp.full((contact.n_links(robot),), jnp.inf, dt),
        delta=jnp.zeros((contact.n_links(robot),), dt),
        previous=q0,
        encircled_at=jnp.full((), -1, jnp.int32),
        hold_broken=jnp.zeros((), bool),
        base=sv.Pose.identity(dt),
        previous_base=sv.Pose.identity(dt),
        max_cable_speed=jnp.zeros((), dt),
        **tracks,
    )


# ----------------------------------------------------------------- physics of one period


def physics(
    robot: Robot, q: jnp.ndarray, target: World, params: Params, options: Options,
    step: jnp.ndarray | int = 0, holding: jnp.ndarray | bool = False,
    base: sv.Pose | None = None,
    anyone: Callable[[jnp.ndarray], jnp.ndarray] | None = None,
) -> Transition:
    """One planning period of one lane at ``q`` (planning step ``step``): observe, then
    move (Figure 5).

    ``target`` is the raw scenario target (or its ``Scene``); the target is posed at
    ``t = step T`` (``scene.at``) and ``fields.planning_target`` is applied here. The
    fields, the caging objective and the slide see it at ``t + lookahead``; the
    observation, the stop test and the hold's test see it at ``t``; a move is measured
    against it at ``t + T`` and certified with its motion over the period
    (``stepping.backtrack``'s ``spread``; with ``cap``, the next observation's
    ``delta``). A hovering target gives the same values at every ``t``. With
    ``Options.hold_steps > 0``, from the period in which the stop test first holds and
    while ``holding`` (the hold after it), the move is the tracking step
    ``stepping.follow`` instead (the arm rides along with the target; it stands still
    beside a hovering one), certified the same way.
    With a free base (``Options.base = "free"``; ours) the target is seen from the base
    at ``base`` (``servicer.view``: every kinematic quantity is in the arm's mount
    frame), the base moves with the arm by zero momentum (``servicer.advance``), and
    the certificates add the target's apparent motion from that (``servicer.motion_bound``).
    With ``Options.reaction = "aware"`` the caging objective's step is taken through the
    one-period reaction (``servicer.reaction``, the generalized Jacobian), with the
    attitude rows of ``Params.k_attitude``. Every move is scaled to the driving-cable
    speed limit (``stepping.cable_limit``, ``Params.max_cable_speed``).
    With obstacles besides the target (``scene.obstacles``; ours) the link tubes'
    exact clearances from them are observed too; they join the stop test's and the
    hold's clearances, the caging objective's clearance rows (``caging.residuals``), the
    slide and the backtracking (``stepping.slide``, ``stepping.backtrack``: a move must
    be certified clear of them as of the target), and with ``cap`` the next
    observation certifies the move from them with the arm's motion bound. The paper's
    fields (eq. 27-34) do not see them.
    ``anyone`` (``need -> bool``; ``observed_step``'s with a ``group``): whether any
    running lane stepped together with this one needs a piece of work; where no lane
    does, the whole group skips it (``stepping.backtrack``'s escape candidates), with
    the same results. ``None``: every lane does all of it.
    Observes the gap (eq. 24), the exact clearances (``contact``: the link tubes against
    the solid target and against each other) and the stop test (``caging.stop``) at
    ``q``, then moves by ``q + dt dQ`` (eq. 35) with ``dQ`` from eq. (34) (plus the
    caging objective's increment, ours, ``caging.joint_increment``), the step scaled
    down so that ``max |delta q| <= max_joint_step``, controlled per
    ``options.step_control`` (``stepping``), and the joint limits applied per
    ``options.joint_limits`` (``clip`` or ``none``).
    """
    world = sc.of(target)
    t = sc.time(world, step)
    raw = sc.at(world, t)
    free = options.base == "free"
    pose = sv.Pose.identity(q.dtype) if base is None else base
    local = (lambda x: sv.view(pose, x)) if free else (lambda x: x)  # noqa: E731
    tgt = fields.planning_target(local(raw), options)
    seen = fields.planning_target(local(sc.at(world, t + world.lookahead)), options)
    after = fields.planning_target(local(sc.at(world, t + world.period)), options)
    spread = world.period * sc.speed_bound(world, tgt)
    if options.objective != "none" or options.stop_test == "encircled":
        params = caging.relaxed(params, step)
    kin = kinematics.forward(robot, q)
    g = metrics.gap(robot, kin, tgt, options)
    links = contact.link_clearances(robot, kin, tgt)
    c = jnp.min(links)
    c_self = contact.self_clearance(robot, kin)
    obstacles = sc.obstacles(world)  # None: none, and nothing of them is traced
    o_links = c_obs = None
    if obstacles is not None:
        o_links = ob.obstacle_link_clearances(robot, kin, obstacles)
        c_obs = jnp.min(o_links)
    stop = caging.stop(robot, kin, tgt, params, options, g, c, c_self, c_obs)
    enclosed = stop
    if options.hold_steps > 0:
        enclosed = metrics.encircled(c, c_self, metrics.sideways(robot, kin, tgt,
                                                                 options.n_grasp).blocked,
                                     c_obs)
    dq, f = fields.joint_increment(robot, q, seen, params, options, kin)
    if options.objective != "none":
        dq = dq + caging.joint_increment(robot, q, seen, params, options, step,
                                         _reaction_view(robot, world, pose, q, seen, params)
                                         if free and options.reaction == "aware" else None,
                                         obstacles)
    if options.step_control == "slide":  # its escape step: where backtrack measures it
        dq = stepping.slide_step(robot, q, kin, dq, seen, params, obstacles)
    delta = stepping.cap(params.dt * dq, params.max_joint_step)
    if options.hold_steps > 0:
        if free:  # the body's velocity at the key points, in the mount frame
            surface = pose.rotation.T @ sc.surface_velocity(
                world, t, sv.to_inertial(pose, kin.key_points)).T
            surface = surface.T
        else:
            surface = sc.surface_velocity(world, t, kin.key_points)
        ride = stepping.follow(robot, q, kin, tgt, surface, world.period, params)
        tracking = holding | stop  # from the period the stop test first holds in
        delta = jnp.where(tracking, ride, delta)
    reach = params.max_cable_speed * world.period
    delta = stepping.cable_limit(robot, q, delta, reach)
    escape = None
    if options.step_control == "slide":
        def escape():
            """``(2S,)`` the escape step (``stepping.escape_step``), held and cable-limited
            as ``delta``; ``stepping.backtrack`` calls it only where it measures it."""
            e = stepping.escape_step(robot, q, kin, seen, params, obstacles)
            if options.hold_steps > 0:
                e = jnp.where(tracking, ride, e)
            return stepping.cable_limit(robot, q, e, reach)

    def limit(x):
        return jnp.clip(x, -robot.q_max, robot.q_max) if options.joint_limits == "clip" else x

    hit = jnp.any(jnp.abs(q + delta) > robot.q_max)
    o_bound = None
    if options.step_control == "cap":
        move = stepping.Move(limit(q + delta), jnp.zeros((), jnp.int32), jnp.zeros((), bool),
                             jnp.full((), jnp.inf, q.dtype))
        arm = contact.motion_bound(robot, kin, move.q - q)
        bound = arm + spread  # at the next look
        if obstacles is not None:  # static: the arm's own motion only
            move = move._replace(obstacle_swept=jnp.full((), jnp.inf, q.dtype))
            o_bound = arm
    else:  # certified here; the next look adds only the end's clearance (a stall: the
        # target's motion towards the standing arm)
        move = stepping.backtrack(robot, q, kin, delta, links, after, options.backtracks,
                                  limit, escape, spread, obstacles, o_links, anyone)
        bound = jnp.where(move.stalled, spread, jnp.zeros_like(links))
        if obstacles is not None:  # certified (a stall: the arm stands still)
            o_bound = jnp.zeros_like(links)
    moved = pose
    swept = move.swept
    if free:  # the base's reaction to the accepted move, and its share of the certificate
        moved, swept, bound = _base_certificate(robot, world, pose, q, kin, move, links, t,
                                                spread, bound, options)
    cables = stepping.segment_cables(robot, q)
    speed = jnp.max(jnp.abs(stepping.segment_cables(robot, move.q) - cables)) / world.period
    return Transition(move.q, hit, Observation(g, c, links, c_self, f, t, raw, o_links), stop,
                      move.halvings, move.stalled, swept, bound, enclosed, moved, speed,
                      move.obstacle_swept, o_bound)


def _reaction_view(robot: Robot, world: sc.Scene, pose: sv.Pose, q: jnp.ndarray,
                   seen: tg.Target, params: Params):
    """``caging.joint_increment``'s ``view`` for ``reaction="aware"``: ``d -> (the target
    ``seen`` from the base displaced by the increment's reaction, the attitude rows
    sqrt(k_attitude) (phi + w(d)))`` (``servicer.reaction``; ``phi``: the base's
    attitude change so far)."""
    serv = sc.servicer(world)
    phi = sv.attitude_vector(pose.rotation)

    def view(d):
        moved, w = sv.reaction(robot, serv, q, d)
        return sv.view(moved, seen), jnp.sqrt(params.k_attitude) * (phi + w)

    return view


def _base_certificate(robot: Robot, world: sc.Scene, pose: sv.Pose, q: jnp.ndarray,
                      kin: kinematics.Kinematics, move: stepping.Move, links: jnp.ndarray,
                      t, spread, bound: jnp.ndarray, options: Options):
    """With a free base: the base's pose after ``move`` (``servicer.path``) and the move's
    swept-path certificate with the base's motion in it: ``(moved, swept, bound)``.

    Over the period the target moves in the mount frame by the base's motion too
    (``servicer.motion_bound``, per sub-interval of the path). With ``cap`` that is added
    to the next observation's motion bound. With ``backtrack``/``slide`` the certificate
    is the better of two lower bounds: the move's own (measured with the base still)
    less the base's whole share, and the chain over the path's ``n`` nodes: the exact
    link clearances at every node (the arm at ``q_k``, the target at ``t + k T / n`` as
    the base at node ``k`` sees it), each sub-interval ``contact.swept_clearance`` with
    ``1/n`` of the arm's motion bound and of the target's own, plus the base's share
    over that sub-interval."""
    n = options.base_substeps
    qs, poses = sv.path(robot, sc.servicer(world), pose, q, move.q, n)
    node = lambda k: jax.tree.map(lambda x: x[k], poses)  # noqa: E731
    moved = node(n)
    times = t + world.period * jnp.arange(n + 1, dtype=q.dtype) / n
    targets = [sc.at(world, times[k]) for k in range(n + 1)]
    shifts = jnp.stack([sv.motion_bound(node(k), node(k + 1), targets[k + 1]) for k in range(n)])
    if options.step_control == "cap":
        return moved, move.swept, bound + jnp.sum(shifts)
    clear = [links] + [
        contact.link_clearances(robot, kinematics.forward(robot, qs[k]),
                                fields.planning_target(sv.view(node(k), targets[k]), options))
        for k in range(1, n + 1)]
    arm = contact.motion_bound(robot, kin, move.q - q)
    chain = jnp.min(jnp.stack([
        contact.swept_clearance(clear[k], clear[k + 1], (arm + spread) / n + shifts[k])
        for k in range(n)]))
    swept = jnp.where(move.stalled, move.swept, jnp.maximum(move.swept - jnp.sum(shifts), chain))
    return moved, swept, bound


# ----------------------------------------------------------------- generic step around it


def step(
    robot: Robot, state: PlanState, target: World, params: Params, options: Options
) -> PlanState:
    """One planning period for one lane; a finished lane is returned unchanged.

    ``physics`` observes and moves; here the plan stops on success (eq. 24) or at
    ``max_steps``, and a non-finite update stops the lane with status ``NON_FINITE``
    keeping the last finite ``q``. With ``Options.hold_steps = H > 0`` the first success
    starts the hold instead (``encircled_at``): the plan goes on moving for ``H`` more
    periods (beyond ``max_steps`` if need be) and stops with ``SUCCESS`` after them, or
    as soon as an observed configuration does not encircle the target
    (``hold_broken``).
    """
    return observed_step(robot, state, target, params, options)[0]


def observed_step(
    robot: Robot, state: PlanState, target: World, params: Params, options: Options,
    group: str | None = None,
) -> tuple[PlanState, Observation]:
    """``step`` plus what it observed (``rollout`` records it; ``step`` drops it).

    ``group``: the name of the ``jax.vmap`` axis of the lanes stepped together
    (``LaneStep``), or ``None``. With it, work that no running lane of the group needs is
    skipped for all of them (``physics``'s ``anyone``: a ``psum`` over the axis)."""
    q = state.q
    holding = state.encircled_at >= 0
    running = state.status == RUNNING
    anyone = None
    if group is not None:
        def anyone(need):
            return jax.lax.psum((need & running).astype(jnp.int32), group) > 0
    tr = physics(robot, q, target, params, options, state.step, holding, state.base, anyone)
    g, c = tr.observation.gap, tr.observation.clearance
    finite = jnp.all(jnp.isfinite(tr.q)) & jnp.isfinite(g)
    first = ~holding & tr.stop
    broken = holding & ~tr.enclosed
    ends = (first & (options.hold_steps == 0)) | broken | (
        holding & (state.step - state.encircled_at >= options.hold_steps))
    status = jnp.where(
        ends,
        SUCCESS,
        jnp.where(
            ~holding & ~first & (state.step >= options.max_steps), STEP_LIMIT,
            jnp.where(finite, RUNNING, NON_FINITE)
        ),
    ).astype(jnp.int32)
    moves = status == RUNNING
    new = PlanState(
        q=jnp.where(moves, tr.q, q),
        step=state.step + moves.astype(jnp.int32),
        status=status,
        gap=g,
        min_clearance=jnp.minimum(state.min_clearance, c),
        hit_limit=state.hit_limit | (moves & tr.hit_limit),
        max_dq=jnp.where(moves, jnp.maximum(state.max_dq, jnp.max(jnp.abs(tr.q - q))),
                         state.max_dq),
        start_clearance=jnp.where(state.step == 0, c, state.start_clearance),
        exit_clearance=jnp.where(jnp.isfinite(state.exit_clearance) | (c >= 0),
                                 jnp.minimum(state.exit_clearance, c), state.exit_clearance),
        backtracks=state.backtracks + jnp.where(moves, tr.halvings, 0),
        stalls=state.stalls + (moves & tr.stalled).astype(jnp.int32),
        swept_clearance=jnp.minimum(
            jnp.minimum(state.swept_clearance, jnp.where(moves, tr.swept, jnp.inf)),
            contact.swept_clearance(state.links, tr.observation.links, state.delta)),
        self_clearance=jnp.minimum(state.self_clearance, tr.observation.self_clearance),
        links=tr.observation.links,
        delta=jnp.where(moves, tr.delta, 0.0),
        previous=jnp.where(moves, q, state.previous),
        encircled_at=jnp.where(first, state.step, state.encircled_at),
        hold_broken=state.hold_broken | broken,
        base=jax.tree.map(lambda a, b: jnp.where(moves, a, b), tr.base, state.base),
        previous_base=jax.tree.map(lambda a, b: jnp.where(moves, a, b), state.base,
                                   state.previous_base),
        max_cable_speed=jnp.where(moves, jnp.maximum(state.max_cable_speed, tr.cable_speed),
                                  state.max_cable_speed),
        **_obstacle_tracks(state, tr, moves),
    )
    return jax.tree.map(lambda a, b: jnp.where(running, a, b), new, state), tr.observation


def _obstacle_tracks(state: PlanState, tr: Transition, moves) -> dict:
    """The ``PlanState`` obstacle fields after ``tr`` (``{}`` without obstacles): as
    ``links``, ``delta``, ``min_clearance`` and ``swept_clearance`` for the target."""
    o_links = tr.observation.obstacle_links
    if o_links is None:
        return {}
    return dict(
        obstacle_links=o_links,
        obstacle_delta=jnp.where(moves, tr.obstacle_delta, 0.0),
        obstacle_clearance=jnp.minimum(state.obstacle_clearance, jnp.min(o_links)),
        obstacle_swept=jnp.minimum(
            jnp.minimum(state.obstacle_swept, jnp.where(moves, tr.obstacle_swept, jnp.inf)),
            contact.swept_clearance(state.obstacle_links, o_links, state.obstacle_delta)),
    )


def advance(
    robot: Robot,
    state: PlanState,
    target: World,
    params: Params,
    options: Options,
    n_steps,
) -> PlanState:
    """At most ``n_steps`` steps of one lane in a ``lax.while_loop`` (stops when done).

    ``n_steps`` may be a traced integer: one compiled loop serves every chunk length.
    """

    def cond(carry):
        i, s = carry
        return (i < n_steps) & (s.status == RUNNING)

    def body(carry):
        i, s = carry
        return i + 1, step(robot, s, target, params, options)

    return jax.lax.while_loop(cond, body, (jnp.zeros((), jnp.int32), state))[1]


def outcome(robot: Robot, state: PlanState, target: World, options: Options) -> Outcome:
    """Final metrics of one lane (eq. 24, 36 and the enclosure checks), the target posed
    at the final time ``step T``."""
    world = sc.of(target)
    t = sc.time(world, state.step)
    free = options.base == "free"
    raw = sc.at(world, t)
    tgt = fields.planning_target(sv.view(state.base, raw) if free else raw, options)
    kin = kinematics.forward(robot, state.q)
    side = metrics.sideways(robot, kin, tgt, options.n_grasp)
    o_swept = state.obstacle_swept  # None: the scene has no obstacles
    encircled = metrics.encircled(state.swept_clearance, state.self_clearance, side.blocked,
                                  o_swept)
    started = state.encircled_at >= 0
    held = (encircled & started & ~state.hold_broken
            & (state.step - state.encircled_at >= options.hold_steps))
    return Outcome(
        status=state.status,
        steps=state.step,
        success=state.status == SUCCESS,
        axis_error=metrics.axis_error(robot, kin, tgt, options.n_grasp),
        final_gap=metrics.gap(robot, kin, tgt, options),
        min_clearance=state.min_clearance,
        collided=_collided(state),
        hit_limit=state.hit_limit,
        max_dq=state.max_dq,
        enveloping_angle=metrics.enveloping_angle(robot, kin, tgt, options.n_grasp),
        plane_offset=metrics.plane_offset(robot, kin, tgt, options.n_grasp),
        start_clearance=state.start_clearance,
        exit_clearance=state.exit_clearance,
        backtracks=state.backtracks,
        stalls=state.stalls,
        swept_clearance=state.swept_clearance,
        self_clearance=state.self_clearance,
        opening=side.opening,
        blocked=side.blocked,
        axial_escape=metrics.axial_escape(robot, kin, tgt),
        encircled=encircled,
        time_to_encircle=jnp.where(started, sc.time(world, state.encircled_at), jnp.nan),
        held=held,
        relative_speed=relative_speed(robot, state, world, t, tgt, options.n_grasp, free),
        base_attitude_change=jnp.degrees(sv.log_angle(state.base.rotation)),
        base_displacement=vec.norm(state.base.position),
        momentum_residual=(momentum_residual(robot, state, world) if free
                           else jnp.zeros((), state.q.dtype)),
        max_cable_speed=state.max_cable_speed,
        q=state.q,
        obstacle_clearance=(jnp.full((), jnp.inf, state.q.dtype) if o_swept is None
                            else state.obstacle_clearance),
        obstacle_swept_clearance=(jnp.full((), jnp.inf, state.q.dtype) if o_swept is None
                                  else o_swept),
    )


def _collided(state: PlanState) -> jnp.ndarray:
    """``Outcome.collided``: the swept path may touch the target, the arm itself, or
    (with obstacles) an obstacle."""
    collided = ~((state.swept_clearance >= 0) & (state.self_clearance >= 0))
    if state.obstacle_swept is not None:
        collided = collided | (state.obstacle_swept < 0)
    return collided


def momentum_residual(robot: Robot, state: PlanState, world: sc.Scene) -> jnp.ndarray:
    """``()`` ``|(P, L)| / |(P_0, L_0)|`` (``servicer.momentum``, each part in its units)
    at the start of the last move, joint rates ``(q - previous) / T``, with the base
    twist the plan applied (``servicer.base_twist``) against the base held still (0
    when the plan never moved)."""
    serv = sc.servicer(world)
    rate = (state.q - state.previous) / world.period
    v, w = sv.base_twist(robot, serv, state.previous, rate)
    p, ang = sv.momentum(robot, serv, state.previous, rate, v, w)
    p0, ang0 = sv.momentum(robot, serv, state.previous, rate, 0 * v, 0 * w)
    scale = vec.norm(p0) + vec.norm(ang0)
    return jnp.where(scale > 0, (vec.norm(p) + vec.norm(ang)) / jnp.where(scale > 0, scale, 1.0),
                     0.0)


def relative_speed(robot: Robot, state: PlanState, world: sc.Scene, t, tgt: tg.Target,
                   n_grasp: int, free: bool = False) -> jnp.ndarray:
    """``()`` the largest speed (m/s) of a grasping-segment backbone vertex (``M + 1`` of
    them, ``metrics.grasp_chain``) relative to the target's surface point nearest it:
    ``max_j |(P_j(q) - P_j(q_prev)) / T - v_tar(s_j, t)|``, ``s_j = P_j - d_j u_j``
    (``target.cylinder_distance``), ``v_tar`` the body's point velocity at ``t``. With
    ``free`` (a free base) the points are taken to the inertial frame with the base's
    poses after and before the last move (``tgt`` is in the mount frame)."""
    now = metrics.grasp_chain(robot, kinematics.forward(robot, state.q), n_grasp)
    before = metrics.grasp_chain(robot, kinematics.forward(robot, state.previous), n_grasp)
    d, u = tg.cylinder_distance(tgt, now)
    surface = now - d[..., None] * u
    if free:
        now, surface = sv.to_inertial(state.base, now), sv.to_inertial(state.base, surface)
        before = sv.to_inertial(state.previous_base, before)
    v = (now - before) / world.period - sc.surface_velocity(world, t, surface)
    return jnp.max(vec.norm(v))


def plan(
    robot: Robot, q0: jnp.ndarray, target: World, params: Params, options: Options
) -> Outcome:
    """One complete plan (one lane, no compaction): ``vmap`` it for a simple batch."""
    state = advance(robot, init_state(robot, q0, target), target, params, options,
                    n_records(options))
    return outcome(robot, state, target, options)


# ----------------------------------------------------------------- trajectories


class Trajectory(NamedTuple):
    """Per-step record of one lane, leading axis ``T = max_steps + 1``.

    Record ``k`` is the state *before* the ``k``-th call of ``step``: record 0 is the
    start, and record ``k`` holds the configuration after ``k`` eq. (35) updates while
    the plan runs. The plan's stop shows as the first record whose ``status`` is not
    running (a repeat of the last configuration); later records repeat it. With a hold
    (``Options.hold_steps = H``), ``T = max_steps + 1 + H`` (``n_records``).

    Attributes:
      q: ``(T, 2S)`` configuration before the step (rad).
      status: ``(T,)`` status before the step.
      gap: ``(T,)`` ``||P_A P_E||`` at ``q`` (m).
      clearance: ``(T,)`` link-target clearance at ``q`` (m).
      f_rot, f_attp, f_atto: ``(T,)`` ``|F_rot|``, ``|F_attp|``, ``|F_atto|`` at ``q``.
      f_rep: ``(T,)`` ``sum_i |F_rep,i|`` at ``q``.
      time: ``(T,)`` the record's time ``k T`` (s).
      centre, axis: ``(T, 3)`` the target's centre (m) and unit axis at ``time``
        (``Observation.target``; inertial frame).
      base_position: ``(T, 3)`` the arm's mount point in the inertial frame (m; 0 with a
        fixed base).
      base_quaternion: ``(T, 4)`` the base's attitude ``(w, x, y, z)``, ``w >= 0``.
      cables: ``(T, S, 3)`` the driving-cable lengths (m; eq. 4-6,
        ``stepping.segment_cables``).
    """

    q: jnp.ndarray
    status: jnp.ndarray
    gap: jnp.ndarray
    clearance: jnp.ndarray
    f_rot: jnp.ndarray
    f_attp: jnp.ndarray
    f_atto: jnp.ndarray
    f_rep: jnp.ndarray
    time: jnp.ndarray
    centre: jnp.ndarray
    axis: jnp.ndarray
    base_position: jnp.ndarray
    base_quaternion: jnp.ndarray
    cables: jnp.ndarray


def n_records(options: Options) -> int:
    """``T`` of a ``Trajectory``: ``max_steps + 1`` records, plus the hold's periods."""
    return options.max_steps + 1 + options.hold_steps


def record(robot: Robot, state: PlanState, observation: Observation) -> Trajectory:
    """One record of ``Trajectory`` (no time axis): ``state`` before a step and what that
    step observed (``rollout`` and ``jaxcr.engine.record`` share it)."""
    f = observation.forces
    return Trajectory(
        q=state.q,
        status=state.status,
        gap=observation.gap,
        clearance=observation.clearance,
        f_rot=vec.norm(f.rot),
        f_attp=vec.norm(f.attp),
        f_atto=vec.norm(f.atto),
        f_rep=jnp.sum(vec.norm(f.rep)),
        time=observation.time,
        centre=observation.target.centre,
        axis=observation.target.axis,
        base_position=state.base.position,
        base_quaternion=sv.quaternion(state.base.rotation),
        cables=stepping.segment_cables(robot, state.q),
    )


def rollout(
    robot: Robot, q0: jnp.ndarray, target: World, params: Params, options: Options
) -> Trajectory:
    """Record every step of one plan with ``lax.scan`` (memory: ``n_records(options)
    x (5 S + 21)`` numbers per lane)."""

    def body(state, _):
        new, obs = observed_step(robot, state, target, params, options)
        return new, record(robot, state, obs)

    _, traj = jax.lax.scan(body, init_state(robot, q0, target), None,
                           length=n_records(options))
    return traj


# ----------------------------------------------------------------- the batch functions


class LaneInit(Protocol):
    """``Lane.init``: a plan of one lane at ``q0`` that has not been observed yet
    (``init_state``).

    Args:
      q0: ``(2S,)`` start configuration (rad).
      target: the lane's ``Target`` (scalar ``radius``/``length``, ``(3,)`` ``centre``/``axis``)
        or ``scene.Scene`` (``World``).

    Returns:
      ``PlanState`` of one lane (``q`` ``(2S,)``, scalar counters, ``(n_links,)`` ``links``
      and ``delta``).
    """

    def __call__(self, q0: jnp.ndarray, target: World) -> PlanState: ...


class LaneStep(Protocol):
    """``Lane.step``: one planning period of one lane (``observed_step``); a finished lane
    is returned unchanged.

    Args:
      state: the lane's ``PlanState`` (as ``LaneInit`` returns it).
      target: the lane's ``World`` (``Target`` or ``Scene``). params: the lane's ``Params``
        (scalar leaves).
      group: the ``axis_name`` of the ``jax.vmap`` that steps the lanes together
        (``jaxcr.engine``'s ``GROUP_AXIS``), or ``None`` (the default: no named axis is
        bound). With it, the step may skip work that no running lane of the batch needs
        (``observed_step``), with the same results.

    Returns:
      ``(PlanState, Observation)``: the state after the period, and what the period
      observed at ``state.q`` (scalars, ``(n_links,)`` ``links``, ``fields.Forces``).
    """

    def __call__(self, state: PlanState, target: World, params: Params,
                 group: str | None = None) -> tuple[PlanState, Observation]: ...


class LaneOutcome(Protocol):
    """``Lane.outcome``: the final metrics of one lane (``outcome``).

    Args:
      state: the lane's final ``PlanState``. target: the lane's ``World``.

    Returns:
      ``Outcome`` of one lane (scalars, ``q`` ``(2S,)``).
    """

    def __call__(self, state: PlanState, target: World) -> Outcome: ...


class LaneRecord(Protocol):
    """``Lane.record``: one ``Trajectory`` record of one lane (``record``; no time axis).

    Args:
      state: the lane's ``PlanState`` before a step.
      observation: what that step observed (``LaneStep``'s second output).

    Returns:
      ``Trajectory`` of scalars, ``q`` ``(2S,)``.
    """

    def __call__(self, state: PlanState, observation: Observation) -> Trajectory: ...


class Lane(NamedTuple):
    """The pure one-lane functions of one (robot, options), closed over both.

    ``jaxcr.engine`` vectorises these (and nothing else), so any ``physics`` runs in it.
    Shapes are one lane's (``jax.vmap`` adds the lane axis).

    Attributes:
      init: ``(q0, target) -> PlanState`` (``LaneInit``).
      step: ``(state, target, params, group=None) -> (PlanState, Observation)``
        (``LaneStep``).
      outcome: ``(state, target) -> Outcome`` (``LaneOutcome``).
      record: ``(state, observation) -> Trajectory`` record (``LaneRecord``).
    """

    init: LaneInit
    step: LaneStep
    outcome: LaneOutcome
    record: LaneRecord


class Planner(NamedTuple):
    """The functions of one (robot, options) (``make``).

    Attributes:
      robot, options: the static settings the functions close over.
      lane: the pure one-lane functions (``Lane``) that ``jaxcr.engine`` vectorises and
        runs over a batch of lanes (``engine.run``, ``engine.record``).
    """

    robot: Robot
    options: Options
    lane: Lane


#: Planners ``make`` keeps (least recently used dropped first). ``jaxcr.runner`` calls
#: ``make`` once per (robot, options) group per part, so the cache must hold every group
#: of a run (``configs/sweep.yaml``: 14), or each part would build new lane functions
#: and ``jaxcr.engine`` would compile them again; a bound keeps a long session that
#: sweeps many options from holding every planner (and, through ``engine``, every
#: compiled program) for the process's life. ``engine`` and ``preflight`` size their
#: caches of compiled programs from it.
CACHE_SIZE = 32


@functools.lru_cache(maxsize=CACHE_SIZE)
def make(robot: Robot, options: Options) -> Planner:
    """The ``Planner`` of ``(robot, options)``: built once per hashable pair (while in the
    cache, ``CACHE_SIZE``), so every caller shares its compiled programs."""
    return Planner(
        robot=robot,
        options=options,
        lane=Lane(
            init=lambda q, t: init_state(robot, q, t),
            step=lambda s, t, p, group=None: observed_step(robot, s, t, p, options, group),
            outcome=lambda s, t: outcome(robot, s, t, options),
            record=lambda s, o: record(robot, s, o),
        ),
    )
