"""``python -m jaxcr.report RESULTS_DIR [RESULTS_DIR ...] [--out PATH]``: a page to look at.

One self-contained HTML page per result folder (default ``RESULTS_DIR/report.html``) and,
with several folders, a comparison page (``--out``, required then). A page works offline,
opened from ``file://`` with no server: plotly.js is inline once per page, the figures are
base64 PNGs, the plans JSON inside the page; nothing is fetched from the network.

A folder's page (``build_report``):

* the summary, per variant, with its 95 % intervals, read through the one owner
  (``results.load(folder).summary()``, ``results.summary.summarize``; the Monte Carlo
  reduction is not redone here), columns named as the summary names them, every column
  in a ``<details>`` table, and a warning line for each variant whose ``success`` hides
  collisions (``results.hidden_collisions``, as summary.md);
* the outcome map: one marker per round at its target centre (the two of x, y, z that
  spread most: x-y for the box, x-z for a planar scenario), coloured by outcome class
  (the figures' ``outcome_category``, Okabe-Ito colours), one facet per variant; a click
  on a round opens its 3-D plan below the map: the backbone at each recorded step
  (``jaxcr.kinematics`` on the host), the start C0, the end point's path, the target
  cylinder and the expanded target (``r_tar + r_CR``, translucent), drawn where the
  target is at that step when it moves, with a step slider and a play button. A round
  without a recorded trajectory says so ("no trajectory recorded for round N; add it to
  trajectories.rounds"). A free base is not drawn: the 3-D view is the arm's base frame
  (the page says so);
* the folder's figures (``RESULTS_DIR/figures/*.png``, from ``python -m jaxcr.figures``).

Size: a page may hold at most ``MAX_PAGE_BYTES`` (50 MiB). The summary, the map and
plotly.js (about 5 MB) always go in; the figures, then the recorded plans (config order)
are added while they fit, and what did not fit is named on the page (and by the CLI on
stderr); a page whose summary and map alone exceed the limit is refused (one line).

Why plotly: a well-kept library (plotly.py and plotly.js, MIT) that writes one
self-contained HTML file offline (``include_plotlyjs=True`` puts plotly.js inline), draws
3-D meshes and lines in WebGL with a camera the reader turns, and gives click events in
plain JS (``plotly_click``), so the page's own script (``script.SCRIPT``) is a short,
readable file with no framework and no build step. Matplotlib PNGs (``jaxcr.figures``)
cannot be clicked or turned; bokeh's 3-D support needs custom extensions.

Layer 6 (front ends, docs/ARCHITECTURE.md): it reads folders through ``jaxcr.results``
and draws with ``jaxcr.figures``' helpers; it plans nothing.
"""

from __future__ import annotations

import contextlib
import os
import urllib.parse
from pathlib import Path
from typing import Sequence

from jaxcr import results, runtime, storage
from jaxcr.errors import OutDirError, ResultsError
from jaxcr.report import data, page
from jaxcr.report.script import script

#: The largest page ``build_report`` writes (bytes): 50 MiB.
MAX_PAGE_BYTES = 50 * 2**20
#: A folder's page, inside the folder, unless ``--out`` says otherwise.
PAGE_NAME = "report.html"

__all__ = ["MAX_PAGE_BYTES", "PAGE_NAME", "Report", "build_comparison", "build_report",
           "check_out", "default_out", "page_link", "write_comparison", "write_html",
           "write_report"]


class Report(str):
    """A page's HTML (a ``str``) with ``notes``: one line per thing left out to stay
    under the size limit (``build_report``)."""

    notes: tuple[str, ...] = ()

    def __new__(cls, text: str, notes: Sequence[str] = ()):
        obj = super().__new__(cls, text)
        obj.notes = tuple(notes)
        return obj


def default_out(folder: str | Path) -> Path:
    """A folder's page when no ``--out`` is given: ``folder/report.html``."""
    return Path(folder) / PAGE_NAME


@contextlib.contextmanager
def _host():
    """float64 on the host CPU for the backbones (the recorded steps only, small)."""
    import jax

    with runtime.scope("float64"), jax.default_device(jax.devices("cpu")[0]):
        yield


def _mb(n: int) -> str:
    return f"{n / 2**20:.1f} MB"


def _meta_line(res: results.Results) -> str:
    conf, meta = res.config, res.metadata
    bits = [f"folder {res.folder}", f"config {conf.name}", f"scenario {conf.scenario.kind}",
            f"preset {conf.preset}", f"seed {conf.seed}",
            f"{int(res.runs['round'].nunique())} rounds x {len(res.names)} variants"]
    for key in ("jaxcr_version", "git_commit"):
        if meta.get(key):
            bits.append(f"{key} {str(meta[key])[:12]}")
    return " · ".join(page.esc(b) for b in bits)


def _view_notes(res: results.Results) -> list[str]:
    """What the 3-D view leaves out or how it draws it (free base, moving target,
    obstacles), one line each."""
    runs, notes = res.runs, []
    if "base" in runs.columns and (runs["base"].astype(str) == "free").any():
        notes.append("Some rounds have a free-floating base (base_* columns): the 3-D view "
                     "draws the arm in its own base frame, with the target as the moved base "
                     "sees it; the base's motion itself is not drawn.")
    if results.moves(runs):
        notes.append("The target moves: the 3-D view draws it where it is at each step "
                     "(trajectories' target_x..z, axis_x..z).")
    obstacles = getattr(res.config, "obstacles", None) or []
    if obstacles:
        notes.append(f"The config lists {len(obstacles)} obstacle(s) besides the target; "
                     "the 3-D view does not draw them.")
    return notes


def build_report(res: results.Results, max_bytes: int = MAX_PAGE_BYTES) -> Report:
    """The page of one result folder (read with ``results.load``) as HTML: the summary
    with its intervals and warnings, the outcome map with the click-to-open 3-D plans,
    the folder's figures. Pure: reads ``res`` (and ``res.folder/figures/*.png``) and
    writes nothing. What does not fit under ``max_bytes`` is left out and named in the
    page and in ``Report.notes``; ``ResultsError`` if the page without figures and plans
    would already exceed it."""
    summary = res.summary()
    columns = data.summary_columns(summary, res.runs)
    points = data.outcome_points(res)
    x, y = data.map_axes(res.runs)
    fig = page.outcome_figure(points, res.names, x, y)
    map_html = page.plot_html(fig, "outcome-map", include_plotlyjs=True,
                              post_script="JaxcrReport.attach('{plot_id}');")
    note = results.paper_note(res.config, res.robot)
    rec = data.recorded_rounds(res)
    n_rec = sum(len(v) for v in rec.values())
    head = (f"<h1>jaxcr report: {page.esc(res.config.name)}</h1>\n"
            f'<p class="meta">{_meta_line(res)}</p>\n')
    summary_html = (
        "<h2>Summary</h2>\n" + page.warning_lines(data.warnings(summary))
        + f'<div class="scroll"><table class="summary">{page.summary_table(summary, columns)}'
          "</table></div>\n"
        + '<p class="note">Rates with Wilson 95 % intervals, means over the successes with '
          "+/- 1.96 s / sqrt(n); hover a column name for what it holds.</p>\n"
        + (f'<p class="note">{page.esc(note)}</p>\n' if note else "")
        + page.full_summary_table(summary) + "\n")
    map_intro = (
        "<h2>Outcome map</h2>\n"
        f'<p class="note">One marker per round at its target centre ({x}, {y}), coloured by '
        "outcome (Okabe-Ito colours); larger markers with a black outline have a recorded "
        f"plan ({n_rec} in trajectories.parquet). Click a round to open its 3-D plan below "
        "the map.</p>\n"
        + "".join(f'<p class="note">{page.esc(n)}</p>\n' for n in _view_notes(res)))
    plan_box = (
        '<div id="plan-box" hidden>\n<p id="plan-message"></p>\n'
        '<div id="plan-controls" hidden><button id="plan-play" type="button">&#9654; play'
        '</button><input id="plan-step" type="range" min="0" max="0" step="1" value="0" '
        'aria-label="step"><span id="plan-step-label"></span></div>\n'
        '<div id="plan" hidden></div>\n</div>\n')
    title = f"jaxcr report: {res.config.name}"
    fixed = [head, summary_html, map_intro, map_html, plan_box]
    size = len(page.document(title, "".join(fixed), script()).encode())
    if size > max_bytes:
        raise ResultsError(f"RESULTS_DIR: {res.folder}: its page would take {_mb(size)} "
                           f"without figures and plans, over the {_mb(max_bytes)} limit "
                           "(jaxcr.report.MAX_PAGE_BYTES)")
    size += _RESERVE
    figs, skipped = [], []
    for name, b64 in data.figure_images(res.folder):
        item = (f'<figure><img src="data:image/png;base64,{b64}" alt="{page.esc(name)}">'
                f"<figcaption>{page.esc(name)}</figcaption></figure>\n")
        if skipped or size + len(item) > max_bytes:
            skipped.append(name)
            continue
        figs.append(item)
        size += len(item)
    plans: list[tuple[str, int, dict]] = []
    left: list[tuple[str, int]] = []
    with _host():
        for name in res.names:
            for r in sorted(rec.get(name, ())):
                p = None if left else data.plan(res, name, r)
                if p is not None and size + len(page.json_script("x", p)) <= max_bytes:
                    plans.append((name, r, p))
                    size += len(page.json_script("x", p))
                else:
                    left.append((name, r))

    def assemble() -> Report:
        notes = []
        if skipped:
            notes.append(f"{len(skipped)} figure(s) left out (page size limit "
                         f"{_mb(max_bytes)}): {', '.join(skipped)}")
        by_variant: dict[str, list[int]] = {}
        for v, r in left:
            by_variant.setdefault(v, []).append(r)
        if left:
            notes.append(f"plans left out (page size limit {_mb(max_bytes)}): " + "; ".join(
                f"{v} rounds {', '.join(map(str, rs))}" for v, rs in by_variant.items()))
        shown: dict[str, dict[str, dict]] = {}
        for v, r, p in plans:
            shown.setdefault(v, {})[str(r)] = p
        figures_html = "<h2>Figures</h2>\n" + (
            "".join(figs) if figs else
            f'<p class="note">No figures in {page.esc(res.folder / "figures")} '
            f"(python -m jaxcr.figures {page.esc(res.folder)} writes them).</p>\n")
        limit_note = (f"the plans would take the page over its {_mb(max_bytes)} limit "
                      "(jaxcr.report.MAX_PAGE_BYTES); record fewer rounds, or report fewer "
                      "variants")
        body = "".join([head, page.warning_lines(notes), summary_html, map_intro, map_html,
                        plan_box, figures_html,
                        page.json_script("plans", {"plans": shown, "left_out": by_variant,
                                                   "limit_note": limit_note}), "\n"])
        return Report(page.document(title, body, script()), notes)

    out = assemble()
    while len(out.encode()) > max_bytes and plans:  # the estimate was short: drop the last
        left.insert(0, plans.pop()[:2])
        out = assemble()
    return out


#: Bytes kept free for what ``build_report`` adds around the figures and plans (the
#: notes, the figures' heading, the plans' wrapper); the final size is checked too.
_RESERVE = 16 * 1024


def page_link(target: Path, base: Path) -> str:
    """A relative URL from a page in folder ``base`` to the file ``target``."""
    rel = os.path.relpath(Path(target).resolve(), Path(base).resolve())
    return urllib.parse.quote(Path(rel).as_posix())


def build_comparison(entries: Sequence[tuple[str, results.Results, str | None]]) -> str:
    """The comparison page of several folders as HTML: one table, the folders as row
    groups (each linked to its page), the same summary columns for all, their warnings,
    and the rates with intervals as bars. ``entries``: ``(label, results, href of its
    page or None)``."""
    summaries = [(label, res.summary(), res, href) for label, res, href in entries]
    columns: list[str] = []
    for _, s, res, _ in summaries:
        columns += [c for c in data.summary_columns(s, res.runs) if c not in columns]
    order = {c: i for i, c in enumerate(data.HEADLINE + data.PAPER_COLUMNS
                                        + data.MOVING_COLUMNS)}
    columns.sort(key=lambda c: order.get(c, len(order)))
    rows = "".join(page.summary_table(s.reindex(columns=["variant", *[
        c for c in s.columns if c != "variant"]]), columns, group=label, link=href,
        first=i == 0) for i, (label, s, _, href) in enumerate(summaries))
    warn = "".join(page.warning_lines(f"{label}: {w}" for w in data.warnings(s))
                   for label, s, _, _ in summaries)
    def item(label: str, res: results.Results, href: str | None) -> str:
        name = (f'<a href="{page.esc(href)}">{page.esc(label)}</a>' if href
                else page.esc(label))
        return (f'<li>{name} <span class="meta">(config {page.esc(res.config.name)}, '
                f"{int(res.runs['round'].nunique())} rounds, {len(res.names)} variants)"
                "</span></li>")

    listing = "".join(item(label, res, href) for label, _, res, href in summaries)
    chart = page.plot_html(page.rates_figure([(label, s) for label, s, _, _ in summaries]),
                           "rates", include_plotlyjs=True)
    body = (f"<h1>jaxcr comparison: {len(summaries)} result folders</h1>\n"
            f"<ul>{listing}</ul>\n<h2>Summaries</h2>\n{warn}"
            f'<div class="scroll"><table class="summary comparison">{rows}</table></div>\n'
            '<p class="note">Rates with Wilson 95 % intervals, means over the successes with '
            "+/- 1.96 s / sqrt(n); each folder's page has its outcome map and plans.</p>\n"
            f"{chart}\n")
    return page.document("jaxcr comparison", body)


# ------------------------------------------------------------------------------ writing


def check_out(path: str | Path, what: str = "--out") -> Path:
    """``path`` if a page can be written there (a file, or a new name in a folder that
    exists or can be made and is writable); ``OutDirError`` naming ``what`` otherwise."""
    p = Path(path)
    if p.is_dir():
        raise OutDirError(f"{what}: {p} is a folder; give the page's file name "
                          f"(e.g. {p / PAGE_NAME})")
    parent = p.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise OutDirError(f"{what}: cannot write {p}: {parent} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise OutDirError(f"{what}: cannot write {p}: permission denied")
    return p


def write_html(path: str | Path, text: str, what: str = "--out") -> Path:
    """Write ``text`` to ``path`` atomically (``storage.atomic_write_text``: a temp file
    beside it, then a rename; nothing is left on failure); ``OutDirError`` naming
    ``what`` if it cannot be written."""
    p = check_out(path, what)
    try:
        storage.atomic_write_text(p, text)
    except OSError as exc:
        raise OutDirError(f"{what}: cannot write {p}: {exc.strerror or exc}") from None
    return p


def write_report(folder: str | Path, out: str | Path | None = None,
                 max_bytes: int = MAX_PAGE_BYTES) -> Path:
    """Write the page of one result folder (``build_report``) to ``out`` (default
    ``folder/report.html``); returns its path. ``ResultsError`` for a folder that is not
    a result folder, ``OutDirError`` for an ``out`` that cannot be written; nothing is
    written then."""
    what = "--out" if out is not None else "RESULTS_DIR"
    results.check_folder(folder)
    target = check_out(default_out(folder) if out is None else out, what)
    res = results.load(folder)
    return write_html(target, build_report(res, max_bytes), what)


def write_comparison(folders: Sequence[str | Path], out: str | Path,
                     pages: Sequence[str | Path | None] | None = None) -> Path:
    """Write the comparison page of ``folders`` (``build_comparison``) to ``out``, each
    folder linked to its page (``pages``, default ``folder/report.html`` where that file
    exists); returns its path. Errors as ``write_report``'s."""
    for f in folders:
        results.check_folder(f)
    target = check_out(out)
    loaded = [results.load(f) for f in folders]
    pages = list(pages) if pages is not None else [
        default_out(f) if default_out(f).is_file() else None for f in folders]
    entries = [(str(f), res, page_link(p, target.parent) if p is not None else None)
               for f, res, p in zip(folders, loaded, pages)]
    return write_html(target, build_comparison(entries))
