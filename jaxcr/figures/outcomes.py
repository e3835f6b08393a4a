"""Outcome maps: where each variant's targets succeed or fail, and histograms."""

from __future__ import annotations

import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator

from jaxcr.figures import draw

#: Every outcome class a round can fall in, worst first: label -> colour. ``encircled``
#: (the ``encircled`` column: the swept path clear, the target's sideways escape blocked)
#: overrides the others; "enclosed": ``enveloping_angle > pi``. Colours from the
#: colour-blind-safe Okabe-Ito palette, no two neighbouring hues; each class also has its
#: own marker (``OUTCOME_MARKERS``), so the classes differ without colour too.
OUTCOME_COLORS = {
    "non-finite": "#000000",
    "step limit": "#0072B2",
    "success, collided": "#E69F00",
    "success, collided, enclosed": "#CC79A7",
    "success, collision-free": "#F0E442",
    "success, collision-free, enclosed": "#56B4E9",
    "encircled": "#009E73",
}
#: A marker per outcome class (matplotlib names; the report uses the same shapes).
OUTCOME_MARKERS = {
    "non-finite": "X",
    "step limit": "s",
    "success, collided": "v",
    "success, collided, enclosed": "^",
    "success, collision-free": "D",
    "success, collision-free, enclosed": "P",
    "encircled": "o",
}


def outcome_classes(runs) -> dict[str, str]:
    """The classes (label -> colour, worst first) a runs table can have."""
    return dict(OUTCOME_COLORS)


def outcome_category(runs) -> np.ndarray:
    """Per round: its class in ``outcome_classes(runs)``, from ``status``, ``success``,
    ``collided``, ``enclosed`` and ``encircled`` (any round, whatever stopped it)."""
    success = runs["success"].to_numpy(dtype=bool)
    collided = runs["collided"].to_numpy(dtype=bool)
    enclosed = runs["enclosed"].to_numpy(dtype=bool)
    status = runs["status"].astype(str).to_numpy()
    cat = np.where(status == "non_finite", "non-finite", "step limit").astype(object)
    for hit, name in ((True, "collided"), (False, "collision-free")):
        base = success & (collided == hit)
        cat[base] = f"success, {name}"
        cat[base & enclosed] = f"success, {name}, enclosed"
    cat[runs["encircled"].to_numpy(dtype=bool)] = "encircled"
    return cat


@draw.default_style
def fig_outcomes(runs, max_variants: int = 6, title: str | None = None):
    """Outcome maps per variant (one row each, at most ``max_variants``): target positions
    in x-y and x-z coloured by outcome class (``outcome_category``: status; for
    successes collision and enclosure; encircled), and
    histograms of the steps and of the final axis error (successes filled, failures
    outlined). All rows share the axis limits, bins and colours; the legend lists only
    the classes that occur.

    Args:
      runs: ``runs.parquet`` rows (any number of variants). title: the figure's title
        (default "Outcomes per round").
    """
    names = list(dict.fromkeys(runs["variant"].astype(str)))
    shown = names[:max_variants]
    cat_all = outcome_category(runs)
    classes = {k: c for k, c in outcome_classes(runs).items() if (cat_all == k).any()}
    steps_all = runs["steps"].to_numpy(dtype=float)
    err_all = runs["axis_error"].to_numpy(dtype=float)
    smax = max(1.0, float(np.nanmax(steps_all)) if steps_all.size else 1.0)
    sbins = np.linspace(0, smax, 26)
    efin = err_all[np.isfinite(err_all)]
    emax = float(efin.max()) if efin.size and efin.max() > 0 else 1.0
    ebins = np.linspace(0, emax * 1.0001, 26)

    def lims(col):
        v = runs[col].to_numpy(dtype=float)
        lo, hi = float(np.nanmin(v)), float(np.nanmax(v))
        pad = max(0.05 * (hi - lo), 0.01)
        return lo - pad, hi + pad

    xl, yl, zl = lims("target_x"), lims("target_y"), lims("target_z")
    fig = draw.figure((16.0, 3.4 * len(shown) + 1.0))
    axes = fig.subplots(len(shown), 4, squeeze=False)
    for r, name in enumerate(shown):
        sel = (runs["variant"].astype(str) == name).to_numpy()
        d = runs[sel]
        cat = cat_all[sel]
        ax_xy, ax_xz, ax_s, ax_e = axes[r]
        for label, colour in classes.items():
            m = cat == label
            if not m.any():
                continue
            kw = dict(color=colour, s=14, alpha=0.8, linewidths=0,
                      marker=OUTCOME_MARKERS[label])
            ax_xy.scatter(d["target_x"].to_numpy()[m], d["target_y"].to_numpy()[m], **kw)
            ax_xz.scatter(d["target_x"].to_numpy()[m], d["target_z"].to_numpy()[m], **kw)
        counts = "; ".join(f"{int((cat == k).sum())} {k}" for k in classes
                           if (cat == k).any())
        for ax, (col, lim, lab) in ((ax_xy, ("target_y", yl, "y")), (ax_xz, ("target_z", zl, "z"))):
            ax.set_xlim(*xl)
            ax.set_ylim(*lim)
            ax.set_aspect("equal", adjustable="box")
            ax.set_xlabel("target x (m)")
            ax.set_ylabel(f"target {lab} (m)")
            ax.grid(alpha=0.3)
        ax_xy.set_title(f"{name}: targets (x-y), {len(d)} rounds", fontsize=9)
        ax_xz.set_title(f"{name}: targets (x-z)\n{counts}", fontsize=8)
        ok = d["success"].to_numpy(dtype=bool)
        st = d["steps"].to_numpy(dtype=float)
        er = d["axis_error"].to_numpy(dtype=float)
        ax_s.hist(st[ok], bins=sbins, color="tab:green", alpha=0.7)
        ax_s.hist(st[~ok], bins=sbins, histtype="step", color="tab:blue", lw=1.2)
        ax_s.set_xlabel("planning steps")
        ax_s.set_ylabel("rounds")
        ax_s.set_title(f"{name}: steps ({int(ok.sum())} successes, "
                       f"{int((~ok).sum())} failures)", fontsize=9)
        ax_e.hist(er[ok & np.isfinite(er)], bins=ebins, color="tab:green", alpha=0.7)
        ax_e.hist(er[~ok & np.isfinite(er)], bins=ebins, histtype="step", color="tab:blue",
                  lw=1.2)
        ax_e.set_xlabel(r"final axis error $\xi_{err,ave}$ (eq. 36)")
        ax_e.set_ylabel("rounds")
        ax_e.set_title(f"{name}: final axis error", fontsize=9)
        for ax in (ax_s, ax_e):
            ax.yaxis.set_major_locator(MaxNLocator(integer=True))
            ax.grid(alpha=0.3)
    handles = [Line2D([], [], marker=OUTCOME_MARKERS[k], ls="none", color=c, label=k)
               for k, c in classes.items()]
    shown_rows = runs[runs["variant"].astype(str).isin(shown)]
    ok_all = shown_rows["success"].to_numpy(dtype=bool)
    if ok_all.any():
        handles.append(Patch(color="tab:green", alpha=0.7, label="histogram: successes"))
    if (~ok_all).any():
        handles.append(Patch(fill=False, edgecolor="tab:blue", label="histogram: failures"))
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 5),
               fontsize=8)
    more = f" (first {len(shown)} of {len(names)} variants)" if len(names) > len(shown) else ""
    fig.suptitle(f"{title or 'Outcomes per round'}{more}", fontsize=11)
    return fig
