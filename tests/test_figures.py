"""jaxcr.figures: the drawn backbone is kinematics.forward, every figure builds with labelled
axes, and the CLI writes the expected, byte-identical files or fails with one line.

Speed (2 CPU cores): the function tests use a synthetic result folder (``write_results``,
the same columns and metadata layout as ``jaxcr.experiment``); one real but tiny
``python -m jaxcr.experiment configs/smoke.yaml`` run starts in the background when the
module starts and is rendered by the CLI test at the end.
"""

from __future__ import annotations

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
import pytest
from matplotlib.figure import Figure

from jaxcr import figures, kinematics, results
from jaxcr.params import Options, Params
from jaxcr.robot import Robot

sys.path.insert(0, str(Path(__file__).resolve().parent))
from synthetic import write_results  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
STATIC_FIGURES = {"fig09_fields", "fig10_workspace_planar", "fig11_workspace_spatial",
                  "table3", "outcomes"}


# ------------------------------------------------------------------------------ helpers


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
def res(synthetic) -> results.Results:
    return results.load(synthetic)


@pytest.fixture(scope="module")
def runs(res) -> pd.DataFrame:
    return res.runs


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


def test_motion_figure_draws_forward_kinematics(res, runs):
    robot = Robot()
    traj = res.trajectories
    name = runs["variant"].iloc[0]
    t = traj[(traj["variant"] == name) & (traj["round"] == 0)]
    fig = figures.fig_motion(robot, t, res.target(runs.iloc[0]), every=5, title="t")
    assert isinstance(fig, Figure)
    _labelled(fig)
    lines = {ln.get_gid(): ln for ax in fig.axes for ln in ax.get_lines() if ln.get_gid()}
    q = t[results.q_columns(4)].to_numpy()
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
    # equal scale (the box's sides in proportion to the spans), the fixed camera, and a
    # frame on what the panel draws: the robot's lines and the target's axis
    for ax in fig.axes:
        if hasattr(ax, "get_zlim"):
            lims = np.array([ax.get_xlim(), ax.get_ylim(), ax.get_zlim()])
            spans = np.ptp(lims, axis=1)
            aspect = np.asarray(ax.get_box_aspect(), float)
            np.testing.assert_allclose(spans / aspect, spans[0] / aspect[0], rtol=1e-9)
            assert (ax.elev, ax.azim) == (figures.VIEW["elev"], figures.VIEW["azim"])
            drawn = np.concatenate([np.stack(ln.get_data_3d(), -1) for ln in ax.get_lines()])
            lo, hi = drawn.min(0), drawn.max(0)
            assert np.all(lims[:, 0] <= lo + 1e-9) and np.all(hi <= lims[:, 1] + 1e-9)
            # the drawing fills the box (before: a cube around everything, mostly empty)
            wide = spans > 0.25 * spans.max()  # the others are widened to keep some depth
            assert np.all((hi - lo)[wide] >= 0.75 * spans[wide]), (hi - lo, spans)
    # joint-angle panel: 8 curves and the +-q_max limits
    ax_b = fig.axes[1]
    limits = [ln for ln in ax_b.get_lines() if np.allclose(np.abs(ln.get_ydata()), robot.q_max)]
    assert len(limits) == 2 and ax_b.get_ylabel() == "joint angle (rad)"


# ------------------------------------------------------------------------------ other figures


def test_fields_figure(res, runs):
    robot = Robot()
    fig = figures.fig_fields(robot, res.target(runs.iloc[0]), Params(), Options())
    _labelled(fig)
    # every legend entry is drawn: P_end (beyond this view) is marked at the view's edge
    (label,) = [t for t in _legend_labels(fig) if "P_{end}" in t]
    assert "beyond the view, drawn at its edge" in label
    ax = fig.axes[0]
    (star,) = [ln for ln in ax.get_lines() if ln.get_marker() == "*"]
    u, v = star.get_xdata()[0], star.get_ydata()[0]
    assert max(abs(u), abs(v)) == pytest.approx(ax.get_xlim()[1])
    assert len([ax for ax in fig.axes if ax.get_label() != "<colorbar>"]) == 4
    grid = figures.field_grid(robot, res.target(runs.iloc[0]), Params(), Options(),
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


def test_table3_figure_marks_the_paper(res):
    fig = figures.fig_table3(res.summary(), title="synthetic: outcomes per variant")
    _labelled(fig)
    assert fig._suptitle.get_text().startswith("synthetic: outcomes per variant")
    # every value is marked, so a rate of 0 shows (the collision-free panel of Table 3)
    zero = res.summary().assign(collision_free_rate=0.0, collision_free_rate_lo=0.0,
                                collision_free_rate_hi=0.004)
    ticks = [ln for ln in figures.fig_table3(zero).axes[1].get_lines()
             if ln.get_gid() == "value:collision_free_rate"]
    assert len(ticks) == 1 and list(ticks[0].get_xdata()) == [0.0, 0.0]
    # the paper's success rates are marked where the config gives them
    crosses = [c for c in fig.axes[0].collections if c.get_label() == "paper (Table 3)"]
    assert len(crosses) == 1
    np.testing.assert_allclose(crosses[0].get_offsets()[:, 0], [0.978, 0.726])


def _scatter_colours(fig) -> set[tuple]:
    return {tuple(np.round(c.get_facecolor()[0], 3)) for ax in fig.axes for c in ax.collections}


def _legend_labels(fig) -> list[str]:
    return [t.get_text() for leg in fig.legends for t in leg.get_texts()]


def test_outcomes_figure(runs):
    fig = figures.fig_outcomes(runs, title="synthetic: outcomes")
    _labelled(fig)
    assert len(fig.axes) == 4 * runs["variant"].nunique()
    assert fig._suptitle.get_text() == "synthetic: outcomes"
    cats = figures.outcome_category(runs)
    present = [k for k in figures.outcome_classes(runs) if (cats == k).any()]
    assert {"non-finite", "step limit"} <= set(present)
    assert any(k.startswith("success, collided") for k in present)
    # the legend lists exactly the classes drawn (and the histogram kinds that occur)
    assert _legend_labels(fig) == present + ["histogram: successes", "histogram: failures"]
    assert len(_scatter_colours(fig)) == len(present)


def test_outcome_map_tells_apart_what_differs(runs):
    """Table 3 under paper_best: every round a collided success, some enclosed. The map
    still shows two classes; encircled rounds add a class."""
    table3 = runs.assign(success=True, status="success", collided=True, collision_free=False,
                         encircled=False)
    table3["enclosed"] = np.arange(len(table3)) % 3 == 0
    fig = figures.fig_outcomes(table3)
    assert _legend_labels(fig) == ["success, collided", "success, collided, enclosed",
                                   "histogram: successes"]
    assert len(_scatter_colours(fig)) == 2
    enc = table3.assign(collided=False, collision_free=True,
                        encircled=np.arange(len(table3)) % 2 == 0)
    cats = figures.outcome_category(enc)
    assert set(cats) == {"encircled", "success, collision-free",
                         "success, collision-free, enclosed"}
    assert (cats[enc["encircled"].to_numpy()] == "encircled").all()
    assert "encircled" in _legend_labels(figures.fig_outcomes(enc))


def test_save_is_deterministic(res, tmp_path):
    paths = []
    for k in range(2):
        stem = tmp_path / f"t{k}" / "table3"
        paths.append(figures.save(figures.fig_table3(res.summary()), stem, pdf=True))
    assert [p.name for p in paths[0]] == ["table3.png", "table3.pdf"]
    for a, b in zip(*paths):
        assert a.read_bytes() == b.read_bytes(), a.name
    dotted = figures.save(figures.fig_table3(res.summary()), tmp_path / "fig_motion_k_0.5_r0")
    assert [p.name for p in dotted] == ["fig_motion_k_0.5_r0.png"]
    assert b"Software" not in paths[0][0].read_bytes()


def test_safe_names():
    assert (figures.safe_name("repulsion_distance=axis/with posture")
            == "repulsion_distance_axis_with_posture")


# ------------------------------------------------------------------------------ CLI


def test_cli_errors(tmp_path, synthetic):
    missing = _cli(tmp_path / "nope")
    empty_dir = tmp_path / "empty"
    empty_dir.mkdir()
    empty = _cli(empty_dir)
    foreign = tmp_path / "foreign"  # a runs.parquet without jaxcr metadata
    foreign.mkdir()
    pd.read_parquet(synthetic / "runs.parquet").to_parquet(foreign / "runs.parquet")
    no_meta = _cli(foreign)
    for proc in (missing, empty, no_meta):
        out, err = proc.communicate(timeout=120)
        assert proc.returncode == 2
        assert err.startswith("error: ") and err.count("\n") == 1, err
        assert "Traceback" not in err and out == ""
    assert not (empty_dir / "figures").exists() and not (foreign / "figures").exists()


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
