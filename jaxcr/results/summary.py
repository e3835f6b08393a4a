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
    largest single-step ``max |delta q|`` of any round, rad). The moving target's (ours;
    NaN for folders written before these columns): ``held_rate`` with ``_lo``/``_hi``,
    ``tumble_rate`` (deg/s) and ``drift_speed`` (m/s) means over the rounds,
    ``time_to_encircle`` (the median over the rounds whose stop test held, s) and
    ``relative_speed`` (the median over the held rounds, m/s).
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
        row.update(_moving(d))
        ref = paper.get(name, PaperRef())
        row.update({"paper_success_rate": nan(ref.success_rate),
                    "paper_axis_error": nan(ref.axis_error), "paper_steps": nan(ref.steps)})
        rows.append(row)
    return pd.DataFrame(rows)


def _moving(d: pd.DataFrame) -> dict[str, float]:
    """The moving target's summary columns of one variant's rows (``summarize``)."""
    nan = float("nan")
    if "held" not in d.columns:  # written before the clock existed
        return {"held_rate": nan, "held_rate_lo": nan, "held_rate_hi": nan,
                "tumble_rate": nan, "drift_speed": nan, "time_to_encircle": nan,
                "relative_speed": nan}
    row: dict[str, float] = {}
    held = d["held"].to_numpy(bool)
    _rate(row, "held_rate", aggregate.rate(held), held)
    t = d["time_to_encircle"].to_numpy(float)
    t = t[np.isfinite(t)]
    speed = d["relative_speed"].to_numpy(float)[held]
    row.update({"tumble_rate": float(d["tumble_rate"].mean()) if len(d) else nan,
                "drift_speed": float(d["drift_speed"].mean()) if len(d) else nan,
                "time_to_encircle": float(np.median(t)) if t.size else nan,
                "relative_speed": float(np.median(speed)) if speed.size else nan})
    return row


def moves(runs: pd.DataFrame) -> bool:
    """Whether ``runs`` plan a moving target or a hold that changed an outcome: then the
    Markdown summary shows ``held`` and the time to encircle."""
    if "held" not in runs.columns:
        return False
    still = (runs["tumble_rate"] == 0) & (runs["drift_speed"] == 0)
    plain = runs["held"] == (runs["success"] & runs["encircled"])
    return not bool((still & plain).all())


def _fmt(x: float, spec: str) -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def markdown_cell(text: Any) -> str:
    """``text`` as one Markdown table cell: ``|`` and ``\\`` escaped, line breaks as spaces."""
    text = " ".join(str(text).split())
    return text.replace("\\", "\\\\").replace("|", "\\|")


def summary_markdown(summary: pd.DataFrame, note: str = "", moving: bool = False) -> str:
    """Markdown table, ours and the paper's side by side (variant names escaped,
    ``markdown_cell``); ``note`` (e.g. why the paper's values are not shown) follows it.
    With ``moving`` (``moves(runs)``) it adds the tumble rate, the drift speed, ``held``
    (with its 95 % interval) and the median time to encircle."""
    head = ("| variant | rounds | success (ours) | success (paper) | axis error (ours) | "
            "axis error (paper) | steps (ours) | steps (paper) | collision-free | "
            "enclosed success | encircled | mean min clearance (m) |")
    n_cols = 12
    if moving:
        head += (" tumble (deg/s) | drift (m/s) | held [95 % CI] | median time to encircle "
                 "(s) |")
        n_cols += 4
    lines = [head, "|" + "---|" * n_cols]
    for r in summary.itertuples(index=False):
        line = (
            f"| {markdown_cell(r.variant)} | {r.rounds} | {_fmt(r.success_rate, '.1%')} | "
            f"{_fmt(r.paper_success_rate, '.1%')} | {_fmt(r.axis_error, '.5f')} | "
            f"{_fmt(r.paper_axis_error, '.5f')} | {_fmt(r.steps, '.2f')} | "
            f"{_fmt(r.paper_steps, '.2f')} | {_fmt(r.collision_free_rate, '.1%')} | "
            f"{_fmt(r.enclosed_success_rate, '.1%')} | {_fmt(r.encircled_rate, '.1%')} | "
            f"{_fmt(r.min_clearance, '.4f')} |"
        )
        if moving:
            line += (f" {_fmt(r.tumble_rate, '.3g')} | {_fmt(r.drift_speed, '.3g')} | "
                     f"{_fmt(r.held_rate, '.1%')} [{_fmt(r.held_rate_lo, '.1%')}, "
                     f"{_fmt(r.held_rate_hi, '.1%')}] | {_fmt(r.time_to_encircle, '.1f')} |")
        lines.append(line)
    warnings = hidden_collisions(summary)
    if warnings:
        lines += [""] + warnings
    if note:
        lines += ["", " ".join(note.split())]
    return "\n".join(lines) + "\n"


def hidden_collisions(summary: pd.DataFrame) -> list[str]:
    """One warning line per variant whose ``success`` hides collisions: some of its
    successful plans collided (``success_rate > collision_free_rate``). ``success`` is
    the paper's gap test alone; ``encircled`` (ours) counts only collision-free cages."""
    lines = []
    for r in summary.itertuples(index=False):
        ok = int(r.successes)
        clean = int(round(r.collision_free_rate * r.rounds))
        if ok > clean:
            lines.append(
                f"warning: {markdown_cell(r.variant)}: {ok - clean} of its {ok} successful "
                f"plans collided (success {_fmt(r.success_rate, '.1%')}, collision-free "
                f"{_fmt(r.collision_free_rate, '.1%')}, mean min clearance "
                f"{_fmt(r.min_clearance, '.3f')} m): success is the paper's gap test, "
                f"which passes plans that go through the target; read encircled "
                f"({_fmt(r.encircled_rate, '.1%')}) for collision-free cages.")
    return lines


#: Presets that are our planners, not readings of the paper (``presets.DESCRIPTIONS``).
OURS = ("enveloping", "physical")


def paper_note(config: Config, robot: Robot) -> str:
    """Why the config's paper values are not shown (``config.paper_applies``), what they
    are when a variant plans with one of our planners (``OURS``), or ``""``."""
    if not config.paper:
        return ""
    applies, why = paper_applies(config, robot)
    if not applies:
        return f"Paper values not shown: this is not the paper's Table 3 ({why})."
    ours = sorted({v.preset or config.preset for v in config.variants} & set(OURS))
    if ours:
        return (f"The paper's values are its own planner's (Table 3), shown for comparison; "
                f"this run plans with ours ({', '.join(ours)}), not the paper's.")
    return ""
