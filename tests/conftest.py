"""Test configuration: float64 everywhere (the oracles are compared to 1e-10)."""

import jax

jax.config.update("jax_enable_x64", True)
