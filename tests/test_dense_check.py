"""experiments/dense_check.py: its own numpy kinematics and distance, and an end-to-end
dense check of enveloping plans on the Table 3 scenario."""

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
