"""The moving-target sweep: how often a plan holds the target, and how fast it encircles
it, against the target's tumble rate (or, for a drifting sweep, its drift speed)."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd

from jaxcr.aggregate import wilson_interval
from jaxcr.figures import draw

#: x-axis columns ``fig_tumbling`` can use, and their labels.
X_COLUMNS = {"tumble_rate": "tumble rate $\\omega_p$ (deg/s)",
             "drift_speed": "drift speed (m/s)"}
#: Most points per family: a family with more distinct x values (a rate drawn from a
#: range per round) is grouped into this many bins of (nearly) equal round counts.
MAX_POINTS = 12
#: Family of a variant whose whole name is the rate part (e.g. ``rate_2``).
ALL_VARIANTS = "all variants"
_SWEEP_PART = re.compile(r"(?:^|[_/-])(?:rate|drift)_[0-9][0-9.p]*[A-Za-z]*$")


def family(variant: str) -> str:
    """The curve a variant belongs to: its name without its trailing ``rate_<x>`` and
    ``drift_<x>`` parts (``<x>``: a number, optionally with a unit such as ``mm``; after
    ``_``, ``/`` or ``-``, or the whole name), e.g. ``paper_best_rate_2 -> paper_best``,
    ``enveloping_rate_2_drift_0.01 -> enveloping``, ``rate_5`` and ``drift_2mm`` ->
    ``ALL_VARIANTS``; a name without one is its own family (one point per
    distinct x value)."""
    name = stripped = str(variant)
    while (shorter := _SWEEP_PART.sub("", stripped)) != stripped:
        stripped = shorter
    if stripped == name:
        return name
    return stripped or ALL_VARIANTS


def _distinct(runs: pd.DataFrame, column: str) -> int:
    """Distinct values of ``column`` rounded to 1e-9 (0 without the column)."""
    if column not in runs:
        return 0
    return int(np.unique(np.round(runs[column].to_numpy(dtype=float), 9)).size)


def sweep_column(runs: pd.DataFrame) -> str:
    """The x-axis column of ``fig_tumbling``: ``drift_speed`` where the runs hold several
    drift speeds and one tumble rate (a drifting sweep), ``tumble_rate`` otherwise (both
    varying: the tumble rate)."""
    drifting = _distinct(runs, "drift_speed") > 1 and _distinct(runs, "tumble_rate") <= 1
    return "drift_speed" if drifting else "tumble_rate"


def sweep_varies(runs: pd.DataFrame) -> bool:
    """Whether the runs are a moving-target sweep ``fig_tumbling`` can draw: they have
    the columns it reads, and more than one tumble rate or drift speed (rounded to 1e-9,
    as ``sweep_points`` groups them)."""
    need = ("tumble_rate", "drift_speed", "held", "time_to_encircle")
    return all(c in runs for c in need) and any(_distinct(runs, c) > 1 for c in X_COLUMNS)


def sweep_points(runs: pd.DataFrame, x: str | None = None) -> pd.DataFrame:
    """The numbers ``fig_tumbling`` draws, one row per (family, x point).

    Rows of one family are grouped by their ``x`` value rounded to 1e-9 (so a rate
    converted deg -> rad -> deg stays one point), drawn at that value; with more than
    ``MAX_POINTS`` distinct values they are cut into ``MAX_POINTS`` bins of consecutive
    values and nearly equal counts, each drawn at its rows' mean ``x``.

    Columns: ``family``, ``x`` (the point's value of the ``x`` column), ``n``
    (rounds), ``held`` (rounds held), ``held_rate``, ``held_lo``/``held_hi`` (95 %
    Wilson interval, ``aggregate.wilson_interval``), ``n_time`` (rounds with a finite
    ``time_to_encircle``: the stop test held), ``time_median``, ``time_q1``, ``time_q3``
    (s, over those rounds; NaN without any).
    """
    x = sweep_column(runs) if x is None else x
    if x not in X_COLUMNS:
        raise ValueError(f"x: expected one of {sorted(X_COLUMNS)}, got {x!r}")
    fam = runs["variant"].astype(str).map(family)
    rows = []
    for f in dict.fromkeys(fam):  # families in variant (first-appearance) order
        d = runs[(fam == f).to_numpy()]
        values = d[x].to_numpy(dtype=float)
        keys = np.round(values, 9)
        distinct = np.unique(keys)
        if len(distinct) <= MAX_POINTS:
            groups = [(float(k), np.flatnonzero(keys == k)) for k in distinct]
        else:
            groups = [(float(values[g].mean()), g) for g in
                      np.array_split(np.argsort(values, kind="stable"), MAX_POINTS)]
        for at, g in groups:
            held = d["held"].to_numpy(dtype=bool)[g]
            t = d["time_to_encircle"].to_numpy(dtype=float)[g]
            t = t[np.isfinite(t)]
            lo, hi = wilson_interval(int(held.sum()), int(held.size))
            q1, med, q3 = np.percentile(t, [25, 50, 75]) if t.size else (np.nan,) * 3
            rows.append({"family": f, "x": at, "n": int(held.size),
                         "held": int(held.sum()), "held_rate": float(held.mean()),
                         "held_lo": lo, "held_hi": hi, "n_time": int(t.size),
                         "time_median": float(med), "time_q1": float(q1),
                         "time_q3": float(q3)})
    return pd.DataFrame(rows, columns=["family", "x", "n", "held", "held_rate", "held_lo",
                                       "held_hi", "n_time", "time_median", "time_q1",
                                       "time_q3"])


def _curve(ax, d, mid: str, lo: str, hi: str, colour: str, family: str,
           gids: tuple[str, str]) -> None:
    """One family's line (``d[mid]`` against ``d["x"]``) with error bars from ``d[lo]`` to
    ``d[hi]``; gids ``<gids[0]>:<family>`` (line) and ``<gids[1]>:<family>`` (bars)."""
    xs, y = d["x"].to_numpy(), d[mid].to_numpy()
    err = np.stack([y - d[lo].to_numpy(), d[hi].to_numpy() - y])
    (line,) = ax.plot(xs, y, marker="o", ms=4, color=colour, label=family)
    line.set_gid(f"{gids[0]}:{family}")
    eb = ax.errorbar(xs, y, yerr=err, fmt="none", ecolor=colour, capsize=3, lw=1)
    eb.lines[2][0].set_gid(f"{gids[1]}:{family}")


@draw.default_style
def fig_tumbling(runs: pd.DataFrame, title: str | None = None, x: str | None = None):
    """The moving-target sweep in two panels, one line per family (``family``).

    (a) the held rate (``results`` column ``held``: encircled and kept encircled,
    collision-free, for the whole hold) with 95 % Wilson intervals; (b) the time to
    encircle (s): the median, with the interquartile range as error bars, over the
    rounds whose stop test held (a finite ``time_to_encircle``; points without any are
    left out), both against ``x``: the tumble rate (deg/s), or for a drifting sweep
    (several drift speeds, one tumble rate: ``sweep_column``) the drift speed (m/s).
    The numbers are ``sweep_points``.

    Args:
      runs: ``runs.parquet`` rows (``variant``, ``tumble_rate``, ``drift_speed``,
        ``held``, ``time_to_encircle``).
      title: the figure's title (``make_all``: the config's name).
      x: ``"tumble_rate"`` or ``"drift_speed"`` (default: ``sweep_column(runs)``).

    Lines carry gids ``held:<family>`` and ``time:<family>`` (the plotted values), their
    error bars (LineCollections) ``held_ci:<family>`` and ``time_iqr:<family>``.
    """
    x = sweep_column(runs) if x is None else x
    pts = sweep_points(runs, x)
    fig = draw.figure((12.0, 4.6))
    ax_a, ax_b = fig.subplots(1, 2, sharex=True)
    for i, (f, d) in enumerate(pts.groupby("family", sort=False)):
        colour = f"C{i % 10}"
        d = d.sort_values("x", kind="stable")
        _curve(ax_a, d, "held_rate", "held_lo", "held_hi", colour, f, ("held", "held_ci"))
        t = d[np.isfinite(d["time_median"].to_numpy())]
        if not t.empty:
            _curve(ax_b, t, "time_median", "time_q1", "time_q3", colour, f, ("time", "time_iqr"))
    ax_a.set_ylim(-0.03, 1.03)
    ax_a.set_ylabel("held rate (fraction of rounds)")
    ax_a.set_title("(a) held: encircled, and kept encircled and collision-free for the hold"
                   "\n(95 % Wilson intervals)", fontsize=10)
    ax_b.set_ylabel("time to encircle (s)")
    ax_b.set_title("(b) time to encircle: median and interquartile range\nover the rounds "
                   "whose stop test held (finite time_to_encircle)", fontsize=10)
    ax_b.set_ylim(bottom=0.0)
    for ax in (ax_a, ax_b):
        ax.set_xlabel(X_COLUMNS[x])
        ax.grid(alpha=0.3)
    if not pts.empty:
        ax_a.legend(loc="best", fontsize=8)
    sweep = "drift speed" if x == "drift_speed" else "tumble rate"
    n = int(pts["n"].min()) if not pts.empty else 0
    fig.suptitle(f"{title or 'Moving target'}: outcomes against the target's {sweep} "
                 f"(at least {n} rounds per point)", fontsize=11)
    return fig
