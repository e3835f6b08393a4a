"""Target sets: the Table 3 box, Table 2 points, planar targets; per-round keys."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxcr import grasping, scenarios
from jaxcr.robot import Robot


def test_box_targets_lie_in_the_box_with_unit_axes():
    ts = scenarios.box_targets(0, np.arange(500))
    c = ts.targets.centre
    assert np.all((c[:, 0] >= 0.2) & (c[:, 0] <= 0.4))
    assert np.all((c[:, 1] >= -0.2) & (c[:, 1] <= 0.2))
    assert np.all((c[:, 2] >= 0.3) & (c[:, 2] <= 0.4))
    assert np.all((ts.axis_angle >= np.pi / 6) & (ts.axis_angle <= np.pi / 3))
    np.testing.assert_allclose(np.linalg.norm(ts.targets.axis, axis=1), 1.0)
    np.testing.assert_allclose(ts.targets.axis[:, 2], 0.0)
    # the y axis turned about z by the angle
    np.testing.assert_allclose(ts.targets.axis[:, 1], np.cos(ts.axis_angle))
    # uniform: the sample means sit near the box centre
    assert abs(c[:, 0].mean() - 0.3) < 0.01 and abs(c[:, 1].mean()) < 0.02


def test_round_targets_do_not_depend_on_batch():
    all_rounds = scenarios.box_targets(7, np.arange(40))
    some = scenarios.box_targets(7, np.array([33, 5, 17]))
    np.testing.assert_array_equal(some.targets.centre, all_rounds.targets.centre[[33, 5, 17]])
    np.testing.assert_array_equal(some.axis_angle, all_rounds.axis_angle[[33, 5, 17]])


def test_same_seed_same_targets_other_seed_other_targets():
    a = scenarios.box_targets(0, np.arange(20))
    b = scenarios.box_targets(0, np.arange(20))
    c = scenarios.box_targets(1, np.arange(20))
    np.testing.assert_array_equal(a.targets.centre, b.targets.centre)
    assert not np.any(np.all(a.targets.centre == c.targets.centre, axis=1))


def test_dtype_changes_only_the_storage_not_the_draw():
    a = scenarios.box_targets(3, np.arange(10), dtype=np.float64)
    b = scenarios.box_targets(3, np.arange(10), dtype=np.float32)
    np.testing.assert_allclose(a.targets.centre, b.targets.centre, rtol=1e-6)


def test_table2_points_and_axes():
    ts = scenarios.table2_targets()
    np.testing.assert_allclose(ts.targets.centre[0], [0.3464, 0.2, 0.4])
    np.testing.assert_allclose(np.degrees(ts.axis_angle), [30, 45, 60], atol=0.01)
    # the axis is perpendicular to the radial direction: the robot curls in the radial plane
    radial = ts.targets.centre[:, :2] / np.linalg.norm(ts.targets.centre[:, :2], axis=1)[:, None]
    np.testing.assert_allclose(np.sum(radial * ts.targets.axis[:, :2], 1), 0.0, atol=1e-4)
    assert list(ts.label) == ["P1", "P2", "P3"]


@pytest.mark.parametrize("r_tar", [0.12, 0.16])
def test_planar_targets_are_in_the_planar_workspace(r_tar):
    robot = Robot()
    ts = scenarios.planar_targets(robot, r_tar)
    np.testing.assert_allclose(ts.targets.centre[:, 1], 0.0, atol=1e-12)
    np.testing.assert_allclose(ts.targets.axis, np.tile([0, 1.0, 0], (3, 1)))
    # each centre is a workspace centre O_grasp: at r_grasp from the delivery end
    rg = float(grasping.r_grasp(robot, r_tar, method="taylor"))
    for c, bend in zip(ts.targets.centre, (-0.2, 0.0, 0.2)):
        q = np.zeros(8)
        q[1] = bend
        frame = np.asarray(grasping.delivery_end_frame(robot, q[:2]))
        local = frame[:3, :3].T @ (c - frame[:3, 3])
        np.testing.assert_allclose(local, [rg, 0, 0], atol=1e-9)


def test_grid_targets_cover_the_box_in_c_order():
    ts = scenarios.grid_targets({"x": 3, "y": 2, "z": 1, "axis_angle": 2})
    c = ts.targets.centre
    assert c.shape == (12, 3) and list(ts.round) == list(range(12))
    np.testing.assert_allclose(np.unique(c[:, 0]), [0.2, 0.3, 0.4])
    np.testing.assert_allclose(np.unique(c[:, 1]), [-0.2, 0.2])
    np.testing.assert_allclose(c[:, 2], 0.35)  # one point: the middle
    np.testing.assert_allclose(ts.axis_angle[:2], [np.pi / 6, np.pi / 3])  # fastest axis
    assert ts.label[0] == "0,0,0,0" and ts.label[-1] == "2,1,0,1"
    np.testing.assert_allclose(ts.targets.axis[:, 1], np.cos(ts.axis_angle))


def test_probe_targets_stand_for_the_scenario():
    from jaxcr import config as cfg

    box = cfg.Scenario()
    probes = scenarios.probe_targets(box, Robot())
    assert probes.centre.shape == (27, 3)
    np.testing.assert_allclose(probes.centre.min(0), [0.2, -0.2, 0.3])
    np.testing.assert_allclose(probes.centre.max(0), [0.4, 0.2, 0.4])
    table2 = scenarios.probe_targets(cfg.Scenario(kind="table2"), Robot())
    np.testing.assert_allclose(table2.centre, list(scenarios.TABLE2_POINTS.values()))
    assert scenarios.fixed_count(cfg.Scenario(kind="grid")) == 75


def test_perturbed_starts_depend_on_seed_and_round_only():
    c0 = scenarios.C0_SPATIAL
    exact = scenarios.start_configurations(c0, 0, np.arange(5))
    np.testing.assert_array_equal(exact, np.tile(c0, (5, 1)))
    a = scenarios.start_configurations(c0, 0, np.arange(200), 0.05)
    sub = scenarios.start_configurations(c0, 0, np.array([150, 3]), 0.05)
    np.testing.assert_array_equal(sub, a[[150, 3]])
    d = a - np.asarray(c0)
    assert np.all(np.abs(d) <= 0.05) and d.std() > 0.02  # uniform on [-0.05, 0.05]
    assert abs(d.mean()) < 0.005
    other = scenarios.start_configurations(c0, 1, np.arange(200), 0.05)
    assert not np.any(np.all(other == a, axis=1))


def test_one_program_sampler_draws_what_the_per_key_draws_did():
    """``round_uniforms`` (one jitted program) is bit for bit the op-by-op draw of each
    round's key that the targets and perturbed starts always used."""
    rounds = np.array([0, 1, 7, 999, 123456])
    for seed in (0, 1, 2**31 - 1):
        keys = scenarios.round_keys(seed, rounds)
        ref = jax.vmap(lambda k: jax.random.uniform(k, (4,), jnp.float32))(keys)
        np.testing.assert_array_equal(scenarios.round_uniforms(seed, rounds, 4), ref)
        salted = jax.vmap(lambda k: jax.random.fold_in(k, 1))(keys)
        ref = jax.vmap(lambda k: jax.random.uniform(k, (8,), jnp.float32, -1.0, 1.0))(salted)
        np.testing.assert_array_equal(
            scenarios.round_uniforms(seed, rounds, 8, salt=1, minval=-1.0), ref)


# ------------------------------------------------------------------------ valid starts

VALID = """\
seed: 0
rounds: 200
c0_perturbation: 0.05
scenario: {kind: box, r_tar: 0.12, target_length: 0.5, invalid_starts: resample}
variants:
  - {name: paper_c0}
  - {name: own_c0, c0: [0.0, 0.1, 0.0, 0.1, 0.0, 0.1, 0.0, 0.1]}
"""


def _resolved(tmp_path, text=VALID, overrides=()):
    from jaxcr import config as cfg

    path = tmp_path / "valid.yaml"
    path.write_text(text)
    return cfg.load(path, list(overrides))


def _starts(res, rounds):
    from jaxcr import runner

    return np.stack([runner.start_configurations(res, rounds, v.c0) for v in res.variants])


def test_resample_clears_every_variants_start_and_keeps_valid_first_draws(tmp_path):
    from jaxcr import runner

    res = _resolved(tmp_path)
    rounds = np.arange(200)
    ts = runner.round_targets(res, rounds)
    starts = _starts(res, rounds)
    for v_starts in starts:  # every variant's (perturbed) start clears its round's target
        assert np.all(scenarios.start_clearance(res.robot, ts.targets, v_starts) >= 0)
    first = scenarios.box_targets(0, rounds, 0.12, 0.5)
    invalid = scenarios.start_clearance(res.robot, first.targets, starts) < 0
    assert 10 < invalid.sum() < 100  # some first draws overlap some variant's start
    np.testing.assert_array_equal(ts.rejected > 0, invalid)
    keep = ts.rejected == 0  # first draw valid: today's target, bit for bit
    for a, b in zip(jax.tree.leaves(ts.targets), jax.tree.leaves(first.targets)):
        np.testing.assert_array_equal(np.asarray(a)[keep], np.asarray(b)[keep])
    np.testing.assert_array_equal(ts.axis_angle[keep], first.axis_angle[keep])
    assert not np.any(np.all(ts.targets.centre[~keep] == first.targets.centre[~keep], axis=1))
    # redraws come from the same box and angle range
    c = ts.targets.centre
    assert np.all((c >= [0.2, -0.2, 0.3]) & (c <= [0.4, 0.2, 0.4]))
    assert np.all((ts.axis_angle >= np.pi / 6) & (ts.axis_angle <= np.pi / 3))
    np.testing.assert_array_equal(ts.round, rounds)


def test_resampled_targets_do_not_depend_on_batch_order_or_chunking(tmp_path):
    from jaxcr import runner

    res = _resolved(tmp_path)
    full = runner.round_targets(res, np.arange(200))
    bad = np.flatnonzero(full.rejected)
    pick = np.array([bad[0], 150, 3, *bad[-3:]])
    chunk = np.arange(bad[len(bad) // 2] - 2, bad[len(bad) // 2] + 4)  # one part's rounds
    for rounds in (pick, pick[::-1], chunk):  # one batch shape: one compile
        some = runner.round_targets(res, rounds)
        expect = scenarios.take(full, rounds)
        for a, b in zip(jax.tree.leaves(some.targets), jax.tree.leaves(expect.targets)):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(some.rejected, expect.rejected)
        np.testing.assert_array_equal(some.axis_angle, expect.axis_angle)
    assert full.rejected[pick].max() > 0


def test_resample_rejects_about_the_start_collision_rate():
    """At r_tar = 0.12 m, L = 0.5 m, the spatial C0 overlaps about a fifth of the box's
    targets (22.3 % of seed 0's first 1000 draws)."""
    robot, rounds = Robot(), np.arange(1000)
    starts = scenarios.start_configurations(scenarios.C0_SPATIAL, 0, rounds)
    ts = scenarios.box_targets(0, rounds, 0.12, 0.5, robot=robot, starts=starts)
    assert 0.17 < np.mean(ts.rejected > 0) < 0.28
    draws = len(rounds) + ts.rejected.sum()  # every draw is rejected with the same chance
    assert 0.17 < ts.rejected.sum() / draws < 0.28
    assert np.all(scenarios.start_clearance(robot, ts.targets, starts) >= 0)


def test_keep_is_todays_draw_and_fixed_kinds_reject_nothing(tmp_path):
    from jaxcr import runner

    res = _resolved(tmp_path, overrides=["scenario.invalid_starts=keep"])
    rounds = np.arange(200)
    ts = runner.round_targets(res, rounds)
    ref = scenarios.box_targets(0, rounds, 0.12, 0.5, dtype=res.dtype)
    for a, b in zip(jax.tree.leaves(ts), jax.tree.leaves(ref)):
        np.testing.assert_array_equal(a, b)
    assert ts.rejected.dtype.kind == "i" and not ts.rejected.any()
    table2 = scenarios.targets(res.config.scenario.model_copy(update={"kind": "table2"}),
                               res.robot, 0, np.arange(3))
    np.testing.assert_array_equal(table2.rejected, [0, 0, 0])
    with pytest.raises(ValueError, match="start configurations"):
        scenarios.targets(_resolved(tmp_path).config.scenario, res.robot, 0, rounds)


def test_resample_gives_up_with_a_one_line_error():
    from jaxcr.errors import ConfigError

    rounds = np.arange(6)
    starts = scenarios.start_configurations(scenarios.C0_SPATIAL, 0, rounds)
    on_the_arm = {"x": (0.0, 0.02), "y": (-0.02, 0.02), "z": (0.2, 0.3)}
    with pytest.raises(ConfigError, match=r"scenario.invalid_starts: .*round 0 .* 5 draws"):
        scenarios.box_targets(0, rounds, **on_the_arm, robot=Robot(), starts=starts, max_draws=5)


def test_redraws_come_from_their_own_salted_keys():
    rounds = np.array([0, 7, 123456])
    keys = scenarios.round_keys(3, rounds)
    np.testing.assert_array_equal(scenarios.draw_uniforms(3, rounds, 4, 0),
                                  scenarios.round_uniforms(3, rounds, 4))
    for k in (1, 2, 999):
        sub = jax.vmap(lambda key: jax.random.fold_in(jax.random.fold_in(key, 2), k))(keys)
        ref = jax.vmap(lambda key: jax.random.uniform(key, (4,), jnp.float32))(sub)
        np.testing.assert_array_equal(scenarios.draw_uniforms(3, rounds, 4, k), ref)
