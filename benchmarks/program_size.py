"""How big the planner's step is as a program, and what tracing and compiling it cost.

A cold start is bound by tracing (Python, one thread) and XLA compiling the planner's
programs (docs/SPEED.md); both grow with the program. This prints, for one period of a
preset (``Lane.step`` under ``jax.vmap`` over ``--lanes`` lanes, float64, compiled without
FMA as the CLI compiles it, on one device, no compilation cache): the equations of its
jaxpr (every sub-jaxpr counted), the StableHLO operations it lowers to, the instructions
of the optimised HLO, the seconds to trace (``jax.make_jaxpr``), to trace and lower
(``jit(...).lower``) and to compile, and with
``--top N`` the N source lines of jaxcr that put the most equations into the jaxpr (the
first jaxcr frame of each equation's traceback); with ``--profile N`` the N jaxcr
functions that take the most of the tracing time (``cProfile`` over one more trace, its
overhead included: read the shares, not the seconds).

    python benchmarks/program_size.py [--preset enveloping] [--lanes 32] [--top 12]
                                      [--profile 12]
    PYTHONPATH=<other checkout> python <other checkout>/benchmarks/program_size.py  # before

The same step as traced by another checkout is the before/after of a change that makes
the program smaller.
"""

from __future__ import annotations

import argparse
import collections
import cProfile
import functools
import os
import pstats
import time

from jaxcr import runtime


def _args():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="enveloping")
    ap.add_argument("--lanes", type=int, default=32, help="lanes of the vmap (engine.group)")
    ap.add_argument("--top", type=int, default=0, help="print the N largest source lines")
    ap.add_argument("--profile", type=int, default=0,
                    help="print the N jaxcr functions that take the most tracing time")
    return ap.parse_args()


ARGS = _args()
RT = runtime.configure("float64", cpu_fma=False, compilation_cache=False, cpu_devices=1)

import jax  # noqa: E402

import table3_lanes  # noqa: E402  (benchmarks/table3_lanes.py)

import jaxcr  # noqa: E402

#: the package's own folder (a clone named ``jaxcr`` holds ``.venv`` and ``benchmarks``
#: under ``/jaxcr/`` too, so the path itself, not the name, says a frame is jaxcr's)
PACKAGE = os.path.dirname(os.path.abspath(jaxcr.__file__)) + os.sep


@functools.lru_cache(maxsize=None)
def _ours(file_name: str) -> str | None:
    """``jaxcr/<module path>`` for a file of the package, else ``None``."""
    path = os.path.abspath(file_name)
    return "jaxcr/" + path[len(PACKAGE):] if path.startswith(PACKAGE) else None


def _subjaxprs(eqn):
    for v in eqn.params.values():
        for x in (v if isinstance(v, (tuple, list)) else (v,)):
            if hasattr(x, "eqns"):
                yield x
            elif hasattr(x, "jaxpr") and hasattr(x.jaxpr, "eqns"):
                yield x.jaxpr


def _count(jaxpr, lines: collections.Counter) -> None:
    """Leaf equations of ``jaxpr`` by the first jaxcr source line that made them."""
    for e in jaxpr.eqns:
        subs = list(_subjaxprs(e))
        if subs:
            for s in subs:
                _count(s, lines)
            continue
        tb = e.source_info.traceback
        frames = [f for f in (tb.frames if tb else []) if _ours(f.file_name)]
        if frames:
            f = frames[0]
            lines[f"{_ours(f.file_name)}:{f.line_num} {f.function_name.split('.')[0]}"] += 1
        else:
            lines["(outside jaxcr)"] += 1


def main() -> None:
    b = ARGS.lanes
    _, _, params, targets, pl, state = table3_lanes.lanes(ARGS.preset, b)
    period = jax.vmap(lambda s, t, p: pl.lane.step(s, t, p)[0])
    lines: collections.Counter = collections.Counter()
    t0 = time.perf_counter()
    jaxpr = jax.make_jaxpr(period)(state, targets, params).jaxpr
    t1 = time.perf_counter()
    _count(jaxpr, lines)
    t2 = time.perf_counter()
    lowered = jax.jit(period).lower(state, targets, params)  # traces again, then lowers
    t3 = time.perf_counter()
    compiled = lowered.compile()
    t4 = time.perf_counter()
    ops = sum(" = " in line for line in lowered.as_text().splitlines())
    hlo = sum(" = " in line for line in compiled.as_text().splitlines())
    print(f"{ARGS.preset}, one period of {b} lanes, float64, no FMA, one device")
    print(f"jaxpr equations       : {sum(lines.values()):8,d}")
    print(f"StableHLO operations  : {ops:8,d}")
    print(f"optimised HLO instr.  : {hlo:8,d}")
    print(f"trace                 : {t1 - t0:8.1f} s")
    print(f"trace + lower (jit)   : {t3 - t2:8.1f} s")
    print(f"compile               : {t4 - t3:8.1f} s")
    for line, n in lines.most_common(ARGS.top):
        print(f"{n:8,d}  {line}")
    if ARGS.profile:
        _profile(period, state, targets, params)


def _profile(period, *args) -> None:
    """The jaxcr functions by cumulative time in one more ``make_jaxpr`` (its own cache
    cleared first, so it traces in full), under ``cProfile``."""
    jax.clear_caches()
    prof = cProfile.Profile()
    prof.enable()
    jax.make_jaxpr(period)(*args)
    prof.disable()
    stats = pstats.Stats(prof).stats
    whole = max(ct for (_, _, _, ct, _) in stats.values())
    rows = sorted(((ct, nc, f"{_ours(f)}:{line} {name}")
                   for (f, line, name), (_, nc, _, ct, _) in stats.items() if _ours(f)),
                  reverse=True)
    print(f"tracing under cProfile: {whole:.1f} s; jaxcr functions by cumulative share")
    for ct, nc, where in rows[:ARGS.profile]:
        print(f"{100 * ct / whole:6.1f} %  {nc:6d} calls  {where}")


if __name__ == "__main__":
    main()
