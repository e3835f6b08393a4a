"""What a group of slots costs (``engine.group``), and how often a group needs the
backtracking's escape candidates.

    python benchmarks/group_step.py [--preset paper_best] [--lanes 64] [--group 16]

Part 1, one device, ``--lanes`` lanes of Table 3 targets, 20 planning periods inside one
jitted ``fori_loop``, best of 5, wall us per period: all lanes stepped at once; one group
of ``--group`` lanes at a static offset (what the engine's rotation gives each step);
the same group at a dynamic offset (``lax.dynamic_slice`` of the slots, the step,
``dynamic_update_slice`` back, inside a loop over a traced group count: the form the
engine does not use); and every group in turn at a dynamic offset.

Part 2, ``--escapes`` (the ``enveloping`` preset, 256 lanes, 300 periods): the share of
running lanes whose period found no acceptable halving (its backtracking counter grew by
more than ``Options.backtracks``: an escape step or a stall), and the share of groups of
32 slots holding at least one such lane (a group-level skip of the escape candidates
would save their cost only in the others).
"""

from __future__ import annotations

import argparse
import time

from jaxcr import runtime


def _args():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="paper_best")
    ap.add_argument("--lanes", type=int, default=64)
    ap.add_argument("--group", type=int, default=16)
    ap.add_argument("--escapes", action="store_true", help="also part 2")
    return ap.parse_args()


ARGS = _args()
RT = runtime.configure("float64", cpu_fma=False, compilation_cache=False, cpu_devices=1)

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from jaxcr import grasping, planner, presets, scenarios  # noqa: E402
from jaxcr.params import Options, Params  # noqa: E402
from jaxcr.robot import Robot  # noqa: E402


def lanes(name: str, b: int):
    robot, r_tar = Robot(), 0.12
    p = presets.preset(name)
    options = Options(n_grasp=grasping.n_grasp(robot, r_tar), **p["options"])
    pl = planner.make(robot, options)
    params = Params.stack([Params(**p["params"]).replace(k_atto=2.0)], b, np.float64)
    targets = scenarios.box_targets(0, np.arange(b), r_tar=r_tar, dtype=np.float64).targets
    state = jax.vmap(pl.lane.init)(jnp.tile(jnp.asarray(scenarios.C0_SPATIAL), (b, 1)),
                                   targets)
    return pl, options, state, targets, params


def best(f, *args) -> float:
    jax.block_until_ready(f(*args))
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        jax.block_until_ready(f(*args))
        times.append(time.perf_counter() - t0)
    return min(times)


def part1() -> None:
    b, g = ARGS.lanes, ARGS.group
    pl, _, state, targets, params = lanes(ARGS.preset, b)
    one = jax.vmap(lambda s, t, p: pl.lane.step(s, t, p)[0])

    def all_at_once(s, t, p):
        return jax.lax.fori_loop(0, 20, lambda i, s: one(s, t, p), s)

    def static(s, t, p):
        front = (lambda a: a[:g])  # noqa: E731
        return jax.lax.fori_loop(0, 20, lambda i, s: one(
            jax.tree.map(front, s), jax.tree.map(front, t), jax.tree.map(front, p)),
            jax.tree.map(front, s))

    def dynamic(s, t, p, n):
        def group(k, s):
            def part(a):
                return jax.lax.dynamic_slice_in_dim(a, k * g, g)

            new = one(jax.tree.map(part, s), jax.tree.map(part, t), jax.tree.map(part, p))
            return jax.tree.map(
                lambda a, x: jax.lax.dynamic_update_slice_in_dim(a, x, k * g, 0), s, new)

        return jax.lax.fori_loop(0, 20, lambda i, s: jax.lax.fori_loop(0, n, group, s), s)

    dyn = jax.jit(dynamic)
    rows = [
        (f"all {b} lanes at once", best(jax.jit(all_at_once), state, targets, params)),
        (f"one group of {g}, static offset", best(jax.jit(static), state, targets, params)),
        (f"one group of {g}, dynamic offset", best(dyn, state, targets, params,
                                                   jnp.int32(1))),
        (f"{b // g} groups of {g}, dynamic offset", best(dyn, state, targets, params,
                                                        jnp.int32(b // g))),
    ]
    print(f"{ARGS.preset}, one device, float64, no FMA; wall us per period", flush=True)
    for name, t in rows:
        print(f"  {name:34s} {t / 20 * 1e6:8.1f}")
    print(f"dynamic / static offset, one group: {rows[2][1] / rows[1][1]:.2f}x")


def part2() -> None:
    b, periods = 256, 300
    pl, options, state, targets, params = lanes("enveloping", b)
    step = jax.jit(jax.vmap(lambda s, t, p: pl.lane.step(s, t, p)[0]))
    lane_share, group_share = [], []
    for _ in range(periods):
        new = step(state, targets, params)
        running = np.asarray(state.status == planner.RUNNING)
        grew = np.asarray(new.backtracks - state.backtracks) > options.backtracks
        escape = grew & running
        if running.any():
            lane_share.append(escape.sum() / running.sum())
            held = running.reshape(-1, 32).any(1)
            group_share.append(escape.reshape(-1, 32).any(1).sum() / held.sum())
        state = new
    print(f"enveloping, {b} lanes, {periods} periods: no acceptable halving in "
          f"{np.mean(lane_share):.1%} of running lane-periods; groups of 32 with at least "
          f"one such lane: {np.mean(group_share):.1%}")


if __name__ == "__main__":
    part1()
    if ARGS.escapes:
        part2()
