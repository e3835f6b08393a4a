"""Obstacles besides the target (ours; docs/MODEL.md "Obstacles (ours)").

* the distances (``contact.segment_sphere``, ``contact.segment_capsule``,
  ``obstacles.segment_box``, ``obstacles.point_obstacles``) against dense sampling with
  independent numpy oracles;
* the config: the ``obstacles`` list, its one-line errors (parametrized; the CLI exits 2),
  the digest of a config without obstacles, the obstacles in a result folder's metadata;
* the planner: no obstacles (``None`` or an empty set) is today's program and outcome,
  bitwise; the paper's planners do not see obstacles but their outcome reports a
  collision with one; backtracking refuses a step into one;
* one ``slow`` test: the ``enveloping`` planner (one lane, 40 steps) with a sphere on
  its path: the swept path is certified clear of it, and a dense check agrees.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jaxcr import config as cfg
from jaxcr import contact, kinematics, planner, presets, results, runner, scenarios, stepping
from jaxcr import obstacles as ob
from jaxcr import scene as sc
from jaxcr import worlds
from jaxcr.params import Options, Params
from jaxcr.robot import Robot
from jaxcr.target import Target

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "configs" / "smoke.yaml"
ROBOT = Robot()
C0 = jnp.array(scenarios.C0_SPATIAL)
N = 2000  # samples along a segment
T = np.linspace(0.0, 1.0, N)

coord = st.floats(-0.5, 0.5)
point = st.tuples(coord, coord, coord)


# ------------------------------------------------------------------------ numpy oracles


def _np_point_segment(p, a, b):
    """Distance from points ``p (n, 3)`` to the segment ``[a, b]`` (clamped projection)."""
    d = b - a
    dd = float(d @ d)
    t = np.zeros(len(p)) if dd == 0 else np.clip((p - a) @ d / dd, 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * d), axis=-1)


def _np_point_box(p, centre, rot, half):
    """Signed distance from points ``p (n, 3)`` to the solid box: outside, the distance to
    the clamped point; inside, minus the distance to the nearest face."""
    x = (p - centre) @ rot  # box frame
    outside = np.linalg.norm(x - np.clip(x, -half, half), axis=-1)
    inside = np.all(np.abs(x) <= half, axis=-1)
    depth = np.min(half - np.abs(x), axis=-1)
    return np.where(inside, -depth, outside)


def _dense(p0, p1, f):
    """``(min over N samples of f along [p0, p1], the sampling error bound)``: the true
    minimum lies within half a sample spacing of a sample, and every distance here is
    1-Lipschitz."""
    pts = p0 + T[:, None] * (p1 - p0)
    return f(pts).min(), 0.5 * np.linalg.norm(p1 - p0) / (N - 1)


_sphere = jax.jit(contact.segment_sphere)
_capsule = jax.jit(contact.segment_capsule)
_box = jax.jit(ob.segment_box)
_box_sdf = jax.jit(ob.box_sdf)
_point_obstacles = jax.jit(lambda obs, x: ob.point_obstacles(ROBOT, obs, x))


def _check(d, t, p0, p1, f):
    low, err = _dense(p0, p1, f)
    assert float(d) <= low + 1e-11  # never above a sampled value
    assert float(d) >= low - err - 1e-11  # never below the true minimum
    np.testing.assert_allclose(float(d), f((p0 + float(t) * (p1 - p0))[None])[0], atol=1e-11)


# ------------------------------------------------------------------------ distances


@settings(max_examples=60, deadline=None)
@given(point, point, point, st.floats(0.01, 0.3))
def test_segment_sphere_is_the_dense_minimum(p0, p1, c, r):
    p0, p1, c = map(np.array, (p0, p1, c))
    d, t = _sphere(p0, p1, c, r)
    _check(d, t, p0, p1, lambda p: np.linalg.norm(p - c, axis=-1) - r)


@settings(max_examples=60, deadline=None)
@given(point, point, point, point, st.floats(0.01, 0.3))
def test_segment_capsule_is_the_dense_minimum(p0, p1, a, b, r):
    p0, p1, a, b = map(np.array, (p0, p1, a, b))
    d, t = _capsule(p0, p1, a, b, r)
    _check(d, t, p0, p1, lambda p: _np_point_segment(p, a, b) - r)


@settings(max_examples=100, deadline=None)
@given(point, point, point, st.tuples(*[st.floats(0.01, 0.3)] * 3),
       st.tuples(*[st.floats(-3.2, 3.2)] * 3))
def test_segment_box_is_the_dense_minimum(p0, p1, c, half, rotvec):
    p0, p1, c, half = map(np.array, (p0, p1, c, half))
    rot = ob.rotation_matrix(rotvec)
    d, t = _box(p0, p1, c, rot, half)
    _check(d, t, p0, p1, lambda p: _np_point_box(p, c, rot, half))
    # the point distance is the oracle's too
    pts = p0 + T[::97, None] * (p1 - p0)
    np.testing.assert_allclose(_box_sdf(c, rot, half, pts), _np_point_box(pts, c, rot, half),
                               atol=1e-12)


def test_box_distance_cases():
    """By hand: a segment above an axis-aligned box, one through it, one along an edge,
    one inside it, and a turned box."""
    c, rot, half = np.zeros(3), np.eye(3), np.array([0.1, 0.2, 0.3])

    def dist(p0, p1, r=rot):
        return float(_box(np.array(p0, float), np.array(p1, float), c, r, half)[0])

    np.testing.assert_allclose(dist([-1, 0, 0.5], [1, 0, 0.5]), 0.2, atol=1e-14)
    np.testing.assert_allclose(dist([-1, 0, 0], [1, 0, 0]), -0.1, atol=1e-14)  # the centre
    np.testing.assert_allclose(dist([0.2, 0.3, -1], [0.2, 0.3, 1]), np.hypot(0.1, 0.1),
                               atol=1e-14)  # beside an edge
    np.testing.assert_allclose(dist([0.0, 0.0, -0.25], [0.0, 0.0, 0.25]), -0.1, atol=1e-14)
    np.testing.assert_allclose(dist([0.05, 0.0, 0.0], [0.05, 0.0, 0.0]), -0.05, atol=1e-14)
    turned = ob.rotation_matrix([0.0, 0.0, np.pi / 2])  # its x half-extent along y
    np.testing.assert_allclose(dist([-1, 0.15, 0], [1, 0.15, 0], turned), 0.05, atol=1e-14)


@settings(max_examples=30, deadline=None)
@given(point, point, point, point)
def test_point_obstacles_is_the_nearest_and_its_gradient(p, c, a, b):
    obs = ob.Obstacles.make(spheres=[(c, 0.05)], capsules=[(a, b, 0.03)],
                                 boxes=[(np.array(c) * 0.5, (0.05, 0.1, 0.02), (0.3, -0.2, 1.0))])
    p = np.array(p)
    f = lambda x: _point_obstacles(obs, x)  # noqa: E731
    d, n = f(p)
    rot = np.asarray(obs.box_rotation[0])
    want = min(np.linalg.norm(p - np.array(c)) - 0.05,
               _np_point_segment(p[None], np.array(a), np.array(b))[0] - 0.03,
               _np_point_box(p[None], np.array(c) * 0.5, rot, np.array([0.05, 0.1, 0.02]))[0])
    np.testing.assert_allclose(float(d), want - ROBOT.r_cr, atol=1e-11)
    # the direction is the distance's gradient (central differences, where it is smooth;
    # at a sphere's centre or on a capsule's core it is undefined)
    h = 1e-6
    grad = np.array([(float(f(p + h * e)[0]) - float(f(p - h * e)[0])) / (2 * h)
                     for e in np.eye(3)])
    if abs(np.linalg.norm(grad) - 1) < 1e-4:  # not on a kink (an edge of the nearest set)
        np.testing.assert_allclose(np.asarray(n), grad, atol=1e-4)


def test_link_clearances_are_the_tubes_against_each_kind():
    kin = kinematics.forward(ROBOT, C0)
    v = np.asarray(contact.backbone(ROBOT, kin))
    tip = v[-1]
    obs = ob.Obstacles.make(spheres=[(tip + [0.0, 0.0, 0.1], 0.02)],
                                 capsules=[(tip + [0.2, 0, 0], tip + [0.2, 0.1, 0], 0.01)],
                                 boxes=[(tip + [0, -0.3, 0], (0.01, 0.01, 0.01), (0, 0, 0))])
    assert obs.counts == (1, 1, 1) and ob.present(obs)
    assert not ob.present(ob.Obstacles.make()) and not ob.present(None)
    links = np.asarray(ob.obstacle_link_clearances(ROBOT, kin, obs))
    want = np.full(len(v) - 1, np.inf)
    for i in range(len(v) - 1):
        seg = v[i] + T[:, None] * (v[i + 1] - v[i])
        want[i] = min(np.linalg.norm(seg - (tip + [0, 0, 0.1]), axis=-1).min() - 0.02,
                      _np_point_segment(seg, tip + [0.2, 0, 0], tip + [0.2, 0.1, 0]).min() - 0.01,
                      _np_point_box(seg, tip + [0, -0.3, 0], np.eye(3), np.full(3, 0.01)).min())
    np.testing.assert_allclose(links, want - ROBOT.r_cr, atol=1e-4)  # the sampling's error
    assert np.all(links <= want - ROBOT.r_cr + 1e-11)
    np.testing.assert_allclose(float(ob.obstacle_clearance(ROBOT, kin, obs)), links.min())


# ------------------------------------------------------------------------ the config


SPHERE = "{kind: sphere, centre: [0.3, 0.0, 0.6], radius: 0.05}"


def _obstacles(text: str) -> list[str]:
    return [f"obstacles=[{text}]"]


@pytest.mark.parametrize("text, expected", [
    ("{kind: sphere, centre: [0.3, 0.0, 0.6], radius: -0.1}",
     "obstacles.0.radius: expected a positive number (m, at most 100), got -0.1"),
    ("{kind: sphere, centre: [0.3, 0.0, 0.6], radius: .nan}",
     "obstacles.0.radius: expected a finite number, got nan"),
    ("{kind: sphere, centre: [0.3, 0.0], radius: 0.1}",
     "obstacles.0.centre: expected a point [x, y, z] (m, each within +-100), got [0.3, 0.0]"),
    ("{kind: sphere, centre: [0.3, 0.0, 0.6]}",
     "obstacles.0.radius: missing required key (a sphere has centre and radius)"),
    ("{kind: sphere, centre: [0.3, 0.0, 0.6], radius: 0.1, half_extents: [1, 1, 1]}",
     "obstacles.0.half_extents: not a key of a sphere (a sphere has centre and radius), got"),
    ("{kind: cone, centre: [0, 0, 0]}",
     "obstacles.0.kind: expected 'sphere', 'capsule' or 'box', got 'cone'"),
    ("{kind: sphere, center: [0, 0, 0], radius: 0.1}",
     "obstacles.0.center: unknown key; did you mean 'centre'?"),
    (f"{SPHERE}, {{kind: capsule, start: [0, 0, 0], radius: 0.1}}",
     "obstacles.1.end: missing required key (a capsule has start, end and radius)"),
    ("{kind: box, centre: [0, 0, 0], half_extents: [0.1, 0.0, 0.1]}",
     "obstacles.0.half_extents: expected 3 positive numbers [hx, hy, hz] (m, each at most "
     "100), got [0.1, 0.0, 0.1]"),
    ("{kind: box, centre: [0, 0, 0], half_extents: [0.1, 0.1, 0.1], rotation: [0, 0]}",
     "obstacles.0.rotation: expected a rotation vector [rx, ry, rz] (rad, each within +-10)"),
    ("{kind: box, centre: [0, 0, 0], radius: 0.1}",
     "obstacles.0.half_extents: missing required key (a box has centre and half_extents "
     "(and rotation))"),
])
def test_bad_obstacles_give_one_line_naming_the_field(text, expected):
    with pytest.raises(cfg.ConfigError) as info:
        cfg.load(SMOKE, _obstacles(text))
    msg = str(info.value)
    assert "\n" not in msg and expected in msg, msg


def test_the_cli_exits_2_on_a_bad_obstacle(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(SMOKE.read_text() + "obstacles:\n  - {kind: sphere, centre: [0, 0, 1], "
                   "radius: -1}\n")
    done = subprocess.run([sys.executable, "-m", "jaxcr.experiment", str(bad), "--out",
                           str(tmp_path / "out"), "--quiet"], capture_output=True, text=True,
                          timeout=120, cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "obstacles.0.radius: expected a positive number" in lines[0]
    assert not (tmp_path / "out").exists()


def test_no_obstacles_keeps_the_digest_and_obstacles_reach_scenes_and_metadata():
    base = cfg.load(SMOKE)
    assert base.digest == "bc806514e98ca7607cb6ffe37dc042e48cbbccae510ced360cb0f27b2f11338f"
    assert cfg.load(SMOKE, ["obstacles=[]"]).digest == base.digest
    box = ("{kind: box, centre: [0.3, -0.2, 0.2], half_extents: [0.05, 0.1, 0.02], "
           "rotation: [0.0, 0.0, 0.5]}")
    r = cfg.load(SMOKE, _obstacles(f"{SPHERE}, {box}"))
    assert r.digest != base.digest
    ts = runner.round_targets(r, np.arange(3))
    scene = runner.round_scenes(r, r.variants, ts)[0]
    assert scene.obstacles.counts == (1, 0, 1)
    np.testing.assert_array_equal(scene.obstacles.sphere_centre, [[[0.3, 0.0, 0.6]]] * 3)
    np.testing.assert_allclose(scene.obstacles.box_rotation[0, 0],
                               ob.rotation_matrix([0.0, 0.0, 0.5]), atol=1e-15)
    assert runner.round_scenes(base, base.variants, ts)[0].obstacles is None
    # the result folder's metadata has them (the config), and the reader gives them back
    meta = results.describe(r)
    again = results.config_from_metadata(meta)
    assert again.obstacles == r.config.obstacles
    assert [o["kind"] for o in meta["config"]["obstacles"]] == ["sphere", "box"]
    lane = worlds.lane_obstacles(again.obstacles)
    np.testing.assert_array_equal(lane.box_half, [[0.05, 0.1, 0.02]])
    # a box without a rotation is axis-aligned
    plain = cfg.load(SMOKE, _obstacles("{kind: box, centre: [0, 0, 0], half_extents: [1, 2, 3]}"))
    np.testing.assert_array_equal(worlds.lane_obstacles(plain.config.obstacles).box_rotation,
                                  [np.eye(3)])


# ------------------------------------------------------------------------ the planner


PAPER = presets.preset("paper_best")
OPTS = Options(**PAPER["options"], max_steps=60)
PARS = Params(**PAPER["params"])
ROUNDS = np.arange(3)


@pytest.fixture(scope="module")
def lanes():
    """Three Table 3 rounds of seed 0 (the smoke config's scenario, spatial C0): their
    scenes (no obstacles) and ``jit(vmap(planner.plan))`` with paper_best, 60 steps."""
    r = cfg.load(SMOKE, ["c0=null", f"rounds={len(ROUNDS)}"])
    ts = runner.round_targets(r, ROUNDS)
    scenes = jax.tree.map(jnp.asarray, runner.round_scenes(r, r.variants[:1], ts)[0])
    plan = jax.jit(jax.vmap(lambda w: planner.plan(ROBOT, C0, w, PARS, OPTS)))
    return scenes, plan, plan(scenes)


def _with(scenes, obstacles: ob.Obstacles):
    n = len(ROUNDS)
    tiled = jax.tree.map(lambda a: jnp.repeat(jnp.asarray(a)[None], n, 0), obstacles)
    return scenes.replace(obstacles=tiled)


def test_no_obstacles_is_todays_plan_bitwise(lanes):
    scenes, plan, out = lanes
    empty = _with(scenes, ob.Obstacles.make())
    same = plan(empty)
    for name in planner.Outcome._fields:
        np.testing.assert_array_equal(getattr(same, name), getattr(out, name), err_msg=name)
    np.testing.assert_array_equal(out.obstacle_clearance, np.inf)
    np.testing.assert_array_equal(out.obstacle_swept_clearance, np.inf)
    # one program: the empty set traces exactly what no obstacles do (the planning loop's
    # body and test; the empty set's arrays are only unused inputs)
    def loops(world):
        jaxpr = jax.make_jaxpr(lambda w: planner.plan(ROBOT, C0, w, PARS, OPTS))(world)
        found = [(str(e.params["cond_jaxpr"]), str(e.params["body_jaxpr"]))
                 for e in jaxpr.jaxpr.eqns if e.primitive.name == "while"]
        assert found
        return found

    assert loops(jax.tree.map(lambda a: a[0], empty)) == loops(jax.tree.map(lambda a: a[0],
                                                                             scenes))


def test_a_sphere_on_the_path_is_a_collision_the_paper_planner_does_not_see(lanes):
    scenes, plan, out = lanes
    # a sphere of 2 cm about lane 0's tip at its final configuration (on its path from C0)
    tip = np.asarray(kinematics.forward(ROBOT, out.q[0]).segment_end_positions[-1])
    r = cfg.load(SMOKE, ["c0=null", f"rounds={len(ROUNDS)}", "options.max_steps=60",
                         f"obstacles=[{{kind: sphere, centre: {tip.tolist()}, radius: 0.02}}]"])
    assert r.variants[0].options == OPTS and r.variants[0].params == PARS
    ts = runner.round_targets(r, ROUNDS)
    np.testing.assert_array_equal(ts.targets.centre, scenes.target.centre)
    rows = runner.plan_rounds(r, ROUNDS)
    rows = rows[rows.variant == r.variants[0].name].reset_index(drop=True)
    # paper_best does not see it: the same plans, value for value
    np.testing.assert_array_equal(rows[results.q_columns(4)].to_numpy(), np.asarray(out.q))
    np.testing.assert_array_equal(rows["steps"], np.asarray(out.steps))
    # ... but its outcome does
    assert rows.loc[0, "obstacle_clearance"] < 0 and rows.loc[0, "obstacle_swept_clearance"] < 0
    np.testing.assert_allclose(rows.loc[0, "obstacle_clearance"], -0.02 - ROBOT.r_cr, atol=1e-9)
    assert rows.loc[0, "collided"] and not rows.loc[0, "collision_free"]
    assert not rows.loc[0, "encircled"]
    assert (rows["obstacle_swept_clearance"] <= rows["obstacle_clearance"]).all()
    # the outcome is the planner's own: with the obstacle's clearance, as the target's
    kin = kinematics.forward(ROBOT, jnp.asarray(rows[results.q_columns(4)].to_numpy()))
    obs = worlds.lane_obstacles(r.config.obstacles)
    final = np.asarray(ob.obstacle_clearance(ROBOT, kin, obs))
    assert (rows["obstacle_clearance"].to_numpy() <= final + 1e-15).all()


def test_backtracking_refuses_a_step_into_an_obstacle():
    far = Target(jnp.array([5.0, 5.0, 5.0]), jnp.array([0.0, 1.0, 0.0]), jnp.array(0.12),
                 jnp.array(0.5))
    delta = jnp.full(8, 0.1)
    kin = kinematics.forward(ROBOT, C0)
    tip0 = np.asarray(kin.segment_end_positions[-1])
    tip1 = np.asarray(kinematics.forward(ROBOT, C0 + delta).segment_end_positions[-1])
    obs = ob.Obstacles.make(spheres=[(tip1, 0.01)])  # where the full step ends
    links = contact.link_clearances(ROBOT, kin, far)
    o_links = ob.obstacle_link_clearances(ROBOT, kin, obs)
    assert float(jnp.min(o_links)) > 0.02  # clear at the start (tip moves
    assert np.linalg.norm(tip1 - tip0) > 0.1  # more than 10 cm)

    @jax.jit
    def step(o_links):
        return stepping.backtrack(ROBOT, C0, kin, delta, links, far, 6, lambda x: x, None, 0.0,
                                  obs, o_links)

    free = stepping.backtrack(ROBOT, C0, kin, delta, links, far, 6, lambda x: x)
    assert int(free.halvings) == 0 and free.obstacle_swept is None
    move = step(o_links)
    assert not bool(move.stalled) and int(move.halvings) > 0
    assert float(move.obstacle_swept) >= 0
    # dense check of the accepted path: the joint-space line from C0 to the move
    s = jnp.linspace(0.0, 1.0, 400)[:, None]
    path = kinematics.forward(ROBOT, C0 + s * (move.q - C0))
    dense = np.asarray(ob.obstacle_clearance(ROBOT, path, obs))
    assert dense.min() >= float(move.obstacle_swept) - 1e-12
    # from inside an obstacle, a step may not go deeper
    inside = ob.Obstacles.make(spheres=[(tip0, 0.05)])
    o_in = ob.obstacle_link_clearances(ROBOT, kin, inside)
    deeper = stepping.backtrack(ROBOT, C0, kin, jnp.zeros(8), links, far, 2, lambda x: x,
                                None, 0.0, inside, o_in)
    assert not bool(deeper.stalled)  # standing still is no deeper


def test_caging_rows_and_slide_see_the_obstacles():
    """The caging objective's obstacle rows (one per key point, ``relu(clr_goal - o_i)``)
    and their forward-mode Jacobian against central differences; the slide removes the
    part of a step that drives key points into an obstacle."""
    from jaxcr import caging

    pr = presets.preset("enveloping")
    opts, pars = Options(**pr["options"]), Params(**pr["params"])
    far = Target(jnp.array([5.0, 5.0, 5.0]), jnp.array([0.0, 1.0, 0.0]), jnp.array(0.12),
                 jnp.array(0.5))
    kin = kinematics.forward(ROBOT, C0)
    tip = np.asarray(kin.segment_end_positions[-1])
    obs = ob.Obstacles.make(spheres=[(tip + [0, 0, 0.045], 0.005)],
                            capsules=[(tip + [0.04, -0.1, 0], tip + [0.04, 0.1, 0], 0.002)],
                            boxes=[(tip + [-0.045, 0, 0], (0.005, 0.05, 0.05), (0.0, 0.3, 0.0))])
    res = jax.jit(lambda q: caging.residuals(ROBOT, q, far, pars, opts, obs))
    plain = caging.residuals(ROBOT, C0, far, pars, opts)
    r = res(C0)
    k = ROBOT.n_segments * ROBOT.key_points_per_segment
    assert r.shape == (6 + 2 * k,) and plain.shape == (6 + k,)
    np.testing.assert_array_equal(r[: 6 + k], plain)
    o, _ = ob.point_obstacles(ROBOT, obs, kin.key_points)
    np.testing.assert_allclose(r[6 + k:], np.sqrt(pars.k_cclr) * np.maximum(pars.clr_goal - o, 0),
                               rtol=1e-12)
    assert np.count_nonzero(r[6 + k:]) >= 3  # the tip's key points are near all three
    jac = jax.jit(jax.jacfwd(res))(C0)[6 + k:]
    h = 1e-6
    fd = np.stack([(res(C0 + h * e) - res(C0 - h * e))[6 + k:] / (2 * h) for e in np.eye(8)], -1)
    np.testing.assert_allclose(jac, fd, atol=2e-4 * np.abs(fd).max())
    # the slide: the step that lowers the clearance most (minus the clearance gradient)
    tip_out = ob.point_obstacles(ROBOT, obs, kin.key_points)[1][-1]  # the tip's outward way
    g = kinematics.key_point_jacobian_transpose(ROBOT, C0, jnp.zeros((k, 3)).at[-1].set(tip_out),
                                                kin)
    into = -g / jnp.max(jnp.abs(g))
    out, _ = jax.jit(lambda d: stepping.slide(ROBOT, C0, kin, d, far, pars, obs))(into)
    d, n = ob.point_obstacles(ROBOT, obs, kin.key_points)
    w = jax.nn.relu(pars.slide_margin - d) / pars.slide_margin
    push = kinematics.key_point_jacobian_transpose(ROBOT, C0, w[:, None] * n, kin)
    assert float(jnp.dot(into, push)) < 0 and abs(float(jnp.dot(out, push))) < 1e-9
    same, _ = stepping.slide(ROBOT, C0, kin, into, far, pars)  # no obstacles: nothing to slide on
    np.testing.assert_array_equal(same, into)


@pytest.mark.parametrize("name, extra", [
    ("paper_best", {}), ("physical", {}), ("enveloping", {}),
    ("enveloping", {"hold_steps": 3}), ("enveloping", {"base": "free", "reaction": "aware"}),
    ("physical", {"base": "free"})])
def test_every_planner_form_traces_with_obstacles(name, extra):
    """Tracing only (no compile): each form's plan and its state with all three kinds."""
    pr = presets.preset(name)
    opts = Options(**{**pr["options"], **extra}, max_steps=5)
    pars = Params(**pr["params"])
    t = jax.tree.map(lambda a: jnp.asarray(a[0]), scenarios.box_targets(0, np.arange(1)).targets)
    obs = ob.Obstacles.make(spheres=[((0.5, 0.0, 0.2), 0.02)],
                            capsules=[((0.0, 0.5, 0.0), (0.0, 0.5, 0.5), 0.01)],
                            boxes=[((0.0, -0.5, 0.2), (0.1, 0.1, 0.1), (0.1, 0.2, 0.3))])
    world = sc.still(t).replace(obstacles=jax.tree.map(jnp.asarray, obs))
    shapes = jax.eval_shape(lambda w: planner.plan(ROBOT, C0, w, pars, opts), world)
    assert shapes.obstacle_clearance.shape == () and shapes.obstacle_swept_clearance.shape == ()
    state = jax.eval_shape(lambda w: planner.init_state(ROBOT, C0, w), world)
    assert state.obstacle_links.shape == (contact.n_links(ROBOT),)
    assert planner.init_state(ROBOT, C0, t).obstacle_links is None


@pytest.mark.slow
def test_enveloping_backtracks_around_a_sphere_on_its_path():
    """One lane of the ``enveloping`` planner (40 steps) with a sphere on the path it
    takes without obstacles: the plan's swept path is certified clear of it, and a dense
    check of the path between the recorded configurations agrees (about 1-3 minutes to
    compile)."""
    pr = presets.preset("enveloping")
    opts = Options(**pr["options"], n_grasp=3, max_steps=40)
    pars = Params(**pr["params"])
    t = jax.tree.map(lambda a: jnp.asarray(a[0]), scenarios.box_targets(0, np.arange(1)).targets)
    # the tip of this lane's plan without obstacles passes through this point at step 10
    # (planner.rollout of the same lane and settings, no obstacles: its clearance from
    # the sphere there is -0.02 - r_CR; its closest approach to the target then is 8 cm)
    obs = ob.Obstacles.make(spheres=[((0.6778, 0.0608, 0.2796), 0.02)])
    world = sc.still(t).replace(obstacles=jax.tree.map(jnp.asarray, obs))

    @jax.jit
    def run(world):  # the plan's steps (planner.step, as planner.plan) and every q
        def body(state, _):
            return planner.step(ROBOT, state, world, pars, opts), state.q

        final, qs = jax.lax.scan(body, planner.init_state(ROBOT, C0, world), None,
                                 length=planner.n_records(opts))
        return planner.outcome(ROBOT, final, world, opts), qs

    out, qs = run(world)
    qs = np.asarray(qs)
    assert int(out.steps) > 0 and float(out.obstacle_swept_clearance) >= 0
    assert float(out.obstacle_clearance) >= float(out.obstacle_swept_clearance)
    assert float(out.obstacle_clearance) < 0.05  # it came near: the sphere was in the way
    assert int(out.backtracks) > 0  # (measured: 1.0 cm, 56 halvings, no stall)
    # dense: 50 configurations on the joint-space line between consecutive records
    s = np.linspace(0.0, 1.0, 50)[None, :, None]
    path = (qs[:-1, None, :] + s * (qs[1:] - qs[:-1])[:, None, :]).reshape(-1, 8)
    dense = np.asarray(jax.jit(lambda q: ob.obstacle_clearance(
        ROBOT, kinematics.forward(ROBOT, q), obs))(jnp.asarray(path)))
    assert dense.min() >= float(out.obstacle_swept_clearance) - 1e-12
    np.testing.assert_allclose(dense.min(), float(out.obstacle_clearance), atol=5e-3)
