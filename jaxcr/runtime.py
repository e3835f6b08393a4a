"""JAX's process-wide settings, set in one place: precision, FMA, matmul precision, CPU
devices, the persistent compilation cache.

``configure`` is called by the command-line tools (after parsing, before the first
array) and by the benchmarks; ``jaxcr.api`` uses ``scope`` instead, which sets precision
and matmul precision only inside a ``with`` block and leaves the caller's JAX
configuration as it was. Nothing else in jaxcr changes JAX's configuration.
"""

from __future__ import annotations

import contextlib
import importlib.util
import os
from pathlib import Path
from typing import Iterator, NamedTuple

import jax

#: XLA flag that compiles CPU code without fused multiply-add (see ``configure``).
NO_FMA_FLAG = "--xla_cpu_max_isa=AVX"
#: XLA flag that splits a CPU host into this many JAX devices (``set_cpu_devices``).
CPU_DEVICES_FLAG = "--xla_force_host_platform_device_count"
#: Environment variable that overrides the config's compilation cache: ``0``/``off``
#: switches it off, ``1``/``on`` uses the default folder, anything else is the folder.
CACHE_ENV = "JAXCR_COMPILATION_CACHE"
#: Upper bound of the cache folder (least recently used entries go first).
CACHE_MAX_BYTES = 2 << 30


class Runtime(NamedTuple):
    """What ``configure`` put in force.

    Attributes:
      x64: float64 arrays are enabled.
      cpu_fma_disabled: CPU code is compiled without FMA (``NO_FMA_FLAG`` applies).
      cache_dir: the persistent compilation cache folder, or ``None`` (off).
      cpu_devices: JAX devices a CPU host is split into (``None``: XLA's default, one).
    """

    x64: bool
    cpu_fma_disabled: bool
    cache_dir: str | None = None
    cpu_devices: int | None = None


def backends_started() -> bool:
    """Whether JAX's backends (and so XLA's flags) are already fixed in this process."""
    try:
        from jax._src import xla_bridge

        return bool(xla_bridge.backends_are_initialized())
    except (ImportError, AttributeError):  # private API moved: assume not started yet
        return False


def fma_disabled() -> bool:
    """Whether ``NO_FMA_FLAG`` is in this process's ``XLA_FLAGS``."""
    return NO_FMA_FLAG in os.environ.get("XLA_FLAGS", "").split()


def disable_cpu_fma() -> bool:
    """Add ``NO_FMA_FLAG`` to ``XLA_FLAGS`` if the backends have not started and the user
    set no ``xla_cpu_max_isa`` of their own; returns whether the flag is in force.

    XLA contracts ``a*b+c`` into FMA in vectorised loops but not in their scalar
    remainders, so with FMA a round's last bits (and, through the planner's sensitivity,
    sometimes its outcome) depend on which batch it ran in. Without FMA every round is
    bitwise the same however it is batched.
    """
    flags = os.environ.get("XLA_FLAGS", "")
    if "xla_cpu_max_isa" in flags or backends_started():
        return fma_disabled()
    os.environ["XLA_FLAGS"] = f"{flags} {NO_FMA_FLAG}".strip()
    return True


def _flag_value(name: str) -> str | None:
    for flag in os.environ.get("XLA_FLAGS", "").split():
        if flag.split("=")[0] == name:
            return flag.split("=", 1)[1] if "=" in flag else ""
    return None


def default_cpu_devices() -> int:
    """JAX devices per CPU host by default: one per core this process may use (the
    engine deals plans over devices; each device's loop runs on its own thread)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def set_cpu_devices(n: int | None) -> int | None:
    """Split the CPU host into ``n`` JAX devices (``None``: ``default_cpu_devices``) if the
    backends have not started and ``XLA_FLAGS`` sets no count of its own; returns the
    count in force (``None``: XLA's default of one). No effect on GPU devices."""
    own = _flag_value(CPU_DEVICES_FLAG)
    if own is not None or backends_started():
        return int(own) if own else None
    n = default_cpu_devices() if n is None else int(n)
    if n < 1:
        raise ValueError(f"cpu_devices: expected an integer >= 1, got {n}")
    if n > 1:
        flags = os.environ.get("XLA_FLAGS", "")
        os.environ["XLA_FLAGS"] = f"{flags} {CPU_DEVICES_FLAG}={n}".strip()
        return n
    return None


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/jaxcr/xla`` (``~/.cache/jaxcr/xla`` when it is not set)."""
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "jaxcr" / "xla"


def cache_dir(enabled: bool = True, path: str | None = None) -> str | None:
    """The compilation cache folder a run uses: ``CACHE_ENV`` if set, else ``path`` when
    ``enabled`` -- by default a folder JAX was already given (``JAX_COMPILATION_CACHE_DIR``),
    else ``default_cache_dir``; ``None`` is off."""
    env = os.environ.get(CACHE_ENV, "").strip()
    if env.lower() in ("0", "off", "false", "no"):
        return None
    if env and env.lower() not in ("1", "on", "true", "yes"):
        return str(Path(env).expanduser())
    if not (enabled or env):
        return None
    if path:
        return str(Path(path).expanduser())
    return jax.config.jax_compilation_cache_dir or str(default_cache_dir())


def enable_compilation_cache(folder: str | None) -> str | None:
    """Keep every compiled program in ``folder`` (``None``: leave the cache off).

    JAX keys an entry by the program, the JAX/XLA versions, the backend and the XLA
    flags, so a changed flag or version never loads a stale program. With ``filelock``
    installed (a dependency of jaxcr) the folder is bounded by ``CACHE_MAX_BYTES`` and
    every read and write holds a file lock, so processes may share it; without, JAX
    skips an entry it cannot read and compiles again.
    """
    if folder is None:
        return None
    jax.config.update("jax_compilation_cache_dir", folder)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    if importlib.util.find_spec("filelock") is not None:
        jax.config.update("jax_compilation_cache_max_size", CACHE_MAX_BYTES)
    return folder


PRECISIONS = ("auto", "float32", "float64")


def effective_precision(precision: str) -> str:
    """``"auto"`` -> ``"float64"`` on CPU, ``"float32"`` on accelerators (where float64
    is many times slower); ``"float32"``/``"float64"`` as given. ``"auto"`` asks JAX for
    its default backend, which starts the backends (call ``disable_cpu_fma`` first)."""
    if precision not in PRECISIONS:
        raise ValueError(f"precision: expected one of {PRECISIONS}, got {precision!r}")
    if precision != "auto":
        return precision
    return "float64" if jax.default_backend() == "cpu" else "float32"


def configure(precision: str = "float64", cpu_fma: bool = False,
              compilation_cache: bool = True, compilation_cache_dir: str | None = None,
              cpu_devices: int | None = None) -> Runtime:
    """Set JAX up for a jaxcr run.

    Args:
      precision: ``"float64"`` enables x64 (call before any array exists);
        ``"float32"`` leaves JAX's default; ``"auto"``: ``effective_precision``.
      cpu_fma: ``False`` (default) compiles CPU code without FMA (``disable_cpu_fma``);
        only effective before JAX's backends start.
      compilation_cache, compilation_cache_dir: the persistent compilation cache
        (``cache_dir``, ``enable_compilation_cache``).
      cpu_devices: JAX devices per CPU host (``set_cpu_devices``; before the backends start).

    Matmul precision is pinned to ``highest`` so GPUs do not silently use TF32.
    """
    if precision not in PRECISIONS:
        raise ValueError(f"precision: expected one of {PRECISIONS}, got {precision!r}")
    no_fma = fma_disabled() if cpu_fma else disable_cpu_fma()
    devices = set_cpu_devices(cpu_devices)
    if effective_precision(precision) == "float64":  # "auto" starts the backends: last flag set
        jax.config.update("jax_enable_x64", True)
    jax.config.update("jax_default_matmul_precision", "highest")
    folder = enable_compilation_cache(cache_dir(compilation_cache, compilation_cache_dir))
    return Runtime(bool(jax.config.jax_enable_x64), no_fma, folder, devices)


def configure_engine(precision: str, engine, cpu_devices: int | None = None) -> Runtime:
    """``configure`` from a config's ``engine`` section (``config.Engine``): the one
    reader of its process half (``cpu_fma``, ``compilation_cache``,
    ``compilation_cache_dir``, ``cpu_devices``; the scheduling half is
    ``runner.settings``'s). ``cpu_devices`` overrides the section's when it sets none (a
    Ray worker's own CPUs)."""
    devices = engine.cpu_devices or cpu_devices
    return configure(precision, engine.cpu_fma, engine.compilation_cache,
                     engine.compilation_cache_dir, devices)


@contextlib.contextmanager
def scope(precision: str = "float64") -> Iterator[Runtime]:
    """JAX set up for a jaxcr computation inside a ``with`` block only (``jaxcr.api``).

    Inside, x64 is on for ``"float64"`` (off for ``"float32"``) and matmul precision is
    ``highest``; both are restored on leaving (``jax.enable_x64``,
    ``jax.default_matmul_precision``). CPU code is compiled without FMA as in the CLI
    (``disable_cpu_fma``) if JAX's backends have not started yet; that flag is
    process-wide and cannot be undone, and ``Runtime.cpu_fma_disabled`` says whether it
    is in force.
    """
    no_fma = disable_cpu_fma()
    x64 = effective_precision(precision) == "float64"
    with jax.enable_x64(x64), jax.default_matmul_precision("highest"):
        yield Runtime(x64, no_fma)
