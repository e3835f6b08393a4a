"""What a moving target costs per plan-step, measured side by side in one process.

The Table 3 scenario (box targets of seed 0, the spatial C0), the ``enveloping`` preset
with posture (K_atto = 2), ``engine.run`` in parts of ``--part`` lanes, compiled without
FMA as the CLI compiles it. Three worlds on the same lanes:

  static    -- plain ``Target`` lanes (``scene.still``): the hovering target of Table 3,
               no hold;
  tumbling  -- the same targets in a 5 deg/s flat spin (``jaxcr.worlds.scenes`` of a
               ``World``), no hold: the same program, other numbers;
  tumbling+hold -- as tumbling, with a 5 s hold (``Options.hold_steps = 50``: the
               enclosure test every period, the plan going on after the stop test).
  free base  -- the static targets, the arm on a free-floating base of 20 times its mass
               (``World(base="free", mass_ratio=20)``, ``Options.base = "free"``,
               ``reaction = "aware"``: the generalized Jacobian; ``configs/floating_base.yaml``'s
               ``aware_ratio_20``).

It prints, for each, the cost per plan-step: one period of ``--lanes`` lanes
(``jit(vmap(lane.step))``, mid-plan, ``--periods`` periods per repeat) and its ratio to
``static`` (the goal: a tumbling run costs at most 1.5x the static one per plan-step).
Then whole runs through ``engine.run`` (median wall time, plan-steps: every plan's steps
plus its final observation); their cost per plan-step also measures how full the slots
stay, which depends on how long the plans are. Repeats: ``--repeat``, after compiling.

    python benchmarks/moving_target.py [--rounds 100] [--repeat 3] [--rate 5] [--lanes 64]
"""

from __future__ import annotations

import argparse
import time

from jaxcr import runtime


def _args():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=100, help="lanes (rounds) per world")
    ap.add_argument("--part", type=int, default=250,
                    help="lanes per engine call (the tumbling and floating configs: 250)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--rate", type=float, default=5.0, help="tumble rate (deg/s)")
    ap.add_argument("--lanes", type=int, default=64, help="lanes of the one-period timing")
    ap.add_argument("--periods", type=int, default=20, help="periods per one-period repeat")
    return ap.parse_args()


ARGS = _args()
RT = runtime.configure("float64", cpu_fma=False, compilation_cache=False)

import dataclasses  # noqa: E402

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from jaxcr import engine, grasping, planner, presets, scenarios, worlds  # noqa: E402
from jaxcr.config import World  # noqa: E402
from jaxcr.params import Options, Params  # noqa: E402
from jaxcr.robot import Robot  # noqa: E402
from timing import timed  # noqa: E402  (benchmarks/timing.py)


def main() -> None:
    robot, r_tar = Robot(), 0.12
    pre = presets.preset("enveloping")
    options = Options(n_grasp=grasping.n_grasp(robot, r_tar), **pre["options"])
    held = dataclasses.replace(options, hold_steps=50)
    params = Params(**pre["params"]).replace(k_atto=2.0)
    rounds = np.arange(ARGS.rounds)
    ts = scenarios.box_targets(0, rounds, r_tar=r_tar)
    q0 = np.tile(np.asarray(scenarios.C0_SPATIAL), (len(rounds), 1))
    tumbling = worlds.scenes(World(tumble_rate=ARGS.rate), 0, rounds, ts.targets)
    free = dataclasses.replace(options, base="free", reaction="aware")
    floating = worlds.scenes(World(base="free", mass_ratio=20.0), 0, rounds, ts.targets)
    cases = {"static": (planner.make(robot, options), ts.targets),
             "tumbling": (planner.make(robot, options), tumbling),
             "tumbling+hold": (planner.make(robot, held), tumbling),
             "free base": (planner.make(robot, free), floating)}

    def run(name):
        pl, world = cases[name]
        outs = []
        for s in range(0, len(rounds), ARGS.part):
            part = slice(s, s + ARGS.part)
            outs.append(engine.run(pl, q0[part], jax.tree.map(lambda a: a[part], world),
                                   params))
        return planner.Outcome(*(np.concatenate(a) for a in zip(*outs)))

    # the cost of one period: the lane step, vmapped over ``--lanes`` lanes mid-plan
    lanes = slice(0, ARGS.lanes)
    step_times = {}
    for name, (pl, world) in cases.items():
        w = jax.tree.map(lambda a: jnp.asarray(a[lanes]), world)
        p = jax.tree.map(jnp.asarray, params.broadcast(ARGS.lanes, np.float64))
        step = jax.jit(jax.vmap(lambda st, t, pr: pl.lane.step(st, t, pr)[0]))
        state = jax.vmap(pl.lane.init)(jnp.asarray(q0[lanes]), w)
        for _ in range(20):  # into the plan (a few stop early; they then cost the same)
            state = step(state, w, p)
        jax.block_until_ready(state)

        def periods(state=state, step=step, w=w, p=p):
            s = state
            for _ in range(ARGS.periods):
                s = step(s, w, p)
            return s

        step_times[name] = timed(periods, ARGS.repeat)
    steps, times = {}, {k: [] for k in cases}
    for name in cases:  # compile, and count the plan-steps
        out = run(name)
        steps[name] = int(np.sum(out.steps)) + len(rounds)
    for _ in range(ARGS.repeat):
        for name in cases:
            t0 = time.perf_counter()
            run(name)
            times[name].append(time.perf_counter() - t0)
    print(f"{ARGS.rounds} lanes, enveloping with posture, tumble rate {ARGS.rate:g} deg/s, "
          f"{ARGS.repeat} repeats, backend {jax.default_backend()}")
    print(f"one period of {ARGS.lanes} lanes (jit(vmap(lane.step)), {ARGS.periods} periods "
          f"per repeat): the cost per plan-step")
    per_step = {k: np.median(v) / (ARGS.periods * ARGS.lanes) for k, v in step_times.items()}
    for name in cases:
        print(f"  {name:14s} {1e6 * per_step[name]:7.1f} us/plan-step  "
              f"x{per_step[name] / per_step['static']:.2f} of static")
    print("whole runs through engine.run (slots refilled; plan lengths differ, so per plan-step "
          "it also measures how full the slots stay):")
    per = {k: np.median(times[k]) / steps[k] for k in cases}
    for name in cases:
        print(f"  {name:14s} {np.median(times[name]):8.2f} s  {steps[name]:7d} plan-steps  "
              f"{1e6 * per[name]:7.1f} us/plan-step  x{per[name] / per['static']:.2f}")


if __name__ == "__main__":
    main()
