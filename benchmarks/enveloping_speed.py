"""The planner that does the job against the paper's, per plan-step, side by side in one run.

Runs, in one process, the Table 3 workload (two variants x ROUNDS rounds of seed 0, the
spatial C0, K_atto = 2 and 0, the targets drawn as each preset's Table 3 config draws
them) through ``engine.run`` on all devices as the CLI runs it (parts of ``--part``
rounds, compiled without FMA), once with the ``paper_best`` preset and once with
``enveloping`` (ours), each compiled first, then ``--repeat`` interleaved
repeats. Prints per preset the median wall time and its range, the useful plan-steps
(every plan's steps plus its final observation), plan-steps per second, the backtracking
halvings per plan-step, and the enveloping step's cost in paper steps (issue goal:
within 4x). ``--groups`` runs each preset with each ``engine.Settings.group`` (lanes
stepped together; ``64``, the slot count, steps all slots at once as before issue 21's
groups) and prints the speed-up of each against the first.

    python benchmarks/enveloping_speed.py [--rounds 1000] [--repeat 3] [--float32]
                                          [--groups 64,16] [--with clearance_jacobian=normal]

``--with NAME=VALUE`` adds ``enveloping`` with that ``Options`` field to the same run and
prints its speed against ``enveloping`` and how often the two agree per plan (status,
step count): a faster form's measurement, side by side.

The same workload's other costs have their own benchmarks: ``startup.py --config
configs/table3_enveloping.yaml`` (cold and warm CLI), ``moving_target.py`` (a tumbling
target and a hold), ``planner_speed.py`` (the paper's step against one-at-a-time and a
Python loop).
"""

from __future__ import annotations

import argparse
import os
import time

from jaxcr import runtime


def _args():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=1000, help="rounds per variant (paper: 1000)")
    ap.add_argument("--part", type=int, default=1000,
                    help="rounds per engine call (the Table 3 configs: 1000)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--float32", action="store_true", help="float32 (default float64)")
    ap.add_argument("--groups", default="64,16",
                    help="comma-separated engine.Settings.group values (64: no grouping)")
    ap.add_argument("--with", dest="with_", default=None, metavar="NAME=VALUE",
                    help="also run enveloping with this Options field set")
    return ap.parse_args()


ARGS = _args()
RT = runtime.configure("float32" if ARGS.float32 else "float64", cpu_fma=False,
                       compilation_cache=False)

import jax  # noqa: E402
import numpy as np  # noqa: E402

from jaxcr import engine, grasping, planner, presets, scenarios  # noqa: E402
from jaxcr.params import Options, Params  # noqa: E402
from jaxcr.robot import Robot  # noqa: E402


def workload(name: str, dtype, robot: Robot, r_tar: float = 0.12, extra: dict | None = None):
    """``(planner, parts)``: preset ``name``'s planner (``extra``: ``Options`` fields set on
    top) and the Table 3 lanes in CLI parts (each ``(q0, targets, params)``), drawn as the
    preset's Table 3 config draws them: ``enveloping`` (``configs/table3_enveloping.yaml``)
    only targets clear of the arm at C0 (``invalid_starts: resample``), ``paper_best``
    (``configs/table3.yaml``) every draw, as the paper's Monte Carlo."""
    p = presets.preset(name)
    options = Options(n_grasp=grasping.n_grasp(robot, r_tar), **{**p["options"], **(extra or {})})
    base = Params(**p["params"])
    variants = [base.replace(k_atto=2.0), base.replace(k_atto=0.0)]
    parts = []
    for s in range(0, ARGS.rounds, ARGS.part):
        rounds = np.arange(s, min(s + ARGS.part, ARGS.rounds))
        n = len(rounds)
        c0 = np.tile(np.asarray(scenarios.C0_SPATIAL, dtype), (n, 1))
        valid = dict(robot=robot, starts=c0) if name == "enveloping" else {}
        ts = scenarios.box_targets(0, rounds, r_tar=r_tar, dtype=dtype, **valid)
        parts.append((np.tile(c0, (2, 1)), engine.tile(ts.targets, 2),
                      Params.stack(variants, n, dtype)))
    return planner.make(robot, options), parts


def main() -> None:
    dtype = np.float32 if ARGS.float32 else np.float64
    robot = Robot()
    devices = jax.devices()
    print(f"backend {jax.default_backend()}, {len(devices)} device(s), dtype "
          f"{np.dtype(dtype).name}, {os.cpu_count()} cores, load average "
          f"{os.getloadavg()[0]:.1f}", flush=True)
    groups = [int(g) for g in ARGS.groups.split(",")]
    runs = {}
    names = {"paper_best": ("paper_best", None), "enveloping": ("enveloping", None)}
    if ARGS.with_:
        field, value = ARGS.with_.split("=", 1)
        names[f"enveloping+{value}"] = ("enveloping", {field: value})
    for name, (preset, extra) in names.items():
        pl, parts = workload(preset, dtype, robot, extra=extra)
        for g in groups:
            settings = engine.Settings(group=g)
            t0 = time.perf_counter()
            outs = [engine.run(pl, *p, settings=settings) for p in parts]
            first = time.perf_counter() - t0
            steps = np.concatenate([o.steps for o in outs])
            halvings = np.concatenate([o.backtracks for o in outs])
            runs[name, g] = (pl, parts, settings, int(steps.sum()) + len(steps),
                             int(halvings.sum()), [], np.concatenate([o.status for o in outs]),
                             steps)
            print(f"{name} group {g}: first call incl. compilation {first:.1f} s", flush=True)
    for _ in range(ARGS.repeat):  # interleaved, so a change of load hits all alike
        for (pl, parts, settings, _, _, times, _, _) in runs.values():
            t0 = time.perf_counter()
            jax.block_until_ready([engine.run(pl, *p, settings=settings).steps
                                   for p in parts])
            times.append(time.perf_counter() - t0)
    rate, wall = {}, {}
    for (name, g), (_, parts, _, useful, halvings, times, status, _) in runs.items():
        rate[name, g], wall[name, g] = useful / np.median(times), np.median(times)
        n = sum(p[0].shape[0] for p in parts)
        same = "" if g == groups[0] else (
            "; plans " + ("identical" if np.array_equal(status, runs[name, groups[0]][6])
                          else "DIFFER") + f" to group {groups[0]}'s")
        print(f"{name:11s} group {g:3d}: {n} plans {np.median(times):.3f} s [{min(times):.3f}-"
              f"{max(times):.3f}] after compilation; {useful:,} plan-steps, "
              f"{rate[name, g]:,.0f} plan-steps/s; {halvings / useful:.2f} halvings per step"
              f"{same}")
    for g in groups[1:]:
        for name in ("paper_best", "enveloping"):
            print(f"{name} group {g} / group {groups[0]}: "
                  f"{wall[name, groups[0]] / wall[name, g]:.2f}x faster")
    g = groups[-1]
    for name in list(names)[2:]:
        a, b = runs["enveloping", g], runs[name, g]
        half = len(a[6]) // 2  # with posture, then without
        agree = [f"status {np.mean(a[6][k] == b[6][k]):.1%} / steps {np.mean(a[7][k] == b[7][k]):.1%}"
                 for k in (slice(None, half), slice(half, None))]
        print(f"{name} / enveloping: {wall['enveloping', g] / wall[name, g]:.2f}x faster "
              f"(group {g}); per plan, with / without posture: {'; '.join(agree)}")
    ratio = rate["paper_best", g] / rate["enveloping", g]
    print(f"enveloping plan-step = {ratio:.1f} paper_best plan-steps (group {g}; goal <= 4)")
    print(f"enveloping Table 3 after compilation: {wall['enveloping', g]:.2f} s "
          f"(group {g}; goal <= 2.5 s float64 on 2 cores); paper_best "
          f"{wall['paper_best', g]:.2f} s (goal <= 0.5 s)")


if __name__ == "__main__":
    main()
