"""Traced programs kept on disk, so a warm start skips tracing (issue 21).

Before the persistent compilation cache can be asked for a compiled program, JAX traces
the Python function (runs the planner symbolically and records it) and lowers it to
StableHLO: for the ``enveloping`` planner loop that is seconds in every process, cache
or not. ``lower`` keeps, beside the compilation cache, the traced and lowered program
itself (``jax.export``, serialized) under a key of everything that determines it, and a
later process deserializes it instead of tracing. Both the process that exports and the
ones that load compile the same exported module, so the compiled form of a warm start
comes from the compilation cache as before.

The key (``key``) is a SHA-256 of: jaxcr's own source files (every ``.py`` of the
package: a changed line of the planner is a new key), JAX's, jaxlib's and numpy's
versions, the tracing settings that change a program (float64, the default matmul
precision, ``XLA_FLAGS``, the backend and its device count), the program's ``name`` and its
``static`` settings (for the planner: the robot and the options the lane functions
close over, pickled), and the arguments' tree structure, shapes, dtypes and shardings.
A program whose settings cannot be pickled is not kept (``static=None``: always traced).

Files: ``<compilation cache folder>-exported/<name>-<key>.jaxexport`` (``folder``), a
pickle of the serialized module and its output tree structure (the same trust as the
compilation cache beside it, whose entries are machine code), written to a temporary
name and renamed, so concurrent writers never leave a partial file; a file that cannot
be read or deserialized is traced again and overwritten. The folder keeps the newest
``MAX_FILES`` files within ``MAX_BYTES``. Off when the compilation cache is off, or with
``JAXCR_WARM_START=0``.
"""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
import re
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

import jax
import numpy as np
from jax import export

#: Environment variable: ``0``/``off`` switches the exported-program store off.
ENV = "JAXCR_WARM_START"
SUFFIX = "-exported"  #: the store's folder is the compilation cache's plus this
MAX_FILES = 64  #: files the store keeps (newest first)
MAX_BYTES = 1 << 30  #: bytes the store keeps (newest first)
FORMAT = 1  #: the file layout's version (part of every key)


def folder() -> Path | None:
    """The store: the persistent compilation cache's folder with ``SUFFIX`` appended
    (``None`` when that cache is off or ``ENV`` says off)."""
    if os.environ.get(ENV, "").strip().lower() in ("0", "off", "false", "no"):
        return None
    cache = _cache_dir()
    return Path(str(cache).rstrip("/\\") + SUFFIX) if cache else None


def _cache_dir() -> str | None:
    return jax.config.jax_compilation_cache_dir


@functools.cache
def source_digest() -> str:
    """SHA-256 of every ``.py`` file of the jaxcr package (path and contents)."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def _dtype(a):
    return a.dtype if hasattr(a, "dtype") else np.asarray(a).dtype


def _sharding(a):
    """A committed array's sharding; ``None`` for host values and uncommitted arrays
    (the program may place them anywhere, as ``jax.jit`` would)."""
    return a.sharding if getattr(a, "committed", False) else None


def _signature(leaves) -> tuple:
    return tuple((tuple(np.shape(a)), str(_dtype(a)), str(_sharding(a))) for a in leaves)


def key(name: str, static: Any, tree, leaves, donate: tuple[int, ...] = ()) -> str | None:
    """The store's key of program ``name`` with ``static`` settings for arguments of
    ``tree`` structure and ``leaves`` (module docstring); ``None`` when ``static`` is
    ``None`` or cannot be pickled."""
    if static is None:
        return None
    try:
        settings = pickle.dumps(static, protocol=4)
    except (pickle.PicklingError, TypeError, AttributeError):
        return None
    import jaxlib

    backend = jax.default_backend()
    context = (FORMAT, name, str(tree), _signature(leaves), donate, jax.__version__,
               jaxlib.__version__, np.__version__, bool(jax.config.jax_enable_x64),
               str(jax.config.jax_default_matmul_precision),
               os.environ.get("XLA_FLAGS", ""), backend, jax.device_count(backend))
    h = hashlib.sha256(source_digest().encode())
    h.update(settings)
    h.update(repr(context).encode())
    return h.hexdigest()


def _path(where: Path, name: str, digest: str) -> Path:
    slug = re.sub(r"[^A-Za-z0-9]+", "-", name).strip("-") or "program"
    return where / f"{slug}-{digest[:32]}.jaxexport"


def _load(path: Path):
    """``(Exported, out_tree)`` from ``path``, or ``None`` (missing, partial, corrupt,
    or written by another layout)."""
    try:
        blob = path.read_bytes()
        fmt, module, out_tree = pickle.loads(blob)
        if fmt != FORMAT:
            return None
        return export.deserialize(bytearray(module)), out_tree
    except Exception:  # noqa: BLE001 -- any unreadable file is traced again
        return None


def _save(path: Path, exported, out_tree) -> None:
    """Write atomically (a temporary file renamed into place), then prune the folder;
    a store that cannot be written is skipped (the run goes on)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        blob = pickle.dumps((FORMAT, bytes(exported.serialize()), out_tree), protocol=4)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".jaxexport")
        with os.fdopen(fd, "wb") as f:
            f.write(blob)
        os.replace(tmp, path)
        _prune(path.parent)
    except (OSError, ImportError, ValueError, TypeError, pickle.PicklingError):
        return  # (ImportError: serialization needs flatbuffers)


def _prune(where: Path) -> None:
    files = sorted(where.glob("*.jaxexport"), key=lambda p: p.stat().st_mtime, reverse=True)
    total = 0
    for i, p in enumerate(files):
        total += p.stat().st_size
        if i >= MAX_FILES or total > MAX_BYTES:
            p.unlink(missing_ok=True)


class Lowered:
    """A lowered program of pytree arguments: ``compile()`` gives a callable of the same
    arguments returning the program's output pytree (``out_tree``; ``None``: ``lowered``
    is a plain ``jax.jit`` lowering, which takes and returns the pytrees itself)."""

    def __init__(self, lowered, out_tree=None):
        self.lowered, self.out_tree = lowered, out_tree

    def compile(self) -> Callable:
        compiled, out_tree = self.lowered.compile(), self.out_tree
        if out_tree is None:
            return compiled

        def run(*args):
            return jax.tree.unflatten(out_tree, compiled(*jax.tree.leaves(args)))

        return run


def _export(fn: Callable, tree, leaves):
    """``(Exported, out_tree)`` of ``fn`` traced on the flat ``leaves``."""
    out_trees = []

    def flat(*xs):
        out_leaves, out_tree = jax.tree.flatten(fn(*jax.tree.unflatten(tree, xs)))
        out_trees.append(out_tree)
        return out_leaves

    specs = [jax.ShapeDtypeStruct(np.shape(a), _dtype(a), sharding=_sharding(a))
             for a in leaves]
    exported = export.export(jax.jit(flat))(*specs)
    return exported, out_trees[-1]


def lower(fn: Callable, args: tuple, name: str, static: Any,
          donate_argnums: tuple[int, ...] = ()) -> tuple[Lowered, float, bool]:
    """``fn(*args)`` lowered through ``jax.export``: ``(lowered, seconds, from_store)``.

    The exported module comes from the store when it holds this program (``key``), and
    is traced and written there otherwise; ``seconds`` is the time to get it (tracing,
    or reading). Every process compiles the exported module, store or not, so a
    program is the same whether it was traced here or read. ``fn``: a function of
    pytrees (jitted or not; a ``shard_map`` inside is kept); ``donate_argnums``:
    arguments whose buffers the program may reuse. A program ``jax.export`` refuses
    (a custom call outside its stable list, say) is lowered as plain ``jax.jit``."""
    leaves, tree = jax.tree.flatten(args)
    counts = [len(jax.tree.leaves(a)) for a in args]
    starts = np.concatenate([[0], np.cumsum(counts)]).astype(int)
    donate = tuple(int(i) for a in donate_argnums for i in range(starts[a], starts[a + 1]))
    where = folder()
    digest = None if where is None else key(name, static, tree, leaves, donate)
    path = None if digest is None else _path(where, name, digest)
    t0 = time.perf_counter()
    got = None if path is None else _load(path)
    from_store = got is not None
    if got is None:
        try:
            got = _export(fn, tree, leaves)
        except Exception:  # noqa: BLE001 -- not exportable: the plain way (same errors)
            lowered = jax.jit(fn, donate_argnums=donate_argnums).lower(*args)
            return Lowered(lowered), time.perf_counter() - t0, False
        if path is not None:
            _save(path, *got)
    exported, out_tree = got
    seconds = time.perf_counter() - t0
    lowered = jax.jit(exported.call, donate_argnums=donate).lower(*leaves)
    return Lowered(lowered, out_tree), seconds, from_store


class _Jitted:
    """``jit``'s callable: one program per argument signature, each from ``lower``."""

    def __init__(self, fn: Callable, name: str, static: Any):
        self.fn, self.name, self.static, self.programs = fn, name, static, {}

    def __call__(self, *args):
        leaves, tree = jax.tree.flatten(args)
        sig = (tree, _signature(leaves))
        program = self.programs.get(sig)
        if program is None:
            program = lower(self.fn, args, self.name, self.static)[0].compile()
            self.programs[sig] = program
        return program(*args)


def jit(fn: Callable, name: str, static: Any) -> Callable:
    """``jax.jit(fn)`` for positional pytree arguments, its traced form kept on disk
    (``lower``) under ``name`` and ``static`` (what ``fn`` closes over)."""
    return _Jitted(fn, name, static)
