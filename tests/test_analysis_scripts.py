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


def test_compare_runs_checks_summary_figures_against_the_intervals():
    """Issue 21's rule: every figure of B with a 95 % interval in A's summary inside it
    (rates by their Wilson bounds, means by their half-width; a bound that rounds below
    a rate of 1 still admits 1)."""
    cr = load("compare_runs")
    a = pd.DataFrame(dict(success_rate=[0.9], success_rate_lo=[0.85],
                          success_rate_hi=[1 - 1e-16], steps=[50.0], steps_ci=[3.0],
                          rounds=[1000]), index=pd.Index(["v"], name="variant"))
    b = a.copy()
    b.loc["v", ["success_rate", "steps"]] = [1.0, 53.5]
    got = cr.summary_inside(a, b).set_index("figure")
    assert set(got.index) == {"success_rate", "steps"}  # rounds has no interval
    assert got.loc["success_rate", "inside"] and not got.loc["steps", "inside"]
    assert got.loc["steps", "lo"] == 47.0 and got.loc["steps", "hi"] == 53.0


def test_slot_occupancy_replays_the_engine_schedule():
    """experiments/slot_occupancy.py: plans of 8, 16 and 24 lane-steps in 2 slots refilled
    every 8 steps: the 24-step plan runs alone for its last 16 steps, so every slot at
    once computes 64 lane-steps, groups of 1 only the useful 48."""
    import numpy as np

    so = load("slot_occupancy")
    lengths = np.array([8, 16, 24])
    assert so.device_lane_steps(lengths, slots=2, chunk=8, group=2) == 64
    assert so.device_lane_steps(lengths, slots=2, chunk=8, group=1) == 48
    # two variants of 3 rounds, one part, one device: the lanes of both variants queue
    useful, computed, slowest = so.occupancy([lengths - 1, lengths - 1], part=3, slots=2,
                                             devices=1, chunk=8, group=1)
    assert useful == computed == slowest == 96


def test_ceiling_script_reads_encircled_and_compares_with_the_ceiling():
    """experiments/ceiling.py: the planner's rows are taken by round from the
    ``encircled`` column and refused when a round is missing or the targets differ; the
    report splits the planner's encircled targets over the certified / reachable ones."""
    import numpy as np

    ce = load("ceiling")
    centres = np.array([[0.3, 0.0, 0.35], [0.25, 0.1, 0.3], [0.35, -0.1, 0.4]])
    runs = pd.DataFrame(dict(variant=["a"] * 3, round=[2, 0, 1], encircled=[True, False, True],
                             target_x=centres[[2, 0, 1], 0], target_y=centres[[2, 0, 1], 1],
                             target_z=centres[[2, 0, 1], 2]))
    d, problem = ce.planner_rows(runs, "a", np.arange(3), centres)
    assert problem is None and list(d.encircled) == [False, True, True]
    assert "no variant" in ce.planner_rows(runs, "b", np.arange(3), centres)[1]
    assert "every round" in ce.planner_rows(runs, "a", np.arange(4), np.zeros((4, 3)))[1]
    assert "differ" in ce.planner_rows(runs, "a", np.arange(3), centres + 0.01)[1]
    assert "encircled" in ce.planner_rows(runs.drop(columns="encircled"), "a", np.arange(3),
                                          centres)[1]
    enc = d.encircled.to_numpy(bool)
    lines = ce.compare(enc, np.array([True, True, False]), np.array([False, True, False]),
                       np.array([True, False, False]), np.array([False, True, True]))
    text = "\n".join(lines)
    assert "planner encircled: 2/3" in text
    assert "of the 2 targets with a certificate: 1; of the 1 reachable by the straight line: 1" \
        in text
    assert "encircled without a straight-line-reachable certificate: 1" in text
    assert "encircled though C0 overlaps the target: 0" in text
    assert "verify as certificates: 2/2; encircled where the search found no certificate: 1" \
        in text


def test_moving_table_counts_held_never_and_broke(tmp_path):
    """experiments/moving_table.py: per variant, held with its interval (the summary's),
    and the rest split into never encircled and hold broken; exit status 2 on a folder
    that is not a run."""
    import sys

    import numpy as np

    sys.path.insert(0, str(ROOT / "tests"))
    from synthetic import write_results

    from jaxcr import results

    folder = write_results(tmp_path / "run")
    mt = load("moving_table")
    text = mt.table(str(folder))
    runs = results.load(folder).runs
    for name, d in runs.groupby("variant", sort=False):
        never = np.mean(~np.isfinite(d["time_to_encircle"].to_numpy(float)))
        line = next(x for x in text.splitlines() if x.startswith(f"| {name} |"))
        assert f"| {d['held'].mean():.1%} [" in line and f"| {never:.1%} |" in line
    assert mt.main([str(tmp_path / "missing")]) == 2


def test_backtrack_candidates_tallies_running_lanes_only():
    bc = load("backtrack_candidates")
    taken = [0, 2, 9, 9, 5]
    running = [True, True, True, False, True]
    assert bc.tally(taken, running, 4).tolist() == [1, 0, 1, 0, 0, 1, 0, 0, 0, 1]
