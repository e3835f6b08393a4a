"""Where one enveloping period goes: each piece of ``planner.physics`` timed alone.

The Table 3 scenario (box targets of seed 0 clear of the arm at the spatial C0, K_atto =
2: ``table3_lanes.py``), ``--lanes`` lanes advanced ``--warm`` periods into their plans,
then the whole period (``Lane.step``; then in groups of 32 lanes one after the other, as
the engine steps them, each ``vmap`` first unnamed and then named ``engine.GROUP_AXIS``,
where a group skips the escape steps that none of its lanes needs) and each piece of it,
``jit(vmap(piece))`` on one device, compiled without FMA as the CLI compiles it. Prints
the wall time per lane (best of ``--repeat``); the pieces overlap (each recomputes the
forward kinematics it needs), so they size the work rather than add up to the period.

    python benchmarks/enveloping_profile.py [--lanes 256] [--preset enveloping]
"""

from __future__ import annotations

import argparse
import time

from jaxcr import runtime


def _args():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lanes", type=int, default=256)
    ap.add_argument("--warm", type=int, default=30, help="periods before measuring")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--preset", default="enveloping")
    return ap.parse_args()


ARGS = _args()
RT = runtime.configure("float64", cpu_fma=False, compilation_cache=False, cpu_devices=1)

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

import table3_lanes  # noqa: E402  (benchmarks/table3_lanes.py)
from jaxcr import caging, contact, engine, fields, kinematics, metrics, stepping  # noqa: E402

#: lanes per group in the grouped period (the engine's ``Settings.group`` of Table 3)
GROUP = 32


def grouped(step, named: bool = True):
    """``step`` as the engine runs it in groups of ``GROUP`` lanes: one group after the
    other (``lax.map``; the engine's ``fori_loop``), each a ``vmap`` named
    ``engine.GROUP_AXIS`` (``named``), so ``Lane.step`` may skip work no lane of the
    group needs; without the name every lane does all of it."""
    if named:
        inner = jax.vmap(lambda s, t, p: step(s, t, p, group=engine.GROUP_AXIS)[0],
                         axis_name=engine.GROUP_AXIS)
    else:
        inner = jax.vmap(lambda s, t, p: step(s, t, p)[0])

    def run(s, t, p):
        split = lambda a: a.reshape((-1, GROUP) + a.shape[1:])  # noqa: E731
        out = jax.lax.map(lambda a: inner(*a), jax.tree.map(split, (s, t, p)))
        return jax.tree.map(lambda a: a.reshape((-1,) + a.shape[2:]), out)

    return run


def main() -> None:
    b = ARGS.lanes
    lanes = table3_lanes.advanced(table3_lanes.lanes(ARGS.preset, b), ARGS.warm)
    robot, options, params, targets, pl, state = lanes
    q = state.q
    tgt = table3_lanes.planning_targets(lanes)
    kin = lambda x: kinematics.forward(robot, x)  # noqa: E731

    def clip(x):
        return jnp.clip(x, -robot.q_max, robot.q_max)

    def backtrack(x, t):
        k = kin(x)
        links = contact.link_clearances(robot, k, t)
        return stepping.backtrack(robot, x, k, 0.01 * x, links, t, options.backtracks, clip,
                                  0.01 * x, 0.0).q

    pieces = {
        "the whole period (Lane.step)": (jax.vmap(lambda s, t, p: pl.lane.step(s, t, p)[0]),
                                         (state, targets, params)),
        **({f"the period in groups of {GROUP}, unnamed": (grouped(pl.lane.step, False),
                                                        (state, targets, params)),
            f"the period in groups of {GROUP}, named": (grouped(pl.lane.step),
                                                      (state, targets, params))}
           if b % GROUP == 0 else {}),
        "stepping.backtrack (all candidates)": (jax.vmap(backtrack), (q, tgt)),
        "caging.joint_increment": (jax.vmap(lambda x, t, p: caging.joint_increment(
            robot, x, t, p, options, 0)), (q, tgt, params)),
        "  caging.residuals (no derivative)": (jax.vmap(lambda x, t, p: caging.residuals(
            robot, x, t, p, options)), (q, tgt, params)),
        "  jacfwd of caging.residuals": (jax.vmap(jax.jacfwd(lambda x, t, p: caging.residuals(
            robot, x, t, p, options))), (q, tgt, params)),
        "  jacfwd of the 120 key points": (jax.vmap(jax.jacfwd(lambda x: kin(x).key_points)),
                                           (q,)),
        "stepping.slide": (jax.vmap(lambda x, t, p: stepping.slide(robot, x, kin(x), x, t, p)),
                           (q, tgt, params)),
        "contact.link_clearances (with FK)": (jax.vmap(
            lambda x, t: contact.link_clearances(robot, kin(x), t)), (q, tgt)),
        "contact.self_clearance (with FK)": (jax.vmap(
            lambda x: contact.self_clearance(robot, kin(x))), (q,)),
        "caging.stop": (jax.vmap(lambda x, t, p: caging.stop(
            robot, kin(x), t, p, options, 0.0, 1.0, 1.0)), (q, tgt, params)),
        "fields.joint_increment": (jax.vmap(lambda x, t, p: fields.joint_increment(
            robot, x, t, p, options, kin(x))[0]), (q, tgt, params)),
        "metrics.gap": (jax.vmap(lambda x, t: metrics.gap(robot, kin(x), t, options)), (q, tgt)),
        "stepping.cable_limit": (jax.vmap(lambda x: stepping.cable_limit(
            robot, x, 0.01 * x, 1e-3)), (q,)),
        "kinematics.forward": (jax.vmap(lambda x: kin(x).key_points), (q,)),
    }
    print(f"{ARGS.preset}, {b} lanes, one device, float64, no FMA; wall us per lane")
    for name, (fn, args) in pieces.items():
        f = jax.jit(fn)
        jax.block_until_ready(f(*args))
        t = []
        for _ in range(ARGS.repeat):
            t0 = time.perf_counter()
            jax.block_until_ready(f(*args))
            t.append(time.perf_counter() - t0)
        print(f"{name:38s} {min(t) / b * 1e6:8.1f}", flush=True)


if __name__ == "__main__":
    main()
