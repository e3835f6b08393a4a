"""Shards: one run's rounds split over processes or hosts that write one folder, then merged.

A run of ``P`` parts (``chunk_size`` rounds each) is split into ``N`` shards (``shard_work``).
With at least as many parts as shards, shard ``I`` (0-based) computes the contiguous block
of whole parts ``shard_parts(P, I, N)`` with the run's own part loop
(``runner.compute_parts``). With fewer parts than shards (``split_by_rounds``: e.g. 200
rounds of ``chunk_size`` 250 for 4 shards), blocks of whole parts would leave shards idle,
so the *rounds* are split instead: shard ``I`` plans the contiguous block of rounds
``shard_round_block(R, I, N)`` (sizes differ by at most one), each part's share of it a
*piece* (``Piece``) written as its own file; the merge joins a part's pieces into the
part file an unsharded run writes. A shard left with no rounds (fewer rounds than
shards) says so on stderr and finishes at once. Every shard writes only its own files,
so several writers share the folder safely (the file layout is ``jaxcr.storage``'s)::

    shards/shard-0001-of-0003.json   its manifest (``storage.new_manifest``): config
                                     digest, code version, run metadata, its finished
                                     parts or pieces (rows, sha256), when it ran
    shards/.lock-0001-of-0003        held (flock) by the process running that shard
    parts/part-00004.parquet         the parts of its block (global part indices)
    parts/part-00000.rounds-50-100.parquet   a piece: rounds 50..99 of part 0 (split runs)

``merge(folder)`` (``python -m jaxcr.experiment --merge DIR``) checks that all ``N``
shards finished, ran the same resolved config (digest) and code version (jaxcr version,
git commit and dirty flag), that every listed part or piece file is intact (sha256) and
that every (variant, round) of the run is present exactly once; then it writes
``manifest.json``, ``runs.parquet``, the trajectories and the summaries exactly as an
unsharded run does (``runner.finish``), so a merged sharded run is row for row the
unsharded one. (A piece plans fewer lanes at once than its whole part would: the paper's
readings give bitwise the same rows whatever the batch; the ``enveloping`` preset's may
differ in the last bits, docs/MODEL.md, "Numerics".)
A shard killed midway is rerun with ``--resume`` and continues from its finished parts.
"""

from __future__ import annotations

import os
import re
import socket
import sys
import time
import warnings
from pathlib import Path
from typing import NamedTuple, Sequence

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


def shard_round_block(n_rounds: int, shard: Shard) -> range:
    """The rounds of ``shard`` when the rounds are split (``split_by_rounds``): the
    ``I``-th of ``N`` contiguous blocks, sizes differing by at most one (empty only when
    the run has fewer rounds than shards)."""
    return range(shard.index * n_rounds // shard.count,
                 (shard.index + 1) * n_rounds // shard.count)


def split_by_rounds(resolved: cfg.Resolved, count: int) -> bool:
    """Whether ``count`` shards split the run's rounds rather than its parts: when it has
    fewer parts than shards (whole parts would leave shards with nothing to do)."""
    return runner.n_parts(resolved) < count


class Piece(NamedTuple):
    """Rounds ``start .. stop - 1`` of part ``part``: a shard's unit of work. ``whole``:
    the whole part (its manifest key is the part index and its file the part's, as an
    unsharded run writes it); else a piece of a part split over shards."""

    part: int
    start: int
    stop: int
    whole: bool

    @property
    def key(self) -> str:
        """The manifest key: ``"4"`` (a whole part) or ``"0:50-100"`` (a piece)."""
        return str(self.part) if self.whole else f"{self.part}:{self.start}-{self.stop}"

    @property
    def file(self) -> str:
        """Its file, relative to the folder (``storage.part_name`` for a whole part)."""
        if self.whole:
            return storage.part_name(self.part)
        return storage.part_name(self.part).replace(
            ".parquet", f".rounds-{self.start}-{self.stop}.parquet")

    @property
    def rounds(self) -> np.ndarray:
        return np.arange(self.start, self.stop, dtype=np.int64)


_PIECE_KEY = re.compile(r"^(\d+)(?::(\d+)-(\d+))?$")


def parse_key(key: str) -> Piece | None:
    """The ``Piece`` a shard manifest's key names (``None``: not a key of ours)."""
    m = _PIECE_KEY.match(str(key))
    if not m:
        return None
    if m[2] is None:
        return Piece(int(m[1]), -1, -1, True)  # a whole part: its rounds follow from it
    return Piece(int(m[1]), int(m[2]), int(m[3]), False)


def shard_work(resolved: cfg.Resolved, shard: Shard) -> list[Piece]:
    """What ``shard`` plans: its block of whole parts (``shard_parts``), or, when the run
    has fewer parts than shards, its block of rounds (``shard_round_block``) cut at the
    part boundaries into pieces."""
    size, n = resolved.config.chunk_size, resolved.n_rounds
    if not split_by_rounds(resolved, shard.count):
        return [Piece(p, p * size, min((p + 1) * size, n), True)
                for p in shard_parts(runner.n_parts(resolved), shard)]
    block = shard_round_block(n, shard)
    pieces = []
    for p in range(block.start // size if len(block) else 0,
                   -(-block.stop // size) if len(block) else 0):
        lo, hi = max(block.start, p * size), min(block.stop, (p + 1) * size)
        if lo < hi:
            pieces.append(Piece(p, lo, hi, False))
    return pieces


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


def _describe_work(resolved: cfg.Resolved, shard: Shard, work: Sequence[Piece]) -> str | None:
    """The stderr line a shard starts with when the run's rounds are split, or when it
    has nothing to do (``None``: neither)."""
    n_parts, size = runner.n_parts(resolved), resolved.config.chunk_size
    why = (f"the run has {resolved.n_rounds} rounds in {n_parts} part"
           f"{'s' if n_parts != 1 else ''} of chunk_size {size} for {shard.count} shards")
    if not work:
        return (f"shard {shard.label}: nothing to plan ({why}: fewer rounds than shards); "
                "it finishes at once")
    if not work[0].whole:
        return (f"shard {shard.label}: rounds {work[0].start}-{work[-1].stop - 1} ({why}, "
                "so the shards split the rounds)")
    return None


def run_shard(resolved: cfg.Resolved, out_dir: str | Path, shard: Shard,
              resume: bool = False, progress: bool = True) -> int:
    """Compute shard ``shard`` of ``resolved`` into ``out_dir`` (``shard_work``: whole
    parts through ``runner.compute_parts``, or pieces of parts); returns how many parts
    or pieces it has. Holds the shard's own lock while it runs; writes only its files and
    its manifest, which also records when it ran (``ran``: start and end, Unix seconds;
    pid, host). A shard with nothing to plan says so on stderr (also without
    ``progress``)."""
    started = time.time()
    out = Path(out_dir)
    check_shard_dir(out, resolved.digest, shard, resume)
    (out / storage.SHARDS).mkdir(parents=True, exist_ok=True)
    with storage.claim(out, lock=storage.shard_lock(shard)):
        check_shard_dir(out, resolved.digest, shard, resume)  # again, as the writer
        work = shard_work(resolved, shard)
        line = _describe_work(resolved, shard, work)
        if line is not None and (progress or not work):
            print(line, file=sys.stderr, flush=True)
        if not work or work[0].whole:
            manifest, _ = runner.compute_parts(resolved, out, resume, progress, shard=shard,
                                               parts=[w.part for w in work])
        else:
            manifest = _compute_pieces(resolved, out, resume, progress, shard, work)
        manifest["complete"] = True
        manifest["ran"] = {"started": started, "finished": time.time(), "pid": os.getpid(),
                           "host": socket.gethostname()}
        storage.write_manifest(out, manifest)
    return len(work)


def _compute_pieces(resolved: cfg.Resolved, out: Path, resume: bool, progress: bool,
                    shard: Shard, work: Sequence[Piece]) -> dict:
    """``runner.compute_parts`` for pieces of parts: every piece the shard's manifest does
    not list yet is planned (``runner.plan_rounds``) and written, then listed (the same
    order, so a listed piece exists complete). Progress: one line per piece."""
    report = lambda line: warnings.warn(line, runner.RecomputedPart, stacklevel=4)  # noqa: E731
    n_parts = runner.n_parts(resolved)
    manifest = storage.open_run(out, resolved.digest, n_parts, resume, report, shard=shard,
                                metadata=results.describe(resolved))
    done = {w.key for w in work} & set(manifest["parts"])
    if done and progress:
        print(f"resuming {out}: shard {shard.label}: {len(done)} of {len(work)} pieces "
              "already done", file=sys.stderr, flush=True)
    delay = float(os.environ.get("JAXCR_TEST_CHUNK_DELAY", "0") or 0)  # as compute_parts
    for piece in work:
        if piece.key in done:
            continue
        t0 = time.perf_counter()
        df = runner.plan_rounds(resolved, piece.rounds,
                                on_compile=runner.compile_reporter(progress))
        storage.atomic_write_parquet(out / piece.file, df)
        manifest["parts"][piece.key] = {"file": piece.file, "rows": int(len(df)),
                                        "sha256": storage.sha256_file(out / piece.file)}
        storage.write_manifest(out, manifest)
        if progress:
            print(f"shard {shard.label}: part {piece.part + 1}/{n_parts}, rounds "
                  f"{piece.start}-{piece.stop - 1}: {len(df)} rows, "
                  f"{time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
        if delay > 0:
            time.sleep(delay)
    return manifest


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
    listed: dict[str, tuple[Shard, dict]] = {}
    for shard, m in sorted(found.items()):
        for key, entry in m["parts"].items():
            piece = parse_key(key)
            if piece is None or not 0 <= piece.part < total:
                raise MergeError(f"--merge: shard {shard.label} lists {key!r}, not a part "
                                 f"or piece of this run's {total} parts")
            if key in listed:
                raise MergeError(f"--merge: part {key} is listed by shards "
                                 f"{listed[key][0].label} and {shard.label}")
            listed[key] = (shard, entry)
    good = storage.intact_parts(out, {k: e for k, (_, e) in listed.items()})
    if set(good) != set(listed):
        bad = sorted(set(listed) - set(good))
        raise MergeError(f"--merge: part {bad[0]} is missing or damaged (sha256); rerun its "
                         f"shard {listed[bad[0]][0].label} with --resume")
    order = sorted(listed, key=lambda k: (parse_key(k).part, parse_key(k).start))
    frames = {k: pd.read_parquet(out / listed[k][1]["file"]) for k in order}
    runs = pd.concat(list(frames.values()), ignore_index=True) if frames else pd.DataFrame()
    _check_rounds(runs, resolved)
    manifest = storage.new_manifest(resolved.digest, total)
    manifest["parts"] = _merged_parts(out, resolved, listed, frames)
    meta = {**meta, "shards": count}
    return runner.finish(resolved, out, manifest, meta)


def _merged_parts(out: Path, resolved: cfg.Resolved, listed: dict[str, tuple[Shard, dict]],
                  frames: dict[str, pd.DataFrame]) -> dict[str, dict]:
    """The merged run's manifest entries, one per part: a whole part's own entry, or the
    part's pieces joined (in ``runner.plan_rounds``'s order: variants, then rounds) and
    written as the part file an unsharded run writes. The rounds are checked already."""
    by_part: dict[int, list[str]] = {}
    for key in frames:
        by_part.setdefault(parse_key(key).part, []).append(key)
    entries = {}
    for part in sorted(by_part):
        keys = by_part[part]
        if len(keys) == 1 and parse_key(keys[0]).whole:
            entries[str(part)] = listed[keys[0]][1]
            continue
        df = results.sort_runs(pd.concat([frames[k] for k in keys], ignore_index=True),
                               resolved.variant_names)
        entries[str(part)] = storage.write_part(out, part, df)
    return entries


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
    work = shard_work(resolved, shard)
    if not work:
        return np.zeros(0, np.int64)
    return np.concatenate([w.rounds for w in work])
