"""The run-file contract (jaxcr.results): schema, metadata, summary, the strict reader."""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from jaxcr import results, scenarios

sys.path.insert(0, str(Path(__file__).resolve().parent))
from synthetic import write_results  # noqa: E402  (the synthetic result folder)


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return write_results(tmp_path_factory.mktemp("results") / "r")


def test_schema_names_and_kinds():
    cols = results.run_columns(4)
    names = [c.name for c in cols]
    assert names[:2] == ["variant", "round"] and names[-8:] == results.q_columns(4)
    assert len(set(names)) == len(names)
    assert {c.kind for c in cols} <= {"str", "int", "float", "bool"}
    assert all(c.doc for c in cols)
    traj = [c.name for c in results.trajectory_columns(4)]
    assert traj[:3] == ["variant", "round", "step"] and "q_4y" in traj


def test_the_columns_page_is_up_to_date():
    """docs/COLUMNS.md is ``results.columns_page()`` of the schema as it is, and names
    every documented column."""
    page = (Path(__file__).resolve().parents[1] / "docs" / "COLUMNS.md").read_text()
    assert page == results.columns_page(), (
        "docs/COLUMNS.md is out of date: python -c \"import jaxcr.results as r; "
        "print(r.columns_page(), end='')\" > docs/COLUMNS.md")
    for name in results.COLUMN_DOCS:
        assert f"| `{name}` |" in page, name


def test_metadata_round_trip(tmp_path):
    path = tmp_path / "t.parquet"
    meta = {"seed": 3, "params": {"max_joint_step": float("inf")}}
    df = pd.DataFrame({"a": [1, 2]})
    results.write_table(path, df, meta)
    assert results.read_metadata(path) == meta
    pd.testing.assert_frame_equal(pd.read_parquet(path), df)
    df.to_parquet(tmp_path / "plain.parquet")
    assert results.read_metadata(tmp_path / "plain.parquet") == {}
    (tmp_path / "junk.parquet").write_bytes(b"not parquet")
    with pytest.raises(results.ResultsError, match="junk.parquet: cannot read its metadata"):
        results.read_metadata(tmp_path / "junk.parquet")


def test_summary_is_eq_37_39_with_intervals(folder):
    res = results.load(folder)
    summary = res.summary()
    assert list(summary["variant"]) == res.names
    for row in summary.itertuples():
        d = res.runs[res.runs["variant"] == row.variant]
        ok = d["success"].to_numpy()
        assert row.rounds == len(d) and row.successes == ok.sum()
        assert row.success_rate == pytest.approx(ok.mean())
        assert row.success_rate_lo <= row.success_rate <= row.success_rate_hi
        assert row.axis_error == pytest.approx(d["axis_error"][ok].mean())
        half = 1.96 * d["steps"][ok].std(ddof=1) / math.sqrt(ok.sum())
        assert row.steps_ci == pytest.approx(half)
        # what the headline hides (ours)
        clear = d["start_clearance"].to_numpy() >= 0
        assert row.start_collision_rate == pytest.approx((~clear).mean())
        assert 0 < clear.sum() < len(d)  # the synthetic runs have both kinds of start
        enc = d["encircled"].to_numpy()
        assert row.encircled_rate == pytest.approx(enc.mean())
        assert row.encircled_clear_start_rate == pytest.approx(enc[clear].mean())
        assert row.axial_escape_rate == pytest.approx(d["axial_escape"].to_numpy()[enc].mean())
        assert row.rejected_draws == pytest.approx(d["rejected_draws"].mean())
        assert row.gap_test_rate == pytest.approx((d["final_gap"] < 2 * d["r_tar"]).mean())
        assert row.max_step == d["max_dq"].max()
    assert list(summary["paper_success_rate"]) == [0.978, 0.726]
    # written summary.csv equals the recomputed one
    pd.testing.assert_frame_equal(pd.read_csv(folder / "summary.csv"), summary,
                                  check_dtype=False)


def test_markdown_summary_has_one_row_per_variant(folder):
    text = results.summary_markdown(results.load(folder).summary())
    lines = [ln for ln in text.strip().splitlines() if ln.startswith("|")]
    assert len(lines) == 2 + 2 and lines[2].startswith("| paper_best/with_posture | 8 |")


def test_reader_rebuilds_variants_and_targets(folder):
    res = results.load(folder)
    v = res.variants["paper_best/with_posture"]
    assert v.params.k_atto == 2.0 and v.options.max_steps == 40 and v.options.n_grasp == 3
    assert res.c0 == scenarios.C0_SPATIAL and res.config.scenario.target_length == 0.5
    row = res.runs.iloc[3]
    t = res.target(row)
    np.testing.assert_allclose(t.axis, scenarios.axis_from_angle(row["axis_angle"]))
    assert float(t.length) == 0.5 and float(t.radius) == 0.12


def _rewrite_metadata(src: Path, dst: Path, edit) -> Path:
    dst.mkdir(parents=True)
    table = pq.read_table(src / "runs.parquet")
    meta = json.loads(table.schema.metadata[results.METADATA_KEY])
    edit(meta)
    results.write_table(dst / "runs.parquet", table.to_pandas(), meta)
    return dst


@pytest.mark.parametrize("edit, message", [
    (lambda m: m["variants"][0]["options"].pop("posture_form"),
     "variants.0.options: missing field 'posture_form'"),
    (lambda m: m["variants"][1]["params"].update(k_new=1.0),
     "variants.1.params: unknown field 'k_new'"),
    (lambda m: m["variants"][0]["options"].update(posture_form="sideways"),
     "variants.0.options: posture_form: expected one of"),
    (lambda m: m.pop("variants"), "no 'variants' list"),
    (lambda m: m.pop("config"), "no 'config' mapping"),
    (lambda m: m["config"]["scenario"].update(kind="moon"), "config: scenario.kind: expected"),
    (lambda m: m["variants"].pop(1), "rows of variant 'without_posture' that the metadata"),
])
def test_reader_refuses_incomplete_metadata(folder, tmp_path, edit, message):
    bad = _rewrite_metadata(folder, tmp_path / "bad", edit)
    with pytest.raises(results.ResultsError, match=message) as info:
        results.load(bad)
    assert "\n" not in str(info.value)


def test_reader_refuses_missing_columns_and_folders(folder, tmp_path):
    table = pq.read_table(folder / "runs.parquet")
    (tmp_path / "cols").mkdir()
    pq.write_table(table.drop_columns(["steps"]), tmp_path / "cols" / "runs.parquet")
    with pytest.raises(results.ResultsError, match="missing column 'steps'"):
        results.load(tmp_path / "cols")
    with pytest.raises(results.ResultsError, match="does not exist"):
        results.load(tmp_path / "nope")
    with pytest.raises(results.ResultsError, match="has no runs.parquet"):
        results.load(tmp_path)


def test_summary_markdown_escapes_cells_and_adds_the_note(folder):
    summary = results.load(folder).summary().assign(variant=["a|b", "c\\|d"])
    md = results.summary_markdown(summary, note="Paper values not shown: x.")
    rows = [ln for ln in md.splitlines() if ln.startswith("| a") or ln.startswith("| c")]
    assert rows[0].startswith("| a\\|b | ") and rows[1].startswith("| c\\\\\\|d | ")
    # an escaped pipe does not split a cell: 12 columns in every row
    assert all(len(re.split(r"(?<!\\)\|", ln)) == 14 for ln in md.splitlines()
               if ln.startswith("| "))
    assert md.endswith("\n\nPaper values not shown: x.\n")


def test_a_success_that_hides_collisions_is_warned_under_the_table(folder):
    """``hidden_collisions``: one line per variant some of whose successful plans collided,
    with the counts; none for a variant whose successes are all collision-free."""
    summary = results.load(folder).summary()
    clean = summary.assign(collision_free_rate=summary["success_rate"])
    assert results.hidden_collisions(clean) == []
    assert "warning:" not in results.summary_markdown(clean)
    dirty = clean.copy()
    dirty.loc[0, "collision_free_rate"] = 0.0
    (line,) = results.hidden_collisions(dirty)
    ok = int(dirty.loc[0, "successes"])
    assert ok > 0 and line.startswith(f"warning: {dirty.loc[0, 'variant']}: {ok} of its {ok} "
                                      "successful plans collided")
    md = results.summary_markdown(dirty, note="N.")
    assert md.endswith(line + "\n\nN.\n")


def test_variants_without_c0_in_old_metadata_take_the_configs(folder, tmp_path):
    """Folders written before variants had their own C0 are read with the C0 the run used."""
    meta = results.read_metadata(folder / "runs.parquet")
    for v in meta["variants"]:
        del v["c0"]
    runs = pd.read_parquet(folder / "runs.parquet")
    (tmp_path / "old").mkdir()
    results.write_table(tmp_path / "old" / "runs.parquet", runs, meta)
    res = results.load(tmp_path / "old")
    assert all(v.c0 == scenarios.C0_SPATIAL for v in res.variants.values())
