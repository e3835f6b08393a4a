"""The repeat timer the benchmarks share (import it after ``runtime.configure``)."""

from __future__ import annotations

import time

import jax


def timed(fn, repeat: int) -> list[float]:
    """Wall seconds of ``repeat`` calls of ``fn``, each waited for
    (``jax.block_until_ready``)."""
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        out.append(time.perf_counter() - t0)
    return out
