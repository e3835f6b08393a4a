"""Four sharp edges a new user hit (issue 20): shards that had nothing to do, a local Ray
backend that ran its shards one at a time and warned of a fork deadlock, a memory guard
that missed the trajectory records, and the Python API compiling for minutes in silence.

1. Fewer parts than shards: the shards split the rounds (``shards.shard_work``), every
   round is planned once, the merge is the unsharded run; a shard with no rounds says so.
2. ``--backend ray`` (local): the shards run side by side, each a JAX process with its own
   CPU device, and nothing on stderr mentions fork (``distributed.LocalRay``).
3. ``preflight`` counts the trajectory records: ``max_steps = 1e8`` with one recorded
   round is refused with one line, exit status 2, no folder; the smoke config passes.
4. ``jaxcr.plan`` prints one line when it compiles, none when compiled already or loaded
   from the persistent cache, none with ``quiet=True``.
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
from pathlib import Path

import jax
import numpy as np
import pandas as pd
import pytest

from jaxcr import distributed, engine, planner, preflight, results, runner, scenarios, shards
from jaxcr import config as cfg
from jaxcr.shards import Shard

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "configs" / "smoke.yaml"
#: one part of 8 rounds (chunk_size 10) for 4 shards: the rounds are split, 2 per shard
SPLIT = ["rounds=8", "chunk_size=10", "options.max_steps=30", "trajectories.rounds=[1]"]


def resolved(*sets: str) -> cfg.Resolved:
    return cfg.resolve(cfg.parse(SMOKE, list(sets)))


def cli(*args, env=None, timeout=900) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "jaxcr.experiment", *map(str, args)],
                          cwd=ROOT, env=env, text=True, capture_output=True, timeout=timeout)


# ------------------------------------------------------------ 1. fewer parts than shards


def test_fewer_parts_than_shards_split_the_rounds():
    res = resolved("rounds=200", "chunk_size=250")  # the run: 1 part, 4 shards
    assert runner.n_parts(res) == 1 and shards.split_by_rounds(res, 4)
    blocks = [shards.shard_rounds(res, Shard(i, 4)) for i in range(4)]
    assert [len(b) for b in blocks] == [50] * 4
    assert np.concatenate(blocks).tolist() == list(range(200))
    # a block across a part boundary is cut into one piece per part
    res = resolved("rounds=300", "chunk_size=250")
    assert shards.shard_work(res, Shard(3, 4)) == [shards.Piece(0, 225, 250, False),
                                                  shards.Piece(1, 250, 300, False)]
    assert [p.key for p in shards.shard_work(res, Shard(3, 4))] == ["0:225-250", "1:250-300"]
    assert np.concatenate([shards.shard_rounds(res, Shard(i, 4))
                           for i in range(4)]).tolist() == list(range(300))
    # at least as many parts as shards: whole parts, as before (same files, same keys)
    res = resolved("rounds=12", "chunk_size=4")
    work = shards.shard_work(res, Shard(1, 3))
    assert work == [shards.Piece(1, 4, 8, True)] and work[0].key == "1"
    assert work[0].file == "parts/part-00001.parquet"
    # Ray: as many shards as CPUs allow, up to one per round (not one per part)
    one_part = resolved("rounds=8", "chunk_size=250")
    assert distributed.shard_count(one_part, 16.0) == 8
    assert distributed.shard_count(one_part, 2.0) == 2


def test_a_shard_with_nothing_to_plan_says_so(tmp_path, capsys):
    res = resolved("rounds=3", "chunk_size=250")  # 3 rounds for 4 shards: shard 0 has none
    assert shards.shard_rounds(res, Shard(0, 4)).size == 0
    assert shards.run_shard(res, tmp_path / "s", Shard(0, 4), progress=False) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("shard 0/4: nothing to plan"), err
    assert "chunk_size 250" in err and "4 shards" in err
    manifest = json.loads((tmp_path / "s" / "shards" / "shard-0000-of-0004.json").read_text())
    assert manifest["complete"] and manifest["parts"] == {}


@pytest.fixture(scope="module")
def split_run(tmp_path_factory):
    """``SPLIT`` unsharded and as 4 shards (one part split into 4 pieces), merged."""
    res = resolved(*SPLIT)
    root = tmp_path_factory.mktemp("split")
    runner.run(res, root / "whole", progress=False)
    for i in range(4):
        assert shards.run_shard(res, root / "sharded", Shard(i, 4), progress=False) == 1
    shards.merge(root / "sharded")
    return res, root


def test_split_shards_plan_every_round_once_and_merge_to_the_unsharded_run(split_run):
    res, root = split_run
    found = shards.read_shard_manifests(root / "sharded")
    keys = [k for s in sorted(found) for k in found[s]["parts"]]
    assert keys == ["0:0-2", "0:2-4", "0:4-6", "0:6-8"]  # every round once, 2 per shard
    assert all(e["rows"] == 2 * 2 for m in found.values() for e in m["parts"].values())
    for name in (results.RUNS, results.TRAJECTORIES):
        pd.testing.assert_frame_equal(pd.read_parquet(root / "sharded" / name),
                                      pd.read_parquet(root / "whole" / name), check_exact=True)
    assert ((root / "sharded" / results.SUMMARY_CSV).read_text()
            == (root / "whole" / results.SUMMARY_CSV).read_text())
    # the merged folder lists the part an unsharded run writes, with its rows
    manifest = json.loads((root / "sharded" / "manifest.json").read_text())
    assert list(manifest["parts"]) == ["0"] and manifest["complete"]
    pd.testing.assert_frame_equal(pd.read_parquet(root / "sharded" / "parts/part-00000.parquet"),
                                  pd.read_parquet(root / "whole" / "parts/part-00000.parquet"),
                                  check_exact=True)


# ------------------------------------------------------------ 2. Ray, side by side


@pytest.mark.slow
def test_local_ray_runs_its_shards_side_by_side_without_a_fork_warning(split_run, tmp_path):
    """2 shards on a local instance split the 4 rounds of one part; each task holds on
    for 5 s after its piece (``JAXCR_TEST_CHUNK_DELAY``), so their recorded spans
    overlap only if they ran at the same time."""
    pytest.importorskip("ray")
    _, root = split_run
    out = tmp_path / "ray"
    env = {**os.environ, "RAY_ADDRESS": "", "JAX_PLATFORMS": "cpu",
           "JAXCR_TEST_CHUNK_DELAY": "5"}
    sets = ["rounds=4", "chunk_size=10", "options.max_steps=30", "trajectories.rounds=[]",
            "distributed.shards=2"]
    proc = cli(SMOKE, *[x for s in sets for x in ("--set", s)], "--backend", "ray",
               "--out", out, "--quiet", env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert not [line for line in proc.stderr.splitlines() if "fork" in line.lower()], proc.stderr
    found = shards.read_shard_manifests(out)
    assert sorted(found) == [Shard(0, 2), Shard(1, 2)]
    ran = [m["ran"] for m in found.values()]
    assert max(r["started"] for r in ran) < min(r["finished"] for r in ran), ran
    assert len({r["pid"] for r in ran}) == 2
    # each worker split only its own CPU (cpus_per_shard = 1) into JAX devices
    assert [m["metadata"]["device_count"] for m in found.values()] == [1, 1]
    whole = pd.read_parquet(root / "whole" / results.RUNS)
    pd.testing.assert_frame_equal(pd.read_parquet(out / results.RUNS),
                                  whole[whole["round"] < 4].reset_index(drop=True),
                                  check_exact=True)


# ------------------------------------------------------------ 3. trajectories' memory


def test_a_recorded_trajectory_beyond_the_memory_limit_is_refused_before_any_folder(tmp_path):
    out = tmp_path / "big"
    proc = cli(SMOKE, "--set", "options.max_steps=100000000", "--set", "trajectories.rounds=[0]",
               "--out", out, "--quiet", env={**os.environ, "JAX_PLATFORMS": "cpu"})
    assert proc.returncode == 2, proc.stderr[-2000:]
    err = proc.stderr
    assert err.count("\n") == 1 and err.startswith("error: trajectories.rounds: "), err
    for part in ("options.max_steps = 100000000", "limits.memory_gib = 4 GiB", "> 4 GiB",
                 "lower options.max_steps or trajectories.rounds"):
        assert part in err, err
    assert not out.exists()


def test_the_estimate_counts_the_records_and_the_smoke_config_passes():
    res = resolved()  # configs/smoke.yaml: rounds 0 and 1 of both variants recorded
    est = preflight.check_budget(res)
    s, t = res.robot.n_segments, res.variants[0].options.max_steps + 1
    lanes = 2 * 2  # 2 rounds x 2 variants (one (robot, options) group); 2 devices: 2 each
    records = preflight.RECORD_COPIES * lanes * t * preflight.record_values(s) * 8
    row = sum(results.KIND_BYTES[c.kind] for c in results.trajectory_columns(s))
    rows = preflight.TRAJECTORY_ROW_COPIES * lanes * t * row
    assert preflight.trajectory_bytes(res, n_devices=2) == records + rows
    assert est.trajectory_bytes == preflight.trajectory_bytes(res) > 0
    assert est.memory_bytes == preflight.estimate(resolved("trajectories.rounds=[]")).memory_bytes \
        + est.trajectory_bytes
    # one recorded variant: half the lanes; its own max_steps is the field named
    one = resolved("trajectories.variants=[without_posture]", "trajectories.rounds=[0]",
                   "variants.1.options.max_steps=100000000")
    assert preflight.trajectory_bytes(one, n_devices=1) < preflight.trajectory_bytes(
        resolved("trajectories.rounds=[0]", "variants.1.options.max_steps=100000000"),
        n_devices=1)
    with pytest.raises(cfg.ConfigError) as info:
        preflight.check_budget(one)
    assert info.value.path == "trajectories.rounds"
    assert "1 round x 1 variant recorded with variants.1.options.max_steps" in info.value.message


def test_record_values_are_the_records_the_planner_writes():
    res = resolved("options.max_steps=3")
    v = res.variants[0]
    target = jax.tree.map(lambda a: np.asarray(a)[0],
                          scenarios.box_targets(0, np.arange(1)).targets)
    shapes = jax.eval_shape(lambda: planner.rollout(v.robot, np.asarray(v.c0), target,
                                                    v.params, v.options))
    width = sum(int(np.prod(x.shape[1:])) for x in jax.tree.leaves(shapes))
    assert width == preflight.record_values(v.robot.n_segments) == 41
    assert jax.tree.leaves(shapes)[0].shape[0] == planner.n_records(v.options)


# ------------------------------------------------------------ 4. the API's compile line

#: A script that plans with paper_best: ``first`` in a fresh process and cache (a quiet
#: 1-lane plan, then a 2-lane plan twice), ``again`` the 2-lane plan in a new process
#: with that cache; ``--`` lines on stderr separate the calls.
_API = """
import sys
import jaxcr
kw = dict(axis_angle=0.8, preset="paper_best", options={"max_steps": 30})
two = [(0.30, 0.05, 0.35), (0.25, 0.0, 0.35)]
if sys.argv[1] == "first":
    jaxcr.plan((0.30, 0.05, 0.35), quiet=True, **kw)
    print("--", file=sys.stderr, flush=True)
    jaxcr.plan(two, **kw)
    print("--", file=sys.stderr, flush=True)
jaxcr.plan(two, **kw)
"""


@pytest.mark.slow
def test_plan_says_when_it_compiles_once_and_is_quiet_otherwise(tmp_path):
    """In fresh processes (the suite's own process may have compiled these programs):
    the line comes while the planner compiles (``engine.compile_notice``)."""
    cache = tmp_path / "xla"
    env = {k: v for k, v in os.environ.items() if k != engine.QUIET_ENV}
    env.update(JAX_PLATFORMS="cpu", JAX_COMPILATION_CACHE_DIR=str(cache),
               JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS="0",
               JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES="0")

    def calls(which: str) -> list[list[str]]:
        proc = subprocess.run([sys.executable, "-c", _API, which], cwd=ROOT, env=env,
                              text=True, capture_output=True, timeout=900)
        assert proc.returncode == 0, proc.stderr[-3000:]
        blocks = [[]]
        for line in proc.stderr.splitlines():
            if line == "--":
                blocks.append([])
            elif line.startswith("jaxcr: "):
                blocks[-1].append(line)
        return blocks

    quiet, first, second = calls("first")
    assert quiet == [] and any(cache.iterdir())  # the quiet call compiled, silently
    assert len(first) == 1, first
    assert first[0].startswith("jaxcr: compiling the paper_best planner for 2 lanes "
                               "(first call"), first
    assert second == []  # compiled in this process already
    assert calls("again") == [[]]  # loaded from the persistent cache


def test_quiet_env_silences_the_compile_line(monkeypatch):
    options = resolved().variants[0].options
    monkeypatch.setenv(engine.QUIET_ENV, "1")
    assert isinstance(engine.compile_notice("paper_best", options, 2), contextlib.nullcontext)
    monkeypatch.delenv(engine.QUIET_ENV)
    assert not isinstance(engine.compile_notice("paper_best", options, 2),
                          contextlib.nullcontext)
    assert isinstance(engine.compile_notice("paper_best", options, 2, quiet=True),
                      contextlib.nullcontext)
