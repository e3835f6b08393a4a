"""The one run loop: lanes, parts, recording, and a resolved experiment into a folder.

* ``plan_lanes`` is the one lane batching: members (variants, or the tuner's candidate
  variants) sharing (robot, Options) share one compiled ``planner.make`` and run as one
  batch (lanes = members x rounds, ``Params`` stacked per lane) through ``engine.run``
  or ``engine.record``. ``plan_rounds`` (rows of a part), ``record_trajectories`` and
  ``tune``'s population all call it.
* ``compute_parts`` is the one part loop: every part of ``chunk_size`` rounds the
  manifest (``jaxcr.storage``: the run's, or a shard's) does not list yet becomes a
  Parquet file listed in it. ``run`` (the CLI, ``jaxcr.run``) and ``shards.run_shard``
  both call it.
* ``finish`` joins the parts into ``runs.parquet``, records the configured trajectories
  and writes the summaries (``jaxcr.results`` owns every file's contents); a merge of
  shards calls it too.

One process writes a folder at a time (``storage.claim``: a lock file); ``overwrite``
builds the new run in a sibling folder and swaps it in only when it is complete.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import sys
import time
import warnings
from pathlib import Path
from typing import Callable, Iterator, NamedTuple, Sequence

import jax
import numpy as np
import pandas as pd
from tqdm import tqdm

from jaxcr import engine, results, scenarios, storage, worlds
from jaxcr import planner as pl
from jaxcr.config import Resolved, ResolvedVariant
from jaxcr.params import Params
from jaxcr.scene import Scene


def settings(resolved: Resolved) -> engine.Settings:
    """The ``engine.Settings`` of the config's ``engine`` section (``slots``,
    ``chunk_steps``, ``group``): the one reader of the scheduling half of that section
    (the process half is ``runtime.configure_engine``'s)."""
    e = resolved.config.engine
    return engine.Settings(slots=e.slots, chunk_steps=e.chunk_steps, group=e.group)


def group_variants(variants: Sequence[ResolvedVariant]) -> list[list[int]]:
    """Indices of variants sharing (robot, Options), in order of first appearance."""
    groups: dict = {}
    for i, v in enumerate(variants):
        groups.setdefault((v.robot, v.options), []).append(i)
    return list(groups.values())


def round_targets(resolved: Resolved, rounds: np.ndarray,
                  seed: int | None = None) -> scenarios.TargetSet:
    """The targets of the given rounds of the resolved experiment, drawn with ``seed``
    (default ``config.seed``). With ``scenario.invalid_starts: resample`` every target
    clears each variant's start configuration of its round (``start_configurations``)."""
    cfg = resolved.config
    starts = None
    if scenarios.invalid_starts(cfg.scenario) == "resample":
        c0s = dict.fromkeys(v.c0 for v in resolved.variants)  # distinct, in order
        starts = np.stack([scenarios.start_configurations(c0, cfg.seed, rounds,
                                                          cfg.c0_perturbation) for c0 in c0s])
    return scenarios.targets(cfg.scenario, resolved.robot, cfg.seed if seed is None else seed,
                             rounds, resolved.dtype, starts)


def start_configurations(resolved: Resolved, rounds: np.ndarray,
                         c0: tuple[float, ...] | None = None) -> np.ndarray:
    """``(R, 2S)`` start configurations of the given rounds: ``c0`` (a variant's own;
    default the top-level C0), perturbed per round by ``c0_perturbation``."""
    cfg = resolved.config
    return scenarios.start_configurations(resolved.c0 if c0 is None else c0, cfg.seed, rounds,
                                          cfg.c0_perturbation, resolved.dtype)


def round_scenes(resolved: Resolved, members: Sequence[ResolvedVariant],
                 ts: scenarios.TargetSet) -> list[Scene]:
    """Each member's ``(R,)`` lane ``Scene`` of the rounds of ``ts``: their targets, the
    motion each member's ``world`` draws from the round's key and the config's
    ``obstacles`` (``worlds.scenes``)."""
    return [worlds.scenes(v.world, resolved.config.seed, ts.round, ts.targets, resolved.dtype,
                          resolved.config.obstacles)
            for v in members]


class Planned(NamedTuple):
    """One member's plans over the rounds of a batch (numpy, leading axis R).

    Attributes:
      outcome: ``planner.Outcome`` ``(R,)``.
      trajectory: ``planner.Trajectory`` ``(R, T)`` (``record``), else ``None``.
    """

    outcome: pl.Outcome
    trajectory: pl.Trajectory | None


def plan_lanes(
    members: Sequence[ResolvedVariant],
    scenes: Sequence[Scene],
    starts: Sequence[np.ndarray],
    dtype: type,
    settings: engine.Settings,
    record: bool = False,
    on_chunk: Callable[[int, int], None] | None = None,
    on_compile: Callable | None = None,
) -> list[Planned]:
    """Plan every member on the same ``R`` targets: the one lane batching of jaxcr.

    Members sharing (robot, Options) share one compiled ``planner.make`` and run as one
    ``engine.run`` (``engine.record`` with ``record``): lanes = members x rounds, the
    scenes concatenated block-wise, the ``Params`` stacked per lane; the result is sliced
    back per member. A member is a ``ResolvedVariant`` (the tuner's candidates are
    variants with other ``params``); ``scenes[i]`` is member ``i``'s ``(R,)`` lane
    ``Scene`` (``round_scenes``) and ``starts[i]`` its ``(R, 2S)`` start configurations. Returns one ``Planned`` per member, in member order.
    ``on_chunk``, ``on_compile``: progress callbacks of ``engine.run``.
    """
    n = len(starts[0]) if len(starts) else 0
    planned: list[Planned | None] = [None] * len(members)
    for group, args in _batches(members, scenes, starts, dtype, settings):
        if record:
            out, traj = engine.record(*args, on_compile=on_compile)
        else:
            out, traj = engine.run(*args, on_chunk=on_chunk, on_compile=on_compile), None
        for k, i in enumerate(group):
            part = slice(k * n, (k + 1) * n)
            planned[i] = Planned(pl.Outcome(*(a[part] for a in out)),
                                 None if traj is None else pl.Trajectory(*(a[part] for a in traj)))
    return planned


def _batches(members: Sequence[ResolvedVariant], scenes: Sequence[Scene],
             starts: Sequence[np.ndarray], dtype: type, settings: engine.Settings):
    """``plan_lanes``'s batches: per (robot, Options) group of members, ``(the members'
    indices, engine.run's arguments)``."""
    n = len(starts[0]) if len(starts) else 0
    for group in group_variants(members):
        lead = members[group[0]]
        yield group, (pl.make(lead.robot, lead.options),
                      np.concatenate([starts[i] for i in group]),
                      jax.tree.map(lambda *a: np.concatenate(a), *[scenes[i] for i in group]),
                      Params.stack([members[i].params for i in group], n, dtype), settings)


def _round_lanes(resolved: Resolved, rounds: np.ndarray):
    """``(targets, scenes, starts)`` of every variant on ``rounds``."""
    ts = round_targets(resolved, rounds)
    scenes = round_scenes(resolved, resolved.variants, ts)
    starts = [start_configurations(resolved, rounds, v.c0) for v in resolved.variants]
    return ts, scenes, starts


def prepare_rounds(resolved: Resolved, rounds: np.ndarray) -> None:
    """Compile (or load) the programs ``plan_rounds(resolved, rounds)`` runs, planning
    nothing (``engine.prepare``; ``plan_rounds``' ``on_compile`` hears of them)."""
    _, scenes, starts = _round_lanes(resolved, rounds)
    for _, args in _batches(resolved.variants, scenes, starts, resolved.dtype,
                            settings(resolved)):
        engine.prepare(*args)


@contextlib.contextmanager
def compiling(resolved: Resolved, enabled: bool = True):
    """Compile the first part's programs (``prepare_rounds``) in a thread while the
    block runs: the CLI's and ``jaxcr.run``'s first-step checks (``preflight.check``)
    compile their own program meanwhile, and XLA compiles outside Python's lock, so the
    two compilations share the cores (README, "Speed"). On leaving, the thread is
    waited for, on Ctrl-C too (``engine.beside``); an error of the block wins, else the
    thread's is raised. ``enabled=False``: nothing."""
    if not enabled or resolved.n_rounds == 0:
        yield
        return
    with engine.beside(lambda: prepare_rounds(resolved, next(part_rounds(resolved)))):
        yield


def plan_rounds(
    resolved: Resolved,
    rounds: np.ndarray,
    on_chunk: Callable[[int, int], None] | None = None,
    on_compile: Callable | None = None,
) -> pd.DataFrame:
    """Plan every variant on the given rounds (``plan_lanes``); returns the
    ``runs.parquet`` rows, in variant order, then rounds."""
    ts, scenes, starts = _round_lanes(resolved, rounds)
    planned = plan_lanes(resolved.variants, scenes, starts, resolved.dtype,
                         settings(resolved), on_chunk=on_chunk, on_compile=on_compile)
    return pd.concat([results.outcome_rows(resolved.config.seed, v.name, ts, p.outcome,
                                           resolved.robot.n_segments, s.motion,
                                           v.world.mass_ratio if v.options.base == "free"
                                           else math.inf)
                      for v, p, s in zip(resolved.variants, planned, scenes)],
                     ignore_index=True)


def record_trajectories(resolved: Resolved, runs: pd.DataFrame,
                        on_compile: Callable | None = None) -> pd.DataFrame | None:
    """The per-step records of the configured rounds and variants (all variants when
    ``trajectories.variants`` is empty); ``None`` when no rounds are configured.
    ``runs`` gives the final status of plans that used all their steps."""
    sel = resolved.config.trajectories
    if not sel.rounds:
        return None
    names = set(sel.variants or resolved.variant_names)
    rounds = np.asarray(sel.rounds, np.int64)
    ts = round_targets(resolved, rounds)
    final = runs.set_index(["variant", "round"])["status"]
    chosen = tuple(v for v in resolved.variants if v.name in names)
    starts = [start_configurations(resolved, rounds, v.c0) for v in chosen]
    planned = plan_lanes(chosen, round_scenes(resolved, chosen, ts), starts, resolved.dtype,
                         settings(resolved), record=True, on_compile=on_compile)
    frames = []
    for v, p in zip(chosen, planned):
        for i, r in enumerate(rounds):
            lane = pl.Trajectory(*(a[i] for a in p.trajectory))
            frames.append(results.trajectory_rows(v.name, int(r), lane, final[(v.name, int(r))],
                                                  resolved.robot.n_segments))
    return pd.concat(frames, ignore_index=True)


# ------------------------------------------------------------------------------ parts


def n_parts(resolved: Resolved) -> int:
    """How many parts the run has (``chunk_size`` rounds each, the last shorter)."""
    return -(-resolved.n_rounds // resolved.config.chunk_size)


def part_rounds(resolved: Resolved) -> Iterator[np.ndarray]:
    """The rounds of each part, in order, made one part at a time."""
    n, size = resolved.n_rounds, resolved.config.chunk_size
    return (np.arange(s, min(s + size, n), dtype=np.int64) for s in range(0, n, size))


def _progress(progress: bool, total: int, initial: int):
    """A tqdm bar on a terminal; elsewhere ``lines=True`` (one line per part)."""
    tty = sys.stderr.isatty()
    bar = tqdm(total=total, initial=initial, unit="part", file=sys.stderr,
               disable=not (progress and tty), dynamic_ncols=True)
    return bar, progress and not tty


def compile_reporter(progress: bool) -> Callable | None:
    """``engine`` ``on_compile`` callback that says on stderr when a program compiles
    (a line on a terminal too, above the bar), or ``None`` without progress output."""
    if not progress:
        return None

    def report(name: str, done) -> None:
        if done is None:
            text = f"compiling the {name} ..."
        else:
            seconds, cached, tracing, stored = done
            text = (f"{name}: loaded from the compilation cache in {seconds:.1f} s" if cached
                    else f"{name}: compiled in {seconds:.1f} s")
            text += (f" ({tracing:.1f} s of it reading the traced program)" if stored
                     else f" ({tracing:.1f} s of it tracing)")
        tqdm.write(text, file=sys.stderr)
        sys.stderr.flush()

    return report


def compute_parts(resolved: Resolved, out: Path, resume: bool, progress: bool,
                  shard: tuple[int, int] | None = None,
                  parts: Sequence[int] | None = None) -> tuple[dict, dict]:
    """The one part loop: open (or reopen, ``resume``) the folder's manifest -- the run's,
    or shard ``shard``'s (``storage.open_run``) -- and compute and record every part of
    ``parts`` (default: all) it does not list yet; returns the manifest and the run's
    metadata (``results.describe``; a shard's manifest keeps a copy for the merge).

    A listed part found missing or corrupt is recomputed with a ``RecomputedPart``
    warning naming it. Progress (stderr): a bar on a terminal, else one line per part.
    Environment (test only): ``JAXCR_TEST_CHUNK_DELAY=<seconds>`` sleeps after each
    written part so tests can interrupt a run between parts.
    """
    report = lambda line: warnings.warn(line, RecomputedPart, stacklevel=4)  # noqa: E731
    meta = results.describe(resolved)
    manifest = storage.open_run(out, resolved.digest, n_parts(resolved), resume, report,
                                shard=shard, metadata=meta)
    todo = range(n_parts(resolved)) if parts is None else parts
    done = storage.finished_parts(manifest) & set(todo)
    delay = float(os.environ.get("JAXCR_TEST_CHUNK_DELAY", "0") or 0)
    name = "" if shard is None else f"shard {shard[0]}/{shard[1]}: "
    bar, lines = _progress(progress, len(todo), len(done))
    if done and progress:
        print(f"resuming {out}: {name}{len(done)} of {len(todo)} parts already done",
              file=sys.stderr, flush=True)
    try:
        for index, rounds in enumerate(part_rounds(resolved)):
            if index not in todo or index in done:
                continue
            t0 = time.perf_counter()
            cb = lambda k, n: bar.set_postfix_str(f"lanes done {k}/{n}")  # noqa: E731
            df = plan_rounds(resolved, rounds, on_chunk=cb, on_compile=compile_reporter(progress))
            storage.record_part(out, manifest, index, df)
            bar.update(1)
            if lines:
                print(f"{name}part {index + 1}/{n_parts(resolved)}: {len(df)} rows, "
                      f"{time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
            if delay > 0:
                time.sleep(delay)
    finally:
        bar.close()
    return manifest, meta


def finish(resolved: Resolved, out: Path, manifest: dict, meta: dict,
           progress: bool = False) -> pd.DataFrame:
    """Join the parts into runs.parquet, record trajectories, write the summaries."""
    parts = [storage.read_part(out, manifest, i) for i in sorted(storage.finished_parts(manifest))]
    runs = results.sort_runs(pd.concat(parts, ignore_index=True), resolved.variant_names)
    results.write_table(out / results.RUNS, runs, meta)
    traj = record_trajectories(resolved, runs, compile_reporter(progress))
    if traj is not None:
        results.write_table(out / results.TRAJECTORIES, traj, meta)
    summary = results.summarize(runs, resolved.variant_names, resolved.paper)
    storage.atomic_write_text(out / results.SUMMARY_CSV, summary.to_csv(index=False))
    note = results.paper_note(resolved.config, resolved.robot)
    storage.atomic_write_text(out / results.SUMMARY_MD,
                              results.summary_markdown(summary, note, results.moves(runs)))
    manifest["complete"] = True
    storage.write_manifest(out, manifest)
    return runs


class RecomputedPart(UserWarning):
    """A part listed in the manifest was missing or corrupt on ``--resume``: recomputed."""


def run(resolved: Resolved, out_dir: str | Path, resume: bool = False,
        progress: bool = True, overwrite: bool = False) -> pd.DataFrame:
    """Run (or, with ``resume``, continue) ``resolved`` into ``out_dir``; returns
    runs.parquet's rows.

    Raises ``storage.OutDirError`` before writing anything if the folder holds another
    run (unless ``overwrite``), cannot be created or written, or another process is
    writing it. A listed part found missing or corrupt on resume is recomputed with a
    ``RecomputedPart`` warning naming it. With ``overwrite`` an existing run is replaced
    only once the new one is complete; if the new one fails, the old one is unchanged.

    JAX's process settings (``runtime.configure``) are the caller's: in a process whose
    backends already run, ``engine.cpu_fma: false`` cannot take effect any more (the
    metadata's ``cpu_fma_disabled`` says which applied).
    """
    out = Path(out_dir)
    storage.check_out_dir(out, resolved.digest, resume, overwrite)
    with storage.claim(out):
        storage.check_out_dir(out, resolved.digest, resume, overwrite)  # again, as the writer
        if not (overwrite and storage.read_manifest(out) is not None):
            return _write(resolved, out, resume, progress)
        stage = storage.staging(out)
        try:
            runs = _write(resolved, stage, False, progress)
            storage.replace_dir(stage, out)
        finally:
            shutil.rmtree(stage, ignore_errors=True)
        return runs


def _write(resolved: Resolved, out: Path, resume: bool, progress: bool) -> pd.DataFrame:
    manifest, meta = compute_parts(resolved, out, resume, progress)
    return finish(resolved, out, manifest, meta, progress)
