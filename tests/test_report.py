"""``python -m jaxcr.report``: one self-contained page per result folder and a comparison
page -- offline (no network reference), the summary's numbers as ``results.load(folder)
.summary()`` has them, the plans' joint angles as recorded, one-line errors with exit
status 2 and no file left behind, and a real browser (headless Chromium through
Playwright) that clicks a round on the outcome map, steps and plays its 3-D plan and
screenshots it.

One tiny real run is made per module (box scenario, ``paper_best``, 6 rounds of at most 40
steps, k_atto 2 and 0, rounds 0 and 1 recorded); it dominates the file's time (the
planner's tracing, about 40 s of CPU with the compilation cache warm). The comparison's
second folder is the synthetic one of ``tests/synthetic.py`` (no planning).
"""

from __future__ import annotations

import dataclasses
import html
import html.parser
import json
import math
import os
import re
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import jaxcr
from jaxcr import kinematics, report, results
from jaxcr.report import data
from jaxcr.report.__main__ import main

sys.path.insert(0, str(Path(__file__).resolve().parent))
from synthetic import write_results  # noqa: E402

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync"]
CONFIG = {
    "name": "report_tiny", "seed": 0, "rounds": 6, "precision": "float64",
    "scenario": {"kind": "box", "r_tar": 0.12},
    "c0": [0.05, 0.05, 0.05, 0.15, -0.05, 0.15, 0.0, 0.2],
    "preset": "paper_best", "options": {"max_steps": 40},
    "variants": [{"name": "with_posture", "params": {"k_atto": 2.0}},
                 {"name": "without_posture", "params": {"k_atto": 0.0}}],
    "trajectories": {"rounds": [0, 1], "variants": []},
}


# ------------------------------------------------------------------------------ fixtures


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    """The tiny real run, with one small PNG in its figures/ folder."""
    out = tmp_path_factory.mktemp("report") / "tiny"
    with warnings.catch_warnings():  # engine.cpu_fma cannot take effect in a test process
        warnings.simplefilter("ignore", RuntimeWarning)
        jaxcr.run(CONFIG, out=out)
    from PIL import Image

    (out / "figures").mkdir()
    img = np.zeros((40, 60, 3), np.uint8)
    img[:, :30] = (0, 114, 178)
    Image.fromarray(img).save(out / "figures" / "stripe.png")
    return out


@pytest.fixture(scope="module")
def page(folder) -> Path:
    """The folder's page, written by the CLI to its default place."""
    assert main([str(folder)]) == 0
    path = folder / report.PAGE_NAME
    assert path.is_file()
    return path


@pytest.fixture(scope="module")
def res(folder) -> results.Results:
    return results.load(folder)


class _Refs(html.parser.HTMLParser):
    """Every tag's ``src``/``href`` and the inline scripts' count."""

    def __init__(self):
        super().__init__()
        self.refs: list[tuple[str, str, str]] = []
        self.scripts = 0
        self.images: list[str] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for key in ("src", "href", "data", "action"):
            if a.get(key):
                self.refs.append((tag, key, a[key]))
        if tag == "script":
            self.scripts += 1
        if tag == "img":
            self.images.append(a.get("src", ""))


def _plans(text: str) -> dict:
    m = re.search(r'<script type="application/json" id="plans">(.*?)</script>', text, re.S)
    assert m, "no plans JSON in the page"
    return json.loads(m.group(1))


def _cells(text: str, table: str) -> dict[tuple[str, str], str]:
    """(variant, column) -> data-value of one summary table of the page."""
    body = re.search(rf'<table class="{table}">(.*?)</table>', text, re.S).group(1)
    out = {}
    for row in re.finditer(r'<tr data-variant="([^"]*)"[^>]*>(.*?)</tr>', body, re.S):
        variant = html.unescape(row.group(1))
        for c in re.finditer(r'data-col="([^"]*)" data-value="([^"]*)"', row.group(2)):
            out[(variant, html.unescape(c.group(1)))] = html.unescape(c.group(2))
    return out


def _same(page_value: str, value) -> bool:
    if isinstance(value, str):
        return page_value == value
    x = float(page_value)
    return (math.isnan(x) and math.isnan(float(value))) or x == float(value)


# ------------------------------------------------------------------------------ the page


def test_page_is_one_file_that_needs_no_network(page, folder):
    text = page.read_text(encoding="utf-8")
    refs = _Refs()
    refs.feed(text)
    assert refs.refs and all(v.startswith("data:") for _, _, v in refs.refs if _ == "img")
    remote = [r for r in refs.refs if re.match(r"^\s*(https?:)?//", r[2], re.I)]
    assert remote == [], "the page references the network"
    assert not [r for r in refs.refs if r[0] in ("script", "link")], "scripts/styles must be inline"
    assert text.count("* plotly.js v") == 1, "plotly.js must be inline exactly once"
    # the folder's PNG, embedded as it is
    import base64

    png = (folder / "figures" / "stripe.png").read_bytes()
    assert f"data:image/png;base64,{base64.b64encode(png).decode()}" in refs.images
    assert len(text.encode()) <= report.MAX_PAGE_BYTES
    assert not list(folder.glob(".tmp-*")), "a temp file was left behind"


def test_summary_numbers_are_the_summarys(page, res):
    text = page.read_text(encoding="utf-8")
    summary = res.summary()
    every = _cells(text, "summary-all")
    assert len(every) == summary.size
    for _, row in summary.iterrows():
        for col in summary.columns:
            assert _same(every[(row["variant"], col)], row[col]), (row["variant"], col)
    headline = _cells(text, "summary")
    columns = data.summary_columns(summary, res.runs)
    assert "success_rate" in columns and "collision_free_rate" in columns
    for _, row in summary.iterrows():
        for col in columns:
            assert _same(headline[(row["variant"], col)], row[col])
    # the intervals beside the rates are the summary's Wilson bounds
    lo = re.search(r'data-col="success_rate" data-value="[^"]*" data-lo="([^"]*)" '
                   r'data-hi="([^"]*)"', text)
    assert (float(lo.group(1)), float(lo.group(2))) == (
        summary["success_rate_lo"].iloc[0], summary["success_rate_hi"].iloc[0])


def test_plans_hold_the_recorded_joint_angles(page, res):
    plans = _plans(page.read_text(encoding="utf-8"))
    traj = res.trajectories
    qcols = results.q_columns(res.robot.n_segments)
    recorded = traj[["variant", "round"]].drop_duplicates()
    assert len(recorded) == 4 and plans["left_out"] == {}
    for variant, round_ in recorded.itertuples(index=False):
        p = plans["plans"][variant][str(round_)]
        rows = traj[(traj["variant"] == variant) & (traj["round"] == round_)].sort_values("step")
        assert p["q"] == rows[qcols].to_numpy().tolist()  # exactly, as recorded
        assert p["steps"] == rows["step"].tolist() and len(p["backbone"]) == len(rows)
        # the backbone's last point is the end P_E of forward kinematics at that step
        last = np.asarray(p["backbone"])[:, -1]
        end = np.asarray(kinematics.forward(res.robot, rows[qcols].to_numpy()).end_position)
        np.testing.assert_allclose(last, end, atol=2e-6)
        run = res.runs[(res.runs["variant"] == variant) & (res.runs["round"] == round_)].iloc[0]
        centre = np.asarray(p["target"]["frames"])[0, :3]
        np.testing.assert_allclose(centre, run[["target_x", "target_y", "target_z"]].to_numpy(
            float), atol=1e-6)
        assert p["target"]["radius"] == run["r_tar"]
        assert p["target"]["r_cr"] == res.robot.r_cr and not p["target"]["moving"]


def test_a_variant_whose_success_hides_collisions_gets_a_warning(res):
    runs = res.runs.copy()
    mine = runs["variant"] == "with_posture"
    runs.loc[mine, "success"] = True
    runs.loc[mine, "collided"] = True
    runs["base"] = "free"
    fake = dataclasses.replace(res, runs=runs, trajectories=None)
    text = report.build_report(fake)
    warnings_ = [html.unescape(w).removeprefix("⚠ ") for w in
                 re.findall(r'<p class="warning">(.*?)</p>', text)]
    # the summary's own lines (results.hidden_collisions), one per such variant
    want = [w.removeprefix("warning: ") for w in results.hidden_collisions(fake.summary())]
    assert warnings_ == want
    (mine_w,) = [w for w in warnings_ if w.startswith("with_posture:")]
    assert "(success 100.0%, collision-free 0.0%" in mine_w
    assert _plans(text)["plans"] == {}  # no trajectories: nothing to open
    assert "the base's motion itself is not drawn" in html.unescape(text)


def test_a_moving_target_is_drawn_where_it_is_at_each_step(res):
    traj = res.trajectories.copy()
    sel = (traj["variant"] == "with_posture") & (traj["round"] == 1)
    traj.loc[sel, "target_x"] += 0.01 * traj.loc[sel, "step"]
    p = data.plan(dataclasses.replace(res, trajectories=traj), "with_posture", 1)
    frames = np.asarray(p["target"]["frames"])
    assert p["target"]["moving"] and len(frames) == int(sel.sum()) == len(p["steps"])
    np.testing.assert_allclose(frames[:, 0], traj[sel].sort_values("step")["target_x"],
                               atol=1e-6)
    assert not data.plan(res, "with_posture", 1)["target"]["moving"]
    assert data.plan(res, "with_posture", 2) is None  # not recorded


def test_plans_that_would_pass_the_size_limit_are_left_out_and_named(page, res, tmp_path):
    full = len(page.read_bytes())
    text = report.build_report(res, max_bytes=full - 1)
    assert len(text.encode()) <= full - 1 and text.notes
    left = _plans(text)["left_out"]
    assert left and "plans left out" in text
    with pytest.raises(results.ResultsError, match="RESULTS_DIR: .*over the"):
        report.write_report(res.folder, tmp_path / "small.html", max_bytes=100_000)
    assert not (tmp_path / "small.html").exists() and list(tmp_path.iterdir()) == []


def test_comparison_lists_both_folders(folder, page, tmp_path, capsys):
    other = write_results(tmp_path / "synthetic")
    out = tmp_path / "cmp" / "compare.html"
    assert main([str(folder), str(other), "--out", str(out)]) == 0
    printed = capsys.readouterr().out.split()
    assert printed == [str(folder / "report.html"), str(other / "report.html"), str(out)]
    text = out.read_text(encoding="utf-8")
    for f in (folder, other):
        assert f'data-folder="{f}"' in text
        summary = results.load(f).summary()
        rows = re.findall(rf'<tr data-variant="([^"]*)" data-folder="{re.escape(str(f))}"', text)
        assert [html.unescape(r) for r in rows] == summary["variant"].tolist()
    links = list(dict.fromkeys(re.findall(r'<a href="([^"]+)">', text)))  # list, table
    assert [(out.parent / link).resolve() for link in links] == [
        (folder / "report.html").resolve(), (other / "report.html").resolve()]
    refs = _Refs()
    refs.feed(text)
    assert not [r for r in refs.refs if re.match(r"^\s*(https?:)?//", r[2], re.I)]


def test_help_has_an_example(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    assert "python -m jaxcr.report results/table3" in capsys.readouterr().out


@pytest.mark.parametrize("case", ["missing", "not_results", "out_under_file", "out_is_dir",
                                  "out_unwritable", "several_without_out", "no_args"])
def test_bad_input_is_one_line_exit_2_and_no_file(case, folder, tmp_path, capsys):
    plain = tmp_path / "plain"
    plain.mkdir()
    (tmp_path / "file.txt").write_text("x")
    out = tmp_path / "out" / "page.html"
    argv, names = {
        "missing": ([str(tmp_path / "nope"), "--out", str(out)], "RESULTS_DIR"),
        "not_results": ([str(plain), "--out", str(out)], "RESULTS_DIR"),
        "out_under_file": ([str(folder), "--out", str(tmp_path / "file.txt" / "p.html")],
                           "--out"),
        "out_is_dir": ([str(folder), "--out", str(plain)], "--out"),
        "out_unwritable": ([str(folder), "--out", "/proc/jaxcr-report/page.html"], "--out"),
        "several_without_out": ([str(folder), str(folder)], "--out"),
        "no_args": ([], "RESULTS_DIR"),
    }[case]
    before = sorted(p.name for p in folder.iterdir())
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own usage errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("error: ") and names in err, err
    assert not out.exists() and not (tmp_path / "out").exists()
    assert sorted(p.name for p in plain.iterdir()) == []
    assert sorted(p.name for p in folder.iterdir()) == before


# ------------------------------------------------------------------------------ the browser


def _missing(reason: str):
    """Skip, except on CI (``CI`` set), where the browser test must run."""
    if os.environ.get("CI"):
        pytest.fail(f"{reason} (CI is set: .ci/run installs chromium and playwright)")
    pytest.skip(reason)


def _points(page):
    """Every outcome-map marker: its (variant, round) and its centre on the screen."""
    return page.evaluate("""() =>
      [...document.querySelectorAll('#outcome-map .scatterlayer .trace')].flatMap(tr => {
        const trace = tr.__data__[0].trace;
        return [...tr.querySelectorAll('path.point')].map((p, j) => {
          const r = p.getBoundingClientRect();
          return {variant: trace.customdata[j][0], round: Number(trace.customdata[j][1]),
                  x: r.x + r.width / 2, y: r.y + r.height / 2};
        });
      })""")


def _click_round(page, variant: str, round_: int) -> None:
    """A real mouse click (move, press, release) on the marker of (variant, round)."""
    page.evaluate("document.getElementById('outcome-map').scrollIntoView()")
    pt = next(p for p in _points(page) if p["variant"] == variant and p["round"] == round_)
    page.mouse.move(pt["x"], pt["y"])
    page.wait_for_timeout(100)  # plotly takes the hover first
    page.mouse.click(pt["x"], pt["y"])


def test_a_browser_opens_steps_and_plays_a_round(page, res, tmp_path):
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _missing("playwright is not installed (pip install playwright)")
    if not Path(CHROMIUM).is_file():
        _missing(f"no chromium at {CHROMIUM} (apt-get install chromium)")
    from PIL import Image

    rows = res.trajectories[(res.trajectories["variant"] == "with_posture")
                            & (res.trajectories["round"] == 0)]
    n_steps = len(rows)
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            tab = browser.new_page(viewport={"width": 1300, "height": 900})
            console, errors, requests = [], [], []
            tab.on("console", lambda m: console.append((m.type, m.text)))
            tab.on("pageerror", lambda e: errors.append(str(e)))
            tab.on("request", lambda r: requests.append(r.url))
            tab.goto(page.resolve().as_uri())
            tab.wait_for_function("document.getElementById('outcome-map').dataset.ready === '1'",
                                  timeout=60_000)
            assert len(_points(tab)) == len(res.runs)  # one marker per round

            _click_round(tab, "with_posture", 0)
            tab.wait_for_function(f"document.getElementById('plan').dataset.steps === "
                                  f"'{n_steps}'", timeout=30_000)
            plan = tab.evaluate("""() => { const d = document.getElementById('plan');
              return {round: d.dataset.round, variant: d.dataset.variant, step: d.dataset.step,
                      title: d.layout.title.text, traces: d.data.length,
                      segment: d.data.filter(t => t.name === 'segment 1').length}; }""")
            assert plan["round"] == "0" and plan["variant"] == "with_posture"
            assert plan["title"].startswith("round 0 (with_posture)") and plan["step"] == "0"
            assert plan["segment"] == 1 and plan["traces"] == 5 + res.robot.n_segments

            # the slider: End (a real key press) shows the last step
            tab.locator("#plan-step").press("End")
            tab.wait_for_function(f"document.getElementById('plan').dataset.step === "
                                  f"'{n_steps - 1}'")
            label = tab.locator("#plan-step-label").text_content()
            assert label.startswith(f"step {n_steps - 1} of {n_steps - 1}")
            # play from the end starts again at 0 and moves on
            tab.locator("#plan-step").press("Home")
            tab.wait_for_function("document.getElementById('plan').dataset.step === '0'")
            tab.locator("#plan-play").click()
            tab.wait_for_function("Number(document.getElementById('plan').dataset.step) >= 2",
                                  timeout=30_000)
            tab.locator("#plan-play").click()  # pause
            shot = tmp_path / "plan.png"
            tab.locator("#plan").screenshot(path=str(shot))

            # a round without a trajectory says how to record it
            _click_round(tab, "with_posture", 2)
            tab.wait_for_function("document.getElementById('plan').dataset.round === '2'")
            message = tab.locator("#plan-message").text_content()
            assert message.startswith("no trajectory recorded for round 2; add it to "
                                      "trajectories.rounds")
            assert tab.locator("#plan").is_hidden()
        finally:
            browser.close()
    assert errors == [] and [m for m in console if m[0] == "error"] == []
    assert {r for r in requests if not r.startswith("file://")} == set()
    pixels = np.asarray(Image.open(shot).convert("RGB"), np.float64)
    assert pixels.shape[0] > 300 and pixels.std() > 10, "the plan's screenshot is blank"
    blue = np.abs(pixels - [0, 114, 178]).sum(-1) < 60  # segment 1 (Okabe-Ito blue)
    grey = np.abs(pixels - pixels[..., :1]).sum(-1) < 6  # the targets' greys, the axes
    assert blue.sum() > 30 and (grey & (pixels[..., 0] < 200)).sum() > 500
