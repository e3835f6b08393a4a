"""Planner-free encirclement ceiling (ours): can ANY configuration within the joint
limits encircle a target, and can the arm get there from C0 along a straight line?

**Certificate.** A configuration ``q`` is a *certificate* for a target when

* ``metrics.encircled(clearance, self_clearance, blocked)`` holds at ``q`` -- the one
  owner of the outcome, at one configuration (its clearance passed as the swept
  clearance): the link tubes clear of the solid finite target (``metrics.clearance``,
  exact, end faces and rims included), no two links that share no joint overlap
  (``contact.self_clearance``) and the grasping segments block the target's sideways
  escape (``metrics.sideways(...).blocked``: opening ``< 2 r_tar``, every grasping
  vertex within the target's axial slab);
* and ``|q_i| <= q_max`` (the joint limits).

``hard_metrics`` computes that decision (``certified``) with diagnostics beside it (the
eq. 24 gaps, the enveloping angle, the plane offset, the opening, the slab excess);
only ``certified`` decides. Ignoring how the robot gets there, the fraction of targets
with a certificate bounds from above every planner's encircled rate.

**Reachability** (``jaxcr.reachability.reachable``): whether the joint-space straight
line from C0 to a certificate is certified collision-free (a sufficient test only).

**Search.** For every target, ``S`` starts (C0, noisy copies of it, random
configurations, "wrap" and target-aimed wrap configurations) are optimised with Adam on
a smooth penalty (``loss``) in the unconstrained parametrisation ``q = q_max tanh(z)``
(joint limits hold by construction). Every ``check_every`` iterations the exact test is
applied to every lane; a target has a certificate if any lane passes at any checkpoint
(each lane keeps the configuration of its first pass). Gradients are forward mode
(``2S`` tangents, ``jax.jvp``), much cheaper to compile than reverse mode through
``kinematics.forward``. After the search every passing lane's certificate is tested
for reachability and a reachable one is reported when there is one.

Loss (all ``h`` a Huber-like smooth hinge, ``h(x) = x^2/2`` on ``[0, 1]``,
``x - 1/2`` above, 0 below; ``c_k``: ``contact.point_clearance`` of the key points,
the ball of radius ``r_CR`` about each against the solid target, end faces and rims
included; ``a_v``: axial coordinates of the grasping vertices)::

    L = w_g h((gap_bb - (2 (r_tar + r_CR) - m_g)) / s_g)    opening proxy (see below)
      + w_w h((pi + m_w - enveloping_angle) / s_w)         wrap the axis
      + w_a sum_v h((|a_v| - (L_tar / 2 - m_a)) / s_a)     grasping vertices in the slab
      + w_c sum_k h((m_c - c_k) / s_c)                     clear of the solid target
      + w_s h((m_s - self_clearance) / s_s)                clear of itself

with ``w_g, w_c, w_s`` ramped linearly from ``w0`` to 1 over the first ``ramp``
fraction of the iterations (continuation: first wrap and slab, then gap and
clearances). The gap term is a smooth stand-in for the opening: with the grasping
segments in the slab and clear of the target, a wrap beyond pi whose end-to-end
backbone distance is below ``2 (r_tar + r_CR)`` makes the first and last grasping
links' fundamental cycle wind with opening ``< 2 r_tar``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time

import jax
import jax.numpy as jnp
import numpy as np
import optax

from jaxcr import contact, fields, grasping, kinematics, metrics, target as tg
from jaxcr.params import Options
from jaxcr.robot import Robot
from jaxcr.reachability import per_target, reachable



@dataclasses.dataclass(frozen=True)
class Config:
    """Search hyper-parameters (hashable: static under jit).

    Starts per target: ``1 (C0) + n_near + n_random + n_wrap + n_aimed``, in that order.
    """

    n_near: int = 15  #: C0 + Gaussian noise (std ``near_std``) starts
    n_random: int = 8
    n_wrap: int = 0
    n_aimed: int = 8  #: target-aware wrap starts (``aimed_wraps``)
    iters: int = 200
    lr: float = 0.05
    lr_final: float = 1.0  #: cosine decay of the learning rate to lr * lr_final (1: constant)
    check_every: int = 10
    # margins of the smooth objective (the hard test has none)
    m_gap: float = 0.02
    m_slab: float = 0.02
    m_wrap: float = 0.15
    m_clear: float = 0.005
    m_self: float = 0.005
    # scales of the hinge arguments
    s_gap: float = 0.02
    s_slab: float = 0.02
    s_wrap: float = 0.2
    s_clear: float = 0.01
    s_self: float = 0.01
    # weights and continuation
    w_gap: float = 1.0
    w_slab: float = 1.0
    w_wrap: float = 1.0
    w_clear: float = 1.0
    w_self: float = 1.0  #: weight of the self-contact penalty (0: off)
    w0: float = 0.05  #: initial weight factor of the gap and clearance terms
    ramp: float = 0.3  #: fraction of iterations over which w0 -> 1
    # start sampling
    near_std: float = 0.2  #: rad
    random_scale: float = 0.9  #: random starts uniform in +-random_scale q_max
    wrap_bend: tuple[float, float] = (0.5, 1.0)  #: wrap bend range, fraction of q_max
    aimed_del: float = 0.6  #: aimed starts: delivery angles uniform in +-aimed_del q_max
    aimed_bend: tuple[float, float] = (0.35, 0.8)  #: aimed starts: bend, fraction of q_max
    seed: int = 0

    def __post_init__(self):  # lists (from JSON) -> tuples, so the config stays hashable
        for f in ("wrap_bend", "aimed_bend"):
            object.__setattr__(self, f, tuple(getattr(self, f)))

    @property
    def n_starts(self) -> int:
        return 1 + self.n_near + self.n_random + self.n_wrap + self.n_aimed


# ----------------------------------------------------------------------------- metrics
def hard_metrics(robot: Robot, q: jnp.ndarray, tgt: tg.Target, n_grasp: int) -> dict:
    """The exact test of one configuration (one planning target): ``certified``
    (``metrics.encircled`` at ``q`` and within the joint limits, the decision) and the
    terms and diagnostics beside it, all scalars:

    ``clearance``, ``self_clearance`` (m), ``opening`` (m, ``inf``: no winding cycle),
    ``blocked``, ``in_slab``, ``winding`` (``metrics.sideways``), ``encircled``,
    ``in_limits``; diagnostics only: ``slab_excess`` (m, largest grasping-vertex
    ``|axial| - L / 2``, ``<= 0`` in the slab), ``gap_inner``, ``gap_backbone`` (eq. 24
    readings, m), ``wrap`` (enveloping angle, rad), ``plane`` (plane offset, m)."""
    kin = kinematics.forward(robot, q)
    clear = metrics.clearance(robot, kin, tgt)
    self_c = contact.self_clearance(robot, kin)
    side = metrics.sideways(robot, kin, tgt, n_grasp)
    in_limits = jnp.all(jnp.abs(q) <= robot.q_max)
    enc = metrics.encircled(clear, self_c, side.blocked)
    axial = tg.axial(tgt, metrics.grasp_chain(robot, kin, n_grasp))
    return dict(
        certified=enc & in_limits,
        encircled=enc,
        in_limits=in_limits,
        clearance=clear,
        self_clearance=self_c,
        opening=side.opening,
        blocked=side.blocked,
        in_slab=side.in_slab,
        winding=side.winding,
        slab_excess=jnp.max(jnp.abs(axial)) - tgt.length / 2,
        gap_inner=metrics.gap(robot, kin, tgt, Options(n_grasp=n_grasp, gap_points="inner")),
        gap_backbone=metrics.gap(robot, kin, tgt,
                                 Options(n_grasp=n_grasp, gap_points="backbone")),
        wrap=metrics.enveloping_angle(robot, kin, tgt, n_grasp),
        plane=metrics.plane_offset(robot, kin, tgt, n_grasp),
    )


def violation_score(m: dict, r_tar, r_cr):
    """Number of failed terms of the test + a normalised violation size in [0, 1) per
    term (used only to pick the 'best start' of a target without a certificate)."""
    xp = jnp if isinstance(m["wrap"], jnp.ndarray) else np
    # the opening when some cycle winds, else the end-to-end gap (its stand-in)
    opening = xp.where(xp.isfinite(m["opening"]), m["opening"],
                       m["gap_backbone"] - 2 * r_cr)
    v = [
        xp.maximum(-m["clearance"], 0) / 0.2,
        xp.maximum(-m["self_clearance"], 0) / 0.07,
        xp.maximum(m["slab_excess"], 0) / 0.5,
        xp.where(m["blocked"] | ~m["in_slab"], 0.0,
                 xp.maximum(opening - 2 * r_tar, 1e-6) / (2 * r_tar)),
        xp.where(xp.isfinite(m["opening"]), 0.0, xp.maximum(math.pi - m["wrap"], 1e-6) / math.pi),
    ]
    n_fail = sum((x > 0).astype(float) for x in v[:4])
    return n_fail + sum(xp.minimum(x, 1.0) for x in v) / 5.5


# ----------------------------------------------------------------------------- objective
def _h(x):
    """Smooth hinge: 0 below 0, x^2/2 on [0, 1], x - 1/2 above (C1, bounded slope)."""
    x = jnp.maximum(x, 0.0)
    return jnp.where(x < 1.0, 0.5 * x * x, x - 0.5)


def loss(robot: Robot, z: jnp.ndarray, tgt: tg.Target, n_grasp: int, cfg: Config, ramp_w):
    """The smooth encirclement penalty of ``q = q_max tanh(z)`` (module docstring)."""
    q = robot.q_max * jnp.tanh(z)
    kin = kinematics.forward(robot, q)
    r = tgt.radius
    gap = metrics.gap(robot, kin, tgt, Options(n_grasp=n_grasp, gap_points="backbone"))
    env = metrics.enveloping_angle(robot, kin, tgt, n_grasp)
    axial = tg.axial(tgt, metrics.grasp_chain(robot, kin, n_grasp))
    clear, _ = contact.point_clearance(robot, tgt, kin.key_points)
    l_gap = cfg.w_gap * _h((gap - (2 * (r + robot.r_cr) - cfg.m_gap)) / cfg.s_gap)
    l_wrap = cfg.w_wrap * _h((math.pi + cfg.m_wrap - env) / cfg.s_wrap)
    l_slab = cfg.w_slab * jnp.sum(_h((jnp.abs(axial) - (tgt.length / 2 - cfg.m_slab))
                                     / cfg.s_slab))
    l_clear = cfg.w_clear * jnp.sum(_h((cfg.m_clear - clear) / cfg.s_clear))
    ramped = l_gap + l_clear
    if cfg.w_self > 0:
        self_c = contact.self_clearance(robot, kin)
        ramped = ramped + cfg.w_self * _h((cfg.m_self - self_c) / cfg.s_self)
    return ramp_w * ramped + l_wrap + l_slab


def _value_and_grad_fwd(f, z):
    """Value and gradient of scalar ``f`` at ``z (n,)`` by forward mode (n tangents)."""
    n = z.shape[-1]
    basis = jnp.eye(n, dtype=z.dtype)
    vals, tans = jax.vmap(lambda t: jax.jvp(f, (z,), (t,)))(basis)
    return vals[0], tans


# ----------------------------------------------------------------------------- starts
def aimed_wraps(robot: Robot, tgt: tg.Target, q_del: jnp.ndarray, bend: jnp.ndarray):
    """Target-aware wrap start: given delivery angles ``q_del (2,)`` and a bend magnitude,
    give every grasping joint the same ``(qx, qy)`` so that the curl's rotation axis
    (for small angles ``R1 (qx, qy, 0)`` in the world, ``R1`` = delivery end frame)
    lies along the target axis, with the sign that turns the tangent towards the axis.
    """
    n_g = robot.n_segments - 1
    q = jnp.concatenate([q_del, jnp.zeros(2 * n_g, q_del.dtype)])
    frame = kinematics.forward(robot, q).segment_ends[0]
    rot, p_a = frame[:3, :3], frame[:3, 3]
    n_loc = rot.T @ tgt.axis
    d = n_loc[:2] / jnp.sqrt(jnp.sum(n_loc[:2] ** 2) + 1e-12)  # bend direction (qx, qy)
    # curvature direction for bend (dx, dy): u x e_z with u = (dx, dy, 0) -> (dy, -dx, 0)
    curv_world = rot @ jnp.array([d[1], -d[0], 0.0])
    to_axis = -tg.radial(tgt, p_a)
    sign = jnp.where(jnp.dot(curv_world, to_axis) >= 0, 1.0, -1.0)
    g = sign * bend * d
    return jnp.concatenate([q_del, jnp.tile(g, n_g)])


def make_starts(robot: Robot, cfg: Config, tgts: tg.Target, key=None, c0=None) -> np.ndarray:
    """``(T, S, n_q)`` start configurations (q, within the limits) for planning targets
    ``tgts`` (leaves ``(T, ...)``); ``c0`` (default ``C0_SPATIAL``; ``(n_q,)`` or
    ``(T, n_q)``) is the first start and the centre of the near starts."""
    key = jax.random.PRNGKey(cfg.seed) if key is None else key
    T = int(tgts.radius.shape[0])
    c0 = jnp.asarray(per_target(c0, T, robot.n_q))
    return np.asarray(_starts(robot, cfg, tgts, key, c0))


@functools.partial(jax.jit, static_argnames=("cfg",))
def _starts(robot: Robot, cfg: Config, tgts: tg.Target, key, c0):
    qm = robot.q_max
    k1, k2, k3, k4, k5, k6, k7, k8 = jax.random.split(key, 8)
    T = tgts.radius.shape[0]
    c0 = c0[:, None, :]
    near = c0 + cfg.near_std * jax.random.normal(k6, (T, cfg.n_near, robot.n_q))
    rnd = jax.random.uniform(k1, (T, cfg.n_random, robot.n_q), minval=-1, maxval=1)
    rnd = cfg.random_scale * qm * rnd
    # wrap starts: delivery segment random, grasping segments equal bends b (cos p, sin p)
    n_w = cfg.n_wrap
    q_del = jax.random.uniform(k2, (T, n_w, 2), minval=-0.9, maxval=0.9) * qm
    b = jax.random.uniform(k3, (T, n_w, 1), minval=cfg.wrap_bend[0], maxval=cfg.wrap_bend[1])
    # half of the wrap planes pure x or pure y bends (planar curls), half any direction
    p_any = jax.random.uniform(k4, (T, n_w, 1), minval=0, maxval=2 * math.pi)
    p_axis = (jax.random.randint(k5, (T, n_w, 1), 0, 4) * (math.pi / 2)).astype(p_any.dtype)
    planar = (jnp.arange(n_w) % 2 == 0)[None, :, None]
    p = jnp.where(planar, p_axis, p_any)
    bend = jnp.concatenate([jnp.cos(p), jnp.sin(p)], -1) * b * qm  # (T, n_w, 2)
    wrap = jnp.concatenate([q_del, jnp.tile(bend, (1, 1, robot.n_segments - 1))], -1)
    # aimed wraps
    n_a = cfg.n_aimed
    a_del = jax.random.uniform(k7, (T, n_a, 2), minval=-1, maxval=1) * cfg.aimed_del * qm
    a_b = jax.random.uniform(k8, (T, n_a), minval=cfg.aimed_bend[0], maxval=cfg.aimed_bend[1]) * qm
    per_t = jax.vmap(lambda t, qd, bb: jax.vmap(
        lambda q1, b1: aimed_wraps(robot, t, q1, b1))(qd, bb))
    aimed = per_t(tgts, a_del, a_b) if n_a else jnp.zeros((T, 0, robot.n_q), c0.dtype)
    starts = jnp.concatenate([c0, near, rnd, wrap, aimed], 1)
    return jnp.clip(starts, -0.999 * qm, 0.999 * qm)


# ----------------------------------------------------------------------------- search
def _planning_targets(targets: tg.Target) -> tg.Target:
    opts = Options()
    return jax.vmap(lambda t: fields.planning_target(t, opts))(
        jax.tree_util.tree_map(jnp.asarray, targets)
    )


@functools.partial(jax.jit, static_argnames=("n_grasp", "cfg"))
def _search(robot, tgts: tg.Target, q0: jnp.ndarray, n_grasp: int, cfg: Config):
    """Optimise ``q0 (T, S, n)`` against ``tgts (T,)``; returns per-lane records."""
    T, S, n = q0.shape
    lane_tgt = jax.tree_util.tree_map(lambda x: jnp.repeat(x, S, 0), tgts)
    r_lane = lane_tgt.radius
    z = jnp.arctanh(q0.reshape(T * S, n) / robot.q_max)
    n_blocks = max(cfg.iters // cfg.check_every, 1)
    total = n_blocks * cfg.check_every
    sched = optax.cosine_decay_schedule(cfg.lr, total, alpha=cfg.lr_final)
    opt = optax.adam(sched)
    state = opt.init(z)
    ramp_iters = max(int(cfg.ramp * total), 1)

    # a jitted test: its trace is shared by the eval_shape below and the loop
    hard_j = jax.jit(hard_metrics, static_argnames=("n_grasp",))

    def vg(z_l, t_l, w):
        return _value_and_grad_fwd(lambda zz: loss(robot, zz, t_l, n_grasp, cfg, w), z_l)

    vg_b = jax.vmap(vg, in_axes=(0, 0, None))
    hard_b = jax.vmap(lambda q, t: hard_j(robot, q, t, n_grasp=n_grasp))

    def step(i, carry):
        z, state = carry
        w = cfg.w0 + (1 - cfg.w0) * jnp.minimum(i / ramp_iters, 1.0)
        _, g = vg_b(z, lane_tgt, w)
        upd, state = opt.update(g, state, z)
        return optax.apply_updates(z, upd), state

    def evaluate(z):
        q = robot.q_max * jnp.tanh(z)
        m = hard_b(q, lane_tgt)
        return q, m, m["certified"], violation_score(m, r_lane, robot.r_cr)

    def pick(c, a, b):  # per lane: a where c, else b
        return jnp.where(c.reshape(c.shape + (1,) * (a.ndim - 1)), a, b)

    def update(rec, it, q, m, ok, score):
        new = ok & ~rec["ok"]
        better = score < rec["score"]
        return dict(
            ok=rec["ok"] | ok,
            q=pick(new, q, rec["q"]),
            first=jnp.where(new, it, rec["first"]),
            score=jnp.where(better, score, rec["score"]),
            qbest=pick(better, q, rec["qbest"]),
            mbest=jax.tree_util.tree_map(lambda a, b: pick(better, a, b), m, rec["mbest"]),
        )

    def block(b, carry):  # block 0 only evaluates the starts (one trace of the test)
        z, state, rec = carry
        z, state = jax.lax.fori_loop(
            jnp.maximum(b - 1, 0) * cfg.check_every, b * cfg.check_every, step, (z, state)
        )
        rec = update(rec, b * cfg.check_every, *evaluate(z))
        return z, state, rec

    one = jax.eval_shape(lambda q, t: hard_j(robot, q, t, n_grasp=n_grasp), z[0],
                         jax.tree_util.tree_map(lambda x: x[0], lane_tgt))  # (a cached trace)
    rec = dict(ok=jnp.zeros(T * S, bool), q=jnp.zeros_like(z), first=jnp.full(T * S, -1),
               score=jnp.full(T * S, jnp.inf, z.dtype), qbest=jnp.zeros_like(z),
               mbest=jax.tree_util.tree_map(lambda s: jnp.zeros((T * S,) + s.shape, s.dtype),
                                            one))
    z, state, rec = jax.lax.fori_loop(0, n_blocks + 1, block, (z, state, rec))
    return jax.tree_util.tree_map(lambda x: x.reshape((T, S) + x.shape[1:]), rec)


def search(robot: Robot, targets: tg.Target, cfg: Config = Config(), lanes: int = 3200,
           starts: np.ndarray | None = None, c0=None, reach: bool = True,
           verbose: bool = False, **reach_kw) -> dict:
    """Run the ceiling search over a batch of scenario targets (``Target`` with leaves
    ``(T, ...)``, the scenario's axis sign; the planning sign is applied here), in chunks
    of about ``lanes`` (target, start) lanes.

    Args:
      c0: the start configuration of the plans the ceiling stands for (``(n_q,)`` or
        ``(T, n_q)``, default ``C0_SPATIAL``): the first start, the centre of the near
        starts, and the start of the reachability test.
      reach: test every passing lane's certificate for reachability from ``c0``
        (``reachable``, with ``reach_kw``) and report a reachable one when there is one.

    Returns host numpy arrays:
      ``certified (T,)``: some start passed the exact test (``hard_metrics``) at some
      checkpoint; ``q (T, n_q)``: the certificate (a reachable one if any, else the
      first passing lane's) or, without one, the best configuration found;
      ``lane (T,)``: its start (-1: none passed); ``reachable (T,)``: ``q`` is certified
      reachable from ``c0`` by the straight line (False without ``reach``);
      ``reach_status (T,)``: ``reachable``'s status of ``q`` (``""`` when not tested);
      ``ok (T, S)`` per start, ``first (T, S)`` iteration of its first pass (-1: never),
      ``lane_q (T, S, n_q)`` each lane's first passing configuration,
      ``lane_reachable (T, S)``; at the best start (lowest ``violation_score`` over starts
      and checkpoints) ``best_start``, ``best_q`` and the metrics ``best_<metric>``;
      ``seconds``, ``reach_seconds``: wall times, ``n_starts``.
    """
    r_tar = float(np.asarray(targets.radius).reshape(-1)[0])
    n_g = grasping.n_grasp(robot, r_tar)
    T = int(np.asarray(targets.radius).shape[0])
    c0 = per_target(c0, T, robot.n_q)
    tg_all = _planning_targets(targets)
    t0 = time.time()
    q0_all = make_starts(robot, cfg, tg_all, c0=c0) if starts is None else np.asarray(starts)
    S = q0_all.shape[1]
    chunk = max(1, min(T, lanes // S))
    out = []
    for a in range(0, T, chunk):
        b = min(a + chunk, T)
        sl = jax.tree_util.tree_map(lambda x: x[a:b], tg_all)
        q0 = jnp.asarray(q0_all[a:b])
        if b - a < chunk:  # pad to the compiled shape
            pad = chunk - (b - a)
            sl = jax.tree_util.tree_map(lambda x: jnp.concatenate([x, x[-1:].repeat(pad, 0)]), sl)
            q0 = jnp.concatenate([q0, q0[-1:].repeat(pad, 0)])
        rec = jax.device_get(_search(robot, sl, q0, n_g, cfg))
        out.append(jax.tree_util.tree_map(lambda x: np.asarray(x)[: b - a], rec))
        if verbose:
            print(f"  targets {a}-{b}: {time.time() - t0:.1f} s", flush=True)
    rec = jax.tree_util.tree_map(lambda *xs: np.concatenate(xs, 0), *out)
    seconds = time.time() - t0
    idx = np.arange(T)
    ok = rec["ok"]
    lane_reach = np.zeros_like(ok)
    lane_status = np.full(ok.shape, "", dtype=object)
    t1 = time.time()
    if reach and ok.any():
        ti, si = np.nonzero(ok)
        pick = jax.tree_util.tree_map(lambda x: np.asarray(x)[ti], targets)
        r = reachable(robot, pick, rec["q"][ti, si], c0[ti], **reach_kw)
        lane_reach[ti, si] = r["reachable"]
        lane_status[ti, si] = r["status"]
    best = np.argmin(rec["score"], axis=1)
    certified = ok.any(1)
    lane = np.where(lane_reach.any(1), np.argmax(lane_reach, 1),
                    np.where(certified, np.argmax(ok, 1), -1))
    res = dict(seconds=seconds, reach_seconds=time.time() - t1, n_starts=S,
               certified=certified, lane=lane, reachable=lane_reach.any(1),
               reach_status=np.where(certified, lane_status[idx, np.maximum(lane, 0)], ""),
               ok=ok, first=rec["first"], lane_q=rec["q"], lane_reachable=lane_reach,
               best_start=best, best_q=rec["qbest"][idx, best])
    res["q"] = np.where(certified[:, None], rec["q"][idx, np.maximum(lane, 0)], res["best_q"])
    for k, v in rec["mbest"].items():
        res["best_" + k] = v[idx, best]
    return res


@functools.partial(jax.jit, static_argnames=("n_grasp",))
def _verify(robot, q, tgts, n_grasp):
    return jax.vmap(lambda qq, t: hard_metrics(robot, qq, t, n_grasp))(q, tgts)


def verify(robot: Robot, targets: tg.Target, q: np.ndarray) -> dict:
    """Re-evaluate the exact test of ``q (T, n_q)`` against ``targets`` (independent of
    the search; for checking claimed certificates): ``hard_metrics`` as host arrays,
    ``certified`` the decision."""
    r_tar = float(np.asarray(targets.radius).reshape(-1)[0])
    n_g = grasping.n_grasp(robot, r_tar)
    m = _verify(robot, jnp.asarray(q), _planning_targets(targets), n_g)
    return {k: np.asarray(v) for k, v in m.items()}
