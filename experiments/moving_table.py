"""The moving-target table of one or more result folders (configs/tumbling.yaml,
configs/drifting.yaml, configs/tumbling_prediction.yaml and their seeds).

Per folder and variant: the tumble rate (deg/s) and drift speed (m/s), the rounds,
``held`` with its 95 % Wilson interval (``results.summarize``), what became of the
others (the stop test never held within ``max_steps``: *never*; it held but the hold
broke: *broke*), the rounds whose swept path touched the target (*collided*), the
median and interquartile range of the time to encircle over the rounds whose stop test
held, and the median relative speed at the end of the held rounds (m/s). *Marginal*: of
the broken holds, the share whose final sideways opening is within 1 mm above the
target's diameter (the cage let go by a hair); *posture*: of the never-encircled rounds,
the share that end with an axis error above 0.2 (the grasping plane could not turn with
the target's axis).

    python experiments/moving_table.py results/tumbling_s0 [results/tumbling_s2 ...]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from jaxcr import results


def _share(among: np.ndarray, flags: np.ndarray) -> str:
    """``flags``' share among the rounds ``among`` ("–" when there are none)."""
    return f"{np.mean(flags[among]):.0%}" if among.any() else "–"


def table(folder: str) -> str:
    res = results.load(folder)
    runs, summary = res.runs, res.summary().set_index("variant")
    lines = [f"{folder} (seed {res.config.seed}):", "",
             "| variant | tumble (deg/s) | drift (m/s) | rounds | held [95 % CI] | never | broke "
             "| collided | time to encircle (s): median [IQR] | relative speed (m/s) | marginal "
             "| posture |",
             "|" + "---|" * 12]
    for name in res.names:
        d = runs[runs["variant"].astype(str) == name]
        s = summary.loc[name]
        t = d["time_to_encircle"].to_numpy(float)
        started = np.isfinite(t)
        q = np.percentile(t[started], [25, 50, 75]) if started.any() else [np.nan] * 3
        broke = started & ~d["held"].to_numpy(bool)
        over = d["opening"].to_numpy(float) - 2 * d["r_tar"].to_numpy(float)
        marginal = _share(broke, (over >= 0) & (over <= 1e-3))
        posture = _share(~started, d["axis_error"].to_numpy(float) > 0.2)
        lines.append(
            f"| {name} | {s.tumble_rate:.3g} | {s.drift_speed:.3g} | {len(d)} | "
            f"{s.held_rate:.1%} [{s.held_rate_lo:.1%}, {s.held_rate_hi:.1%}] | "
            f"{np.mean(~started):.1%} | {np.mean(broke):.1%} | "
            f"{d['collided'].mean():.1%} | {q[1]:.1f} [{q[0]:.1f}, {q[2]:.1f}] | "
            f"{s.relative_speed:.3f} | {marginal} | {posture} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+")
    args = ap.parse_args(argv)
    try:
        print("\n\n".join(table(f) for f in args.folders))
    except results.ResultsError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
