"""Step control (``jaxcr.stepping``): ``cap`` keeps the direction and the bound, ``backtrack``
accepts only steps whose whole path is certified clear (checked against the exact clearance
sampled densely along the path), stalls when none is, respects the joint limits it is given
and lets a lane that starts inside the target move only outwards; ``slide`` removes the part
of the step that drives near key points into the target."""

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jaxcr import contact, kinematics, scenarios, stepping
from jaxcr.params import Params
from jaxcr.robot import Robot
from jaxcr.target import Target

ROBOT = Robot()
Q = jnp.array(scenarios.C0_SPATIAL)
KIN = kinematics.forward(ROBOT, Q)
NEAR_POINT = 89  # a key point of the third segment
#: halvings ``backtrack`` tries in these tests
N = 6


def clip(q):
    return jnp.clip(q, -ROBOT.q_max, ROBOT.q_max)


def _frame():
    """Key point ``NEAR_POINT`` at the spatial C0, its outward normal ``n`` (perpendicular to
    the backbone) and ``J^T n`` (the joint direction that moves it along ``n``)."""
    kp = np.asarray(KIN.key_points)
    tangent = kp[NEAR_POINT + 1] - kp[NEAR_POINT - 1]
    tangent /= np.linalg.norm(tangent)
    n = np.cross(tangent, [0.0, 1.0, 0.0])
    n /= np.linalg.norm(n)
    jac = np.asarray(kinematics.key_point_jacobians(ROBOT, Q))[NEAR_POINT]  # (3, 2S)
    return kp[NEAR_POINT], tangent, n, n @ jac


POINT, TANGENT, NORMAL, OUTWARD = _frame()


def target_at(gap: float, radius: float = 0.06) -> Target:
    """A cylinder beside ``NEAR_POINT`` (on the side of ``-NORMAL``), its surface ``gap``
    beyond the link tube (``gap < 0``: it overlaps the arm)."""
    axis = np.cross(TANGENT, NORMAL)
    centre = POINT - NORMAL * (radius + ROBOT.r_cr + gap)
    return Target(jnp.asarray(centre), jnp.asarray(axis), jnp.asarray(radius), jnp.asarray(0.3))


def direction(v, size: float) -> jnp.ndarray:
    v = jnp.asarray(v, jnp.float64)
    return v * size / jnp.max(jnp.abs(v))


def free(q):
    return q


@functools.lru_cache(maxsize=None)
def backtracker(n: int = N, limit=clip):
    """``stepping.backtrack`` from ``q`` with ``n`` halvings and the joint limits ``limit``,
    jitted: ``(q, delta, target) -> Move``."""

    @jax.jit
    def bt(q, delta, target):
        kin = kinematics.forward(ROBOT, q)
        links = contact.link_clearances(ROBOT, kin, target)
        return stepping.backtrack(ROBOT, q, kin, delta, links, target, n, limit)

    return bt


_backtrack = backtracker()
slide = jax.jit(lambda dq, target, params: stepping.slide(ROBOT, Q, KIN, dq, target, params))


@jax.jit
def _path_clearance(q0, q1, target):
    """The exact clearance at 129 configurations on the straight line ``q0 -> q1``."""
    s = jnp.linspace(0.0, 1.0, 129)[:, None]
    kin = kinematics.forward(ROBOT, q0[None] + s * (q1 - q0)[None])
    return jax.vmap(lambda k: contact.clearance(ROBOT, k, target))(kin)


def clearance(q, target) -> float:
    return float(contact.clearance(ROBOT, kinematics.forward(ROBOT, q), target))


# ----------------------------------------------------------------------------------- cap


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-3.0, 3.0, allow_subnormal=False), min_size=8, max_size=8),
       st.floats(1e-3, 2.0))
def test_cap_keeps_the_direction_within_the_bound(v, bound):
    # (XLA on CPU flushes subnormal numbers to zero: none are drawn, and a scaled one may
    # underflow: atol)
    delta = jnp.asarray(v, jnp.float64)
    out = np.asarray(stepping.cap(delta, bound))
    size = float(jnp.max(jnp.abs(delta)))
    assert np.max(np.abs(out)) <= bound * (1 + 1e-12)
    if size <= bound:
        np.testing.assert_array_equal(out, delta)  # already within: untouched
    else:
        np.testing.assert_allclose(out, np.asarray(delta) * bound / size, rtol=1e-12,
                                   atol=1e-300)


def test_cap_without_a_bound_is_the_identity_with_a_finite_tangent():
    delta = jnp.array([0.3, -2.0, 0.0, 1e3, 0, 0, 0, 0.1])
    np.testing.assert_array_equal(stepping.cap(delta, math.inf), delta)
    np.testing.assert_array_equal(stepping.cap(jnp.zeros(8), 0.1), jnp.zeros(8))
    # forward mode (jax.jacfwd, as experiments/bptt_gradients.py differentiates a plan):
    # the where's unselected branch inf / size has an infinite tangent, never taken
    jac = jax.jacfwd(lambda d: stepping.cap(d, jnp.inf))(delta)
    np.testing.assert_array_equal(jac, jnp.eye(8))


# ----------------------------------------------------------------------------- backtrack


def test_a_clear_step_is_taken_whole():
    target = target_at(0.3)
    delta = direction(OUTWARD, 0.02)
    move = _backtrack(Q, delta, target)
    assert int(move.halvings) == 0 and not bool(move.stalled)
    np.testing.assert_array_equal(move.q, Q + delta)
    assert 0 <= float(move.swept) <= clearance(Q, target)


def test_a_step_into_the_target_is_halved_until_certified():
    target = target_at(0.02)
    delta = direction(-OUTWARD, 0.04)
    assert clearance(Q + delta, target) < 0  # the whole step would collide
    move = _backtrack(Q, delta, target)
    h = int(move.halvings)
    assert 0 < h <= N and not bool(move.stalled)
    np.testing.assert_array_equal(move.q, clip(Q + delta * 0.5**h))
    assert float(move.swept) >= 0
    assert float(jnp.min(_path_clearance(Q, move.q, target))) >= float(move.swept)


def test_no_certified_step_is_a_stall():
    target = target_at(1e-4)
    # one candidate (no halvings), which collides: the lane stays where it is
    delta = direction(-OUTWARD, 0.04)
    assert clearance(Q + delta, target) < 0
    move = backtracker(0)(Q, delta, target)
    assert bool(move.stalled) and int(move.halvings) == 1
    np.testing.assert_array_equal(move.q, Q)
    assert float(move.swept) == math.inf


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=8, max_size=8), st.floats(0.005, 0.4))
def test_backtracking_accepts_only_certified_steps(v, size):
    """Whatever the direction: an accepted step is a halving of the capped step whose
    whole path is clear (the exact clearance sampled along it is never below the
    certified bound, which is >= 0); otherwise the lane stalls where it is."""
    if max(abs(x) for x in v) < 1e-3:
        v = [1.0] + list(v[1:])
    target = target_at(0.01)
    delta = direction(v, size)
    move = _backtrack(Q, delta, target)
    h = int(move.halvings)
    if bool(move.stalled):
        assert h == N + 1 and float(move.swept) == math.inf
        np.testing.assert_array_equal(move.q, Q)
        return
    np.testing.assert_array_equal(move.q, clip(Q + delta * 0.5**h))
    swept = float(move.swept)
    assert swept >= 0
    assert float(jnp.min(_path_clearance(Q, move.q, target))) >= swept


def test_the_joint_limits_cut_the_step():
    target = target_at(0.3)
    q = Q.at[0].set(ROBOT.q_max - 0.01)
    delta = jnp.zeros(8).at[0].set(0.1).at[3].set(-0.05)
    move = _backtrack(q, delta, target)
    assert int(move.halvings) == 0 and not bool(move.stalled)
    assert float(move.q[0]) == ROBOT.q_max  # clipped
    np.testing.assert_array_equal(move.q[1:], (q + delta)[1:])
    # without limits the same step goes beyond q_max
    np.testing.assert_array_equal(backtracker(N, free)(q, delta, target).q, q + delta)


def test_from_inside_the_target_only_outward_steps_are_taken():
    target = target_at(-0.01)
    assert clearance(Q, target) < 0
    out = _backtrack(Q, direction(OUTWARD, 0.05), target)
    assert not bool(out.stalled) and int(out.halvings) == 0
    assert clearance(out.q, target) > clearance(Q, target)
    into = _backtrack(Q, direction(-OUTWARD, 0.02), target)  # every halving goes deeper
    assert bool(into.stalled)
    np.testing.assert_array_equal(into.q, Q)


def test_escape_candidates_are_skipped_only_when_no_lane_needs_them():
    """``backtrack``'s ``anyone``: with a group sum over the ``vmap`` axis every lane's
    move is the one measured without it, bit for bit, whether some lane of the batch
    needs the escape candidates (lane 0: its only candidate collides, the escape step
    is clear) or none does; a gate that says no lane needs them leaves lane 0 stalled,
    so the gate decides what is measured."""
    into, clear = target_at(0.01), target_at(0.3)
    delta = direction(-OUTWARD, 0.04)
    escape = direction(OUTWARD, 0.02)
    assert clearance(Q + delta, into) < 0

    def move(q, d, target, anyone=None, lazy=False):
        kin = kinematics.forward(ROBOT, q)
        links = contact.link_clearances(ROBOT, kin, target)
        return stepping.backtrack(ROBOT, q, kin, d, links, target, 0, clip,
                                  (lambda: escape) if lazy else escape, anyone=anyone)

    def grouped(need):
        return jax.lax.psum(need.astype(jnp.int32), "g") > 0

    plain = jax.jit(jax.vmap(move))
    gated = jax.jit(jax.vmap(functools.partial(move, anyone=grouped, lazy=True),
                             axis_name="g"))  # the escape step as a function, called if needed
    never = jax.jit(jax.vmap(functools.partial(move, anyone=lambda need: need & False)))
    stack = lambda *xs: jax.tree.map(lambda *a: jnp.stack(a), *xs)  # noqa: E731
    mixed = (stack(Q, Q), stack(delta, -delta), stack(into, clear))
    ref = plain(*mixed)
    assert int(ref.halvings[0]) == 1 and not bool(ref.stalled[0])  # lane 0 escapes
    assert int(ref.halvings[1]) == 0  # lane 1 takes its step
    outward = (stack(Q, Q), stack(-delta, -delta), stack(clear, into))  # no lane needs them
    for batch in (mixed, outward):
        want, got = plain(*batch), gated(*batch)
        for name, a, b in zip(stepping.Move._fields, got, want):
            if a is not None:
                np.testing.assert_array_equal(a, b, err_msg=name)
    skipped = never(*mixed)
    assert bool(skipped.stalled[0]) and int(skipped.halvings[0]) == 5
    np.testing.assert_array_equal(skipped.q[1], ref.q[1])


# ---------------------------------------------------------------------------------- slide


def _weighted_clearance(q, w, target):
    """``sum_i w_i d_i(q)``: the key points' clearances, weighted as ``slide`` weighs
    them at the start configuration."""
    d, _ = contact.point_clearance(ROBOT, target, kinematics.forward(ROBOT, q).key_points)
    return jnp.sum(w * d)


def _rate(q, dq, target, params):
    """The first-order change of the weighted clearance along ``dq``."""
    d, _ = contact.point_clearance(ROBOT, target, KIN.key_points)
    w = jax.nn.relu(params.slide_margin - d) / params.slide_margin
    return float(jax.jvp(lambda x: _weighted_clearance(x, w, target), (q,), (dq,))[1])


def test_slide_leaves_a_step_far_from_the_target_alone():
    dq = direction(-OUTWARD, 1.0)
    out, escape = slide(dq, target_at(0.3), Params(max_joint_step=0.05))
    np.testing.assert_array_equal(out, dq)  # no key point within slide_margin
    assert float(jnp.max(jnp.abs(escape))) == pytest.approx(0.05, rel=1e-12)


def test_slide_projects_out_the_part_into_the_target():
    target, params = target_at(0.005), Params(max_joint_step=0.05)
    dq = direction(-OUTWARD, 1.0) + direction(np.arange(8.0) - 3.5, 0.3)
    assert _rate(Q, dq, target, params) < 0  # the step drives near points inwards
    out, escape = slide(dq, target, params)
    assert abs(_rate(Q, out, target, params)) <= 1e-9 * float(jnp.max(jnp.abs(dq)))
    assert not np.allclose(out, dq)
    # a step that already moves away is left alone
    away = direction(OUTWARD, 1.0)
    np.testing.assert_array_equal(slide(away, target, params)[0], away)
    # the escape: max_joint_step long, raising the deepest key point's clearance
    assert float(jnp.max(jnp.abs(escape))) == pytest.approx(0.05, rel=1e-12)
    d, _ = contact.point_clearance(ROBOT, target, KIN.key_points)
    deepest = jax.nn.one_hot(jnp.argmin(d), d.shape[0])
    assert float(jax.jvp(lambda x: _weighted_clearance(x, deepest, target), (Q,),
                         (escape,))[1]) > 0
