"""The "Beyond the paper" table: per variant of one or more result folders, what the
paper's headline shows and what it hides.

    python experiments/beyond_table.py results/beyond
    python experiments/beyond_table.py results/beyond_s0 results/beyond_s1 results/beyond_s2

Columns (``jaxcr.results.summarize``, the one owner of the summary): the stop test's
success rate, the paper's gap test at the end, collision-free success (the swept path,
exact contact), encircled (``metrics.encircled``) with its 95 % Wilson interval, the
start-collision rate (C0 already overlaps the target) and encircled among the clear
starts, the mean target draws rejected per round (valid starts), the mean axis error and
steps over successes, and the largest single step. Several folders (e.g. one per seed)
give one row per (folder, variant).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from jaxcr import results


def pct(x: float) -> str:
    return f"{100 * x:.1f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+")
    a = ap.parse_args()
    print("| run | variant | rounds | success | gap test | collision-free | encircled [95 % CI] "
          "| start collides | encircled, clear start | rejected draws | axis error | steps "
          "| max step (rad) |")
    print("|" + "---|" * 13)
    for folder in a.folders:
        res = results.load(folder)
        names = list(dict.fromkeys(res.runs["variant"]))
        seed = int(res.runs["seed"].iloc[0])
        summary = results.summarize(res.runs, names)
        for r in summary.itertuples(index=False):
            print(f"| {Path(folder).name} (seed {seed}) | {results.markdown_cell(r.variant)} | "
                  f"{r.rounds} | {pct(r.success_rate)} | {pct(r.gap_test_rate)} | "
                  f"{pct(r.collision_free_rate)} | {pct(r.encircled_rate)} "
                  f"[{pct(r.encircled_rate_lo)}, {pct(r.encircled_rate_hi)}] | "
                  f"{pct(r.start_collision_rate)} | {pct(r.encircled_clear_start_rate)} | "
                  f"{r.rejected_draws:.3f} | "
                  f"{r.axis_error:.4f} | {r.steps:.1f} | {r.max_step:.3g} |")


if __name__ == "__main__":
    main()
