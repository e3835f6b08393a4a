"""Table 3 as a figure: the summary's rates and means with their 95 % intervals."""

from __future__ import annotations

import numpy as np

from jaxcr.figures import draw


@draw.default_style
def fig_table3(summary, title: str | None = None):
    """Table 3 as bars per variant: success rate, collision-free success rate, encircled
    rate (``results`` column ``encircled``), mean axis error and mean steps over successful rounds,
    with their 95 % intervals (Wilson for rates, ``1.96 std / sqrt(n)`` for means), each
    value also marked by a tick (so a zero shows); the paper's values as red crosses
    where the summary has them.

    Args:
      summary: ``results.summarize(runs, names, paper)`` (one row per variant).
      title: the figure's title (``make_all``: the config's name); default "Outcomes
        per variant".
    """
    st = summary.set_index("variant")
    names = list(st.index)
    nv = len(names)
    y = np.arange(nv)[::-1]
    row_h = max(2.6, 0.42 * nv + 1.3)
    fig = draw.figure((13.0, 2 * row_h + 0.6))  # two rows: the rates, then the means
    grid = fig.subplots(2, 3, sharey=True)
    axes = [grid[0, 0], grid[0, 1], grid[0, 2], grid[1, 0], grid[1, 1]]
    grid[1, 2].remove()  # its place holds the legend
    panels = [
        ("success_rate", "success rate $\\xi_{sr}$ (eq. 37)", "rate", "paper_success_rate"),
        ("collision_free_rate", "collision-free success rate", "rate", None),
        ("encircled_rate", "encircled rate (ours: swept path clear,\nsideways escape blocked)",
         "rate", None),
        ("axis_error", "mean axis error $\\bar\\xi_{err,ave}$ (eq. 38)", "mean",
         "paper_axis_error"),
        ("steps", "mean steps $\\bar\\xi_n$ (eq. 39)", "mean", "paper_steps"),
    ]
    paper_drawn = False
    for ax, (key, label, kind, pkey) in zip(axes, panels):
        vals = st[key].to_numpy(dtype=float)
        if kind == "rate":
            lo = vals - st[f"{key}_lo"].to_numpy(dtype=float)
            hi = st[f"{key}_hi"].to_numpy(dtype=float) - vals
            err = np.stack([lo, hi])
            top = st[f"{key}_hi"].to_numpy(dtype=float)
        else:
            half = st[f"{key}_ci"].to_numpy(dtype=float)
            err = np.stack([half, half])
            top = vals + np.nan_to_num(half)
        shown = np.nan_to_num(vals)
        ax.barh(y, shown, color="tab:blue", alpha=0.75, height=0.6)
        ok = np.isfinite(vals)
        (tick,) = ax.plot(vals[ok], y[ok], ls="none", marker="|", ms=22, mew=2.5,
                          color="tab:blue")
        tick.set_gid(f"value:{key}")
        ax.errorbar(shown, y, xerr=np.nan_to_num(err), fmt="none", ecolor="k", capsize=3,
                    lw=1, label="95 % interval")
        maxima = [np.nanmax(top) if np.isfinite(top).any() else 0.0]
        if pkey is not None:
            pv = st[pkey].to_numpy(dtype=float)
            has = np.isfinite(pv)
            if has.any():
                ax.scatter(pv[has], y[has], marker="x", color="red", s=70, zorder=5,
                           label="paper (Table 3)")
                maxima.append(float(np.nanmax(pv)))
                paper_drawn = True
        xmax = 1.0 if kind == "rate" else max(maxima)
        xmax = xmax if xmax > 0 else 1.0
        # value and interval as a column at the right edge (clear of bars and markers)
        right = ax.get_yaxis_transform()
        for yi, v, e in zip(y, vals, err.T):
            if not np.isfinite(v):
                text = "no successes"
            elif kind == "rate":
                text = f"{v:.1%}\n[{v - e[0]:.1%}, {v + e[1]:.1%}]"
            else:
                spec = ".4f" if key == "axis_error" else ".1f"
                text = f"{v:{spec}}" + (f"\n± {e[0]:{spec}}" if np.isfinite(e[0]) else "")
            ax.text(0.985, yi, text, transform=right, ha="right", va="center", fontsize=7.5)
        ax.set_xlim(0, xmax * 1.55)
        if kind == "rate":
            ax.set_xticks([0.0, 0.25, 0.5, 0.75, 1.0])
        ax.set_title(label, fontsize=10)
        ax.set_xlabel({"success_rate": "fraction of rounds",
                       "collision_free_rate": "fraction of rounds",
                       "encircled_rate": "fraction of rounds",
                       "axis_error": "axis error (dimensionless, eq. 36)",
                       "steps": "planning steps"}[key])
        ax.grid(axis="x", alpha=0.3)
    axes[0].set_yticks(y, [f"{n}\n(n = {int(st.loc[n, 'rounds'])})" for n in names], fontsize=8)
    axes[0].set_ylabel("variant")
    axes[3].set_ylabel("variant")
    for ax in (axes[0], axes[3]):
        ax.tick_params(axis="y", labelsize=8)
    axes[0].set_ylim(-0.7, nv - 0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    if paper_drawn and "paper (Table 3)" not in labels:
        for ax in axes[3:]:
            h, l = ax.get_legend_handles_labels()
            handles, labels = handles + h[-1:], labels + l[-1:]
            if "paper (Table 3)" in l:
                break
    fig.legend(handles, labels, loc="center", bbox_to_anchor=(0.84, 0.27), fontsize=9)
    fig.suptitle(f"{title or 'Outcomes per variant'} (means over successful rounds)",
                 fontsize=11)
    return fig
