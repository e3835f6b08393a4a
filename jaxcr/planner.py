"""The IAPF pre-grasping planner (Section 3.1 flow, eq. 34-35) as pure JAX functions.

One lane = one (start configuration, target, params). ``step`` is one planning period:
observe the configuration (grasping-area test, eq. 24), then move by eq. (34)-(35).
``advance`` runs a ``lax.while_loop`` of steps; ``plan_batch`` vmaps it over lanes and,
on the host, runs it in chunks of steps, compacting the lanes still running so
finished plans cost nothing (a vmapped while_loop otherwise runs every lane until the
slowest is done). No host callbacks inside the loop.
"""

from __future__ import annotations

import math
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxcr import fields, kinematics, metrics, struct, vec
from jaxcr import target as tg
from jaxcr.params import Options, Params
from jaxcr.robot import Robot

RUNNING, SUCCESS, STEP_LIMIT, NON_FINITE = 0, 1, 2, 3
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
    """

    q: jnp.ndarray
    step: jnp.ndarray
    status: jnp.ndarray
    gap: jnp.ndarray
    min_clearance: jnp.ndarray
    hit_limit: jnp.ndarray
    max_dq: jnp.ndarray


class Outcome(NamedTuple):
    """What one finished plan reports (per lane; batched adds a leading axis)."""

    status: jnp.ndarray
    steps: jnp.ndarray
    success: jnp.ndarray
    axis_error: jnp.ndarray
    final_gap: jnp.ndarray
    min_clearance: jnp.ndarray
    collided: jnp.ndarray
    hit_limit: jnp.ndarray
    max_dq: jnp.ndarray
    enveloping_angle: jnp.ndarray
    plane_offset: jnp.ndarray
    q: jnp.ndarray


def init_state(robot: Robot, q0: jnp.ndarray, target: tg.Target) -> PlanState:
    """A plan at ``q0`` that has not been observed yet."""
    q0 = jnp.asarray(q0)
    dt = q0.dtype
    return PlanState(
        q=q0,
        step=jnp.zeros((), jnp.int32),
        status=jnp.full((), RUNNING, jnp.int32),
        gap=jnp.full((), jnp.inf, dt),
        min_clearance=jnp.full((), jnp.inf, dt),
        hit_limit=jnp.zeros((), bool),
        max_dq=jnp.zeros((), dt),
    )


class Observation(NamedTuple):
    """What one step sees at the current ``q`` (before moving)."""

    gap: jnp.ndarray  # ||P_A P_E|| (m)
    clearance: jnp.ndarray  # link-to-target clearance (m)
    forces: fields.Forces


def step(
    robot: Robot, state: PlanState, target: tg.Target, params: Params, options: Options
) -> PlanState:
    """One planning period for one lane; a finished lane is returned unchanged.

    ``target`` is the raw scenario target; ``fields.planning_target`` is applied here.
    Order (Figure 5): observe ``q`` (gap, clearance); stop on success (eq. 24) or at
    ``max_steps``; else ``q <- q + dt dQ`` (eq. 35) with ``dQ`` from eq. (34), joint
    limits applied; a non-finite update stops the lane with status ``NON_FINITE`` and
    keeps the last finite ``q``.
    """
    return _step(robot, state, target, params, options)[0]


def _step(
    robot: Robot, state: PlanState, target: tg.Target, params: Params, options: Options
) -> tuple[PlanState, Observation]:
    """``step`` plus what it observed (``rollout`` records it; ``step`` drops it)."""
    tgt = fields.planning_target(target, options)
    q = state.q
    kin = kinematics.forward(robot, q)
    g = metrics.gap(robot, kin, tgt, options)
    c = metrics.clearance(robot, kin, tgt)
    dq, f = fields.joint_increment(robot, q, tgt, params, options, kin)
    delta = params.dt * dq
    size = jnp.max(jnp.abs(delta))
    delta = delta * jnp.minimum(1.0, params.max_joint_step / jnp.maximum(size, 1e-30))
    q_new = q + delta
    if options.joint_limits not in ("clip", "none"):
        raise ValueError(f"joint_limits: expected 'clip' or 'none', got {options.joint_limits!r}")
    hit = jnp.any(jnp.abs(q_new) > robot.q_max)
    if options.joint_limits == "clip":
        q_new = jnp.clip(q_new, -robot.q_max, robot.q_max)
    finite = jnp.all(jnp.isfinite(q_new)) & jnp.isfinite(g)
    status = jnp.where(
        g < 2 * tgt.radius,
        SUCCESS,
        jnp.where(
            state.step >= options.max_steps, STEP_LIMIT, jnp.where(finite, RUNNING, NON_FINITE)
        ),
    ).astype(jnp.int32)
    moves = status == RUNNING
    new = PlanState(
        q=jnp.where(moves, q_new, q),
        step=state.step + moves.astype(jnp.int32),
        status=status,
        gap=g,
        min_clearance=jnp.minimum(state.min_clearance, c),
        hit_limit=state.hit_limit | (moves & hit),
        max_dq=jnp.where(moves, jnp.maximum(state.max_dq, jnp.max(jnp.abs(q_new - q))), state.max_dq),
    )
    running = state.status == RUNNING
    return jax.tree.map(lambda a, b: jnp.where(running, a, b), new, state), Observation(g, c, f)


def advance(
    robot: Robot,
    state: PlanState,
    target: tg.Target,
    params: Params,
    options: Options,
    n_steps: int,
) -> PlanState:
    """At most ``n_steps`` steps of one lane in a ``lax.while_loop`` (stops when done)."""

    def cond(carry):
        i, s = carry
        return (i < n_steps) & (s.status == RUNNING)

    def body(carry):
        i, s = carry
        return i + 1, step(robot, s, target, params, options)

    return jax.lax.while_loop(cond, body, (jnp.zeros((), jnp.int32), state))[1]


def outcome(robot: Robot, state: PlanState, target: tg.Target, options: Options) -> Outcome:
    """Final metrics of one lane (eq. 24, 36 and the enclosure checks)."""
    tgt = fields.planning_target(target, options)
    kin = kinematics.forward(robot, state.q)
    return Outcome(
        status=state.status,
        steps=state.step,
        success=state.status == SUCCESS,
        axis_error=metrics.axis_error(robot, kin, tgt, options.n_grasp),
        final_gap=metrics.gap(robot, kin, tgt, options),
        min_clearance=state.min_clearance,
        collided=state.min_clearance < 0,
        hit_limit=state.hit_limit,
        max_dq=state.max_dq,
        enveloping_angle=metrics.enveloping_angle(robot, kin, tgt, options.n_grasp),
        plane_offset=metrics.plane_offset(robot, kin, tgt, options.n_grasp),
        q=state.q,
    )


def plan(
    robot: Robot, q0: jnp.ndarray, target: tg.Target, params: Params, options: Options
) -> Outcome:
    """One complete plan (one lane, no compaction): ``vmap`` it for a simple batch."""
    state = advance(robot, init_state(robot, q0, target), target, params, options,
                    options.max_steps + 1)
    return outcome(robot, state, target, options)


# ----------------------------------------------------------------- batched host driver


class BatchEngine:
    """Compiled, vmapped planner for one (robot, options) with lane compaction.

    ``run(q0, targets, params)`` plans every lane (leading axis B of each input) in
    chunks of ``chunk_steps`` steps; after each chunk only the lanes still running are
    gathered into the next sub-batch, padded to a bucket size (B, B/f, B/f^2, ...,
    multiples of the device count) so only a few shapes are ever compiled. With more
    than one device the sub-batch is sharded along the lane axis.
    """

    def __init__(
        self,
        robot: Robot,
        options: Options,
        chunk_steps: int = 32,
        bucket_factor: int = 4,
        min_bucket: int = 8,
        devices: list | None = None,
    ):
        if chunk_steps < 1:
            raise ValueError(f"chunk_steps: expected >= 1, got {chunk_steps}")
        if bucket_factor < 2:
            raise ValueError(f"bucket_factor: expected >= 2, got {bucket_factor}")
        self.robot, self.options = robot, options
        self.chunk_steps, self.bucket_factor, self.min_bucket = chunk_steps, bucket_factor, min_bucket
        self.devices = list(devices) if devices is not None else jax.devices()
        n_dev = len(self.devices)
        self._sharding = None
        if n_dev > 1:
            mesh = jax.sharding.Mesh(np.array(self.devices), ("lanes",))
            self._sharding = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("lanes"))
        self._init = jax.jit(jax.vmap(lambda q, t: init_state(robot, q, t)))
        self._advance = jax.jit(
            jax.vmap(lambda s, t, p: advance(robot, s, t, p, options, chunk_steps))
        )
        self._outcome = jax.jit(jax.vmap(lambda s, t: outcome(robot, s, t, options)))

    def bucket_sizes(self, n: int) -> list[int]:
        """Sub-batch sizes used for ``n`` lanes, largest first."""
        mult = len(self.devices)
        rnd = lambda k: int(math.ceil(k / mult) * mult)  # noqa: E731
        sizes = [rnd(n)]
        while sizes[-1] > max(self.min_bucket, mult):
            nxt = rnd(max(self.min_bucket, sizes[-1] // self.bucket_factor))
            if nxt >= sizes[-1]:
                break
            sizes.append(nxt)
        return sizes

    def _put(self, tree):
        if self._sharding is None:
            return jax.tree.map(jnp.asarray, tree)
        return jax.device_put(tree, self._sharding)

    def run(
        self,
        q0: np.ndarray,
        targets: tg.Target,
        params: Params,
        on_chunk: Callable[[int, int], None] | None = None,
    ) -> dict[str, np.ndarray]:
        """Plan all lanes; returns numpy arrays of ``Outcome`` fields, leading axis B.

        Args:
          q0: ``(B, 2S)`` start configurations. targets, params: leaves with leading B.
          on_chunk: called on the host after each chunk as ``on_chunk(n_done, B)``.
        """
        q0 = np.asarray(q0)
        n = q0.shape[0]
        host_t = jax.tree.map(np.asarray, targets)
        host_p = jax.tree.map(np.asarray, params)
        sizes = self.bucket_sizes(n)
        pad = sizes[0] - n
        idx0 = np.concatenate([np.arange(n), np.zeros(pad, int)])
        take = lambda tree, idx: jax.tree.map(lambda a: a[idx], tree)  # noqa: E731
        state = jax.tree.map(
            np.asarray, self._init(self._put(q0[idx0]), self._put(take(host_t, idx0)))
        )
        state = take(state, np.arange(n))
        active = np.arange(n)
        while active.size:
            size = next(s for s in reversed(sizes) if s >= active.size)
            idx = np.concatenate([active, np.full(size - active.size, active[0])])
            sub = self._advance(
                self._put(take(state, idx)), self._put(take(host_t, idx)), self._put(take(host_p, idx))
            )
            sub = jax.tree.map(np.asarray, sub)
            for name in PlanState.__dataclass_fields__:
                getattr(state, name)[active] = getattr(sub, name)[: active.size]
            active = active[getattr(sub, "status")[: active.size] == RUNNING]
            if on_chunk is not None:
                on_chunk(n - active.size, n)
        out = self._outcome(self._put(take(state, idx0)), self._put(take(host_t, idx0)))
        return {k: np.asarray(v)[:n] for k, v in out._asdict().items()}


# ----------------------------------------------------------------- trajectories


class Trajectory(NamedTuple):
    """Per-step record of one lane, leading axis ``max_steps + 1`` (step 0 = start).

    Rows after the plan stopped repeat its final state (``status != RUNNING``).
    """

    q: jnp.ndarray  # (T, 2S) configuration before the step
    status: jnp.ndarray  # (T,)
    gap: jnp.ndarray  # (T,) ||P_A P_E|| at q
    clearance: jnp.ndarray  # (T,) link-target clearance at q
    f_rot: jnp.ndarray  # (T,) |F_rot|
    f_attp: jnp.ndarray  # (T,) |F_attp|
    f_atto: jnp.ndarray  # (T,) |F_atto|
    f_rep: jnp.ndarray  # (T,) sum_i |F_rep,i|


def rollout(
    robot: Robot, q0: jnp.ndarray, target: tg.Target, params: Params, options: Options
) -> Trajectory:
    """Record every step of one plan with ``lax.scan`` (memory: ``(max_steps + 1)
    x (2S + 7)`` numbers per lane)."""

    def body(state, _):
        new, obs = _step(robot, state, target, params, options)
        f = obs.forces
        rec = Trajectory(
            q=state.q,
            status=state.status,
            gap=obs.gap,
            clearance=obs.clearance,
            f_rot=vec.norm(f.rot),
            f_attp=vec.norm(f.attp),
            f_atto=vec.norm(f.atto),
            f_rep=jnp.sum(vec.norm(f.rep)),
        )
        return new, rec

    _, traj = jax.lax.scan(body, init_state(robot, q0, target), None, length=options.max_steps + 1)
    return traj
