"""jaxcr.runner: the one lane batching (``plan_lanes``) and the one part loop."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd

from jaxcr import config as cfg
from jaxcr import runner, storage, tune

ROOT = Path(__file__).resolve().parents[1]
TUNE_SMOKE = ROOT / "configs" / "tune_smoke.yaml"


def _tuner():
    resolved = cfg.resolve(cfg.parse(TUNE_SMOKE, model=tune.TuneConfig))
    return resolved, tune.Tuner(resolved, tune.check(resolved))


def test_members_plan_as_they_would_alone_in_any_batch():
    """Two variants batched together, in either order, give each the plans it gets alone
    (bitwise: the paper's readings do not depend on the batch)."""
    resolved, _ = _tuner()
    rounds = np.arange(6)
    ts = runner.round_targets(resolved, rounds)
    starts = [runner.start_configurations(resolved, rounds, v.c0) for v in resolved.variants]
    s = runner.settings(resolved)
    scenes = runner.round_scenes(resolved, resolved.variants, ts)
    both = runner.plan_lanes(resolved.variants, scenes, starts, resolved.dtype, s)
    flipped = runner.plan_lanes(resolved.variants[::-1], scenes[::-1], starts[::-1],
                                resolved.dtype, s)[::-1]
    alone = [runner.plan_lanes([v], [w], [q], resolved.dtype, s)[0]
             for v, w, q in zip(resolved.variants, scenes, starts)]
    for a, b, c in zip(both, flipped, alone):
        for x, y, z in zip(a.outcome, b.outcome, c.outcome):
            np.testing.assert_array_equal(x, y)
            np.testing.assert_array_equal(x, z)
    assert not np.array_equal(both[0].outcome.q, both[1].outcome.q)  # two variants differ


def test_the_tuner_plans_its_candidates_as_the_runner_plans_variants():
    """A population member at the start values is planned exactly as the run plans the
    config's variants on the same rounds (one batching, ``plan_lanes``)."""
    resolved, tuner = _tuner()
    out = tuner.outcomes(np.stack([tuner.space.u0, tuner.space.u0]), iteration=0)
    start_values = tuner.space.params(resolved.variants, tuner.space.values(tuner.space.u0))
    # the run of the same variants on the tuner's seed and rounds
    data = resolved.config.model_dump(mode="python", exclude={"tune"})
    data.update(seed=resolved.config.tune.seed, rounds=resolved.config.tune.rounds)
    run = cfg.resolve(cfg.validate_data(data))
    run = dataclasses.replace(run, variants=tuple(
        dataclasses.replace(v, params=p) for v, p in zip(run.variants, start_values)))
    rows = runner.plan_rounds(run, tuner.rounds(0))
    for j, name in enumerate(run.variant_names):
        d = rows[rows["variant"] == name]
        np.testing.assert_array_equal(out["steps"][0, j], d["steps"].to_numpy(float))
        np.testing.assert_array_equal(out["axis_error"][1, j], d["axis_error"].to_numpy())
        np.testing.assert_array_equal(out["success"][0, j], d["success"].to_numpy(float))


def test_compute_parts_of_a_shard_writes_only_its_block(tmp_path):
    """The part loop over a block of parts (a shard) records exactly those parts, in the
    shard's own manifest; the same loop over all parts gives the same rows."""
    resolved = cfg.load(ROOT / "configs" / "smoke.yaml", ["rounds=24", "options.max_steps=40",
                                                          "trajectories.rounds=[]"])
    assert runner.n_parts(resolved) == 3
    m, meta = runner.compute_parts(resolved, tmp_path / "s", False, False, shard=(1, 2),
                                   parts=range(1, 3))
    assert sorted(storage.finished_parts(m)) == [1, 2] and meta["config_hash"] == resolved.digest
    assert storage.read_manifest(tmp_path / "s", (1, 2))["parts"] == m["parts"]
    whole, _ = runner.compute_parts(resolved, tmp_path / "w", False, False)
    for i in (1, 2):
        pd.testing.assert_frame_equal(storage.read_part(tmp_path / "s", m, i),
                                      storage.read_part(tmp_path / "w", whole, i))


def test_compiling_beside_a_block_waits_and_raises_the_threads_error(monkeypatch):
    """``runner.compiling``: the first part's programs compile in a thread while the
    block runs, the thread is waited for, an error of the block wins over the
    thread's, and the thread's is raised after a clean block; disabled, nothing runs."""
    import pytest

    resolved, _ = _tuner()
    seen = []

    def fake(res, rounds):
        seen.append(tuple(rounds))
        if len(seen) > 1:
            raise RuntimeError("thread failed")

    monkeypatch.setattr(runner, "prepare_rounds", fake)
    with runner.compiling(resolved):
        pass
    first = tuple(next(runner.part_rounds(resolved)))
    assert seen == [first]
    with pytest.raises(RuntimeError, match="thread failed"), runner.compiling(resolved):
        pass
    with pytest.raises(KeyError, match="block failed"), runner.compiling(resolved):
        raise KeyError("block failed")
    assert len(seen) == 3
    with runner.compiling(resolved, enabled=False):
        pass
    assert len(seen) == 3


def test_compiling_waits_for_its_thread_on_ctrl_c_and_says_so(monkeypatch, capsys):
    """Ctrl-C in the block: the thread is still waited for (a process that exits while
    XLA compiles aborts), a line says so, and the interrupt goes on."""
    import time

    import pytest

    resolved, _ = _tuner()
    ended = []
    monkeypatch.setattr(runner, "prepare_rounds",
                        lambda res, rounds: (time.sleep(0.3), ended.append(True)))
    with pytest.raises(KeyboardInterrupt), runner.compiling(resolved):
        raise KeyboardInterrupt
    assert ended == [True]
    assert "interrupted: waiting for the compilation under way to end" in capsys.readouterr().err


def test_prepared_rounds_plan_without_compiling(monkeypatch):
    """``prepare_rounds`` compiles the programs ``plan_rounds`` then runs: planning the
    same rounds lowers nothing again, and its ``on_compile`` hears of each program once
    (how ``prepare`` got it)."""
    from jaxcr import engine

    resolved, _ = _tuner()
    rounds = np.arange(3)
    runner.prepare_rounds(resolved, rounds)
    lowered = []
    real = engine.warmstart.lower
    monkeypatch.setattr(engine.warmstart, "lower",
                        lambda *a, **k: lowered.append(a[2]) or real(*a, **k))
    told = []
    rows = runner.plan_rounds(resolved, rounds, on_compile=lambda *a: told.append(a))
    assert len(rows) == 3 * len(resolved.variants) and lowered == []
    starts = [name for name, done in told if done is None]
    assert len(starts) == len(set(starts)) == len(told) // 2, told
    rows = runner.plan_rounds(resolved, rounds, on_compile=lambda *a: told.append(a))
    assert len(told) == 2 * len(starts)  # told once
