"""One plan step by step as CSV or JSON (``jaxcr.export``, ``jaxcr export``,
``Plans.export``): every geometric column is the kinematics' value for the recorded q,
CSV and JSON hold the same rows, and a bad round, variant or output is one line, exit 2.

The result folder is ``configs/smoke.yaml`` cut to 4 rounds of 30 steps (rounds 0 and 1
recorded, as smoke.yaml does); the API's rollout plans the same targets in 4 lanes.
"""

from __future__ import annotations

import functools
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import jax
import numpy as np
import pandas as pd
import pytest

import jaxcr
from jaxcr import export, kinematics, results
from jaxcr import main as jaxcr_main
from jaxcr.errors import ConfigError
from jaxcr.robot import Robot

ROOT = Path(__file__).resolve().parents[1]
Q = results.q_columns(4)


@pytest.fixture(scope="module")
def env():
    base = {k: v for k, v in os.environ.items() if k != "JAXCR_TEST_CHUNK_DELAY"}
    return {**base, "JAX_PLATFORMS": "cpu", "PYTHONPATH": str(ROOT)}


@pytest.fixture(scope="module")
def folder(tmp_path_factory, env) -> Path:
    out = tmp_path_factory.mktemp("export") / "smoke"
    res = subprocess.run([sys.executable, "-m", "jaxcr.main", "run", "smoke", "--set",
                          "rounds=4", "--set", "options.max_steps=30", "--out", str(out),
                          "--quiet"], cwd=out.parent, env=env, capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    return out


@functools.partial(jax.jit, static_argnums=0)
def _kinematics(robot: Robot, q: np.ndarray):
    """The oracle: ``kinematics.forward`` and ``cable_lengths`` (T, 12, 3: per joint)."""
    return kinematics.forward(robot, q), kinematics.cable_lengths(robot, q)


def _check_geometry(robot: Robot, rows: pd.DataFrame, steps: pd.DataFrame) -> None:
    """Every computed column against the kinematics (float64, the test session's) of the
    recorded q; the cables also against the planner's own record."""
    np.testing.assert_array_equal(rows["step"], steps["step"])
    np.testing.assert_array_equal(rows[Q], steps[Q])
    q = steps[Q].to_numpy()
    kin, cables = _kinematics(robot, q)
    end = np.asarray(kin.end_position)
    np.testing.assert_allclose(rows[["end_x", "end_y", "end_z"]], end, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rows[["seg_4_end_x", "seg_4_end_y", "seg_4_end_z"]], end,
                               rtol=0, atol=1e-12)  # the backbone's last point is P_end
    joints = np.asarray(kin.joints)
    for n in range(12):
        s, i = divmod(n, 3)
        cols = [f"joint_{s + 1}_{i + 1}_{a}" for a in "xyz"]
        np.testing.assert_allclose(rows[cols], joints[:, n], rtol=0, atol=1e-12)
    for s in range(4):
        cols = [f"seg_{s + 1}_end_{a}" for a in "xyz"]
        np.testing.assert_allclose(rows[cols], np.asarray(kin.segment_ends)[:, s, :3, 3],
                                   rtol=0, atol=1e-12)
    rot = np.asarray(kin.end)[:, :3, :3]
    matrix = rows[[f"end_r{r}{c}" for r in (1, 2, 3) for c in (1, 2, 3)]].to_numpy()
    np.testing.assert_allclose(matrix.reshape(-1, 3, 3), rot, rtol=0, atol=1e-12)
    quat = rows[["end_qw", "end_qx", "end_qy", "end_qz"]].to_numpy()
    np.testing.assert_allclose(_matrix(quat), rot, rtol=0, atol=1e-12)
    for s in range(4):  # eq. (4)-(6): every joint of a segment has the same three lengths
        for k in range(3):
            col = f"cable_{s + 1}_{k + 1}"
            for j in range(3):
                np.testing.assert_allclose(rows[col], cables[:, 3 * s + j, k], rtol=0,
                                           atol=1e-14)
            np.testing.assert_allclose(rows[col], steps[col], rtol=0, atol=1e-12)


def _matrix(quat: np.ndarray) -> np.ndarray:
    w, x, y, z = quat.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def _read_json_rows(path: Path) -> tuple[dict, pd.DataFrame]:
    doc = json.loads(path.read_text())
    return doc, pd.DataFrame(doc["rows"], columns=doc["columns"])


# ------------------------------------------------------------------------------ the builder


def test_quaternions_are_unit_scalar_first_and_match_the_matrix():
    rng = np.random.default_rng(0)
    axes = rng.normal(size=(64, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = rng.uniform(0, np.pi, 64)
    angles[:4] = [0.0, np.pi, np.pi - 1e-9, 1e-9]  # the branches of Shepperd's method
    k = np.zeros((64, 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -axes[:, 2], axes[:, 1], -axes[:, 0]
    k -= np.transpose(k, (0, 2, 1))
    rot = (np.eye(3) + np.sin(angles)[:, None, None] * k
           + (1 - np.cos(angles))[:, None, None] * k @ k)  # Rodrigues
    quat = export.quaternion(rot)
    np.testing.assert_allclose(np.linalg.norm(quat, axis=1), 1.0, atol=1e-14)
    assert (quat[:, 0] >= 0).all()
    np.testing.assert_allclose(_matrix(quat), rot, atol=1e-12)
    np.testing.assert_allclose(export.quaternion(np.eye(3)), [1.0, 0, 0, 0])
    half = math.sqrt(0.5)
    rz = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])  # 90 degrees about z
    np.testing.assert_allclose(export.quaternion(rz), [half, 0, 0, half], atol=1e-15)


def test_points_are_named_base_to_tip_for_any_robot():
    robot = Robot(link_lengths=(0.05, 0.1, 0.05), n_segments=3)  # two joints a segment
    assert export.point_names(robot) == ["joint_1_1", "joint_1_2", "seg_1_end", "joint_2_1",
                                         "joint_2_2", "seg_2_end", "joint_3_1", "joint_3_2",
                                         "seg_3_end"]
    q = np.linspace(-0.3, 0.3, 12).reshape(2, 6)
    steps = pd.DataFrame({"step": [0, 1], **{c: q[:, k] for k, c in
                                             enumerate(results.q_columns(3))}})
    rows = export.table(robot, steps)
    kin, _ = _kinematics(robot, q)
    np.testing.assert_allclose(rows[["seg_3_end_x", "seg_3_end_y", "seg_3_end_z"]],
                               np.asarray(kin.end_position), atol=1e-12)
    assert [c for c in rows.columns if c.startswith("cable_")] == \
        [f"cable_{s}_{k}" for s in (1, 2, 3) for k in (1, 2, 3)]


# ------------------------------------------------------------------------------ a result folder


@pytest.mark.slow
def test_the_cli_export_is_the_kinematics_of_the_recorded_plan(folder, tmp_path, capsys):
    res = results.load(folder)
    csv, js = tmp_path / "plan.csv", tmp_path / "plan.json"
    assert jaxcr_main.main(["export", str(folder), "--round", "1", "--out", str(csv)]) == 0
    assert capsys.readouterr().out.startswith(f"{csv}: with_posture, round 1: ")
    assert jaxcr_main.main(["export", str(folder), "--round", "1", "--variant",
                            "with_posture", "--out", str(js)]) == 0
    steps = res.trajectories[(res.trajectories["variant"] == "with_posture")
                             & (res.trajectories["round"] == 1)].reset_index(drop=True)
    from_csv = pd.read_csv(csv)
    doc, from_json = _read_json_rows(js)
    _check_geometry(res.robot, from_csv, steps)
    pd.testing.assert_frame_equal(from_csv, from_json, check_exact=True)  # CSV == JSON
    assert list(from_csv["time"]) == list(steps["time"])
    assert from_csv["status"].iloc[-1] == steps["status"].iloc[-1]
    run = res.runs[(res.runs["variant"] == "with_posture") & (res.runs["round"] == 1)].iloc[0]
    assert doc["format"] == export.FORMAT and (doc["variant"], doc["round"]) == ("with_posture", 1)
    assert doc["status"] == run["status"] and doc["steps"] == run["steps"] == len(steps) - 1
    assert doc["robot"]["n_segments"] == 4 and doc["robot"]["link_lengths"] == [0.065, 0.13,
                                                                                0.13, 0.065]
    assert doc["units"]["length"] == "m" and doc["units"]["angle"] == "rad"
    assert doc["target"]["centre"] == [run["target_x"], run["target_y"], run["target_z"]]
    assert doc["target"]["radius"] == run["r_tar"] == 0.12
    assert doc["target"]["axis_angle"] == run["axis_angle"]
    assert doc["points"] == export.point_names(res.robot)
    # the other variant's plan of the same round is another table
    other = tmp_path / "other.csv"
    assert jaxcr_main.main(["export", str(folder), "--round", "1", "--variant",
                            "without_posture", "--out", str(other)]) == 0
    assert not pd.read_csv(other)[Q].equals(from_csv[Q])


def _no_trajectories(folder: Path, tmp: Path) -> Path:
    bare = tmp / "bare"
    bare.mkdir()
    shutil.copy(folder / results.RUNS, bare / results.RUNS)
    return bare


@pytest.mark.slow
@pytest.mark.parametrize("args, part", [
    (["--round", "7"], "error: --round: round 7 was not recorded; recorded rounds: 0, 1"),
    (["--round", "0", "--variant", "with_postur"],
     "error: --variant: unknown variant 'with_postur'; did you mean 'with_posture'?"),
    (["--round", "0", "--out", "plan.txt"], "error: --out: expected a .csv or .json file"),
    (["--round", "x"], "error: argument --round: invalid int value: 'x'"),
    (["--round", "0", "--out", "/proc/jaxcr_test/plan.csv"],
     "error: --out: cannot write /proc/jaxcr_test/plan.csv"),
    ("bare", "has no trajectories.parquet"),
    ("missing", "error: RESULTS_DIR:"),
])
def test_a_bad_round_variant_or_output_is_one_line_and_exit_2(folder, tmp_path, args, part,
                                                              capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    where = str(folder)
    if args == "bare":
        where, args = str(_no_trajectories(folder, tmp_path)), ["--round", "0"]
    elif args == "missing":
        where, args = str(tmp_path / "nothing"), ["--round", "0"]
    if "--out" not in args:
        args = [*args, "--out", "plan.csv"]
    assert jaxcr_main.main(["export", where, *args]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and part in lines[0], captured.err
    assert captured.out == "" and not (tmp_path / "plan.csv").exists()


@pytest.mark.slow
def test_the_console_dispatch_reports_the_same_line(folder, tmp_path, env):
    res = subprocess.run([sys.executable, "-m", "jaxcr.main", "export", str(folder),
                          "--round", "3", "--out", "x.json"], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 2 and res.stdout == ""
    assert res.stderr.strip() == ("error: --round: round 3 was not recorded; recorded "
                                  "rounds: 0, 1")


# ------------------------------------------------------------------------------ the API


@pytest.mark.slow
def test_plans_export_matches_the_rollout(folder, tmp_path):
    """``jaxcr.rollout`` of the folder's 4 targets (paper_best, 30 steps, the posture field
    on): each lane's export is its trajectory's kinematics; CSV and JSON agree."""
    res = results.load(folder)
    runs = res.runs[res.runs["variant"] == "with_posture"]
    r = jaxcr.rollout(runs[["target_x", "target_y", "target_z"]].to_numpy(),
                      runs["axis_angle"].to_numpy(), preset="paper_best",
                      options={"max_steps": 30}, c0=res.c0, name="with_posture")
    for lane in (0, 3):
        csv = r.export(tmp_path / f"lane{lane}.csv", lane=lane)
        js = r.export(tmp_path / f"lane{lane}.data", lane=lane, format="json")
        from_csv = pd.read_csv(csv)
        doc, from_json = _read_json_rows(js)
        _check_geometry(r.robot, from_csv, r.trajectory(lane))
        pd.testing.assert_frame_equal(from_csv, from_json, check_exact=True)
        assert doc["round"] == lane and doc["status"] == r.runs["status"].iloc[lane]
        np.testing.assert_allclose(doc["target"]["axis"], r.target(lane).axis)
    with pytest.raises(ConfigError, match=r"^lane: expected 0 \.\. 3, got 4"):
        r.export(tmp_path / "x.csv", lane=4)
    with pytest.raises(ConfigError, match=r"^path: expected a \.csv or \.json"):
        r.export(tmp_path / "x.parquet")
    plan = jaxcr.Plans(r.runs, None, r.robot, r.options, r.params, r.c0, r.targets,
                       r.precision)  # what jaxcr.plan returns: no trajectories
    with pytest.raises(ValueError, match="no trajectories; use jaxcr.rollout"):
        plan.export(tmp_path / "x.csv")
