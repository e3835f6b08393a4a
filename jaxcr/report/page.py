"""The HTML of the report pages: pure builders from ``data``'s values to strings.

One page is one file: plotly.js inline once (``plotly.io.to_html(include_plotlyjs=True)``
on its first plot; later plots and the 3-D plan reuse it), the figures as base64 PNGs,
the per-round plans as one JSON ``<script type="application/json" id="plans">`` read by
the small script of ``jaxcr.report.script`` on the first click. No file, font or script
is fetched from anywhere (no ``http(s)://`` ``src``/``href``): the page works offline
from ``file://``.
"""

from __future__ import annotations

import html
import json
import math
from typing import Any, Iterable, Sequence

import numpy as np
import pandas as pd
import plotly.graph_objects as go
import plotly.io as pio
from plotly.subplots import make_subplots

from jaxcr.figures.outcomes import OUTCOME_COLORS
from jaxcr.report import data

#: What each headline column holds (the ``title`` of its header; names as the summary's).
COLUMN_HELP = {
    "rounds": "rounds planned",
    "successes": "rounds the stop test stopped",
    "success_rate": "the paper's success (eq. 37): the stop test stopped the plan; "
                    "Wilson 95 % interval",
    "collision_free_rate": "success and the whole swept path clear of the target and of "
                           "the arm itself; Wilson 95 % interval",
    "enclosed_success_rate": "success and enveloping angle > pi; Wilson 95 % interval",
    "encircled_rate": "the outcome (metrics.encircled): swept path clear and the target's "
                      "sideways escape blocked; Wilson 95 % interval",
    "axis_error": "mean final axis error xi_err,ave (eq. 36) over the successes; "
                  "+/- 1.96 s / sqrt(n)",
    "steps": "mean planning steps over the successes (eq. 38); +/- 1.96 s / sqrt(n)",
    "min_clearance": "mean over the rounds of the smallest link-to-target clearance (m)",
    "gap_test_rate": "the paper's test ||P_A P_E|| < 2 r_tar at the end, whatever stopped "
                     "the plan; Wilson 95 % interval",
    "start_collision_rate": "the start configuration C0 already overlaps the target; "
                            "Wilson 95 % interval",
    "paper_success_rate": "the paper's Table 3", "paper_axis_error": "the paper's Table 3",
    "paper_steps": "the paper's Table 3",
    "held_rate": "the stop test held and the hold after it stayed encircled; Wilson 95 %",
    "tumble_rate": "mean tumble rate (deg/s)", "drift_speed": "mean drift speed (m/s)",
    "time_to_encircle": "median time the stop test first held (s)",
    "relative_speed": "median end speed relative to the target over the held rounds (m/s)",
}

#: Above this many rounds the outcome map draws in WebGL (``Scattergl``), not SVG.
GL_POINTS = 5000
CSS = """
body { font-family: system-ui, sans-serif; margin: 1.5em auto; max-width: 1300px;
       padding: 0 1em; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.5em 0; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.5em; text-align: right; }
th { background: #f2f2f2; font-family: ui-monospace, monospace; font-weight: normal; }
td.name, th.name { text-align: left; }
.ci { color: #666; font-size: 0.9em; white-space: nowrap; display: block; }
.scroll { overflow-x: auto; max-width: 100%; }
.warning { background: #fff1e0; border-left: 4px solid #D55E00; padding: 0.4em 0.8em;
           margin: 0.4em 0; }
.note { color: #444; font-size: 0.9em; }
.meta { color: #555; font-size: 0.9em; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
#plan-box { border: 1px solid #ccc; padding: 0.6em; margin-top: 0.8em; }
#plan-message { font-weight: bold; }
#plan-controls { margin: 0.4em 0; display: flex; gap: 0.8em; align-items: center; }
#plan-step { flex: 1; }
#plan-step-label { font-family: ui-monospace, monospace; min-width: 28em; }
"""

# ------------------------------------------------------------------------------ pieces


def esc(text: Any) -> str:
    """``text`` escaped for HTML text and attribute values."""
    return html.escape(str(text), quote=True)


def finite_json(obj: Any) -> Any:
    """``obj`` with every non-finite float as ``None`` (JSON has no NaN or inf)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite_json(v) for v in obj]
    return obj


def json_script(element_id: str, obj: Any) -> str:
    """``obj`` as a ``<script type="application/json">`` element (``<`` escaped as
    ``\\u003c``, so no ``</script>`` can end it early; NaN/inf as ``null``)."""
    text = json.dumps(finite_json(obj), separators=(",", ":"), allow_nan=False)
    text = text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
    return f'<script type="application/json" id="{esc(element_id)}">{text}</script>'


def document(title: str, body: str, head_script: str = "") -> str:
    """A whole HTML5 page: ``title``, the house CSS, ``head_script`` (inline JS) and
    ``body``."""
    script = f"<script>{head_script}</script>\n" if head_script else ""
    return (f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">\n'
            f"<title>{esc(title)}</title>\n<style>{CSS}</style>\n{script}</head>\n"
            f"<body>\n{body}\n</body>\n</html>\n")


def plot_html(fig: go.Figure, div_id: str, include_plotlyjs: bool,
              post_script: str | None = None) -> str:
    """A plotly figure as a ``<div>`` and its script (``plotly.io.to_html``, no full
    page); ``include_plotlyjs``: plotly.js inline (once per page: the first plot)."""
    return pio.to_html(fig, include_plotlyjs=bool(include_plotlyjs), full_html=False,
                       div_id=div_id, post_script=post_script,
                       config={"displaylogo": False, "responsive": True})


def _cell_value(value: Any) -> str:
    """A summary value as its ``data-value`` attribute: ``repr`` of a float (it reads
    back exactly), ``str`` otherwise."""
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, (np.integer,)):
        return str(int(value))
    return str(value)


def summary_cell(row: pd.Series, column: str) -> str:
    """One headline cell: the value (``data.fmt``) and its 95 % interval, with the exact
    value in ``data-value`` (and ``data-lo``/``data-hi``)."""
    value = row[column]
    iv = data.interval(row, column)
    attrs = f'data-col="{esc(column)}" data-value="{esc(_cell_value(value))}"'
    text = esc(data.fmt(column, value))
    if iv is not None and all(math.isfinite(x) for x in iv) and math.isfinite(float(value)):
        attrs += f' data-lo="{esc(repr(iv[0]))}" data-hi="{esc(repr(iv[1]))}"'
        text += (f' <span class="ci">[{esc(data.fmt(column, iv[0]))}, '
                 f'{esc(data.fmt(column, iv[1]))}]</span>')
    return f"<td {attrs}>{text}</td>"


def summary_table(summary: pd.DataFrame, columns: Sequence[str], group: str | None = None,
                  link: str | None = None, first: bool = True) -> str:
    """The headline table's rows of one summary (``columns``: summary names), with a
    header when ``first``; with ``group`` (a folder, the comparison page) a first
    column naming it (``link``: its page)."""
    out = []
    if first:
        head = "".join(f'<th title="{esc(COLUMN_HELP.get(c, c))}">{esc(c)}</th>' for c in columns)
        lead = '<th class="name">folder</th>' if group is not None else ""
        out.append(f'<thead><tr>{lead}<th class="name">variant</th>{head}</tr></thead>')
    rows = []
    for i, (_, row) in enumerate(summary.iterrows()):
        lead = ""
        if group is not None and i == 0:
            name = f'<a href="{esc(link)}">{esc(group)}</a>' if link else esc(group)
            lead = f'<td class="name" rowspan="{len(summary)}">{name}</td>'
        cells = "".join(summary_cell(row, c) for c in columns)
        folder_attr = f' data-folder="{esc(group)}"' if group is not None else ""
        rows.append(f'<tr data-variant="{esc(row["variant"])}"{folder_attr}>{lead}'
                    f'<td class="name">{esc(row["variant"])}</td>{cells}</tr>')
    out.append(f"<tbody>{''.join(rows)}</tbody>")
    return "".join(out)


def full_summary_table(summary: pd.DataFrame) -> str:
    """Every column of the summary, exact values in ``data-value`` (``<details>``)."""
    cols = list(summary.columns)
    head = "".join(f"<th>{esc(c)}</th>" for c in cols)
    body = []
    for _, row in summary.iterrows():
        cells = "".join(f'<td data-col="{esc(c)}" data-value="{esc(_cell_value(row[c]))}">'
                        f"{esc(data.fmt(c, row[c]))}</td>" for c in cols)
        body.append(f'<tr data-variant="{esc(row["variant"])}">{cells}</tr>')
    return (f'<details><summary>every column of the summary (summary.csv)</summary>'
            f'<div class="scroll"><table class="summary-all"><thead><tr>{head}</tr></thead>'
            f"<tbody>{''.join(body)}</tbody></table></div></details>")


def warning_lines(lines: Iterable[str]) -> str:
    """Each line as a visible warning paragraph."""
    return "".join(f'<p class="warning">&#9888; {esc(w)}</p>' for w in lines)


# ------------------------------------------------------------------------------ figures


def outcome_figure(points: pd.DataFrame, names: Sequence[str], x: str, y: str,
                   max_cols: int = 3) -> go.Figure:
    """The outcome map: one facet per variant (``names`` order), one marker per round at
    its target centre (``x``, ``y`` columns), coloured by outcome class (Okabe-Ito,
    ``OUTCOME_COLORS``; one legend entry per class); rounds with a recorded plan are
    larger with a black outline. ``customdata[0:2]`` is ``(variant, round)``: the
    page's click handler opens that plan. SVG markers, WebGL above ``GL_POINTS``."""
    n = max(1, len(names))
    cols = min(n, max_cols)
    rows = math.ceil(n / cols)
    counts = points.groupby("variant").size()
    fig = make_subplots(rows=rows, cols=cols, horizontal_spacing=0.06,
                        vertical_spacing=0.12 / max(rows - 1, 1) if rows > 1 else 0.1,
                        subplot_titles=[f"{v} ({int(counts.get(v, 0))} rounds)" for v in names])
    pad = lambda c: (lambda lo, hi: (lo - max(0.05 * (hi - lo), 0.01),  # noqa: E731
                                     hi + max(0.05 * (hi - lo), 0.01)))(
        float(points[c].min()), float(points[c].max()))
    xr, yr = pad(x), pad(y)
    third = next(a for a in "xyz" if a not in (x[-1], y[-1]))
    seen: set[str] = set()
    for idx, name in enumerate(names):
        r, c = idx // cols + 1, idx % cols + 1
        d = points[points["variant"] == name]
        for cls, colour in OUTCOME_COLORS.items():
            m = d[d["outcome"] == cls]
            if m.empty:
                continue
            rec = m["recorded"].to_numpy(bool)
            custom = np.stack([m["variant"].to_numpy(object), m["round"].to_numpy(object),
                               m[f"target_{third}"].round(4).to_numpy(object),
                               m["axis_angle"].round(4).to_numpy(object),
                               m["status"].astype(str).to_numpy(object),
                               m["steps"].to_numpy(object),
                               np.where(rec, "plan recorded: click", "no plan recorded")
                               .astype(object)], -1)
            fig.add_trace((go.Scattergl if len(points) > GL_POINTS else go.Scatter)(
                x=m[x].to_numpy(float), y=m[y].to_numpy(float), mode="markers",
                name=cls, legendgroup=cls, showlegend=cls not in seen,
                legendrank=list(OUTCOME_COLORS).index(cls) + 1,
                customdata=custom,
                marker={"color": colour, "size": np.where(rec, 13, 9).tolist(),
                        "line": {"color": np.where(rec, "#000000", "#555555").tolist(),
                                 "width": np.where(rec, 2.0, 0.5).tolist()}},
                hovertemplate=(f"round %{{customdata[1]}}: {cls}<br>{x} %{{x:.4f}}, "
                               f"{y} %{{y:.4f}}, target_{third} %{{customdata[2]}}<br>"
                               "axis_angle %{customdata[3]} rad, %{customdata[4]} after "
                               "%{customdata[5]} steps<br>%{customdata[6]}"
                               f"<extra>{esc(name)}</extra>")), row=r, col=c)
            seen.add(cls)
        fig.update_xaxes(title_text=f"{x} (m)", range=list(xr), row=r, col=c)
        fig.update_yaxes(title_text=f"{y} (m)", range=list(yr), row=r, col=c)
    fig.update_layout(height=360 * rows + 90, clickmode="event", hovermode="closest",
                      margin={"l": 50, "r": 20, "t": 60, "b": 40},
                      legend={"title": {"text": "outcome"}}, template="plotly_white")
    return fig


def rates_figure(entries: Sequence[tuple[str, pd.DataFrame]]) -> go.Figure:
    """The comparison's bars: ``success_rate``, ``collision_free_rate`` and
    ``encircled_rate`` per (folder, variant) with their Wilson 95 % intervals."""
    labels, vals = [], {k: ([], [], []) for k in ("success_rate", "collision_free_rate",
                                                  "encircled_rate")}
    for folder, summary in entries:
        for _, row in summary.iterrows():
            labels.append(f"{folder}<br>{row['variant']}")
            for k, (v, lo, hi) in vals.items():
                v.append(float(row[k]))
                lo.append(float(row[k]) - float(row[f"{k}_lo"]))
                hi.append(float(row[f"{k}_hi"]) - float(row[k]))
    colours = {"success_rate": "#E69F00", "collision_free_rate": "#56B4E9",
               "encircled_rate": "#009E73"}
    fig = go.Figure([go.Bar(name=k, x=labels, y=v, marker_color=colours[k],
                            error_y={"type": "data", "symmetric": False, "array": hi,
                                     "arrayminus": lo})
                     for k, (v, lo, hi) in vals.items()])
    fig.update_layout(barmode="group", yaxis={"title": {"text": "rate"}, "range": [0, 1.05],
                                              "tickformat": ".0%"},
                      height=420, template="plotly_white",
                      title={"text": "rates with Wilson 95 % intervals"})
    return fig

