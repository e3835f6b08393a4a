"""Provenance: what a run records about itself (config, versions, machine, git state).

``describe(resolved)`` is the metadata both tables of a result folder carry
(``schema.write_table``); the reader (``results.load``) rebuilds the run from it.
"""

from __future__ import annotations

import datetime as _dt
import os
import subprocess
from importlib import metadata as _pkg
from pathlib import Path

import jax

from jaxcr import runtime
from jaxcr.config import Resolved


def _git() -> tuple[str | None, bool | None]:
    """(commit, dirty) of the repository holding this package, or (None, None)."""
    here = str(Path(__file__).resolve().parent)
    try:
        run = lambda *a: subprocess.run(  # noqa: E731
            ["git", "-C", here, *a], capture_output=True, text=True, timeout=10, check=True
        ).stdout.strip()
        return run("rev-parse", "HEAD"), bool(run("status", "--porcelain", "--untracked-files=no"))
    except (OSError, subprocess.SubprocessError):
        return None, None


def _version(package: str) -> str | None:
    try:
        return _pkg.version(package)
    except _pkg.PackageNotFoundError:
        return None


def describe(resolved: Resolved) -> dict:
    """The run's metadata: resolved config and variants, versions, backend, git state."""
    commit, dirty = _git()
    flags = os.environ.get("XLA_FLAGS") or None
    return {
        "config": resolved.config.model_dump(mode="python"),
        "config_hash": resolved.digest,
        "variants": [v.to_dict() for v in resolved.variants],
        "jaxcr_version": _version("jaxcr"),
        "jax_version": jax.__version__,
        "jaxlib_version": _version("jaxlib"),
        "backend": jax.default_backend(),
        "device_count": jax.device_count(),
        "xla_flags": flags,
        "cpu_fma_disabled": runtime.fma_disabled(),
        "dtype": resolved.precision,
        "seed": resolved.config.seed,
        "git_commit": commit,
        "git_dirty": dirty,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    }
