"""Test configuration: float64 everywhere (the oracles are compared to 1e-10), and CPU code
without fused multiply-add, as the experiment CLI compiles it by default
(``engine.cpu_fma: false``), so batched-versus-single comparisons can be exact."""

import os

if "xla_cpu_max_isa" not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_cpu_max_isa=AVX").strip()

import jax  # noqa: E402  (after XLA_FLAGS: the flag is read when the backend starts)

jax.config.update("jax_enable_x64", True)
