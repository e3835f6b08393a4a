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
from jaxcr.aggregate import wilson_interval
from jaxcr.figures import tumbling
from jaxcr.figures.animation import plan_frames
from jaxcr.params import Options, Params
from jaxcr.robot import Robot

sys.path.insert(0, str(Path(__file__).resolve().parent))
from synthetic import write_results  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
STATIC_FIGURES = {"fig09_fields", "fig10_workspace_planar", "fig11_workspace_spatial",
                  "summary", "outcomes"}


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


# ------------------------------------------------------------------------------ moving target


def _sweep_runs(rates=(0.0, 2.0, 5.0), drifts=(0.0,), families=("paper_best_", "")) -> pd.DataFrame:
    """Runs of a rate (or drift) sweep: variants ``<family>rate_<r>``, a different round
    count per point, held and times drawn from a seeded generator (some never encircle)."""
    rng = np.random.default_rng(7)
    rows = []
    for fam in families:
        for i, r in enumerate(rates):
            for j, v in enumerate(drifts):
                n = 9 + 4 * i + j
                held = rng.random(n) < 0.8 - 0.1 * i
                t = np.where(rng.random(n) < 0.7, rng.uniform(1.0, 6.0, n), np.nan)
                name = f"{fam}rate_{r:g}" + (f"_drift_{v:g}" if len(drifts) > 1 else "")
                rows.append(pd.DataFrame({
                    "variant": name, "round": np.arange(n), "tumble_rate": r,
                    "drift_speed": v, "held": held, "time_to_encircle": t}))
    return pd.concat(rows, ignore_index=True)


def _by_gid(ax, kind: str) -> dict:
    return {a.get_gid().split(":", 1)[1]: a for a in (*ax.lines, *ax.collections)
            if str(a.get_gid()).startswith(kind + ":")}


def test_tumbling_figure_draws_rates_and_wilson_intervals():
    runs = _sweep_runs()
    assert [tumbling.family(v) for v in ("paper_best_rate_2", "rate_5", "paper_best/rate_0.5",
                                         "with_posture", "enveloping_rate_2_drift_0.01",
                                         "drift_2mm", "lookahead_0.5")] == [
        "paper_best", tumbling.ALL_VARIANTS, "paper_best", "with_posture", "enveloping",
        tumbling.ALL_VARIANTS, "lookahead_0.5"]
    fig = figures.fig_tumbling(runs, title="sweep")
    assert isinstance(fig, Figure)
    _labelled(fig)
    ax_a, ax_b = fig.axes
    assert ax_a.get_xlabel() == ax_b.get_xlabel() == "tumble rate $\\omega_p$ (deg/s)"
    assert "stop test held" in ax_b.get_title()
    held, ci = _by_gid(ax_a, "held"), _by_gid(ax_a, "held_ci")
    times, iqr = _by_gid(ax_b, "time"), _by_gid(ax_b, "time_iqr")
    assert set(held) == set(ci) == set(times) == set(iqr) == {"paper_best", tumbling.ALL_VARIANTS}
    fam = runs["variant"].map(tumbling.family)
    for f in held:
        d = runs[fam == f]
        by_rate = d.groupby("tumble_rate")
        np.testing.assert_array_equal(held[f].get_xdata(), [0.0, 2.0, 5.0])
        np.testing.assert_allclose(held[f].get_ydata(), by_rate["held"].mean().to_numpy())
        want = [wilson_interval(int(g["held"].sum()), len(g)) for _, g in by_rate]
        segs = np.array(ci[f].get_segments())  # (points, 2 ends, xy)
        np.testing.assert_allclose(segs[:, :, 0], [[0, 0], [2, 2], [5, 5]])
        np.testing.assert_allclose(segs[:, :, 1], want, rtol=1e-12)
        finite = by_rate["time_to_encircle"]
        np.testing.assert_allclose(times[f].get_ydata(), finite.median().to_numpy())
        q = np.array([[np.nanpercentile(g["time_to_encircle"], p) for p in (25, 75)]
                      for _, g in by_rate])
        np.testing.assert_allclose(np.array(iqr[f].get_segments())[:, :, 1], q)
    # a point where no round encircled is left out of (b), kept in (a)
    none = runs.assign(time_to_encircle=np.where(runs["tumble_rate"] == 5.0, np.nan,
                                                  runs["time_to_encircle"]))
    fig = figures.fig_tumbling(none)
    for f, line in _by_gid(fig.axes[1], "time").items():
        np.testing.assert_array_equal(line.get_xdata(), [0.0, 2.0])
    assert all(len(ln.get_xdata()) == 3 for ln in _by_gid(fig.axes[0], "held").values())


def test_tumbling_figure_switches_to_drift_speed():
    drifting = _sweep_runs(rates=(2.0,), drifts=(0.0, 0.01, 0.02), families=("enveloping_",))
    assert tumbling.sweep_column(drifting) == "drift_speed"
    fig = figures.fig_tumbling(drifting)
    _labelled(fig)
    assert fig.axes[0].get_xlabel() == "drift speed (m/s)"
    (line,) = _by_gid(fig.axes[0], "held").values()  # one family: enveloping
    assert line.get_xdata().tolist() == [0.0, 0.01, 0.02]
    np.testing.assert_allclose(line.get_ydata(),
                               drifting.groupby("drift_speed")["held"].mean().to_numpy())
    # both varying: the tumble rate; neither: nothing to sweep (make_all skips the figure)
    both = _sweep_runs(drifts=(0.0, 0.01))
    assert tumbling.sweep_column(both) == "tumble_rate"
    assert tumbling.sweep_varies(both) and tumbling.sweep_varies(drifting)
    static = _sweep_runs(rates=(0.0,))
    assert not tumbling.sweep_varies(static)
    assert not tumbling.sweep_varies(both.drop(columns=["tumble_rate", "drift_speed"]))
    # a rate drawn from a range per round: binned into at most MAX_POINTS points
    ranged = _sweep_runs(rates=(1.0,), families=("",))
    ranged = pd.concat([ranged] * 10, ignore_index=True)
    ranged["tumble_rate"] = np.linspace(0.0, 10.0, len(ranged))
    (line,) = _by_gid(figures.fig_tumbling(ranged).axes[0], "held").values()
    assert len(line.get_xdata()) == tumbling.MAX_POINTS
    assert np.all(np.diff(line.get_xdata()) > 0)


def _moving(traj: pd.DataFrame) -> pd.DataFrame:
    """One plan's trajectory rows with the target drifting in x and its axis turning."""
    s = traj["step"].to_numpy(dtype=float)
    angle = 0.05 * s
    return traj.assign(target_x=traj["target_x"] + 0.004 * s, axis_x=np.sin(angle),
                       axis_y=np.cos(angle), axis_z=0.0)


def _axis_mid(ax, gid: str) -> np.ndarray:
    (line,) = [ln for ln in ax.get_lines() if ln.get_gid() == gid]
    return np.stack(line.get_data_3d(), -1).mean(0)


def test_animation_draws_the_moving_target_where_it_is(res, runs, tmp_path):
    robot = Robot()
    traj = res.trajectories
    name = runs["variant"].iloc[0]
    t = traj[(traj["variant"] == name) & (traj["round"] == 0)].sort_values("step")
    target = res.target(runs.iloc[0])
    moving = _moving(t)
    frames = plan_frames(robot, moving, target, title="m", max_frames=4)
    ax = frames.fig.axes[0]
    centres = []
    for k in (0, frames.n - 1):
        frames.update(k)
        row = moving[moving["step"] == frames.steps[k]].iloc[0]
        centres.append(_axis_mid(ax, "anim:target:axis"))
        np.testing.assert_allclose(centres[-1], row[["target_x", "target_y", "target_z"]]
                                   .to_numpy(dtype=float), atol=1e-12)
        assert f"t = {row['time']:.2f} s" in ax.get_title()
        # one target drawn per frame (the previous one removed)
        assert len([c for c in ax.collections if str(c.get_gid()).startswith("anim:target:")]) == 2
    assert np.linalg.norm(centres[1] - centres[0]) > 1e-3
    # a hovering target (constant pose columns) stays the runs row's
    still = plan_frames(robot, t, target, max_frames=4)
    still.update(still.n - 1)
    np.testing.assert_allclose(_axis_mid(still.fig.axes[0], "anim:target:axis"),
                               np.asarray(target.centre), atol=1e-12)
    gif = figures.animate_plan(robot, moving, target, tmp_path / "m.gif", max_frames=3)
    assert gif.read_bytes()[:6] == b"GIF89a"
    # fig_motion: the start pose in (a) with the axis per drawn step, the final pose in (c)
    fig = figures.fig_motion(robot, moving, target, every=5)
    first, last = moving.iloc[0], moving.iloc[-1]
    xyz = ["target_x", "target_y", "target_z"]
    np.testing.assert_allclose(_axis_mid(fig.axes[0], "target:a:axis"),
                               first[xyz].to_numpy(dtype=float), atol=1e-12)
    np.testing.assert_allclose(_axis_mid(fig.axes[2], "target:c:axis"),
                               last[xyz].to_numpy(dtype=float), atol=1e-12)
    np.testing.assert_allclose(_axis_mid(fig.axes[0], f"target:step{int(last['step'])}:axis"),
                               last[xyz].to_numpy(dtype=float), atol=1e-12)
    assert f"t = {last['time']:.2f} s" in fig.axes[2].get_title()


def test_make_all_writes_tumbling_only_when_rates_vary(tmp_path):
    folder = write_results(tmp_path / "res", traj_rounds=())
    path = folder / results.RUNS
    meta = results.read_metadata(path)
    runs = pd.read_parquet(path)
    assert not figures.sweep_varies(runs)  # the synthetic folder's target hovers
    runs["tumble_rate"] = 2.0 * (runs["round"] % 3)
    results.write_table(path, runs, meta)
    written = {p.name for p in figures.make_all(folder, tmp_path / "figs")}
    assert written == {n + ".png" for n in STATIC_FIGURES | {"tumbling"}}
    assert _expected(folder) == written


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
    if ({"tumble_rate", "drift_speed"} <= set(runs)
            and (runs["tumble_rate"].nunique() > 1 or runs["drift_speed"].nunique() > 1)):
        names.add("tumbling")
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


def test_motion_figure_marks_a_collision_by_the_physics(res, runs):
    """A target placed on the final backbone: the title says COLLIDES with the depth, and
    exactly the links whose exact clearance is negative are drawn over in the collision
    colour; the same plan beside a far target has neither."""
    from jaxcr.target import Target

    robot = Robot()
    traj = res.trajectories
    t = traj[(traj["variant"] == runs["variant"].iloc[0]) & (traj["round"] == 0)].copy()
    q = t[results.q_columns(4)].to_numpy()
    _, links = figures.draw.link_clearances(robot, q[-1], res.target(runs.iloc[0]))
    on_arm = Target(centre=0.5 * (links[10] + links[11]), axis=np.array([0.0, 1.0, 0.0]),
                    radius=np.float64(0.05), length=np.float64(0.3))
    far = Target(centre=np.array([3.0, 3.0, 3.0]), axis=np.array([0.0, 1.0, 0.0]),
                 radius=np.float64(0.05), length=np.float64(0.3))
    for target, hits in ((on_arm, True), (far, False)):
        t["clearance"] = [figures.draw.link_clearances(robot, qk, target)[0].min() for qk in q]
        fig = figures.fig_motion(robot, t, target, every=5, title="t")
        title = fig._suptitle.get_text()
        gids = {ln.get_gid() for ax in fig.axes for ln in ax.get_lines() if ln.get_gid()}
        marked = {g for g in gids if g.startswith("collision:final:")}
        clear, _ = figures.draw.link_clearances(robot, q[-1], target)
        assert marked == {f"collision:final:link{i}" for i in np.flatnonzero(clear < 0)}
        assert ("COLLIDES" in title) == hits and bool(marked) == hits
        if hits:
            depth = -t["clearance"].min() * 1000
            assert f"passes {depth:.0f} mm into the target" in title


def test_motion_file_names():
    """Variant names with '/' or '=' become safe file names."""
    stem = figures.motion_stem
    assert stem("paper_best/with_posture", 3) == "fig_motion_paper_best_with_posture_r3"
    assert stem("target_axis=as_given/x y", 0) == "fig_motion_target_axis_as_given_x_y_r0"
    assert stem("k_atto=0.5", 1) == "fig_motion_k_atto_0.5_r1"
