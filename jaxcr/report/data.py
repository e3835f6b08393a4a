"""What a report page shows, as plain Python data (no HTML): the summary's cells, the
warnings, the outcome map's points and the per-round 3-D plans.

Everything is read from a ``results.Results`` (``results.load``): the summary is
``Results.summary()`` (the one reduction, ``results.summary.summarize``), the outcome
classes are the figures' (``figures.outcomes.outcome_category``, Okabe-Ito colours), and
the backbone of every recorded step is ``figures.draw.backbone_points`` (forward
kinematics, ``jaxcr.kinematics.forward``, on the host CPU for the recorded steps only).
"""

from __future__ import annotations

import base64
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from jaxcr import results
from jaxcr.figures import draw
from jaxcr.figures.outcomes import OUTCOME_COLORS, outcome_category

#: The summary columns of the headline table, in order; each is shown with its 95 %
#: interval where the summary has one (``<name>_lo``/``_hi`` or ``<name>_ci``).
HEADLINE = ("rounds", "successes", "success_rate", "collision_free_rate",
            "enclosed_success_rate", "encircled_rate", "axis_error", "steps",
            "min_clearance", "gap_test_rate", "start_collision_rate")
#: Shown only where some variant has the paper's value.
PAPER_COLUMNS = ("paper_success_rate", "paper_axis_error", "paper_steps")
#: Shown only for a moving target (``results.moves``).
MOVING_COLUMNS = ("held_rate", "tumble_rate", "drift_speed", "time_to_encircle",
                  "relative_speed")
#: Columns shown as percentages.
RATE_SUFFIX = "_rate"

#: Decimal places kept for drawn coordinates (m): 1e-6 m, far below a pixel.
COORD_DECIMALS = 6
#: Points per circle of the target's drawn surfaces.
N_THETA = 32


# ------------------------------------------------------------------------------ summary


def is_rate(column: str) -> bool:
    """Whether a summary column is a rate (shown as a percentage)."""
    return column.endswith(RATE_SUFFIX) and column not in ("tumble_rate",)


def summary_columns(summary: pd.DataFrame, runs: pd.DataFrame) -> list[str]:
    """The headline table's columns (summary names), for this summary: ``HEADLINE``,
    the paper's where some variant has them, the moving target's where ``results.moves``."""
    cols = [c for c in HEADLINE if c in summary.columns]
    cols += [c for c in PAPER_COLUMNS
             if c in summary.columns and np.isfinite(summary[c].to_numpy(float)).any()]
    if results.moves(runs):
        cols += [c for c in MOVING_COLUMNS if c in summary.columns]
    return cols


def interval(summary_row: pd.Series, column: str) -> tuple[float, float] | None:
    """The 95 % interval of one summary cell: ``(lo, hi)`` from ``<column>_lo``/``_hi``
    (Wilson, rates) or ``value -/+ <column>_ci`` (means); ``None`` if it has none."""
    if f"{column}_lo" in summary_row.index:
        return float(summary_row[f"{column}_lo"]), float(summary_row[f"{column}_hi"])
    if f"{column}_ci" in summary_row.index:
        v, h = float(summary_row[column]), float(summary_row[f"{column}_ci"])
        return v - h, v + h
    return None


def fmt(column: str, value: Any) -> str:
    """One summary value as the page shows it: rates in %, counts as integers, other
    numbers to 4 significant digits, NaN as an en dash."""
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return str(int(value))
    if isinstance(value, str):
        return value
    x = float(value)
    if math.isnan(x):
        return "–"
    if is_rate(column):
        return f"{100 * x:.1f} %"
    if x == int(x) and abs(x) < 1e15 and column in ("rounds", "successes"):
        return str(int(x))
    return f"{x:.4g}"


def warnings(summary: pd.DataFrame) -> list[str]:
    """One line per variant whose ``success`` hides collisions: the summary's own lines
    (``results.hidden_collisions``, the one owner; summary.md prints the same), without
    the leading ``warning:``."""
    return [line.removeprefix("warning: ") for line in results.hidden_collisions(summary)]


# ------------------------------------------------------------------------------ outcome map


def map_axes(runs: pd.DataFrame) -> tuple[str, str]:
    """The two target-centre columns the outcome map plots: the two of ``target_x``,
    ``target_y``, ``target_z`` that spread most over the rounds (x before y before z on
    ties), so a planar scenario (x-z) and the box (x-y, z in the hover text) both show
    their layout."""
    names = ("target_x", "target_y", "target_z")
    spread = [float(np.ptp(runs[c].to_numpy(float))) if len(runs) else 0.0 for c in names]
    order = sorted(range(3), key=lambda i: (-round(spread[i], 9), i))[:2]
    a, b = sorted(order)
    return names[a], names[b]


def recorded_rounds(res: results.Results) -> dict[str, set[int]]:
    """variant -> the rounds ``trajectories.parquet`` holds for it (empty without one)."""
    out: dict[str, set[int]] = {name: set() for name in res.names}
    if res.trajectories is not None and len(res.trajectories):
        pairs = res.trajectories[["variant", "round"]].drop_duplicates()
        for v, r in pairs.itertuples(index=False):
            out.setdefault(str(v), set()).add(int(r))
    return out


def outcome_points(res: results.Results) -> pd.DataFrame:
    """One row per (variant, round) of ``runs.parquet``: ``variant``, ``round``,
    ``outcome`` (``figures.outcomes.outcome_category``), ``colour`` (its Okabe-Ito
    colour), ``recorded`` (a trajectory exists), and the columns the hover text shows."""
    runs = res.runs
    rec = recorded_rounds(res)
    cols = ["variant", "round", "target_x", "target_y", "target_z", "axis_angle", "r_tar",
            "status", "steps", "success", "collided", "encircled", "axis_error",
            "min_clearance"]
    d = runs[cols].copy()
    d["variant"] = d["variant"].astype(str)
    d["outcome"] = outcome_category(runs)
    d["colour"] = d["outcome"].map(OUTCOME_COLORS)
    d["recorded"] = [int(r) in rec.get(v, set()) for v, r in zip(d["variant"], d["round"])]
    return d.reset_index(drop=True)


# ------------------------------------------------------------------------------ plans


def _round(a: np.ndarray) -> list:
    return np.round(np.asarray(a, np.float64), COORD_DECIMALS).tolist()


def revolution_mesh(rho: np.ndarray, a: np.ndarray, n_theta: int = N_THETA) -> dict:
    """A closed surface of revolution about the local ``a`` axis with profile ``(rho, a)``
    as a triangle mesh in local coordinates: ``u``, ``v``, ``a`` (the point ``c + u e_u
    + v e_v + a n`` for a target frame ``(c, e_u, e_v, n)``) and triangles ``i, j, k``."""
    rho, a = np.asarray(rho, np.float64), np.asarray(a, np.float64)
    th = np.linspace(0.0, 2 * np.pi, n_theta, endpoint=False)
    u = (rho[:, None] * np.cos(th)[None, :]).ravel()
    v = (rho[:, None] * np.sin(th)[None, :]).ravel()
    aa = np.repeat(a, n_theta)
    tri = []
    for p in range(len(rho) - 1):
        for t in range(n_theta):
            i0, i1 = p * n_theta + t, p * n_theta + (t + 1) % n_theta
            j0, j1 = i0 + n_theta, i1 + n_theta
            tri += [(i0, i1, j0), (i1, j1, j0)]
    tri = np.asarray(tri, np.int64)
    return {"u": _round(u), "v": _round(v), "a": _round(aa),
            "i": tri[:, 0].tolist(), "j": tri[:, 1].tolist(), "k": tri[:, 2].tolist()}


def target_frames(centres: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """``(T, 12)`` target frames ``[c, e_u, e_v, n]`` (``draw.perp_basis``) of ``T``
    poses: centre ``(T, 3)``, axis ``(T, 3)`` (normalised here)."""
    out = []
    for c, n in zip(np.asarray(centres, np.float64), np.asarray(axes, np.float64)):
        n = n / max(float(np.linalg.norm(n)), 1e-300)
        e_u, e_v = draw.perp_basis(n)
        out.append(np.concatenate([c, e_u, e_v, n]))
    return np.asarray(out).reshape(-1, 12)


def _mesh_points(mesh: dict, frames: np.ndarray) -> np.ndarray:
    """Every vertex of ``mesh`` at every frame, ``(F * V, 3)`` (for the view's ranges)."""
    loc = np.stack([mesh["u"], mesh["v"], mesh["a"]], -1)
    f = frames.reshape(-1, 4, 3)
    pts = f[:, None, 0] + loc[None, :, :1] * f[:, None, 1] + loc[None, :, 1:2] * f[:, None, 2] \
        + loc[None, :, 2:] * f[:, None, 3]
    return pts.reshape(-1, 3)


def view_ranges(points: np.ndarray, margin: float = 0.05) -> dict:
    """Equal-scale 3-D axes framed on ``points``: ``{"x": [lo, hi], "y", "z",
    "aspect": {"x", "y", "z"}}`` (each span padded by ``margin`` and at least a fifth of
    the largest, as ``draw.set_equal_3d``)."""
    lo, hi = points.min(0), points.max(0)
    mid, half = (lo + hi) / 2, (hi - lo) / 2 * (1 + margin)
    half = np.maximum(half, max(float(half.max()) * 0.2, 1e-3))
    big = float(half.max())
    out = {k: _round([mid[i] - half[i], mid[i] + half[i]]) for i, k in enumerate("xyz")}
    out["aspect"] = {k: round(float(half[i] / big), 6) for i, k in enumerate("xyz")}
    return out


def plan(res: results.Results, variant: str, round_: int) -> dict | None:
    """The 3-D plan of one recorded (variant, round) as JSON-ready data, ``None`` if
    ``trajectories.parquet`` does not hold it.

    Keys: ``variant``, ``round``, ``steps`` (the recorded step numbers), ``q`` (the
    recorded joint angles per step, rad, exactly as in the file), ``status``, ``gap``,
    ``clearance``, ``time``; ``backbone`` (per step the backbone polyline, base, joints
    and segment ends, ``draw.backbone_points``, m), ``segments`` (``[start, stop)`` of
    each segment in it), ``c0`` (the start configuration's polyline); ``target``:
    ``radius``, ``length``, ``r_cr``, ``moving`` and ``frames`` (per step, or one for a
    target that does not move: ``[c, e_u, e_v, n]``), the profiles ``{rho, a}`` of the
    ``solid`` cylinder and the ``expanded`` target (every point within ``r_CR`` of the
    solid cylinder, ``draw.expanded_profile``), surfaces of revolution about the axis
    (``revolution_mesh`` with ``n_theta`` points per circle; the page builds them);
    ``ranges`` (``view_ranges`` over every step); the runs row's ``outcome``,
    ``final_status``, ``base`` (``fixed``/``free``).
    """
    if res.trajectories is None:
        return None
    t = res.trajectories
    rows = t[(t["variant"].astype(str) == str(variant)) & (t["round"] == int(round_))]
    if rows.empty:
        return None
    rows = rows.sort_values("step", kind="stable")
    robot = res.variants[str(variant)].robot
    qcols = results.q_columns(robot.n_segments)
    q = rows[qcols].to_numpy(np.float64)
    backbone = draw.backbone_points(robot, np.concatenate([q, np.asarray(res.variants[
        str(variant)].c0, np.float64)[None]]))
    bb, c0 = backbone[:-1], backbone[-1]
    runs = res.runs
    run = runs[(runs["variant"].astype(str) == str(variant)) & (runs["round"] == int(round_))]
    run_row = run.iloc[0]
    target = res.target(run_row)
    poses = draw.moving_poses(rows)
    if poses is None:
        centre, axis, radius, length = draw.target_arrays(target)
        frames = target_frames(centre[None], axis[None])
    else:
        radius, length = float(np.asarray(target.radius)), float(np.asarray(target.length))
        frames = target_frames(poses[:, :3], poses[:, 3:])
    r_cr = float(robot.r_cr)
    solid = ([0.0, radius, radius, 0.0], [-length / 2, -length / 2, length / 2, length / 2])
    expanded = draw.expanded_profile(radius, length, r_cr)
    pts = np.concatenate([bb.reshape(-1, 3), c0,
                          _mesh_points(revolution_mesh(*expanded), frames)])
    col = lambda name: (_round(rows[name].to_numpy(np.float64))  # noqa: E731
                        if name in rows else [])
    return {
        "variant": str(variant), "round": int(round_),
        "steps": rows["step"].astype(int).tolist(),
        "q": q.tolist(),
        "status": rows["status"].astype(str).tolist(),
        "gap": col("gap"), "clearance": col("clearance"), "time": col("time"),
        "backbone": _round(bb), "c0": _round(c0),
        "segments": [[s.start, s.stop] for s in draw.segment_slices(robot)],
        "target": {"radius": radius, "length": length, "r_cr": r_cr,
                   "moving": poses is not None, "frames": _round(frames),
                   "n_theta": N_THETA,
                   "solid": {"rho": _round(solid[0]), "a": _round(solid[1])},
                   "expanded": {"rho": _round(expanded[0]), "a": _round(expanded[1])}},
        "ranges": view_ranges(pts),
        "outcome": str(outcome_category(run)[0]),
        "final_status": str(run_row["status"]),
        "base": str(run_row["base"]) if "base" in run_row.index else "fixed",
    }


def figure_images(folder: Path) -> list[tuple[str, str]]:
    """``(file name, base64 PNG)`` of every ``folder/figures/*.png``, sorted by name."""
    out = []
    for p in sorted((Path(folder) / "figures").glob("*.png")):
        if p.is_file():
            out.append((p.name, base64.b64encode(p.read_bytes()).decode("ascii")))
    return out
