"""The free-floating servicer (configs/floating_base.yaml): how often a plan encircles the
target, and how far it turns the servicer's base, against the base-to-arm mass ratio."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.lines import Line2D
from matplotlib.ticker import FuncFormatter, NullLocator

from jaxcr import results
from jaxcr.aggregate import wilson_interval
from jaxcr.figures import draw
from jaxcr.figures.tumbling import _curve

#: The base-attitude goal (deg): a plan that turns the base by at most this much leaves
#: the servicer's attitude control little to undo (configs/floating_base.yaml).
GOAL_ATTITUDE = 2.0
#: What separates a variant's reaction mode from its mass ratio (``aware_ratio_20``).
RATIO_PART = "_ratio_"
#: Colour-blind-safe Okabe-Ito colours: the study's reaction modes, then the others.
MODE_COLORS = {"ignore": "#D55E00", "aware": "#0072B2", "attitude": "#009E73"}
OTHER_COLORS = ("#E69F00", "#CC79A7", "#56B4E9", "#F0E442")
FIXED_COLOR = "#000000"
#: The columns ``fig_floating`` reads (besides the rate column, ``rate_column``).
COLUMNS = ("variant", "base", "mass_ratio", "base_attitude_change")


def mode(variant: str) -> str:
    """The curve a free-base variant belongs to: its name before ``_ratio_``
    (``aware_ratio_20 -> aware``); a name without it is its own mode."""
    name = str(variant)
    head = name.split(RATIO_PART, 1)[0]
    return head if RATIO_PART in name and head else name


def floating_varies(runs: pd.DataFrame) -> bool:
    """Whether ``fig_floating`` has something to draw: the runs have the columns it reads
    and some ``base == "free"`` rows (``make_all`` writes ``floating`` then)."""
    need = (*COLUMNS, "encircled")
    return all(c in runs for c in need) and bool((runs["base"].astype(str) == "free").any())


def rate_column(runs: pd.DataFrame) -> str:
    """Panel (a)'s outcome: ``held`` where the runs move the target or a hold changed an
    outcome (``results.moves``, the test the summary shows ``held`` by), else
    ``encircled`` (with no hold, ``held`` is only ``success & encircled``)."""
    return "held" if results.moves(runs) else "encircled"


def attitude_stats(values) -> tuple[float, float, int]:
    """``(median, 95th percentile, n)`` of the finite base attitude changes (deg);
    ``(nan, nan, 0)`` without any. The figure and ``experiments/floating_table.py`` both
    use it."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return float("nan"), float("nan"), 0
    med, p95 = np.percentile(v, [50, 95])
    return float(med), float(p95), int(v.size)


def floating_points(runs: pd.DataFrame, column: str | None = None) -> pd.DataFrame:
    """The numbers ``fig_floating`` draws, one row per (mode, mass ratio).

    Free-base rows are grouped by ``mode(variant)`` (first-appearance order) and their
    ``mass_ratio`` rounded to 1e-9; each fixed-base variant is one row (``mode``: its
    name, ``x``: ``inf``).

    Columns: ``mode``, ``base``, ``x`` (the mass ratio), ``n`` (rounds), ``k`` (rounds
    with ``column`` true; default ``rate_column(runs)``), ``rate``, ``lo``/``hi`` (95 %
    Wilson interval, ``aggregate.wilson_interval``), ``attitude_n``, ``attitude_median``,
    ``attitude_p95`` (deg, ``attitude_stats``).
    """
    column = rate_column(runs) if column is None else column
    free = (runs["base"].astype(str) == "free").to_numpy()
    names = runs["variant"].astype(str)
    key = np.where(free, names.map(mode), names)
    ratio = runs["mass_ratio"].to_numpy(dtype=float)
    rows = []
    for is_free, m in dict.fromkeys(zip(free.tolist(), key.tolist())):
        sel = (free == is_free) & (key == m)
        ks = np.round(ratio[sel], 9) if is_free else np.full(int(sel.sum()), np.inf)
        for r in np.unique(ks):
            d = runs.iloc[np.flatnonzero(sel)[ks == r]]
            flags = d[column].to_numpy(dtype=bool)
            lo, hi = wilson_interval(int(flags.sum()), int(flags.size))
            med, p95, n_att = attitude_stats(d["base_attitude_change"])
            rows.append({"mode": m, "base": "free" if is_free else "fixed", "x": float(r),
                         "n": int(flags.size), "k": int(flags.sum()),
                         "rate": float(flags.mean()), "lo": lo, "hi": hi,
                         "attitude_n": n_att, "attitude_median": med, "attitude_p95": p95})
    return pd.DataFrame(rows, columns=["mode", "base", "x", "n", "k", "rate", "lo", "hi",
                                       "attitude_n", "attitude_median", "attitude_p95"])


def _colours(modes) -> dict[str, str]:
    """Okabe-Ito colours: the study's modes their own, the others in turn."""
    others = iter(OTHER_COLORS * (1 + len(modes) // len(OTHER_COLORS)))
    return {m: MODE_COLORS.get(m) or next(others) for m in modes}


@draw.default_style
def fig_floating(runs: pd.DataFrame, title: str | None = None):
    """The free-floating servicer in two panels against the base-to-arm mass ratio (log
    axis, ticked at the ratios present), one line per reaction mode (``mode``: ignore,
    aware, attitude, or a free-base variant's own name).

    (a) the ``encircled`` rate (``results`` column: the swept path clear, the sideways
    escape blocked) with 95 % Wilson intervals, or the ``held`` rate where the runs have a
    moving target or a hold that changed an outcome (``rate_column``); each fixed-base
    variant as a horizontal black line with its interval as a band. (b) the base's
    attitude change at the end (deg, ``base_attitude_change``): the median (solid) and
    the 95th percentile (dashed) over the rounds with a finite value, with the 2 deg goal
    (``GOAL_ATTITUDE``) dotted; a log y axis where every plotted value is positive. A
    fixed base does not turn and is not drawn in (b). The numbers are
    ``floating_points``.

    Args:
      runs: ``runs.parquet`` rows (``variant``, ``base``, ``mass_ratio``,
        ``base_attitude_change``, ``encircled``; ``held``, ``success``, ``tumble_rate``,
        ``drift_speed`` for ``rate_column``).
      title: the figure's title (``make_all``: the config's name).

    Lines carry gids ``rate:<mode>`` (the plotted rates), ``fixed:<variant>``,
    ``attitude:<mode>``, ``attitude_p95:<mode>`` and ``goal``; the error bars
    (LineCollections) ``rate_ci:<mode>``, the fixed bands ``fixed_ci:<variant>``.
    """
    column = rate_column(runs)
    pts = floating_points(runs, column)
    free, fixed = pts[pts["base"] == "free"], pts[pts["base"] == "fixed"]
    colours = _colours(list(dict.fromkeys(free["mode"])))
    fig = draw.figure((12.0, 4.8))
    ax_a, ax_b = fig.subplots(1, 2, sharex=True)
    for m, d in free.groupby("mode", sort=False):
        d = d.sort_values("x", kind="stable")
        _curve(ax_a, d, "rate", "lo", "hi", colours[m], m, ("rate", "rate_ci"))
        a = d[np.isfinite(d["attitude_median"].to_numpy())]
        if not a.empty:
            (line,) = ax_b.plot(a["x"], a["attitude_median"], marker="o", ms=4,
                                color=colours[m], label=m)
            line.set_gid(f"attitude:{m}")
            (top,) = ax_b.plot(a["x"], a["attitude_p95"], ls="--", marker="v", ms=3,
                               color=colours[m])
            top.set_gid(f"attitude_p95:{m}")
    for r in fixed.itertuples(index=False):
        label = "fixed base" if r.mode == "fixed" else f"{r.mode} (fixed base)"
        line = ax_a.axhline(r.rate, color=FIXED_COLOR, lw=1.2, ls="-.", label=label)
        line.set_gid(f"fixed:{r.mode}")
        band = ax_a.axhspan(r.lo, r.hi, color=FIXED_COLOR, alpha=0.1, lw=0)
        band.set_gid(f"fixed_ci:{r.mode}")
    goal = ax_b.axhline(GOAL_ATTITUDE, color="0.3", ls=":", lw=1.5,
                        label=f"goal: {GOAL_ATTITUDE:g} deg")
    goal.set_gid("goal")
    ax_b.annotate(f"goal {GOAL_ATTITUDE:g} deg", (0.01, GOAL_ATTITUDE),
                  xycoords=("axes fraction", "data"), xytext=(0, 3),
                  textcoords="offset points", fontsize=8, color="0.3")
    shown = free[["attitude_median", "attitude_p95"]].to_numpy(dtype=float)
    shown = shown[np.isfinite(shown)]
    if shown.size and (shown > 0).all():
        ax_b.set_yscale("log")
        ax_b.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    else:
        ax_b.set_ylim(bottom=0.0)
    ratios = sorted(set(free["x"].tolist()))
    for ax in (ax_a, ax_b):
        ax.set_xscale("log")
        if ratios:
            ax.set_xticks(ratios, [f"{r:g}" for r in ratios])
        ax.xaxis.set_minor_locator(NullLocator())
        ax.set_xlabel("base-to-arm mass ratio $m_{base} / m_{arm}$ (log scale)")
        ax.grid(alpha=0.3)
    what = ("held: encircled, and kept encircled and collision-free for the hold"
            if column == "held" else "encircled: swept path clear, sideways escape blocked")
    ax_a.set_ylim(-0.03, 1.03)
    ax_a.set_ylabel(f"{column} rate (fraction of rounds)")
    ax_a.set_title(f"(a) {what}\n(95 % Wilson intervals; fixed base: line and band)",
                   fontsize=10)
    ax_b.set_ylabel("base attitude change at the end (deg)")
    ax_b.set_title("(b) base attitude change: median (solid) and 95th percentile "
                   "(dashed)\nover the rounds with a finite value", fontsize=10)
    if not pts.empty:
        ax_a.legend(loc="best", fontsize=8)
    style = [Line2D([], [], color="0.4", marker="o", ms=4, label="median"),
             Line2D([], [], color="0.4", ls="--", marker="v", ms=3, label="95th percentile")]
    handles, _ = ax_b.get_legend_handles_labels()
    ax_b.legend(handles=handles + style, loc="best", fontsize=8)
    n = int(pts["n"].min()) if not pts.empty else 0
    fig.suptitle(f"{title or 'Free-floating servicer'}: outcomes against the base-to-arm "
                 f"mass ratio (at least {n} rounds per point)", fontsize=11)
    return fig
