"""Shards: one run's rounds split over processes or hosts that write one folder, then merged.

A run of ``P`` parts (``chunk_size`` rounds each) is split into ``N`` shards; shard ``I``
(0-based) computes the contiguous block of parts ``shard_parts(P, I, N)`` with the run's
own part loop (``runner.compute_parts``). Every shard writes only its own files, so
several writers share the folder safely (the file layout is ``jaxcr.storage``'s)::

    shards/shard-0001-of-0003.json   its manifest (``storage.new_manifest``): config
                                     digest, code version, run metadata, its finished
                                     parts (rows, sha256)
    shards/.lock-0001-of-0003        held (flock) by the process running that shard
    parts/part-00004.parquet         the parts of its block (global part indices)

``merge(folder)`` (``python -m jaxcr.experiment --merge DIR``) checks that all ``N``
shards finished, ran the same resolved config (digest) and code version (jaxcr version,
git commit and dirty flag), that every listed part file is intact (sha256) and that every
(variant, round) of the run is present exactly once; then it writes ``manifest.json``,
``runs.parquet``, the trajectories and the summaries exactly as an unsharded run does
(``runner.finish``), so a merged sharded run is row for row the unsharded one.
A shard killed midway is rerun with ``--resume`` and continues from its finished parts.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pandas as pd

from jaxcr import results, runner, storage
from jaxcr import config as cfg
from jaxcr.errors import MergeError

class Shard(NamedTuple):
    """Shard ``index`` (0-based) of ``count``."""

    index: int
    count: int

    @property
    def label(self) -> str:
        return f"{self.index}/{self.count}"

    @property
    def stem(self) -> str:
        return storage.shard_stem(self)


def parse_shard(text: str) -> Shard:
    """``"I/N"`` -> ``Shard(I, N)`` with ``0 <= I < N`` (``ConfigError`` otherwise)."""
    m = re.fullmatch(r"\s*(\d+)\s*/\s*(\d+)\s*", text or "")
    if not m or not 0 <= int(m[1]) < int(m[2]) or int(m[2]) > 9999:
        raise cfg.ConfigError("--shard", f"expected I/N with 0 <= I < N <= 9999, got {text!r}")
    return Shard(int(m[1]), int(m[2]))


def shard_parts(n_parts: int, shard: Shard) -> range:
    """The global part indices of ``shard``: the ``I``-th of ``N`` contiguous blocks, as
    even as possible (block sizes differ by at most one; a block may be empty)."""
    lo = shard.index * n_parts // shard.count
    hi = (shard.index + 1) * n_parts // shard.count
    return range(lo, hi)


def read_shard_manifests(out: Path) -> dict[Shard, dict]:
    """Every readable shard manifest of the folder, by shard."""
    return {Shard(*k): m for k, m in storage.shard_manifests(out).items()}


def check_shard_dir(out: Path, digest: str, shard: Shard, resume: bool) -> None:
    """Refuse a folder this shard cannot write into (``storage.OutDirError``, one line):
    one that holds an unsharded or merged run, other shards of another config or shard
    count, or this shard's own manifest without ``resume``."""
    out = Path(out)
    if not storage.holds_files(out):
        storage.check_out_dir(out, digest, resume=False)  # a path we can create and write
        return
    if (out / storage.MANIFEST).exists():
        raise storage.OutDirError(f"--out: {out} holds an unsharded or merged run "
                                  f"({storage.MANIFEST}); shards need a folder of their own")
    for other, m in read_shard_manifests(out).items():
        if m.get("config_hash") != digest:
            raise storage.OutDirError(
                f"--out: {out} holds shard {other.label} of a different config (hash "
                f"{str(m.get('config_hash'))[:12]}, this config {digest[:12]})")
        if other.count != shard.count:
            raise storage.OutDirError(f"--out: {out} holds shards of {other.count}, this is "
                                      f"shard {shard.label}")
        if other == shard and not resume:
            raise storage.OutDirError(f"--out: shard {shard.label} already ran in {out}; pass "
                                      "--resume to continue it")


def run_shard(resolved: cfg.Resolved, out_dir: str | Path, shard: Shard,
              resume: bool = False, progress: bool = True) -> int:
    """Compute shard ``shard`` of ``resolved`` into ``out_dir`` (``runner.compute_parts``
    over its block of parts); returns its part count. Holds the shard's own lock while
    it runs; writes only its parts and its manifest."""
    out = Path(out_dir)
    check_shard_dir(out, resolved.digest, shard, resume)
    (out / storage.SHARDS).mkdir(parents=True, exist_ok=True)
    with storage.claim(out, lock=storage.shard_lock(shard)):
        check_shard_dir(out, resolved.digest, shard, resume)  # again, as the writer
        mine = shard_parts(runner.n_parts(resolved), shard)
        if not len(mine) and progress:
            print(f"shard {shard.label}: no parts (the run has {runner.n_parts(resolved)} "
                  f"parts of chunk_size {resolved.config.chunk_size} rounds for "
                  f"{shard.count} shards)", file=sys.stderr, flush=True)
        manifest, _ = runner.compute_parts(resolved, out, resume, progress, shard=shard,
                                           parts=mine)
        manifest["complete"] = True
        storage.write_manifest(out, manifest)
    return len(mine)


def stored_config(out_dir: str | Path) -> cfg.Config:
    """The config the folder's first shard ran (its precision decides the merge's JAX
    set-up); ``MergeError`` if there is none or it is unreadable."""
    found = read_shard_manifests(Path(out_dir)) if Path(out_dir).is_dir() else {}
    if not found:
        raise MergeError(f"--merge: {out_dir} holds no shard manifests "
                         f"({storage.SHARDS}/shard-*.json)")
    try:
        return results.config_from_metadata(found[min(found)].get("metadata", {}), "--merge")
    except results.ResultsError as exc:
        raise MergeError(str(exc)) from None


def merge(out_dir: str | Path) -> pd.DataFrame:
    """Check the shards of ``out_dir`` and write the merged run; returns runs.parquet's
    rows. ``MergeError`` (one line) on a missing or unfinished shard, mixed configs or
    code versions, a damaged part, or a round missing or present twice."""
    out = Path(out_dir)
    if not out.is_dir():
        raise MergeError(f"--merge: {out} is not a directory")
    found = read_shard_manifests(out)
    if not found:
        raise MergeError(f"--merge: {out} holds no shard manifests "
                         f"({storage.SHARDS}/shard-*.json)")
    with storage.claim(out):
        for shard in found:  # no shard may still be running
            with storage.claim(out, lock=storage.shard_lock(shard), what="--merge"):
                pass
        return _merge(out, found)


def _merge(out: Path, found: dict[Shard, dict]) -> pd.DataFrame:
    counts = {s.count for s in found}
    if len(counts) != 1:
        raise MergeError(f"--merge: {out} mixes shard counts {sorted(counts)}")
    (count,) = counts
    first = found[min(found)]
    for shard in (Shard(i, count) for i in range(count)):
        m = found.get(shard)
        if m is None:
            raise MergeError(f"--merge: shard {shard.label} is missing (no "
                             f"{storage.SHARDS}/shard-{shard.stem}.json); run it with "
                             f"--shard {shard.label}")
        if m.get("config_hash") != first.get("config_hash"):
            raise MergeError(f"--merge: shard {shard.label} ran a different config (hash "
                             f"{str(m.get('config_hash'))[:12]}, shard {min(found).label}: "
                             f"{str(first.get('config_hash'))[:12]})")
        if m.get("code") != first.get("code"):
            raise MergeError(f"--merge: shard {shard.label} ran other code ({m.get('code')}, "
                             f"shard {min(found).label}: {first.get('code')})")
        if not m.get("complete"):
            raise MergeError(f"--merge: shard {shard.label} has not finished; rerun it with "
                             f"--shard {shard.label} --resume")
    meta = first["metadata"]
    try:
        config = results.config_from_metadata(meta, "--merge")
        resolved = cfg.resolve(config)
    except (results.ResultsError, cfg.ConfigError) as exc:
        raise MergeError(f"--merge: the shards' config cannot be resolved: {exc}") from None
    if resolved.digest != first["config_hash"]:
        raise MergeError("--merge: the shards' config resolves to another digest with this "
                         "jaxcr (merge with the code the shards ran)")
    total = runner.n_parts(resolved)
    listed: dict[int, tuple[Shard, dict]] = {}
    for shard, m in sorted(found.items()):
        for key, entry in m["parts"].items():
            index = int(key)
            if index in listed:
                raise MergeError(f"--merge: part {index} is listed by shards "
                                 f"{listed[index][0].label} and {shard.label}")
            listed[index] = (shard, entry)
    if set(storage.intact_parts(out, {str(k): e for k, (_, e) in listed.items()})) != {
            str(k) for k in listed}:
        bad = sorted(set(map(str, listed)) - set(storage.intact_parts(
            out, {str(k): e for k, (_, e) in listed.items()})))
        raise MergeError(f"--merge: part {bad[0]} is missing or damaged (sha256); rerun its "
                         f"shard {listed[int(bad[0])][0].label} with --resume")
    frames = [pd.read_parquet(out / listed[i][1]["file"]) for i in sorted(listed)]
    runs = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    _check_rounds(runs, resolved)
    manifest = storage.new_manifest(resolved.digest, total)
    manifest["parts"] = {str(i): listed[i][1] for i in sorted(listed)}
    meta = {**meta, "shards": count}
    return runner.finish(resolved, out, manifest, meta)


def _check_rounds(runs: pd.DataFrame, resolved: cfg.Resolved) -> None:
    """Every (variant, round) of the run exactly once."""
    names = resolved.variant_names
    keys = (runs[["variant", "round"]].itertuples(index=False, name=None)
            if len(runs) else iter(()))
    seen: dict[tuple, int] = {}
    for key in keys:
        if key in seen:
            raise MergeError(f"--merge: round {key[1]} of variant {key[0]!r} is present twice")
        seen[key] = 1
    for name in names:
        for r in range(resolved.n_rounds):
            if (name, r) not in seen:
                raise MergeError(f"--merge: round {r} of variant {name!r} is missing")
    if len(seen) != len(names) * resolved.n_rounds:
        extra = next(k for k in seen if k[0] not in names or not 0 <= k[1] < resolved.n_rounds)
        raise MergeError(f"--merge: row of variant {extra[0]!r}, round {extra[1]} is not part "
                         "of the run")


def shard_rounds(resolved: cfg.Resolved, shard: Shard) -> np.ndarray:
    """The rounds shard ``shard`` plans (for reports and tests)."""
    size = resolved.config.chunk_size
    parts = shard_parts(runner.n_parts(resolved), shard)
    if not len(parts):
        return np.zeros(0, np.int64)
    return np.arange(parts.start * size, min(parts.stop * size, resolved.n_rounds))
