"""Round-by-round agreement of two result folders (e.g. float32 versus float64).

    python experiments/compare_runs.py results/table3 results/table3_f32
    python experiments/compare_runs.py results/table3 /tmp/table3_again --exact

Joins the two ``runs.parquet`` on (variant, round) and prints, per variant, how often
the outcome (status, success, collision-free) agrees, how often the step count is
identical, and the rounds that part, with the quantities that show why (the largest
single-step joint change ``max_dq`` and the smallest clearance: a stiff repulsion
spike amplifies rounding differences into different trajectories).

It then checks every summary figure of B that has a 95 % interval in A's summary
(the rates' Wilson ``_lo``/``_hi``, the means' ``_ci``: ``jaxcr.results.summary``) lies
inside it, and lists those that do not: with the share of rounds of the same status and
step count, issue 21's rule for a faster form that changes the rounding.

With ``--exact`` it instead checks that every column both files hold is bitwise equal
(floats compared as their 64-bit patterns), prints ``IDENTICAL: R rows x C columns`` and
exits 0, or names the first column that differs and exits 1. ``--ignore COL,COL`` leaves
columns out of that check and prints, for each, how many rows differ (e.g. the contact
columns, which the exact contact model changed while the plans stayed the same).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

KEYS = ["variant", "round"]


def load(folder: str) -> pd.DataFrame:
    path = Path(folder) / "runs.parquet"
    if not path.is_file():
        sys.exit(f"error: {folder}: no runs.parquet (run python -m jaxcr.experiment first)")
    return pd.read_parquet(path)


def compare(a: pd.DataFrame, b: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Per-variant agreement table and the disagreeing rows."""
    m = a.merge(b, on=KEYS, suffixes=("_a", "_b"), validate="one_to_one")
    m["same_status"] = m.status_a == m.status_b
    m["same_success"] = m.success_a == m.success_b
    m["same_cf"] = m.collision_free_a == m.collision_free_b
    m["same_steps"] = m.steps_a == m.steps_b
    table = m.groupby("variant", sort=False).agg(
        rounds=("round", "size"),
        status_agree=("same_status", "mean"),
        success_agree=("same_success", "mean"),
        collision_free_agree=("same_cf", "mean"),
        identical_steps=("same_steps", "mean"),
    )
    cols = KEYS + ["status_a", "status_b", "steps_a", "steps_b", "max_dq_a", "max_dq_b",
                   "min_clearance_a", "min_clearance_b"]
    return table, m.loc[~m.same_status, cols]


def summary_inside(a: pd.DataFrame, b: pd.DataFrame) -> pd.DataFrame:
    """One row per (variant, figure) with a 95 % interval in summary ``a``: A's value,
    the interval, B's value and whether it lies inside (``summarize``'s tables, indexed
    by variant)."""
    rows = []
    for variant in a.index.intersection(b.index):
        ra, rb = a.loc[variant], b.loc[variant]
        for key in a.columns:
            if f"{key}_lo" in a.columns and f"{key}_hi" in a.columns:
                lo, hi = ra[f"{key}_lo"], ra[f"{key}_hi"]
            elif f"{key}_ci" in a.columns:
                lo, hi = ra[key] - ra[f"{key}_ci"], ra[key] + ra[f"{key}_ci"]
            else:
                continue
            if key not in b.columns or not np.isfinite([lo, hi, rb[key]]).all():
                continue
            # a Wilson bound of a rate of 1 may round to 1 - 1e-16: 1e-12 of slack
            rows.append({"variant": variant, "figure": key, "a": ra[key], "lo": lo,
                         "hi": hi, "b": rb[key],
                         "inside": bool(lo - 1e-12 <= rb[key] <= hi + 1e-12)})
    return pd.DataFrame(rows)


def same_rows(x: pd.Series, y: pd.Series) -> np.ndarray:
    """Per row: the two values are bitwise equal (floats as their 64-bit patterns)."""
    u, v = x.to_numpy(), y.to_numpy()
    if u.dtype.kind == "f" and v.dtype.kind == "f":
        if u.dtype != v.dtype:
            return np.zeros(len(u), bool)
        return u.view(np.uint64 if u.itemsize == 8 else np.uint32) == v.view(
            np.uint64 if v.itemsize == 8 else np.uint32)
    return (x.reset_index(drop=True) == y.reset_index(drop=True)).to_numpy()


def exact(a: pd.DataFrame, b: pd.DataFrame, ignore=()) -> str | None:
    """None when every shared column (but ``ignore``) is bitwise equal, else the first
    column that is not."""
    if len(a) != len(b):
        return f"row count {len(a)} != {len(b)}"
    for c in [c for c in a.columns if c in b.columns and c not in ignore]:
        if not same_rows(a[c], b[c]).all():
            return c
    return None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--show", type=int, default=10, help="disagreeing rounds to list")
    ap.add_argument("--exact", action="store_true",
                    help="check the shared columns are bitwise equal instead")
    ap.add_argument("--ignore", default="",
                    help="with --exact: comma-separated columns left out (their changes are "
                         "counted)")
    args = ap.parse_args()
    if args.exact:
        a, b = load(args.a), load(args.b)
        ignore = [c for c in args.ignore.split(",") if c]
        bad = exact(a, b, ignore)
        if bad is not None:
            sys.exit(f"DIFFERENT: {bad}")
        shared = [c for c in a.columns if c in b.columns and c not in ignore]
        only = sorted(set(a.columns) ^ set(b.columns))
        print(f"IDENTICAL: {len(a)} rows x {len(shared)} columns"
              + (f" (columns only in one: {only})" if only else ""))
        for c in ignore:
            if c in a.columns and c in b.columns:
                print(f"  {c}: {int((~same_rows(a[c], b[c])).sum())} of {len(a)} rows differ")
        return
    from jaxcr import results  # the summary's one owner

    table, parted = compare(load(args.a), load(args.b))
    print(table.to_string(float_format=lambda x: f"{x:.3f}"))
    print(f"\n{len(parted)} rounds with a different status; first {args.show}:")
    with pd.option_context("display.width", 200, "display.max_columns", 20):
        print(parted.head(args.show).to_string(index=False))
    if len(parted):
        big = (parted[["max_dq_a", "max_dq_b"]].max(axis=1) > 0.1).mean()
        print(f"share of those with a single step > 0.1 rad in either run: {big:.0%}")
    inside = summary_inside(results.load(args.a).summary().set_index("variant"),
                            results.load(args.b).summary().set_index("variant"))
    if len(inside):
        out = inside[~inside.inside]
        print(f"\nsummary figures of B inside A's 95 % intervals: {int(inside.inside.sum())} "
              f"of {len(inside)}" + ("" if out.empty else "; outside:"))
        if not out.empty:
            print(out.to_string(index=False))


if __name__ == "__main__":
    main()
