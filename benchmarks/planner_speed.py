"""Planner throughput: the engine versus simpler ways to run the same plans, side by side.

Runs, in one process, the Table 3 workload (two variants x ROUNDS rounds, ``paper_best``,
compiled without FMA as the CLI compiles it) through

  engine     -- ``engine.run`` on all devices, as the CLI runs it: parts of 1000 rounds
                (2000 lanes), slots refilled from the queue on the device;
  engine/1   -- the same on one device;
  vmap-plan  -- one jitted ``vmap`` of ``planner.plan`` over all lanes (a vmapped
                while_loop runs every lane until the slowest is done);
  single     -- the same jitted ``planner.plan``, one target at a time (a subset);
  python     -- a jitted single ``planner.step`` driven by a Python loop (a subset);

each repeated ``--repeat`` times, interleaved, after compilation. It prints the median
and the range of the repeats, useful plan-steps per second (steps until each plan
stopped, plus its final observation), the ratios, and the fraction of the estimated
limit of this CPU (``docs/SPEED.md``: the step's square roots and divisions counted
in its compiled program, their throughput measured here by ``limit_kernel``).

    python benchmarks/planner_speed.py [--rounds 1000] [--single 200] [--python 20]
                                       [--float32] [--repeat 5] [--slots N]
"""

from __future__ import annotations

import argparse
import os
import re
import time

from jaxcr import runtime


def _args():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=1000, help="rounds per variant (paper: 1000)")
    ap.add_argument("--part", type=int, default=1000,
                    help="rounds per engine call (the Table 3 configs: 1000)")
    ap.add_argument("--single", type=int, default=200, help="plans run one at a time")
    ap.add_argument("--python", type=int, default=20, help="plans run by a Python step loop")
    ap.add_argument("--float32", action="store_true", help="float32 (default float64)")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--slots", type=int, default=None, help="slots per device")
    ap.add_argument("--no-limit", action="store_true", help="skip the limit estimate")
    return ap.parse_args()


ARGS = _args()
RT = runtime.configure("float32" if ARGS.float32 else "float64", cpu_fma=False,
                       compilation_cache=False)

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from jaxcr import engine, grasping, planner, presets, scenarios  # noqa: E402
from jaxcr.params import Options, Params  # noqa: E402
from jaxcr.robot import Robot  # noqa: E402
from timing import timed  # noqa: E402  (benchmarks/timing.py)


def med(ts) -> str:
    return f"{np.median(ts):.3f} s [{min(ts):.3f}-{max(ts):.3f}]"


_OP = re.compile(r"= (?:f64|f32)\[([\d,]*)\]\S* (divide|sqrt|rsqrt)\(")


def count_ops(hlo_text: str, lanes: int) -> dict[str, float]:
    """Divisions and square roots per lane in an optimised HLO module: every ``divide``,
    ``sqrt``, ``rsqrt`` instruction (fused ones too, as often as XLA emits them) times
    its element count, over ``lanes``."""
    counts = {"divide": 0, "sqrt": 0, "rsqrt": 0}
    for dims, op in _OP.findall(hlo_text):
        counts[op] += int(np.prod([int(d) for d in dims.split(",") if d] or [1]))
    return {k: v / lanes for k, v in counts.items()}


def limit_kernel(dtype, n: int = 1 << 14, reps: int = 100, chain: int = 8) -> dict[str, float]:
    """Seconds per element of ``sqrt`` and of a division on one core: ``chain`` of them
    in one fused loop over a contiguous array that fits the L2 cache, minus the same
    loop of additions (the best the vector units do here, with the CLI's ISA flags)."""
    x = jnp.linspace(1.0, 2.0, n, dtype=dtype)

    def loop(op):
        def body(i, y):
            for _ in range(chain):
                y = op(y)
            return y
        return jax.jit(lambda x: jax.lax.fori_loop(0, reps, body, x))

    kernels = {"add": loop(lambda y: y * 0.999 + 1e-3), "sqrt": loop(lambda y: jnp.sqrt(y) + 0.5),
               "div": loop(lambda y: 1.5 / y + 0.5)}
    out = {}
    for k, f in kernels.items():
        jax.block_until_ready(f(x))
        t = []
        for _ in range(7):
            c0 = time.process_time()
            jax.block_until_ready(f(x))
            t.append(time.process_time() - c0)
        out[k] = min(t) / (n * reps * chain)
    out["sqrt"] = max(out["sqrt"] - out["add"], 0.0)
    out["div"] = max(out["div"] - out["add"], 0.0)
    return out


def main() -> None:
    dtype = np.float32 if ARGS.float32 else np.float64
    robot = Robot()
    r_tar = 0.12
    opts = presets.preset("paper_best")["options"]
    options = Options(n_grasp=grasping.n_grasp(robot, r_tar), **opts)
    base = Params(**presets.preset("paper_best")["params"])
    variants = [base.replace(k_atto=2.0), base.replace(k_atto=0.0)]
    pl = planner.make(robot, options)
    settings = engine.Settings(slots=ARGS.slots)
    devices = jax.devices()
    load = os.getloadavg()[0]
    print(f"backend {jax.default_backend()}, {len(devices)} device(s), "
          f"dtype {np.dtype(dtype).name}, {os.cpu_count()} cores, load average {load:.1f}, "
          f"slots/device {engine.queue_size(10**6, settings, 1, devices[0].platform)[1]}")

    parts = []
    for s in range(0, ARGS.rounds, ARGS.part):
        rounds = np.arange(s, min(s + ARGS.part, ARGS.rounds))
        ts = scenarios.box_targets(0, rounds, r_tar=r_tar, dtype=dtype)
        n = len(rounds)
        parts.append((np.tile(np.asarray(scenarios.C0_SPATIAL, dtype), (2 * n, 1)),
                      engine.tile(ts.targets, 2), Params.stack(variants, n, dtype)))
    q0 = np.concatenate([p[0] for p in parts])
    targets = jax.tree.map(lambda *a: np.concatenate(a), *[p[1] for p in parts])
    params = jax.tree.map(lambda *a: np.concatenate(a), *[p[2] for p in parts])
    n = q0.shape[0]

    def run_engine(devs):
        outs = [engine.run(pl, *p, settings, devices=devs) for p in parts]
        return pl_outcome_concat(outs)

    def pl_outcome_concat(outs):
        return planner.Outcome(*(np.concatenate(a) for a in zip(*outs)))

    t0 = time.perf_counter()
    ref = run_engine(devices)
    first = time.perf_counter() - t0
    useful = int(ref.steps.sum()) + n
    run_engine(devices[:1])

    vplan = jax.jit(jax.vmap(lambda q, t, p: planner.plan(robot, q, t, p, options)))
    args = (jnp.asarray(q0), jax.tree.map(jnp.asarray, targets),
            jax.tree.map(jnp.asarray, params.broadcast(n, dtype)))
    vout = vplan(*args)
    for f in ("status", "steps", "q"):
        assert np.array_equal(np.asarray(getattr(vout, f)), getattr(ref, f)), f

    lane = lambda tree, i: jax.tree.map(lambda a: jnp.asarray(a[i]), tree)  # noqa: E731
    hp = params.broadcast(n, dtype)
    plan_one = jax.jit(lambda q, t, p: planner.plan(robot, q, t, p, options))
    idx_s = np.linspace(0, n - 1, ARGS.single).astype(int)
    lanes_s = [(jnp.asarray(q0[i]), lane(targets, i), lane(hp, i)) for i in idx_s]
    jax.block_until_ready(plan_one(*lanes_s[0]))
    steps_s = int(sum(ref.steps[idx_s])) + len(idx_s)

    def run_single():
        return [plan_one(*a).steps for a in lanes_s]

    step_one = jax.jit(lambda s, t, p: planner.step(robot, s, t, p, options))
    idx_p = np.linspace(0, n - 1, ARGS.python).astype(int)
    lanes_p = [(jnp.asarray(q0[i]), lane(targets, i), lane(hp, i)) for i in idx_p]
    s0 = planner.init_state(robot, lanes_p[0][0], lanes_p[0][1])
    jax.block_until_ready(step_one(s0, lanes_p[0][1], lanes_p[0][2]))
    steps_p = int(sum(ref.steps[idx_p])) + len(idx_p)

    def run_python():
        for q, t, p in lanes_p:
            s = planner.init_state(robot, q, t)
            while int(s.status) == planner.RUNNING:
                s = step_one(s, t, p)
        return s.q

    fns = {"engine": lambda: run_engine(devices).steps,
           "engine/1": lambda: run_engine(devices[:1]).steps,
           "vmap-plan": lambda: vplan(*args).steps,
           "single": run_single, "python": run_python}
    times = {k: [] for k in fns}
    for _ in range(ARGS.repeat):  # interleaved, so a change of load hits all alike
        for k, f in fns.items():
            times[k] += timed(f, 1)
    rate = {k: (useful if k in ("engine", "engine/1", "vmap-plan") else
                steps_s if k == "single" else steps_p) / np.median(t) for k, t in times.items()}
    plans = {"single": len(idx_s), "python": len(idx_p)}
    for k, t in times.items():
        print(f"{k:10s}: {plans.get(k, n):5d} plans {med(t)}; {rate[k]:12,.0f} plan-steps/s")
    print(f"engine: first call incl. compilation {first:.1f} s; {useful:,} useful plan-steps")
    print(f"ratio engine/single    = {rate['engine'] / rate['single']:.1f}x (target >= 10x)")
    print(f"ratio engine/python    = {rate['engine'] / rate['python']:.1f}x (target >= 100x)")
    print(f"ratio engine/vmap-plan = {rate['engine'] / rate['vmap-plan']:.2f}x")
    print(f"ratio engine/engine-1  = {rate['engine'] / rate['engine/1']:.2f}x "
          f"({len(devices)} devices vs 1)")
    target = 0.3 if ARGS.float32 else 0.5
    print(f"Table 3 ({n} plans) after compilation: {med(times['engine'])} "
          f"(goal <= {target} s)")
    if ARGS.no_limit:
        return
    b = 256
    st = jax.vmap(pl.lane.init)(jnp.asarray(q0[:b]), lane(targets, slice(0, b)))
    hlo = jax.jit(jax.vmap(lambda s, t, p: pl.lane.step(s, t, p)[0])).lower(
        st, lane(targets, slice(0, b)), lane(hp, slice(0, b))).compile().as_text()
    ops = count_ops(hlo, b)
    unit = limit_kernel(dtype)
    n_sqrt = ops["sqrt"] + ops["rsqrt"]
    per_step = n_sqrt * unit["sqrt"] + ops["divide"] * unit["div"]
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    limit = cores / per_step
    print(f"limit: {n_sqrt:.0f} sqrt x {unit['sqrt'] * 1e9:.2f} ns + "
          f"{ops['divide']:.0f} div x {unit['div'] * 1e9:.2f} ns = {per_step * 1e6:.2f} us per "
          f"plan-step and core; {cores} cores: {limit:,.0f} plan-steps/s")
    print(f"engine at {rate['engine'] / limit:.1%} of the limit "
          f"({limit / rate['engine']:.1f}x short)")


if __name__ == "__main__":
    main()
