"""The strict reader of a result folder: ``load(folder) -> Results``.

It rebuilds every variant's ``Robot``, ``Options`` and ``Params`` and the config from the
metadata, or fails with a one-line ``ResultsError`` naming what is missing -- it never
substitutes defaults (a hovering ``world`` and the ``config.LATER_DEFAULTS`` are written
by being left out, ``ResolvedVariant.to_dict``).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd
from pydantic import ValidationError

from jaxcr import scenarios
from jaxcr.config import (LATER_DEFAULTS, Config, PaperRef, ResolvedVariant, World,
                          paper_values, variant_c0)
from jaxcr.errors import ResultsError, pydantic_message
from jaxcr.params import Options, Params
from jaxcr.results import summary
from jaxcr.results.schema import (RUNS, TRAJECTORIES, Column, read_metadata, run_columns,
                                  trajectory_columns)
from jaxcr.robot import Robot
from jaxcr.target import Target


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
        c0 = v.get("c0")
        if c0 is None and config is not None and i < len(config.variants):
            c0 = variant_c0(config, i)  # written before variants had their own C0
        if not isinstance(c0, (list, tuple)) or not all(isinstance(q, (int, float)) for q in c0):
            raise ResultsError(f"{here}: no 'c0' list of joint angles")
        parts = {k: v.get(k) for k in ("options", "params")}
        for part in ("options", "params"):  # ResolvedVariant.to_dict leaves them out
            if isinstance(parts[part], dict):
                parts[part] = {**LATER_DEFAULTS[part], **parts[part]}
        try:  # a hovering world is left out too
            world = World.model_validate(v.get("world", {}))
        except ValidationError as exc:
            raise ResultsError(f"{here}.world: {pydantic_message(World, exc.errors()[0])}") from None
        out[v["name"]] = ResolvedVariant(
            v["name"], _rebuild(Robot, v.get("robot"), f"{here}.robot"),
            _rebuild(Options, parts["options"], f"{here}.options"),
            _rebuild(Params, parts["params"], f"{here}.params"),
            tuple(float(q) for q in c0), world)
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
        """The paper values shown beside ours (``config.paper_values``)."""
        return paper_values(self.config, self.robot)

    def summary(self) -> pd.DataFrame:
        """``summarize`` of the rows, with the paper values where they apply (``paper``)."""
        return summary.summarize(self.runs, self.names, self.paper)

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
