"""What the first-step check costs to compile: its update and its first period as two
programs (as before issue 21's third session) against the one program ``preflight``
compiles now, side by side in one process, and whether the values are the same.

    python benchmarks/first_step_compile.py [--config configs/table3_enveloping.yaml]

Each program is ``jax.jit(jax.vmap(...))`` over ``preflight.PROBE_LANES`` probe lanes of
the config's first variant, traced and compiled from nothing (no compilation cache);
prints the tracing and compiling seconds of each, and whether the one program's update
and period equal the two programs' bit for bit.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

from jaxcr import cli, runtime
from jaxcr import config as cfg


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="configs/table3_enveloping.yaml")
    args = ap.parse_args()
    config = cfg.parse(cli.config_path(args.config), [])
    runtime.configure_engine(config.precision, config.engine.model_copy(
        update={"compilation_cache": False}))

    import jax
    import jax.numpy as jnp
    import numpy as np

    from jaxcr import planner, preflight

    resolved = cfg.resolve(config)
    v = resolved.variants[0]
    probes, n = preflight._probes(resolved)
    q0, targets, pars = preflight._lanes(v.params, preflight._starts(v, n, resolved.dtype),
                                         probes, resolved.dtype)
    take = np.arange(preflight.PROBE_LANES) % n
    lanes = [jax.tree.map(lambda a: a[take], x) for x in (q0, targets, pars)]
    options = dataclasses.replace(v.options, max_steps=1)
    raw = preflight._raw(options)

    def update(q, t, p):
        free = p.replace(max_joint_step=jnp.full_like(p.dt, jnp.inf))
        return planner.physics(v.robot, q, t, free, raw, 0).q - q

    def period(q, t, p):
        tr = planner.physics(v.robot, q, t, p, options, 0)
        return (jnp.max(jnp.abs(tr.q - q)),
                jnp.all(jnp.isfinite(tr.q)) & jnp.isfinite(tr.observation.gap))

    def both(q, t, p):
        return update(q, t, p), *period(q, t, p)

    outs = {}
    for name, fn in (("update alone", update), ("period alone", period),
                     ("one program", both)):
        t0 = time.perf_counter()
        lowered = jax.jit(jax.vmap(fn)).lower(*lanes)
        t1 = time.perf_counter()
        compiled = lowered.compile()
        t2 = time.perf_counter()
        outs[name] = [np.asarray(x) for x in jax.tree.leaves(compiled(*lanes))]
        print(f"{name:13s}: tracing {t1 - t0:5.1f} s, compiling {t2 - t1:5.1f} s", flush=True)
    same = all(np.array_equal(a, b, equal_nan=True) for a, b in
               zip(outs["update alone"] + outs["period alone"], outs["one program"]))
    print(f"{args.config}: one program's values {'identical' if same else 'DIFFER'} "
          f"to the two programs'")


if __name__ == "__main__":
    main()
