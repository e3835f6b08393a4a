"""Run a configured Monte Carlo experiment: ``python -m jaxcr.experiment CONFIG``.

Usage::

    python -m jaxcr.experiment CONFIG [--out DIR] [--set key.path=value ...] [--resume] [--quiet]

The config (``jaxcr.config``) is validated completely before anything is written; a bad
value prints one line ``error: <field path>: <what was expected>, got <value>`` to stderr
and exits with status 2. Variants that share (robot, Options) share one compiled
``planner.BatchEngine`` and run as one batch per chunk of rounds (lanes = variants x
rounds, Params stacked per lane). Each chunk of ``chunk_size`` rounds becomes a Parquet
part listed in ``manifest.json``; at the end the parts are joined into ``runs.parquet``
and ``summary.csv`` / ``summary.md`` are written (``jaxcr.storage`` for the layout).

Exit status: 0 done; 2 bad config, command line or output dir; 130/143 interrupted
(SIGINT/SIGTERM: finished parts are kept, rerun with ``--resume``).

Environment (test only): ``JAXCR_TEST_CHUNK_DELAY=<seconds>`` sleeps after each written
part so tests can interrupt a run between parts.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Callable

import numpy as np

from jaxcr import cli
from jaxcr import config as cfg
from jaxcr import storage

if TYPE_CHECKING:  # imported where used, so that a bad config fails fast
    import pandas as pd

_ENGINES: dict = {}
_ROLLOUTS: dict = {}


class Interrupted(Exception):
    """SIGTERM/SIGINT arrived; the run stops between steps, keeping finished parts."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


# ------------------------------------------------------------------------------ JAX setup

_NO_FMA = "--xla_cpu_max_isa=AVX"


def configure_xla(config: cfg.Config) -> bool:
    """Unless ``engine.cpu_fma``, add ``--xla_cpu_max_isa=AVX`` (no FMA, so results do not
    depend on batching; see ``config.Engine``) to ``XLA_FLAGS``. Only effective before
    JAX's backends start; returns whether the flag is in force (False if a user's own
    ``xla_cpu_max_isa`` is set, or the backends were already running without it)."""
    flags = os.environ.get("XLA_FLAGS", "")
    if config.engine.cpu_fma or "xla_cpu_max_isa" in flags:
        return _NO_FMA in flags.split()
    try:
        from jax._src import xla_bridge

        started = xla_bridge.backends_are_initialized()
    except (ImportError, AttributeError):  # private API moved: assume not started yet
        started = False
    if started:
        return False
    os.environ["XLA_FLAGS"] = f"{flags} {_NO_FMA}".strip()
    return True


def configure_jax(precision: str) -> None:
    """Enable float64 when asked (call before any array exists) and full-precision matmuls."""
    import jax

    if precision == "float64":
        jax.config.update("jax_enable_x64", True)
    jax.config.update("jax_default_matmul_precision", "highest")


def _dtype(config: cfg.Config):
    return np.float64 if config.precision == "float64" else np.float32


# ------------------------------------------------------------------------------ targets and lanes


def scenario_targets(config: cfg.Config, robot, rounds: np.ndarray):
    """``scenarios.TargetSet`` of the given round indices for the config's scenario."""
    from jaxcr import scenarios

    sc, dtype = config.scenario, _dtype(config)
    if sc.kind == "box":
        return scenarios.box_targets(
            config.seed, rounds, sc.r_tar, sc.target_length,
            sc.box.x, sc.box.y, sc.box.z, sc.axis_angle, dtype,
        )
    if sc.kind == "table2":
        full = scenarios.table2_targets(sc.r_tar, sc.target_length, dtype)
    else:
        full = scenarios.planar_targets(robot, sc.r_tar, tuple(sc.delivery_bends), sc.target_length,
                                        dtype=dtype)
    return _take_rounds(full, np.asarray(rounds, dtype=np.int64))


def _take_rounds(ts, rounds: np.ndarray):
    import jax

    return type(ts)(
        targets=jax.tree.map(lambda a: np.asarray(a)[rounds], ts.targets),
        round=np.asarray(ts.round)[rounds],
        axis_angle=np.asarray(ts.axis_angle)[rounds],
        label=np.asarray(ts.label)[rounds],
    )


def group_variants(variants: list[cfg.ResolvedVariant]) -> list[list[int]]:
    """Indices of variants sharing (robot, Options), in order of first appearance."""
    groups: dict = {}
    for i, v in enumerate(variants):
        groups.setdefault((v.robot, v.options), []).append(i)
    return list(groups.values())


def _engine(variant: cfg.ResolvedVariant, engine: cfg.Engine):
    """A cached ``planner.BatchEngine`` for the variant's (robot, options)."""
    from jaxcr import planner

    key = (variant.robot, variant.options, engine.chunk_steps, engine.bucket_factor)
    if key not in _ENGINES:
        _ENGINES[key] = planner.BatchEngine(
            variant.robot, variant.options, engine.chunk_steps, engine.bucket_factor
        )
    return _ENGINES[key]


def stack_params(variants: list[cfg.ResolvedVariant], repeat: int, dtype):
    """``Params`` whose leaves are ``(len(variants) * repeat,)`` arrays, variant-major."""
    import dataclasses

    from jaxcr.params import Params

    leaves = {
        f.name: np.repeat(np.array([getattr(v.params, f.name) for v in variants], dtype), repeat)
        for f in dataclasses.fields(Params)
    }
    return Params(**leaves)


def _tile(tree, times: int):
    import jax

    return jax.tree.map(lambda a: np.tile(np.asarray(a), (times,) + (1,) * (np.ndim(a) - 1)), tree)


# ------------------------------------------------------------------------------ rows


def q_columns(n_segments: int) -> list[str]:
    """``q_1x, q_1y, ..., q_Sx, q_Sy``."""
    return [f"q_{s}{ax}" for s in range(1, n_segments + 1) for ax in "xy"]


def outcome_rows(config: cfg.Config, name: str, ts, out: dict, robot) -> pd.DataFrame:
    """The ``runs.parquet`` rows of one variant over the rounds of ``ts``."""
    import pandas as pd

    from jaxcr import planner

    f64 = lambda k: np.asarray(out[k], np.float64)  # noqa: E731
    centre = np.asarray(ts.targets.centre, np.float64)
    n = len(ts.round)
    success, collided = np.asarray(out["success"], bool), np.asarray(out["collided"], bool)
    angle = f64("enveloping_angle")
    cols = {
        "variant": np.full(n, name, dtype=object),
        "round": np.asarray(ts.round, np.int64),
        "seed": np.full(n, config.seed, np.int64),
        "label": np.asarray(ts.label, dtype=object).astype(str).astype(object),
        "target_x": centre[:, 0], "target_y": centre[:, 1], "target_z": centre[:, 2],
        "axis_angle": np.asarray(ts.axis_angle, np.float64),
        "r_tar": np.asarray(ts.targets.radius, np.float64),
        "success": success,
        "collision_free": success & ~collided,
        "status": np.array([planner.STATUS_NAMES[int(s)] for s in out["status"]], dtype=object),
        "steps": np.asarray(out["steps"], np.int64),
        "axis_error": f64("axis_error"),
        "final_gap": f64("final_gap"),
        "min_clearance": f64("min_clearance"),
        "collided": collided,
        "hit_limit": np.asarray(out["hit_limit"], bool),
        "max_dq": f64("max_dq"),
        "enveloping_angle": angle,
        "enclosed": angle > math.pi,
        "plane_offset": f64("plane_offset"),
    }
    q = np.asarray(out["q"], np.float64)
    cols.update({c: q[:, j] for j, c in enumerate(q_columns(robot.n_segments))})
    return pd.DataFrame(cols)


def run_chunk(
    config: cfg.Config,
    variants: list[cfg.ResolvedVariant],
    rounds: np.ndarray,
    on_chunk: Callable[[int, int], None] | None = None,
) -> pd.DataFrame:
    """Plan every variant on the given rounds: one ``BatchEngine.run`` per variant group."""
    import pandas as pd

    dtype, robot = _dtype(config), variants[0].robot
    ts = scenario_targets(config, robot, rounds)
    c0 = np.asarray(config.start_configuration(), dtype)
    frames = []
    for group in group_variants(variants):
        members = [variants[i] for i in group]
        lanes = len(members) * len(rounds)
        out = _engine(members[0], config.engine).run(
            np.tile(c0, (lanes, 1)), _tile(ts.targets, len(members)),
            stack_params(members, len(rounds), dtype), on_chunk=on_chunk,
        )
        for k, v in enumerate(members):
            part = {key: val[k * len(rounds):(k + 1) * len(rounds)] for key, val in out.items()}
            frames.append(outcome_rows(config, v.name, ts, part, robot))
    return pd.concat(frames, ignore_index=True)


def sort_runs(df: pd.DataFrame, names: list[str]) -> pd.DataFrame:
    """Rows in variant order (as configured), then by round."""
    order = df["variant"].map({n: i for i, n in enumerate(names)})
    return (df.assign(_v=order).sort_values(["_v", "round"], kind="stable")
              .drop(columns="_v").reset_index(drop=True))


# ------------------------------------------------------------------------------ trajectories


def _rollout_fn(variant: cfg.ResolvedVariant):
    import jax

    from jaxcr import planner

    key = (variant.robot, variant.options)
    if key not in _ROLLOUTS:
        robot, options = variant.robot, variant.options
        _ROLLOUTS[key] = jax.jit(jax.vmap(
            lambda q, t, p: planner.rollout(robot, q, t, p, options), in_axes=(0, 0, None)))
    return _ROLLOUTS[key]


def _trajectory_rows(name: str, rnd: int, traj: dict, final_status: str, qcols) -> pd.DataFrame:
    """Rows of one lane: row k is the configuration after k planning steps (k = 0 .. the
    run's ``steps``) with the fields there; ``status`` is the planner's verdict on seeing
    that row (``running`` until the last row, which holds the final status).

    ``rollout`` records the state *before* each step, so the plan's stop shows as the
    first record whose status is not running, a repeat of the last configuration: it is
    dropped and its status moved onto the row before. A plan that used all its steps has
    no such record; its last row gets the run's final status.
    """
    import pandas as pd

    from jaxcr import planner

    status = np.asarray(traj["status"])
    stopped = np.flatnonzero(status != planner.RUNNING)
    end = int(stopped[0]) if stopped.size else len(status)
    names = np.array([planner.STATUS_NAMES[int(s)] for s in status[:end]], dtype=object)
    names[-1] = planner.STATUS_NAMES[int(status[end])] if stopped.size else final_status
    cols = {"variant": np.full(end, name, dtype=object), "round": np.full(end, rnd, np.int64),
            "step": np.arange(end, dtype=np.int64)}
    q = np.asarray(traj["q"][:end], np.float64)
    cols.update({c: q[:, j] for j, c in enumerate(qcols)})
    cols["status"] = names
    for k in ("gap", "clearance", "f_rot", "f_attp", "f_atto", "f_rep"):
        cols[k] = np.asarray(traj[k][:end], np.float64)
    return pd.DataFrame(cols)


class TrajectoryRecorder:
    """Per-step records (``planner.rollout``, jit+vmap over the selected rounds) of the
    configured rounds and variants (all variants when ``trajectories.variants`` is empty).

    Compiling the rollout takes about as long as compiling the planner, so it starts in a
    background thread when the recorder is made and overlaps the planning; ``record``
    waits for it. (A daemon thread: an interrupted run exits without waiting.)
    """

    def __init__(self, config: cfg.Config, variants: list[cfg.ResolvedVariant]):
        sel = config.trajectories
        names = sel.variants or [v.name for v in variants]
        self.variants = [v for v in variants if v.name in names] if sel.rounds else []
        self.rounds = np.asarray(sel.rounds, np.int64)
        self.qcols = q_columns(variants[0].robot.n_segments)
        self._result: dict = {}
        self._thread = None
        if self.variants:
            dtype = _dtype(config)
            ts = scenario_targets(config, variants[0].robot, self.rounds)
            q0 = np.tile(np.asarray(config.start_configuration(), dtype), (len(self.rounds), 1))
            self._args = [(v, (q0, ts.targets, v.params.astype(dtype))) for v in self.variants]
            self._thread = threading.Thread(target=self._compile, daemon=True)
            self._thread.start()

    def _compile(self) -> None:
        try:
            self._result["fns"] = [_rollout_fn(v).lower(*args).compile() for v, args in self._args]
        except BaseException as exc:  # re-raised in record()
            self._result["error"] = exc

    def record(self, runs: pd.DataFrame) -> pd.DataFrame | None:
        """The long-format table (None when recording is off); ``runs`` gives the final
        status of plans that used all their steps."""
        import jax
        import pandas as pd

        if self._thread is None:
            return None
        self._thread.join()
        if "error" in self._result:
            raise self._result["error"]
        final = runs.set_index(["variant", "round"])["status"]
        frames = []
        for fn, (v, args) in zip(self._result["fns"], self._args):
            traj = jax.tree.map(np.asarray, fn(*args)._asdict())
            for i, r in enumerate(self.rounds):
                lane = {k: a[i] for k, a in traj.items()}
                frames.append(_trajectory_rows(v.name, int(r), lane, final[(v.name, int(r))],
                                               self.qcols))
        return pd.concat(frames, ignore_index=True)


# ------------------------------------------------------------------------------ summary


def summarize(runs: pd.DataFrame, config: cfg.Config) -> pd.DataFrame:
    """Per-variant aggregates (eq. 37-39) beside the paper's numbers (NaN where absent)."""
    import pandas as pd

    from jaxcr import metrics

    rows = []
    for name in config.variant_names():
        d = runs[runs["variant"] == name]
        ok = d["success"].to_numpy()
        ref = config.paper.get(name, cfg.PaperRef())
        nan = lambda x: float("nan") if x is None else float(x)  # noqa: E731
        rows.append({
            "variant": name,
            "rounds": int(len(d)),
            "success_rate": metrics.success_rate(ok),
            "collision_free_rate": metrics.success_rate(d["collision_free"].to_numpy()),
            "enclosed_success_rate": metrics.success_rate(ok & d["enclosed"].to_numpy()),
            "axis_error": metrics.mean_over_successes(d["axis_error"].to_numpy(), ok),
            "steps": metrics.mean_over_successes(d["steps"].to_numpy(), ok),
            "min_clearance": float(d["min_clearance"].mean()) if len(d) else float("nan"),
            "paper_success_rate": nan(ref.success_rate),
            "paper_axis_error": nan(ref.axis_error),
            "paper_steps": nan(ref.steps),
        })
    return pd.DataFrame(rows)


def _fmt(x: float, spec: str) -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def summary_markdown(summary: pd.DataFrame) -> str:
    """Markdown table, ours and the paper's side by side."""
    head = ("| variant | rounds | success (ours) | success (paper) | axis error (ours) | "
            "axis error (paper) | steps (ours) | steps (paper) | collision-free | "
            "enclosed success | mean min clearance (m) |")
    lines = [head, "|" + "---|" * 11]
    for r in summary.itertuples(index=False):
        lines.append(
            f"| {r.variant} | {r.rounds} | {_fmt(r.success_rate, '.1%')} | "
            f"{_fmt(r.paper_success_rate, '.1%')} | {_fmt(r.axis_error, '.5f')} | "
            f"{_fmt(r.paper_axis_error, '.5f')} | {_fmt(r.steps, '.2f')} | "
            f"{_fmt(r.paper_steps, '.2f')} | {_fmt(r.collision_free_rate, '.1%')} | "
            f"{_fmt(r.enclosed_success_rate, '.1%')} | {_fmt(r.min_clearance, '.4f')} |"
        )
    return "\n".join(lines) + "\n"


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
    from importlib import metadata

    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


def describe(config: cfg.Config, variants: list[cfg.ResolvedVariant], digest: str) -> dict:
    """The run's metadata: resolved config, versions, backend, git state, time."""
    import jax

    commit, dirty = _git()
    flags = os.environ.get("XLA_FLAGS") or None
    return {
        "config": config.model_dump(mode="python"),
        "config_hash": digest,
        "variants": [v.to_dict() for v in variants],
        "jaxcr_version": _version("jaxcr"),
        "jax_version": jax.__version__,
        "jaxlib_version": _version("jaxlib"),
        "backend": jax.default_backend(),
        "device_count": jax.device_count(),
        "xla_flags": flags,
        "cpu_fma_disabled": bool(flags and _NO_FMA in flags.split()),
        "dtype": config.precision,
        "seed": config.seed,
        "git_commit": commit,
        "git_dirty": dirty,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    }


# ------------------------------------------------------------------------------ run


def _progress(progress: bool, total: int, initial: int):
    from tqdm import tqdm

    tty = sys.stderr.isatty()
    return tqdm(total=total, initial=initial, unit="part", file=sys.stderr,
                disable=not (progress and tty), dynamic_ncols=True), progress and not tty


def _part_rounds(config: cfg.Config) -> list[np.ndarray]:
    n, size = config.n_rounds(), config.chunk_size
    return [np.arange(s, min(s + size, n), dtype=np.int64) for s in range(0, n, size)]


def _run_parts(config, variants, out: Path, manifest: dict, progress: bool) -> None:
    """Compute and store every part the manifest does not list yet."""
    parts = _part_rounds(config)
    done = storage.finished_parts(manifest)
    delay = float(os.environ.get("JAXCR_TEST_CHUNK_DELAY", "0") or 0)
    bar, lines = _progress(progress, len(parts), len(done))
    if done and progress:
        print(f"resuming {out}: {len(done)} of {len(parts)} parts already done",
              file=sys.stderr, flush=True)
    try:
        for index, rounds in enumerate(parts):
            if index in done:
                continue
            t0 = time.perf_counter()
            cb = lambda k, n: bar.set_postfix_str(f"lanes done {k}/{n}")  # noqa: E731
            df = run_chunk(config, variants, rounds, on_chunk=cb)
            storage.record_part(out, manifest, index, df)
            bar.update(1)
            if lines:
                print(f"part {index + 1}/{len(parts)}: {len(df)} rows, "
                      f"{time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
            if delay > 0:
                time.sleep(delay)
    finally:
        bar.close()


def _finish(config, out: Path, manifest: dict, meta: dict,
            recorder: TrajectoryRecorder) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Join the parts into runs.parquet, write trajectories and summaries."""
    import pandas as pd

    parts = [storage.read_part(out, manifest, i) for i in sorted(storage.finished_parts(manifest))]
    runs = sort_runs(pd.concat(parts, ignore_index=True), config.variant_names())
    storage.atomic_write_parquet(out / "runs.parquet", runs, meta)
    traj = recorder.record(runs)
    if traj is not None:
        storage.atomic_write_parquet(out / "trajectories.parquet", traj, meta)
    summary = summarize(runs, config)
    storage.atomic_write_text(out / "summary.csv", summary.to_csv(index=False))
    storage.atomic_write_text(out / "summary.md", summary_markdown(summary))
    manifest["complete"] = True
    storage.write_manifest(out, manifest)
    return runs, summary


def run(config: cfg.Config, out_dir: str | Path, resume: bool = False,
        progress: bool = True) -> pd.DataFrame:
    """Run (or, with ``resume``, continue) ``config`` into ``out_dir``; returns runs.parquet's
    rows. Raises ``ConfigError``/``OutDirError`` before writing anything if either is bad.

    In a process whose JAX backends already run, ``engine.cpu_fma: false`` cannot take
    effect any more (metadata ``cpu_fma_disabled`` says which applied)."""
    configure_xla(config)
    configure_jax(config.precision)
    cfg.check_config(config)
    out = Path(out_dir)
    digest = cfg.config_hash(config)
    storage.check_out_dir(out, digest, resume)
    variants = cfg.resolve(config)
    meta = describe(config, variants, digest)
    manifest = storage.open_run(out, digest, len(_part_rounds(config)), resume)
    recorder = TrajectoryRecorder(config, variants)  # compiles while the parts run
    _run_parts(config, variants, out, manifest, progress)
    runs, _ = _finish(config, out, manifest, meta, recorder)
    return runs


# ------------------------------------------------------------------------------ CLI


def _parser() -> argparse.ArgumentParser:
    p = cli.Parser(prog="python -m jaxcr.experiment", description=__doc__.split("\n\n")[0])
    p.add_argument("config", help="YAML config file (see configs/)")
    p.add_argument("--out", help="output directory (default: results/<name>/)")
    p.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                   help="override a config value, YAML syntax (repeatable)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    return p


def _on_signal(signum, _frame):
    raise Interrupted(signum)


def _validate(args) -> tuple[cfg.Config, Path]:
    """Everything that can be wrong with the input, checked before any file is written."""
    config = cfg.parse_config(args.config, args.set)
    configure_xla(config)
    configure_jax(config.precision)
    cfg.check_config(config)
    out = Path(args.out) if args.out else Path("results") / config.name
    storage.check_out_dir(out, cfg.config_hash(config), args.resume)
    return config, out


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        config, out = _validate(args)
    except (cfg.ConfigError, storage.OutDirError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    signal.signal(signal.SIGTERM, _on_signal)
    t0 = time.perf_counter()
    try:
        runs = run(config, out, resume=args.resume, progress=not args.quiet)
    except (Interrupted, KeyboardInterrupt) as exc:
        signum = exc.signum if isinstance(exc, Interrupted) else signal.SIGINT
        print(f"interrupted: finished parts are kept in {out}; rerun with --resume to continue",
              file=sys.stderr, flush=True)
        sys.stdout.flush()
        os._exit(128 + int(signum))  # do not wait for a background compile
    elapsed = time.perf_counter() - t0
    print((out / "summary.md").read_text(), end="")
    print(f"{len(runs)} runs ({config.n_rounds()} rounds x {len(config.variants)} variants) "
          f"in {elapsed:.1f} s -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
