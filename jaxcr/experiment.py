"""Run a configured Monte Carlo experiment: ``python -m jaxcr.experiment CONFIG``.

Usage::

    python -m jaxcr.experiment CONFIG [--out DIR] [--set key.path=value ...]
                                      [--resume | --overwrite] [--quiet]
    python -m jaxcr.experiment CONFIG --shard I/N [--out DIR] [--resume]   # one shard
    python -m jaxcr.experiment --merge DIR                                  # join the shards
    python -m jaxcr.experiment CONFIG --backend ray [--address ADDR]        # shards on Ray

The config (``jaxcr.config``) is validated completely before anything is written
(``jaxcr.preflight`` also refuses a first step beyond the joint range and runs estimated
to need more than ``limits.memory_gib``); a bad value prints one line ``error: <field
path>: <what was expected>, got <value>`` to stderr and exits with status 2, and so does
an output folder that cannot be created, is written by another process or holds another
run. ``jaxcr.runner`` does the work: each chunk of ``chunk_size``
rounds becomes a Parquet part listed in ``manifest.json``; at the end the parts are
joined into ``runs.parquet`` and ``summary.csv`` / ``summary.md`` are written
(``jaxcr.results`` for the files, ``jaxcr.storage`` for the layout).

Warnings (a corrupt part recomputed on ``--resume``) are one line ``warning: ...`` each.

``--shard I/N`` (0 <= I < N) computes only the I-th of N blocks of parts into a folder
that other shards (processes, hosts) write at the same time; ``--merge DIR`` checks that
every round is there exactly once from shards of one config and code version and writes
``runs.parquet`` and the summaries, row for row what an unsharded run writes
(``jaxcr.shards``). ``--backend ray`` runs the shards as Ray tasks and merges
(``jaxcr.distributed``).

Exit status: 0 done; 2 bad config, command line or output dir (also a write that fails
during the run: finished parts are kept); 130/143 interrupted (SIGINT/SIGTERM: finished
parts are kept, rerun with ``--resume``; with ``--overwrite`` the old run is unchanged).
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
import warnings
from pathlib import Path

from jaxcr import cli, distributed, preflight, runner, runtime, shards, storage
from jaxcr import config as cfg
from jaxcr.errors import UserError


def _parser() -> argparse.ArgumentParser:
    p = cli.Parser(prog="python -m jaxcr.experiment", description=__doc__.split("\n\n")[0])
    p.add_argument("config", nargs="?", help="YAML config file (see configs/)")
    p.add_argument("--out", help="output directory (default: results/<name>/)")
    p.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                   help="override a config value, YAML syntax (repeatable)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--resume", action="store_true", help="continue the run in --out")
    mode.add_argument("--overwrite", action="store_true",
                      help="replace the run in --out (swapped in only when the new one is done)")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.add_argument("--shard", metavar="I/N", help="compute only shard I of N (0-based)")
    p.add_argument("--merge", metavar="DIR", help="merge the finished shards in DIR")
    cli.add_backend_arguments(p, "where the shards run (default: this process)")
    return p


def _check_mode(args: argparse.Namespace) -> None:
    """The command line's combinations (``ConfigError`` naming the flag)."""
    if args.merge is not None:
        if args.config is not None or args.shard or args.backend != "local":
            raise cfg.ConfigError("--merge", "expected --merge DIR alone (no CONFIG, --shard "
                                  "or --backend)")
        return
    if args.config is None:
        raise cfg.ConfigError("config", "expected a config file (or --merge DIR)")
    if args.shard and args.backend == "ray":
        raise cfg.ConfigError("--shard", "expected --shard or --backend ray, not both")
    if args.overwrite and (args.shard or args.backend == "ray"):
        raise cfg.ConfigError("--overwrite", "not with --shard or --backend ray (shards "
                              "resume; remove the folder to start again)")
    if args.address and args.backend != "ray":
        raise cfg.ConfigError("--address", "expected with --backend ray")


def _show_warning(message, category, filename, lineno, file=None, line=None):
    """Warnings as one line ``warning: <message>`` on stderr."""
    print(f"warning: {' '.join(str(message).split())}", file=sys.stderr, flush=True)


def prepare(args: argparse.Namespace) -> tuple[cfg.Resolved, Path]:
    """Everything that can be wrong with the input, checked before any file is written:
    parse, set JAX up (before the first array), resolve, the output folder's path and
    state, then the preflight checks (first step, memory estimate)."""
    _check_mode(args)
    config = cfg.parse(args.config, args.set)
    runtime.configure_engine(config.precision, config.engine)
    resolved = cfg.resolve(config)
    out = Path(args.out) if args.out is not None else Path("results") / config.name
    if args.shard:
        shards.check_shard_dir(out, resolved.digest, shards.parse_shard(args.shard), args.resume)
    elif args.backend == "ray":
        if storage.holds_files(out) and not args.resume:
            raise storage.OutDirError(f"--out: {out} already holds files; pass --resume to "
                                      "continue its shards, or choose another --out")
        if (out / storage.MANIFEST).exists():
            raise storage.OutDirError(f"--out: {out} holds an unsharded or merged run")
    else:
        storage.check_out_dir(args.out if args.out is not None else out, resolved.digest,
                              args.resume, args.overwrite)
    preflight.check(resolved)
    return resolved, out


def _merge(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    try:
        config = shards.stored_config(args.merge)  # before any array: the shards' precision
        runtime.configure_engine(config.precision, config.engine)
        runs = shards.merge(args.merge)
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.merge)
    print((out / "summary.md").read_text(), end="")
    print(f"{len(runs)} runs merged in {time.perf_counter() - t0:.1f} s -> {out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; returns the exit status."""
    args = _parser().parse_args(argv)
    if args.merge is not None and args.config is None and not args.shard:
        return _merge(args)
    warnings.showwarning = _show_warning
    try:
        resolved, out = prepare(args)
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    signal.signal(signal.SIGTERM, cli.raise_interrupted)
    replacing = args.overwrite and storage.read_manifest(out) is not None
    t0 = time.perf_counter()
    try:
        if args.shard:
            shard = shards.parse_shard(args.shard)
            n = shards.run_shard(resolved, out, shard, resume=args.resume,
                                 progress=not args.quiet)
            print(f"shard {shard.label}: {n} parts in {time.perf_counter() - t0:.1f} s -> "
                  f"{out}; when every shard is done: python -m jaxcr.experiment --merge {out}")
            return 0
        if args.backend == "ray":
            runs = distributed.run(resolved, out, args.address, progress=not args.quiet)
        else:
            runs = runner.run(resolved, out, resume=args.resume, progress=not args.quiet,
                              overwrite=args.overwrite)
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        where = exc.filename or out
        print(f"error: --out: cannot write {where}: {exc.strerror or exc}; finished parts "
              "are kept (--resume)", file=sys.stderr)
        return 2
    except (cli.Interrupted, KeyboardInterrupt) as exc:
        signum = exc.signum if isinstance(exc, cli.Interrupted) else signal.SIGINT
        kept = (f"the run in {out} is unchanged" if replacing else
                f"finished parts are kept in {out}; rerun with --resume to continue")
        print(f"interrupted: {kept}", file=sys.stderr, flush=True)
        return 128 + int(signum)
    elapsed = time.perf_counter() - t0
    print((out / "summary.md").read_text(), end="")
    print(f"{len(runs)} runs ({resolved.n_rounds} rounds x {len(resolved.variants)} variants) "
          f"in {elapsed:.1f} s -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
