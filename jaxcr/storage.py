"""Crash-safe result folders: atomic writes, the run manifest, parts, output-dir rules.

What the Parquet files hold (columns, metadata, summaries) is ``jaxcr.results``'s
contract; this module only makes sure every file appears whole or not at all.

Layout of an output directory::

    .lock                    held (flock) by the one process writing the folder, while it does
    manifest.json            config hash + finished parts (rows, sha256) + the run's metadata
                             (its config: ``--resume --out DIR`` alone), rewritten atomically
    shards/shard-0001-of-0003.json  a shard's manifest instead (``jaxcr.shards``): the same
                             keys plus its shard, the run's metadata and code version
    shards/.lock-0001-of-0003        held by the process running that shard
    parts/part-00000.parquet one chunk of rounds, all variants
    runs.parquet             all parts, sorted (written last)
    trajectories.parquet     per-step records (when configured)
    summary.csv, summary.md

Every file is written to a temporary file in the same folder and moved into place with
``os.replace``, so a reader (or a killed run) never sees a truncated file under its final
name. ``claim`` makes (and locks) a folder for one writer; ``staging``/``replace_dir``
let ``--overwrite`` build a new run beside the old one and swap it in only when done.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import functools
import hashlib
import json
import os
import re
import shutil
import tempfile
from pathlib import Path
from typing import Callable, Iterator, Sequence

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from jaxcr.errors import OutDirError

MANIFEST = "manifest.json"
PARTS = "parts"
SHARDS = "shards"
_SHARD_NAME = re.compile(r"^shard-(\d{4})-of-(\d{4})\.json$")
LOCK = ".lock"
_TMP_PREFIX = ".tmp-"



# ------------------------------------------------------------------------------ atomic writes


@functools.lru_cache(maxsize=1)
def _file_mode() -> int:
    """``0o666 & ~umask``: the mode files get (not mkstemp's 0o600). The umask is read
    once, on the first write (reading it means setting it: not at import)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


@contextlib.contextmanager
def _atomic_target(path: str | Path):
    """Yield a temp path beside ``path``; on success fsync and ``os.replace`` it there."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=_TMP_PREFIX + path.name + ".", dir=path.parent)
    os.close(fd)
    os.chmod(tmp, _file_mode())
    try:
        yield Path(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with _atomic_target(path) as tmp:
        tmp.write_bytes(data)


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_parquet(path: str | Path, df: pd.DataFrame,
                         schema_metadata: dict[bytes, bytes] | None = None) -> None:
    """Write ``df`` (no index) as Parquet atomically, adding ``schema_metadata`` to the
    schema's key-value metadata."""
    table = pa.Table.from_pandas(df, preserve_index=False)
    if schema_metadata:
        table = table.replace_schema_metadata({**(table.schema.metadata or {}),
                                               **schema_metadata})
    with _atomic_target(path) as tmp:
        pq.write_table(table, tmp)


def sha256_file(path: str | Path) -> str:
    """Hex sha256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


# ------------------------------------------------------------------------------ manifest


def part_name(index: int) -> str:
    """Relative path of part ``index``: ``parts/part-00000.parquet``."""
    return f"{PARTS}/part-{index:05d}.parquet"


def shard_stem(shard: tuple[int, int]) -> str:
    """``"0001-of-0003"``: the name part of shard ``(index, count)``'s files."""
    return f"{shard[0]:04d}-of-{shard[1]:04d}"


def manifest_path(out_dir: str | Path, shard: Sequence[int] | None = None) -> Path:
    """Where a run's manifest lives: ``manifest.json``, or for shard ``(index, count)``
    ``shards/shard-IIII-of-NNNN.json``."""
    if shard is None:
        return Path(out_dir) / MANIFEST
    return Path(out_dir) / SHARDS / f"shard-{shard_stem(tuple(shard))}.json"


def shard_lock(shard: tuple[int, int]) -> str:
    """The lock file (relative to the folder) held by the process running ``shard``."""
    return f"{SHARDS}/.lock-{shard_stem(shard)}"


def read_manifest(out_dir: str | Path, shard: Sequence[int] | None = None) -> dict | None:
    """The manifest of ``out_dir`` (or of its shard ``shard``) or None (missing or
    unreadable)."""
    try:
        return json.loads(manifest_path(out_dir, shard).read_text())
    except (OSError, ValueError):
        return None


def shard_manifests(out_dir: str | Path) -> dict[tuple[int, int], dict]:
    """Every readable shard manifest of the folder, by ``(index, count)``."""
    found = {}
    folder = Path(out_dir) / SHARDS
    if folder.is_dir():
        for p in sorted(folder.iterdir()):
            m = _SHARD_NAME.match(p.name)
            if m:
                with contextlib.suppress(OSError, ValueError):
                    found[(int(m[1]), int(m[2]))] = json.loads(p.read_text())
    return found


def write_manifest(out_dir: str | Path, manifest: dict) -> None:
    """Rewrite the manifest atomically (a shard's in its own file: ``manifest_path``)."""
    write_json(manifest_path(out_dir, manifest.get("shard")), manifest)


#: The metadata keys that name the code a run ran (a merge refuses shards of mixed code).
CODE_KEYS = ("jaxcr_version", "git_commit", "git_dirty")


def new_manifest(config_hash: str, n_parts: int, shard: tuple[int, int] | None = None,
                 metadata: dict | None = None) -> dict:
    """An empty manifest for a run of ``n_parts`` parts: ``config_hash``, ``n_parts``,
    ``parts`` (index -> file, rows, sha256), ``complete``, and the run's ``metadata`` when
    given (``results.describe``: its config, so ``--resume --out DIR`` alone can rerun it
    before ``runs.parquet`` exists). A shard's also holds ``shard`` ``[index, count]`` and
    its ``code`` (``CODE_KEYS``)."""
    manifest = {"config_hash": config_hash, "n_parts": n_parts, "parts": {}, "complete": False}
    if metadata is not None:
        manifest["metadata"] = metadata
    if shard is not None:
        meta = metadata or {}
        manifest.update(shard=list(shard), metadata=meta,
                        code={k: meta.get(k) for k in CODE_KEYS})
    return manifest


def write_json(path: str | Path, data: dict) -> None:
    """Write ``data`` as JSON atomically (a manifest)."""
    atomic_write_text(path, json.dumps(data, indent=1, sort_keys=True))


def write_part(out_dir: str | Path, index: int, df: pd.DataFrame) -> dict:
    """Write part ``index`` atomically; returns its manifest entry (file, rows, sha256)."""
    rel = part_name(index)
    atomic_write_parquet(Path(out_dir) / rel, df)
    return {"file": rel, "rows": int(len(df)), "sha256": sha256_file(Path(out_dir) / rel)}


def record_part(out_dir: str | Path, manifest: dict, index: int, df: pd.DataFrame) -> None:
    """Write part ``index`` atomically, then the manifest that lists it (in that order,
    so a listed part always exists complete)."""
    manifest["parts"][str(index)] = write_part(out_dir, index, df)
    write_manifest(out_dir, manifest)


def part_problem(out_dir: str | Path, entry: dict) -> str | None:
    """Why a listed part cannot be used (``None``: its file exists with its sha256)."""
    path = Path(out_dir) / entry["file"]
    if not path.is_file():
        return "is missing"
    if sha256_file(path) != entry["sha256"]:
        return f"does not match its sha256 in {MANIFEST} (corrupt or changed)"
    return None


def intact_parts(out_dir: str | Path, parts: dict,
                 report: Callable[[str], None] | None = None) -> dict:
    """The entries of ``parts`` (index -> entry) whose files are intact; ``report`` gets
    one line naming each other one."""
    good = {}
    for key, entry in parts.items():
        why = part_problem(out_dir, entry)
        if why is None:
            good[key] = entry
        elif report is not None:
            report(f"{Path(out_dir) / entry['file']}: {why}; recomputing part {key}")
    return good


def read_part(out_dir: str | Path, manifest: dict, index: int) -> pd.DataFrame:
    """A finished part as a DataFrame."""
    return pd.read_parquet(Path(out_dir) / manifest["parts"][str(index)]["file"])


# ------------------------------------------------------------------------------ output dir


def holds_files(path: Path) -> bool:
    """Whether the folder holds anything but a (possibly stale) lock file."""
    return path.is_dir() and any(p.name != LOCK for p in path.iterdir())


def _first_existing(path: Path) -> Path:
    """``path`` or its nearest ancestor that exists (``os.path.lexists``)."""
    path = Path(os.path.abspath(path))
    while not os.path.lexists(path) and path != path.parent:
        path = path.parent
    return path


def check_out_dir(out_dir: str | Path, config_hash: str, resume: bool,
                  overwrite: bool = False) -> None:
    """Refuse output dirs that cannot hold this run (``OutDirError``); touches nothing.

    The path must be non-empty and its nearest existing ancestor a directory. An existing
    non-empty directory needs ``resume`` (its manifest must have the same config hash) or
    ``overwrite`` (it must be a jaxcr run: it has a readable manifest). A missing or empty
    directory is always fine. The permission to write in the nearest existing folder is
    checked here (``os.access``); whether the folder can really be made and written is
    found out by ``claim``.
    """
    if str(out_dir) == "":
        raise OutDirError("--out: expected a folder path, got ''")
    if resume and overwrite:
        raise OutDirError("--out: expected --resume or --overwrite, got both")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OutDirError(f"--out: {out} exists and is not a directory")
    base = _first_existing(out)
    if not base.is_dir():
        raise OutDirError(f"--out: cannot create {out}: {base} is not a directory")
    if not os.access(base, os.W_OK | os.X_OK):
        what = "write in" if base == Path(os.path.abspath(out)) else "create"
        raise OutDirError(f"--out: cannot {what} {out}: no write permission in {base}")
    if not holds_files(out):
        return
    if overwrite:
        if read_manifest(out) is None:
            raise OutDirError(
                f"--out: {out} holds files but no readable {MANIFEST}; --overwrite replaces "
                "only a jaxcr run folder"
            )
        return
    if not resume:
        raise OutDirError(
            f"--out: {out} already holds a run; pass --resume to continue it, --overwrite "
            "to replace it, or choose another --out"
        )
    manifest = read_manifest(out)
    if manifest is None:
        raise OutDirError(
            f"--out: {out} holds files but no readable {MANIFEST}; cannot --resume it"
        )
    if manifest.get("config_hash") != config_hash:
        raise OutDirError(
            f"--out: {out} holds a run of a different config "
            f"(hash {str(manifest.get('config_hash'))[:12]}, "
            f"this config {config_hash[:12]}); --resume needs the same config and --set values"
        )


def open_run(out_dir: str | Path, config_hash: str, n_parts: int, resume: bool,
             report: Callable[[str], None] | None = None,
             shard: tuple[int, int] | None = None, metadata: dict | None = None) -> dict:
    """Create or reopen ``out_dir`` (call ``check_out_dir`` first); returns the manifest
    (the run's, or shard ``shard``'s, made with ``metadata``: ``new_manifest``).

    On resume, parts whose file is missing or whose sha256 differs from the manifest are
    dropped (they will be recomputed; ``report`` gets one line naming each). An unsharded
    run also removes files in ``parts/`` that its manifest does not list and leftover
    temp files; a shard leaves them (other shards write beside it).
    """
    out = Path(out_dir)
    (out / PARTS).mkdir(parents=True, exist_ok=True)
    manifest = read_manifest(out, shard) if resume else None
    if manifest is None or manifest.get("config_hash") != config_hash:
        manifest = new_manifest(config_hash, n_parts, shard, metadata)
    good = intact_parts(out, manifest["parts"], report)
    manifest["parts"] = good
    manifest["complete"] = False
    if shard is None:
        listed = {Path(e["file"]).name for e in good.values()}
        stray = [p for p in out.iterdir() if p.name.startswith(_TMP_PREFIX)]
        for path in list((out / PARTS).iterdir()) + stray:
            if path.is_file() and path.name not in listed:
                path.unlink()
    write_manifest(out, manifest)
    return manifest


def finished_parts(manifest: dict) -> set[int]:
    """Indices of the parts the manifest lists as finished."""
    return {int(k) for k in manifest["parts"]}


# ------------------------------------------------------------------------------ one writer


def _reason(exc: OSError) -> str:
    return exc.strerror or errno.errorcode.get(exc.errno or 0, str(exc))


def _lock_file(path: Path, what: str = "--out", folder: Path | None = None) -> int:
    """An fd of ``path`` holding its exclusive ``flock``; ``OutDirError`` if another
    process holds it. A lock file unlinked (released) between our open and our lock is
    opened again, so two writers never hold locks on different files of one name."""
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, _file_mode())
        except OSError as exc:
            raise OutDirError(f"{what}: cannot write in {path.parent}: {_reason(exc)}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
            os.close(fd)
            if exc.errno in (errno.EAGAIN, errno.EACCES):
                where = folder if folder is not None else path.parent
                held = "" if path.name == LOCK else f" ({path.name})"
                raise OutDirError(
                    f"{what}: {where} is being written by another process{held} (pid "
                    f"{holder}); wait for it to finish or choose another --out") from None
            raise OutDirError(f"{what}: cannot lock {path}: {_reason(exc)}") from None
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(path))
        except FileNotFoundError:
            same = False
        if same:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            return fd
        os.close(fd)


@contextlib.contextmanager
def claim(out_dir: str | Path, lock: str = LOCK, what: str = "--out") -> Iterator[Path]:
    """Create ``out_dir`` (and its parents) and hold its lock file ``lock`` (a path
    relative to it; default ``.lock``: the one writer of the folder; a shard holds its
    own) while the block runs. ``OutDirError`` (one line, starting ``what:``) if it
    cannot be created or written, or another process holds the lock.

    The lock is an ``flock``, so the kernel drops it when the process ends, however it
    ends: a lock file left behind by a killed run is stale and simply taken over. On
    leaving, the lock file is removed, and so are the folders this call created if they
    hold nothing else (a run that failed before writing leaves no folder behind).
    """
    out = Path(out_dir)
    created = []
    for parent in reversed([out, *out.parents]):
        if not os.path.lexists(parent):
            try:
                os.mkdir(parent)
            except FileExistsError:
                continue
            except OSError as exc:
                _remove_empty(created)
                raise OutDirError(f"--out: cannot create {parent}: {_reason(exc)}") from None
            created.append(parent)
    if not out.is_dir():
        raise OutDirError(f"--out: {out} exists and is not a directory")
    try:
        fd = _lock_file(out / lock, what, out)
    except OutDirError:
        _remove_empty(created)
        raise
    try:
        yield out
    finally:
        with contextlib.suppress(OSError):
            if os.path.samestat(os.fstat(fd), os.stat(out / lock)):
                os.unlink(out / lock)  # before unlocking: a waiting writer re-opens
        os.close(fd)
        _remove_empty(created)


def _remove_empty(folders: list[Path]) -> None:
    """Remove the folders (deepest first) that are empty."""
    for path in reversed(folders):
        with contextlib.suppress(OSError):
            os.rmdir(path)


def staging(out_dir: str | Path) -> Path:
    """A fresh, empty sibling folder of ``out_dir`` to build a replacement run in."""
    out = Path(out_dir)
    return Path(tempfile.mkdtemp(prefix=f".{out.name}.new-", dir=out.parent))


def replace_dir(new: str | Path, out_dir: str | Path) -> None:
    """Put folder ``new`` in the place of folder ``out_dir`` and delete the old one.

    Two renames in one directory: ``out_dir`` is moved aside, ``new`` moved in, and only
    then is the old run deleted, so a failure leaves the old run (moved back) or the new
    one, never a mixture.
    """
    new, out = Path(new), Path(out_dir)
    old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
    os.rmdir(old)
    os.rename(out, old)
    try:
        os.rename(new, out)
    except BaseException:
        os.rename(old, out)
        raise
    shutil.rmtree(old, ignore_errors=True)
