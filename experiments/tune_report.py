"""Start versus tuned values of tune runs, beside the paper's Table 3 numbers.

    python experiments/tune_report.py results/tune_paper_best results/tune_physical

For each tune output folder (``python -m jaxcr.tune``): per variant, the held-out
evaluation's success rate, axis error and steps with the start and the tuned values, the
paper's numbers, and each row's distance to them (``objectives.paper_row_distance``, the
``paper_match`` objective's terms: abs(d success) / 0.05 + abs(d axis error) / 0.05 +
abs(d steps) / 20), then the tuned values themselves (``tuned.yaml``).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import yaml

from jaxcr import objectives, results
from jaxcr import tune as tn


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+")
    a = ap.parse_args()
    print("| tune | variant | params | success | axis error | steps | collision-free | encircled "
          "| paper (success / axis error / steps) | distance to the paper |")
    print("|" + "---|" * 10)
    tuned_values = []
    for folder in map(Path, a.folders):
        for label in ("start", "tuned"):
            res = results.load(folder / tn.EVALUATION / label)
            summary = res.summary()
            for r in summary.itertuples(index=False):
                paper = (r.paper_success_rate, r.paper_axis_error, r.paper_steps)
                have = not all(math.isnan(x) for x in paper)
                dist = (objectives.paper_row_distance(
                    (r.success_rate, r.axis_error, r.steps), paper) if have else math.nan)
                ptxt = (f"{100 * paper[0]:.1f} % / {paper[1]:.3f} / {paper[2]:.1f}"
                        if have else "–")
                print(f"| {folder.name} | {r.variant} | {label} | {100 * r.success_rate:.1f} % | "
                      f"{r.axis_error:.4f} | {r.steps:.1f} | {100 * r.collision_free_rate:.1f} % | "
                      f"{100 * r.encircled_rate:.1f} % | {ptxt} | {dist:.2f} |")
        data = yaml.safe_load((folder / tn.TUNED).read_text())
        for v in data["variants"]:
            vals = ", ".join(f"{k} {x:.4g}" for k, x in v["params"].items())
            tuned_values.append(f"- {folder.name}, {v['name']}: {vals}")
    print("\nTuned values:\n")
    print("\n".join(tuned_values))


if __name__ == "__main__":
    main()
