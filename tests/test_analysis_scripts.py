"""The analysis scripts in experiments/: sweep scoring and run comparison."""

import importlib.util
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]


def load(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "experiments" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_sweep_score_is_zero_at_the_paper_and_ranks_by_distance():
    st = load("sweep_table")
    rows = []
    for reading, shift in (("exact", 0.0), ("off", 0.1)):
        for method, (sr, err, steps) in st.PAPER.items():
            rows.append(dict(variant=f"{reading}/{method}", success_rate=sr - shift,
                             collision_free_rate=0.0, encircled_rate=0.0, axis_error=err + shift,
                             steps=steps))
    df = st.table(pd.DataFrame(rows))
    assert list(df.reading) == ["exact", "off"]
    assert df.score.iloc[0] == 0.0
    # 0.1 off in success and axis error for both methods: 2 * (0.1/0.05 + 0.1/0.05) = 8
    assert abs(df.score.iloc[1] - 8.0) < 1e-9
    assert "**paper (Table 3)**" in st.markdown(df)


def test_compare_runs_flags_parted_rounds():
    cr = load("compare_runs")
    base = pd.DataFrame(dict(variant=["a"] * 3, round=[0, 1, 2], status=["success"] * 3,
                             success=[True] * 3, collision_free=[True] * 3, steps=[5, 6, 7],
                             max_dq=[0.01] * 3, min_clearance=[0.1] * 3))
    other = base.copy()
    other.loc[2, ["status", "success", "steps"]] = ["step_limit", False, 500]
    table, parted = cr.compare(base, other)
    assert abs(table.loc["a", "status_agree"] - 2 / 3) < 1e-12
    assert list(parted["round"]) == [2]
