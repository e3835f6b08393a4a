"""Test configuration: float64 everywhere (the oracles are compared to 1e-10), and CPU code
without fused multiply-add, as the experiment CLI compiles it by default
(``engine.cpu_fma: false``), so batched-versus-single comparisons can be exact.

Compiled programs persist between test sessions in ``JAXCR_TEST_CACHE`` (default
``.pytest_cache/jaxcr-xla`` in the repository; ``0``: off), for this process and, through
``JAXCR_COMPILATION_CACHE``, for the CLI runs the tests start
(``benchmarks/startup.py --suite`` times the suite cold and warm)."""

import os
from pathlib import Path

if "xla_cpu_max_isa" not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_cpu_max_isa=AVX").strip()

_CACHE = os.environ.get("JAXCR_TEST_CACHE") or str(
    Path(__file__).resolve().parents[1] / ".pytest_cache" / "jaxcr-xla")
if _CACHE != "0":
    os.environ.setdefault("JAXCR_COMPILATION_CACHE", _CACHE)

import jax  # noqa: E402  (after XLA_FLAGS: the flag is read when the backend starts)

from jaxcr import runtime  # noqa: E402

jax.config.update("jax_enable_x64", True)
runtime.enable_compilation_cache(runtime.cache_dir())


# ------------------------------------------------------------ compiled programs' memory
# Every compiled (or cache-loaded) XLA:CPU program keeps a few memory mappings alive while
# a jit cache holds it. One pytest process compiles thousands of programs; left alone the
# mappings pass Linux's vm.max_map_count (65530 by default) and the next mapping fails:
# the process dies with SIGSEGV inside XLA (CI did, 80 % into the suite, while loading a
# program from the persistent cache). Dropping JAX's caches after each test module (and
# after any test that leaves more than MAX_MAPS mappings) keeps the process well below
# it; a later module that needs a program again loads it from the persistent cache.

import gc  # noqa: E402

import pytest  # noqa: E402

MAPS = Path("/proc/self/maps")
MAX_MAPS = 30_000


def memory_maps() -> int:
    """This process's memory mappings (0 where /proc is not there)."""
    try:
        with MAPS.open("rb") as f:
            return sum(1 for _ in f)
    except OSError:
        return 0


def drop_compiled_programs() -> None:
    jax.clear_caches()
    gc.collect()


@pytest.fixture(autouse=True, scope="module")
def _drop_programs_after_each_module():
    yield
    drop_compiled_programs()


@pytest.fixture(autouse=True)
def _drop_programs_when_maps_pile_up():
    yield
    if memory_maps() > MAX_MAPS:
        drop_compiled_programs()
