"""The run-file contract: the files of a result folder and every column of its tables.

* ``runs.parquet``: one row per (variant, round), columns ``run_columns(S)`` (every
  column documented in ``COLUMN_DOCS``, ordered by ``RUN_LAYOUT``), built by
  ``outcome_rows``.
* ``trajectories.parquet``: one row per recorded (variant, round, step), columns
  ``trajectory_columns(S)``, built by ``trajectory_rows``.
* metadata: both files carry the run's description (``provenance.describe``) as JSON
  under the schema metadata key ``jaxcr``: ``write_table`` writes it, ``read_metadata``
  reads it back.

Writers (``runner``, ``api``) and readers (``results.load``, the figures, the notebook)
both take the names, kinds and order from here.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, NamedTuple, Sequence

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from jaxcr import scenarios, storage
from jaxcr import planner as pl
from jaxcr.errors import ResultsError
from jaxcr.motion import Motion
from jaxcr.results.summary import markdown_cell

METADATA_KEY = b"jaxcr"
RUNS = "runs.parquet"
TRAJECTORIES = "trajectories.parquet"
SUMMARY_CSV = "summary.csv"
SUMMARY_MD = "summary.md"


# ------------------------------------------------------------------------------ schema


class Column(NamedTuple):
    """One column of a result table.

    Attributes:
      name: column name. kind: ``str``, ``int`` (int64), ``float`` (float64) or ``bool``.
      doc: what it holds (units).
    """

    name: str
    kind: str
    doc: str


#: Every column of the result tables, documented once: name, kind, what it holds (a line
#: that starts with spaces continues the one above). ``q_<s><x|y>`` (``q_columns``) are
#: float configuration columns (rad).
_COLUMN_TABLE = """
variant           str    variant name (config order)
round             int    round index; its target depends on (seed, round) only
seed              int    experiment seed
label             str    target label (P1-P3, delivery bend) or empty
target_x          float  target centre O_tar, x (m; runs: at t = 0; trajectories: at the row's
                         time)
target_y          float  target centre O_tar, y (m; as target_x)
target_z          float  target centre O_tar, z (m; as target_x)
axis_angle        float  target axis = Rz(axis_angle) e_y before the sign option (rad)
r_tar             float  target radius (m)
target_length     float  target length L (m; scenario.target_length)
rejected_draws    int    target draws rejected because they overlapped the arm at its start
                         (scenario.invalid_starts: resample; 0 with keep)
tumble_rate       float  the target's tumble (precession) rate w_p (deg/s; world.tumble_rate; 0:
                         it does not turn)
drift_speed       float  the speed of the target's centre (m/s; world.drift_speed)
base              str    the servicer's base: fixed (the paper) or free (zero momentum;
                         world.base)
mass_ratio        float  base mass over the arm's (world.mass_ratio; inf: a fixed base)
success           bool   the stop test stopped the plan: the paper's ||P_A P_E|| < 2 r_tar (eq.
                         24), or with stop_test=encircled the encircled test (ours)
collision_free    bool   success and not collided: the whole swept path clear of the solid
                         target, of the arm itself and of the obstacles (if any)
status            str    running / success / step_limit / non_finite (trajectories: the verdict
                         on seeing that row, running until the last)
steps             int    planning steps (eq. 35 updates)
axis_error        float  xi_err,ave of eq. (36) at the final configuration
final_gap         float  ||P_A P_E|| at the final configuration (m)
min_clearance     float  smallest clearance of the link tubes from the solid target over the
                         plan's configurations (m, exact)
collided          bool   swept_clearance < 0 or self_clearance < 0 or obstacle_swept_clearance <
                         0: the swept path may touch the target, the arm itself or an obstacle
hit_limit         bool   a step was cut by the joint limits
max_dq            float  largest single-step max |delta q| (rad)
enveloping_angle  float  angle the grasping segments sweep around the axis (rad)
enclosed          bool   enveloping_angle > pi (Section 3.2)
plane_offset      float  mean axial offset of the grasping segments from O_tar (m)
encircled         bool   the outcome (metrics.encircled): the swept path clear of the solid
                         target, of the arm itself and of the obstacles (if any), and the final
                         grasping segments block the target's sideways escape (blocked)
held              bool   the stop test held, and every configuration of the hold after it
                         (world.hold) encircled the moving target, and the plan is encircled
                         (no hold: success and encircled)
time_to_encircle  float  when the stop test first held (s; its step times world.period; nan:
                         never)
relative_speed    float  at the end: the largest speed of a grasping-segment backbone vertex
                         relative to the target's surface point nearest it (m/s; the
                         soft-capture figure)
swept_clearance   float  certified lower bound on the clearance over the whole swept path, start
                         and motion between configurations included (m)
self_clearance    float  smallest clearance between link tubes that share no joint over the
                         plan's configurations (m; < 0: self-contact)
obstacle_clearance float smallest clearance of the link tubes from the obstacles besides the
                         target (config obstacles; ours) over the plan's configurations (m,
                         exact; inf: no obstacles)
obstacle_swept_clearance float certified lower bound on the clearance from the obstacles over the
                         whole swept path (m; inf: no obstacles; < 0: may touch one)
opening           float  narrowest opening (m) the target would pass to leave the final grasping
                         segments sideways (inf: they do not wind around it)
blocked           bool   opening < 2 r_tar and the grasping segments alongside the target: its
                         sideways escape is blocked
axial_escape      bool   the target can slide out of the final configuration along its axis (one
                         wrap never blocks it)
start_clearance   float  clearance at the start configuration C0 (m; < 0: the start already
                         overlaps the target, so no plan from it is collision-free)
exit_clearance    float  smallest clearance after the plan first was clear of the expanded
                         target (m; inf: never clear; >= 0: never re-entered)
backtracks        int    step halvings taken by step_control backtrack/slide
stalls            int    planning steps in which no candidate step was accepted
base_attitude_change float the angle the base has turned by at the end (deg; 0: fixed base)
base_displacement float  how far the arm's mount point has moved at the end (m)
momentum_residual float  momentum the last move's base twist leaves, over the momentum of
                         the same joint rates with the base held (0: fixed base)
max_cable_speed   float  the largest driving-cable speed of any move (m/s; eq. 4-6)
step              int    trajectory row k: the configuration after k eq. (35) updates
gap               float  ||P_A P_E|| at this configuration (m)
clearance         float  link-to-target clearance at this configuration (m)
f_rot             float  |F_rot| at this configuration (eq. 27)
f_attp            float  |F_attp| at this configuration (eq. 30)
f_atto            float  |F_atto| at this configuration (eq. 32)
f_rep             float  sum_i |F_rep,i| at this configuration (eq. 33)
time              float  the row's time: step times world.period (s)
axis_x            float  the target's unit axis at the row's time, x (as the scenario gives it,
                         before the sign option)
axis_y            float  as axis_x, y
axis_z            float  as axis_x, z
base_x            float  the arm's mount point in the inertial frame at this row, x (m)
base_y            float  as base_x, y
base_z            float  as base_x, z
base_qw           float  the base's attitude at this row, unit quaternion w (>= 0)
base_qx           float  as base_qw, x
base_qy           float  as base_qw, y
base_qz           float  as base_qw, z
"""


def _parse_columns(table: str) -> dict[str, tuple[str, str]]:
    """``name -> (kind, doc)`` of a column table (``_COLUMN_TABLE``'s layout: a line that
    starts with spaces continues the doc of the entry above it)."""
    entries: list[list[str]] = []  # [name, kind, doc] in table order
    for line in table.strip("\n").splitlines():
        if line[:1].isspace():
            entries[-1][2] += " " + line.strip()
        else:
            entries.append(line.split(maxsplit=2))
    return {name: (kind, doc) for name, kind, doc in entries}


#: name -> (kind, what it holds), from ``_COLUMN_TABLE``.
COLUMN_DOCS: dict[str, tuple[str, str]] = _parse_columns(_COLUMN_TABLE)
#: The column order of each table; ``"q"`` stands for ``q_columns(S)``.
RUN_LAYOUT = ("variant", "round", "seed", "label", "target_x", "target_y", "target_z",
              "axis_angle", "r_tar", "target_length", "rejected_draws", "tumble_rate",
              "drift_speed", "base", "mass_ratio", "success", "collision_free", "encircled", "held", "status",
              "steps", "time_to_encircle", "axis_error", "final_gap",
              "min_clearance", "swept_clearance", "self_clearance", "obstacle_clearance",
              "obstacle_swept_clearance", "collided", "hit_limit",
              "max_dq", "enveloping_angle", "enclosed", "plane_offset", "opening", "blocked",
              "axial_escape", "start_clearance", "exit_clearance", "backtracks", "stalls",
              "relative_speed", "base_attitude_change", "base_displacement",
              "momentum_residual", "max_cable_speed", "q")
TRAJECTORY_LAYOUT = ("variant", "round", "step", "q", "status", "gap", "clearance", "f_rot",
                     "f_attp", "f_atto", "f_rep", "time", "target_x", "target_y", "target_z",
                     "axis_x", "axis_y", "axis_z", "base_x", "base_y", "base_z", "base_qw",
                     "base_qx", "base_qy", "base_qz", "cables", "cable_rates")


def q_columns(n_segments: int) -> list[str]:
    """``q_1x, q_1y, ..., q_Sx, q_Sy`` (the configuration columns, rad)."""
    return [f"q_{s}{ax}" for s in range(1, n_segments + 1) for ax in "xy"]


def cable_columns(n_segments: int, rate: bool = False) -> list[str]:
    """``cable_1_1, ..., cable_S_3`` (segment j, cable k; eq. 4-6 lengths, m) or, with
    ``rate``, ``cable_rate_1_1, ...`` (m/s)."""
    head = "cable_rate" if rate else "cable"
    return [f"{head}_{j}_{k}" for j in range(1, n_segments + 1) for k in range(1, 4)]


def _columns(layout: Sequence[str], n_segments: int) -> tuple[Column, ...]:
    out = []
    for name in layout:
        if name == "q":
            out += [Column(c, "float", "configuration (rad)") for c in q_columns(n_segments)]
        elif name == "cables":
            out += [Column(c, "float", "driving-cable length of segment j, cable k (m; eq. 4-6)")
                    for c in cable_columns(n_segments)]
        elif name == "cable_rates":
            out += [Column(c, "float", "the cable's speed over the move from this row to the "
                           "next (m/s; 0 on the last row)")
                    for c in cable_columns(n_segments, rate=True)]
        else:
            out.append(Column(name, *COLUMN_DOCS[name]))
    return tuple(out)


def run_columns(n_segments: int) -> tuple[Column, ...]:
    """Every column of ``runs.parquet``, in order (the configuration is the final one)."""
    return _columns(RUN_LAYOUT, n_segments)


def trajectory_columns(n_segments: int) -> tuple[Column, ...]:
    """Every column of ``trajectories.parquet``, in order."""
    return _columns(TRAJECTORY_LAYOUT, n_segments)


#: The per-joint and per-cable column families and the one line each gets in the page.
FOLDED = (("q_", "q_1x ... q_Sy"), ("cable_rate_", "cable_rate_1_1 ... cable_rate_S_3"),
          ("cable_", "cable_1_1 ... cable_S_3"))


def columns_page(n_segments: int = 4) -> str:
    """docs/COLUMNS.md: every column of both tables (``run_columns``,
    ``trajectory_columns``; the per-joint and per-cable columns of ``n_segments``
    segments folded into one line each), as Markdown. Regenerate the page with
    ``python -c "import jaxcr.results as r; print(r.columns_page(), end='')" >
    docs/COLUMNS.md`` (a test keeps it equal to this)."""
    def table(columns: tuple[Column, ...]) -> list[str]:
        rows, seen = ["| column | kind | what it holds |", "|---|---|---|"], set()
        for c in columns:
            name = c.name
            for head, folded in FOLDED:
                if name.startswith(head) and name not in COLUMN_DOCS:
                    name = folded
                    break
            if name not in seen:
                seen.add(name)
                rows.append(f"| `{name}` | {c.kind} | {markdown_cell(c.doc)} |")
        return rows

    lines = [
        "# The columns of a result folder's tables",
        "",
        "Generated from `jaxcr.results.schema` (`columns_page`), which writers and readers",
        "of the files both use; `jaxcr.results.COLUMN_DOCS` holds the same text. A result",
        "folder holds `runs.parquet` and, when configured, `trajectories.parquet` (below),",
        "`summary.csv` and `summary.md` (the summary per variant), `manifest.json` (the",
        "config's hash, the finished parts and the run's metadata, which `--resume --out DIR`",
        "reads) and `parts/` (one Parquet file per part of rounds, joined into",
        "`runs.parquet` at the end). Both tables carry the run's description as JSON under",
        "the Parquet schema metadata key `jaxcr` (`jaxcr.results.read_metadata`). S is the",
        "number of segments (4 for the paper's robot).",
        "",
        "## runs.parquet: one row per (variant, round)",
        "",
        *table(run_columns(n_segments)),
        "",
        "## trajectories.parquet: one row per recorded (variant, round, step)",
        "",
        *table(trajectory_columns(n_segments)),
        "",
    ]
    return "\n".join(lines)


_DTYPES = {"int": np.int64, "float": np.float64, "bool": bool}
#: Bytes per value of each column kind in memory (``str``: a budget for short strings).
KIND_BYTES = {"int": 8, "float": 8, "bool": 1, "str": 32}


def row_bytes(n_segments: int) -> int:
    """Bytes one ``runs.parquet`` row takes in memory, roughly (``KIND_BYTES``)."""
    return sum(KIND_BYTES[c.kind] for c in run_columns(n_segments))


def _frame(columns: Sequence[Column], values: dict[str, Any], n: int) -> pd.DataFrame:
    """A DataFrame of exactly ``columns`` (order and kinds) from ``values``."""
    out = {}
    for c in columns:
        v = values[c.name]
        if c.kind == "str":
            out[c.name] = np.asarray(np.broadcast_to(np.asarray(v, dtype=object), (n,))
                                     ).astype(str).astype(object)
        else:
            out[c.name] = np.broadcast_to(np.asarray(v, dtype=_DTYPES[c.kind]), (n,)).copy()
    return pd.DataFrame(out)


# ------------------------------------------------------------------------------ row builders


def outcome_rows(seed: int, variant: str, ts: scenarios.TargetSet, out: pl.Outcome,
                 n_segments: int, motion: Motion | None = None,
                 mass_ratio: float = math.inf) -> pd.DataFrame:
    """The ``runs.parquet`` rows of one variant over the rounds of ``ts`` (``out``:
    numpy ``Outcome`` arrays of the same rounds; ``motion``: the variant's ``Motion`` of
    those rounds, leaves ``(R, ...)``, ``None``: the target hovers; ``mass_ratio``: the
    free base's, ``inf`` for a fixed base). The outcome
    ``encircled`` is the planner's (``metrics.encircled``), copied, not decided again."""
    centre = np.asarray(ts.targets.centre, np.float64)
    success = np.asarray(out.success, bool)
    swept = np.asarray(out.swept_clearance, np.float64)
    self_c = np.asarray(out.self_clearance, np.float64)
    angle = np.asarray(out.enveloping_angle, np.float64)
    values = {
        "variant": variant, "round": ts.round, "seed": seed, "label": ts.label,
        "target_x": centre[:, 0], "target_y": centre[:, 1], "target_z": centre[:, 2],
        "axis_angle": ts.axis_angle, "r_tar": ts.targets.radius,
        "target_length": ts.targets.length, "rejected_draws": ts.rejected,
        "tumble_rate": 0.0 if motion is None else np.degrees(np.asarray(motion.tumble_rate,
                                                                        np.float64)),
        "drift_speed": 0.0 if motion is None else np.linalg.norm(
            np.asarray(motion.velocity, np.float64), axis=-1),
        "held": out.held, "time_to_encircle": out.time_to_encircle,
        "relative_speed": out.relative_speed,
        "base": "fixed" if math.isinf(mass_ratio) else "free", "mass_ratio": mass_ratio,
        "base_attitude_change": out.base_attitude_change,
        "base_displacement": out.base_displacement,
        "momentum_residual": out.momentum_residual, "max_cable_speed": out.max_cable_speed,
        "success": success, "collision_free": success & ~np.asarray(out.collided, bool),
        "encircled": out.encircled,
        "status": [pl.STATUS_NAMES[int(s)] for s in out.status],
        "steps": out.steps, "axis_error": out.axis_error, "final_gap": out.final_gap,
        "min_clearance": out.min_clearance, "swept_clearance": swept, "self_clearance": self_c,
        "obstacle_clearance": out.obstacle_clearance,
        "obstacle_swept_clearance": out.obstacle_swept_clearance,
        "collided": out.collided, "hit_limit": out.hit_limit,
        "max_dq": out.max_dq, "enveloping_angle": angle, "enclosed": angle > math.pi,
        "plane_offset": out.plane_offset, "opening": out.opening, "blocked": out.blocked,
        "axial_escape": out.axial_escape,
        "start_clearance": out.start_clearance, "exit_clearance": out.exit_clearance,
        "backtracks": out.backtracks, "stalls": out.stalls,
    }
    q = np.asarray(out.q, np.float64)
    values.update({c: q[:, j] for j, c in enumerate(q_columns(n_segments))})
    return _frame(run_columns(n_segments), values, len(ts.round))


def trajectory_rows(variant: str, round_: int, traj: pl.Trajectory, final_status: str,
                    n_segments: int) -> pd.DataFrame:
    """Rows of one recorded lane (``traj``: numpy arrays of one lane, leading axis T).

    Row k is the configuration after k planning steps (k = 0 .. the run's ``steps``)
    with the fields there; ``status`` is the planner's verdict on seeing that row
    (``running`` until the last row, which holds the final status). ``planner.rollout``
    records the state *before* each step, so the plan's stop shows as the first record
    whose status is not running, a repeat of the last configuration: it is dropped and
    its status moved onto the row before. A plan that used all its steps has no such
    record; its last row gets the run's final status ``final_status``.
    """
    status = np.asarray(traj.status)
    stopped = np.flatnonzero(status != pl.RUNNING)
    end = int(stopped[0]) if stopped.size else len(status)
    names = np.array([pl.STATUS_NAMES[int(s)] for s in status[:end]], dtype=object)
    names[-1] = pl.STATUS_NAMES[int(status[end])] if stopped.size else final_status
    q = np.asarray(traj.q[:end], np.float64)
    values = {"variant": variant, "round": round_, "step": np.arange(end), "status": names}
    values.update({c: q[:, j] for j, c in enumerate(q_columns(n_segments))})
    for k in ("gap", "clearance", "f_rot", "f_attp", "f_atto", "f_rep", "time"):
        values[k] = np.asarray(getattr(traj, k)[:end], np.float64)
    for k, field in (("target", "centre"), ("axis", "axis")):
        a = np.asarray(getattr(traj, field)[:end], np.float64)
        values.update({f"{k}_{c}": a[:, j] for j, c in enumerate("xyz")})
    pos = np.asarray(traj.base_position[:end], np.float64)
    quat = np.asarray(traj.base_quaternion[:end], np.float64)
    values.update({f"base_{c}": pos[:, j] for j, c in enumerate("xyz")})
    values.update({f"base_q{c}": quat[:, j] for j, c in enumerate("wxyz")})
    cables = np.asarray(traj.cables[:end], np.float64).reshape(end, -1)
    time = values["time"]
    rates = np.zeros_like(cables)
    if end > 1:
        rates[:-1] = np.diff(cables, axis=0) / np.diff(time)[:, None]
    values.update(dict(zip(cable_columns(n_segments), cables.T)))
    values.update(dict(zip(cable_columns(n_segments, rate=True), rates.T)))
    return _frame(trajectory_columns(n_segments), values, end)


def sort_runs(df: pd.DataFrame, names: list[str]) -> pd.DataFrame:
    """Rows in variant order (as configured), then by round (``runs.parquet``'s order)."""
    order = df["variant"].map({n: i for i, n in enumerate(names)})
    return (df.assign(_v=order).sort_values(["_v", "round"], kind="stable")
              .drop(columns="_v").reset_index(drop=True))


# ------------------------------------------------------------------------------ metadata


def write_table(path: str | Path, df: pd.DataFrame, meta: dict) -> None:
    """Write a result table atomically with ``meta`` under the metadata key ``jaxcr``."""
    storage.atomic_write_parquet(
        path, df, {METADATA_KEY: json.dumps(meta, sort_keys=True).encode()})


def read_metadata(path: str | Path) -> dict:
    """The ``jaxcr`` metadata of a Parquet file (``{}`` if it has none); ``ResultsError``
    if the file cannot be read as Parquet or its metadata is not a JSON object."""
    try:
        raw = (pq.read_schema(path).metadata or {}).get(METADATA_KEY)
        meta = json.loads(raw) if raw else {}
    except (OSError, ValueError) as exc:  # pyarrow's errors derive from these
        raise ResultsError(f"{path}: cannot read its metadata ({type(exc).__name__}: "
                           f"{' '.join(str(exc).split())})") from None
    if not isinstance(meta, dict):
        raise ResultsError(f"{path}: metadata 'jaxcr' is not a JSON object")
    return meta
