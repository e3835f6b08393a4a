"""Shards (jaxcr.shards) and the Ray backend (jaxcr.distributed) through the real CLI:
three shard processes writing one folder merge to the unsharded run row for row; a killed
shard resumes; the merge refuses incomplete, duplicated and foreign shards with one line."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from jaxcr import shards, storage

ROOT = Path(__file__).resolve().parents[1]
#: 12 rounds in 3 parts of 4, short plans
RUN = [str(ROOT / "configs" / "smoke.yaml"), "--set", "rounds=12", "--set", "chunk_size=4",
       "--set", "options.max_steps=60", "--set", "trajectories.rounds=[1]", "--quiet"]


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    cache = tmp_path_factory.mktemp("jax_cache")
    return {**{k: v for k, v in os.environ.items() if k != "JAXCR_TEST_CHUNK_DELAY"},
            "JAX_PLATFORMS": "cpu", "JAX_COMPILATION_CACHE_DIR": str(cache),
            "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0",
            "JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES": "0"}


def cli(*args, env, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "jaxcr.experiment", *map(str, args)],
                            cwd=ROOT, env=env, text=True, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, **kw)


def done(proc: subprocess.Popen, code: int = 0) -> tuple[str, str]:
    out, err = proc.communicate(timeout=600)
    assert proc.returncode == code, err[-3000:]
    return out, err


def one_line_error(proc: subprocess.Popen, *parts: str) -> None:
    out, err = done(proc, 2)
    assert err.startswith("error: ") and err.count("\n") == 1, err
    for part in parts:
        assert part in err, err


@pytest.fixture(scope="module")
def runs(tmp_path_factory, env):
    """The unsharded run and the 3-shard run (three processes at once), merged."""
    root = tmp_path_factory.mktemp("shards")
    done(cli(*RUN, "--out", root / "whole", env=env))
    procs = [cli(*RUN, "--shard", f"{i}/3", "--out", root / "sharded", env=env) for i in range(3)]
    for p in procs:
        done(p)
    done(cli("--merge", root / "sharded", env=env))
    return root


def test_three_shards_merge_to_the_unsharded_run(runs):
    for name in ("runs.parquet", "trajectories.parquet"):
        pd.testing.assert_frame_equal(pd.read_parquet(runs / "sharded" / name),
                                      pd.read_parquet(runs / "whole" / name), check_exact=True)
    assert (runs / "sharded" / "summary.csv").read_text() == (runs / "whole" / "summary.csv").read_text()
    assert sorted(p.name for p in (runs / "sharded" / "shards").iterdir()) == [
        f"shard-000{i}-of-0003.json" for i in range(3)]  # no lock file left behind


def test_shard_blocks_cover_every_part_once():
    for n_parts in (1, 3, 7, 12):
        for count in (1, 2, 3, 5):
            blocks = [shards.shard_parts(n_parts, shards.Shard(i, count)) for i in range(count)]
            assert [p for b in blocks for p in b] == list(range(n_parts))


def test_killed_shard_resumes_to_the_same_rows(runs, env, tmp_path):
    out = tmp_path / "killed"
    for i in (0, 2):
        done(cli(*RUN, "--shard", f"{i}/3", "--out", out, env=env))
    slow = cli(*RUN, "--shard", "1/3", "--out", out, env={**env, "JAXCR_TEST_CHUNK_DELAY": "30"})
    path = storage.manifest_path(out, shards.Shard(1, 3))
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        try:
            if json.loads(path.read_text())["parts"]:
                break
        except (OSError, ValueError):
            pass
        time.sleep(0.1)
    slow.send_signal(signal.SIGTERM)
    _, err = done(slow, 128 + signal.SIGTERM)
    assert "--resume" in err
    one_line_error(cli("--merge", out, env=env), "shard 1/3 has not finished")
    done(cli(*RUN, "--shard", "1/3", "--out", out, "--resume", env=env))
    done(cli("--merge", out, env=env))
    pd.testing.assert_frame_equal(pd.read_parquet(out / "runs.parquet"),
                                  pd.read_parquet(runs / "whole" / "runs.parquet"), check_exact=True)


def _copy_shards(src: Path, dst: Path, which=(0, 1, 2)) -> Path:
    (dst / "shards").mkdir(parents=True)
    shutil.copytree(src / "parts", dst / "parts")
    for i in which:
        name = f"shard-000{i}-of-0003.json"
        shutil.copy(src / "shards" / name, dst / "shards" / name)
    return dst


def test_merge_refuses_a_missing_shard(runs, env, tmp_path):
    bad = _copy_shards(runs / "sharded", tmp_path / "m", which=(0, 1))
    one_line_error(cli("--merge", bad, env=env), "shard 2/3 is missing")
    assert not (bad / "runs.parquet").exists()


def test_merge_refuses_a_part_listed_twice_and_a_damaged_part(runs, env, tmp_path):
    bad = _copy_shards(runs / "sharded", tmp_path / "d")
    p0, p1 = (bad / "shards" / f"shard-000{i}-of-0003.json" for i in (0, 1))
    m0, m1 = json.loads(p0.read_text()), json.loads(p1.read_text())
    m1["parts"].update(m0["parts"])
    p1.write_text(json.dumps(m1))
    one_line_error(cli("--merge", bad, env=env), "part 0 is listed by shards 0/3 and 1/3")
    shutil.copy(runs / "sharded" / "shards" / p1.name, p1)
    (bad / "parts" / "part-00002.parquet").write_bytes(b"damaged")
    one_line_error(cli("--merge", bad, env=env), "part 2 is missing or damaged",
                   "rerun its shard 2/3 with --resume")
    assert not (bad / "runs.parquet").exists()


def test_merge_and_shards_refuse_another_config(runs, env, tmp_path):
    other = tmp_path / "other"
    done(cli(*RUN, "--set", "seed=1", "--shard", "2/3", "--out", other, env=env))
    bad = _copy_shards(runs / "sharded", tmp_path / "mixed", which=(0, 1))
    name = "shard-0002-of-0003.json"
    shutil.copy(other / "shards" / name, bad / "shards" / name)
    for part in (other / "parts").iterdir():
        shutil.copy(part, bad / "parts" / part.name)
    one_line_error(cli("--merge", bad, env=env), "shard 2/3 ran a different config")
    # a shard of another config is refused before it starts
    one_line_error(cli(*RUN, "--set", "seed=1", "--shard", "0/3", "--out", runs / "sharded",
                       env=env), "holds an unsharded or merged run")
    one_line_error(cli(*RUN, "--set", "seed=1", "--shard", "0/3", "--out", bad, env=env),
                   "of a different config")
    one_line_error(cli(*RUN, "--shard", "3/3", env=env), "--shard: expected I/N")


def test_ray_backend_on_two_local_workers_gives_the_same_rows(runs, env, tmp_path):
    pytest.importorskip("ray")
    out = tmp_path / "ray"
    done(cli(*RUN, "--backend", "ray", "--set", "distributed.shards=2", "--out", out,
             env={**env, "RAY_ADDRESS": ""}))
    pd.testing.assert_frame_equal(pd.read_parquet(out / "runs.parquet"),
                                  pd.read_parquet(runs / "whole" / "runs.parquet"), check_exact=True)
    assert len(list((out / "shards").glob("shard-*.json"))) == 2
