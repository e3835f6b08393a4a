"""A robot of the user's own (issue 20): the ``robot:`` keys of a config and ``jaxcr.plan(...,
robot=...)`` -- each key reaching ``Resolved``, every bad value refused in one line naming
the field, the digests of configs that leave the keys out, the start configuration of a
robot of other than 4 segments, the CLI's exit status, one short plan with 5 segments."""

import math
import os
import subprocess
import sys
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

import jaxcr
from jaxcr import api, grasping, kinematics, results, scenarios
from jaxcr import config as cfg
from jaxcr import robot as robot_mod
from jaxcr.errors import ConfigError
from jaxcr.robot import Robot

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "configs" / "smoke.yaml"
#: the smoke config's digest, as tests/test_scene.py pins it (from before the robot keys)
SMOKE_DIGEST = "bc806514e98ca7607cb6ffe37dc042e48cbbccae510ced360cb0f27b2f11338f"
BASE = {"name": "robot", "rounds": 4, "scenario": {"kind": "box", "r_tar": 0.12}}
#: another link length set: 0.3 m segments, joints 0.1 m apart (the paper: 0.39, 0.13)
SHORT = [0.05, 0.1, 0.1, 0.05]


def resolved(robot=None, **top):
    data = {**BASE, **top}
    if robot is not None:
        data["robot"] = robot
    return cfg.resolve(cfg.validate_data(data))


def error_of(robot=None, **top) -> str:
    with pytest.raises(ConfigError) as info:
        resolved(robot, **top)
    return str(info.value)


# ------------------------------------------------------------------------------ accepted


@pytest.mark.parametrize("key, value, want", [
    ("link_lengths", SHORT, tuple(SHORT)),
    ("link_lengths", [0.05, 0.1, 0.1, 0.1, 0.05], (0.05, 0.1, 0.1, 0.1, 0.05)),  # 4 joints
    ("link_lengths", [0.1, 0.2, 0.1], (0.1, 0.2, 0.1)),  # 2 joints
    ("n_segments", 5, 5),
    ("key_points_per_segment", 12, 12),
    ("q_max", 1.2, 1.2),
    ("r_cr", 0.03, 0.03),
    ("cable_hole_radius", 0.02, 0.02),
    ("disk_spacing", 0.03, 0.03),
])
def test_each_robot_key_reaches_resolved(key, value, want):
    r = resolved({key: value})
    assert getattr(r.robot, key) == want
    assert all(getattr(v.robot, key) == want for v in r.variants)
    assert r.digest != resolved().digest  # a robot of its own: another run
    assert len(r.c0) == r.robot.n_q == 2 * r.robot.n_segments


def test_unset_robot_keys_keep_every_digest():
    """Configs that leave the new keys out keep their digests (the smoke digest is pinned
    from before the keys existed); an empty ``robot:`` is the same run as none."""
    assert cfg.load(SMOKE).digest == SMOKE_DIGEST
    assert resolved({}).digest == resolved().digest
    assert resolved({"q_max": 1.0}).digest == cfg.resolve(
        cfg.validate_data({**BASE, "robot": {"q_max": 1.0, "n_segments": None}})).digest
    assert cfg.load(SMOKE, ["robot.n_segments=4"]).digest != SMOKE_DIGEST  # set: recorded
    assert cfg.load(SMOKE, ["robot.n_segments=4"]).robot == cfg.load(SMOKE).robot


def test_a_robot_of_more_segments_gets_the_papers_c0_pattern():
    """Left unset, ``c0`` follows ``n_segments``: segment j bends as the paper's segment
    j mod 4 (``scenarios.default_c0``), so 4 segments give the paper's C0 exactly and the
    planar C0 stays planar."""
    assert scenarios.default_c0("box") == scenarios.C0_SPATIAL
    assert scenarios.default_c0("planar", 4) == scenarios.C0_PLANAR
    five = resolved({"n_segments": 5})
    assert five.c0 == scenarios.C0_SPATIAL + scenarios.C0_SPATIAL[:2]
    assert five.variants[0].c0 == five.c0 and five.variants[0].options.n_grasp == 3
    # 3 segments: eq. (23)'s least n_grasp = 2 needs joints that bend further than pi/3
    three = resolved({"n_segments": 3, "q_max": 1.2}, scenario={"kind": "box", "r_tar": 0.065})
    assert three.c0 == scenarios.C0_SPATIAL[:6] and three.variants[0].options.n_grasp == 2
    planar = cfg.resolve(cfg.validate_data({"scenario": {"kind": "planar", "r_tar": 0.12},
                                            "robot": {"n_segments": 6}}))
    assert len(planar.c0) == 12 and all(q == 0 for q in planar.c0[0::2])
    given_c0 = [0.1] * 10
    assert resolved({"n_segments": 5}, c0=given_c0).c0 == tuple(given_c0)
    assert not cfg.paper_applies(five.config, five.robot)[0]


def test_the_bounds_are_the_robots():
    """The bounds live in ``jaxcr.robot`` (the config only names the key); ``Robot``
    itself stays permissive for internal sub-robots but wants a hashable tuple and
    integers."""
    assert Robot().equally_spaced and Robot().joint_spacing == pytest.approx(0.13)
    assert Robot(link_lengths=(0.1, 0.1)).equally_spaced  # 1 joint: 0.2 m apart
    assert Robot(link_lengths=(0.1, 0.1)).joint_spacing == pytest.approx(0.2)
    assert not Robot(link_lengths=(0.05, 0.1, 0.07)).equally_spaced
    assert robot_mod.design_problem(Robot(), set()) is None
    assert robot_mod.bound_problem("q_max", math.pi / 2) is None
    assert robot_mod.bound_problem("q_max", math.pi / 2 + 1e-9).startswith("expected")
    with pytest.raises(TypeError, match="link_lengths: expected a tuple"):
        Robot(link_lengths=[0.065, 0.13, 0.13, 0.065])
    with pytest.raises(TypeError, match="n_segments: expected an integer"):
        Robot(n_segments=5.0)


# ------------------------------------------------------------------------------ refused


BAD = [  # (robot section, other top-level keys, the error's start, a fragment of it)
    ({"n_segments": 1}, {}, "robot.n_segments", "expected an integer in [3, 16]"),
    ({"n_segments": 2}, {}, "robot.n_segments", "at least one delivery segment"),
    ({"n_segments": 17}, {}, "robot.n_segments", "expected an integer in [3, 16]"),
    ({"n_segments": 3}, {}, "robot.n_segments",
     "expected at least n_grasp + 1 = 4 segments (eq. 23 gives n_grasp = 3"),
    ({"n_segments": 4.5}, {}, "robot.n_segments", "expected a valid integer"),
    ({"n_segments": True}, {}, "robot.n_segments", "expected a valid integer"),
    ({"link_lengths": [0.05]}, {}, "robot.link_lengths", "expected 2 to 9 lengths"),
    ({"link_lengths": [0.05] + [0.1] * 8 + [0.05]}, {}, "robot.link_lengths",
     "1 to 8 Hooke joints per segment"),
    ({"link_lengths": [20.0, 40.0, 40.0, 20.0]}, {}, "robot.link_lengths",
     "expected every length in [0.001, 10] m"),
    ({"link_lengths": [0.0005, 0.001, 0.001, 0.0005]}, {}, "robot.link_lengths",
     "expected every length in [0.001, 10] m"),
    ({"link_lengths": [0.05, -0.1, 0.1, 0.05]}, {}, "robot.link_lengths",
     "expected every length"),
    ({"link_lengths": "long"}, {}, "robot.link_lengths", "expected a valid list"),
    ({"link_lengths": [0.05, 0.1, 0.12, 0.05]}, {}, "robot.link_lengths",
     "expected equally spaced joints"),
    ({"link_lengths": [0.06, 0.1, 0.1, 0.04]}, {}, "robot.link_lengths",
     "expected equally spaced joints"),
    ({"link_lengths": [0.02, 0.04, 0.04, 0.02]}, {}, "robot.link_lengths",
     "expected every link at least r_cr = 0.035 m long"),
    ({"link_lengths": [0.005, 0.01, 0.01, 0.005], "r_cr": 0.004, "cable_hole_radius": 0.003},
     {}, "robot.link_lengths", "expected a joint spacing 2 h0 of at least disk_spacing"),
    ({"r_cr": 0.1}, {}, "robot.r_cr", "expected at most the shortest link, 0.065 m"),
    ({"r_cr": 0.02}, {}, "robot.r_cr", "expected at least cable_hole_radius = 0.025 m"),
    ({"r_cr": 0.0}, {}, "robot.r_cr", "expected a length in [0.0001, 10] m"),
    ({"r_cr": float("nan")}, {}, "robot.r_cr", "expected a finite number"),
    ({"cable_hole_radius": 0.05}, {}, "robot.cable_hole_radius", "expected at most r_cr"),
    ({"cable_hole_radius": -0.01}, {}, "robot.cable_hole_radius", "expected a length in"),
    ({"disk_spacing": 0.2}, {}, "robot.disk_spacing",
     "expected at most the joint spacing 2 h0 = 0.13 m"),
    ({"disk_spacing": 1e-6}, {}, "robot.disk_spacing", "expected a length in [0.0001, 10] m"),
    ({"q_max": 2.0}, {}, "robot.q_max", "expected a joint limit in (0, pi/2] rad"),
    ({"q_max": 0.0}, {}, "robot.q_max", "expected a joint limit in (0, pi/2] rad"),
    ({"q_max": -0.5}, {}, "robot.q_max", "expected a joint limit in (0, pi/2] rad"),
    ({"key_points_per_segment": 0}, {}, "robot.key_points_per_segment",
     "expected an integer in [1, 300]"),
    ({"key_points_per_segment": 301}, {}, "robot.key_points_per_segment",
     "expected an integer in [1, 300]"),
    ({"n_grasp": 3}, {}, "robot.n_grasp", "unknown key"),
    ({"n_segments": 5}, {"c0": [0.05] * 8}, "c0", "expected 10 joint angles (2 per segment)"),
    ({"n_segments": 5}, {"variants": [{"name": "a", "c0": [0.05] * 8}]}, "variants.0.c0",
     "expected 10 joint angles"),
    ({}, {"variants": [{"name": "a", "robot": {"n_segments": 5}}]}, "variants.0.robot",
     "unknown key"),
]


@pytest.mark.parametrize("robot, top, path, fragment", BAD,
                         ids=[f"{p}-{i}" for i, (_, _, p, _) in enumerate(BAD)])
def test_every_bad_robot_value_is_one_line_naming_the_field(robot, top, path, fragment):
    text = error_of(robot, **top)
    assert "\n" not in text
    assert text.startswith(f"{path}:"), text
    assert fragment in text, text


def test_the_api_takes_the_robot_keys_and_their_errors():
    """``jaxcr.plan(robot=...)`` resolves as the config does (tuples and arrays for
    ``link_lengths``); a bad value is the config's one line, before anything compiles."""
    def variant(robot):
        return api._resolve(1, r_tar=0.12, target_length=0.5, preset="paper_best",
                            options=None, params=None, robot=robot, c0=None,
                            precision="float64", name="x")[0]

    v = variant({"n_segments": np.int64(5), "link_lengths": np.array(SHORT)})
    assert v.robot.n_segments == 5 and v.robot.link_lengths == tuple(SHORT)
    assert variant({"link_lengths": tuple(SHORT)}).robot.link_lengths == tuple(SHORT)
    assert len(v.c0) == 10
    with pytest.raises(ConfigError, match=r"^robot\.link_lengths: expected equally spaced"):
        jaxcr.plan(centre=(0.3, 0.05, 0.35), axis_angle=0.8, preset="paper_best",
                   robot={"link_lengths": [0.05, 0.1, 0.2, 0.05]})
    with pytest.raises(ConfigError, match=r"^robot\.n_segments: expected at least n_grasp"):
        jaxcr.plan(centre=(0.3, 0.05, 0.35), axis_angle=0.8, robot={"n_segments": 3})
    with pytest.raises(ConfigError, match=r"^c0: expected 10 joint angles"):
        jaxcr.plan(centre=(0.3, 0.05, 0.35), axis_angle=0.8, robot={"n_segments": 5},
                   c0=scenarios.C0_SPATIAL)
    with pytest.raises(ConfigError, match=r"^robot: expected a mapping"):
        jaxcr.plan(centre=(0.3, 0.05, 0.35), axis_angle=0.8, robot=[5])


def test_the_cli_exits_2_on_a_bad_robot_and_creates_no_folder(tmp_path):
    out = tmp_path / "out"
    env = {**os.environ, "JAX_PLATFORMS": "cpu"}
    proc = subprocess.run([sys.executable, "-m", "jaxcr.experiment", str(SMOKE), "--set",
                           "robot.n_segments=1", "--out", str(out)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: robot.n_segments: expected an "
                                                   "integer in [3, 16]"), proc.stderr
    assert not out.exists() and list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------------------ kinematics


@settings(max_examples=15, deadline=None)
@given(h=st.floats(robot_mod.MIN_LINK_LENGTH, 1.0), joints=st.integers(1, 4),
       n_segments=st.integers(robot_mod.MIN_SEGMENTS, 8), where=st.floats(0.01, 0.9))
@example(h=robot_mod.MIN_LINK_LENGTH, joints=robot_mod.MAX_JOINTS_PER_SEGMENT,
         n_segments=robot_mod.MAX_SEGMENTS, where=0.5)  # the largest robot a config may ask
@example(h=robot_mod.MAX_LINK_LENGTH / 2, joints=1, n_segments=4, where=0.5)  # the longest
def test_straight_arm_of_any_valid_robot_ends_at_its_full_length(h, joints, n_segments, where):
    """For any valid link lengths and segment count, the resolved robot at q = 0 is
    straight up the z axis: its end at height ``n_segments * sum(link_lengths)``.
    (Random draws up to 8 segments of 4 joints: forward kinematics runs op by op here,
    slow for the largest robots, which the examples cover.)"""
    lengths = [h] + [2 * h] * (joints - 1) + [h]
    section = {"link_lengths": lengths, "n_segments": n_segments, "r_cr": h / 2,
               "cable_hole_radius": h / 4, "disk_spacing": h}
    sized = Robot(link_lengths=tuple(lengths), n_segments=n_segments, r_cr=h / 2)
    lo, hi = grasping.r_tar_range(sized)
    lo = max(lo, 0.0)
    r_tar = lo + where * (hi - lo)
    try:
        r = resolved(section, scenario={"kind": "box", "r_tar": r_tar})
    except ConfigError as exc:  # too few segments for this radius (eq. 23)
        assume(not str(exc).startswith(("robot.n_segments", "scenario.r_tar")))
        raise
    robot = r.variants[0].robot
    assert robot.link_lengths == tuple(lengths) and robot.n_segments == n_segments
    kin = kinematics.forward(robot, jnp.zeros(robot.n_q))
    end = np.asarray(kin.end_position)
    np.testing.assert_allclose(end[:2], 0.0, atol=1e-12 * n_segments)
    assert end[2] == pytest.approx(n_segments * sum(lengths), rel=1e-12)
    assert np.asarray(kin.joints).shape == (n_segments * joints, 3)


# ------------------------------------------------------------------------------ a plan


def test_a_five_segment_robot_plans_with_its_own_columns():
    """One short plan (paper_best, 30 steps) of a 5-segment robot with shorter links
    (``SHORT``, 0.3 m segments): finite, with ``q_1x .. q_5y``."""
    robot = {"n_segments": 5, "link_lengths": SHORT}
    p = jaxcr.plan(centre=(0.30, 0.05, 0.35), axis_angle=0.8, preset="paper_best",
                   options={"max_steps": 30}, robot=robot)
    assert p.robot.n_segments == 5 and p.robot.link_lengths == tuple(SHORT)
    assert p.options.n_grasp == grasping.n_grasp(p.robot, 0.12) == 3
    cols = results.q_columns(5)
    assert cols[0] == "q_1x" and cols[-1] == "q_5y"
    assert [c for c in p.runs.columns if c.startswith("q_")] == cols
    assert list(p.runs.columns) == [c.name for c in results.run_columns(5)]
    assert p.runs["status"].iloc[0] in ("success", "step_limit")
    q = p.runs[cols].to_numpy(float)
    assert np.isfinite(q).all() and np.abs(q).max() <= p.robot.q_max + 1e-12
    assert np.abs(q - np.asarray(p.c0)).max() > 0  # it moved
    assert len(p.c0) == 10
    for col in ("steps", "axis_error", "final_gap", "enveloping_angle", "min_clearance",
                "swept_clearance", "self_clearance"):
        assert math.isfinite(float(p.runs[col].iloc[0])), col
