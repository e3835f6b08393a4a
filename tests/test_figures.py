"""jaxcr.figures: the drawn backbone is kinematics.forward, every figure builds with labelled
axes, and the CLI writes the expected, byte-identical files or fails with one line.

Speed (2 CPU cores): the function tests use a synthetic result folder (``write_results``,
the same columns and metadata layout as ``jaxcr.experiment``); one real but tiny
``python -m jaxcr.experiment configs/smoke.yaml`` run starts in the background when the
module starts and is rendered by the CLI test at the end.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from matplotlib.figure import Figure

from jaxcr import figures, kinematics, scenarios
from jaxcr.params import Options, Params
from jaxcr.robot import Robot

ROOT = Path(__file__).resolve().parents[1]
STATIC_FIGURES = {"fig09_fields", "fig10_workspace_planar", "fig11_workspace_spatial",
                  "table3", "outcomes"}
PAPER = {"with_posture": (0.978, 0.16029, 113.16), "without_posture": (0.726, 0.51197, 208.75)}


# ------------------------------------------------------------------------------ helpers


def _q_columns(n_segments: int = 4) -> list[str]:
    return [f"q_{s}{ax}" for s in range(1, n_segments + 1) for ax in "xy"]


def write_results(folder: Path, variants=("paper_best/with_posture", "without_posture"),
                  n_rounds: int = 8, max_steps: int = 40, traj_rounds=(0, 1), seed: int = 0,
                  clearance_column: str = "mean_min_clearance") -> Path:
    """A small synthetic result folder laid out like ``jaxcr.experiment``'s output.

    Outcomes are drawn from a seeded generator (every status and collision case occurs);
    trajectories move linearly from the spatial C0 to each round's final configuration.
    The summary is computed from the rows by eq. (37)-(39).
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    robot = Robot()
    c0 = np.array(scenarios.C0_SPATIAL)
    pos = rng.uniform([0.2, -0.2, 0.3], [0.4, 0.2, 0.4], (n_rounds, 3))
    angle = rng.uniform(math.pi / 6, math.pi / 3, n_rounds)
    qcols = _q_columns(robot.n_segments)
    rows, trajs = [], []
    for k, name in enumerate(variants):
        status = np.array(["success", "step_limit"] * (n_rounds // 2)
                          + ["success"] * (n_rounds % 2), dtype=object)
        status[-1] = "non_finite" if k == 0 else status[-1]
        success = status == "success"
        steps = np.where(success, rng.integers(5, max_steps, n_rounds), max_steps)
        steps[status == "non_finite"] = 3
        collided = np.zeros(n_rounds, bool)
        collided[np.flatnonzero(success)[:1]] = True
        q_final = np.clip(c0 + rng.normal(0, 0.4, (n_rounds, robot.n_q)), -robot.q_max, robot.q_max)
        env = rng.uniform(2.0, 4.0, n_rounds)
        clearance = np.where(collided, -0.01, rng.uniform(0.001, 0.05, n_rounds))
        df = pd.DataFrame({
            "variant": name, "round": np.arange(n_rounds), "seed": seed, "label": "",
            "target_x": pos[:, 0], "target_y": pos[:, 1], "target_z": pos[:, 2],
            "axis_angle": angle, "r_tar": 0.12, "success": success,
            "collision_free": success & ~collided, "status": status, "steps": steps,
            "axis_error": rng.uniform(0.05, 0.6, n_rounds),
            "final_gap": rng.uniform(0.1, 0.4, n_rounds),
            "min_clearance": clearance, "collided": collided,
            "hit_limit": rng.random(n_rounds) < 0.3, "max_dq": rng.uniform(0.001, 0.01, n_rounds),
            "enveloping_angle": env, "enclosed": env > math.pi,
            "plane_offset": rng.normal(0, 0.02, n_rounds),
        })
        for j, c in enumerate(qcols):
            df[c] = q_final[:, j]
        rows.append(df)
        for r in traj_rounds:
            n = int(steps[r]) + 1
            s = np.linspace(0.0, 1.0, n)[:, None]
            q = (1 - s) * c0 + s * q_final[r]
            t = pd.DataFrame({"variant": name, "round": r, "step": np.arange(n)})
            for j, c in enumerate(qcols):
                t[c] = q[:, j]
            t["status"] = ["running"] * (n - 1) + [status[r]]
            t["gap"] = np.linspace(0.8, 0.2, n)
            t["clearance"] = np.linspace(0.1, 0.01, n)
            for f in ("f_rot", "f_attp", "f_atto", "f_rep"):
                t[f] = rng.uniform(0, 2, n)
            trajs.append(t)
    runs = pd.concat(rows, ignore_index=True)
    meta = {
        "config": {"name": "synthetic", "seed": seed, "c0": list(c0),
                   "scenario": {"kind": "box", "r_tar": 0.12, "target_length": 0.5,
                                "box": {"x": [0.2, 0.4], "y": [-0.2, 0.2], "z": [0.3, 0.4]}}},
        "variants": [{"name": v, "robot": dataclasses.asdict(robot),
                      "options": dataclasses.asdict(Options(max_steps=max_steps)),
                      "params": dataclasses.asdict(Params(k_atto=2.0 if "with" in v else 0.0))}
                     for v in variants],
        "seed": seed,
    }

    def write(df, path):
        table = pa.Table.from_pandas(df, preserve_index=False)
        table = table.replace_schema_metadata(
            {**(table.schema.metadata or {}), b"jaxcr": json.dumps(meta).encode()})
        pq.write_table(table, path)

    write(runs, folder / "runs.parquet")
    if trajs:
        write(pd.concat(trajs, ignore_index=True), folder / "trajectories.parquet")
    summ = []
    for name in variants:
        d = runs[runs["variant"] == name]
        ok = d["success"].to_numpy()
        paper = PAPER.get(name.split("/")[-1], (np.nan,) * 3)
        summ.append({
            "variant": name, "rounds": len(d), "success_rate": ok.mean(),
            "collision_free_rate": d["collision_free"].mean(),
            "enclosed_success_rate": (ok & d["enclosed"].to_numpy()).mean(),
            "axis_error": d["axis_error"][ok].mean() if ok.any() else np.nan,
            "steps": d["steps"][ok].mean() if ok.any() else np.nan,
            clearance_column: d["min_clearance"].mean(),
            "paper_success_rate": paper[0], "paper_axis_error": paper[1],
            "paper_steps": paper[2],
        })
    pd.DataFrame(summ).to_csv(folder / "summary.csv", index=False)
    return folder


def _cli(*args, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "jaxcr.figures", *map(str, args)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _labelled(fig: Figure) -> None:
    """Every non-colorbar axes has x and y labels (and z for 3-D; a shared y axis may be
    labelled once). Rendering is covered by the CLI test."""
    axes = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert axes
    for ax in axes:
        siblings = ax.get_shared_y_axes().get_siblings(ax)
        ylabel = ax.get_ylabel() or any(a.get_ylabel() for a in siblings)
        assert ax.get_xlabel() and ylabel, ax.get_title()
        if hasattr(ax, "get_zlabel"):
            assert ax.get_zlabel()


# ------------------------------------------------------------------------------ fixtures


@pytest.fixture(scope="module")
def background(tmp_path_factory):
    """In the background, from the module's start: a tiny real ``jaxcr.experiment`` run of
    configs/smoke.yaml, then ``python -m jaxcr.figures`` on it. Without the experiment
    CLI, the figures CLI renders the synthetic folder instead.

    Yields ``(proc, results_dir, cli_out_dir, experiment_done_marker or None)``.
    """
    base = tmp_path_factory.mktemp("background")
    q = shlex.quote
    cli_out = base / "figures_cli"
    figures_cmd = f"{q(sys.executable)} -m jaxcr.figures {{res}} --out {q(str(cli_out))}"
    if (ROOT / "jaxcr" / "experiment.py").is_file() and (ROOT / "configs" / "smoke.yaml").is_file():
        res, marker = base / "smoke", base / "experiment.done"
        cmd = (f"{q(sys.executable)} -m jaxcr.experiment configs/smoke.yaml --out {q(str(res))} "
               "--quiet --set rounds=2 --set chunk_size=2 --set options.max_steps=40 "
               "--set 'trajectories.rounds=[0]' >/dev/null && "
               f"touch {q(str(marker))} && " + figures_cmd.format(res=q(str(res))))
    else:
        res, marker = write_results(base / "synthetic"), None
        cmd = figures_cmd.format(res=q(str(res)))
    proc = subprocess.Popen(["bash", "-c", cmd], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    yield proc, res, cli_out, marker
    if proc.poll() is None:  # e.g. a failed test or -k: stop bash and its children
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()


@pytest.fixture(autouse=True, scope="module")
def _start_background_early(background):
    """Start the background run before the first test of the module."""
    yield


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory) -> Path:
    return write_results(tmp_path_factory.mktemp("synthetic") / "results")


@pytest.fixture(scope="module")
def runs(synthetic) -> pd.DataFrame:
    return pd.read_parquet(synthetic / "runs.parquet")


# ------------------------------------------------------------------------------ geometry


def test_backbone_points_match_forward():
    robot = Robot()
    q = np.random.default_rng(1).uniform(-robot.q_max, robot.q_max, (3, robot.n_q))
    pts = figures.backbone_points(robot, q)
    n_j = robot.joints_per_segment
    assert pts.shape == (3, 1 + robot.n_segments * (n_j + 1), 3)
    for i in range(len(q)):
        kin = kinematics.forward(robot, jnp.asarray(q[i]))
        joints, ends = np.asarray(kin.joints), np.asarray(kin.segment_end_positions)
        for j, sl in enumerate(figures.segment_slices(robot)):
            want = np.concatenate([ends[j:j + 1], joints[j * n_j:(j + 1) * n_j], ends[j + 1:j + 2]])
            np.testing.assert_allclose(pts[i, sl], want, atol=1e-12)
        np.testing.assert_allclose(pts[i, -1], np.asarray(kin.end_position), atol=1e-12)
        np.testing.assert_allclose(figures.backbone_points(robot, q[i]), pts[i], atol=1e-12)
    # a long trajectory is evaluated in chunks: same points
    many = np.repeat(q, 100, axis=0)
    np.testing.assert_allclose(figures.backbone_points(robot, many)[::100], pts, atol=1e-12)


def test_motion_figure_draws_forward_kinematics(synthetic, runs):
    robot = Robot()
    traj = pd.read_parquet(synthetic / "trajectories.parquet")
    name = runs["variant"].iloc[0]
    t = traj[(traj["variant"] == name) & (traj["round"] == 0)]
    fig = figures.fig_motion(robot, t, figures.round_target(runs.iloc[0]), every=5, title="t")
    assert isinstance(fig, Figure)
    _labelled(fig)
    lines = {ln.get_gid(): ln for ax in fig.axes for ln in ax.get_lines() if ln.get_gid()}
    q = t[_q_columns()].to_numpy()
    n_j = robot.joints_per_segment
    checked = 0
    for tag, qi in (("c0", q[0]), ("final", q[-1]), ("step5", q[5])):
        kin = kinematics.forward(robot, jnp.asarray(qi))
        joints, ends = np.asarray(kin.joints), np.asarray(kin.segment_end_positions)
        for j in range(robot.n_segments):
            x, y, z = lines[f"backbone:{tag}:seg{j}"].get_data_3d()
            want = np.concatenate([ends[j:j + 1], joints[j * n_j:(j + 1) * n_j], ends[j + 1:j + 2]])
            np.testing.assert_allclose(np.stack([x, y, z], -1), want, atol=1e-12)
            checked += 1
    assert checked == 3 * robot.n_segments
    # equal scale and the fixed camera on both 3-D panels
    for ax in fig.axes:
        if hasattr(ax, "get_zlim"):
            spans = [np.ptp(lim) for lim in (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())]
            np.testing.assert_allclose(spans, spans[0], rtol=1e-9)
            assert (ax.elev, ax.azim) == (figures.VIEW["elev"], figures.VIEW["azim"])
    # joint-angle panel: 8 curves and the +-q_max limits
    ax_b = fig.axes[1]
    limits = [ln for ln in ax_b.get_lines() if np.allclose(np.abs(ln.get_ydata()), robot.q_max)]
    assert len(limits) == 2 and ax_b.get_ylabel() == "joint angle (rad)"


# ------------------------------------------------------------------------------ other figures


def test_fields_figure(runs):
    robot = Robot()
    fig = figures.fig_fields(robot, figures.round_target(runs.iloc[0]), Params(), Options())
    _labelled(fig)
    assert len([ax for ax in fig.axes if ax.get_label() != "<colorbar>"]) == 4
    grid = figures.field_grid(robot, figures.round_target(runs.iloc[0]), Params(), Options(),
                              extent=0.3, n=5)
    # the rotating field is tangential, the attraction points at O_tar, all in the plane
    rel = grid["points"] - grid["centre"]
    far = np.linalg.norm(rel, axis=1) > 0.2
    np.testing.assert_allclose(np.sum(grid["rot"] * rel, 1), 0, atol=1e-9)
    np.testing.assert_allclose(grid["rot"] @ grid["axis"], 0, atol=1e-9)
    assert np.all(np.sum(grid["attp"][far] * rel[far], 1) < 0)
    np.testing.assert_allclose(grid["sum"], grid["rot"] + grid["attp"] + grid["rep"])


@pytest.mark.parametrize("planar", [True, False])
def test_workspace_figure(planar):
    # default sizes: the compiled shapes are reused by make_all in the CLI test
    fig = figures.fig_workspace(Robot(), 0.12, planar=planar,
                                box=((0.2, 0.4), (-0.2, 0.2), (0.3, 0.4)))
    _labelled(fig)
    assert len(fig.axes) == (1 if planar else 4)


def test_table3_figure_and_intervals(synthetic, runs):
    summary = pd.read_csv(synthetic / "summary.csv")
    stats = figures.table3_stats(runs, summary)
    assert list(stats.index) == list(summary["variant"])
    for name, row in stats.iterrows():
        d = runs[runs["variant"] == name]
        ok = d["success"].to_numpy()
        assert row["success_rate"] == pytest.approx(ok.mean())
        assert row["success_rate_lo"] <= row["success_rate"] <= row["success_rate_hi"]
        assert row["axis_error"] == pytest.approx(d["axis_error"][ok].mean())
        half = 1.96 * d["steps"][ok].std(ddof=1) / math.sqrt(ok.sum())
        assert row["steps_ci"] == pytest.approx(half)
    # Wilson interval, textbook values (k = 0 of 16; 98 of 100)
    assert figures.wilson_interval(0, 16) == pytest.approx((0.0, 0.19361), abs=1e-5)
    assert figures.wilson_interval(98, 100) == pytest.approx((0.92999, 0.99450), abs=1e-5)
    fig = figures.fig_table3(runs, summary)
    _labelled(fig)
    # the paper's success rate is marked where the summary has it (the second variant)
    crosses = [c for c in fig.axes[0].collections if c.get_label() == "paper (Table 3)"]
    assert len(crosses) == 1
    np.testing.assert_allclose(crosses[0].get_offsets()[:, 0], [0.978, 0.726])


def test_outcomes_figure(runs):
    fig = figures.fig_outcomes(runs)
    _labelled(fig)
    assert len(fig.axes) == 4 * runs["variant"].nunique()
    cats = figures.outcome_category(runs)
    assert set(cats) == set(figures.OUTCOME_COLORS)


def test_save_is_deterministic(runs, tmp_path):
    paths = []
    for k in range(2):
        stem = tmp_path / f"t{k}" / "table3"
        paths.append(figures.save(figures.fig_table3(runs), stem, pdf=True))
    assert [p.name for p in paths[0]] == ["table3.png", "table3.pdf"]
    for a, b in zip(*paths):
        assert a.read_bytes() == b.read_bytes(), a.name
    dotted = figures.save(figures.fig_table3(runs), tmp_path / "fig_motion_k_0.5_r0")
    assert [p.name for p in dotted] == ["fig_motion_k_0.5_r0.png"]
    assert b"Software" not in paths[0][0].read_bytes()


def test_result_info_falls_back_to_defaults():
    info = figures.result_info({"variants": [{"name": "a", "robot": {"r_cr": 0.04, "bogus": 1}},
                                             "junk"], "config": None}, ["a", "b"])
    assert info.variants["a"][0].r_cr == 0.04
    assert info.variants["b"] == (Robot(), Options(), Params())
    assert info.c0 is None and info.scenario == {}
    assert (figures.safe_name("repulsion_distance=axis/with posture")
            == "repulsion_distance_axis_with_posture")


# ------------------------------------------------------------------------------ CLI


def test_cli_errors(tmp_path):
    missing = _cli(tmp_path / "nope")
    empty_dir = tmp_path / "empty"
    empty_dir.mkdir()
    empty = _cli(empty_dir)
    for proc in (missing, empty):
        out, err = proc.communicate(timeout=120)
        assert proc.returncode == 2
        assert err.startswith("error: ") and err.count("\n") == 1, err
        assert "Traceback" not in err and out == ""
    assert not (empty_dir / "figures").exists()


def _expected(folder: Path) -> set[str]:
    runs = pd.read_parquet(folder / "runs.parquet")
    names = set(STATIC_FIGURES)
    traj = folder / "trajectories.parquet"
    if traj.is_file():
        t = pd.read_parquet(traj)
        for v, d in t.groupby("variant"):
            if v in set(runs["variant"]):
                names |= {figures.motion_stem(v, r)
                          for r in sorted(d["round"].unique())[:figures.MAX_MOTION_ROUNDS]}
    return {n + ".png" for n in names}


def test_cli_renders_experiment_folder_deterministically(background, tmp_path):
    """The CLI (background process) and make_all (this process) on the same real result
    folder: the expected files (motion figures included), exit 0, byte-identical PNGs."""
    proc, folder, cli_out, marker = background
    deadline = time.monotonic() + 600
    while marker is not None and not marker.exists():
        if proc.poll() is not None:
            _, err = proc.communicate()
            pytest.fail(f"background experiment failed (exit {proc.returncode}): {err[-2000:]}")
        assert time.monotonic() < deadline, "background experiment timed out"
        time.sleep(0.2)
    paths = figures.make_all(folder, tmp_path / "inproc")
    out, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err[-2000:]
    expected = _expected(folder)
    assert any(n.startswith("fig_motion_") for n in expected)
    assert {p.name for p in cli_out.iterdir()} == expected
    assert {p.name for p in paths} == expected
    assert sorted(out.split()) == sorted(str(cli_out / n) for n in expected)
    for name in expected:
        assert (cli_out / name).read_bytes() == (tmp_path / "inproc" / name).read_bytes(), name


def test_motion_file_names():
    """Variant names with '/' or '=' become safe file names."""
    stem = figures.motion_stem
    assert stem("paper_best/with_posture", 3) == "fig_motion_paper_best_with_posture_r3"
    assert stem("target_axis=as_given/x y", 0) == "fig_motion_target_axis_as_given_x_y_r0"
    assert stem("k_atto=0.5", 1) == "fig_motion_k_atto_0.5_r1"
