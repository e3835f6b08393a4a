"""The run-file contract: what a result folder holds, written and read here only.

* ``runs.parquet``: one row per (variant, round), columns ``run_columns(S)`` (every
  column documented in ``COLUMN_DOCS``, ordered by ``RUN_LAYOUT``), built by
  ``outcome_rows``.
* ``trajectories.parquet``: one row per recorded (variant, round, step), columns
  ``trajectory_columns(S)``, built by ``trajectory_rows``.
* metadata: both files carry the run's description (``describe``) as JSON under the
  schema metadata key ``jaxcr``; ``read_metadata`` reads it back.
* ``summary.csv`` / ``summary.md``: ``summarize`` (eq. 37-39 with 95 % intervals),
  ``summary_markdown``; the CLI, the figures and the notebook use the same functions.
* ``load(folder)``: the strict reader. It rebuilds every variant's ``Robot``,
  ``Options`` and ``Params`` and the config from the metadata, or fails with a one-line
  ``ResultsError`` naming what is missing -- it never substitutes defaults.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import json
import math
import os
import subprocess
from importlib import metadata as _pkg
from pathlib import Path
from typing import Any, NamedTuple, Sequence

import jax
import numpy as np
import pandas as pd
import pyarrow.parquet as pq
from pydantic import ValidationError

from jaxcr import metrics, runtime, scenarios, storage
from jaxcr import planner as pl
from jaxcr.config import Config, PaperRef, Resolved, ResolvedVariant, paper_applies
from jaxcr.errors import pydantic_message
from jaxcr.params import Options, Params
from jaxcr.robot import Robot
from jaxcr.target import Target

METADATA_KEY = b"jaxcr"
RUNS = "runs.parquet"
TRAJECTORIES = "trajectories.parquet"
SUMMARY_CSV = "summary.csv"
SUMMARY_MD = "summary.md"


class ResultsError(ValueError):
    """A result folder or file that cannot be read as this contract says (one line)."""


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


#: Every column of the result tables, documented once: name -> (kind, what it holds).
#: ``q_<s><x|y>`` (``q_columns``) are float configuration columns (rad).
COLUMN_DOCS: dict[str, tuple[str, str]] = {
    "variant": ("str", "variant name (config order)"),
    "round": ("int", "round index; its target depends on (seed, round) only"),
    "seed": ("int", "experiment seed"),
    "label": ("str", "target label (P1-P3, delivery bend) or empty"),
    "target_x": ("float", "target centre O_tar, x (m)"),
    "target_y": ("float", "target centre O_tar, y (m)"),
    "target_z": ("float", "target centre O_tar, z (m)"),
    "axis_angle": ("float", "target axis = Rz(axis_angle) e_y before the sign option (rad)"),
    "r_tar": ("float", "target radius (m)"),
    "target_length": ("float", "target length L (m; scenario.target_length)"),
    "rejected_draws": ("int", "target draws rejected because they overlapped the arm at its "
                              "start (scenario.invalid_starts: resample; 0 with keep)"),
    "success": ("bool", "the stop test stopped the plan: the paper's ||P_A P_E|| < 2 r_tar "
                        "(eq. 24), or with stop_test=encircled the encircled test (ours)"),
    "collision_free": ("bool", "success and not collided: the whole swept path clear of the "
                               "solid target and of the arm itself"),
    "status": ("str", "running / success / step_limit / non_finite (trajectories: the "
                      "verdict on seeing that row, running until the last)"),
    "steps": ("int", "planning steps (eq. 35 updates)"),
    "axis_error": ("float", "xi_err,ave of eq. (36) at the final configuration"),
    "final_gap": ("float", "||P_A P_E|| at the final configuration (m)"),
    "min_clearance": ("float", "smallest clearance of the link tubes from the solid target "
                               "over the plan's configurations (m, exact)"),
    "collided": ("bool", "swept_clearance < 0 or self_clearance < 0: the swept path may "
                         "touch the target, or the arm itself"),
    "hit_limit": ("bool", "a step was cut by the joint limits"),
    "max_dq": ("float", "largest single-step max |delta q| (rad)"),
    "enveloping_angle": ("float", "angle the grasping segments sweep around the axis (rad)"),
    "enclosed": ("bool", "enveloping_angle > pi (Section 3.2)"),
    "plane_offset": ("float", "mean axial offset of the grasping segments from O_tar (m)"),
    "encircled": ("bool", "the outcome (metrics.encircled): the swept path clear of the "
                          "solid target and of the arm itself, and the final grasping "
                          "segments block the target's sideways escape (blocked)"),
    "swept_clearance": ("float", "certified lower bound on the clearance over the whole swept "
                                 "path, start and motion between configurations included (m)"),
    "self_clearance": ("float", "smallest clearance between link tubes that share no joint "
                                "over the plan's configurations (m; < 0: self-contact)"),
    "opening": ("float", "narrowest opening (m) the target would pass to leave the final "
                         "grasping segments sideways (inf: they do not wind around it)"),
    "blocked": ("bool", "opening < 2 r_tar and the grasping segments alongside the target: "
                        "its sideways escape is blocked"),
    "axial_escape": ("bool", "the target can slide out of the final configuration along its "
                             "axis (one wrap never blocks it)"),
    "start_clearance": ("float", "clearance at the start configuration C0 (m; < 0: the start "
                                 "already overlaps the target, so no plan from it is "
                                 "collision-free)"),
    "exit_clearance": ("float", "smallest clearance after the plan first was clear of the "
                                "expanded target (m; inf: never clear; >= 0: never re-entered)"),
    "backtracks": ("int", "step halvings taken by step_control backtrack/slide"),
    "stalls": ("int", "planning steps in which no candidate step was accepted"),
    "step": ("int", "trajectory row k: the configuration after k eq. (35) updates"),
    "gap": ("float", "||P_A P_E|| at this configuration (m)"),
    "clearance": ("float", "link-to-target clearance at this configuration (m)"),
    "f_rot": ("float", "|F_rot| at this configuration (eq. 27)"),
    "f_attp": ("float", "|F_attp| at this configuration (eq. 30)"),
    "f_atto": ("float", "|F_atto| at this configuration (eq. 32)"),
    "f_rep": ("float", "sum_i |F_rep,i| at this configuration (eq. 33)"),
}
#: The column order of each table; ``"q"`` stands for ``q_columns(S)``.
RUN_LAYOUT = ("variant", "round", "seed", "label", "target_x", "target_y", "target_z",
              "axis_angle", "r_tar", "target_length", "rejected_draws", "success",
              "collision_free", "encircled", "status", "steps", "axis_error", "final_gap",
              "min_clearance", "swept_clearance", "self_clearance", "collided", "hit_limit",
              "max_dq", "enveloping_angle", "enclosed", "plane_offset", "opening", "blocked",
              "axial_escape", "start_clearance", "exit_clearance", "backtracks", "stalls", "q")
TRAJECTORY_LAYOUT = ("variant", "round", "step", "q", "status", "gap", "clearance", "f_rot",
                     "f_attp", "f_atto", "f_rep")


def q_columns(n_segments: int) -> list[str]:
    """``q_1x, q_1y, ..., q_Sx, q_Sy`` (the configuration columns, rad)."""
    return [f"q_{s}{ax}" for s in range(1, n_segments + 1) for ax in "xy"]


def _columns(layout: Sequence[str], n_segments: int) -> tuple[Column, ...]:
    out = []
    for name in layout:
        if name == "q":
            out += [Column(c, "float", "configuration (rad)") for c in q_columns(n_segments)]
        else:
            out.append(Column(name, *COLUMN_DOCS[name]))
    return tuple(out)


def run_columns(n_segments: int) -> tuple[Column, ...]:
    """Every column of ``runs.parquet``, in order (the configuration is the final one)."""
    return _columns(RUN_LAYOUT, n_segments)


def trajectory_columns(n_segments: int) -> tuple[Column, ...]:
    """Every column of ``trajectories.parquet``, in order."""
    return _columns(TRAJECTORY_LAYOUT, n_segments)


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
                 n_segments: int) -> pd.DataFrame:
    """The ``runs.parquet`` rows of one variant over the rounds of ``ts`` (``out``:
    numpy ``Outcome`` arrays of the same rounds). The outcome ``encircled`` is the
    planner's (``metrics.encircled``), copied, not decided again."""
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
        "success": success, "collision_free": success & ~np.asarray(out.collided, bool),
        "encircled": out.encircled,
        "status": [pl.STATUS_NAMES[int(s)] for s in out.status],
        "steps": out.steps, "axis_error": out.axis_error, "final_gap": out.final_gap,
        "min_clearance": out.min_clearance, "swept_clearance": swept, "self_clearance": self_c,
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
    for k in ("gap", "clearance", "f_rot", "f_attp", "f_atto", "f_rep"):
        values[k] = np.asarray(getattr(traj, k)[:end], np.float64)
    return _frame(trajectory_columns(n_segments), values, end)


def sort_runs(df: pd.DataFrame, names: list[str]) -> pd.DataFrame:
    """Rows in variant order (as configured), then by round (``runs.parquet``'s order)."""
    order = df["variant"].map({n: i for i, n in enumerate(names)})
    return (df.assign(_v=order).sort_values(["_v", "round"], kind="stable")
              .drop(columns="_v").reset_index(drop=True))


# ------------------------------------------------------------------------------ metadata


def _git() -> tuple[str | None, bool | None]:
    """(commit, dirty) of the repository holding this package, or (None, None)."""
    here = str(Path(__file__).resolve().parent)
    try:
        run = lambda *a: subprocess.run(  # noqa: E731
            ["git", "-C", here, *a], capture_output=True, text=True, timeout=10, check=True
        ).stdout.strip()
        return run("rev-parse", "HEAD"), bool(run("status", "--porcelain", "--untracked-files=no"))
    except (OSError, subprocess.SubprocessError):
        return None, None


def _version(package: str) -> str | None:
    try:
        return _pkg.version(package)
    except _pkg.PackageNotFoundError:
        return None


def describe(resolved: Resolved) -> dict:
    """The run's metadata: resolved config and variants, versions, backend, git state."""
    commit, dirty = _git()
    flags = os.environ.get("XLA_FLAGS") or None
    return {
        "config": resolved.config.model_dump(mode="python"),
        "config_hash": resolved.digest,
        "variants": [v.to_dict() for v in resolved.variants],
        "jaxcr_version": _version("jaxcr"),
        "jax_version": jax.__version__,
        "jaxlib_version": _version("jaxlib"),
        "backend": jax.default_backend(),
        "device_count": jax.device_count(),
        "xla_flags": flags,
        "cpu_fma_disabled": runtime.fma_disabled(),
        "dtype": resolved.precision,
        "seed": resolved.config.seed,
        "git_commit": commit,
        "git_dirty": dirty,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    }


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


# ------------------------------------------------------------------------------ summary


def _rate(row: dict, key: str, flags: np.ndarray) -> None:
    """``row[key]`` = the rate of ``flags`` with its Wilson interval ``_lo``/``_hi``."""
    lo, hi = metrics.wilson_interval(int(flags.sum()), int(flags.size))
    row.update({key: metrics.success_rate(flags), f"{key}_lo": lo, f"{key}_hi": hi})


def summarize(runs: pd.DataFrame, names: Sequence[str],
              paper: dict[str, PaperRef] | None = None) -> pd.DataFrame:
    """Per variant (in ``names`` order): the aggregates of eq. (37)-(39) with 95 %
    intervals, beside the paper's numbers (NaN where absent).

    Columns: ``variant, rounds, successes``; ``success_rate``, ``collision_free_rate``,
    ``enclosed_success_rate``, ``encircled_rate`` each with Wilson ``_lo``/``_hi``;
    ``axis_error`` and ``steps`` (means over successful rounds) each with ``_ci``
    (``1.96 s / sqrt(n)``); ``min_clearance`` (mean over all rounds, m);
    ``paper_success_rate``, ``paper_axis_error``, ``paper_steps``. Ours, for what the
    headline hides, each with ``_lo``/``_hi``: ``gap_test_rate`` (the paper's test
    ``final_gap < 2 r_tar`` at the end, whatever stopped the plan),
    ``start_collision_rate`` (the start itself overlaps the target: no plan from it can
    be collision-free), ``encircled_clear_start_rate`` (encircled among the rounds
    whose start is clear), ``axial_escape_rate`` (among the encircled rounds: the
    target can slide out along its axis); ``rejected_draws`` (mean target draws
    rejected per round, ``scenario.invalid_starts: resample``) and ``max_step`` (the
    largest single-step ``max |delta q|`` of any round, rad).
    """
    paper = paper or {}
    nan = lambda x: float("nan") if x is None else float(x)  # noqa: E731
    rows = []
    for name in names:
        d = runs[runs["variant"] == name]
        n = len(d)
        ok = d["success"].to_numpy(bool)
        enc = d["encircled"].to_numpy(bool)
        clear = d["start_clearance"].to_numpy(float) >= 0
        row: dict[str, Any] = {"variant": name, "rounds": n, "successes": int(ok.sum())}
        for key, flags in {
            "success_rate": ok, "collision_free_rate": d["collision_free"].to_numpy(bool),
            "enclosed_success_rate": ok & d["enclosed"].to_numpy(bool),
            "encircled_rate": enc,
            "gap_test_rate": d["final_gap"].to_numpy(float) < 2 * d["r_tar"].to_numpy(float),
            "start_collision_rate": ~clear, "encircled_clear_start_rate": enc[clear],
            "axial_escape_rate": d["axial_escape"].to_numpy(bool)[enc],
        }.items():
            _rate(row, key, flags)
        row.update({"rejected_draws": float(d["rejected_draws"].mean()) if n else float("nan"),
                    "max_step": float(d["max_dq"].max()) if n else float("nan")})
        for key in ("axis_error", "steps"):
            values = d[key].to_numpy(float)
            _, half, _ = metrics.mean_interval(values[ok])
            row.update({key: metrics.mean_over_successes(values, ok), f"{key}_ci": half})
        row["min_clearance"] = float(d["min_clearance"].mean()) if n else float("nan")
        ref = paper.get(name, PaperRef())
        row.update({"paper_success_rate": nan(ref.success_rate),
                    "paper_axis_error": nan(ref.axis_error), "paper_steps": nan(ref.steps)})
        rows.append(row)
    return pd.DataFrame(rows)


def _fmt(x: float, spec: str) -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def markdown_cell(text: Any) -> str:
    """``text`` as one Markdown table cell: ``|`` and ``\\`` escaped, line breaks as spaces."""
    text = " ".join(str(text).split())
    return text.replace("\\", "\\\\").replace("|", "\\|")


def summary_markdown(summary: pd.DataFrame, note: str = "") -> str:
    """Markdown table, ours and the paper's side by side (variant names escaped,
    ``markdown_cell``); ``note`` (e.g. why the paper's values are not shown) follows it."""
    head = ("| variant | rounds | success (ours) | success (paper) | axis error (ours) | "
            "axis error (paper) | steps (ours) | steps (paper) | collision-free | "
            "enclosed success | encircled | mean min clearance (m) |")
    lines = [head, "|" + "---|" * 12]
    for r in summary.itertuples(index=False):
        lines.append(
            f"| {markdown_cell(r.variant)} | {r.rounds} | {_fmt(r.success_rate, '.1%')} | "
            f"{_fmt(r.paper_success_rate, '.1%')} | {_fmt(r.axis_error, '.5f')} | "
            f"{_fmt(r.paper_axis_error, '.5f')} | {_fmt(r.steps, '.2f')} | "
            f"{_fmt(r.paper_steps, '.2f')} | {_fmt(r.collision_free_rate, '.1%')} | "
            f"{_fmt(r.enclosed_success_rate, '.1%')} | {_fmt(r.encircled_rate, '.1%')} | "
            f"{_fmt(r.min_clearance, '.4f')} |"
        )
    if note:
        lines += ["", " ".join(note.split())]
    return "\n".join(lines) + "\n"


def paper_note(config: Config, robot: Robot) -> str:
    """Why the config's paper values are not shown (``config.paper_applies``), or ``""``."""
    if not config.paper:
        return ""
    applies, why = paper_applies(config, robot)
    return "" if applies else f"Paper values not shown: this is not the paper's Table 3 ({why})."


# ------------------------------------------------------------------------------ the reader


def _rebuild(cls: type, data: Any, where: str):
    """``cls(**data)`` with every field present and no other; ``ResultsError`` naming
    ``where`` and the field otherwise (lists become tuples)."""
    if not isinstance(data, dict):
        raise ResultsError(f"{where}: expected a mapping of {cls.__name__}'s fields, "
                           f"got {type(data).__name__}")
    names = [f.name for f in dataclasses.fields(cls)]
    missing = [k for k in names if k not in data]
    extra = [k for k in data if k not in names]
    if missing or extra:
        what = (f"missing field {missing[0]!r}" if missing else f"unknown field {extra[0]!r}")
        raise ResultsError(f"{where}: {what} (written by another jaxcr version?)")
    kwargs = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as exc:
        raise ResultsError(f"{where}: {exc}") from None


def _c0_of(config: Config | None, index: int) -> tuple[float, ...] | None:
    """A variant's start configuration from the config (the resolution rule of
    ``config``): its own ``c0``, else the top-level one, else the scenario kind's."""
    if config is None or index >= len(config.variants):
        return None
    own = config.variants[index].c0
    c0 = own if own is not None else config.c0
    return tuple(c0) if c0 is not None else scenarios.default_c0(config.scenario.kind)


def variants_from_metadata(meta: dict, where: str = "metadata",
                           config: Config | None = None) -> dict[str, ResolvedVariant]:
    """Every variant's ``ResolvedVariant`` (config order) rebuilt from the metadata.

    A variant's ``c0`` is read from its entry; folders written before variants had their
    own C0 have none there, and then it is rebuilt from ``config`` (the run's config) by
    the rule the run used -- a ``ResultsError`` if neither has it."""
    entries = meta.get("variants")
    if not isinstance(entries, list) or not entries:
        raise ResultsError(f"{where}: no 'variants' list (not written by jaxcr.experiment?)")
    out: dict[str, ResolvedVariant] = {}
    for i, v in enumerate(entries):
        here = f"{where}: variants.{i}"
        if not isinstance(v, dict) or not isinstance(v.get("name"), str):
            raise ResultsError(f"{here}: expected a mapping with a 'name'")
        c0 = v.get("c0", _c0_of(config, i))
        if not isinstance(c0, (list, tuple)) or not all(isinstance(q, (int, float)) for q in c0):
            raise ResultsError(f"{here}: no 'c0' list of joint angles")
        out[v["name"]] = ResolvedVariant(
            v["name"], _rebuild(Robot, v.get("robot"), f"{here}.robot"),
            _rebuild(Options, v.get("options"), f"{here}.options"),
            _rebuild(Params, v.get("params"), f"{here}.params"),
            tuple(float(q) for q in c0))
    return out


def config_from_metadata(meta: dict, where: str = "metadata") -> Config:
    """The run's ``Config`` re-validated from the metadata (``ResultsError`` if invalid)."""
    data = meta.get("config")
    if not isinstance(data, dict):
        raise ResultsError(f"{where}: no 'config' mapping (not written by jaxcr.experiment?)")
    try:
        return Config.model_validate(data)
    except ValidationError as exc:
        raise ResultsError(f"{where}: config: {pydantic_message(Config, exc.errors()[0])}") from None


@dataclasses.dataclass(frozen=True)
class Results:
    """A result folder, read strictly (``load``).

    Attributes:
      folder: the folder.
      runs: ``runs.parquet``; trajectories: ``trajectories.parquet`` or ``None``.
      metadata: the ``jaxcr`` metadata of ``runs.parquet``.
      config: the run's config, re-validated from the metadata.
      variants: name -> ``ResolvedVariant`` rebuilt from the metadata, config order.
    """

    folder: Path
    runs: pd.DataFrame
    trajectories: pd.DataFrame | None
    metadata: dict
    config: Config
    variants: dict[str, ResolvedVariant]

    @property
    def names(self) -> list[str]:
        """Variant names in config order."""
        return list(self.variants)

    @property
    def robot(self) -> Robot:
        """The first variant's robot (every variant of a run shares it)."""
        return next(iter(self.variants.values())).robot

    @property
    def c0(self) -> tuple[float, ...]:
        """The first variant's start configuration (rad); ``variants[name].c0`` per variant."""
        return next(iter(self.variants.values())).c0

    @property
    def paper(self) -> dict[str, PaperRef]:
        """The paper values shown beside ours (``config.paper_applies``): the config's
        when the run planned the paper's Table 3 scenario, else none."""
        return self.config.paper if paper_applies(self.config, self.robot)[0] else {}

    def summary(self) -> pd.DataFrame:
        """``summarize`` of the rows, with the paper values where they apply (``paper``)."""
        return summarize(self.runs, self.names, self.paper)

    def target(self, row) -> Target:
        """The ``Target`` of one ``runs.parquet`` row (axis ``Rz(axis_angle) e_y``, as the
        scenario gave it; the planner's sign option is applied when planning)."""
        return Target(
            centre=np.array([row["target_x"], row["target_y"], row["target_z"]], np.float64),
            axis=scenarios.axis_from_angle(float(row["axis_angle"])),
            radius=np.asarray(float(row["r_tar"])),
            length=np.asarray(float(self.config.scenario.target_length)),
        )


def _read_table(path: Path, columns: Sequence[Column]) -> pd.DataFrame:
    try:
        df = pd.read_parquet(path)
    except Exception as exc:  # noqa: BLE001 (pyarrow raises several types)
        raise ResultsError(f"{path}: cannot read ({type(exc).__name__}: "
                           f"{' '.join(str(exc).split())[:200]})") from None
    missing = [c.name for c in columns if c.name not in df.columns]
    if missing:
        raise ResultsError(f"{path}: missing column {missing[0]!r} "
                           "(written by another jaxcr version?)")
    return df


def check_folder(folder: str | Path) -> Path:
    """The folder's ``runs.parquet`` path; ``ResultsError`` if it cannot be there."""
    res = Path(folder)
    if not res.exists():
        raise ResultsError(f"RESULTS_DIR: {res} does not exist")
    if not res.is_dir():
        raise ResultsError(f"RESULTS_DIR: {res} is not a directory")
    runs_path = res / RUNS
    if not runs_path.is_file():
        raise ResultsError(f"RESULTS_DIR: {res} has no {RUNS} (not a jaxcr.experiment "
                           "result folder?)")
    return runs_path


def load(folder: str | Path) -> Results:
    """Read a result folder written by ``jaxcr.experiment``; ``ResultsError`` (one line)
    if anything the contract promises is missing or unreadable."""
    runs_path = check_folder(folder)
    meta = read_metadata(runs_path)
    config = config_from_metadata(meta, str(runs_path))
    variants = variants_from_metadata(meta, str(runs_path), config)
    n_segments = next(iter(variants.values())).robot.n_segments
    runs = _read_table(runs_path, run_columns(n_segments))
    if runs.empty:
        raise ResultsError(f"{runs_path}: no rows")
    unknown = sorted(set(runs["variant"].astype(str)) - set(variants))
    if unknown:
        raise ResultsError(f"{runs_path}: rows of variant {unknown[0]!r} that the metadata "
                           "does not describe")
    traj_path = Path(folder) / TRAJECTORIES
    traj = (_read_table(traj_path, trajectory_columns(n_segments))
            if traj_path.is_file() else None)
    return Results(Path(folder), runs, traj, meta, config, variants)
