"""Figures of the paper (Figures 9-15, Table 3) and outcome maps of a result folder.

``python -m jaxcr.figures RESULTS_DIR [--out DIR] [--pdf]`` renders every figure a
folder written by ``python -m jaxcr.experiment`` permits (``make_all``); the folder is
read with the strict ``jaxcr.results.load``.

Figure index (paper numbering), one module per family:
  * ``field_maps.fig_fields``: Figure 9, the rotating / position-attractive / repulsive /
    resultant fields in the target's mid-plane.
  * ``workspace.fig_workspace``: Figure 10 (planar, x-z) and Figure 11 (spatial, 4 views).
  * ``motion.fig_motion``: Figures 12-15, motion process, joint angles, final configuration.
  * ``table3.fig_table3``: Table 3 as bars with 95 % confidence intervals beside the paper
    (``make_all`` writes it as ``summary.png`` for any config).
  * ``outcomes.fig_outcomes``: where the targets of each variant succeed or fail.
  * ``tumbling.fig_tumbling`` (ours): a moving-target sweep, the held rate (95 % Wilson
    intervals) and the time to encircle (median, interquartile range) against the tumble
    rate, or the drift speed where only that varies; one line per family (the variant
    name without its ``rate_<x>``, ``drift_<x>`` parts). ``make_all`` writes it where the
    rounds hold more than one tumble rate or drift speed.
  * ``floating.fig_floating`` (ours): a free-floating servicer, the encircled rate (95 %
    Wilson intervals; ``held`` where the runs have a hold or a moving target) and the
    base's attitude change (median, 95th percentile, the 2 deg goal) against the
    base-to-arm mass ratio; one line per reaction mode (the variant name before
    ``_ratio_``), a fixed base as a reference line. ``make_all`` writes it where some
    rounds have a free base (``floating_varies``).
  * ``animation.animate_plan``: a GIF of one recorded plan (``make_all(animate=True)``);
    it and ``fig_motion`` draw a moving target where it is at each step.

Shared drawing helpers (style, saving, backbone, target) are in ``draw``.
"""

from __future__ import annotations

from pathlib import Path

from jaxcr import results, scenarios
from jaxcr.figures.animation import animate_plan
from jaxcr.figures.draw import VIEW, backbone_points, safe_name, save, segment_slices
from jaxcr.figures.field_maps import field_grid, fig_fields
from jaxcr.figures.floating import fig_floating, floating_varies
from jaxcr.figures.motion import MAX_MOTION_ROUNDS, fig_motion, motion_stem
from jaxcr.figures.outcomes import (OUTCOME_COLORS, OUTCOME_MARKERS, fig_outcomes,
                                   outcome_category, outcome_classes)
from jaxcr.figures.table3 import fig_table3
from jaxcr.figures.tumbling import fig_tumbling, sweep_varies
from jaxcr.figures.workspace import fig_workspace

__all__ = [
    "VIEW", "backbone_points", "safe_name", "save", "segment_slices", "field_grid",
    "fig_fields", "MAX_MOTION_ROUNDS", "fig_motion", "motion_stem", "OUTCOME_COLORS",
    "OUTCOME_MARKERS",
    "fig_outcomes", "outcome_category", "outcome_classes", "fig_table3", "fig_workspace",
    "animate_plan", "fig_tumbling", "sweep_varies", "fig_floating", "floating_varies",
    "make_all",
]


def make_all(results_dir: str | Path, out_dir: str | Path | None = None,
             pdf: bool = False, animate: bool = False) -> list[Path]:
    """Write every figure the folder's data permits; returns the written paths.

    ``fig09_fields``, ``fig10_workspace_planar``, ``fig11_workspace_spatial``,
    ``summary`` (``fig_table3``: the summary's rates and means, Table 3's layout, for
    every config), ``outcomes``, ``tumbling`` where the rounds hold more than one tumble rate
    or drift speed (``sweep_varies``; not for folders without those columns),
    ``floating`` where some rounds have a free base (``floating_varies``: ``base ==
    "free"``; not for folders without that column), and, when
    ``trajectories.parquet`` exists, ``fig_motion_<variant>_r<round>`` for the first
    ``MAX_MOTION_ROUNDS`` rounds of each variant, and with ``animate`` a GIF of each of
    them (``<stem>.gif``, ``animate_plan``; both draw a moving target where it is).
    Raises ``results.ResultsError`` if the folder cannot be read.
    """
    res = results.load(results_dir)
    out = Path(results_dir) / "figures" if out_dir is None else Path(out_dir)
    runs, sc = res.runs, res.config.scenario
    planar = scenarios.is_planar(sc.kind)
    first = res.variants[res.names[0]]
    first_rows = runs[runs["variant"].astype(str) == first.name].sort_values("round")
    written: list[Path] = []
    written += save(fig_fields(first.robot, res.target(first_rows.iloc[0]), first.params,
                               first.options, res.c0), out / "fig09_fields", pdf)
    centres = (first_rows[["target_x", "target_y", "target_z"]].to_numpy(dtype=float)[:20]
               if planar else None)
    written += save(fig_workspace(first.robot, sc.r_tar, planar=True,
                                  q=res.c0 if planar else None, targets=centres),
                    out / "fig10_workspace_planar", pdf)
    written += save(fig_workspace(first.robot, sc.r_tar, planar=False,
                                  q=None if planar else res.c0, box=scenarios.sampling_box(sc)),
                    out / "fig11_workspace_spatial", pdf)
    name = res.config.name
    written += save(fig_table3(res.summary(), title=f"{name}: outcomes per variant"),
                    out / "summary", pdf)
    written += save(fig_outcomes(runs, title=f"{name}: outcomes per round"), out / "outcomes",
                    pdf)
    if sweep_varies(runs):
        written += save(fig_tumbling(runs, title=name), out / "tumbling", pdf)
    if floating_varies(runs):
        written += save(fig_floating(runs, title=name), out / "floating", pdf)
    if res.trajectories is not None:
        traj = res.trajectories
        for name, v in res.variants.items():
            t_v = traj[traj["variant"].astype(str) == name]
            for rnd in sorted(t_v["round"].unique())[:MAX_MOTION_ROUNDS]:
                rows = runs[(runs["variant"].astype(str) == name) & (runs["round"] == rnd)]
                if rows.empty:
                    continue
                label = str(rows["label"].iloc[0])
                title = f"{name}, round {int(rnd)}" + (f" ({label})" if label else "")
                fig = fig_motion(v.robot, t_v[t_v["round"] == rnd], res.target(rows.iloc[0]),
                                 options=v.options, title=title)
                written += save(fig, out / motion_stem(name, rnd), pdf)
                if animate:
                    written.append(animate_plan(
                        v.robot, t_v[t_v["round"] == rnd], res.target(rows.iloc[0]),
                        out / f"{motion_stem(name, rnd)}.gif", title=title))
    return written
