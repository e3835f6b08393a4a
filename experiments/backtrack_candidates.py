"""Which backtracking candidate the enveloping plans accept, over whole Table 3 plans.

    python experiments/backtrack_candidates.py [--rounds 1000] [--preset enveloping]

``stepping.backtrack`` measures, every period of every lane, the capped step and its
``Options.backtracks`` halvings (candidates 0..n) and, with ``step_control: slide``, 4
escape steps (n+1..n+4); n+5 is a stall. This runs the Table 3 lanes of
``configs/table3_enveloping.yaml`` (box targets of seed 0 clear of the arm at the spatial
C0, K_atto = 2 and 0) one period at a time to their end (``jit(vmap(Lane.step))``, one
device, no FMA) and prints, per variant, how often each candidate was the one taken and
how many lane-periods needed the escape steps at all (none of the halvings certified).
That share is what ``backtrack``'s per-group skip of the escape steps rests on
(docs/SPEED.md, "The escape steps, measured only where a lane needs them").
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def tally(taken: np.ndarray, running: np.ndarray, n: int) -> np.ndarray:
    """``(n + 6,)`` how many running lanes took each candidate in one period.

    Args:
      taken: ``(B,)`` the candidate index each lane took (``PlanState.backtracks``' growth
        over the period: ``stepping.Move.halvings``).
      running: ``(B,)`` whether the lane was running at the period's start.
      n: ``Options.backtracks``.
    """
    return np.bincount(np.asarray(taken)[np.asarray(running)], minlength=n + 6)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=1000)
    ap.add_argument("--preset", default="enveloping")
    args = ap.parse_args()
    from jaxcr import runtime

    runtime.configure("float64", cpu_fma=False, compilation_cache=False, cpu_devices=1)
    import jax
    import jax.numpy as jnp

    from jaxcr import grasping, planner, presets, scenarios
    from jaxcr.params import Options, Params
    from jaxcr.robot import Robot

    robot, p = Robot(), presets.preset(args.preset)
    options = Options(n_grasp=grasping.n_grasp(robot, 0.12), **p["options"])
    n = options.backtracks
    c0 = np.tile(np.asarray(scenarios.C0_SPATIAL), (args.rounds, 1))
    targets = scenarios.box_targets(0, np.arange(args.rounds), r_tar=0.12, robot=robot,
                                    starts=c0).targets
    pl = planner.make(robot, options)
    step = jax.jit(jax.vmap(lambda s, t, q: pl.lane.step(s, t, q)[0]))
    names = [f"{i}" for i in range(n + 6)]
    print(f"{args.preset}, {args.rounds} rounds per variant; candidates 0: the capped step, "
          f"1-{n}: its halvings, {n + 1}-{n + 4}: the escape steps, {n + 5}: a stall")
    for name, k_atto in (("with_posture", 2.0), ("without_posture", 0.0)):
        params = Params.stack([Params(**p["params"]).replace(k_atto=k_atto)], args.rounds,
                              np.float64)
        state = jax.vmap(pl.lane.init)(jnp.asarray(c0), targets)
        counts = np.zeros(n + 6, np.int64)
        t0 = time.perf_counter()
        while True:
            running = np.asarray(state.status) == planner.RUNNING
            if not running.any():
                break
            new = step(state, targets, params)
            counts += tally(np.asarray(new.backtracks - state.backtracks), running, n)
            state = new
        total = int(counts.sum())
        shares = ", ".join(f"{k}: {c} ({100 * c / total:.2f}%)" for k, c in zip(names, counts))
        print(f"{name}: {total:,} lane-periods ({time.perf_counter() - t0:.0f} s)\n  {shares}")
        print(f"  escape steps needed (no halving certified) in {int(counts[n + 1:].sum())} "
              f"lane-periods ({100 * counts[n + 1:].sum() / total:.3f}%), taken in "
              f"{int(counts[n + 1:n + 5].sum())}")


if __name__ == "__main__":
    main()
