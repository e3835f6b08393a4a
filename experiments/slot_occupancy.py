"""How full the engine's slots stay: its schedule replayed on a run's step counts.

    python experiments/slot_occupancy.py results/table3_enveloping [--part 250]
        [--slots 64] [--devices 2] [--chunk-steps 8] [--groups 64,32,16]

The engine (``jaxcr.engine``) plans each part of ``--part`` rounds in one call (every
variant's lanes of the part, variant by variant, as ``runner.plan_lanes`` stacks them);
plan ``i`` of a call goes to device ``i % D``, each device fills its slots from its
queue in order and refills the free ones every ``chunk_steps`` steps, and a plan holds
its slot for its steps plus its final observation. A step computes every group of
slots up to the group of the last running plan (``engine.group``; each refill packs the
running plans first); a group of ``--slots`` is every slot at once (the engine before
issue 21). For each group size this prints the useful lane-steps (steps + 1 per plan),
the lane-steps computed, their ratio, and the lane-steps of the slowest device summed
over the parts (what sets the wall time when a lane-step costs the same in any group).
It models the schedule, not the step's cost: a group of fewer lanes may cost more per
lane (``benchmarks/enveloping_speed.py --groups`` measures both).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np


def device_lane_steps(lengths: np.ndarray, slots: int, chunk: int, group: int) -> int:
    """Lane-steps one device computes for a queue of plans of ``lengths`` (steps + 1)."""
    queue = list(lengths)
    left = np.zeros(min(slots, len(queue)), np.int64)
    taken, total = 0, 0
    while True:
        for k in np.flatnonzero(left <= 0):  # a refill
            if taken < len(queue):
                left[k], taken = queue[taken], taken + 1
        running = int(np.sum(left > 0))
        if running == 0:
            return total
        # packed: the running plans are the first ``running`` slots
        total += chunk * min(len(left), -(-running // group) * group)
        left -= chunk


def occupancy(steps: list[np.ndarray], part: int, slots: int, devices: int, chunk: int,
              group: int) -> tuple[int, int, int]:
    """``(useful, computed, slowest)`` lane-steps; ``steps``: per variant, by round."""
    n = len(steps[0])
    useful = computed = slowest = 0
    for s in range(0, n, part):
        lanes = np.concatenate([v[s:s + part] for v in steps]) + 1
        per = [device_lane_steps(lanes[d::devices], slots, chunk, group)
               for d in range(devices)]
        useful += int(lanes.sum())
        computed += sum(per)
        slowest += max(per)
    return useful, computed, slowest


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder")
    ap.add_argument("--part", type=int, default=None,
                    help="rounds per engine call (default: the run's chunk_size)")
    ap.add_argument("--slots", type=int, default=64)
    ap.add_argument("--devices", type=int, default=2)
    ap.add_argument("--chunk-steps", type=int, default=8)
    ap.add_argument("--groups", default="64,32,16")
    args = ap.parse_args()
    from jaxcr import results  # the run folder's one reader
    from jaxcr.errors import ConfigError

    try:
        res = results.load(args.folder)
    except (ConfigError, OSError, ValueError) as e:
        print(f"error: {args.folder}: {e}", file=sys.stderr)
        sys.exit(2)
    runs = res.runs.sort_values("round")
    steps = [runs.loc[runs.variant == v, "steps"].to_numpy(np.int64) for v in res.names]
    part = args.part or res.config.chunk_size
    print(f"{args.folder}: {sum(len(s) for s in steps)} plans, parts of {part} rounds, "
          f"{args.devices} device(s) x {args.slots} slots, refills every "
          f"{args.chunk_steps} steps; steps per plan: median "
          f"{np.median(np.concatenate(steps)):.0f}, max {np.concatenate(steps).max()}")
    for g in (int(x) for x in args.groups.split(",")):
        useful, computed, slowest = occupancy(steps, part, args.slots, args.devices,
                                              args.chunk_steps, min(g, args.slots))
        print(f"group {g:3d}: useful {useful:,} lane-steps, computed {computed:,}: "
              f"{useful / computed:.1%} full; slowest device {slowest:,}")


if __name__ == "__main__":
    main()
