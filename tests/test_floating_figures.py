"""The free-floating servicer's figure (``figures.floating``) and table
(``experiments/floating_table.py``)."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from jaxcr import config as cfg
from jaxcr import figures, planner, results, scenarios
from jaxcr.aggregate import wilson_interval
from jaxcr.figures import floating
from jaxcr.target import Target

ROOT = Path(__file__).resolve().parents[1]
MODES = ("ignore", "aware", "attitude")
RATIOS = (5, 20, 100)


def _load_table():
    spec = importlib.util.spec_from_file_location(
        "floating_table", ROOT / "experiments" / "floating_table.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _runs(seed: int = 3) -> pd.DataFrame:
    """Rows of a floating-base study: ``fixed`` and ``<mode>_ratio_<m>``, a different
    round count per variant, outcomes from a seeded generator (one non-finite attitude
    change per free variant); static targets with no hold (``held = success &
    encircled``)."""
    rng = np.random.default_rng(seed)
    variants = [("fixed", "fixed", math.inf)] + [
        (f"{m}_ratio_{r}", "free", float(r)) for m in MODES for r in RATIOS]
    rows = []
    for i, (name, base, ratio) in enumerate(variants):
        n = 11 + 3 * i
        free = base == "free"
        enc = rng.random(n) < 0.4 + 0.5 * rng.random()
        success = enc | (rng.random(n) < 0.3)
        att = rng.lognormal(np.log(40.0 / ratio), 0.8, n) if free else np.zeros(n)
        if free:
            att[0] = np.nan
        rows.append(pd.DataFrame({
            "variant": name, "round": np.arange(n), "base": base, "mass_ratio": ratio,
            "tumble_rate": 0.0, "drift_speed": 0.0, "success": success, "encircled": enc,
            "held": success & enc, "collided": rng.random(n) < 0.2,
            "steps": rng.integers(20, 300, n), "base_attitude_change": att,
            "base_displacement": rng.uniform(0, 0.02, n) if free else np.zeros(n),
            "momentum_residual": rng.uniform(0, 1e-6, n) if free else np.zeros(n),
            "max_cable_speed": rng.uniform(0.001, 0.01, n)}))
    return pd.concat(rows, ignore_index=True)


def _by_gid(ax, kind: str) -> dict:
    return {a.get_gid().split(":", 1)[1]: a for a in (*ax.lines, *ax.collections, *ax.patches)
            if str(a.get_gid()).startswith(kind + ":")}


# ------------------------------------------------------------------------------ figure


def test_floating_figure_draws_rates_per_mode_and_attitude_against_the_ratio():
    runs = _runs()
    assert [floating.mode(v) for v in ("aware_ratio_20", "attitude_ratio_5", "free_only",
                                       "_ratio_5")] == ["aware", "attitude", "free_only",
                                                        "_ratio_5"]
    assert floating.rate_column(runs) == "encircled"  # no hold, static target
    fig = figures.fig_floating(runs, title="floating")
    assert isinstance(fig, Figure)
    ax_a, ax_b = fig.axes
    for ax in (ax_a, ax_b):
        assert ax.get_xscale() == "log" and ax.get_xlabel() and ax.get_ylabel()
        np.testing.assert_array_equal(ax.get_xticks(), RATIOS)
    assert "encircled" in ax_a.get_ylabel() and "deg" in ax_b.get_ylabel()
    rate, ci = _by_gid(ax_a, "rate"), _by_gid(ax_a, "rate_ci")
    med, p95 = _by_gid(ax_b, "attitude"), _by_gid(ax_b, "attitude_p95")
    assert list(rate) == list(ci) == list(med) == list(p95) == list(MODES)
    free = runs[runs["base"] == "free"]
    for m in MODES:
        d = free[free["variant"].str.startswith(m + "_ratio_")]
        by = d.groupby("mass_ratio")
        np.testing.assert_array_equal(rate[m].get_xdata(), RATIOS)
        np.testing.assert_allclose(rate[m].get_ydata(), by["encircled"].mean().to_numpy())
        want = [wilson_interval(int(g["encircled"].sum()), len(g)) for _, g in by]
        np.testing.assert_allclose(np.array(ci[m].get_segments())[:, :, 1], want, rtol=1e-12)
        att = by["base_attitude_change"]
        np.testing.assert_allclose(med[m].get_ydata(), att.median().to_numpy())  # NaN skipped
        np.testing.assert_allclose(p95[m].get_ydata(), att.quantile(0.95).to_numpy())
    fixed = runs[runs["base"] == "fixed"]
    (line,) = _by_gid(ax_a, "fixed").values()
    (band,) = _by_gid(ax_a, "fixed_ci").values()
    assert line.get_ydata()[0] == pytest.approx(fixed["encircled"].mean())
    lo, hi = wilson_interval(int(fixed["encircled"].sum()), len(fixed))
    np.testing.assert_allclose([band.get_y(), band.get_y() + band.get_height()], [lo, hi])
    (goal,) = [ln for ln in ax_b.lines if ln.get_gid() == "goal"]
    assert set(goal.get_ydata()) == {floating.GOAL_ATTITUDE} and "2 deg" in goal.get_label()
    assert ax_b.get_yscale() == "log"  # every plotted attitude change is positive
    # a hold that changed an outcome: panel (a) is the held rate
    held = runs.assign(held=runs["held"] & (np.arange(len(runs)) % 3 > 0))
    assert floating.rate_column(held) == "held"
    fig = figures.fig_floating(held)
    assert "held" in fig.axes[0].get_ylabel()
    np.testing.assert_allclose(
        _by_gid(fig.axes[0], "rate")["aware"].get_ydata(),
        held[held["variant"].str.startswith("aware_")].groupby("mass_ratio")["held"].mean())


def test_floating_varies_needs_free_rows_and_the_columns():
    runs = _runs()
    assert floating.floating_varies(runs)
    assert not floating.floating_varies(runs[runs["base"] == "fixed"])
    assert not floating.floating_varies(runs.drop(columns="base"))


# ------------------------------------------------------------------------------ table


def _write_folder(folder: Path, n_rounds: int = 9, seed: int = 0) -> Path:
    """A tiny result folder of the floating-base study written through ``jaxcr.results``
    (the config resolved, the rows built by ``outcome_rows``, the metadata
    ``describe``d), with outcomes drawn from a seeded generator."""
    folder.mkdir(parents=True)
    rng = np.random.default_rng(seed)
    resolved = cfg.resolve(cfg.validate_data({
        "name": "tiny_floating", "seed": seed, "rounds": n_rounds,
        "c0": list(scenarios.C0_SPATIAL),
        "variants": [{"name": "fixed"},
                     {"name": "ignore_ratio_5", "world": {"base": "free", "mass_ratio": 5}},
                     {"name": "aware_ratio_20", "options": {"reaction": "aware"},
                      "world": {"base": "free", "mass_ratio": 20}}]}))
    robot = resolved.robot
    pos = rng.uniform([0.2, -0.2, 0.3], [0.4, 0.2, 0.4], (n_rounds, 3))
    angle = rng.uniform(math.pi / 6, math.pi / 3, n_rounds)
    ts = scenarios.TargetSet(
        targets=Target(pos, scenarios.axis_from_angle(angle), np.full(n_rounds, 0.12),
                       np.full(n_rounds, 0.5)),
        round=np.arange(n_rounds), axis_angle=angle, label=np.full(n_rounds, "", object),
        rejected=np.zeros(n_rounds, np.int64))
    u = lambda lo, hi: rng.uniform(lo, hi, n_rounds)  # noqa: E731
    rows = []
    for v in resolved.variants:
        free = v.options.base == "free"
        success = rng.random(n_rounds) < 0.7
        status = np.where(success, planner.SUCCESS, planner.STEP_LIMIT)
        collided = rng.random(n_rounds) < 0.2
        blocked = success & (rng.random(n_rounds) < 0.8)
        att = u(0.5, 6.0) if free else np.zeros(n_rounds)
        if free:
            att[-1] = np.nan
        out = planner.Outcome(
            status=status, steps=np.where(success, rng.integers(10, 200, n_rounds), 500),
            success=success, encircled=blocked & ~collided, axis_error=u(0.05, 0.6),
            final_gap=u(0.1, 0.4), min_clearance=u(0.001, 0.05),
            swept_clearance=np.where(collided, -0.01, u(0.0, 0.04)),
            self_clearance=u(0.0, 0.1), collided=collided,
            hit_limit=np.zeros(n_rounds, bool), max_dq=u(0.001, 0.01),
            enveloping_angle=u(2.0, 4.0), plane_offset=u(-0.02, 0.02), opening=u(0.0, 0.4),
            blocked=blocked, axial_escape=np.ones(n_rounds, bool),
            start_clearance=u(0.0, 0.05), exit_clearance=u(0.0, 0.05),
            backtracks=np.zeros(n_rounds, np.int64), stalls=np.zeros(n_rounds, np.int64),
            time_to_encircle=np.where(success, u(1.0, 20.0), np.nan),
            held=success & blocked & ~collided, relative_speed=u(0.0, 0.1),
            base_attitude_change=att,
            base_displacement=u(0.0, 0.03) if free else np.zeros(n_rounds),
            momentum_residual=u(0.0, 1e-6) if free else np.zeros(n_rounds),
            max_cable_speed=u(0.001, 0.02),
            q=np.tile(np.asarray(resolved.c0), (n_rounds, 1)))
        rows.append(results.outcome_rows(seed, v.name, ts, out, robot.n_segments,
                                         mass_ratio=v.world.mass_ratio if free else math.inf))
    results.write_table(folder / results.RUNS, pd.concat(rows, ignore_index=True),
                        results.describe(resolved))
    return folder


def _cells(text: str, name: str) -> list[str]:
    (line,) = [x for x in text.splitlines() if x.startswith(f"| {name} |")]
    return [c.strip() for c in line.strip("|").split("|")]


def test_floating_table_matches_the_rows(tmp_path, capsys):
    ft = _load_table()
    folder = _write_folder(tmp_path / "run")
    text = ft.table(str(folder))
    runs = results.load(folder).runs
    names = ["fixed", "ignore_ratio_5", "aware_ratio_20"]
    body = [x for x in text.splitlines() if x.startswith("| ") and not x.startswith("| variant")]
    assert [x.split("|")[1].strip() for x in body] == names  # one row per variant, in order
    head = [c.strip() for c in text.splitlines()[2].strip("|").split("|")]
    assert len(head) == 15 and all(len(_cells(text, n)) == 15 for n in names)
    for name in names:
        d = runs[runs["variant"] == name]
        c = dict(zip(head, _cells(text, name)))
        free = name != "fixed"
        assert c["base"] == ("free" if free else "fixed")
        assert c["mass ratio"] == (name.rsplit("_", 1)[1] if free else "∞")
        assert c["rounds"] == str(len(d))
        enc = d["encircled"].to_numpy(bool)
        lo, hi = wilson_interval(int(enc.sum()), enc.size)
        assert c["encircled [95 % CI]"] == f"{enc.mean():.1%} [{lo:.1%}, {hi:.1%}]"
        assert c["held"] == f"{d['held'].mean():.1%}"
        assert c["collided"] == f"{d['collided'].mean():.1%}"
        assert c["median steps (successes)"] == f"{d.loc[d['success'], 'steps'].median():.1f}"
        att = d["base_attitude_change"]
        assert c["attitude change median (deg)"] == f"{att.median():.3g}"
        assert c["attitude change p95 (deg)"] == f"{att.quantile(0.95):.3g}"
        assert c["attitude change <= 2 deg"] == f"{(att <= 2.0).sum() / len(d):.1%}"
        assert c["base displacement median (mm)"] == f"{d['base_displacement'].median() * 1e3:.3g}"
        cable = d["max_cable_speed"] * 1e3
        assert c["max cable speed median (mm/s)"] == f"{cable.median():.3g}"
        assert c["max cable speed max (mm/s)"] == f"{cable.max():.3g}"
        assert c["largest momentum residual"] == f"{d['momentum_residual'].max():.2e}"
    # a folder that is not a run: one line on stderr, exit status 2
    capsys.readouterr()
    assert ft.main([str(tmp_path / "missing")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1


def test_make_all_writes_floating_only_with_a_free_base(tmp_path, monkeypatch):
    """``make_all`` writes ``floating.png`` where some rounds have a free base (the
    figures that need the robot's fields are stubbed: this is about the condition)."""
    from jaxcr.figures import draw

    for fn in ("fig_fields", "fig_workspace", "fig_table3", "fig_outcomes"):
        monkeypatch.setattr(figures, fn, lambda *a, **k: draw.figure((1.0, 1.0)))
    folder = _write_folder(tmp_path / "run", n_rounds=4)
    assert "floating.png" in {p.name for p in figures.make_all(folder, tmp_path / "a")}
    path = folder / results.RUNS
    meta = results.read_metadata(path)
    fixed = pd.read_parquet(path).assign(base="fixed", mass_ratio=math.inf)
    results.write_table(path, fixed, meta)
    assert "floating.png" not in {p.name for p in figures.make_all(folder, tmp_path / "b")}


def test_motion_figures_pose_the_target_as_the_moved_base_sees_it():
    """``draw.moving_poses`` maps the inertial target rows into the arm's base frame with
    the recorded base pose: the same as ``servicer.view``."""
    import jax.numpy as jnp

    from jaxcr import servicer as sv
    from jaxcr.figures import draw

    turn = sv.exp_so3(jnp.asarray([0.1, -0.2, 0.3]))
    quat = np.asarray(sv.quaternion(turn))
    rows = pd.DataFrame({"target_x": [0.3, 0.3], "target_y": [0.2, 0.2], "target_z": [0.9, 0.9],
                         "axis_x": [0.0, 0.0], "axis_y": [1.0, 1.0], "axis_z": [0.0, 0.0],
                         "base_x": [0.0, 0.01], "base_y": [0.0, -0.02], "base_z": [0.0, 0.005],
                         "base_qw": [1.0, quat[0]], "base_qx": [0.0, quat[1]],
                         "base_qy": [0.0, quat[2]], "base_qz": [0.0, quat[3]]})
    poses = draw.moving_poses(rows)
    seen = sv.view(sv.Pose(turn, jnp.asarray([0.01, -0.02, 0.005])),
                   Target(radius=jnp.asarray(0.12), length=jnp.asarray(0.5),
                          centre=jnp.asarray([0.3, 0.2, 0.9]), axis=jnp.asarray([0.0, 1.0, 0.0])))
    np.testing.assert_allclose(poses[0], [0.3, 0.2, 0.9, 0.0, 1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(poses[1, :3], seen.centre, atol=1e-12)
    np.testing.assert_allclose(poses[1, 3:], seen.axis, atol=1e-12)
    assert draw.moving_poses(rows.iloc[:1].assign(base_qw=1.0)) is None  # one still row
