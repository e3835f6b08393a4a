"""Round-by-round agreement of two result folders (e.g. float32 versus float64).

    python experiments/compare_runs.py results/table3 results/table3_f32

Joins the two ``runs.parquet`` on (variant, round) and prints, per variant, how often
the outcome (status, success, collision-free) agrees, how often the step count is
identical, and the rounds that part, with the quantities that show why (the largest
single-step joint change ``max_dq`` and the smallest clearance: a stiff repulsion
spike amplifies rounding differences into different trajectories).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--show", type=int, default=10, help="disagreeing rounds to list")
    args = ap.parse_args()
    table, parted = compare(load(args.a), load(args.b))
    print(table.to_string(float_format=lambda x: f"{x:.3f}"))
    print(f"\n{len(parted)} rounds with a different status; first {args.show}:")
    with pd.option_context("display.width", 200, "display.max_columns", 20):
        print(parted.head(args.show).to_string(index=False))
    if len(parted):
        big = (parted[["max_dq_a", "max_dq_b"]].max(axis=1) > 0.1).mean()
        print(f"share of those with a single step > 0.1 rad in either run: {big:.0%}")


if __name__ == "__main__":
    main()
