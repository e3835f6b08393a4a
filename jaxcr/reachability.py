"""Reachability (ours): is a configuration certified reachable from C0 by a collision-free
joint path? The ceiling (``jaxcr.ceiling``) asks it of its certificates.

A certificate is *reachable* when the joint-space
straight line from C0 to it is certified collision-free: cut into pieces (``pieces``
to start, each uncertified piece bisected up to ``max_halvings`` times), every piece
``[q_a, q_b]`` must have ``contact.swept_clearance(c(q_a), c(q_b),
contact.motion_bound(robot, kin(q_a), q_b - q_a)) >= 0`` (the link tubes never touch
the target in between) and ``contact.self_clearance >= 0`` at both ends; by default
(``self_swept``) the self-contact is also certified in between, pair by pair, with the
same motion bound (a pair's distance moves at most ``delta_i + delta_j`` over a piece).
This is a *sufficient* test only: ``reachable = False`` means "not certified by the
straight path", not "unreachable" (another path may well exist, and a planner may find
it). A C0 that overlaps the target (or itself) is never reachable.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from jaxcr import contact, kinematics, target as tg
from jaxcr.robot import Robot
from jaxcr.scenarios import C0_SPATIAL

#: Reachability statuses (``reachable``'s ``status``).
CERTIFIED, COLLIDES, UNDECIDED = "certified", "collides", "undecided"


def per_target(c0, T: int, n_q: int) -> np.ndarray:
    """``(T, n_q)`` one start configuration per target from ``c0`` (``(n_q,)`` or
    ``(T, n_q)``)."""
    c0 = np.asarray(C0_SPATIAL if c0 is None else c0, np.float64)
    if c0.shape not in ((n_q,), (T, n_q)):
        raise ValueError(f"c0: expected ({n_q},) or ({T}, {n_q}), got {c0.shape}")
    return np.broadcast_to(c0, (T, n_q))


def _self_pair_clearances(robot: Robot, kin) -> tuple[jnp.ndarray, np.ndarray, np.ndarray]:
    """``(clearance (..., P), first, second)``: the surface distance of every pair of
    ``contact.self_pairs`` (its minimum is ``contact.self_clearance``)."""
    v = contact.backbone(robot, kin)
    i, j = contact.self_pairs(robot)
    dist, _, _ = contact.segment_segment(v[..., i, :], v[..., i + 1, :],
                                         v[..., j, :], v[..., j + 1, :])
    return dist - 2 * robot.r_cr, i, j


@functools.partial(jax.jit, static_argnames=("self_swept",))
def _pieces(robot, qa, qb, centre, axis, radius, length, self_swept):
    """Per piece ``[qa, qb]`` (leading axis ``P``): ``(swept, end, self_end,
    self_swept, end_a)``: the swept clearance bound from the target, the smaller end
    clearance, the smaller end self-clearance, the swept self-clearance bound (``inf``
    when not asked for) and the clearance at ``qa``."""
    target = tg.Target(centre=centre, axis=axis, radius=radius, length=length)
    kin_a, kin_b = kinematics.forward(robot, qa), kinematics.forward(robot, qb)
    c_a = contact.link_clearances(robot, kin_a, target)
    c_b = contact.link_clearances(robot, kin_b, target)
    delta = contact.motion_bound(robot, kin_a, qb - qa)
    swept = contact.swept_clearance(c_a, c_b, delta)
    end_a = jnp.min(c_a, -1)
    end = jnp.minimum(end_a, jnp.min(c_b, -1))
    self_end = jnp.minimum(contact.self_clearance(robot, kin_a),
                           contact.self_clearance(robot, kin_b))
    if self_swept:
        s_a, i, j = _self_pair_clearances(robot, kin_a)
        s_b, _, _ = _self_pair_clearances(robot, kin_b)
        bound = 0.5 * (s_a + s_b - delta[..., i] - delta[..., j])
        s_sw = jnp.min(jnp.minimum(bound, jnp.minimum(s_a, s_b)), -1)
    else:
        s_sw = jnp.full_like(self_end, jnp.inf)
    return swept, end, self_end, s_sw, end_a


def reachable(robot: Robot, targets: tg.Target, q, c0=None, pieces: int = 64,
              max_halvings: int = 12, max_pieces: int = 1 << 15, self_swept: bool = True,
              batch: int = 4096) -> dict:
    """Whether each configuration ``q (T, n_q)`` is certified reachable from ``c0``
    (``(n_q,)`` or ``(T, n_q)``, default ``C0_SPATIAL``) by a collision-free joint path
    against ``targets`` (leaves ``(T, ...)``; solid cylinders).

    The test is the joint-space straight line ``c0 -> q``, cut into ``pieces`` equal
    pieces; a piece ``[q_a, q_b]`` is certified when ``contact.swept_clearance`` of its
    ends' link clearances with ``contact.motion_bound(robot, kin(q_a), q_b - q_a)`` is
    ``>= 0`` and ``contact.self_clearance >= 0`` at both ends (with ``self_swept``, the
    default, the self-contact of every pair is bounded over the piece too, by
    ``(s(q_a) + s(q_b) - delta_i - delta_j) / 2``). An uncertified piece is bisected, at
    most ``max_halvings`` times (and while the path has at most ``max_pieces`` pieces;
    pieces are evaluated ``batch`` at a time, padded: one compiled shape);
    the path is decided *not* certified as soon as a piece end touches the target or
    itself (the straight line then collides), or when the bisection gives up.

    This is a SUFFICIENT test: ``reachable`` True proves a collision-free path (the
    straight line); False means only "not certified by the straight path" -- another
    path (or a planner) may still get there. A ``c0`` that overlaps the target or
    itself is never reachable.

    Returns host arrays: ``reachable (T,)`` bool, ``status (T,)`` (``CERTIFIED``,
    ``COLLIDES``: some point of the line touches the target or the arm itself,
    ``UNDECIDED``: the bisection gave up), ``start_clearance`` (m, at ``c0``),
    ``path_clearance`` (m, the certified lower bound of the target clearance along the
    line; nan unless certified) and ``pieces (T,)`` (certified pieces: for a certified
    path, its final partition).
    """
    q = np.asarray(q, np.float64)
    T, n_q = q.shape
    c0 = np.array(per_target(c0, T, n_q))
    leaves = [np.broadcast_to(np.asarray(x, np.float64), shape) for x, shape in
              zip((targets.centre, targets.axis, targets.radius, targets.length),
                  ((T, 3), (T, 3), (T,), (T,)))]
    status = np.full(T, CERTIFIED, dtype=object)
    alive = np.ones(T, bool)
    bound = np.full(T, np.inf)
    n_cert = np.zeros(T, np.int64)
    start = np.full(T, np.nan)
    # pending pieces: path, t_a, t_b, halvings so far
    path = np.repeat(np.arange(T), pieces)
    ta = np.tile(np.arange(pieces) / pieces, T)
    tb = np.tile(np.arange(1, pieces + 1) / pieces, T)
    level = np.zeros(path.shape, np.int64)
    while path.size:
        res = [np.empty(path.size) for _ in range(5)]
        for a in range(0, path.size, batch):
            sl = slice(a, min(a + batch, path.size))
            p = path[sl]
            pad = np.concatenate([np.arange(p.size), np.zeros(batch - p.size, np.int64)])
            pp, sa, sb = p[pad], ta[sl][pad, None], tb[sl][pad, None]
            qa = c0[pp] + sa * (q[pp] - c0[pp])
            qb = c0[pp] + sb * (q[pp] - c0[pp])
            out = _pieces(robot, jnp.asarray(qa), jnp.asarray(qb),
                          *(jnp.asarray(x[pp]) for x in leaves), self_swept)
            for r, o in zip(res, out):
                r[sl] = np.asarray(o)[:p.size]
        swept, end, self_end, s_sw, end_a = res
        start[path[ta == 0]] = end_a[ta == 0]  # the pieces that start at c0
        hit = (end < 0) | (self_end < 0)  # a point of the line touches: not certifiable
        ok = (swept >= 0) & (s_sw >= 0) & ~hit
        bad = np.unique(path[hit])
        status[bad[alive[bad]]] = COLLIDES
        alive[bad] = False
        np.minimum.at(bound, path[ok], swept[ok])
        n_cert += np.bincount(path[ok], minlength=T)
        split = ~ok & ~hit & alive[path]
        n_split = np.bincount(path[split], minlength=T)
        give_up = split & ((level >= max_halvings) | (n_cert + 2 * n_split > max_pieces)[path])
        gone = np.unique(path[give_up])
        status[gone[alive[gone]]] = UNDECIDED
        alive[gone] = False
        split &= alive[path]
        mid = 0.5 * (ta[split] + tb[split])
        ta, tb = np.stack([ta[split], mid], 1).ravel(), np.stack([mid, tb[split]], 1).ravel()
        path = np.repeat(path[split], 2)
        level = np.repeat(level[split] + 1, 2)
    reach = status == CERTIFIED
    return dict(reachable=reach, status=status, start_clearance=start,
                path_clearance=np.where(reach, bound, np.nan), pieces=n_cert)
