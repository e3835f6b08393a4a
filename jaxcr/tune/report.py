"""The tune run's report: the learning curve and the start-versus-tuned table."""

from __future__ import annotations

import math

import pandas as pd
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator


def evaluation_markdown(start: pd.DataFrame, tuned: pd.DataFrame) -> str:
    """Start versus tuned summaries (``results.summarize``) with their 95 % intervals."""
    def rate(r, k):
        return f"{r[k]:.1%} [{r[k + '_lo']:.1%}, {r[k + '_hi']:.1%}]"

    def mean(r, k, spec):
        return "–" if math.isnan(r[k]) else f"{r[k]:{spec}} ± {r[k + '_ci']:{spec}}"

    lines = ["| variant | params | success | collision-free | encircled | axis error | steps |",
             "|---|---|---|---|---|---|---|"]
    for (_, a), (_, b) in zip(start.iterrows(), tuned.iterrows()):
        for label, r in (("start", a), ("tuned", b)):
            lines.append(f"| {r['variant']} | {label} | {rate(r, 'success_rate')} | "
                         f"{rate(r, 'collision_free_rate')} | {rate(r, 'encircled_rate')} | "
                         f"{mean(r, 'axis_error', '.4f')} | {mean(r, 'steps', '.1f')} |")
    return "\n".join(lines) + "\n"


def learning_curve(history: pd.DataFrame, keys: tuple[str, ...], title: str) -> Figure:
    """(a) the objective of the mean and the population per iteration; (b) the tuned
    values (log scale)."""
    fig = Figure(figsize=(11.0, 4.2), dpi=120, layout="constrained")
    ax_a, ax_b = fig.subplots(1, 2)
    it = history["iteration"].to_numpy()
    ax_a.plot(it, history["objective"], "k-", lw=1.6, label="current mean")
    ax_a.plot(it, history["population_mean"], color="tab:blue", lw=1.0, label="population mean")
    ax_a.plot(it, history["population_min"], color="tab:green", lw=1.0, label="population best")
    ax_a.set_xlabel("iteration")
    ax_a.set_ylabel("objective (lower is better)")
    ax_a.grid(alpha=0.3)
    ax_a.legend(fontsize=8)
    ax_a.set_title("(a) objective on each iteration's targets", fontsize=10)
    for k in keys:
        ax_b.plot(it, history[f"value/{k}"], lw=1.3, label=k)
    ax_b.set_yscale("log")
    for ax in (ax_a, ax_b):  # iterations are whole numbers
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax_b.set_xlabel("iteration")
    ax_b.set_ylabel("value")
    ax_b.grid(alpha=0.3, which="both")
    ax_b.legend(fontsize=8)
    ax_b.set_title("(b) tuned values (the search mean)", fontsize=10)
    fig.suptitle(title, fontsize=11)
    return fig
