"""The planner on a free-floating servicer (``Options.base = "free"``, ``jaxcr.servicer``)
and the driving cables: the records obey the physics (the system's centre of mass stays
where it was, every observation sees the target from the moved base), a very heavy base
plans what a fixed one does, the reaction-aware step's Jacobian is the derivative of
the true one-period map (finite differences through ``servicer.advance``), the cable
speed limit holds, and the config's ``world.base`` reaches the planner. The momentum
itself is checked against MuJoCo in ``tests/test_servicer.py``."""

import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxcr import caging, config as cfg, contact, fields, kinematics, planner, stepping
from jaxcr import motion as mo
from jaxcr import scene as sc
from jaxcr import servicer as sv
from jaxcr.params import Options, Params

sys.path.insert(0, str(Path(__file__).resolve().parent))
from lanes import C0, ROBOT, box, lane  # noqa: E402, F401  (fixtures)

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "configs" / "smoke.yaml"
STEPS = 60
FREE = Options(max_steps=STEPS, base="free")
FIXED = Options(max_steps=STEPS)


def _scenes(target, ratios):
    """One lane per mass ratio around the same hovering ``target`` (leading axis)."""
    n = len(ratios)
    stack = lambda x: jnp.broadcast_to(jnp.asarray(x), (n,) + jnp.shape(x))  # noqa: E731
    return sc.Scene(jax.tree.map(stack, target), jax.tree.map(stack, mo.Motion.static()),
                    jnp.full(n, 0.1), jnp.zeros(n),
                    sv.Servicer(jnp.full(n, sv.DENSITY), jnp.full(n, sv.WALL),
                                jnp.asarray(ratios, jnp.float64), jnp.full(n, sv.BASE_SIZE)))


@pytest.fixture(scope="module")
def rolled(box):
    """Rollouts of one target: free bases of mass ratio 1e6 and 5, and a fixed base."""
    target = lane(box.targets, 1)
    scenes = _scenes(target, [1e6, 5.0])
    free = jax.jit(jax.vmap(lambda w: planner.rollout(ROBOT, C0, w, Params(), FREE)))(scenes)
    fixed = ROLL_FIXED(target, Params())
    return target, jax.tree.map(np.asarray, free), jax.tree.map(np.asarray, fixed)


#: One compiled fixed-base rollout for the tests here (params traced).
ROLL_FIXED = jax.jit(lambda t, p: planner.rollout(ROBOT, C0, t, p, FIXED))


def _pose(traj, lane_, k):
    quat = traj.base_quaternion[lane_, k]
    w, x, y, z = quat
    rot = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                    [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                    [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    return sv.Pose(jnp.asarray(rot), jnp.asarray(traj.base_position[lane_, k]))


def test_the_centre_of_mass_stays_and_every_look_sees_the_target_from_the_moved_base(rolled):
    target, free, _ = rolled
    serv = sv.Servicer.make(mass_ratio=5.0)
    moved = np.linalg.norm(free.base_position[1, -1])
    assert moved > 1e-3  # a light base does move (mm), so the checks below can fail
    com0 = sv.centre_of_mass(ROBOT, serv, jnp.asarray(free.q[1, 0]))
    for k in range(0, STEPS + 1, 7):
        pose = _pose(free, 1, k)
        com = sv.to_inertial(pose, sv.centre_of_mass(ROBOT, serv, jnp.asarray(free.q[1, k])))
        np.testing.assert_allclose(com, com0, rtol=0, atol=1e-12)
        seen = fields.planning_target(sv.view(pose, target), FREE)
        exact = contact.clearance(ROBOT, kinematics.forward(ROBOT, jnp.asarray(free.q[1, k])),
                                  seen)
        np.testing.assert_allclose(free.clearance[1, k], exact, rtol=0, atol=1e-9)
        np.testing.assert_allclose(free.cables[1, k],
                                   stepping.segment_cables(ROBOT, jnp.asarray(free.q[1, k])),
                                   rtol=0, atol=1e-15)


def test_a_very_heavy_base_plans_what_a_fixed_one_does(rolled):
    _, free, fixed = rolled
    np.testing.assert_allclose(free.q[0], fixed.q, rtol=0, atol=1e-5)
    np.testing.assert_allclose(free.base_quaternion[0, :, 0], 1.0, rtol=0, atol=1e-10)
    # the light base turns the plan away from the fixed one
    assert np.max(np.abs(free.q[1] - fixed.q)) > 1e-4


def test_the_outcome_reports_the_base_and_a_zero_momentum_residual(box):
    target = lane(box.targets, 1)
    scenes = _scenes(target, [5.0])
    out = jax.jit(jax.vmap(lambda w: planner.plan(ROBOT, C0, w, Params(), FREE)))(scenes)
    assert 0.01 < float(out.base_attitude_change[0]) < 90.0
    assert float(out.base_displacement[0]) > 1e-4
    assert float(out.momentum_residual[0]) < 1e-12
    assert float(out.max_cable_speed[0]) > 0.0


def test_the_aware_jacobian_is_the_derivative_of_the_one_period_map(box):
    """``caging.joint_increment``'s ``view`` differentiates ``r(q + d, view(d))`` at 0;
    with ``servicer.reaction`` that must be the derivative of the true period map (the
    base integrated by ``servicer.advance``), here by central differences (one midpoint
    substep is exact to first order, all a derivative sees)."""
    target = fields.planning_target(lane(box.targets, 2), FREE)
    serv = sv.Servicer.make(mass_ratio=5.0)
    q = jnp.asarray(C0) + 0.1
    pose = sv.Pose.identity()

    def seen_point(x, tgt):  # smooth stand-ins for the residuals: the end and the key
        kin = kinematics.forward(ROBOT, x)  # points relative to the target's centre
        return jnp.concatenate([kin.end_position - tgt.centre,
                                (kin.key_points[::17] - tgt.centre).reshape(-1), tgt.axis])

    aware = jax.jit(jax.jacfwd(lambda d: seen_point(
        q + d, sv.view(sv.reaction(ROBOT, serv, q, d)[0], target))))(jnp.zeros(8))
    period_map = jax.jit(jax.vmap(lambda e: seen_point(
        q + e, sv.view(sv.advance(ROBOT, serv, pose, q, q + e, 1), target))))
    eps = 1e-6
    steps = eps * jnp.eye(8)
    central = (period_map(steps) - period_map(-steps)).T / (2 * eps)
    np.testing.assert_allclose(aware, central, rtol=0, atol=1e-7)
    fixed = jax.jit(jax.jacfwd(lambda x: seen_point(x, target)))(q)
    assert np.max(np.abs(aware - fixed)) > 1e-3  # the reaction matters at ratio 5

    # with a view that sees no reaction, the step is the fixed-base one
    params = Params(k_cgap=1.0, k_cenv=1.0, k_cclr=10.0)
    opts = Options(objective="lm", stop_test="encircled")
    plain = jax.jit(lambda x: caging.joint_increment(ROBOT, x, target, params, opts, 0))(q)
    same = jax.jit(lambda x: caging.joint_increment(ROBOT, x, target, params, opts, 0,
                                                    lambda d: (target, jnp.zeros(0))))(q)
    np.testing.assert_allclose(same, plain, rtol=1e-12, atol=1e-12)


def test_the_cable_speed_limit_scales_the_step(rolled, box):
    q = jnp.asarray(C0)
    delta = jnp.linspace(-0.02, 0.03, 8)
    change = lambda d: float(jnp.max(jnp.abs(stepping.segment_cables(ROBOT, q + d)  # noqa: E731
                                             - stepping.segment_cables(ROBOT, q))))
    np.testing.assert_array_equal(stepping.cable_limit(ROBOT, q, delta, jnp.inf), delta)
    full = change(delta)
    cut = stepping.cable_limit(ROBOT, q, delta, 0.3 * full)
    assert change(cut) == pytest.approx(0.3 * full, rel=1e-5)
    # in a plan: a limit at half of the unlimited plan's fastest cable holds
    target = lane(box.targets, 1)
    fixed = rolled[2]
    speeds = np.abs(np.diff(fixed.cables, axis=0)).max(axis=(1, 2)) / 0.1
    limit = 0.5 * speeds.max()
    traj = ROLL_FIXED(target, Params(max_cable_speed=limit))
    fast = np.abs(np.diff(np.asarray(traj.cables), axis=0)).max(axis=(1, 2)) / 0.1
    assert fast.max() <= limit * (1 + 1e-3)
    assert fast.max() >= 0.9 * limit  # the limit binds


def test_world_base_reaches_the_planner_and_refuses_the_absurd():
    base = cfg.load(SMOKE)
    assert all(v.options.base == "fixed" for v in base.variants)
    # the new world fields at their defaults leave the digest as it was
    same = cfg.load(SMOKE, ["world.mass_ratio=20", "world.base=fixed", "world.link_wall=0.003"])
    assert same.digest == base.digest
    free = cfg.load(SMOKE, ["world.base=free", "world.mass_ratio=10",
                            "variants.1.options.reaction=aware"])
    assert [v.options.base for v in free.variants] == ["free", "free"]
    assert [v.options.reaction for v in free.variants] == ["ignore", "aware"]
    assert free.variants[0].world.mass_ratio == 10.0 and free.digest != base.digest
    for override, where in [("options.base=free", "options.base"),
                            ("world.mass_ratio=0", "world.mass_ratio"),
                            ("world.link_wall=0.5", "world.link_wall"),
                            ("world.base=floating", "world.base"),
                            ("params.max_cable_speed=-1", "max_cable_speed")]:
        with pytest.raises(cfg.ConfigError, match=where.replace(".", r"\.")):
            cfg.load(SMOKE, [override])
