"""The Python API: plan targets given as plain numbers, record trajectories, run
configs, load result folders. ``import jaxcr`` exposes these functions at the top.

```python
import jaxcr

p = jaxcr.plan(centre=(0.30, 0.05, 0.35), axis_angle=0.8)       # r_tar 0.12, enveloping
p.runs.loc[0, ["status", "steps", "axis_error", "collision_free"]]
r = jaxcr.rollout(centre=(0.30, 0.05, 0.35), axis_angle=0.8)
r.trajectories                        # one row per step: row k = after k updates of eq. (35)
fig = r.figure()                      # Figures 12-15 for lane 0
res = jaxcr.run("configs/smoke.yaml", out="results/smoke")       # as the CLI
res = jaxcr.load("results/smoke")     # a result folder, read strictly
```

Conventions (the same as the experiment CLI's, so the numbers agree):

* SI units: positions in m, angles in rad. A target is a cylinder of radius ``r_tar``
  and length ``target_length`` around ``centre``; its axis is ``axis`` or
  ``Rz(axis_angle) e_y`` (the y axis turned about z, as Table 3 gives it).
* Everything runs in float64 by default (``precision``), inside ``runtime.scope``: the
  caller's JAX settings are left as they were. CPU code is compiled without FMA as the
  CLI does, if JAX had not started before the first call (``runtime.scope``).
* ``n_grasp`` is not an option: eq. (23) gives it from ``r_tar`` (``grasping.n_grasp``);
  a radius that leaves no delivery segment, or lies outside
  ``grasping.r_tar_range``, is refused.
* Inputs broadcast: ``centre`` ``(3,)`` or ``(N, 3)``, ``axis_angle`` scalar or
  ``(N,)``, ``axis`` ``(3,)`` or ``(N, 3)``, and every ``params`` value a scalar or an
  ``(N,)`` array (a parameter sweep in one batch: one compiled program). The result has
  one row per lane ``0 .. N-1``.
* Bad input raises ``errors.ConfigError`` (a ``ValueError``) whose text is one line
  naming the argument, as the CLI's errors do; so does a step length whose first update
  would move a joint beyond its whole range (``preflight``).
* A call that compiles says so in a line on stderr (``engine.compile_notice``, ``quiet``).
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from jaxcr import config as cfg
from jaxcr import engine, preflight, results, runner, runtime, scenarios
from jaxcr import planner as pl
from jaxcr.errors import ConfigError, show
from jaxcr.params import Options, Params
from jaxcr.robot import Robot
from jaxcr.target import Target

__all__ = ["Plans", "plan", "rollout", "run", "load"]


@dataclasses.dataclass(frozen=True)
class Plans:
    """What ``plan`` and ``rollout`` return: one lane per planned target.

    Attributes:
      runs: one row per lane, with the columns of ``runs.parquet``
        (``results.run_columns``, documented in ``results.COLUMN_DOCS``): ``round`` is
        the lane index ``0 .. N-1``, ``variant`` the ``name`` given, ``status`` a name
        (``"success"``, ``"step_limit"`` or ``"non_finite"``), ``steps`` the number of
        eq. (35) updates, ``q_1x .. q_Sy`` the final configuration (rad; ``S =
        robot.n_segments``, 4 for the paper's robot).
        ``axis_angle`` is NaN for an ``axis`` that is not horizontal.
      trajectories: ``rollout`` only (else ``None``): the columns of
        ``trajectories.parquet`` (``results.trajectory_columns``), one row per lane and
        step. Row ``step = k`` is the configuration after ``k`` updates, ``k = 0 ..
        steps``: the first row is the start ``c0``, the last is the final configuration
        of ``runs`` with the lane's final status (``running`` before it).
      robot: the ``Robot``. options: the ``Options`` (``n_grasp`` from ``r_tar``).
      params: the ``Params``, every leaf an ``(N,)`` array (broadcast).
      c0: ``(2S,)`` the start configuration (rad).
      targets: the ``Target`` of every lane (leaves with leading axis ``N``).
      precision: ``"float64"`` or ``"float32"``.
    """

    runs: pd.DataFrame
    trajectories: pd.DataFrame | None
    robot: Robot
    options: Options
    params: Params
    c0: tuple[float, ...]
    targets: Target
    precision: str

    def __len__(self) -> int:
        return len(self.runs)

    def target(self, lane: int = 0) -> Target:
        """The ``Target`` of one lane (numpy leaves)."""
        return Target(*(np.asarray(a)[lane] for a in
                        (self.targets.centre, self.targets.axis, self.targets.radius,
                         self.targets.length)))

    def trajectory(self, lane: int = 0) -> pd.DataFrame:
        """The ``trajectories`` rows of one lane (``rollout`` results only)."""
        if self.trajectories is None:
            raise ValueError("trajectory: this result has no trajectories; use jaxcr.rollout")
        return self.trajectories[self.trajectories["round"] == lane].reset_index(drop=True)

    def figure(self, lane: int = 0, **kwargs):
        """Figures 12-15 of one lane (``figures.fig_motion``: motion, joint angles, final
        configuration); ``rollout`` results only. Returns a matplotlib ``Figure``."""
        from jaxcr import figures  # matplotlib only when a figure is asked for

        row = self.runs.iloc[lane]
        kwargs.setdefault("title", f"{row['variant']}, lane {lane}: {row['status']}")
        return figures.fig_motion(self.robot, self.trajectory(lane), self.target(lane),
                                  options=self.options, **kwargs)

    def export(self, path: str | Path, lane: int = 0, format: str | None = None) -> Path:
        """Write one lane's plan step by step to ``path`` (``rollout`` results only): CSV,
        or JSON with the robot, units and target (``format``: ``"csv"`` / ``"json"``,
        default from the suffix). One row per step: ``step``, ``time``, ``q``, the
        backbone's joint centres and segment ends, the end pose (position, quaternion,
        rotation matrix), the cable lengths of eq. (4)-(6) (``jaxcr.export``). Returns
        the path."""
        from jaxcr import export

        if not 0 <= lane < len(self.runs):
            raise ConfigError("lane", f"expected 0 .. {len(self.runs) - 1}, got {lane}")
        kind = export.file_format(path, format, what="path")
        steps, run = self.trajectory(lane), self.runs.iloc[lane].to_dict()
        target = {**export.target_info(run, steps),
                  "axis": np.asarray(self.target(lane).axis, np.float64).tolist()}
        rows = export.table(self.robot, steps)
        meta = export.document(self.robot, rows, variant=str(run["variant"]), round_=lane,
                               target=target, status=str(run["status"]))
        return export.write(path, rows, meta, kind)


# ------------------------------------------------------------------------------ inputs


def _lanes(name: str, value: Any, item: int) -> np.ndarray:
    """``value`` as float64 with ``item`` trailing numbers (0: a scalar) per lane; its
    batch shape must be ``()`` or ``(N,)``."""
    arr = np.asarray(value, dtype=np.float64) if value is not None else None
    if arr is None:
        raise ConfigError(name, "expected a value, got None")
    batch = arr.shape[:-1] if item else arr.shape
    if (item and arr.shape[-1:] != (item,)) or len(batch) > 1:
        want = f"shape ({item},) or (N, {item})" if item else "a scalar or shape (N,)"
        raise ConfigError(name, f"expected {want}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(name, f"expected finite numbers, got {show(arr.tolist())}")
    return arr


def _count(shapes: dict[str, tuple[int, ...]]) -> int:
    """The lane count N that every batch shape ``()`` / ``(1,)`` / ``(N,)`` agrees on."""
    sizes = {k: s[0] for k, s in shapes.items() if s and s[0] != 1}
    n = max(sizes.values(), default=1)
    for k, m in sizes.items():
        if m != n:
            other = next(j for j, x in sizes.items() if x == n)
            raise ConfigError(k, f"expected {n} lanes as {other} has (or one), got {m}")
    return n


def _target_arrays(centre, axis_angle, axis, lanes: dict[str, tuple[int, ...]] | None = None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(centre (N,3), axis (N,3) unit, axis_angle (N,))`` broadcast to one lane count N
    (agreed with the batch shapes ``lanes`` of the other per-lane arguments)."""
    lanes = dict(lanes or {})
    if (axis_angle is None) == (axis is None):
        raise ConfigError("axis_angle", "expected exactly one of axis_angle or axis, got "
                          + ("both" if axis is not None else "neither"))
    c = _lanes("centre", centre, 3)
    if axis is not None:
        a = _lanes("axis", axis, 3)
        norm = np.linalg.norm(a, axis=-1, keepdims=True)
        if np.any(norm < 1e-12):
            raise ConfigError("axis", f"expected a non-zero vector, got {show(a.tolist())}")
        a = a / norm
        n = _count({"centre": c.shape[:-1], "axis": a.shape[:-1], **lanes})
        a = np.broadcast_to(a, (n, 3))
        flat = np.abs(a[:, 2]) < 1e-12
        angle = np.where(flat, np.arctan2(-a[:, 0], a[:, 1]), np.nan)
    else:
        ang = _lanes("axis_angle", axis_angle, 0)
        n = _count({"centre": c.shape[:-1], "axis_angle": ang.shape, **lanes})
        angle = np.broadcast_to(ang, (n,)).astype(np.float64)
        a = scenarios.axis_from_angle(angle)
    return np.broadcast_to(c, (n, 3)).copy(), np.array(a), np.array(angle)


def _plain(value: Any) -> Any:
    """numpy scalars as Python numbers (the config's strict types want those)."""
    return value.item() if isinstance(value, np.generic) else value


def _robot_data(robot: Mapping[str, Any] | None) -> dict:
    """``robot=`` as the config's ``robot:`` section: numpy numbers as Python ones, a
    sequence or array (``link_lengths``) as a list of them."""
    if robot is not None and not isinstance(robot, Mapping):
        raise ConfigError("robot", f"expected a mapping of Robot fields (e.g. "
                                   f"{{'n_segments': 5}}), got {type(robot).__name__}")
    out = {}
    for key, value in (robot or {}).items():
        if isinstance(value, (list, tuple, np.ndarray)):
            value = [_plain(x) for x in (value.tolist() if isinstance(value, np.ndarray)
                                         else value)]
        out[key] = _plain(value)
    return out


def _split_params(params: Mapping[str, Any] | None) -> tuple[dict, dict]:
    """``params`` as (scalar overrides for the config, per-lane ``(N,)`` arrays)."""
    scalars, arrays = {}, {}
    for key, value in (params or {}).items():
        arr = np.asarray(value, dtype=np.float64) if np.ndim(value) else None
        if arr is None:
            scalars[key] = _plain(value)
            continue
        if arr.ndim != 1 or arr.size == 0:
            raise ConfigError(f"params.{key}", f"expected a scalar or shape (N,), got shape "
                                               f"{arr.shape}")
        arrays[key] = arr
    return scalars, arrays


_API_PATHS = {"scenario.r_tar": "r_tar", "scenario.target_length": "target_length",
              "variants.0.name": "name"}


def _api_error(exc: ConfigError) -> ConfigError:
    """A config error re-addressed to the API's argument names."""
    path = exc.path
    for prefix, arg in _API_PATHS.items():
        if path == prefix or path.startswith(prefix + "."):
            path = arg + path[len(prefix):]
    if path.startswith("scenario."):  # the API has no other scenario fields
        path = path[len("scenario."):]
    return ConfigError(path, exc.message)


def _resolve(n: int, *, r_tar, target_length, preset, options, params, robot, c0,
             precision, name) -> tuple[cfg.ResolvedVariant, dict[str, np.ndarray]]:
    """One variant resolved as a config would be (``config.resolve``: every check and
    message of the CLI), and the per-lane parameter arrays."""
    scalars, arrays = _split_params(params)
    for key, arr in arrays.items():
        if len(arr) not in (1, n):
            raise ConfigError(f"params.{key}", f"expected a scalar or {n} values (one per "
                                               f"lane), got {len(arr)}")
    # the arrays are checked by the config's rules through their smallest and largest values
    probes = [{**scalars, **{k: float(np.min(a)) for k, a in arrays.items()}},
              {**scalars, **{k: float(np.max(a)) for k, a in arrays.items()}}]
    if any(np.isnan(a).any() for a in arrays.values()):
        key = next(k for k, a in arrays.items() if np.isnan(a).any())
        raise ConfigError(f"params.{key}", "expected numbers, got nan")
    if options is not None and "n_grasp" in options:
        raise ConfigError("options.n_grasp", "not settable: n_grasp is computed from r_tar "
                                             "by eq. (23) (grasping.n_grasp)")
    resolved = None
    for scalar_params in probes if arrays else probes[:1]:
        data = {"name": "api", "rounds": n, "precision": precision,
                "scenario": {"kind": "box", "r_tar": _plain(r_tar),
                             "target_length": _plain(target_length)},
                "c0": None if c0 is None else [float(q) for q in np.ravel(c0)],
                "robot": _robot_data(robot), "preset": preset,
                "options": {k: _plain(x) for k, x in (options or {}).items()},
                "params": scalar_params, "variants": [{"name": name}]}
        try:
            resolved = cfg.resolve(cfg.validate_data(data))
        except ConfigError as exc:
            raise _api_error(exc) from None
    variant = resolved.variants[0]
    lanes = {k: np.broadcast_to(a, (n,)) for k, a in arrays.items()}
    return variant, lanes


def _check_first_step(v: cfg.ResolvedVariant, pars: Params, q0: np.ndarray, targets: Target,
                      dtype) -> None:
    """``preflight``'s first-step rule on the actual lanes (``ConfigError`` on ``params.dt``)."""
    size = preflight.first_step_sizes(v.robot, v.options, pars, q0, targets, dtype)
    span = 2 * float(v.robot.q_max)
    bad = np.flatnonzero(size > span)
    if bad.size:
        lane = int(bad[0])
        dt = float(np.asarray(pars.dt)[lane])
        raise ConfigError("params.dt", f"expected a step whose first update moves no joint by "
                          f"more than the joint range 2 q_max = {span:.4g} rad (lane {lane}: "
                          f"max|dt dQ(c0)| = {size[lane]:.3g} rad); lower dt or set "
                          f"params.max_joint_step, got {dt:g}")


def _setup(centre, axis_angle, axis, r_tar, target_length, preset, options, params, robot,
           c0, precision, name):
    _, arrays = _split_params(params)
    c, a, angle = _target_arrays(centre, axis_angle, axis,
                                 {f"params.{k}": v.shape for k, v in arrays.items()})
    n = len(c)
    v, lanes = _resolve(n, r_tar=r_tar, target_length=target_length, preset=preset,
                        options=options, params=params, robot=robot, c0=c0,
                        precision=precision, name=name or preset)
    return v, lanes, c, a, angle, n


def _target_set(c, a, angle, r_tar, length, dtype) -> scenarios.TargetSet:
    n = len(c)
    targets = Target(centre=c.astype(dtype), axis=a.astype(dtype),
                     radius=np.full(n, r_tar, dtype), length=np.full(n, length, dtype))
    return scenarios.TargetSet(targets, np.arange(n), angle, np.full(n, "", dtype=object),
                               np.zeros(n, np.int64))


def _plans(centre, axis_angle, axis, r_tar, target_length, preset, options, params, robot,
           c0, precision, name, record: bool, quiet: bool = False) -> Plans:
    v, lanes, c, a, angle, n = _setup(centre, axis_angle, axis, r_tar, target_length, preset,
                                      options, params, robot, c0, precision, name)
    with runtime.scope(precision), engine.compile_notice(preset, v.options, n, quiet):
        dtype = np.float64 if runtime.effective_precision(precision) == "float64" else np.float32
        ts = _target_set(c, a, angle, r_tar, target_length, dtype)
        pars = v.params.replace(**lanes).broadcast(n, dtype)
        q0 = np.tile(np.asarray(v.c0, dtype), (n, 1))
        _check_first_step(v, pars, q0, ts.targets, dtype)
        planner = pl.make(v.robot, v.options)
        out = engine.run(planner, q0, ts.targets, pars)
        runs = results.outcome_rows(0, v.name, ts, out, v.robot.n_segments)
        traj = None
        if record:  # the records of the same plans (engine.record: planner.rollout's)
            rec = engine.record(planner, q0, ts.targets, pars)[1]
            traj = pd.concat([
                results.trajectory_rows(v.name, i, pl.Trajectory(*(x[i] for x in rec)),
                                        runs["status"].iloc[i], v.robot.n_segments)
                for i in range(n)], ignore_index=True)
    return Plans(runs, traj, v.robot, v.options, pars, v.c0, ts.targets, precision)


def plan(centre, axis_angle=None, *, axis=None, r_tar: float = 0.12,
         target_length: float = scenarios.TARGET_LENGTH, preset: str = "enveloping",
         options: Mapping[str, Any] | None = None, params: Mapping[str, Any] | None = None,
         robot: Mapping[str, Any] | None = None, c0: Sequence[float] | None = None,
         precision: str = "float64", name: str | None = None, quiet: bool = False) -> Plans:
    """Plan one or many targets with the IAPF planner; returns ``Plans`` (``runs``: one
    row per lane).

    Args:
      centre: ``(3,)`` or ``(N, 3)`` target centre ``O_tar`` (m).
      axis_angle: scalar or ``(N,)``: the target axis is ``Rz(axis_angle) e_y`` (rad),
        as Table 3 gives it. Give this or ``axis``.
      axis: ``(3,)`` or ``(N, 3)`` target axis (normalised here).
      r_tar: target radius (m); ``n_grasp`` follows from it by eq. (23).
      target_length: cylinder length (m; the paper gives none).
      preset: a name in ``jaxcr.presets.PRESETS``. ``"enveloping"`` (default, ours) is
        the planner that pre-grasps: it encircles the target without touching it.
        ``"paper_best"`` is the reading of the paper that best reproduces Table 3 (its
        plans pass through the target: ``collision_free`` is false in nearly every
        round), ``"literal"`` every equation as printed, ``"physical"`` our
        collision-aware variant of the paper's fields (``presets.DESCRIPTIONS``).
      options: overrides of ``Options`` fields (``n_grasp`` excepted), e.g.
        ``{"max_steps": 300}``.
      params: overrides of ``Params`` fields; each a scalar or an ``(N,)`` array (a sweep),
        e.g. ``{"k_atto": 0.0}`` or ``{"k_atto": np.linspace(0, 4, 5)}``.
      robot: the robot's geometry, the config's ``robot:`` keys (``Robot``'s fields; a
        key left out keeps the paper's value), e.g. ``{"q_max": 1.0}`` or
        ``{"n_segments": 5, "link_lengths": [0.05, 0.1, 0.1, 0.05]}``; bounds in
        ``config.RobotOverrides`` (docs/MODEL.md, "A robot of your own").
      c0: ``(2S,)`` start configuration (rad; default the paper's spatial C0, for
        ``S != 4`` segments its pattern repeated: ``scenarios.default_c0``).
      precision: ``"float64"`` (default, as the CLI) or ``"float32"``.
      name: the ``variant`` column (default: the preset's name).
      quiet: no line ``jaxcr: compiling the ... planner for N lanes`` on stderr when the
        call compiles (also ``JAXCR_QUIET=1``).

    Raises ``errors.ConfigError`` (one line naming the argument) on bad input.
    """
    return _plans(centre, axis_angle, axis, r_tar, target_length, preset, options, params,
                  robot, c0, precision, name, record=False, quiet=quiet)


def rollout(centre, axis_angle=None, *, axis=None, r_tar: float = 0.12,
            target_length: float = scenarios.TARGET_LENGTH, preset: str = "enveloping",
            options: Mapping[str, Any] | None = None, params: Mapping[str, Any] | None = None,
            robot: Mapping[str, Any] | None = None, c0: Sequence[float] | None = None,
            precision: str = "float64", name: str | None = None,
            quiet: bool = False) -> Plans:
    """``plan`` that also records every step: ``Plans.trajectories`` (row ``k`` = the
    configuration after ``k`` eq. (35) updates, ``k = 0 .. steps``), ``Plans.figure``.

    Arguments as ``plan``. Memory: ``(max_steps + 1) x (2S + 7)`` numbers per lane.
    """
    return _plans(centre, axis_angle, axis, r_tar, target_length, preset, options, params,
                  robot, c0, precision, name, record=True, quiet=quiet)


# ------------------------------------------------------------------------------ configs


def _config(config: str | Path | Mapping | cfg.Config, overrides: Sequence[str]) -> cfg.Config:
    if isinstance(config, cfg.Config):
        data = config.model_dump(mode="python")
        return cfg.validate_data(cfg.apply_overrides(data, list(overrides)))
    if isinstance(config, Mapping):
        data = cfg.apply_overrides(dict(config), list(overrides))
        return cfg.validate_data(data)
    if isinstance(config, (str, Path)):
        return cfg.parse(config, list(overrides))
    raise ConfigError("config", f"expected a path, a mapping or a config.Config, got "
                                f"{type(config).__name__}")


def run(config: str | Path | Mapping | cfg.Config, out: str | Path | None = None, *,
        overrides: Sequence[str] = (), resume: bool = False, overwrite: bool = False,
        progress: bool = False) -> results.Results:
    """Run an experiment config exactly as ``python -m jaxcr.experiment`` does; returns the
    result folder read back (``results.Results``: ``runs``, ``trajectories``,
    ``summary()``, ``variants``, ``metadata``).

    Args:
      config: a YAML path, a mapping with the config's keys, or a ``config.Config``.
      out: the result folder (default ``results/<name>``).
      overrides: ``"key.path=value"`` strings, as ``--set``.
      resume, overwrite: as ``--resume`` / ``--overwrite``.
      progress: a progress bar on stderr.

    Raises ``errors.ConfigError`` or ``storage.OutDirError`` (one line) before anything is
    written. The config's ``precision`` applies inside the call only (``runtime.scope``);
    a ``RuntimeWarning`` says when ``engine.cpu_fma: false`` could not take effect because
    JAX had started already (results may then differ from the CLI's in the last bits).
    """
    from jaxcr import storage

    conf = _config(config, overrides)
    folder = Path(out) if out is not None else Path("results") / conf.name
    with runtime.scope(conf.precision) as rt:
        resolved = cfg.resolve(conf)
        storage.check_out_dir(folder if out is None else out, resolved.digest, resume,
                              overwrite)
        preflight.check(resolved, compile_run=not resume)
        if not conf.engine.cpu_fma and not rt.cpu_fma_disabled:
            warnings.warn("engine.cpu_fma: false cannot take effect: JAX started before "
                          "jaxcr.run (results may differ from the CLI's in the last bits)",
                          RuntimeWarning, stacklevel=2)
        runner.run(resolved, folder, resume=resume, progress=progress, overwrite=overwrite)
        return results.load(folder)


def load(folder: str | Path) -> results.Results:
    """A result folder written by ``run`` or the CLI, read strictly (``results.load``):
    ``runs``, ``trajectories``, ``summary()``, ``variants``, ``config``, ``metadata``."""
    return results.load(folder)

