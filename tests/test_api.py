"""The Python API (``jaxcr.plan``, ``rollout``, ``run``, ``load``): the same numbers as the
CLI's files, named results, float64 by default, n_grasp from r_tar, broadcasting, and
one-line errors naming the argument.

Compiling the planner dominates: every plan here has 8 lanes (the lane count of the run's
part: 2 variants x 4 rounds) and every rollout 2, all with paper_best's options, so each
program compiles once -- and the README's examples (tests/test_readme.py, the same
options and lane counts) reuse them.
"""

from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pandas as pd
import pytest

import jaxcr
from jaxcr import grasping, results, scenarios
from jaxcr.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]
TABLE3 = ROOT / "configs" / "table3.yaml"
OUTCOME = [c.name for c in results.run_columns(4) if c.name not in ("variant", "round")]


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    """configs/table3.yaml, 4 rounds (rounds 0 and 1 recorded), through ``jaxcr.run``."""
    out = tmp_path_factory.mktemp("api") / "table3"
    return jaxcr.run(TABLE3, out, overrides=["rounds=4", "trajectories.rounds=[0, 1]"])


def _targets(runs: pd.DataFrame):
    first = runs[runs["variant"] == "with_posture"]
    centre = first[["target_x", "target_y", "target_z"]].to_numpy()
    return np.concatenate([centre, centre]), np.concatenate([first["axis_angle"]] * 2)


def test_run_returns_the_folder_as_the_cli_writes_it(cli_run):
    assert isinstance(cli_run, results.Results)
    assert cli_run.names == ["with_posture", "without_posture"] and len(cli_run.runs) == 8
    assert (cli_run.folder / "summary.md").is_file() and cli_run.trajectories is not None
    assert cli_run.metadata["dtype"] == "float64"
    assert cli_run.summary()["paper_success_rate"].tolist() == [0.978, 0.726]  # Table 3's box
    again = jaxcr.load(cli_run.folder)
    pd.testing.assert_frame_equal(again.runs, cli_run.runs)


def test_plan_gives_the_cli_rows_bit_for_bit(cli_run):
    """Eight lanes: the run's 4 targets with the posture field and without, as one
    broadcast ``k_atto`` sweep."""
    centre, angle = _targets(cli_run.runs)
    p = jaxcr.plan(centre, angle, params={"k_atto": np.repeat([2.0, 0.0], 4)}, name="api",
                   preset="paper_best")
    assert isinstance(p, jaxcr.Plans) and len(p) == 8
    assert list(p.runs.columns) == [c.name for c in results.run_columns(4)]
    assert list(p.runs["round"]) == list(range(8)) and set(p.runs["variant"]) == {"api"}
    assert set(p.runs["status"]) <= {"success", "step_limit", "non_finite"}  # names
    pd.testing.assert_frame_equal(p.runs[OUTCOME], cli_run.runs[OUTCOME], check_exact=True)
    # float64 by default, with every Params leaf broadcast to the lanes
    assert all(np.asarray(leaf).shape == (8,) and np.asarray(leaf).dtype == np.float64
               for leaf in jax.tree.leaves(p.params))
    assert p.options.n_grasp == grasping.n_grasp(p.robot, 0.12) and p.c0 == scenarios.C0_SPATIAL


def test_plan_runs_float64_whatever_the_callers_setting(cli_run):
    centre, angle = _targets(cli_run.runs)
    with jax.enable_x64(False):
        p = jaxcr.plan(centre, angle, params={"k_atto": np.repeat([2.0, 0.0], 4)},
                       preset="paper_best")
        assert jnp.zeros(1).dtype == jnp.float32  # the caller's setting is left alone
    assert np.asarray(p.params.dt).dtype == np.float64
    pd.testing.assert_frame_equal(p.runs[OUTCOME], cli_run.runs[OUTCOME], check_exact=True)


def test_rollout_rows_end_where_the_plan_ends(cli_run):
    """Row ``step = k`` is the configuration after k updates; the last row is the plan's
    final configuration and status; the recorded rounds equal the CLI's file."""
    centre, angle = _targets(cli_run.runs)
    r = jaxcr.rollout(centre[:2], angle[:2], name="with_posture", preset="paper_best")
    assert r.trajectories is not None
    for lane in range(2):
        t, row = r.trajectory(lane), r.runs.iloc[lane]
        assert list(t["step"]) == list(range(int(row["steps"]) + 1))
        assert t["status"].iloc[-1] == row["status"] and (t["status"].iloc[:-1] == "running").all()
        np.testing.assert_array_equal(t[results.q_columns(4)].iloc[0], scenarios.C0_SPATIAL)
        np.testing.assert_allclose(t[results.q_columns(4)].iloc[-1],
                                   row[results.q_columns(4)].to_numpy(float), atol=1e-9)
    cli = cli_run.trajectories
    cli = cli[cli["variant"] == "with_posture"].reset_index(drop=True)
    pd.testing.assert_frame_equal(r.trajectories, cli, check_exact=True)
    fig = r.figure(1)
    assert fig._suptitle.get_text().startswith("with_posture, lane 1: ")


@pytest.mark.parametrize("kwargs, message", [
    ({"r_tar": 0.2}, "r_tar: expected a radius that leaves a delivery segment"),
    ({"r_tar": 0.05}, "r_tar: expected a radius in grasping.r_tar_range"),
    ({"options": {"n_grasp": 3}}, "options.n_grasp: not settable: n_grasp is computed from r_tar"),
    ({"params": {"k_attoo": 1.0}}, "params.k_attoo: unknown key; did you mean 'k_atto'?"),
    ({"params": {"dt": -1.0}}, "params.dt: expected a value > 0.0, got -1.0"),
    ({"params": {"dt": [5e-4, -1.0]}}, "params.dt: expected a value > 0.0, got -1.0"),
    ({"preset": "best"},
     "preset: expected 'literal', 'paper_best', 'physical' or 'enveloping', got 'best'"),
    ({"c0": [0.0] * 7}, "c0: expected 8 joint angles"),
    ({"axis": (0.0, 1.0, 0.0)}, "axis_angle: expected exactly one of axis_angle or axis, got both"),
    ({"centre": [(0.3, 0.0, 0.35)] * 2, "axis_angle": [0.5, 0.6, 0.7]},
     "centre: expected 3 lanes as axis_angle has (or one), got 2"),
    ({"params": {"k_atto": [1.0, 2.0], "k_rep": [0.1, 0.2, 0.3]}},
     "expected 3 lanes as params.k_rep has (or one), got 2"),
    ({"centre": (0.3, 0.0)}, "centre: expected shape (3,) or (N, 3), got shape (2,)"),
    ({"params": {"dt": 1e9}, "preset": "paper_best"}, "params.dt: expected a step whose first update moves no joint by "
                              "more than the joint range 2 q_max = 2.094 rad"),
])
def test_bad_input_is_one_line_naming_the_argument(kwargs, message):
    args = {"centre": (0.3, 0.0, 0.35), "axis_angle": 0.8, **kwargs}
    with pytest.raises(ConfigError) as info:
        jaxcr.plan(**args)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_the_default_preset_is_the_one_that_pre_grasps_and_every_preset_is_documented():
    import inspect

    from jaxcr import presets

    for func in (jaxcr.plan, jaxcr.rollout):
        assert inspect.signature(func).parameters["preset"].default == "enveloping"
    doc = jaxcr.plan.__doc__
    assert all(f'``"{name}"``' in doc for name in presets.PRESETS)
    assert set(presets.DESCRIPTIONS) == set(presets.PRESETS)


def test_axis_and_lane_counts_broadcast():
    """What ``plan`` would run, without planning: the targets of ``axis`` and of
    ``axis_angle`` agree, and an (N,) parameter broadcasts one centre over N lanes."""
    from jaxcr import api

    c, a, angle = api._target_arrays((0.3, 0.0, 0.35), None, [[-1.0, 1.0, 0.0], [0, 2.0, 0]])
    np.testing.assert_allclose(a, [[-2 ** -0.5, 2 ** -0.5, 0.0], [0.0, 1.0, 0.0]])
    np.testing.assert_allclose(angle, [np.pi / 4, 0.0])
    assert c.shape == (2, 3)
    _, a2, _ = api._target_arrays((0.3, 0.0, 0.35), [np.pi / 4, 0.0], None)
    np.testing.assert_allclose(a2, a, atol=1e-15)
    v, lanes = api._resolve(5, r_tar=0.16, target_length=0.5, preset="paper_best",
                            options=None, params={"k_atto": np.linspace(0, 4, 5), "k_rep": 1},
                            robot=None, c0=None, precision="float64", name="x")
    assert v.options.n_grasp == grasping.n_grasp(v.robot, 0.16)
    assert v.params.k_rep == 1.0 and list(lanes["k_atto"]) == [0.0, 1.0, 2.0, 3.0, 4.0]
