"""Exact contact geometry (jaxcr.contact) against brute-force dense sampling."""

import jax
import jax.numpy as jnp
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from jaxcr import contact, kinematics, scenarios
from jaxcr.robot import Robot
from jaxcr.target import Target

ROBOT = Robot()
DENSE = np.linspace(0.0, 1.0, 4001)


def _np_cylinder_sdf(p, centre, axis, r, h):
    """Independent numpy signed distance to the solid finite cylinder."""
    d = p - centre
    a = np.sum(d * axis, -1)
    rho = np.linalg.norm(d - a[..., None] * axis, axis=-1)
    w = np.stack([rho - r, np.abs(a) - h], -1)
    return np.linalg.norm(np.maximum(w, 0), axis=-1) + np.minimum(w.max(-1), 0)


coord = st.floats(-0.6, 0.6)
point = st.tuples(coord, coord, coord)


@settings(max_examples=60, deadline=None)
@given(point, point, st.floats(0.05, 0.2), st.floats(0.05, 0.4), point)
def test_segment_cylinder_is_the_dense_minimum(p0, p1, r, h, direction):
    p0, p1 = np.array(p0), np.array(p1)
    axis = np.array(direction) + np.array([0.0, 0.0, 1e-3])
    axis /= np.linalg.norm(axis)
    centre = np.array([0.05, -0.02, 0.03])
    d, t = contact.segment_cylinder(jnp.asarray(p0), jnp.asarray(p1), jnp.asarray(centre),
                                    jnp.asarray(axis), r, h)
    dense = _np_cylinder_sdf(p0 + DENSE[:, None] * (p1 - p0), centre, axis, r, h)
    length = np.linalg.norm(p1 - p0)
    # never above the sampled minimum, never below it by more than the sampling allows
    assert float(d) <= dense.min() + 1e-9
    assert float(d) >= dense.min() - length / (len(DENSE) - 1) - 1e-9
    # the value is the distance at the returned parameter
    at_t = _np_cylinder_sdf(p0 + float(t) * (p1 - p0), centre, axis, r, h)
    np.testing.assert_allclose(float(d), at_t, atol=1e-12)


def _np_segment_minimum(p0, p1, centre, axis, r, h):
    """The minimum over the segment by a 4001-point grid, then 200 ternary steps inside
    the best grid interval's neighbours (numpy; the distance is convex along a line)."""
    f = lambda t: _np_cylinder_sdf(p0 + t * (p1 - p0), centre, axis, r, h)  # noqa: E731
    grid = np.linspace(0.0, 1.0, 4001)
    k = int(np.argmin([f(t) for t in grid]))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, 4000)]
    for _ in range(200):
        m1, m2 = lo + (hi - lo) / 3, hi - (hi - lo) / 3
        lo, hi = (lo, m2) if f(m1) <= f(m2) else (m1, hi)
    return min(f(0.0), f(1.0), f((lo + hi) / 2))


@settings(max_examples=40, deadline=None)
@given(point, point, st.floats(0.05, 0.2), st.floats(0.05, 0.4), point)
def test_segment_cylinder_is_within_its_stated_error(p0, p1, r, h, direction):
    """Within 2^-(BISECTION_STEPS + 1) of the segment's length of a refined numpy
    minimum, for random segments and for the hard ones: along the axis, through it,
    parallel to it on the surface, across a rim, and ending on an end face."""
    axis = np.array(direction) + np.array([0.0, 0.0, 1e-3])
    axis /= np.linalg.norm(axis)
    centre = np.array([0.05, -0.02, 0.03])
    side = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    side /= np.linalg.norm(side)
    cases = [(np.array(p0), np.array(p1)),
             (centre - 2 * h * axis, centre + 2 * h * axis),  # along the axis
             (centre - 0.5 * side, centre + 0.5 * side),  # through the axis
             (centre + r * side - 2 * h * axis, centre + r * side + 2 * h * axis),
             (centre + (r + 0.01) * side + (h + 0.02) * axis,
              centre + (r - 0.05) * side + (h + 0.01) * axis - 0.1 * side),  # the rim
             (centre + h * axis + 0.3 * side, centre + h * axis)]  # onto an end face
    for a, b in cases:
        d, _ = contact.segment_cylinder(jnp.asarray(a), jnp.asarray(b), jnp.asarray(centre),
                                        jnp.asarray(axis), r, h)
        exact = _np_segment_minimum(a, b, centre, axis, r, h)
        tol = np.linalg.norm(b - a) * 2.0 ** -(contact.BISECTION_STEPS + 1) + 1e-12
        assert abs(float(d) - exact) <= tol, (a, b, float(d), exact)


def test_bisection_loop_equals_the_unrolled_steps(monkeypatch):
    """The CPU's loop and the unrolled steps other platforms run give the same distances
    and parameters bit for bit (jit, batched, and under forward-mode derivatives)."""
    rng = np.random.default_rng(3)
    n = 512
    p0 = rng.normal(size=(n, 3)) * 0.2
    p1 = p0 + rng.normal(size=(n, 3)) * 0.1
    p1[:64] = p0[:64] + np.array([0.0, 0.0, 0.3])  # along the axis
    centre, axis = np.zeros((n, 3)), np.tile([0.0, 0.0, 1.0], (n, 1))
    r, h = np.full(n, 0.08), np.full(n, 0.12)
    args = [jnp.asarray(x) for x in (p0, p1, centre, axis, r, h)]

    def run():  # fresh functions each call, so each traces anew
        value = jax.jit(lambda *a: contact.segment_cylinder(*a))(*args)
        slope = jax.jit(lambda a: jax.jvp(lambda x: contact.segment_cylinder(
            x, *args[1:])[0], (a,), (jnp.ones_like(a),))[1])(args[0])
        return [np.asarray(x) for x in (*value, slope)]

    looped = run()
    calls = []

    def other_platform(*a, default, **platforms):
        calls.append(1)
        return default(*a)

    monkeypatch.setattr(jax.lax, "platform_dependent", other_platform)
    unrolled = run()
    assert calls  # the unrolled steps were traced
    for a, b in zip(looped, unrolled):
        assert a.view(np.int64).tolist() == b.view(np.int64).tolist()


@settings(max_examples=60, deadline=None)
@given(point, point, point, point)
def test_segment_segment_is_the_dense_minimum(p0, p1, q0, q1):
    p0, p1, q0, q1 = map(np.array, (p0, p1, q0, q1))
    d, s, t = contact.segment_segment(*(jnp.asarray(x) for x in (p0, p1, q0, q1)))
    g = np.linspace(0, 1, 801)
    a = p0 + g[:, None] * (p1 - p0)
    b = q0 + g[:, None] * (q1 - q0)
    dense = np.linalg.norm(a[:, None] - b[None], axis=-1).min()
    step = (np.linalg.norm(p1 - p0) + np.linalg.norm(q1 - q0)) / 800
    assert float(d) <= dense + 1e-9 and float(d) >= dense - step - 1e-9
    gap = p0 + float(s) * (p1 - p0) - q0 - float(t) * (q1 - q0)
    np.testing.assert_allclose(float(d), np.linalg.norm(gap), atol=1e-9)


def test_sphere_and_capsule_distances():
    p0, p1 = jnp.array([-1.0, 0.5, 0.0]), jnp.array([1.0, 0.5, 0.0])
    d, t = contact.segment_sphere(p0, p1, jnp.zeros(3), 0.2)
    np.testing.assert_allclose([float(d), float(t)], [0.3, 0.5], atol=1e-12)
    d, _ = contact.segment_capsule(p0, p1, jnp.array([0.0, 0.0, -1.0]),
                                   jnp.array([0.0, 0.0, 1.0]), 0.1)
    np.testing.assert_allclose(float(d), 0.4, atol=1e-12)


def test_end_faces_are_seen():
    """A link beside an end face, within r_CR of it but outside the old expanded model
    (radius r_tar + r_CR, same length)."""
    target = Target(jnp.zeros(3), jnp.array([0.0, 0.0, 1.0]), jnp.array(0.12), jnp.array(0.5))
    p0, p1 = jnp.array([-0.05, 0.0, 0.27]), jnp.array([0.05, 0.0, 0.27])  # 2 cm above the face
    d, _ = contact.segment_cylinder(p0, p1, target.centre, target.axis, target.radius, 0.25)
    np.testing.assert_allclose(float(d) - ROBOT.r_cr, 0.02 - 0.035, atol=1e-12)
    c, _ = contact.point_clearance(ROBOT, target, p0)
    np.testing.assert_allclose(float(c), 0.02 - 0.035, atol=1e-12)


def test_gradient_is_the_envelope_derivative():
    centre, axis = jnp.zeros(3), jnp.array([0.0, 0.6, 0.8])

    def f(x):
        return contact.segment_cylinder(x[:3], x[3:], centre, axis, 0.12, 0.25)[0]

    x = jnp.array([0.3, -0.1, 0.05, 0.25, 0.2, 0.3])
    g = jax.grad(f)(x)
    eps = 1e-6
    fd = np.array([(f(x + eps * e) - f(x - eps * e)) / (2 * eps) for e in np.eye(6)])
    np.testing.assert_allclose(np.asarray(g), fd, atol=1e-6)


def test_self_pairs_skip_links_sharing_a_joint():
    i, j = contact.self_pairs(ROBOT)
    body = contact._bodies(ROBOT)
    assert np.all(body[j] - body[i] >= 2)
    # a segment's last link and the next segment's first link are one body
    assert body[3] == body[4] and body[0] != body[1]
    kin = kinematics.forward(ROBOT, jnp.asarray(scenarios.C0_SPATIAL))
    assert float(contact.self_clearance(ROBOT, kin)) > 0
    # folded back on itself, the arm passes through itself
    folded = jnp.array([0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0]) * ROBOT.q_max
    assert float(contact.self_clearance(ROBOT, kinematics.forward(ROBOT, folded))) < 0



@settings(max_examples=20, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=8, max_size=8))
def test_self_clearance_is_the_smallest_pair_distance(u):
    """The all-pairs mask form equals the distances of ``self_pairs`` one pair at a time
    (to rounding: XLA writes some divisions as reciprocal products in the masked form)."""
    q = jnp.asarray(u) * ROBOT.q_max
    v = np.asarray(contact.backbone(ROBOT, kinematics.forward(ROBOT, q)))
    i, j = contact.self_pairs(ROBOT)
    one_by_one = min(float(contact.segment_segment(v[a], v[a + 1], v[b], v[b + 1])[0])
                     for a, b in zip(i, j)) - 2 * ROBOT.r_cr
    got = float(contact.self_clearance(ROBOT, kinematics.forward(ROBOT, q)))
    assert abs(got - one_by_one) <= 1e-14


@jax.jit
def _dense_points(q):
    """Backbone points every <= 2 mm along every link, ``(..., L, 66, 3)``."""
    v = contact.backbone(ROBOT, kinematics.forward(ROBOT, jnp.asarray(q)))
    s = jnp.linspace(0.0, 1.0, 66)
    return (v[..., :-1, None, :] + s[:, None] * (v[..., 1:, None, :] - v[..., :-1, None, :]))


def test_motion_bound_bounds_every_point_on_the_path():
    rng = np.random.default_rng(0)
    q0 = rng.uniform(-0.8, 0.8, (60, ROBOT.n_q))
    dq = rng.uniform(-0.1, 0.1, (60, ROBOT.n_q))
    kin0 = kinematics.forward(ROBOT, jnp.asarray(q0))
    bound = np.asarray(contact.motion_bound(ROBOT, kin0, jnp.asarray(dq)))  # (20, L)
    start = np.asarray(_dense_points(jnp.asarray(q0)))
    moved = np.zeros(start.shape[:-1])
    for s in np.linspace(0, 1, 41)[1:]:
        moved = np.maximum(moved, np.linalg.norm(
            np.asarray(_dense_points(jnp.asarray(q0 + s * dq))) - start, axis=-1))
    assert np.all(moved.max(-1) <= bound + 1e-12)
    moving = bound > 0  # the first link never moves
    assert np.median(moved.max(-1)[moving] / bound[moving]) > 0.2  # not a vacuous bound


def test_swept_clearance_bounds_the_dense_path():
    """Along straight joint paths that pass near a target, the dense minimum clearance
    (every <= 2 mm, 50 sub-steps) is never below the certified swept bound."""
    rng = np.random.default_rng(3)
    ts = scenarios.box_targets(0, np.arange(30))
    q0 = np.asarray(scenarios.C0_SPATIAL) + rng.uniform(-0.3, 0.3, (30, ROBOT.n_q))
    dq = rng.uniform(-0.05, 0.05, (30, ROBOT.n_q))
    t = ts.targets
    kin0 = kinematics.forward(ROBOT, jnp.asarray(q0))
    c0 = contact.link_clearances(ROBOT, kin0, t)
    c1 = contact.link_clearances(ROBOT, kinematics.forward(ROBOT, jnp.asarray(q0 + dq)), t)
    bound = np.asarray(contact.swept_clearance(c0, c1, contact.motion_bound(ROBOT, kin0,
                                                                            jnp.asarray(dq))))
    dense = np.full(30, np.inf)
    for s in np.linspace(0, 1, 51):
        pts = np.asarray(_dense_points(jnp.asarray(q0 + s * dq))).reshape(30, -1, 3)
        sdf = _np_cylinder_sdf(pts, np.asarray(t.centre)[:, None], np.asarray(t.axis)[:, None],
                               np.asarray(t.radius)[:, None, None][..., 0], 0.25)
        dense = np.minimum(dense, sdf.min(-1) - ROBOT.r_cr)
    assert np.all(dense >= bound - 1e-9)
    assert np.any(bound < 0) and np.any(bound > 0)  # both kinds of path occur
