"""experiments/dense_check.py: its own numpy kinematics and distance, its interpolation of
a moving target's pose (against ``jaxcr.motion``), and end-to-end dense checks of
enveloping plans on the Table 3 scenario and around a tumbling target."""

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from jaxcr import kinematics
from jaxcr.robot import Robot

ROOT = Path(__file__).resolve().parents[1]


def _load():
    spec = importlib.util.spec_from_file_location(
        "dense_check", ROOT / "experiments" / "dense_check.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


dc = _load()


def test_numpy_forward_matches_jaxcr_kinematics():
    robot = Robot()
    rng = np.random.default_rng(7)
    q = rng.uniform(-math.pi, math.pi, (64, robot.n_q))
    joints, ends = dc.forward(q, robot.link_lengths, robot.n_segments)
    kin = kinematics.forward(robot, q)
    np.testing.assert_allclose(joints, np.asarray(kin.joints), rtol=0, atol=1e-12)
    np.testing.assert_allclose(ends, np.asarray(kin.segment_ends), rtol=0, atol=1e-12)
    # straight robot along +z; the backbone's vertices are the base, joints and ends
    v = dc.backbone(np.zeros(robot.n_q), robot.link_lengths, robot.n_segments)
    z = np.concatenate([[0.0], np.cumsum(list(robot.link_lengths) * robot.n_segments)])
    np.testing.assert_allclose(v, np.stack([0 * z, 0 * z, z], -1), atol=1e-15)


def _frame(axis):
    n = np.asarray(axis, float) / np.linalg.norm(axis)
    u = np.cross(n, [0.0, 0.0, 1.0]) if abs(n[2]) < 0.9 else np.cross(n, [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    return u, np.cross(n, u), n


@pytest.mark.parametrize("angle", [0.0, 0.7])
def test_solid_cylinder_sdf_hand_cases(angle):
    c, R, L = np.array([0.1, -0.2, 0.3]), 0.12, 0.5
    axis = dc.axis_from_angle(angle)
    np.testing.assert_allclose(axis, [-math.sin(angle), math.cos(angle), 0.0])
    u, v, n = _frame(axis)
    h = L / 2
    cases = [
        (c + (R + 0.03) * u + 0.1 * n, 0.03),                   # side
        (c + (R + 0.05) * v - 0.2 * n, 0.05),                   # side, other way
        (c + 0.05 * u + (h + 0.02) * n, 0.02),                  # end face
        (c - 0.11 * v - (h + 0.04) * n, 0.04),                  # other end face
        (c + (h + 0.3) * n, 0.3),                               # on the axis, beyond the face
        (c + (R + 0.03) * u + (h + 0.04) * n, 0.05),            # rim (3-4-5)
        (c + (R + 0.03) * v - (h + 0.04) * n, 0.05),            # other rim
        (c + R * u + h * n, 0.0),                               # on the rim edge
        (c + (R - 0.01) * u, -0.01),                            # inside, nearest the side
        (c + 0.02 * v + (h - 0.005) * n, -0.005),               # inside, nearest a face
        (c, -R),                                                # the centre (R < L/2)
    ]
    p = np.stack([x for x, _ in cases])
    want = np.array([d for _, d in cases])
    np.testing.assert_allclose(dc.solid_cylinder_sdf(p, c, axis, R, L), want, atol=1e-14)
    # a short fat cylinder: the centre is nearest the faces
    assert abs(dc.solid_cylinder_sdf(c, c, axis, 0.3, 0.2) + 0.1) < 1e-15


def test_sampling_and_substeps():
    robot = Robot()
    first, frac = dc.link_samples(robot.link_lengths, robot.n_segments, 0.002)
    lengths = np.tile(robot.link_lengths, robot.n_segments)
    for l, h in enumerate(lengths):  # every link: both ends, pieces <= 2 mm
        f = frac[first == l]
        assert f[0] == 0.0 and f[-1] == 1.0 and np.max(np.diff(f)) * h <= 0.002 + 1e-15
    geom = dc.Geometry(robot.link_lengths, robot.n_segments, robot.r_cr)
    # straight robot beside a vertical cylinder: the side is 0.03 m from the backbone
    pen, _ = dc.dense_penetration(np.zeros((1, 8)), geom, [0.13, 0, 0.5], [0, 0, 1], 0.1, 0.4)
    assert abs(pen - (robot.r_cr - 0.03)) < 1e-12
    # a sweep through the straight pose under a thin bar: both ends are clear, the middle
    # (s = 1/2, a sub-step) is not
    q0 = np.tile([0.0, 0.5], 4)
    path = np.stack([q0, -q0])
    bar = ([0.0, 0.0, 1.6], [0.0, 1.0, 0.0], 0.02, 0.2)
    ends = [dc.dense_penetration(q[None], geom, *bar)[0] for q in path]
    assert ends == [0.0, 0.0]
    assert dc.dense_penetration(path, geom, *bar, substeps=1)[0] == 0.0
    pen, where = dc.dense_penetration(path, geom, *bar, substeps=10)
    assert abs(pen - (robot.r_cr - (1.6 - 1.56 - 0.02))) < 1e-12 and where == 0
    assert dc.interpolate(path, 10).shape == (11, 8)


@pytest.mark.slow
def test_enveloping_plans_reported_clear_are_densely_clear(tmp_path, capsys):
    """8 rounds of Table 3's scenario with the enveloping preset (one variant: one
    compiled planner), re-planned by the script (the recording planner) and checked."""
    from jaxcr import config as cfg
    from jaxcr import runner, runtime

    n = 8
    conf = cfg.parse(ROOT / "configs" / "table3_enveloping.yaml",
                     [f"rounds={n}", f"chunk_size={n}", "paper={}",
                      "variants=[{name: with_posture, params: {k_atto: 2.0}}]"])
    assert conf.precision == "float64"
    with runtime.scope(conf.precision):  # jaxcr.run less its preflight (17 s here)
        runner.run(cfg.resolve(conf), tmp_path / "run", progress=False)
    # the script re-plans every round; its final configurations must equal runs.parquet's
    # bit for bit (else check raises)
    df, status = dc.check(tmp_path / "run", n_rounds=n)
    text = capsys.readouterr().out
    assert len(df) == n and "with_posture: checked 8" in text, text
    flag = "swept_ok" if df["swept_ok"].notna().all() else "collision_free"
    clear = df[df[flag].astype(bool)]
    assert len(clear) > 0 and (clear["penetration"] <= 1e-3).all(), clear
    assert status == int(bool((df[df["claimed"]]["penetration"] > 1e-3).any()))
    assert status == 0, text
    if df["swept_clearance"].notna().all():  # the planner's bound on the path's clearance
        assert (df["clearance"] >= df["swept_clearance"] - 1e-6).all(), df


# ------------------------------------------------------------------ the moving target


def _spin(nutation_deg, rate_deg, velocity=(0.0, 0.0, 0.0)):
    """A target and its ``Motion``: axis ``a0``, momentum axis at ``nutation_deg`` from
    it, precessing at ``rate_deg`` deg/s, drifting at ``velocity``."""
    from jaxcr.motion import Motion
    from jaxcr.target import Target

    a0 = np.array([-0.6, 0.8, 0.0])
    e1 = np.array([0.0, 0.0, 1.0])  # normal to a0
    nu = math.radians(nutation_deg)
    n = math.cos(nu) * a0 + math.sin(nu) * e1
    target = Target(centre=np.array([0.3, -0.1, 0.35]), axis=a0, radius=np.array(0.12),
                    length=np.array(0.5))
    return target, Motion.make(velocity=velocity, momentum_axis=n,
                               tumble_rate=math.radians(rate_deg), dtype=np.float64)


def _poses(target, motion, times):
    import jax

    from jaxcr import motion as mo

    t = np.asarray(times, np.float64)
    centres = jax.vmap(lambda s: mo.centre(target, motion, s))(t)
    axes = jax.vmap(lambda s: mo.axis(target, motion, s))(t)
    return np.asarray(centres, np.float64), np.asarray(axes, np.float64)


@pytest.mark.parametrize("rate, period", [(10.0, 0.1), (90.0, 0.5), (5.0, 1.0)])
def test_interpolated_pose_is_the_flat_spin_and_drift(rate, period):
    """Flat spin (nutation 90 deg) plus drift: the slerp of the axes and the linear
    interpolation of the centres recorded at the step times are ``jaxcr.motion``'s pose
    at every sub-step, to 1e-12."""
    target, motion = _spin(90.0, rate, velocity=(0.01, -0.02, 0.005))
    n_steps, k = 12, 10
    centres, axes = _poses(target, motion, period * np.arange(n_steps + 1))
    c, a = dc.interpolate_poses(centres, axes, k)
    assert c.shape == a.shape == (n_steps * k + 1, 3)
    want_c, want_a = _poses(target, motion, period * np.arange(n_steps * k + 1) / k)
    np.testing.assert_allclose(c, want_c, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a, want_a, rtol=0, atol=1e-12)
    # an arbitrary fraction of one period
    s = 0.3719
    got = dc.slerp(axes[4], axes[5], s)
    np.testing.assert_allclose(got, _poses(target, motion, [(4 + s) * period])[1][0],
                               rtol=0, atol=1e-12)
    assert dc.slerp_error(math.pi / 2, math.radians(rate * period)) < 1e-12
    # equal axes (no tumble): the axis itself
    np.testing.assert_allclose(dc.slerp(axes[0], axes[0], np.linspace(0, 1, 5)),
                               np.tile(axes[0], (5, 1)), rtol=0, atol=1e-15)
    with pytest.raises(ValueError, match="opposite"):
        dc.slerp(axes[0], -axes[0], 0.5)


def test_nutating_spin_interpolation_error_is_the_documented_one():
    """Nutation 45 deg at 10 deg/s, T = 0.1 s: the slerp misses ``jaxcr.motion``'s cone
    by at most ``dphi^2 / 16`` = 1.9e-5 rad mid-period (``slerp_error``; the docstring's
    4.8e-6 m at the 0.25 m tip)."""
    target, motion = _spin(45.0, 10.0)
    period, n_steps, k = 0.1, 6, 10
    _, axes = _poses(target, motion, period * np.arange(n_steps + 1))
    _, a = dc.interpolate_poses(axes, axes, k)
    _, want = _poses(target, motion, period * np.arange(n_steps * k + 1) / k)
    err = np.linalg.norm(a - want, axis=-1)
    dphi = math.radians(1.0)
    bound = dc.slerp_error(math.radians(45.0), dphi)
    assert abs(bound - dphi ** 2 / 16) < 1e-3 * bound  # sin(2 theta) = 1
    assert abs(bound - 1.904e-5) < 1e-8 and abs(bound * 0.25 - 4.76e-6) < 1e-8
    assert err.max() <= bound * (1 + 1e-9) and err.max() > 0.99 * bound
    assert np.all(err[::k] < 1e-15)  # the recorded poses themselves


def test_target_poses_static_is_runs_parquet_target():
    """A hovering target's recorded poses (all equal) give runs.parquet's target, the
    very arrays the static check always used; moving ones give the recorded poses; a
    first pose that is not runs.parquet's, or a too-fast turn, is refused."""
    import pandas as pd

    angle = 0.7
    row = pd.Series({"variant": "v", "round": 3, "target_x": 0.3, "target_y": -0.1,
                     "target_z": 0.35, "axis_angle": angle, "r_tar": 0.12,
                     "tumble_rate": 0.0})
    centre = np.array([0.3, -0.1, 0.35])
    axis = dc.axis_from_angle(angle)
    still = np.tile(np.concatenate([centre, axis]), (5, 1))
    for rec in (None, still):
        c, a, moving, err = dc.target_poses(row, rec, 0.1, 90.0, 0.5)
        assert not moving and err == 0.0 and c.shape == a.shape == (3,)
        assert np.array_equal(c, centre) and np.array_equal(a, axis)
    turned = still.copy()
    turned[1:, 3:] = dc.axis_from_angle(angle + 0.01)
    row = row.copy()
    row["tumble_rate"] = 5.0
    c, a, moving, err = dc.target_poses(row, turned, 0.1, 45.0, 0.5)
    assert moving and np.array_equal(a, turned[:, 3:]) and c.shape == (5, 3)
    assert 0 < err < 1e-5
    bad = turned.copy()
    bad[:, 0] += 1e-3
    with pytest.raises(RuntimeError, match="t = 0"):
        dc.target_poses(row, bad, 0.1, 45.0, 0.5)
    row["tumble_rate"] = 180.0
    with pytest.raises(ValueError, match="per period"):
        dc.target_poses(row, turned, 1.0, 45.0, 0.5)


@pytest.mark.slow
def test_moving_target_plans_reported_clear_are_densely_clear(tmp_path, capsys):
    """3 rounds of a box scenario with the enveloping preset around a target that
    tumbles at 5 deg/s (flat spin), holding it 1 s after the stop test: re-planned by
    the script and checked against the target posed where it is at every sub-step."""
    from jaxcr import config as cfg
    from jaxcr import runner, runtime

    n = 3
    path = tmp_path / "moving.yaml"
    path.write_text(f"""\
name: dense_moving
rounds: {n}
chunk_size: {n}
precision: float64
preset: enveloping
scenario: {{kind: box, invalid_starts: resample}}
variants: [{{name: with_posture, params: {{k_atto: 2.0}}}}]
world: {{tumble_rate: 5.0, hold: 1.0}}
engine: {{cpu_fma: false}}
""")
    conf = cfg.parse(path)
    resolved = cfg.resolve(conf)
    assert resolved.variants[0].options.hold_steps == 10
    with runtime.scope(conf.precision):
        runs = runner.run(resolved, tmp_path / "run", progress=False)
    assert np.allclose(runs["tumble_rate"], 5.0)
    df, status = dc.check(tmp_path / "run", n_rounds=n)
    text = capsys.readouterr().out
    assert len(df) == n and "with_posture: checked 3" in text, text
    assert "against a moving target 3" in text, text
    assert df["moving"].all() and (df["pose_error"] < 1e-9).all(), df  # flat spin
    # the target really turned: the angle between its first and last recorded axes is
    # the flat spin's 5 deg/s times the plan's duration (its steps, the hold's included)
    total = np.radians(5.0) * 0.1 * df["steps"].to_numpy()
    want = np.arctan2(np.abs(np.sin(total)), np.cos(total))  # the angle, wrapped to [0, pi]
    np.testing.assert_allclose(df["axis_turn"], want, rtol=0, atol=1e-9)
    assert (df["axis_turn"] > 0).all(), df
    # a held plan stopped hold_steps = 10 updates after its stop test first held
    held = runs[runs["held"].astype(bool)]
    assert (held["steps"] == np.round(held["time_to_encircle"] / 0.1) + 10).all(), held
    claimed = df[df["claimed"]]
    assert len(claimed) > 0 and (claimed["penetration"] <= 1e-3).all(), claimed
    assert status == 0, text
    if df["swept_clearance"].notna().all():  # the bound covers the target's motion
        assert (df["clearance"] >= df["swept_clearance"] - 1e-6).all(), df


# ------------------------------------------------------------------ the free-floating base


def _qmul(a, b):
    """The quaternion product ``a b`` (``(w, x, y, z)``)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    w = a[0] * b[0] - a[1:] @ b[1:]
    return np.concatenate([[w], a[0] * b[1:] + b[0] * a[1:] + np.cross(a[1:], b[1:])])


def _qaxis(axis, angle):
    u = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * u])


def _rodrigues(axis, angle):
    u = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def test_base_interpolation_is_the_constant_rate_turn():
    """``quaternion_matrix`` is the package's recorded convention (``servicer.quaternion``)
    and Rodrigues'; the slerp of two attitudes one constant-rate turn apart is that turn
    at every sub-step (the shorter arc whatever the recorded signs); the origin is
    linear; ``base_turns`` is the turn."""
    from jaxcr import servicer as sv

    r0 = _rodrigues([0.3, -1.0, 0.4], 0.9)
    np.testing.assert_allclose(dc.quaternion_matrix(np.asarray(sv.quaternion(r0))), r0,
                               rtol=0, atol=1e-14)
    u, rate, k = np.array([1.0, 2.0, -0.5]), 0.2, 10  # 0.2 rad per period about u
    q0 = _qmul(_qaxis([0.3, -1.0, 0.4], 0.9), _qaxis([0, 0, 1], 0.4))
    np.testing.assert_allclose(dc.quaternion_matrix(q0), r0 @ _rodrigues([0, 0, 1], 0.4),
                               rtol=0, atol=1e-14)
    quats = np.stack([_qmul(_qaxis(u, rate * j), q0) for j in range(3)])  # R(t) = Ru(wt) R0
    quats[1] *= -1  # the same attitude, the other sign
    pos = np.array([[0.0, 0.0, 0.0], [0.01, -0.02, 0.005], [0.03, 0.0, -0.01]])
    origin, rot = dc.interpolate_base(np.concatenate([pos, quats], 1), k)
    assert origin.shape == (2 * k + 1, 3) and rot.shape == (2 * k + 1, 3, 3)
    s = np.arange(2 * k + 1) / k
    want = [_rodrigues(u, rate * x) @ dc.quaternion_matrix(q0) for x in s]
    np.testing.assert_allclose(rot, want, rtol=0, atol=1e-14)
    np.testing.assert_allclose(origin[k // 2], (pos[0] + pos[1]) / 2, rtol=0, atol=1e-15)
    np.testing.assert_allclose(origin[k + 3], pos[1] + 0.3 * (pos[2] - pos[1]), atol=1e-15)
    np.testing.assert_allclose(dc.base_turns(np.concatenate([pos, quats], 1)), [rate, rate],
                               rtol=0, atol=1e-14)


def _posed_target():
    """A base pose ``(7,)`` and the inertial target ``(centre, axis, r, L)`` it turns
    into a vertical cylinder beside the straight arm in the mount frame (its side 0.1 m
    from the backbone, z in [0.4, 0.8] m) -- where the inertial target itself sits across
    the straight arm at z = 0.8 m (the base ignored: deep inside)."""
    quat = _qmul(_qaxis([1, 0, 0], -math.pi / 2), _qaxis([0, 0, 1], 0.7))  # R e_z = e_y
    rot = dc.quaternion_matrix(quat)
    np.testing.assert_allclose(rot @ [0, 0, 1], [0, 1, 0], atol=1e-15)
    centre, local = np.array([0.0, 0.0, 0.8]), np.array([0.2, 0.0, 0.6])
    origin = centre - rot @ local  # so that R^T (centre - origin) = local
    return np.concatenate([origin, quat]), (centre, dc.axis_from_angle(0.0), 0.1, 0.4)


def test_free_base_target_is_checked_in_the_mount_frame():
    """The target as the moved base sees it: clear of the arm by 0.1 m - r_CR, where the
    base ignored puts the arm through it; a turn of the base that crosses the arm through
    a bar mid-period only is caught between the recorded (clear) configurations; a fixed
    base's check is unchanged."""
    robot = Robot()
    geom = dc.Geometry(robot.link_lengths, robot.n_segments, robot.r_cr)
    base, target = _posed_target()
    path = np.zeros((2, robot.n_q))
    poses = np.tile(base, (2, 1))
    clr, _ = dc.dense_clearance(path, geom, *target, base=poses)
    assert abs(clr - (0.1 - robot.r_cr)) < 1e-12
    ignored, _ = dc.dense_clearance(path, geom, *target)
    assert ignored < -0.09  # the arm through the inertial target
    flipped = poses.copy()
    flipped[1, 3:] *= -1  # the other sign of the same attitude: the same check
    assert dc.dense_clearance(path, geom, *target, base=flipped)[0] == clr
    # the base turns 40 deg about x over one period, the straight arm through a bar at
    # z = 1.5 m (along x) at mid-period only: clear at both recorded configurations
    sweep = np.array([[0, 0, 0, *_qaxis([1, 0, 0], -0.35)], [0, 0, 0, *_qaxis([1, 0, 0], 0.35)]])
    bar = ([0.0, 0.0, 1.5], [1.0, 0.0, 0.0], 0.02, 0.2)
    for j in range(2):
        assert dc.dense_clearance(path[:1], geom, *bar, base=sweep[j:j + 1])[0] > 0.4
    pen, where = dc.dense_penetration(path, geom, *bar, base=sweep)
    assert pen > robot.r_cr + 0.015 and where == 0
    # the same against the backbone taken to the inertial frame (the other way round)
    origin, rot = dc.interpolate_base(sweep, 10)
    first, frac = dc.link_samples(geom.link_lengths, geom.n_segments, 0.002)
    v = dc.backbone(dc.interpolate(path, 10), geom.link_lengths, geom.n_segments)
    pts = v[:, first] + frac[None, :, None] * (v[:, first + 1] - v[:, first])
    pts = np.einsum("nij,npj->npi", rot, pts) + origin[:, None]
    want = dc.solid_cylinder_sdf(pts, *bar).min() - robot.r_cr
    assert abs(dc.dense_clearance(path, geom, *bar, base=sweep)[0] - want) < 1e-12
    # the identity (a fixed base) and no base columns: both no base, the fixed check
    identity = np.tile(dc.IDENTITY_BASE, (2, 1))
    assert dc.base_poses(identity) is None and dc.base_poses(None) is None
    assert np.array_equal(dc.base_poses(poses), poses)
    # the identity given anyway takes the moving path: the same clearance to rounding
    assert abs(dc.dense_clearance(path, geom, *target, base=identity)[0] - ignored) < 1e-12


def _synthetic_run(monkeypatch, traj_base, runs_base="free"):
    """A tiny hand-built result (one variant, one round, one step of the straight arm,
    the hovering target of ``_posed_target``) fed to ``dc.check`` in place of
    ``results.load`` and the re-plan: ``traj_base`` the trajectory's ``BASE_COLUMNS``
    (``(2, 7)``) or ``None`` (no base columns, an older file)."""
    import types

    import pandas as pd

    from jaxcr import results

    robot = Robot()
    qcols = results.q_columns(robot.n_segments)
    (centre, axis, r, length) = _posed_target()[1]
    run = {"variant": "v", "round": 0, "target_x": centre[0], "target_y": centre[1],
           "target_z": centre[2], "axis_angle": 0.0, "r_tar": r, "target_length": length,
           "tumble_rate": 0.0, "steps": 1, "collision_free": True, "collided": False,
           "swept_clearance": 0.0, "start_clearance": 0.05, "base": runs_base,
           "mass_ratio": 20.0 if runs_base == "free" else math.inf}
    run.update({c: 0.0 for c in qcols})
    traj = pd.DataFrame({"variant": "v", "round": 0, "step": [0, 1], "time": [0.0, 0.1],
                         **{c: 0.0 for c in qcols},
                         **dict(zip(dc.POSE_COLUMNS, np.concatenate([centre, axis])))})
    if traj_base is not None:
        for j, c in enumerate(dc.BASE_COLUMNS):
            traj[c] = np.asarray(traj_base, float)[:, j]
    world = types.SimpleNamespace(period=0.1, nutation=90.0)
    res = types.SimpleNamespace(
        robot=robot, runs=pd.DataFrame([run]), names=["v"],
        variants={"v": types.SimpleNamespace(world=world)},
        config=types.SimpleNamespace(scenario=types.SimpleNamespace(target_length=length)))
    monkeypatch.setattr(results, "load", lambda folder: res)
    monkeypatch.setattr(dc, "replan", lambda res_, rounds: traj)
    import io

    out = io.StringIO()
    df, status = dc.check("synthetic", n_rounds=1, out=out)
    return df, status, out.getvalue()


def test_check_free_base_from_trajectory_columns(monkeypatch):
    """``check`` reads the base's pose from the trajectory: the plan is clear (0.1 m -
    r_CR) in the mount frame, and the same rows without the base columns put the arm
    through the target (the assertion a check that ignores the base fails); identity
    base columns give exactly what no base columns give; a base that moves under a run
    that says ``fixed`` is refused."""
    r_cr = Robot().r_cr
    base = _posed_target()[0]
    df, status, text = _synthetic_run(monkeypatch, np.tile(base, (2, 1)))
    assert status == 0 and bool(df["free_base"].iloc[0]), text
    assert abs(df["clearance"].iloc[0] - (0.1 - r_cr)) < 1e-12 and df["penetration"].iloc[0] == 0
    assert "on a moving base 1 (base turns <= 0 deg per period)" in text, text
    none, status_none, _ = _synthetic_run(monkeypatch, None, runs_base="fixed")
    assert status_none == 1 and none["penetration"].iloc[0] > 0.09  # ignored: inside
    ident, status_ident, text_ident = _synthetic_run(
        monkeypatch, np.tile(dc.IDENTITY_BASE, (2, 1)), runs_base="fixed")
    assert status_ident == status_none and not ident["free_base"].any()
    assert "moving base" not in text_ident
    cols = ["clearance", "penetration", "worst_step", "free_base", "base_turn"]
    assert ident[cols].equals(none[cols])  # bit for bit
    with pytest.raises(RuntimeError, match="fixed"):
        _synthetic_run(monkeypatch, np.tile(base, (2, 1)), runs_base="fixed")
