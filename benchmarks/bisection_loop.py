"""The cylinder bisection as a loop against its steps unrolled, side by side in one run.

``contact.segment_cylinder`` runs its ``BISECTION_STEPS`` steps in a ``fori_loop`` on CPU
and unrolled elsewhere (``jax.lax.platform_dependent``). This compiles both forms on
this machine (the unrolled one by choosing the other platforms' branch while tracing),
float64 without FMA as the CLI compiles, for random segments against a cylinder, and
prints per batch size the fused kernels of each optimised program, the wall time per
segment (median of ``--repeat`` calls, the two forms interleaved) and whether the
distances and parameters agree bit for bit.

    python benchmarks/bisection_loop.py [--sizes 36864,4608] [--repeat 20]

4,608 segments is one group of the engine's step (32 lanes x 9 candidates x 16 links).
"""

from __future__ import annotations

import argparse
import time

from jaxcr import runtime


def _args():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="36864,4608")
    ap.add_argument("--repeat", type=int, default=20)
    return ap.parse_args()


ARGS = _args()
RT = runtime.configure("float64", cpu_fma=False, compilation_cache=False, cpu_devices=1)

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from jaxcr import contact  # noqa: E402


def _form(unrolled: bool, args):
    """``segment_cylinder`` compiled as the loop or as the unrolled steps."""
    choose = jax.lax.platform_dependent
    if unrolled:
        jax.lax.platform_dependent = lambda *a, default, **platforms: default(*a)
    try:
        fn = jax.jit(lambda *a: contact.segment_cylinder(*a))
        compiled = fn.lower(*args).compile()
    finally:
        jax.lax.platform_dependent = choose
    return compiled, compiled.as_text().count("kind=kLoop")


def main() -> None:
    rng = np.random.default_rng(0)
    print(f"float64, no FMA, one device; ns per segment, median of {ARGS.repeat}")
    for n in (int(x) for x in ARGS.sizes.split(",")):
        p0 = rng.normal(size=(n, 3)) * 0.15
        p1 = p0 + rng.normal(size=(n, 3)) * 0.07
        args = [jnp.asarray(x) for x in (p0, p1, np.zeros((n, 3)), np.tile([0, 0, 1.0], (n, 1)),
                                         np.full(n, 0.05), np.full(n, 0.1))]
        forms = {"loop": _form(False, args), "unrolled": _form(True, args)}
        out = {k: [np.asarray(x) for x in f(*args)] for k, (f, _) in forms.items()}
        same = all(a.view(np.int64).tolist() == b.view(np.int64).tolist()
                   for a, b in zip(out["loop"], out["unrolled"]))
        times = {k: [] for k in forms}
        for _ in range(ARGS.repeat):
            for k, (f, _) in forms.items():
                t0 = time.perf_counter()
                jax.block_until_ready(f(*args))
                times[k].append(time.perf_counter() - t0)
        med = {k: float(np.median(v)) / n * 1e9 for k, v in times.items()}
        for k, (_, kernels) in forms.items():
            lo, hi = (min(times[k]) / n * 1e9, max(times[k]) / n * 1e9)
            print(f"{n:7,d} segments, {k:8s}: {kernels:3d} fused kernels, "
                  f"{med[k]:7.1f} ns [{lo:.1f}-{hi:.1f}]")
        print(f"{n:7,d} segments: unrolled / loop = {med['unrolled'] / med['loop']:.2f}x; "
              f"bit for bit the same: {same}")


if __name__ == "__main__":
    main()
