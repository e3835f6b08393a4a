"""A lane's world (``jaxcr.scene``, ``jaxcr.worlds``) and the planner against a moving
target: hovering scenes plan exactly what the target alone does, the planner sees the
target where the motion puts it, the hold's bookkeeping, the speed bound behind the
swept-path certificate, the per-round motion draws and the config's ``world``."""

import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from jaxcr import config as cfg
from jaxcr import motion as mo
from jaxcr import kinematics, planner, results, runner, scenarios, stepping, worlds
from jaxcr import scene as sc
from jaxcr.params import Options, Params
from jaxcr.target import Target

sys.path.insert(0, str(Path(__file__).resolve().parent))
from lanes import C0, OPTS, ROBOT, box, lane  # noqa: E402, F401  (fixtures)

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "configs" / "smoke.yaml"
DEG = np.pi / 180


def _tumbling(target: Target, rate_deg=5.0, drift=(0.0, 0.0, 0.0), period=0.1) -> sc.Scene:
    a = np.asarray(target.axis)
    n = np.cross(a, [0.0, 0.0, 1.0])  # flat spin: the momentum normal to the axis
    return sc.Scene(target, mo.Motion.make(velocity=drift, momentum_axis=n,
                                           tumble_rate=rate_deg * DEG),
                    jnp.asarray(period), jnp.asarray(0.0))


def test_a_hovering_scene_plans_what_the_target_alone_does_bitwise(box):
    """``scene.still`` and a zero-rate scene with another momentum axis, period and
    density give the plain target's outcome value for value."""
    plan = jax.jit(lambda t, p: planner.plan(ROBOT, C0, t, p, OPTS))
    for i in range(3):
        t = lane(box.targets, i)
        alone = plan(t, Params())
        for world in (sc.still(t), sc.Scene(t, mo.Motion.make(momentum_axis=(1.0, 2.0, 0.5),
                                                              density=900.0),
                                            jnp.asarray(0.25), jnp.asarray(0.0))):
            out = plan(world, Params())
            for name, a, b in zip(planner.Outcome._fields, alone, out):
                if name not in ("time_to_encircle", "relative_speed", "max_cable_speed"):  # read T
                    np.testing.assert_array_equal(a, b, err_msg=name)


def test_the_planner_sees_the_target_where_the_motion_puts_it(box):
    t = lane(box.targets, 0)
    world = _tumbling(t, rate_deg=10.0, drift=(0.01, -0.02, 0.0))
    traj = jax.jit(lambda w: planner.rollout(ROBOT, C0, w, Params(), Options(max_steps=20)))(world)
    times = 0.1 * np.arange(21)
    np.testing.assert_allclose(traj.time, times, rtol=0, atol=1e-15)
    for k in (0, 7, 20):
        np.testing.assert_allclose(traj.centre[k], mo.centre(t, world.motion, times[k]), atol=1e-15)
        np.testing.assert_allclose(traj.axis[k], mo.axis(t, world.motion, times[k]), atol=1e-15)
    assert np.linalg.norm(traj.axis[20] - traj.axis[0]) > 0.5 * 20 * DEG  # it turned 20 deg


def test_the_hold_goes_on_after_the_stop_test_and_says_whether_the_cage_lasted(box):
    """paper_best's gap test stops at step k; with a hold of H periods the plan goes on:
    ``held`` plans take exactly H more steps, the others stop when the cage breaks."""
    k_hold = 6
    plan0 = jax.jit(jax.vmap(lambda t: planner.plan(ROBOT, C0, t, Params(), OPTS)))
    held_opts = Options(max_steps=OPTS.max_steps, hold_steps=k_hold)
    planh = jax.jit(jax.vmap(lambda t: planner.plan(ROBOT, C0, t, Params(), held_opts)))
    a, b = plan0(box.targets), planh(box.targets)
    ok = np.asarray(a.success)
    assert ok.any()
    np.testing.assert_allclose(np.asarray(b.time_to_encircle)[ok], 0.1 * np.asarray(a.steps)[ok],
                               rtol=1e-15)
    assert np.all(np.isnan(np.asarray(a.time_to_encircle)[~ok]))
    steps_a, steps_b, held = (np.asarray(x) for x in (a.steps, b.steps, b.held))
    assert np.all(steps_b[held] == steps_a[held] + k_hold)
    assert np.all((steps_b[ok & ~held] > steps_a[ok & ~held])
                  & (steps_b[ok & ~held] <= steps_a[ok & ~held] + k_hold))
    # without a hold, held is success and encircled
    np.testing.assert_array_equal(np.asarray(a.held), ok & np.asarray(a.encircled))
    # the hold tracks the target: beside a hovering one the arm stands still
    np.testing.assert_array_equal(np.asarray(b.q)[ok], np.asarray(a.q)[ok])
    np.testing.assert_array_equal(np.asarray(b.relative_speed)[held], 0.0)


def test_the_tracking_step_carries_the_near_key_points_with_the_target(box):
    t = lane(box.targets, 0)
    q = jnp.asarray(C0) + 0.3 * jnp.asarray([0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0])
    kin = kinematics.forward(ROBOT, q)
    params = Params(max_joint_step=1.0)
    still = stepping.follow(ROBOT, q, kin, t, jnp.zeros_like(kin.key_points), 0.1, params,
                            reach=10.0)
    np.testing.assert_array_equal(still, 0.0)
    v = jnp.asarray([0.0, 0.0, 0.02])  # a drift: every body point moves alike
    dq = stepping.follow(ROBOT, q, kin, t, jnp.broadcast_to(v, kin.key_points.shape), 0.1,
                         params, reach=10.0)
    moved = kinematics.forward(ROBOT, q + dq).key_points - kin.key_points
    tip = moved[-20:]  # the distal key points follow the drift (the base cannot move)
    assert float(jnp.mean(tip @ v)) / float(v @ v * 0.1) > 0.5


@settings(max_examples=40, deadline=None)
@given(rate=st.floats(0.0, 0.5), nut=st.floats(0.0, np.pi), phi=st.floats(0.0, 2 * np.pi),
       drift=st.lists(st.floats(-0.1, 0.1), min_size=3, max_size=3),
       r=st.floats(0.02, 0.4), length=st.floats(0.05, 1.5), t=st.floats(0.0, 60.0))
def test_no_point_of_the_target_moves_faster_than_the_speed_bound(rate, nut, phi, drift, r,
                                                                 length, t):
    a0 = np.array([0.0, 1.0, 0.0])
    n = np.cos(nut) * a0 + np.sin(nut) * np.array([np.cos(phi), 0.0, np.sin(phi)])
    target = Target(jnp.array([0.3, 0.0, 0.4]), jnp.asarray(a0), jnp.asarray(r),
                    jnp.asarray(length))
    world = sc.Scene(target, mo.Motion.make(drift, n, rate), jnp.asarray(0.1), jnp.asarray(0.0))
    now = sc.at(world, t)
    rng = np.random.default_rng(0)
    u = rng.uniform(-1, 1, (256, 3))  # points of the solid cylinder, its rims included
    e1 = np.cross(np.asarray(now.axis), [0.0, 0.0, 1.0] if abs(now.axis[2]) < 0.9 else [1, 0, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(np.asarray(now.axis), e1)
    ang = np.pi * u[:, 0]
    rad = r * np.sqrt(np.abs(u[:, 1]))
    rad[:16] = r
    ax = length / 2 * u[:, 2]
    ax[:8], ax[8:16] = length / 2, -length / 2
    p = (np.asarray(now.centre) + ax[:, None] * np.asarray(now.axis)
         + rad[:, None] * (np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2))
    speed = np.linalg.norm(np.asarray(sc.surface_velocity(world, t, jnp.asarray(p))), axis=-1)
    assert speed.max() <= float(sc.speed_bound(world, now)) * (1 + 1e-12) + 1e-15


def test_motion_draws_follow_the_world_and_the_round_key():
    ts = scenarios.box_targets(3, np.arange(64))

    class World:  # worlds.WorldSpec
        period, density, lookahead = 0.1, 2700.0, 0.0
        tumble_rate, nutation, drift_speed = [1.0, 3.0], 90.0, 0.05

    m = worlds.motions(World, 3, np.arange(64), ts.targets)
    a = np.asarray(ts.targets.axis)
    np.testing.assert_allclose(np.sum(m.momentum_axis * a, -1), 0.0, atol=1e-12)  # flat spin
    np.testing.assert_allclose(np.linalg.norm(m.momentum_axis, axis=-1), 1.0, rtol=1e-12)
    rates = np.degrees(m.tumble_rate)
    assert rates.min() >= 1.0 and rates.max() <= 3.0 and rates.std() > 0.3
    np.testing.assert_allclose(np.linalg.norm(m.velocity, axis=-1), 0.05, rtol=1e-12)
    # a round's draw depends on (seed, round) only, not on which rounds come with it
    some = worlds.motions(World, 3, np.arange(10, 20), scenarios.box_targets(3, np.arange(10, 20))
                          .targets)
    np.testing.assert_array_equal(some.momentum_axis, m.momentum_axis[10:20])
    World.nutation, World.tumble_rate = 30.0, 2.0
    tilted = worlds.motions(World, 3, np.arange(64), ts.targets)
    np.testing.assert_allclose(np.sum(tilted.momentum_axis * a, -1), np.cos(30 * DEG), atol=1e-12)
    np.testing.assert_allclose(np.degrees(tilted.tumble_rate), 2.0, rtol=1e-12)


def test_world_config_resolves_per_variant_and_refuses_the_absurd(tmp_path):
    base = cfg.load(SMOKE)
    # a hovering world leaves the digest as it was before the world existed
    assert base.digest == "bc806514e98ca7607cb6ffe37dc042e48cbbccae510ced360cb0f27b2f11338f"
    assert all(v.options.hold_steps == 0 for v in base.variants)
    r = cfg.load(SMOKE, ["world.hold=1.0", "world.period=0.1",
                         "variants.1.world.tumble_rate=[1.0, 2.0]"])
    assert [v.options.hold_steps for v in r.variants] == [10, 10]
    assert r.variants[0].world.tumble_rate == 0.0 and r.variants[1].world.tumble_rate == [1.0, 2.0]
    assert r.digest != base.digest
    for override, where in [("world.tumble_rate=500", "world.tumble_rate"),
                            ("world.drift_speed=3", "world.drift_speed"),
                            ("world.period=0", "world.period"),
                            ("variants.0.world.tumble_rate=[3.0, 1.0]",
                             "variants.0.world.tumble_rate"),
                            ("options.hold_steps=3", "hold_steps"),
                            ("world.hold=3000", "world.hold")]:
        with pytest.raises(cfg.ConfigError, match=where.replace(".", r"\.")):
            cfg.load(SMOKE, [override, "world.period=0.01"] if "3000" in override else [override])


def test_runs_carry_the_motion_and_trajectories_the_pose(tmp_path):
    r = cfg.load(SMOKE, ["world.tumble_rate=4.0", "world.drift_speed=0.01", "rounds=2",
                         "trajectories.rounds=[0]"])
    runner.run(r, tmp_path / "out", progress=False)
    res = results.load(tmp_path / "out")  # the world comes back from the metadata
    assert all(v.world == r.variant(v.name).world for v in res.variants.values())
    df = res.runs
    np.testing.assert_allclose(df["tumble_rate"], 4.0, rtol=1e-12)
    np.testing.assert_allclose(df["drift_speed"], 0.01, rtol=1e-12)
    traj = res.trajectories
    one = traj[(traj.variant == "with_posture") & (traj["round"] == 0)]
    np.testing.assert_allclose(one["time"], 0.1 * one["step"], rtol=1e-15)
    axes = one[["axis_x", "axis_y", "axis_z"]].to_numpy()
    np.testing.assert_allclose(np.linalg.norm(axes, axis=-1), 1.0, rtol=1e-12)
    turned = np.arccos(np.clip(axes[-1] @ axes[0], -1, 1))
    np.testing.assert_allclose(turned, 4.0 * DEG * one["time"].iloc[-1], rtol=1e-9)


def test_a_hold_starts_only_from_a_cage_with_slack(box, monkeypatch):
    """With a hold, ``caging.stop`` also asks for an opening ``hold_margin`` narrower than
    the target's diameter (here 0.236 m against 2 r_tar = 0.24 m)."""
    from jaxcr import caging, enclosure, metrics

    side = enclosure.Sideways(jnp.asarray(0.236), jnp.asarray(True), jnp.asarray(True),
                              jnp.asarray(1, jnp.int32))
    monkeypatch.setattr(metrics, "sideways", lambda *a: side)
    monkeypatch.setattr(metrics, "axis_error", lambda *a: jnp.asarray(0.0))
    t = lane(box.targets, 0)
    kin = kinematics.forward(ROBOT, C0)

    def stop(hold_steps, margin):
        opts = Options(stop_test="encircled", posture_form="hinge", hold_steps=hold_steps)
        return bool(caging.stop(ROBOT, kin, t, Params(hold_margin=margin), opts,
                                jnp.asarray(0.3), jnp.asarray(0.01), jnp.asarray(0.05)))

    assert stop(0, 0.005)  # no hold: the margin is not read
    assert not stop(5, 0.005) and stop(5, 0.003) and stop(5, 0.0)
