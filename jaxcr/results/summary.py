"""The summary of a run: ``summary.csv`` and ``summary.md``.

``summarize`` aggregates ``runs.parquet`` per variant with ``aggregate.aggregate`` (the
one aggregation the tuner's objectives use too) and adds 95 % intervals and the
paper's numbers; ``summary_markdown`` renders it. The CLI, the figures and the
notebook use the same functions.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
import pandas as pd

from jaxcr.config import Config, PaperRef, paper_applies
from jaxcr import aggregate
from jaxcr.robot import Robot


def _rate(row: dict, key: str, value: float, flags: np.ndarray) -> None:
    """``row[key]`` = ``value`` (the rate of ``flags``) with its Wilson interval
    ``_lo``/``_hi``."""
    lo, hi = aggregate.wilson_interval(int(flags.sum()), int(flags.size))
    row.update({key: float(value), f"{key}_lo": lo, f"{key}_hi": hi})


def summarize(runs: pd.DataFrame, names: Sequence[str],
              paper: dict[str, PaperRef] | None = None) -> pd.DataFrame:
    """Per variant (in ``names`` order): the aggregates of eq. (37)-(39)
    (``aggregate.aggregate``) with 95 % intervals, beside the paper's numbers (NaN
    where absent).

    Columns: ``variant, rounds, successes``; ``success_rate``, ``collision_free_rate``,
    ``enclosed_success_rate``, ``encircled_rate`` each with Wilson ``_lo``/``_hi``;
    ``axis_error`` and ``steps`` (means over successful rounds) each with ``_ci``
    (``1.96 s / sqrt(n)``); ``min_clearance`` (mean over all rounds, m);
    ``paper_success_rate``, ``paper_axis_error``, ``paper_steps``. Ours, for what the
    headline hides, each with ``_lo``/``_hi``: ``gap_test_rate`` (the paper's test
    ``final_gap < 2 r_tar`` at the end, whatever stopped the plan),
    ``start_collision_rate`` (the start itself overlaps the target: no plan from it can
    be collision-free), ``encircled_clear_start_rate`` (encircled among the rounds
    whose start is clear), ``axial_escape_rate`` (among the encircled rounds: the
    target can slide out along its axis); ``rejected_draws`` (mean target draws
    rejected per round, ``scenario.invalid_starts: resample``) and ``max_step`` (the
    largest single-step ``max |delta q|`` of any round, rad).
    """
    paper = paper or {}
    nan = lambda x: float("nan") if x is None else float(x)  # noqa: E731
    rows = []
    for name in names:
        d = runs[runs["variant"] == name]
        n = len(d)
        ok = d["success"].to_numpy(bool)
        collided = d["collided"].to_numpy(bool)
        enc = d["encircled"].to_numpy(bool)
        clear = d["start_clearance"].to_numpy(float) >= 0
        agg = aggregate.aggregate(ok, collided, enc, d["axis_error"].to_numpy(float),
                                  d["steps"].to_numpy(float), d["max_dq"].to_numpy(float))
        row: dict[str, Any] = {"variant": name, "rounds": n, "successes": int(ok.sum())}
        _rate(row, "success_rate", agg.success_rate, ok)
        _rate(row, "collision_free_rate", agg.collision_free_rate, ok & ~collided)
        enclosed = ok & d["enclosed"].to_numpy(bool)
        _rate(row, "enclosed_success_rate", aggregate.rate(enclosed), enclosed)
        _rate(row, "encircled_rate", agg.encircled_rate, enc)
        for key, flags in {
            "gap_test_rate": d["final_gap"].to_numpy(float) < 2 * d["r_tar"].to_numpy(float),
            "start_collision_rate": ~clear, "encircled_clear_start_rate": enc[clear],
            "axial_escape_rate": d["axial_escape"].to_numpy(bool)[enc],
        }.items():
            _rate(row, key, aggregate.rate(flags), flags)
        row.update({"rejected_draws": float(d["rejected_draws"].mean()) if n else float("nan"),
                    "max_step": float(agg.max_dq)})
        for key in ("axis_error", "steps"):
            _, half, _ = aggregate.mean_interval(d[key].to_numpy(float)[ok])
            row.update({key: float(getattr(agg, key)), f"{key}_ci": half})
        row["min_clearance"] = float(d["min_clearance"].mean()) if n else float("nan")
        ref = paper.get(name, PaperRef())
        row.update({"paper_success_rate": nan(ref.success_rate),
                    "paper_axis_error": nan(ref.axis_error), "paper_steps": nan(ref.steps)})
        rows.append(row)
    return pd.DataFrame(rows)


def _fmt(x: float, spec: str) -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def markdown_cell(text: Any) -> str:
    """``text`` as one Markdown table cell: ``|`` and ``\\`` escaped, line breaks as spaces."""
    text = " ".join(str(text).split())
    return text.replace("\\", "\\\\").replace("|", "\\|")


def summary_markdown(summary: pd.DataFrame, note: str = "") -> str:
    """Markdown table, ours and the paper's side by side (variant names escaped,
    ``markdown_cell``); ``note`` (e.g. why the paper's values are not shown) follows it."""
    head = ("| variant | rounds | success (ours) | success (paper) | axis error (ours) | "
            "axis error (paper) | steps (ours) | steps (paper) | collision-free | "
            "enclosed success | encircled | mean min clearance (m) |")
    lines = [head, "|" + "---|" * 12]
    for r in summary.itertuples(index=False):
        lines.append(
            f"| {markdown_cell(r.variant)} | {r.rounds} | {_fmt(r.success_rate, '.1%')} | "
            f"{_fmt(r.paper_success_rate, '.1%')} | {_fmt(r.axis_error, '.5f')} | "
            f"{_fmt(r.paper_axis_error, '.5f')} | {_fmt(r.steps, '.2f')} | "
            f"{_fmt(r.paper_steps, '.2f')} | {_fmt(r.collision_free_rate, '.1%')} | "
            f"{_fmt(r.enclosed_success_rate, '.1%')} | {_fmt(r.encircled_rate, '.1%')} | "
            f"{_fmt(r.min_clearance, '.4f')} |"
        )
    if note:
        lines += ["", " ".join(note.split())]
    return "\n".join(lines) + "\n"


def paper_note(config: Config, robot: Robot) -> str:
    """Why the config's paper values are not shown (``config.paper_applies``), or ``""``."""
    if not config.paper:
        return ""
    applies, why = paper_applies(config, robot)
    return "" if applies else f"Paper values not shown: this is not the paper's Table 3 ({why})."
