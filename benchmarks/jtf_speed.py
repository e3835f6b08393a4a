"""``sum_i F_i^T J_i`` over the 120 key points (eq. 34): moment form versus 120 Jacobians.

    python benchmarks/jtf_speed.py [--batch 2000] [--repeat 20]

Times, side by side in one run, ``kinematics.key_point_jacobian_transpose`` (moments
of the distal forces about each joint) and the explicit ``einsum`` over
``kinematics.key_point_jacobians`` (builds K x 3 x 8 per configuration), both jitted
and vmapped over a batch of random configurations, and prints the ratio.
"""

from __future__ import annotations

import argparse
import time

import jax
import jax.numpy as jnp
import numpy as np

from jaxcr import kinematics
from jaxcr.robot import Robot


def bench(fn, *args, repeat: int) -> float:
    jax.block_until_ready(fn(*args))
    t0 = time.perf_counter()
    for _ in range(repeat):
        out = fn(*args)
    jax.block_until_ready(out)
    return (time.perf_counter() - t0) / repeat


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=20)
    args = ap.parse_args()
    robot = Robot()
    rng = np.random.default_rng(0)
    q = jnp.asarray(rng.uniform(-1, 1, (args.batch, robot.n_q)), jnp.float32)
    f = jnp.asarray(rng.normal(size=(args.batch, robot.n_key_points, 3)), jnp.float32)
    moment = jax.jit(jax.vmap(lambda q, f: kinematics.key_point_jacobian_transpose(robot, q, f)))
    explicit = jax.jit(jax.vmap(
        lambda q, f: jnp.einsum("ki,kij->j", f, kinematics.key_point_jacobians(robot, q))))
    err = float(jnp.max(jnp.abs(moment(q, f) - explicit(q, f))))
    t_m = bench(moment, q, f, repeat=args.repeat)
    t_e = bench(explicit, q, f, repeat=args.repeat)
    print(f"batch {args.batch}, float32, max |difference| {err:.2e}")
    print(f"moment form      : {t_m * 1e3:8.2f} ms per batch")
    print(f"120 Jacobians    : {t_e * 1e3:8.2f} ms per batch")
    print(f"ratio            : {t_e / t_m:.1f}x faster without building the Jacobians")


if __name__ == "__main__":
    main()
