"""jaxcr.tune: its search space, bad configs, and the tune run end to end."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from jaxcr import config as cfg
from jaxcr import results, tune

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "configs" / "tune_smoke.yaml"


def test_space_maps_log_and_linear_coordinates():
    resolved = cfg.resolve(cfg.parse(SMOKE, ["tune.search.1.log=false"], model=tune.TuneConfig))
    space = tune.check(resolved)
    assert space.keys == ("k_rot", "k_atto@with_posture")
    assert space.applies.tolist() == [[True, True], [True, False]]
    np.testing.assert_allclose(space.values(space.u0), [2.0, 2.0])
    np.testing.assert_allclose(space.values([0.5, 0.5]), [2.0, 10.1])  # geometric, arithmetic
    with_p, without_p = space.params(resolved.variants, np.array([3.0, 4.0]))
    assert (with_p.k_rot, with_p.k_atto, without_p.k_rot, without_p.k_atto) == (3.0, 4.0, 3.0, 0.0)


@pytest.mark.parametrize("overrides, message", [
    (["tune.population=5"], "tune.population: expected an even number"),
    (["tune.evaluation.seed=100"], "tune.evaluation.seed: expected a seed other than tune.seed"),
    (["tune.search.1.variants=[with_postur]"], "did you mean 'with_posture'?"),
    (["tune.search.0.low=3"], "expected the start value k_rot = 2.0 within [3.0, 20.0]"),
    (["tune.search.0.name=k_rott"], "tune.search.0.name: expected 'k_rot'"),
    (["tune.objective=paper_match"], "paper: expected the paper's numbers for every variant"),
    (["tune.search.1.variants=[]"], "expected one start value of k_atto"),
    (["tune.search.1.name=k_rot"], "k_rot of variant 'with_posture' is searched twice"),
])
def test_bad_tune_configs_are_one_line_errors(overrides, message):
    with pytest.raises(cfg.ConfigError) as info:
        tune.check(cfg.resolve(cfg.parse(SMOKE, overrides, model=tune.TuneConfig)))
    assert message in str(info.value) and "\n" not in str(info.value)


def test_tune_cli_refuses_bad_input_with_exit_2(tmp_path):
    res = subprocess.run([sys.executable, "-m", "jaxcr.tune", str(SMOKE), "--set",
                          "tune.population=3", "--out", str(tmp_path / "o")],
                         capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 2, res.stderr
    assert res.stderr.startswith("error: tune.population:") and res.stderr.count("\n") == 1
    assert not (tmp_path / "o").exists()


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    """One 2-iteration tune run in this process, interrupted once and resumed."""
    resolved = cfg.resolve(cfg.parse(SMOKE, model=tune.TuneConfig))
    out = tmp_path_factory.mktemp("tune") / "smoke"
    calls = {"n": 0}
    real = tune.Tuner.metrics

    def interrupt_second(self, u, iteration):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real(self, u, iteration)

    tune.Tuner.metrics = interrupt_second
    try:
        with pytest.raises(KeyboardInterrupt):
            tune.run(resolved, out, progress=False)
    finally:
        tune.Tuner.metrics = real
    interrupted = len(pd.read_json(out / tune.STATE, typ="series")["history"])
    hist = tune.run(resolved, out, resume=True, progress=False)
    return resolved, out, hist, interrupted


def test_tune_writes_every_output(smoke):
    resolved, out, hist, interrupted = smoke
    assert interrupted == 1
    for name in ("manifest.json", tune.STATE, tune.HISTORY, tune.CURVE, tune.TUNED,
                 "evaluation.md", "evaluation/start/runs.parquet", "evaluation/tuned/runs.parquet"):
        assert (out / name).is_file(), name
    assert list(hist["iteration"]) == [0, 1]
    assert set(tune.HISTORY_COLUMNS) <= set(hist.columns)
    assert {"value/k_rot", "encircled_rate/with_posture", "steps/without_posture"} <= set(hist.columns)
    assert pd.read_parquet(out / tune.HISTORY).equals(hist)
    start = results.load(out / "evaluation" / "start")
    assert start.config.seed == 1 and start.config.rounds == 8
    assert results.read_metadata(out / tune.HISTORY)["config_hash"] == resolved.digest


def test_resumed_tune_equals_an_uninterrupted_one(smoke, tmp_path):
    resolved, out, hist, _ = smoke
    again = tune.run(resolved, tmp_path / "again", progress=False)
    pd.testing.assert_frame_equal(again.drop(columns="wall_s"), hist.drop(columns="wall_s"),
                                  check_exact=True)


def test_tuned_yaml_reproduces_the_final_evaluation_exactly(smoke, tmp_path):
    _, out, _, _ = smoke
    res = subprocess.run([sys.executable, "-m", "jaxcr.experiment", str(out / tune.TUNED),
                          "--out", str(tmp_path / "x"), "--quiet"],
                         capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 0, res.stderr[-2000:]
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "x" / "runs.parquet"),
                                  pd.read_parquet(out / "evaluation" / "tuned" / "runs.parquet"),
                                  check_exact=True)


def test_ray_population_gives_the_local_history(smoke, tmp_path):
    """``--backend ray`` on 2 local actors: every iteration's population split over them,
    the same history (and so the same tuned values) as the local run, bitwise."""
    pytest.importorskip("ray")
    _, _, hist, _ = smoke
    env = {**os.environ, "RAY_ADDRESS": "", "JAXCR_COMPILATION_CACHE": "0"}
    res = subprocess.run([sys.executable, "-m", "jaxcr.tune", str(SMOKE), "--backend", "ray",
                          "--set", "distributed.shards=2", "--out", str(tmp_path / "ray"),
                          "--quiet"], capture_output=True, text=True, cwd=ROOT, env=env)
    assert res.returncode == 0, res.stderr[-2000:]
    ray_hist = pd.read_parquet(tmp_path / "ray" / tune.HISTORY)
    pd.testing.assert_frame_equal(ray_hist.drop(columns="wall_s"), hist.drop(columns="wall_s"),
                                  check_exact=True)
