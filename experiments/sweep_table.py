"""The variant sweep against Table 3: one row per reading, with a match score.

    python experiments/sweep_table.py results/sweep

Reads ``summary.csv`` of a sweep folder (variants named ``<reading>/with_posture`` and
``<reading>/without_posture``) and prints a markdown table: per reading, our success
rate, collision-free rate, encircled rate, mean axis error and mean steps for both methods, and the
match score to the paper's Table 3,

    score = sum over the two methods of |d success| / 0.05 + |d axis error| / 0.05
            + |d steps| / 20       (jaxcr.objectives.paper_distance),

i.e. the distance in units of "5 points of success rate, 0.05 of axis error, 20
steps" -- what a reader would call a match. Rows are sorted by score; the lowest is
the reading that best reproduces the paper.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from jaxcr import config as cfg
from jaxcr import objectives

#: Table 3 as configs/table3.yaml records it (row labels as the prose reads them)
PAPER = {
    name: (ref.success_rate, ref.axis_error, ref.steps)
    for name, ref in cfg.parse(
        Path(__file__).resolve().parents[1] / "configs" / "table3.yaml"
    ).paper.items()
}


def score(row_with: pd.Series, row_without: pd.Series) -> float:
    """``objectives.paper_distance`` of the two methods' summary rows."""
    return sum(objectives.paper_row_distance((row.success_rate, row.axis_error, row.steps),
                                             PAPER[key])
               for row, key in ((row_with, "with_posture"), (row_without, "without_posture")))


def table(summary: pd.DataFrame) -> pd.DataFrame:
    s = summary.assign(
        reading=summary.variant.str.rsplit("/", n=1).str[0],
        method=summary.variant.str.rsplit("/", n=1).str[1],
    )
    rows = []
    for reading, g in s.groupby("reading", sort=False):
        w = g[g.method == "with_posture"].iloc[0]
        wo = g[g.method == "without_posture"].iloc[0]
        rows.append({
            "reading": reading,
            "succ w": w.success_rate, "cf w": w.collision_free_rate, "enc w": w.encircled_rate,
            "err w": w.axis_error, "steps w": w.steps,
            "succ w/o": wo.success_rate, "cf w/o": wo.collision_free_rate,
            "enc w/o": wo.encircled_rate, "err w/o": wo.axis_error, "steps w/o": wo.steps,
            "score": score(w, wo),
        })
    return pd.DataFrame(rows).sort_values("score", kind="stable")


def markdown(df: pd.DataFrame) -> str:
    fmt = {"succ w": "{:.1%}", "cf w": "{:.1%}", "succ w/o": "{:.1%}", "cf w/o": "{:.1%}",
           "enc w": "{:.1%}", "enc w/o": "{:.1%}",
           "err w": "{:.3f}", "err w/o": "{:.3f}", "steps w": "{:.1f}", "steps w/o": "{:.1f}",
           "score": "{:.1f}"}
    head = "| " + " | ".join(df.columns) + " |"
    lines = [head, "|" + "---|" * len(df.columns)]
    paper = {"reading": "**paper (Table 3)**", "score": 0.0}
    for key, suffix in (("with_posture", "w"), ("without_posture", "w/o")):
        succ, err, steps = PAPER[key]
        paper.update({f"succ {suffix}": succ, f"cf {suffix}": None, f"enc {suffix}": None,
                      f"err {suffix}": err, f"steps {suffix}": steps})
    for r in [paper, *df.to_dict("records")]:
        cells = [str(r[c]) if c == "reading" else
                 ("–" if pd.isna(r[c]) else fmt[c].format(r[c])) for c in df.columns]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder")
    args = ap.parse_args()
    path = Path(args.folder) / "summary.csv"
    if not path.is_file():
        sys.exit(f"error: {args.folder}: no summary.csv (run configs/sweep.yaml first)")
    print(markdown(table(pd.read_csv(path))))


if __name__ == "__main__":
    main()
