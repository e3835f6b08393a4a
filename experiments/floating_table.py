"""The free-floating servicer's table of one or more result folders
(configs/floating_base.yaml and its seeds).

Per folder and variant (config order): the base (fixed or free) and the base-to-arm mass
ratio, the rounds, ``encircled`` with its 95 % Wilson interval and ``held``
(``results.summarize``), the rounds whose swept path touched the target (*collided*),
the median steps over the rounds whose stop test stopped the plan (``success``), the
base's attitude change at the end (deg: median and 95th percentile over the rounds with
a finite value, ``figures.floating.attitude_stats``, as the figure draws them) and the
share of all rounds that turn it by at most the 2 deg goal
(``figures.floating.GOAL_ATTITUDE``), the median displacement of the arm's mount point
(mm), the largest driving-cable speed of a plan (mm/s: median and maximum over the
rounds) and the largest ``momentum_residual`` of any round.

    python experiments/floating_table.py results/floating_base [results/floating_base_s1 ...]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from jaxcr import results
from jaxcr.figures import floating


def _num(x: float, spec: str, scale: float = 1.0) -> str:
    """``x * scale`` formatted ("–" when it is not finite)."""
    return format(x * scale, spec) if np.isfinite(x) else "–"


def _finite(values, f) -> float:
    """``f`` of the finite ``values`` (nan without any)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return float(f(v)) if v.size else float("nan")


def _ratio(d) -> str:
    """The variant's mass ratio ("∞": a fixed base; several: the range)."""
    r = np.unique(d["mass_ratio"].to_numpy(float))
    if r.size == 1:
        return "∞" if np.isinf(r[0]) else f"{r[0]:g}"
    return f"{r.min():g}–{r.max():g}"


def table(folder: str) -> str:
    res = results.load(folder)
    runs, summary = res.runs, res.summary().set_index("variant")
    lines = [f"{folder} (seed {res.config.seed}):", "",
             "| variant | base | mass ratio | rounds | encircled [95 % CI] | held | collided "
             "| median steps (successes) | attitude change median (deg) | attitude change p95 "
             f"(deg) | attitude change <= {floating.GOAL_ATTITUDE:g} deg | base displacement "
             "median (mm) | max cable speed median (mm/s) | max cable speed max (mm/s) "
             "| largest momentum residual |",
             "|" + "---|" * 15]
    for name in res.names:
        d = runs[runs["variant"].astype(str) == name]
        s = summary.loc[name]
        ok = d["success"].to_numpy(bool)
        steps = _finite(d["steps"].to_numpy(float)[ok], np.median)
        med, p95, _ = floating.attitude_stats(d["base_attitude_change"])
        # a non-finite attitude change (a plan that blew up) counts as not within the goal
        within = np.mean(d["base_attitude_change"].to_numpy(float) <= floating.GOAL_ATTITUDE)
        cable = d["max_cable_speed"].to_numpy(float)
        base = "/".join(sorted(set(d["base"].astype(str))))
        lines.append(
            f"| {results.markdown_cell(name)} | {base} | {_ratio(d)} | {len(d)} | "
            f"{s.encircled_rate:.1%} [{s.encircled_rate_lo:.1%}, {s.encircled_rate_hi:.1%}] | "
            f"{s.held_rate:.1%} | {d['collided'].mean():.1%} | {_num(steps, '.1f')} | "
            f"{_num(med, '.3g')} | {_num(p95, '.3g')} | {_num(within, '.1%')} | "
            f"{_num(_finite(d['base_displacement'], np.median), '.3g', 1e3)} | "
            f"{_num(_finite(cable, np.median), '.3g', 1e3)} | "
            f"{_num(_finite(cable, np.max), '.3g', 1e3)} | "
            f"{_num(_finite(d['momentum_residual'], np.max), '.2e')} |")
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
