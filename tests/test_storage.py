"""Atomic writes, Parquet metadata, the manifest and output-dir rules (no planning)."""

from __future__ import annotations

import json
import os

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from jaxcr import storage


def frame(n: int = 3, start: int = 0) -> pd.DataFrame:
    return pd.DataFrame({
        "variant": ["a"] * n,
        "round": np.arange(start, start + n, dtype=np.int64),
        "success": np.arange(n) % 2 == 0,
        "gap": np.linspace(0.0, 1.0, n),
    })


def leftovers(folder) -> list[str]:
    return [p.name for p in folder.rglob("*") if p.name.startswith(".tmp-")]


def test_atomic_text_and_bytes_replace_without_temp_files(tmp_path):
    path = tmp_path / "sub" / "x.txt"
    storage.atomic_write_text(path, "one")
    storage.atomic_write_text(path, "two")
    storage.atomic_write_bytes(tmp_path / "b.bin", b"\x00\x01")
    assert path.read_text() == "two" and (tmp_path / "b.bin").read_bytes() == b"\x00\x01"
    assert leftovers(tmp_path) == []
    assert os.stat(path).st_mode & 0o044  # not mkstemp's private 0o600


def test_failed_write_keeps_the_old_file(tmp_path):
    path = tmp_path / "runs.parquet"
    storage.atomic_write_parquet(path, frame())
    bad = pd.DataFrame({"x": [object(), 1]})  # pyarrow cannot convert this
    with pytest.raises(Exception):
        storage.atomic_write_parquet(path, bad)
    pd.testing.assert_frame_equal(pd.read_parquet(path), frame())
    assert leftovers(tmp_path) == []


def test_parquet_schema_metadata_is_added(tmp_path):
    path = tmp_path / "runs.parquet"
    storage.atomic_write_parquet(path, frame(), {b"k": b"v"})
    assert pq.read_schema(path).metadata[b"k"] == b"v"
    pd.testing.assert_frame_equal(pd.read_parquet(path), frame())


def test_out_dir_rules(tmp_path):
    storage.check_out_dir(tmp_path / "new", "h", resume=False)  # missing: fine
    (tmp_path / "empty").mkdir()
    storage.check_out_dir(tmp_path / "empty", "h", resume=False)  # empty: fine
    full = tmp_path / "full"
    full.mkdir()
    (full / "x").write_text("")
    with pytest.raises(storage.OutDirError, match="already holds a run; pass --resume"):
        storage.check_out_dir(full, "h", resume=False)
    with pytest.raises(storage.OutDirError, match="no readable manifest.json"):
        storage.check_out_dir(full, "h", resume=True)
    storage.write_manifest(full, storage.new_manifest("other", 2))
    with pytest.raises(storage.OutDirError, match="different config"):
        storage.check_out_dir(full, "h", resume=True)
    storage.check_out_dir(full, "other", resume=True)
    with pytest.raises(storage.OutDirError, match="not a directory"):
        storage.check_out_dir(full / "x", "h", resume=False)
    assert sorted(p.name for p in full.iterdir()) == ["manifest.json", "x"]


def test_parts_and_resume_cleanup(tmp_path):
    manifest = storage.open_run(tmp_path, "h", 3, resume=False)
    storage.record_part(tmp_path, manifest, 0, frame(3, 0))
    storage.record_part(tmp_path, manifest, 1, frame(3, 3))
    on_disk = storage.read_manifest(tmp_path)
    assert storage.finished_parts(on_disk) == {0, 1}
    assert on_disk["parts"]["1"]["rows"] == 3
    assert on_disk["parts"]["1"]["sha256"] == storage.sha256_file(tmp_path / storage.part_name(1))
    pd.testing.assert_frame_equal(storage.read_part(tmp_path, on_disk, 1), frame(3, 3))
    # a part written but not listed (crash before the manifest), a temp file, a corrupt part
    storage.atomic_write_parquet(tmp_path / storage.part_name(2), frame(3, 6))
    (tmp_path / "parts" / ".tmp-part-00003.parquet.abc").write_bytes(b"half")
    (tmp_path / storage.part_name(1)).write_bytes(b"corrupt")
    resumed = storage.open_run(tmp_path, "h", 3, resume=True)
    assert storage.finished_parts(resumed) == {0}
    assert sorted(p.name for p in (tmp_path / "parts").iterdir()) == ["part-00000.parquet"]
    assert json.loads((tmp_path / "manifest.json").read_text())["parts"].keys() == {"0"}


def test_one_writer_holds_the_folder(tmp_path):
    out = tmp_path / "a" / "b"
    with storage.claim(out):
        assert (out / storage.LOCK).read_text().strip() == str(os.getpid())
        with pytest.raises(storage.OutDirError, match=r"is being written by another process "
                                                      rf"\(pid {os.getpid()}\)"):
            with storage.claim(out):
                pass
        storage.check_out_dir(out, "h", resume=False)  # only the lock there: no run yet
    # released: the lock file is gone, and the folders made for nothing too
    assert not (tmp_path / "a").exists()
    # a lock file left by a killed writer is stale: taken over
    out.mkdir(parents=True)
    (out / storage.LOCK).write_text("12345\n")
    with storage.claim(out):
        (out / "x").write_text("kept")
    assert sorted(p.name for p in out.iterdir()) == ["x"]


def test_claim_refuses_what_cannot_be_made(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(storage.OutDirError, match="file is not a directory"):
        storage.check_out_dir(tmp_path / "file" / "run", "h", resume=False)
    with pytest.raises(storage.OutDirError, match="cannot create"):
        with storage.claim(tmp_path / "file" / "run"):
            pass
    with pytest.raises(storage.OutDirError, match="expected a folder path, got ''"):
        storage.check_out_dir("", "h", resume=False)


def test_replace_dir_swaps_whole_folders(tmp_path):
    old, new = tmp_path / "run", tmp_path / ".run.new"
    old.mkdir()
    (old / "a").write_text("old")
    new.mkdir()
    (new / "b").write_text("new")
    storage.replace_dir(new, old)
    assert [p.name for p in old.iterdir()] == ["b"] and not new.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["run"]
    with pytest.raises(OSError):
        storage.replace_dir(tmp_path / "missing", old)
    assert [p.name for p in old.iterdir()] == ["b"]  # the old one put back


def test_resume_reports_each_dropped_part(tmp_path):
    manifest = storage.open_run(tmp_path, "h", 2, resume=False)
    storage.record_part(tmp_path, manifest, 0, frame(3, 0))
    storage.record_part(tmp_path, manifest, 1, frame(3, 3))
    (tmp_path / storage.part_name(0)).write_bytes(b"corrupt")
    lines = []
    storage.open_run(tmp_path, "h", 2, resume=True, report=lines.append)
    assert lines == [f"{tmp_path / storage.part_name(0)}: does not match its sha256 in "
                     "manifest.json (corrupt or changed); recomputing part 0"]


def test_a_shard_manifest_lives_in_its_own_file_and_spares_other_shards_parts(tmp_path):
    """``open_run`` of a shard writes ``shards/shard-IIII-of-NNNN.json`` (with the run's
    metadata and code version) and leaves parts it does not list: other shards' parts."""
    other = storage.write_part(tmp_path, 5, frame())  # another shard's finished part
    meta = {"jaxcr_version": "1", "git_commit": "abc", "git_dirty": False, "seed": 0}
    m = storage.open_run(tmp_path, "h", 6, resume=False, shard=(1, 3), metadata=meta)
    path = storage.manifest_path(tmp_path, (1, 3))
    assert path == tmp_path / "shards" / "shard-0001-of-0003.json"
    assert json.loads(path.read_text()) == m
    assert m["shard"] == [1, 3] and m["metadata"] == meta
    assert m["code"] == {"jaxcr_version": "1", "git_commit": "abc", "git_dirty": False}
    assert (tmp_path / other["file"]).is_file() and not (tmp_path / storage.MANIFEST).exists()
    storage.record_part(tmp_path, m, 2, frame())
    assert storage.read_manifest(tmp_path, (1, 3))["parts"]["2"]["rows"] == 3
    assert set(storage.shard_manifests(tmp_path)) == {(1, 3)}
    # an unsharded run's manifest has none of the shard keys, and cleans unlisted parts
    run = storage.open_run(tmp_path, "h", 6, resume=False)
    assert set(run) == {"config_hash", "n_parts", "parts", "complete"}
    assert not (tmp_path / other["file"]).exists()
