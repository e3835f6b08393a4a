"""One recorded plan, step by step, as a table for other tools: CSV or JSON.

``table(robot, trajectory)`` is the builder: one row per recorded step of one plan (the
rows of ``trajectories.parquet`` for one variant and round, or ``jaxcr.rollout``'s for
one lane), with

* ``step``, ``time`` (s), ``status`` and the configuration ``q_1x .. q_Sy`` (rad);
* the backbone's key points, base to tip, in the arm's base frame (m): every Hooke joint
  centre ``joint_<s>_<i>_{x,y,z}`` (segment s, joint i) and every segment end
  ``seg_<s>_end_{x,y,z}`` (``P_{s,end}``): the ends of the rigid links (the backbone
  starts at the base origin, 0 0 0);
* the end pose ``0T_end`` (eq. 3): ``end_{x,y,z}`` (= the last segment's end, m) and its
  rotation as a unit quaternion ``end_q{w,x,y,z}`` (w >= 0) and as the matrix
  ``end_r<row><col>``;
* the driving-cable lengths ``cable_<s>_<k>`` (m; eq. 4-6, ``kinematics.cable_lengths``;
  every joint of a segment has the same three);
* where the trajectory has them, the target's centre and axis at the row's time
  (``target_*``, ``axis_*``) and the base's pose in the inertial frame (``base_*``:
  with a free base this places the base frame of the points above).

Every geometric column is computed here from ``q`` by ``jaxcr.kinematics`` (float64),
not read back. ``write`` puts the table in a CSV file (one header line, every float
written to round-trip) or a JSON object ``{"format", "variant", "round", "status",
"steps", "robot", "units", "frame", "target", "points", "columns", "rows": [{column:
value}, ...]}`` (``document``). ``Plans.export`` (the API) and ``jaxcr export RESULTS
--round N [--variant NAME] --out FILE`` (``main``; ``python -m jaxcr.export``) call them.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import io
import json
import math
import sys
from pathlib import Path
from typing import Any, Mapping

import jax
import jax.numpy as jnp
import numpy as np
import pandas as pd

from jaxcr import cli, kinematics, results, runtime, servicer, storage
from jaxcr.errors import ConfigError, UserError, suggest
from jaxcr.robot import Robot

#: The JSON document's ``format`` (its layout's version).
FORMAT = "jaxcr.export/1"
FORMATS = ("csv", "json")
UNITS = {"length": "m", "angle": "rad", "time": "s",
         "quaternion": "unit, scalar first (w, x, y, z), w >= 0"}
FRAME = ("the arm's base frame (the paper's {1,0}: the robot points along +z at q = 0); "
         "base_* place it in the inertial frame (a free base moves it)")
#: Trajectory columns copied as they are, where present (after the computed ones).
PASSED = ("target_x", "target_y", "target_z", "axis_x", "axis_y", "axis_z",
          "base_x", "base_y", "base_z", "base_qw", "base_qx", "base_qy", "base_qz")


def point_names(robot: Robot) -> list[str]:
    """The backbone points of a row, base to tip: ``joint_<s>_<i>`` then ``seg_<s>_end``
    for every segment ``s`` (joints ``i = 1 .. J``)."""
    names = []
    for s in range(1, robot.n_segments + 1):
        names += [f"joint_{s}_{i}" for i in range(1, robot.joints_per_segment + 1)]
        names.append(f"seg_{s}_end")
    return names


def quaternion(rot: np.ndarray) -> np.ndarray:
    """``(..., 3, 3)`` rotation matrices -> ``(..., 4)`` unit quaternions ``(w, x, y, z)``
    with ``w >= 0``, in float64: ``servicer.quaternion`` (Shepperd's method, the base
    attitude's quaternion in ``trajectories.parquet``), so both use one convention."""
    with runtime.scope("float64"):
        return np.asarray(servicer.quaternion(jnp.asarray(rot, jnp.float64)), np.float64)


@functools.lru_cache(maxsize=16)
def _compiled(robot: Robot):
    """One compiled program per robot: joint centres, segment ends and cable lengths of a
    batch of configurations (``kinematics.forward``, ``cable_lengths``)."""
    def geometry(q):
        kin = kinematics.forward(robot, q)
        return kin.joints, kin.segment_ends, kinematics.cable_lengths(robot, q)

    return jax.jit(geometry)


def _geometry(robot: Robot, q: np.ndarray) -> tuple[np.ndarray, ...]:
    """``_compiled`` in float64 on ``q`` padded to a power of two rows (at least 64), so a
    few shapes serve every plan length."""
    n = len(q)
    size = max(64, 1 << max(n - 1, 0).bit_length())
    padded = np.zeros((size, q.shape[1]))
    padded[:n] = q
    with runtime.scope("float64"):
        out = _compiled(robot)(padded)
        return tuple(np.asarray(a, np.float64)[:n] for a in out)


def table(robot: Robot, trajectory: pd.DataFrame) -> pd.DataFrame:
    """One row per step of one plan's ``trajectory`` (rows of ``trajectories.parquet``
    for one variant and round, in step order): the columns of the module docstring."""
    q_cols = results.q_columns(robot.n_segments)
    missing = [c for c in ("step", *q_cols) if c not in trajectory.columns]
    if missing:
        raise ValueError(f"trajectory: expected a column {missing[0]!r} (rows of "
                         f"trajectories.parquet for a robot of {robot.n_segments} segments)")
    traj = trajectory.sort_values("step", kind="stable").reset_index(drop=True)
    q = traj[q_cols].to_numpy(np.float64)
    n, s, j = len(traj), robot.n_segments, robot.joints_per_segment
    joints, ends, cables = _geometry(robot, q)  # (T, S J, 3), (T, S, 4, 4), (T, S J, 3)
    points = np.concatenate([joints.reshape(n, s, j, 3), ends[:, :, None, :3, 3]], axis=2)
    points = points.reshape(n, s * (j + 1), 3)
    end = ends[:, -1]
    cols: dict[str, Any] = {"step": traj["step"].to_numpy(np.int64)}
    for name in ("time", "status"):
        if name in traj.columns:
            cols[name] = traj[name].to_numpy()
    cols.update({c: q[:, k] for k, c in enumerate(q_cols)})
    for k, name in enumerate(point_names(robot)):
        cols.update({f"{name}_{a}": points[:, k, m] for m, a in enumerate("xyz")})
    cols.update({f"end_{a}": end[:, m, 3] for m, a in enumerate("xyz")})
    quat = quaternion(end[:, :3, :3])
    cols.update({f"end_q{a}": quat[:, m] for m, a in enumerate("wxyz")})
    cols.update({f"end_r{r + 1}{c + 1}": end[:, r, c] for r in range(3) for c in range(3)})
    per_segment = cables[:, ::j, :].reshape(n, 3 * s)
    cols.update({c: per_segment[:, k]
                 for k, c in enumerate(results.cable_columns(robot.n_segments))})
    cols.update({c: traj[c].to_numpy(np.float64) for c in PASSED if c in traj.columns})
    return pd.DataFrame(cols)


def target_info(run: Mapping[str, Any], trajectory: pd.DataFrame | None = None) -> dict:
    """The round's target for the JSON metadata, from its ``runs.parquet`` row (``run``:
    centre at t = 0, ``axis_angle``, ``r_tar``, ``target_length``, its motion) and the
    trajectory's first row (the axis at t = 0)."""
    info: dict[str, Any] = {}
    if all(f"target_{a}" in run for a in "xyz"):
        info["centre"] = [float(run[f"target_{a}"]) for a in "xyz"]
    if trajectory is not None and len(trajectory) and all(f"axis_{a}" in trajectory
                                                          for a in "xyz"):
        first = trajectory.sort_values("step").iloc[0]
        info["axis"] = [float(first[f"axis_{a}"]) for a in "xyz"]
    for key, name in (("axis_angle", "axis_angle"), ("r_tar", "radius"),
                      ("target_length", "length"), ("label", "label"),
                      ("tumble_rate", "tumble_rate"), ("drift_speed", "drift_speed")):
        if key in run:
            value = run[key]
            info[name] = value if isinstance(value, str) else float(value)
    return info


def document(robot: Robot, rows: pd.DataFrame, *, variant: str, round_: int,
             target: dict, status: str | None = None) -> dict:
    """The JSON export: the plan's metadata (robot, units, frame, the round's target) and
    ``rows`` (``table``) as a list of ``{column: value}`` objects (NaN/inf as null)."""
    def native(v):
        if isinstance(v, (np.generic,)):
            v = v.item()
        return None if isinstance(v, float) and not math.isfinite(v) else v

    records = [{k: native(v) for k, v in r.items()} for r in rows.to_dict(orient="records")]
    return {
        "format": FORMAT, "variant": variant, "round": int(round_),
        "status": status if status is not None else (str(rows["status"].iloc[-1])
                                                     if "status" in rows else None),
        "steps": int(rows["step"].iloc[-1]) if len(rows) else 0,
        "robot": {k: (list(v) if isinstance(v, tuple) else v)
                  for k, v in dataclasses.asdict(robot).items()},
        "units": UNITS, "frame": FRAME, "target": {k: native(v) for k, v in target.items()},
        "points": point_names(robot), "columns": list(rows.columns), "rows": records,
    }


def file_format(path: str | Path, format: str | None = None, what: str = "--out") -> str:
    """``csv`` or ``json``: ``format`` if given, else from the file's suffix
    (``ConfigError`` naming ``what``, the path's argument, or ``format`` otherwise)."""
    if format is not None:
        if format not in FORMATS:
            raise ConfigError("format", f"expected 'csv' or 'json', got {format!r}")
        return format
    suffix = Path(path).suffix.lower().lstrip(".")
    if suffix not in FORMATS:
        raise ConfigError(what, f"expected a .csv or .json file (or a format: csv, json), "
                                f"got {str(path)!r}")
    return suffix


def write(path: str | Path, rows: pd.DataFrame, meta: dict, format: str | None = None) -> Path:
    """Write ``rows`` (``table``) to ``path`` atomically: CSV (the rows only) or JSON
    (``meta``, a ``document``, whose rows they are); returns the path."""
    kind = file_format(path, format)
    if kind == "csv":
        buf = io.StringIO()
        rows.to_csv(buf, index=False)
        text = buf.getvalue()
    else:  # the metadata indented, one line per row
        head = {k: v for k, v in meta.items() if k != "rows"}
        lines = [json.dumps(r, allow_nan=False) for r in meta.get("rows", [])]
        text = (json.dumps(head, indent=1, allow_nan=False)[:-2] + ',\n "rows": [\n  '
                + ",\n  ".join(lines) + "\n ]\n}\n")
    storage.atomic_write_text(path, text)
    return Path(path)


# ------------------------------------------------------------------------------ a result folder


def from_results(res: results.Results, round_: int, variant: str | None = None
                 ) -> tuple[pd.DataFrame, dict]:
    """``(table, document)`` of one recorded plan of a result folder: round ``round_`` of
    ``variant`` (default: the first variant, in config order, recorded for that round).
    ``ConfigError`` naming ``--round`` / ``--variant`` for a plan that was not recorded."""
    traj = res.trajectories
    if traj is None:
        raise results.ResultsError(f"RESULTS: {res.folder} has no {results.TRAJECTORIES} "
                                   "(the config's trajectories.rounds was empty)")
    recorded = sorted({int(r) for r in traj["round"]})
    if variant is not None and variant not in res.variants:
        raise ConfigError("--variant", f"unknown variant {variant!r}"
                                       f"{suggest(variant, res.names)}")
    if round_ not in recorded:
        raise ConfigError("--round", f"round {round_} was not recorded; recorded rounds: "
                                     f"{_listing(recorded)}")
    here = traj[traj["round"] == round_]
    names = [n for n in res.names if n in set(here["variant"])]
    if variant is None:
        variant = names[0]
    elif variant not in names:
        raise ConfigError("--variant", f"variant {variant!r} has no recorded round {round_}; "
                                       f"recorded there: {', '.join(names)}")
    steps = here[here["variant"] == variant]
    robot = res.variants[variant].robot
    rows = table(robot, steps)
    run = res.runs[(res.runs["variant"] == variant) & (res.runs["round"] == round_)]
    run_row = run.iloc[0].to_dict() if len(run) else {}
    status = str(run_row["status"]) if "status" in run_row else None
    meta = document(robot, rows, variant=variant, round_=round_,
                    target=target_info(run_row, steps), status=status)
    return rows, meta


def _listing(values: list[int], most: int = 12) -> str:
    shown = ", ".join(map(str, values[:most]))
    return shown + (f", ... ({len(values)} in all)" if len(values) > most else "")


def _parser(prog: str) -> argparse.ArgumentParser:
    p = cli.Parser(prog=prog, description="Export one recorded plan of a result folder, step "
                   "by step, as CSV or JSON: the configuration, the backbone's joint centres "
                   "and segment ends, the end pose (position, quaternion, rotation matrix) "
                   "and the driving-cable lengths (eq. 4-6), all computed from q by the "
                   "kinematics.", epilog=cli.epilog(
                       cli.wrap("The plans recorded are the config's trajectories.rounds "
                                "(every variant unless trajectories.variants names some): "
                                "trajectories.parquet. JSON adds the robot, the units, the "
                                "frame and the round's target to the rows."),
                       cli.examples(
                           (f"{prog} results/smoke --round 0 --out plan.csv",
                            "the first variant's plan of round 0"),
                           (f"{prog} results/smoke --round 1 --variant without_posture "
                            "--out p.json", "another variant, as JSON")),
                       cli.wrap("exit status: 0 written; 2 a folder without "
                                "trajectories.parquet, a round or variant not recorded, an "
                                "output that cannot be written.")))
    p.add_argument("results_dir", metavar="RESULTS", help="result folder (jaxcr run)")
    p.add_argument("--round", type=int, required=True, metavar="N",
                   help="the round (a recorded one: trajectories.rounds)")
    p.add_argument("--variant", metavar="NAME",
                   help="the variant (default: the first one recorded for that round)")
    p.add_argument("--out", required=True, metavar="FILE",
                   help="output file, .csv or .json")
    p.add_argument("--format", choices=FORMATS, help="csv or json (default: from --out)")
    return p


def main(argv: list[str] | None = None, prog: str = "python -m jaxcr.export") -> int:
    """``jaxcr export``: one plan to CSV or JSON; returns the exit status."""
    args = _parser(prog).parse_args(argv)
    try:
        kind = file_format(args.out, args.format)
        res = results.load(args.results_dir)
        runtime.configure("float64")  # and the compilation cache, as the figures do
        rows, meta = from_results(res, args.round, args.variant)
        write(args.out, rows, meta, kind)
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"error: --out: cannot write {args.out}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    print(f"{args.out}: {meta['variant']}, round {meta['round']}: {len(rows)} rows "
          f"(steps 0 .. {meta['steps']}, {meta['status']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
